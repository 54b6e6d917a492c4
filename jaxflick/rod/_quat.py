"""Unit-quaternion helpers (scalar first, q = (w, x, y, z)), all pure and jit/vmap/grad-able.

Rotations act as R(q) v = q (0, v) q*; frames are D = R(q) with columns (d1, d2, d3).
"""

from __future__ import annotations

import jax.numpy as jnp


def qmul(p, q):
    """Hamilton product p q of quaternions of shape (..., 4)."""
    pw, px, py, pz = p[..., 0], p[..., 1], p[..., 2], p[..., 3]
    qw, qx, qy, qz = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return jnp.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def qconj(q):
    """Conjugate (inverse of a unit quaternion), shape (..., 4)."""
    return q * jnp.array([1.0, -1.0, -1.0, -1.0], dtype=q.dtype)


def qnormalize(q):
    """q / |q| (shape (..., 4)); the state is never at q = 0."""
    return q / jnp.sqrt(jnp.sum(q * q, axis=-1, keepdims=True))


def qmat(q):
    """Rotation matrix (..., 3, 3) of q / |q|; columns are the frame vectors d1, d2, d3."""
    q = qnormalize(q)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    r = jnp.stack(
        [
            1 - 2 * (y * y + z * z),
            2 * (x * y - w * z),
            2 * (x * z + w * y),
            2 * (x * y + w * z),
            1 - 2 * (x * x + z * z),
            2 * (y * z - w * x),
            2 * (x * z - w * y),
            2 * (y * z + w * x),
            1 - 2 * (x * x + y * y),
        ],
        axis=-1,
    )
    return r.reshape(q.shape[:-1] + (3, 3))


def qrotate(q, v):
    """R(q) v for q (..., 4) and v (..., 3)."""
    return jnp.einsum("...ij,...j->...i", qmat(q), v)


def qaxisangle(axis, angle):
    """Quaternion of the rotation by `angle` (rad) about the unit vector `axis` (3,)."""
    axis = jnp.asarray(axis, dtype=jnp.float64)
    half = 0.5 * jnp.asarray(angle, dtype=jnp.float64)
    return jnp.concatenate([jnp.cos(half)[..., None], jnp.sin(half)[..., None] * axis], axis=-1)


def qbetween(a, b):
    """Minimal rotation taking unit vector a to unit vector b (not antiparallel), shape (4,)."""
    return qnormalize(jnp.concatenate([jnp.atleast_1d(1.0 + jnp.dot(a, b)), jnp.cross(a, b)]))


def qalign(p, q):
    """q or -q, whichever is on the same hemisphere as p (same rotation, continuous sign)."""
    s = jnp.where(jnp.sum(p * q, axis=-1, keepdims=True) < 0, -1.0, 1.0)
    return s * q


def nlerp(p, q, t):
    """Normalized linear interpolation of rotations p -> q at fraction t (shortest arc).

    At t = 1/2 this equals slerp exactly (the principal square root of the relative rotation,
    Lim et al. 2008's half-point frame).
    """
    return qnormalize((1 - t) * p + t * qalign(p, q))


def slerp(p, q, t):
    """Spherical linear interpolation p -> q at fraction t (shortest arc)."""
    q = qalign(p, q)
    c = jnp.clip(jnp.sum(p * q, axis=-1, keepdims=True), -1.0, 1.0)
    theta = jnp.arccos(c)
    s = jnp.sin(theta)
    small = s < 1e-8
    s_safe = jnp.where(small, 1.0, s)
    wp = jnp.where(small, 1 - t, jnp.sin((1 - t) * theta) / s_safe)
    wq = jnp.where(small, t, jnp.sin(t * theta) / s_safe)
    return qnormalize(wp * p + wq * q)


def omega_from_qdot(q, qdot):
    """Spatial angular velocity w from dq/dt = (1/2) (0, w) q: w = 2 vec(qdot q*), q unit."""
    return 2.0 * qmul(qdot, qconj(q))[..., 1:]


def qdot_from_omega(q, w):
    """dq/dt = (1/2) (0, w) q for spatial angular velocity w (..., 3)."""
    zero = jnp.zeros_like(w[..., :1])
    return 0.5 * qmul(jnp.concatenate([zero, w], axis=-1), q)
