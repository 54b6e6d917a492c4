"""Rigid-body resistance matrices from regularized Stokeslets, rigid-body solves, closed forms.

Convention: [F; T] = R [U; Omega] where U is the velocity of the reference point `center`,
Omega the angular velocity, and F, T the force and torque (about `center`) that the body exerts
on the fluid (equivalently, minus the hydrodynamic force/torque on the body). R is symmetric
positive definite (Happel & Brenner 1965, ch. 5).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range, check_shape, is_concrete
from ..geometry import cross_matrix
from ._assembly import _assemble, _solve, check_points

__all__ = [
    "rigid_modes",
    "rigid_node_modes",
    "dense_resistance",
    "spheroid_coefficients",
    "resistance",
    "rigid_forces",
    "rigid_velocities",
    "shift_resistance",
    "spheroid_resistance",
    "sphere_resistance",
]


def rigid_modes(points, center):
    """K (3N, 6) with u = K [U; Omega], u_i = U + Omega x (x_i - center); K^T f = [F; T]."""
    d = points - center
    blocks = jax.vmap(lambda di: jnp.concatenate([jnp.eye(3), -cross_matrix(di)], axis=1))(d)
    return blocks.reshape(-1, 6)


def rigid_node_modes(points, center):
    """K (6N, 6) for points that also rotate (rod nodes): [u_i; w_i] = K_i [U; Omega] with
    u_i = U + Omega x (x_i - center), w_i = Omega; K^T [g; m] = total [F; T] about center."""
    d = points - center
    top = jax.vmap(lambda di: jnp.concatenate([jnp.eye(3), -cross_matrix(di)], axis=1))(d)
    bot = jnp.broadcast_to(jnp.concatenate([jnp.zeros((3, 3)), jnp.eye(3)], 1), top.shape)
    return jnp.concatenate([top, bot], axis=1).reshape(-1, 6)


@jax.custom_jvp
def dense_resistance(points, eps, viscosity):
    """6 x 6 resistance about the origin of a Stokeslet point cloud (dense LU, no input checks),
    with an O(N^2) forward-mode derivative.

    R = mu K^T G^-1 K (G the dense Stokeslet matrix of `assemble`, K = `rigid_modes` about the
    origin), symmetrized; the same matrix as `resistance(points, eps, viscosity)`. Its
    derivative, dR = dK^T X + X^T dK - X^T dG X / mu + (dmu / mu) R with X = mu G^-1 K, reuses
    the primal factorization: dG and dK are exact forward-mode derivatives of the assembly and
    the rigid modes; differentiating through the LU factorization instead costs O(N^3) per
    tangent.

    **Arguments:** `points` (N, 3) m, `eps` (N,) m, `viscosity` (Pa s); all traced.
    **Returns:** R (6, 6), [F; T] = R [U; Omega], F, T on the fluid.
    """
    return _dense_resistance_primal(points, eps, viscosity)[0]


def _dense_resistance_primal(points, eps, viscosity):
    K = rigid_modes(points, jnp.zeros(3))
    lu = jax.scipy.linalg.lu_factor(_assemble(points, eps))
    X = jax.scipy.linalg.lu_solve(lu, viscosity * K)
    R = K.T @ X
    return 0.5 * (R + R.T), X


@dense_resistance.defjvp
def _dense_resistance_jvp(primals, tangents):
    points, eps, mu = primals
    dp, de, dmu = tangents
    R, X = _dense_resistance_primal(points, eps, mu)
    _, dG = jax.jvp(_assemble, (points, eps), (dp, de))
    _, dK = jax.jvp(lambda x: rigid_modes(x, jnp.zeros(3)), (points,), (dp,))
    dR = dK.T @ X + X.T @ dK - X.T @ (dG @ X) / mu + (dmu / mu) * R
    return R, 0.5 * (dR + dR.T)


@functools.partial(jax.jit, static_argnames=("method",))
def _resistance(points, eps, viscosity, center, method):
    k = rigid_modes(points, center)
    f = _solve(points, eps, viscosity * k, method, 1e-12, 256, 60, 2000)
    r = k.T @ f
    return 0.5 * (r + r.T)


def _check_common(points, eps, viscosity, center):
    eps = check_points(points, eps)
    check_range("viscosity", viscosity, unit="Pa s")
    center = jnp.zeros(3) if center is None else jnp.asarray(center, dtype=float)
    check_shape("center", center, (3,))
    return eps, center


def resistance(points, eps, viscosity, center=None, *, method="dense"):
    """6 x 6 rigid-body resistance matrix of a surface point cloud, about `center`.

    Solves G f = mu K for the six rigid modes and returns R = K^T f, symmetrized (the
    asymmetric part is round-off: G is symmetric).

    **Arguments:** `points` (N, 3) m, `eps` (scalar or (N,), m), `viscosity` (Pa s),
    `center` ((3,), default origin), `method` ("dense" or "gmres").

    **Returns:** R (6, 6): [F; T] = R [U; Omega], F, T exerted on the fluid, T about `center`.
    Entries in N s/m (FU), N s (FO, TU), N m s (TO). Differentiable in every input.
    """
    eps, center = _check_common(points, eps, viscosity, center)
    return _resistance(jnp.asarray(points, dtype=float), eps, viscosity, center, method)


def rigid_forces(
    points, eps, viscosity, velocity, angular_velocity, center=None, *, method="dense"
):
    """Point forces (N, 3) on the fluid for a rigid motion (U, Omega) about `center`."""
    eps, center = _check_common(points, eps, viscosity, center)
    pts = jnp.asarray(points, dtype=float)
    v = jnp.concatenate([jnp.asarray(velocity, float), jnp.asarray(angular_velocity, float)])
    rhs = viscosity * rigid_modes(pts, center) @ v
    return _solve(pts, eps, rhs, method, 1e-12, 256, 60, 2000).reshape(-1, 3)


def rigid_velocities(r, force, torque):
    """Mobility solve: the (U, Omega) with R [U; Omega] = [F; T], for a 6 x 6 resistance R."""
    v = jnp.linalg.solve(r, jnp.concatenate([jnp.asarray(force), jnp.asarray(torque)]))
    return v[:3], v[3:]


def shift_resistance(r, from_point, to_point):
    """Resistance matrix about `to_point` from one about `from_point` (both (3,)).

    With d = from - to: U_from = U_to - [d]x Omega and T_to = T_from + d x F, so
    R_to = P^T R_from P, P = [[I, -[d]x], [0, I]] (Happel & Brenner 1965, §5.4).
    """
    d = jnp.asarray(from_point, dtype=float) - jnp.asarray(to_point, dtype=float)
    p = jnp.block([[jnp.eye(3), -cross_matrix(d)], [jnp.zeros((3, 3)), jnp.eye(3)]])
    return p.T @ r @ p


def sphere_resistance(radius, viscosity):
    """diag(6 pi mu a (x3), 8 pi mu a^3 (x3)) about the sphere's centre (Stokes 1851)."""
    t = 6 * jnp.pi * viscosity * radius
    o = 8 * jnp.pi * viscosity * radius**3
    return jnp.diag(jnp.stack([t, t, t, o, o, o]))


def spheroid_coefficients(a, b, mu):
    """(F_par, F_perp, T_par, T_perp) of a prolate spheroid (Oberbeck 1876; Chwang & Wu 1975):
    translational (N s/m) and rotational (N m s) drag along and across the axis, semi-axes a >= b.

    e = sqrt(1 - b^2/a^2), L = ln((1+e)/(1-e)) (docs/references.md, "Closed-form checks"). For
    e < 1e-3 the sphere limit with its first correction is used (the formulas cancel there).
    """
    e2 = 1 - (b / a) ** 2
    small = e2 < 1e-6
    e = jnp.sqrt(jnp.where(small, 0.25, e2))
    ell = jnp.log((1 + e) / (1 - e))
    f_par = 16 * jnp.pi * mu * a * e**3 / ((1 + e**2) * ell - 2 * e)
    f_perp = 32 * jnp.pi * mu * a * e**3 / (2 * e + (3 * e**2 - 1) * ell)
    t_par = 32 * jnp.pi * mu * a * b**2 * e**3 / (3 * (2 * e - (1 - e**2) * ell))
    t_perp = 32 * jnp.pi * mu * a**3 * e**3 * (2 - e**2) / (3 * ((1 + e**2) * ell - 2 * e))
    r = jnp.sqrt(a * b)  # near-sphere: drag of the sphere of the same (a b) scale
    sph = (6 * jnp.pi * mu * r, 6 * jnp.pi * mu * r, 8 * jnp.pi * mu * r**3, 8 * jnp.pi * mu * r**3)
    return tuple(jnp.where(small, s, v) for s, v in zip(sph, (f_par, f_perp, t_par, t_perp)))


def spheroid_resistance(body, fluid, about=None, *, gap=None):
    """Exact 6 x 6 resistance of the prolate-spheroid cell body (Oberbeck; Chwang & Wu 1975).

    **Arguments:** `body` (`CellBody`), `fluid` (`Fluid`), `about`: the reference point (3,) in
    the swimmer frame, where the body centre is `mesh.body_center(body, gap)` =
    (-a - gap, 0, 0); default the attachment point (origin); the string "center" gives the
    matrix about the body centre. `gap` defaults to `mesh.DEFAULT_GAP` (the hook length).

    **Returns:** R (6, 6) with [F; T] = R [U; Omega] about `about` (body frame, axis x).
    Differentiable in body and fluid parameters.
    """
    from .. import mesh

    gap = mesh.DEFAULT_GAP if gap is None else gap
    if is_concrete(gap):
        check_range("gap", gap, low_inclusive=True, unit="m")
    fp, fn, tp, tn = spheroid_coefficients(body.a, body.b, fluid.viscosity)
    rc = jnp.diag(jnp.stack([fp, fn, fn, tp, tn, tn]))
    if isinstance(about, str):
        if about != "center":
            raise ValueError(f"about = {about!r} is invalid: a point (3,) or 'center'")
        return rc
    about = jnp.zeros(3) if about is None else jnp.asarray(about, dtype=float)
    check_shape("about", about, (3,))
    return shift_resistance(rc, mesh.body_center(body, gap), about)


def is_spd(r, rtol=1e-10) -> bool:
    """True when `r` is symmetric (to rtol) and its eigenvalues are all positive (NumPy)."""
    r = np.asarray(r)
    sym = np.max(np.abs(r - r.T)) <= rtol * np.max(np.abs(r))
    return bool(sym and np.all(np.linalg.eigvalsh(0.5 * (r + r.T)) > 0))
