"""The 1D resistive-force model of Son, Guasto & Stocker (2013) for hook loads (Fig 1 open symbols).

Helix of pitch P, helix radius R, filament radius r and contour length L, pitch angle
psi = atan(2 pi R / P). Along the axis (docs/references.md, "1D model of Son et al."):

    F = -A U + B omega,  T = B U - D omega           (force/torque of the fluid on the helix)
    A = (xi_par cos^2 psi + xi_perp sin^2 psi) L
    B = (xi_perp - xi_par) R sin psi cos psi L
    D = (xi_par sin^2 psi + xi_perp cos^2 psi) R^2 L

with Gray & Hancock (1955) coefficients xi_par = 2 pi mu / (ln(2P/r) - 1/2), xi_perp = 2 xi_par,
or Lighthill (1976) xi_par = 2 pi mu / ln(0.18 P / r), xi_perp = 4 pi mu / (ln(0.18 P/r) + 1/2).
The body translates with drag zeta_b (Oberbeck's prolate-spheroid F_par); force balance gives
U = B omega / (A + zeta_b). The hook force is the body drag, F_x = zeta_b U (compression), the
hook torque M_x = D omega - B U (= -M_M), omega the flagellum's rotation rate in the lab frame.

In the package frame (`jaxflick.mesh`: left-handed helix along +x, forward swimming toward -x)
the same model is the 6 x 6 matrix with R_xx = A, R_x,Ox = R_Ox,x = B, R_Ox,Ox = D (force on the
fluid positive along +x for a spin about +x); `centreline_resistance` gives the full local-drag
6 x 6 of the actual tapered helix for order checks of the Stokeslet matrices.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from . import geometry
from ._validate import check_range
from .stokes import spheroid_coefficients

__all__ = [
    "HelixResistance",
    "RFTLoads",
    "drag_coefficients",
    "helix_resistance",
    "centreline_resistance",
    "loads_at_speed",
]

_COEFFICIENTS = ("gray-hancock", "lighthill")


class HelixResistance(NamedTuple):
    """Coefficients of the 1D model (`helix_resistance`), SI.

    **Attributes:** `A` (N s/m), `B` (N s), `D` (N m s) of F = -A U + B omega,
    T = B U - D omega; `psi` the pitch angle (rad); `xi_par`, `xi_perp` the drag coefficients
    per length (N s/m^2).
    """

    A: jnp.ndarray
    B: jnp.ndarray
    D: jnp.ndarray
    psi: jnp.ndarray
    xi_par: jnp.ndarray
    xi_perp: jnp.ndarray


class RFTLoads(NamedTuple):
    """Forward run of the 1D model at a given speed (`loads_at_speed`), SI.

    **Attributes:** `F_x` (N, hook compression = zeta_b U); `M_x` (N m, = -M_M, D omega - B U);
    `omega` (rad/s, flagellum in the lab frame, U (A + zeta_b) / B); `body_angular_velocity`
    (rad/s, -M_x / T_par: the counter-rotation); `motor_rate` (rad/s, omega + |body rate|);
    `zeta_b` (N s/m, body drag); `A`, `B`, `D` as `HelixResistance`.
    """

    F_x: jnp.ndarray
    M_x: jnp.ndarray
    omega: jnp.ndarray
    body_angular_velocity: jnp.ndarray
    motor_rate: jnp.ndarray
    zeta_b: jnp.ndarray
    A: jnp.ndarray
    B: jnp.ndarray
    D: jnp.ndarray


def _check_coefficients(coefficients):
    if coefficients not in _COEFFICIENTS:
        raise ValueError(
            f"coefficients = {coefficients!r} is invalid: it must be one of {_COEFFICIENTS}"
        )


def drag_coefficients(flagellum, fluid, coefficients="gray-hancock"):
    """(xi_par, xi_perp) in N s / m^2 per unit length (Gray-Hancock 1955 or Lighthill 1976)."""
    _check_coefficients(coefficients)
    mu, p, r = fluid.viscosity, flagellum.pitch, flagellum.filament_radius
    if coefficients == "gray-hancock":
        xi_par = 2 * jnp.pi * mu / (jnp.log(2 * p / r) - 0.5)
        return xi_par, 2 * xi_par
    lg = jnp.log(0.18 * p / r)
    return 2 * jnp.pi * mu / lg, 4 * jnp.pi * mu / (lg + 0.5)


def helix_resistance(flagellum, fluid, coefficients="gray-hancock"):
    """The 1D model's A (N s/m), B (N s) and D (N m s) for the helix of `flagellum` (Son et al.).

    **Arguments:** `flagellum`, `fluid`, `coefficients` ("gray-hancock" or "lighthill").

    **Returns:** `HelixResistance`. Uses the untapered helix with the full contour length L (as
    the 1D model does).
    """
    _check_coefficients(coefficients)
    xi_par, xi_perp = drag_coefficients(flagellum, fluid, coefficients)
    R, L = flagellum.helix_radius, flagellum.length
    psi = jnp.arctan(2 * jnp.pi * R / flagellum.pitch)
    c, s = jnp.cos(psi), jnp.sin(psi)
    return HelixResistance(
        A=(xi_par * c**2 + xi_perp * s**2) * L,
        B=(xi_perp - xi_par) * R * s * c * L,
        D=(xi_par * s**2 + xi_perp * c**2) * R**2 * L,
        psi=psi,
        xi_par=xi_par,
        xi_perp=xi_perp,
    )


def centreline_resistance(flagellum, fluid, coefficients="gray-hancock", *, n=400, spin_drag=False):
    """6 x 6 local-drag (RFT) resistance of the tapered helix about the origin (package frame).

    f(s) = G u(s), G = xi_par t t^T + xi_perp (I - t t^T), integrated along the centreline of
    `geometry.helix_centreline` by the trapezoid rule in arclength:
    R = int [[G, -G [x]_x], [[x]_x G, -[x]_x G [x]_x + xi_rot t t^T]] ds, with the filament's
    spin drag xi_rot = 4 pi mu r^2 per length when `spin_drag` (else 0). No hydrodynamic
    interaction along the filament: a cheap, differentiable stand-in for
    `stokes.flagellum_resistance` (docs/references.md, "1D model of Son et al.").

    **Arguments:** `flagellum`, `fluid`, `coefficients` ("gray-hancock" or "lighthill"),
    `n` quadrature points (static, >= 16), `spin_drag` (static bool).

    **Returns:** R (6, 6), [F; T] = R [U; Omega], F, T on the fluid.
    """
    _check_coefficients(coefficients)
    if int(n) < 16:
        raise ValueError(f"n = {n!r} is invalid: the RFT quadrature needs n >= 16 points")
    n = int(n)
    xi_par, xi_perp = drag_coefficients(flagellum, fluid, coefficients)
    xi_rot = 4 * jnp.pi * fluid.viscosity * flagellum.filament_radius**2 if spin_drag else 0.0
    pts, tan, s = geometry.helix_centreline(flagellum, n)
    w = jnp.full((n,), flagellum.length / (n - 1)).at[0].multiply(0.5).at[-1].multiply(0.5)

    def local(x, t, wi):
        tt = jnp.outer(t, t)
        c = xi_par * tt + xi_perp * (jnp.eye(3) - tt)
        k = jnp.concatenate([jnp.eye(3), -geometry.cross_matrix(x)], axis=1)  # (3, 6)
        spin = jnp.zeros((6, 6)).at[3:, 3:].set(xi_rot * tt)
        return wi * (k.T @ c @ k + spin)

    return jnp.sum(jax.vmap(local)(pts, tan, w), axis=0)


def loads_at_speed(body, flagellum, fluid, speed, coefficients="gray-hancock"):
    """Hook force and torque of the 1D model at swimming `speed` (m/s) (Son et al. 2013).

    **Arguments:** `body` (`CellBody`; drag zeta_b = Oberbeck F_par), `flagellum`, `fluid`,
    `speed` (m/s > 0), `coefficients` ("gray-hancock" or "lighthill").

    **Returns:** `RFTLoads`.
    """
    check_range("speed", speed, unit="m/s")
    h = helix_resistance(flagellum, fluid, coefficients)
    zeta_b, _, t_par, _ = spheroid_coefficients(body.a, body.b, fluid.viscosity)
    omega = speed * (h.A + zeta_b) / h.B
    m_x = h.D * omega - h.B * speed
    body_rate = -m_x / t_par
    return RFTLoads(
        F_x=zeta_b * speed,
        M_x=m_x,
        omega=omega,
        body_angular_velocity=body_rate,
        motor_rate=omega - body_rate,
        zeta_b=zeta_b,
        A=h.A,
        B=h.B,
        D=h.D,
    )
