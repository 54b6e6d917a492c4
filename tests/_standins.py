"""Test-only stand-ins for the resistance matrices and the exact hook map (used by test_swim*,
test_stability*).

They are independent, closed-form or self-integrated references:

- `spheroid_pole_resistance`: Oberbeck / Chwang & Wu prolate-spheroid resistance (REFERENCES.md)
  at the centre, shifted to the pole at the origin (body centre at (-a, 0, 0)).
- `helix_rft_resistance`: resistive-force theory (Gray-Hancock coefficients, REFERENCES.md)
  6 x 6 of the tapered helix centreline (Higdon taper), integrated here by Gauss-Legendre
  quadrature, about the origin, handedness chosen so that rotation about +x pushes the fluid
  toward +x (the cell toward -x).
- `exact_perpendicular_torque`: inverse of the exact hook map for F = 0, GJ = EI
  (d3 = exp([M0]_x) x with M0 = (motor_sign x + m)/k_h), by Newton from the small-tilt guess.

Conventions: [F; T] = R [U; Omega], F and T exerted on the fluid (R positive definite).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)


def hat(v):
    v = jnp.asarray(v)
    z = jnp.zeros_like(v[0])
    return jnp.array([[z, -v[2], v[1]], [v[2], z, -v[0]], [-v[1], v[0], z]])


def spheroid_center_coefficients(a, b, mu):
    """(F_par, F_perp, T_par, T_perp) of a prolate spheroid, semi-axes a > b (Chwang & Wu)."""
    e = jnp.sqrt(1 - b**2 / a**2)
    L = jnp.log((1 + e) / (1 - e))
    fpar = 16 * jnp.pi * mu * a * e**3 / ((1 + e**2) * L - 2 * e)
    fperp = 32 * jnp.pi * mu * a * e**3 / (2 * e + (3 * e**2 - 1) * L)
    tpar = 32 * jnp.pi * mu * a * b**2 * e**3 / (3 * (2 * e - (1 - e**2) * L))
    tperp = 32 * jnp.pi * mu * a**3 * e**3 * (2 - e**2) / (3 * ((1 + e**2) * L - 2 * e))
    return fpar, fperp, tpar, tperp


def shift_resistance(K, C, d):
    """6x6 about point p of a body whose centre sits at p + d with centre blocks K, C."""
    H = hat(d)
    top = jnp.concatenate([K, -K @ H], axis=1)
    bot = jnp.concatenate([H @ K, C - H @ K @ H], axis=1)
    return jnp.concatenate([top, bot], axis=0)


def spheroid_pole_resistance(length=3.2e-6, width=1.2e-6, mu=1e-3):
    """6x6 resistance of the prolate body about its +x pole (the origin), body on -x side."""
    a, b = length / 2, width / 2
    fpar, fperp, tpar, tperp = spheroid_center_coefficients(a, b, mu)
    K = jnp.diag(jnp.array([fpar, fperp, fperp]))
    C = jnp.diag(jnp.array([tpar, tperp, tperp]))
    return shift_resistance(K, C, jnp.array([-a, 0.0, 0.0]))


def _helix_axial_extent(pitch, radius, length, taper, n=4000):
    """Axial extent X whose tapered centreline has contour length `length` (numpy bisection)."""
    k = 2 * np.pi / pitch
    kE = taper * k

    def contour(X):
        s = np.linspace(0, X, n)
        amp = radius * (1 - np.exp(-(kE**2) * s**2))
        damp = radius * 2 * kE**2 * s * np.exp(-(kE**2) * s**2)
        dy = damp * np.cos(k * s) - amp * k * np.sin(k * s)
        dz = damp * np.sin(k * s) + amp * k * np.cos(k * s)
        return np.trapezoid(np.sqrt(1 + dy**2 + dz**2), s)

    lo, hi = 0.1 * length, length
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if contour(mid) < length else (lo, mid)
    return 0.5 * (lo + hi)


def helix_centreline(pitch, radius, extent, taper, s, hand=1.0):
    """Tapered helix centreline points and d/ds at axial coordinates s (arrays (n, 3))."""
    k = 2 * jnp.pi / pitch
    kE = taper * k
    g = jnp.exp(-(kE**2) * s**2)
    amp = radius * (1 - g)
    damp = radius * 2 * kE**2 * s * g
    x = jnp.stack([s, amp * jnp.cos(k * s), hand * amp * jnp.sin(k * s)], axis=-1)
    dx = jnp.stack(
        [
            jnp.ones_like(s),
            damp * jnp.cos(k * s) - amp * k * jnp.sin(k * s),
            hand * (damp * jnp.sin(k * s) + amp * k * jnp.cos(k * s)),
        ],
        axis=-1,
    )
    return x, dx


def helix_rft_resistance(
    pitch=1.49e-6,
    filament_radius=0.016e-6,
    radius=0.14e-6,
    length=4.59e-6,
    taper=1.0,
    mu=1e-3,
    n=400,
    hand=None,
):
    """RFT 6x6 of the tapered helix about the origin, own frame; also returns the tip point.

    Returns (R (6, 6), tip (3,), hand). Gray-Hancock xi_par = 2 pi mu / (ln(2P/r) - 1/2),
    xi_perp = 2 xi_par, plus the filament's own spin drag 4 pi mu r^2 per length.
    """
    extent = _helix_axial_extent(float(pitch), float(radius), float(length), float(taper))
    xg, wg = np.polynomial.legendre.leggauss(n)
    s = jnp.asarray(0.5 * extent * (xg + 1))
    w = jnp.asarray(0.5 * extent * wg)
    xi_par = 2 * jnp.pi * mu / (jnp.log(2 * pitch / filament_radius) - 0.5)
    xi_perp = 2 * xi_par
    xi_rot = 4 * jnp.pi * mu * filament_radius**2

    def assemble(h):
        x, dx = helix_centreline(pitch, radius, extent, taper, s, hand=h)
        speed = jnp.linalg.norm(dx, axis=-1)
        t = dx / speed[:, None]

        def one(xk, tk):
            tt = jnp.outer(tk, tk)
            G = xi_par * tt + xi_perp * (jnp.eye(3) - tt)
            H = hat(xk)
            top = jnp.concatenate([G, -G @ H], axis=1)
            bot = jnp.concatenate([H @ G, -H @ G @ H + xi_rot * tt], axis=1)
            return jnp.concatenate([top, bot], axis=0)

        blocks = jax.vmap(one)(x, t)
        return jnp.einsum("k,kij->ij", w * speed, blocks), x[-1]

    if hand is None:
        R, tip = assemble(1.0)
        hand = 1.0 if float(R[0, 3]) > 0 else -1.0
    R, tip = assemble(hand)
    return R, tip, hand


def exact_perpendicular_torque(k_h, r, motor_sign=-1.0, iters=30):
    """Perpendicular torque m (3,), m.x = 0, in units of |M_M|, with exp([M0]_x) x = r.

    M0 = (motor_sign x + m) / k_h (nondimensional hook torque on the body, F = 0, GJ = EI).
    Newton on the (y, z) components from the small-tilt guess.
    """
    from jax.scipy.linalg import expm

    ex = jnp.array([1.0, 0.0, 0.0])

    def end(myz):
        m0 = jnp.array([motor_sign, myz[0], myz[1]]) / k_h
        return expm(hat(m0)) @ ex

    def resid(myz):
        return end(myz)[1:] - r[1:]

    psi = 1.0 / k_h
    th = jnp.arccos(jnp.clip(r[0], -1, 1))
    ph = jnp.arctan2(r[2], r[1])
    m = th / (2 * jnp.sin(psi / 2))
    ang = ph + motor_sign * (-psi / 2) + jnp.pi / 2
    y = m * jnp.array([jnp.cos(ang), jnp.sin(ang)])
    for _ in range(iters):
        J = jax.jacfwd(resid)(y)
        y = y - jnp.linalg.solve(J, resid(y))
    return jnp.array([0.0, y[0], y[1]])
