"""Host-side (NumPy) cross-checks of the multiplier criterion: the paper's line map and
direct long-time evolution sampled once per revolution (paper §III.A)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


def _cubic_root_and_value(a4, z4):
    """Given 4 samples (at s = -1, 0, 1, 2) of a(s), z(s) with a(0) < 0 <= a(1): the value of
    z at the root of the cubic interpolant of a in [0, 1] (bisection)."""
    s_nodes = np.array([-1.0, 0.0, 1.0, 2.0])
    ca = np.polyfit(s_nodes, a4, 3)
    cz = np.polyfit(s_nodes, z4, 3)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.polyval(ca, mid) < 0:
            lo = mid
        else:
            hi = mid
    return float(np.polyval(cz, 0.5 * (lo + hi)))


def section_points(traj, *, gamma0: float = 0.0):
    """Axis charts c_n = (r_y, r_z) where the spin phase crosses gamma0 + 2 pi n (n >= 1).

    Direct long-time evolution sampled once per revolution (host-side, NumPy), from a
    `swim.Trajectory` (use >= 32 samples per revolution). **Returns:** (N, 2) array.
    """
    g = np.asarray(traj.spin_phase) - gamma0
    r = np.asarray(traj.r)
    out = []
    n = 1
    for i in range(1, len(g) - 2):
        while g[i] < 2 * np.pi * n <= g[i + 1]:
            a4 = g[i - 1 : i + 3] - 2 * np.pi * n
            out.append([_cubic_root_and_value(a4, r[i - 1 : i + 3, j]) for j in (1, 2)])
            n += 1
    return np.asarray(out)


class LineMap(NamedTuple):
    """The 1-D line Poincare map of a trajectory (`line_map`), NumPy values.

    **Attributes:** `zeta` (N,) successive crossings of the line (chart units); `mu` (2,)
    complex multipliers of the fitted recurrence; `g_tilde` = max |mu| (float).
    """

    zeta: np.ndarray
    mu: np.ndarray
    g_tilde: float


def line_map(traj, c_star, tangent, *, window):
    """The paper's 1-D line Poincare map (§III.A) from a trajectory near an orbit.

    The line passes through the orbit point c_star (2,) normal to the orbit's chart tangent
    `tangent` (2,); zeta_n are the successive crossings of the axis trajectory with the line
    in the orbit's direction of motion, while |zeta| < `window`. The sequence of one linear
    coordinate of a 2-D linear map obeys its characteristic recurrence, so a least-squares fit
    zeta_{n+1} = p zeta_n + q zeta_{n-1} + s gives the line-map multipliers mu (roots of
    mu^2 - p mu - q), to compare with the Floquet multipliers; |g~| = max |mu|.

    **Returns:** `LineMap`.
    """
    t = np.asarray(tangent, float)
    t = t / np.linalg.norm(t)
    nrm = np.array([-t[1], t[0]])
    d = np.asarray(traj.r)[:, 1:] - np.asarray(c_star)[None, :]
    a = d @ t
    z = d @ nrm
    zeta = []
    for i in range(1, len(a) - 2):
        if a[i] < 0 <= a[i + 1] and abs(z[i]) < window:
            zeta.append(_cubic_root_and_value(a[i - 1 : i + 3], z[i - 1 : i + 3]))
        elif a[i] < 0 <= a[i + 1] and len(zeta) > 0:
            break
    zeta = np.asarray(zeta)
    if zeta.size < 6:
        raise ValueError(f"line_map found {zeta.size} crossings; need >= 6 (run longer)")
    A = np.stack([zeta[1:-1], zeta[:-2], np.ones(zeta.size - 2)], axis=1)
    (p, q, _), *_ = np.linalg.lstsq(A, zeta[2:], rcond=None)
    mu = np.roots([1.0, -p, -q])
    return LineMap(zeta=zeta, mu=mu, g_tilde=float(np.max(np.abs(mu))))
