"""What a flick run shows: deflection angles, trajectory, reorientation, balance, growth rate,
and the leading Floquet multiplier measured from a run (`section_hook_tangent`,
`run_multiplier`).

Angles (degrees), in body axes: `hook` = angle between the body axis (+x) and the tangent d3
at the hook's end (the paper's hook deflection theta, Fig 2); `flagellum` = angle between the
body axis and the flagellum's chord (hook end -> tip), less its value in the reference shape
(the chord of the tapered helix is not exactly on the axis). Reorientation: angle between the
body axis at ts[0] and at each saved time, in the lab.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..geometry import qmat
from ._dynamics import (
    body_forces,
    body_frame_rod,
    instantaneous,
    lab_rod,
    unpack,
)
from ._model import FlickSwimmer, body_level, contact_pairs
from ._simulate import FlickSolution

__all__ = [
    "deflection",
    "trajectory",
    "reorientation",
    "balance_residual",
    "hook_contact",
    "outside_model",
    "flick_event",
    "motor_rate",
    "envelope",
    "growth_rate",
    "onset",
    "section_hook_tangent",
    "RunMultiplier",
    "run_multiplier",
]


def _angle(u, v):
    c = np.sum(u * v, axis=-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1))
    return np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))


def _body_rod(model, v):
    _, _, psi, y, p = unpack(model, v)
    return body_frame_rod(model, psi, y, p)


def deflection(model: FlickSwimmer, sol: FlickSolution):
    """(hook angle (T,), flagellum angle (T,)) in degrees (module doc)."""
    nh = model.n_hook
    xs, qs = jax.vmap(lambda v: _body_rod(model, v))(jnp.asarray(sol.ys))
    xs, qs = np.asarray(xs), np.asarray(qs)
    d3 = np.asarray(qmat(jnp.asarray(qs[:, nh])))[..., :, 2]
    ex = np.array([1.0, 0.0, 0.0])
    hook = _angle(d3, ex[None])
    xr = np.asarray(model.rod.x_ref)
    ref = _angle((xr[-1] - xr[nh])[None], ex[None])[0]
    flag = _angle(xs[:, -1] - xs[:, nh], ex[None]) - ref
    return hook, np.maximum(flag, 0.0)


def trajectory(model: FlickSwimmer, sol: FlickSolution):
    """Lab positions (T, 3) m of the body centre, body axes (T, 3) and the rod (T, N+1, 3)."""
    out = jax.vmap(lambda v: lab_rod(model, v))(jnp.asarray(sol.ys))
    rod_x, _, xo, qb = (np.asarray(a) for a in out)
    axis = np.asarray(qmat(jnp.asarray(qb)))[..., :, 0]
    centre = xo - (float(model.body.a) + float(model.gap)) * axis
    return centre, axis, rod_x


def reorientation(model: FlickSwimmer, sol: FlickSolution):
    """Angle (T,) in degrees between the body axis at ts[0] and at each saved time."""
    _, axis, _ = trajectory(model, sol)
    return axis_turn(axis)


def axis_turn(axis):
    """Angle (T,) in degrees between the body axis (T, 3) at the first and at each time."""
    return _angle(axis, axis[:1])


def hook_contact(model: FlickSwimmer, v):
    """Whether the rod is still a rod: (curvature, clearance, wall) for one flat state v.

    `curvature` = smallest radius of curvature along the hook / the hook's radius: below 1
    the hook's inner side would be compressed to nothing (a kink). `clearance` = min over
    node pairs farther apart along the rod than pi x their larger radius (a semicircle of
    that radius) of distance / (r_i + r_j): below 1 the rod touches itself. `wall` = min
    over nodes of rho_k of `contact_energy` (the body inflated by the node's radius): below
    1 a node touches the body. With `contact_stiffness` > 0 contacts are repelled and
    clearance and wall stay near 1; without, values below 1 are outside the model.
    """
    x, q = _body_rod(model, jnp.asarray(v))
    return rod_contact(model, x, q)


def outside_model(model: FlickSwimmer, v) -> bool:
    """Whether the flat state v has left the model (`hook_contact`): a hook kinked tighter
    than its radius (curvature < 1) or contacts pressed in by more than half the radii
    (clearance < 0.5, wall < 0.9), where the steric penalty no longer holds."""
    curvature, clearance, wall = hook_contact(model, v)
    return curvature < 1.0 or clearance < 0.5 or wall < 0.9


def rod_contact(model: FlickSwimmer, x, q):
    """`hook_contact` for body-axes nodes x (N+1, 3) and frames q (N+1, 4)."""
    rod = model.rod
    _, kap = rod.strains(x, q)
    nh = model.n_hook
    bend = jnp.hypot(kap[:nh, 0] - rod.omega0[:nh, 0], kap[:nh, 1] - rod.omega0[:nh, 1])
    curvature = 1.0 / (jnp.max(bend) * rod.radius[0] + 1e-300)
    s, r, far = contact_pairs(model)
    d = jnp.linalg.norm(x[:, None] - x[None, :], axis=-1) / (r[:, None] + r[None, :])
    clearance = jnp.min(jnp.where(far, d, jnp.inf))
    wall = jnp.min(jnp.where(s > 2 * r, body_level(model, x, r), jnp.inf))
    return float(curvature), float(clearance), float(wall)


@eqx.filter_jit
def _motor_rates(model, ts, ys):
    return jax.lax.map(lambda tv: instantaneous(model, tv[0], tv[1]).psi_dot, (ts, ys))


def motor_rate(model: FlickSwimmer, sol: FlickSolution):
    """Motor rate psi_dot (T,) in rad/s, relative to the body, at the saved states
    (`instantaneous`, with its caveat at saved states; the mean rate over a window is the
    motor angle turned, `unpack`'s psi, over the time)."""
    return np.asarray(_motor_rates(model, jnp.asarray(sol.ts), jnp.asarray(sol.ys)))


def flick_event(ts, flagellum_angle, reorientation, threshold: float = 60.0):
    """First time (s) the flagellum deflection reaches `threshold` degrees (the flick
    criterion used here) and the body's reorientation (deg) then; (nan, nan) when it never does."""
    hit = np.flatnonzero(np.asarray(flagellum_angle) >= threshold)
    if hit.size == 0:
        return float("nan"), float("nan")
    return float(np.asarray(ts)[hit[0]]), float(np.asarray(reorientation)[hit[0]])


def balance_residual(model: FlickSwimmer, t, v):
    """Total force and torque on the fluid (body + rod) relative to their scales (2,).

    Scales: the magnitudes of the body's total force and of the motor torque. Both must
    vanish for the free swimmer (the equations impose it; this recomputes it from the
    body point forces and the rod loads independently of the solve).
    """
    st = instantaneous(model, jnp.asarray(t), jnp.asarray(v))
    return np.asarray(_balance(model, st))


@eqx.filter_jit
def _balance(model, st):
    f = body_forces(model, st.x, st.xi, st.loads)
    pts = model.body_points
    lo = st.loads
    force = jnp.sum(f, 0) + jnp.sum(lo[:, :3], 0)
    torque = (
        jnp.sum(jnp.cross(pts, f), 0)
        + jnp.sum(lo[:, 3:], 0)
        + jnp.sum(jnp.cross(st.x, lo[:, :3]), 0)
    )
    fscale = jnp.linalg.norm(jnp.sum(jnp.abs(f), 0))
    return jnp.stack(
        [jnp.linalg.norm(force) / fscale, jnp.linalg.norm(torque) / jnp.abs(model.motor_torque)]
    )


def envelope(ts, angle, window: float = 1e-3):
    """Maximum of `angle` in consecutive windows of `window` s (about one revolution): the
    amplitude of the oscillating hook deflection. **Returns:** (window starts (W,), maxima (W,))."""
    ts, angle = np.asarray(ts, float), np.asarray(angle, float)
    starts = np.arange(ts[0], ts[-1] - 0.5 * window, window)
    return starts, np.array([np.max(angle[(ts >= a) & (ts < a + window)]) for a in starts])


def growth_rate(ts, angle, *, window: float = 1e-3, skip: float = 2e-3):
    """Growth rate (1/s) of the deflection amplitude: least-squares slope of log(envelope)
    against time over the windows after `skip` (the start-up transient). > 0: the orbit is
    unstable (the hook deflection grows, a flick starts); < 0: it relaxes onto an orbit."""
    starts, env = envelope(ts, angle, window)
    keep = starts >= skip
    if keep.sum() < 3:
        raise ValueError(
            f"growth_rate: only {int(keep.sum())} windows after skip = {skip} s; run longer"
        )
    return float(np.polyfit(starts[keep], np.log(env[keep]), 1)[0])


def onset(k_h, rates):
    """The k_H where the growth rate changes sign (linear interpolation between the bracketing
    values; NaN when no sign change). **Arguments:** `k_h` (K,), `rates` (K,)."""
    order = np.argsort(k_h)
    k, r = np.asarray(k_h, float)[order], np.asarray(rates, float)[order]
    for i in range(len(k) - 1):
        if r[i] > 0 >= r[i + 1]:
            return float(k[i] + (k[i + 1] - k[i]) * r[i] / (r[i] - r[i + 1]))
    return float("nan")


def section_hook_tangent(model: FlickSwimmer, sol: FlickSolution):
    """The hook's end tangent at the sections psi = 2 pi n of a run (the return map's section).

    The tangent d3 of the frame at the hook's end, in the motor frame (`unpack`'s p), at each
    saved state; linearly interpolated in psi to every multiple of 2 pi the run crosses
    (n >= 1). Save densely (tens of states per revolution): the interpolation error is
    O(dpsi^2) times the tangent's variation within one revolution, which in the motor frame
    comes only from the body mesh breaking the body's axial symmetry.
    **Returns:** `(times (K,) s, tangents (K, 3))` at the K crossings.
    """
    ys = np.asarray(sol.ys)
    psi = ys[:, 7]
    if np.any(np.diff(psi) <= 0):
        raise ValueError(
            "section_hook_tangent needs a forward run: the motor angle must increase between "
            "saved states (save more densely, or the motor is reversed)"
        )
    p = np.asarray(jax.vmap(lambda v: unpack(model, v)[4][model.n_hook - 1])(jnp.asarray(ys)))
    d3 = np.asarray(qmat(jnp.asarray(p)))[:, :, 2]
    marks = 2 * np.pi * np.arange(1, int(np.floor(psi[-1] / (2 * np.pi))) + 1)
    marks = marks[marks > psi[0]]
    i = np.searchsorted(psi, marks) - 1
    w = ((marks - psi[i]) / (psi[i + 1] - psi[i]))[:, None]
    ts = np.asarray(sol.ts)
    return ts[i] + w[:, 0] * (ts[i + 1] - ts[i]), (1 - w) * d3[i] + w * d3[i + 1]


class RunMultiplier(NamedTuple):
    """The leading multiplier of a run's section sequence (`run_multiplier`).

    **Attributes:** `multiplier` (complex; the larger-modulus root of the fitted recurrence),
    `growth_rate` (1/s, log|multiplier| / period: > 0 the orbit is unstable), `angle` (rad
    per revolution, |arg multiplier|), `period` (s, mean time between sections), `residual`
    (rms misfit of the recurrence / rms of the fluctuation), `sections` (number used).
    """

    multiplier: complex
    growth_rate: float
    angle: float
    period: float
    residual: float
    sections: int


def run_multiplier(times, samples, *, skip: int = 0) -> RunMultiplier:
    """Leading multiplier of a sequence sampled once per revolution, by least squares.

    Near a periodic orbit whose leading multipliers are one complex pair (or one real
    multiplier; the faster modes decayed), any linear observable x_n at the n-th section
    obeys x_{n+2} = a x_{n+1} + b x_n + c (c: the orbit's value x* times 1 - a - b); a, b
    (shared by the components) and one c per component come from one least-squares fit, and
    the multipliers are the roots of z^2 - a z - b. Independent of the Floquet machinery:
    applied to `simulate` runs it checks `floquet` and `critical_kh` by direct integration.

    **Arguments:** `times` (K,) s of the sections, `samples` (K,) or (K, c) observables there
    (e.g. `section_hook_tangent`'s y, z components), `skip` (sections dropped at the start:
    the transient of the faster modes).
    **Returns:** `RunMultiplier`.
    """
    x = np.asarray(samples, float)
    x = x[:, None] if x.ndim == 1 else x
    t = np.asarray(times, float)
    if int(skip) < 0:
        raise ValueError(f"skip = {skip} is invalid: need >= 0")
    x, t = x[int(skip) :], t[int(skip) :]
    k, c = x.shape
    if k < 5 + c or t.shape[0] != k:
        raise ValueError(
            f"run_multiplier: {k} sections after skip = {skip} (need >= {5 + c}) and as many "
            "times as samples; run longer"
        )
    n = k - 2
    rows = np.zeros((n * c, 2 + c))
    for j in range(c):
        rows[j * n : (j + 1) * n, 0] = x[1:-1, j]
        rows[j * n : (j + 1) * n, 1] = x[:-2, j]
        rows[j * n : (j + 1) * n, 2 + j] = 1.0
    rhs = x[2:].T.reshape(-1)
    coef, *_ = np.linalg.lstsq(rows, rhs, rcond=None)
    a, b = coef[:2]
    roots = np.roots([1.0, -a, -b]).astype(complex)
    lead = complex(roots[np.argmax(np.abs(roots))])
    fluct = x - x.mean(axis=0)
    resid = np.sqrt(np.mean((rows @ coef - rhs) ** 2) / np.mean(fluct**2))
    period = float(np.mean(np.diff(t)))
    return RunMultiplier(
        lead,
        float(np.log(abs(lead)) / period),
        float(abs(np.angle(lead))),
        period,
        float(resid),
        int(k),
    )
