"""Exact hook map for F_0 = 0 and GJ = EI, and its inverse (REFERENCES.md, "Closed-form checks").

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

import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._validate import check_finite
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
    """Exact end tangent d3(L_H) of the hook for F_0 = 0, GJ = EI (REFERENCES.md).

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


def _initial_guess(k_h, r, motor_sign):
    """Small-m inversion: theta ~ 2|m| sin(psi0/2), phi ~ chi - pi/2 + motor_sign psi0/2."""
    psi0 = 1.0 / k_h
    rho = jnp.sqrt(r[1] ** 2 + r[2] ** 2 + 1e-300)
    theta = jnp.arctan2(rho, r[0])
    phi = jnp.arctan2(r[2], r[1])
    gain = 2.0 * jnp.abs(jnp.sin(psi0 / 2.0))
    mag = theta / jnp.maximum(gain, 0.1)
    chi = phi + jnp.pi / 2 - motor_sign * psi0 / 2.0
    return jax.lax.stop_gradient(jnp.stack([mag * jnp.cos(chi), mag * jnp.sin(chi)]))


def _torque_one(k_h, r, motor_sign, rtol, atol, max_steps):
    r = r / jnp.sqrt(jnp.sum(r**2))
    solver = optx.Newton(rtol=rtol, atol=atol)
    sol = optx.root_find(
        _residual,
        solver,
        _initial_guess(k_h, r, motor_sign),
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
    k_h, direction, motor_sign=1.0, *, rtol=1e-12, atol=1e-12, max_steps: int = 64
):
    """Perpendicular torque that puts the hook end tangent along `direction` (exact map).

    Solves exact_end_direction(k_h, (m_y, m_z), motor_sign) = r for (m_y, m_z) by Newton's
    method (optimistix) on the stereographic chart of the sphere (valid for r != -x), with
    implicit differentiation (dm/dr, dm/dk_h via the implicit function theorem). The
    solution is the branch continued from m = 0 at r = x (the start is the small-m inverse).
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
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
        raise ValueError(f"max_steps = {max_steps!r} is invalid: it must be an integer >= 1")
    k_h, direction, motor_sign, rtol, atol = (
        jnp.asarray(a, dtype=jnp.float64) for a in (k_h, direction, motor_sign, rtol, atol)
    )
    return _torque_jit(k_h, direction, motor_sign, rtol, atol, max_steps=int(max_steps))
