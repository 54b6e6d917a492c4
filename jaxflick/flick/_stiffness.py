"""Hook bending stiffness in time: constant, or unwound (EI_u) stiffening toward wound (EI_w).

The paper (Fig 1 inset, §I) explains flicks by the hook's winding state: backward swimming
unwinds the hook (EI_u = 3.6e-26 N m^2), the pre-flick forward run starts with it, and forward
rotation winds it up to EI_w = 2.2e-25 N m^2 (Son et al. 2013). How fast the hook winds is
not known; `WindingStiffness` makes that time scale the user's parameter.
"""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp

from .._validate import check_range

__all__ = ["AbstractHookStiffness", "ConstantStiffness", "WindingStiffness"]


class AbstractHookStiffness(eqx.Module):
    """Interface: `EI(t)` (N m^2) of the hook at time t (s)."""

    @abc.abstractmethod
    def EI(self, t):
        """Hook bending stiffness at time `t` (s), N m^2."""

    def initial(self):
        """EI at t = 0."""
        return self.EI(jnp.asarray(0.0))


class ConstantStiffness(AbstractHookStiffness):
    """EI(t) = `value` (N m^2)."""

    value: jnp.ndarray = eqx.field(converter=jnp.asarray)

    def __check_init__(self):
        check_range("ConstantStiffness.value", self.value, high=1e-20, unit="N m^2")

    def EI(self, t):
        return self.value + 0.0 * t


class WindingStiffness(AbstractHookStiffness):
    """EI_u until `t_wind`, then EI_w + (EI_u - EI_w) exp(-(t - t_wind) / `tau`) (N m^2, s)."""

    unwound: jnp.ndarray = eqx.field(converter=jnp.asarray)
    wound: jnp.ndarray = eqx.field(converter=jnp.asarray)
    t_wind: jnp.ndarray = eqx.field(converter=jnp.asarray)
    tau: jnp.ndarray = eqx.field(converter=jnp.asarray)

    def __check_init__(self):
        check_range("WindingStiffness.unwound", self.unwound, high=1e-20, unit="N m^2")
        check_range("WindingStiffness.wound", self.wound, high=1e-20, unit="N m^2")
        check_range("WindingStiffness.t_wind", self.t_wind, low_inclusive=True, high=10.0, unit="s")
        check_range("WindingStiffness.tau", self.tau, high=10.0, unit="s")

    def EI(self, t):
        lag = jnp.maximum(t - self.t_wind, 0.0)
        return self.wound + (self.unwound - self.wound) * jnp.exp(-lag / self.tau)
