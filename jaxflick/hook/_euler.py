"""Static Euler/Greenhill buckling criterion of the hook (paper §I, Fig 1; docs/references.md)."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from .._validate import check_finite, check_range


def critical_loads(EI, length):
    """Critical compression F_cr = pi^2 EI/L^2 and torque M_cr = 2 pi EI/L (pinned ends).

    **Arguments:** `EI` (N m^2) > 0, `length` (m) > 0. **Returns:** `(F_cr, M_cr)` in N, N m.
    """
    check_range("EI", EI, low=0.0, unit="N m^2")
    check_range("length", length, low=0.0, unit="m")
    EI, length = jnp.asarray(EI, jnp.float64), jnp.asarray(length, jnp.float64)
    return jnp.pi**2 * EI / length**2, 2.0 * jnp.pi * EI / length


@jax.jit
def _criterion(force, torque, EI, length):
    f_cr = jnp.pi**2 * EI / length**2
    m_cr = 2.0 * jnp.pi * EI / length
    return force / f_cr + (torque / m_cr) ** 2


def euler_criterion(force, torque, EI, length):
    """Greenhill/Euler buckling measure F/F_cr + (M/M_cr)^2; buckling where it is >= 1.

    For a straight rod with hinged (pinned-pinned) ends under axial compression F and axial
    torque M: F_cr = pi^2 EI/L^2, M_cr = 2 pi EI/L (paper §I; Greenhill). SI units; arrays
    broadcast; differentiable.

    **Arguments:** `force` compressive axial force (N), `torque` axial torque (N m),
    `EI` bending stiffness (N m^2) > 0, `length` (m) > 0.

    **Returns:** the dimensionless criterion value (broadcast shape).
    """
    check_finite("force", force)
    check_finite("torque", torque)
    check_range("EI", EI, low=0.0, unit="N m^2")
    check_range("length", length, low=0.0, unit="m")
    return _criterion(*(jnp.asarray(a, jnp.float64) for a in (force, torque, EI, length)))


def euler_load_scale(force, torque, EI, length):
    """The factor q > 0 by which loads (F, M) must be scaled to reach the Euler/Greenhill line,
    q F/F_cr + (q M/M_cr)^2 = 1 (loads linear in the swimming speed: the speed at buckling
    is q times the speed of (F, M)).

    **Arguments:** as `euler_criterion`; `torque` != 0 or `force` > 0.

    **Returns:** q (broadcast shape), the positive root; inf when F <= 0 and M = 0.
    """
    check_finite("force", force)
    check_finite("torque", torque)
    f_cr, m_cr = critical_loads(EI, length)
    f = jnp.asarray(force, jnp.float64) / f_cr
    m2 = (jnp.asarray(torque, jnp.float64) / m_cr) ** 2
    # q = 2 / (f + sqrt(f^2 + 4 m2)): the stable form of (-f + sqrt(f^2 + 4 m2)) / (2 m2)
    disc = jnp.sqrt(f**2 + 4 * m2)
    return jnp.where(f + disc > 0, 2.0 / jnp.where(f + disc > 0, f + disc, 1.0), jnp.inf)
