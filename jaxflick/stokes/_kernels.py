"""Regularized Stokeslet, rotlet and dipole pair kernels.

Each kernel takes one displacement xh = x - x_k (shape (3,)) and the regularization eps and
returns a 3 x 3 matrix; lift to many pairs with `vmap(vmap(kernel, (0, None)), ...)`.
`blob_coefficients` gives their scalar coefficients elementwise over arrays of pairs, for
sums of kernels over many pairs without forming each 3 x 3 block (the rod couplings).
r^2 + eps^2 is used directly, so the kernels are smooth (and differentiable) at r = 0.

Conventions (force and torque are those exerted *on the fluid*; mu the viscosity):

    mu u = stokeslet(xh) g + rotlet(xh) m           (velocity)
    mu w = rotlet(xh) g    + dipole(xh) m           (angular velocity, w = curl(u) / 2)

Formulas: Cortez, Fauci & Medovikov (2005) Phys. Fluids 17, 031504 (blob
phi = 15 eps^4 / (8 pi (r^2 + eps^2)^(7/2))); Olson, Lim & Cortez (2013) J. Comput. Phys. 238,
169, Eqs for H1, H2, Q, D1, D2.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from ..geometry import cross_matrix as cross_matrix

_8PI = 8.0 * jnp.pi


class BlobCoefficients(NamedTuple):
    """Scalar coefficients of the three kernels at one pair (`blob_coefficients`):
    S = h1 I + h2 xh xh^T, R = -(q / 2) [xh]_x, D = (d1 I + d2 xh xh^T) / 4."""

    h1: jnp.ndarray
    h2: jnp.ndarray
    q: jnp.ndarray
    d1: jnp.ndarray
    d2: jnp.ndarray


def blob_coefficients(r2, eps2):
    """The kernels' scalar coefficients at squared distance r2 and squared blob size eps2
    (elementwise over arrays of pairs; one reciprocal and one square root per pair):
    H1 = (r^2 + 2 eps^2) / (8 pi d^{3/2}), H2 = 1 / (8 pi d^{3/2}) (CFM 2005),
    Q = (2 r^2 + 5 eps^2) / (8 pi d^{5/2}), D1 = (10 eps^4 - 7 eps^2 r^2 - 2 r^4) /
    (8 pi d^{7/2}), D2 = (21 eps^2 + 6 r^2) / (8 pi d^{7/2}) (OLC 2013), d = r^2 + eps^2."""
    inv = 1.0 / (r2 + eps2)
    i32 = inv * jnp.sqrt(inv) / _8PI
    i52 = i32 * inv
    i72 = i52 * inv
    return BlobCoefficients(
        h1=(r2 + 2 * eps2) * i32,
        h2=i32,
        q=(2 * r2 + 5 * eps2) * i52,
        d1=(10 * eps2 * eps2 - 7 * eps2 * r2 - 2 * r2 * r2) * i72,
        d2=(21 * eps2 + 6 * r2) * i72,
    )


def stokeslet(xh, eps):
    """Regularized Stokeslet S with mu u = S g: H1(r) I + H2(r) xh xh^T (CFM 2005)."""
    c = blob_coefficients(jnp.dot(xh, xh), eps**2)
    return c.h1 * jnp.eye(3, dtype=xh.dtype) + c.h2 * jnp.outer(xh, xh)


def rotlet(xh, eps):
    """Regularized rotlet: mu u = R m for a point torque m, and mu w = R g for a point force g.

    mu u = (1/2) Q(r) (m x xh), i.e. R = -(1/2) Q [xh]_x, with
    Q = (2 r^2 + 5 eps^2) / (8 pi (r^2+eps^2)^(5/2)) (Olson, Lim & Cortez 2013).
    """
    c = blob_coefficients(jnp.dot(xh, xh), eps**2)
    return -0.5 * c.q * cross_matrix(xh)


def dipole(xh, eps):
    """Regularized potential dipole: mu w = D m, D = (1/4)(D1 I + D2 xh xh^T) (OLC 2013)."""
    c = blob_coefficients(jnp.dot(xh, xh), eps**2)
    return 0.25 * (c.d1 * jnp.eye(3, dtype=xh.dtype) + c.d2 * jnp.outer(xh, xh))
