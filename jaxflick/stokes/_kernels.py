"""Regularized Stokeslet, rotlet and dipole pair kernels.

Each kernel takes one displacement xh = x - x_k (shape (3,)) and the regularization eps and
returns a 3 x 3 matrix; lift to many pairs with `vmap(vmap(kernel, (0, None)), ...)`.
r^2 + eps^2 is used directly, so the kernels are smooth (and differentiable) at r = 0.

Conventions (force and torque are those exerted *on the fluid*; mu the viscosity):

    mu u = stokeslet(xh) g + rotlet(xh) m           (velocity)
    mu w = rotlet(xh) g    + dipole(xh) m           (angular velocity, w = curl(u) / 2)

Formulas: Cortez, Fauci & Medovikov (2005) Phys. Fluids 17, 031504 (blob
phi = 15 eps^4 / (8 pi (r^2 + eps^2)^(7/2))); Olson, Lim & Cortez (2013) J. Comput. Phys. 238,
169, Eqs for H1, H2, Q, D1, D2.
"""

from __future__ import annotations

import jax.numpy as jnp

from ..geometry import cross_matrix as cross_matrix

_8PI = 8.0 * jnp.pi


def stokeslet(xh, eps):
    """Regularized Stokeslet S with mu u = S g: H1(r) I + H2(r) xh xh^T (CFM 2005)."""
    r2 = jnp.dot(xh, xh)
    d = r2 + eps**2
    d32 = d * jnp.sqrt(d)
    h1 = (r2 + 2 * eps**2) / (_8PI * d32)
    h2 = 1.0 / (_8PI * d32)
    return h1 * jnp.eye(3, dtype=xh.dtype) + h2 * jnp.outer(xh, xh)


def rotlet(xh, eps):
    """Regularized rotlet: mu u = R m for a point torque m, and mu w = R g for a point force g.

    mu u = (1/2) Q(r) (m x xh), i.e. R = -(1/2) Q [xh]_x, with
    Q = (2 r^2 + 5 eps^2) / (8 pi (r^2+eps^2)^(5/2)) (Olson, Lim & Cortez 2013).
    """
    r2 = jnp.dot(xh, xh)
    d = r2 + eps**2
    q = (2 * r2 + 5 * eps**2) / (_8PI * d**2 * jnp.sqrt(d))
    return -0.5 * q * cross_matrix(xh)


def dipole(xh, eps):
    """Regularized potential dipole: mu w = D m, D = (1/4)(D1 I + D2 xh xh^T) (OLC 2013)."""
    r2 = jnp.dot(xh, xh)
    d = r2 + eps**2
    d72 = d**3 * jnp.sqrt(d)
    d1 = (10 * eps**4 - 7 * eps**2 * r2 - 2 * r2**2) / (_8PI * d72)
    d2 = (21 * eps**2 + 6 * r2) / (_8PI * d72)
    return 0.25 * (d1 * jnp.eye(3, dtype=xh.dtype) + d2 * jnp.outer(xh, xh))
