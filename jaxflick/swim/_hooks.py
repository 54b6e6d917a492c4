"""Rotations of the flagellum axis and the hook models of the rigid-flagellum swimmer (Eq 5)."""

from __future__ import annotations

import abc

import equinox as eqx
import jax.numpy as jnp

from .._validate import check_range
from ..geometry import qmat, qmul

EX = jnp.array([1.0, 0.0, 0.0])


def quaternion_to_matrix(q):
    """Rotation matrix (3, 3) of quaternion q (4,) = (w, x, y, z) (`geometry.qmat`; q / |q|)."""
    return qmat(q)


def _safe_norm(v, tiny=1e-300):
    """|v| with a finite gradient at v = 0 (where-then-sqrt-then-where)."""
    n2 = v @ v
    ok = n2 > tiny
    return jnp.where(ok, jnp.sqrt(jnp.where(ok, n2, 1.0)), 0.0)


def quaternion_from_axis(r, spin=0.0):
    """Unit quaternion of Q = A(r) Rot_x(spin): A the minimal rotation taking e_x to r.

    **Arguments:** `r` (3,) flagellum axis (normalized here, r != -e_x), `spin` the rotation
    about the flagellum's own axis applied first (rad).
    **Returns:** (4,) quaternion (w, x, y, z). Regular at r = e_x.
    """
    r = r / jnp.sqrt(r @ r)
    qa = jnp.array([1.0 + r[0], 0.0, -r[2], r[1]])
    qa = qa / jnp.sqrt(qa @ qa)
    qs = jnp.array([jnp.cos(spin / 2), jnp.sin(spin / 2), 0.0, 0.0])
    return qmul(qa, qs)


def axis_angles(r):
    """Paper polar angles (theta, phi) of axis r (..., 3).

    r = (cos th, sin th cos ph, sin th sin ph).

    For output only: phi is undefined on the axis (returned as atan2(0, 0) = 0 there).
    """
    rho = jnp.sqrt(r[..., 1] ** 2 + r[..., 2] ** 2)
    return jnp.arctan2(rho, r[..., 0]), jnp.arctan2(r[..., 2], r[..., 1])


class AbstractHookModel(eqx.Module):
    """Hook response: the perpendicular torque on the body that holds the flagellum at axis r.

    `prepare(k_h)` does the once-per-stiffness work (e.g. the linear fit) outside the time
    loop; `perpendicular_torque(prepared, r, motor_sign)` is evaluated at every instant.
    """

    @abc.abstractmethod
    def prepare(self, k_h):
        """Stiffness-dependent data (a pytree) for `perpendicular_torque`."""

    @abc.abstractmethod
    def perpendicular_torque(self, prepared, r, motor_sign):
        """Perpendicular hook torque on the body, (3,) with zero x-part, in units of |M_M|.

        **Arguments:** `prepared` = `prepare(k_h)` (k_h = EI/(|M_M| L_H)), `r` (3,) unit
        flagellum axis (body frame), `motor_sign` = sgn(M_M) (+-1).
        """


class LinearHook(AbstractHookModel):
    """Linearized hook of paper Eqs 4-6.

    theta = alpha_theta m, phi = sgn(M_M)(alpha_phi m + beta_phi).

    `coefficients` picks alpha_theta, alpha_phi, beta_phi as functions of k_h:
    `"ours"` = `jaxflick.hook.linear_response(k_h, m_max)` (fit of our Kirchhoff solution),
    `"paper"` = `jaxflick.hook.paper_coefficients(k_h)` (Eq A1),
    `"tangent"` = the exact m -> 0 derivative of the F = 0, GJ = EI hook map,
    alpha_theta = 2 sin(1/(2 k_h)), alpha_phi = 0, beta_phi = 1/(2 k_h) (docs/references.md).

    Inverting Eqs 4-5 (Eq 6): m = theta/alpha_theta, torque direction n = Rot_x(-phi_M) unit(x x r).
    Derivation of the sense: a torque m z on the body bends the hook end to azimuth phi_M
    measured from y = z x x, i.e. unit(r_perp) = Rot_x(phi_M) (n x x); hence
    n = x x Rot_x(-phi_M) unit(r_perp) = Rot_x(-phi_M) unit(x x r). With M_M < 0, phi_M < 0.
    `reverse_phi=True` rotates by +phi_M instead: inconsistent with the hook solution, offered
    only to show how much the precession amplitude depends on this sense (docs/references.md).
    """

    coefficients: str = eqx.field(static=True, default="ours")
    m_max: float = eqx.field(static=True, default=0.5)
    reverse_phi: bool = eqx.field(static=True, default=False)

    def __check_init__(self):
        if self.coefficients not in ("ours", "paper", "tangent"):
            raise ValueError(
                f"LinearHook.coefficients = {self.coefficients!r} is invalid: it must be one of "
                "'ours', 'paper', 'tangent'"
            )
        check_range("LinearHook.m_max", self.m_max, low=0.0, high=10.0)

    def linear_coefficients(self, k_h):
        """(alpha_theta, alpha_phi, beta_phi) at stiffness k_h (paper Eqs 4-5)."""
        if self.coefficients == "tangent":
            return 2 * jnp.sin(0.5 / k_h), jnp.zeros_like(k_h), 0.5 / k_h
        from .. import hook

        if self.coefficients == "paper":
            return hook.paper_coefficients(k_h)
        return hook.linear_response(k_h, m_max=self.m_max)

    def prepare(self, k_h):
        return tuple(jnp.asarray(c, float) for c in self.linear_coefficients(k_h))

    def perpendicular_torque(self, prepared, r, motor_sign):
        a_th, a_ph, b_ph = prepared
        xr = jnp.cross(EX, r)  # (0, -r_z, r_y), |x x r| = sin(theta)
        s = _safe_norm(xr)
        theta = jnp.arctan2(s, r[0])
        # theta / sin(theta), regular at the axis
        small = s < 1e-6
        ratio = jnp.where(small, 1.0 + s**2 / 6, theta / jnp.where(small, 1.0, s))
        m = theta / a_th
        phi_m = motor_sign * (a_ph * m + b_ph) * (-1.0 if self.reverse_phi else 1.0)
        c, sn = jnp.cos(-phi_m), jnp.sin(-phi_m)
        rot = jnp.array([[1.0, 0.0, 0.0], [0.0, c, -sn], [0.0, sn, c]])
        return rot @ (xr * ratio / a_th)


class ExactHook(AbstractHookModel):
    """Exact hook map for F = 0, GJ = EI (valid at any deflection), via
    `jaxflick.hook.exact_bending_torque(k_h, r, motor_sign)`: the perpendicular torque with
    exp([M_0 L_H/EI]_x) x = r (docs/references.md, "Pitfalls")."""

    def prepare(self, k_h):
        return jnp.asarray(k_h, float)

    def perpendicular_torque(self, prepared, r, motor_sign):
        from .. import hook

        m = jnp.asarray(hook.exact_bending_torque(prepared, r, motor_sign))
        if m.shape == (2,):
            m = jnp.concatenate([jnp.zeros(1, m.dtype), m])
        return m.at[0].set(0.0)
