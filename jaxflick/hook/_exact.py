"""Exact hook map for F_0 = 0 and GJ = EI, and its inverse (docs/references.md, "Hook").

With F = 0 and Gamma = 1, Eq 2 gives M' = 0 and Eq 1 gives kappa = M (lab frame, in units
of 1/L_H), so every frame vector turns about the fixed axis M0/|M0| at the constant rate
|M0|: d3(L_H) = Rot(M0/|M0|, |M0|) x, with the nondimensional moment
M0 = (motor_sign x + m_y y + m_z z)/k_h, |M0| = sqrt(1 + m_y^2 + m_z^2)/k_h > 0.

`exact_bending_torque` inverts this map: the perpendicular torque (m_y, m_z), in units of
|M_M|, that puts d3(L_H) along a given unit vector r, found by a 2-D Newton root find
(optimistix) with implicit differentiation.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._validate import check_finite, is_concrete
from ._checks import check_k_h, check_m, check_motor_sign


def _rotate_x(axis_vec):
    """Rodrigues rotation of x about axis_vec/|axis_vec| by |axis_vec| (|axis_vec| > 0)."""
    psi = jnp.sqrt(jnp.sum(axis_vec**2))
    n = axis_vec / psi
    x = jnp.array([1.0, 0.0, 0.0])
    return x * jnp.cos(psi) + jnp.cross(n, x) * jnp.sin(psi) + n * n[0] * (1.0 - jnp.cos(psi))


def _direction_one(k_h, mv, motor_sign):
    M0 = jnp.stack([motor_sign, mv[0], mv[1]]) / k_h
    return _rotate_x(M0)


def _m_vector(m):
    m = jnp.asarray(m, dtype=jnp.float64)
    if m.ndim == 0:
        return jnp.stack([jnp.zeros_like(m), m])
    return m


@jax.jit
def _exact_direction_jit(k_h, mv, motor_sign):
    batch = jnp.broadcast_shapes(k_h.shape, mv.shape[:-1], motor_sign.shape)
    k = jnp.broadcast_to(k_h, batch).reshape(-1)
    s = jnp.broadcast_to(motor_sign, batch).reshape(-1)
    v = jnp.broadcast_to(mv, batch + (2,)).reshape(-1, 2)
    return jax.vmap(_direction_one)(k, v, s).reshape(batch + (3,))


def exact_end_direction(k_h, m, motor_sign=1.0):
    """Exact end tangent d3(L_H) of the hook for F_0 = 0, GJ = EI (docs/references.md).

    d3(L_H) = Rot(M0/|M0|, |M0|) x with M0 = (motor_sign x + m_y y + m_z z)/k_h
    (nondimensional, unit EI/L_H), by Rodrigues' formula. Same conventions as `solve`.

    **Arguments:**
    - `k_h`: EI/(|M_M| L_H) > 0, scalar or array.
    - `m`: either a scalar M_app/|M_M| (torque along +z, as in `end_angles`), or an array of
      shape (..., 2) holding the perpendicular torque (m_y, m_z) in units of |M_M|. (A 1-D
      array is always read as one (m_y, m_z) vector; for a batch of scalar m use jax.vmap
      or `jnp.stack([0 * m, m], -1)`.)
    - `motor_sign`: sgn(M_M), +1 or -1.

    **Returns:** unit vector(s) of shape (..., 3).
    """
    check_k_h(k_h)
    check_m(m)
    check_motor_sign(motor_sign)
    mv = _m_vector(m)
    if mv.shape[-1] != 2:
        raise ValueError(f"m has shape {mv.shape}; expected a scalar or shape (..., 2)")
    k_h, motor_sign = (jnp.asarray(a, dtype=jnp.float64) for a in (k_h, motor_sign))
    return _exact_direction_jit(k_h, mv, motor_sign)


def _stereo(v):
    """Stereographic coordinates from the -x pole: a chart valid for every v != -x."""
    return v[1:] / (1.0 + v[0])


def _residual(mv, args):
    k_h, r, motor_sign = args
    return _stereo(_direction_one(k_h, mv, motor_sign)) - _stereo(r)


def _symmetric_guess(k_h, r, motor_sign):
    """Inverse of the exact map from its symmetry about x (no gradient).

    A torque turned by an angle about x turns d3(L_H) by the same angle, so: find |m| on
    [0, m_fold] with theta(|m|) = theta_r by bisection (theta rises monotonically there),
    then turn the torque so the azimuth matches. Returns (guess, m_fold).
    """
    th_fold, m_fold = _fold_one(k_h, 2048)
    rho = jnp.sqrt(r[1] ** 2 + r[2] ** 2)
    th_r = jnp.arctan2(rho, r[0])
    phi_r = jnp.arctan2(r[2], jnp.where(rho > 0, r[1], 1.0))

    def bisect(_, lohi):
        lo, hi = lohi
        mid = 0.5 * (lo + hi)
        up = _theta_along_ray(k_h, mid) < th_r
        return jnp.where(up, mid, lo), jnp.where(up, hi, mid)

    lo, hi = jax.lax.fori_loop(0, 80, bisect, (jnp.zeros_like(m_fold), m_fold))
    mag = 0.5 * (lo + hi)
    d = _direction_one(k_h, jnp.stack([jnp.zeros_like(mag), mag]), motor_sign)
    phi0 = jnp.arctan2(d[2], d[1])
    chi = jnp.pi / 2 + phi_r - phi0
    return jnp.stack([mag * jnp.cos(chi), mag * jnp.sin(chi)]), th_fold, m_fold


def _torque_one(k_h, r, motor_sign, rtol, atol, max_steps):
    r = r / jnp.sqrt(jnp.sum(r**2))
    guess, th_fold, m_fold = jax.lax.stop_gradient(_symmetric_guess(k_h, r, motor_sign))
    th_r = jax.lax.stop_gradient(jnp.arctan2(jnp.sqrt(r[1] ** 2 + r[2] ** 2), r[0]))
    guess = eqx.error_if(
        guess,
        th_r > th_fold,
        "exact_bending_torque: the direction lies beyond the fold of the exact hook map "
        "(theta > hook.exact_fold(k_h)[0]); it has no solution on the branch continued "
        "from m = 0",
    )
    # Newton polish on the 2-D problem (one or two iterations from the symmetric guess);
    # its implicit adjoint gives the derivatives.
    sol = optx.root_find(
        _residual,
        optx.Newton(rtol=rtol, atol=atol),
        guess,
        args=(k_h, r, motor_sign),
        max_steps=max_steps,
        adjoint=optx.ImplicitAdjoint(),
        throw=True,
    )
    return sol.value


@functools.partial(jax.jit, static_argnames=("max_steps",))
def _torque_jit(k_h, r, motor_sign, rtol, atol, *, max_steps):
    batch = jnp.broadcast_shapes(k_h.shape, r.shape[:-1], motor_sign.shape)
    k = jnp.broadcast_to(k_h, batch).reshape(-1)
    s = jnp.broadcast_to(motor_sign, batch).reshape(-1)
    v = jnp.broadcast_to(r, batch + (3,)).reshape(-1, 3)
    out = jax.vmap(lambda a, b, c: _torque_one(a, b, c, rtol, atol, max_steps))(k, v, s)
    return out.reshape(batch + (2,))


def exact_bending_torque(
    k_h,
    direction,
    motor_sign=1.0,
    *,
    rtol=1e-12,
    atol=1e-12,
    max_steps: int = 64,
):
    """Perpendicular torque that puts the hook end tangent along `direction` (exact map).

    Solves exact_end_direction(k_h, (m_y, m_z), motor_sign) = r for (m_y, m_z) by Newton's
    method (optimistix) on the stereographic chart of the sphere (valid for r != -x), with
    implicit differentiation (dm/dr, dm/dk_h via the implicit function theorem). The
    solution is the branch continued from m = 0 at r = x, for tilts up to the fold angle
    `exact_fold(k_h)` (beyond it the call raises). The Newton start comes from the map's
    symmetry about x (a 1-D bisection for |m|, then the azimuth), so it converges at any
    tilt below the fold.
    Failure to converge raises (optimistix `throw=True`). The Jacobian is singular where
    1/k_h is a multiple of 2 pi (the straight hook's map degenerates): avoid those.

    **Arguments:**
    - `k_h`: EI/(|M_M| L_H) > 0, scalar or array.
    - `direction`: unit vector(s) r, shape (..., 3) (normalised internally; r != -x).
    - `motor_sign`: sgn(M_M), +1 or -1.
    - `rtol`, `atol`, `max_steps`: Newton tolerances and iteration limit.

    **Returns:** (m_y, m_z), shape (..., 2): the torque M_perp = m_y |M_M| y + m_z |M_M| z in
    units of |M_M| (nondimensional moment M_perp L_H/EI = (m_y, m_z)/k_h), same sign
    convention as M(0) in `solve` (moment applied on the cell body by the hook).
    """
    check_k_h(k_h)
    check_motor_sign(motor_sign)
    check_finite("direction", direction)
    shape = np.shape(direction)
    if len(shape) == 0 or shape[-1] != 3:
        raise ValueError(f"direction has shape {shape}; expected shape (..., 3)")
    if is_concrete(direction):
        norms = np.linalg.norm(np.asarray(direction, dtype=float), axis=-1)
        if np.any(norms == 0.0):
            raise ValueError("direction has a zero vector; it must be a nonzero (unit) vector")
        if np.any(np.asarray(direction, dtype=float)[..., 0] <= -0.999999 * norms):
            raise ValueError(
                "direction = -x (or within 1e-6 of it) is outside the chart; "
                "it must satisfy r_x > -|r|"
            )
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps = {max_steps!r} is invalid: it must be an integer >= 1")
    k_h, direction, motor_sign, rtol, atol = (
        jnp.asarray(a, dtype=jnp.float64) for a in (k_h, direction, motor_sign, rtol, atol)
    )
    return _torque_jit(k_h, direction, motor_sign, rtol, atol, max_steps=int(max_steps))


def _theta_along_ray(k_h, m):
    """theta(|m|) of the exact map (independent of the torque's direction about x)."""
    c = (1.0 + m**2 * jnp.cos(jnp.sqrt(1.0 + m**2) / k_h)) / (1.0 + m**2)
    return jnp.arccos(jnp.clip(c, -1.0, 1.0))


def _fold_one(k, n_grid):
    """(theta_fold, m_fold) for one k_h (see `exact_fold`)."""
    # Principal branch: m from 0 until theta first stops increasing (or reaches pi).
    m_end = 4.0 * jnp.pi * k + 4.0
    m = jnp.linspace(0.0, 1.0, n_grid) * m_end
    th = _theta_along_ray(k, m)
    rising = jnp.diff(th) > 0
    i = jnp.argmin(jnp.concatenate([rising, jnp.array([False])]))  # first non-rising
    # parabolic refinement around grid index i
    i = jnp.clip(i, 1, n_grid - 2)
    y0, y1, y2 = th[i - 1], th[i], th[i + 1]
    den = y0 - 2 * y1 + y2
    dx = jnp.where(jnp.abs(den) > 0, 0.5 * (y0 - y2) / jnp.where(den == 0, 1.0, den), 0.0)
    dx = jnp.clip(dx, -1.0, 1.0)
    h = m[1] - m[0]
    m_f = m[i] + dx * h
    return _theta_along_ray(k, m_f), m_f


@functools.partial(jax.jit, static_argnames=("n_grid",))
def _fold_jit(k_h, n_grid):
    k = jnp.ravel(k_h)
    th, mf = jax.vmap(lambda kk: _fold_one(kk, n_grid))(k)
    return th.reshape(k_h.shape), mf.reshape(k_h.shape)


def exact_fold(k_h, *, n_grid: int = 8192):
    """Largest tilt of the exact hook map's principal branch, and the torque that gives it.

    For F_0 = 0, GJ = EI, theta(|m|) = arccos((1 + m^2 cos(sqrt(1 + m^2)/k_h)) / (1 + m^2))
    (any direction of the perpendicular torque). Starting at m = 0 it rises to a first
    maximum theta_fold (a fold of the map, where its Jacobian is singular) or to pi. Beyond
    theta_fold `exact_bending_torque` has no solution on the branch continued from m = 0.

    **Arguments:** `k_h` > 0 (scalar or array), `n_grid` samples of |m| (static).
    **Returns:** `(theta_fold, m_fold)` (rad, units of |M_M|), each of the shape of `k_h`.
    """
    check_k_h(k_h)
    return _fold_jit(jnp.asarray(k_h, dtype=jnp.float64), n_grid)
