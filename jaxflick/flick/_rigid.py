"""The coupled swimmer made rigid: its steady swimming and its trajectory.

The stiff limit of `jaxflick.flick`: hook + flagellum frozen in one shape in the motor frame,
spun by the motor at constant torque, the whole swimmer force- and torque-free, solved from
the whole mobility (all body points and rod nodes at once), independent of the coupled
stepper's Schur-complement route.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from .._validate import check_range
from ..geometry import qaxisangle, qdot_from_omega, qnormalize, qrotate
from ..rod import rigid_resistance
from ..stokes import rigid_modes, rigid_node_modes
from ._dynamics import unpack
from ._model import FlickSwimmer, full_mobility, hydro_matrices

__all__ = [
    "RigidSwimming",
    "rigid_swimmer",
    "RigidMotion",
    "rigid_trajectory",
    "rigid_flagellum_swimmer",
]

EX = jnp.array([1.0, 0.0, 0.0])


class RigidSwimming(NamedTuple):
    """The rigid swimmer's steady state (`rigid_swimmer`), body axes, SI units.

    **Attributes:**
    - `xi`: (6,) body velocity (m/s) and angular velocity (rad/s) about the hook base.
    - `psi_dot`: motor rate (rad/s, rod relative to the body).
    - `speed`: swimming speed along -x (m/s; > 0 forward).
    - `distance_per_turn`: distance swum per motor turn (m).
    - `R7`: (7, 7) resistance of (xi, psi_dot), symmetric.
    """

    xi: jnp.ndarray
    psi_dot: jnp.ndarray
    speed: jnp.ndarray
    distance_per_turn: jnp.ndarray
    R7: jnp.ndarray


def rigid_swimmer(model: FlickSwimmer, x=None) -> RigidSwimming:
    """The swimmer with a rigid hook + flagellum (shape x (N+1, 3), default the reference),
    from the whole mobility (independent of `instantaneous`'s Schur-complement route), at
    the constant torque `motor_torque` (no torque-speed law, no contact).

    Unknowns: body (U, W) and the spin rate psi_dot of the rod about the body's x axis;
    R7 [xi; psi_dot] = [0; T_motor] with R7 = [K, S]^T A^{-1} [K, S] (K rigid modes of all
    points, S the spin mode of the rod). **Returns:** `RigidSwimming`.
    """
    x = model.rod.x_ref if x is None else x
    nb = model.body_points.shape[0]
    n = x.shape[0]
    a = full_mobility(model, x)

    kb = rigid_modes(model.body_points, jnp.zeros(3))
    kr = rigid_node_modes(x, jnp.zeros(3))
    spin = jnp.concatenate([jnp.cross(EX, x), jnp.broadcast_to(EX, x.shape)], 1).reshape(-1)
    basis = jnp.concatenate(
        [jnp.concatenate([kb, jnp.zeros((3 * nb, 1))], 1), jnp.concatenate([kr, spin[:, None]], 1)],
        0,
    )
    # torques in units of N x eps (diagonal scaling): the mobility mixes m/(N s) with
    # 1/(N m s) blocks ~1e16 apart; scaled, its condition number is ~1e3
    e = jnp.min(model.node_eps)
    sc = jnp.concatenate([jnp.ones(3 * nb), jnp.tile(jnp.stack([1.0, 1.0, 1.0, e, e, e]), n)])
    r7 = basis.T @ (
        sc[:, None] * jnp.linalg.solve(sc[:, None] * a * sc[None, :], sc[:, None] * basis)
    )
    r7 = 0.5 * (r7 + r7.T)
    rhs = jnp.zeros(7).at[6].set(model.motor_torque)
    z = jnp.linalg.solve(r7, rhs)
    speed = -z[0]
    return RigidSwimming(z[:6], z[6], speed, speed * 2 * jnp.pi / z[6], r7)


class RigidMotion(NamedTuple):
    """The rigid swimmer's motion from `rigid_trajectory`: `ts` (K+1,) s, `position` (K+1, 3)
    m (lab, of the hook base), `orientation` (K+1, 4) (body quaternion), `psi` (K+1,) rad
    (motor angle)."""

    ts: jnp.ndarray
    position: jnp.ndarray
    orientation: jnp.ndarray
    psi: jnp.ndarray


@eqx.filter_jit
def _rigid_rk4(model, shape, z0, h, n_steps):
    def rate(z):
        qb, psi = qnormalize(z[3:7]), z[7]
        x = jnp.concatenate([jnp.zeros((1, 3)), qrotate(qaxisangle(EX, psi)[None], shape)])
        r = rigid_swimmer(model, x)
        xi = r.xi
        return jnp.concatenate(
            [qrotate(qb, xi[:3]), qdot_from_omega(qb, qrotate(qb, xi[3:])), r.psi_dot[None]]
        )

    def step(z, _):
        k1 = rate(z)
        k2 = rate(z + 0.5 * h * k1)
        k3 = rate(z + 0.5 * h * k2)
        k4 = rate(z + h * k3)
        zn = z + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        zn = zn.at[3:7].set(qnormalize(zn[3:7]))
        return zn, zn

    _, zs = jax.lax.scan(step, z0, None, length=n_steps)
    return jnp.concatenate([z0[None], zs])


def rigid_trajectory(model: FlickSwimmer, v, duration, n_steps: int = 64) -> RigidMotion:
    """The rigid swimmer carried forward from the flat state `v`: the rod frozen in the
    motor frame in its shape at v (nodes 1..N, `unpack`'s Y), spun by the motor at the
    constant torque `motor_torque` and swimming force- and torque-free (`rigid_swimmer` at
    every instant, whole-mobility route), from v's body pose and motor angle.

    The time-stepping counterpart of `rigid_swimmer`: over the same motor angles it is what
    the coupled swimmer must do in the stiff limit (tests/test_flick_dynamics.py). Classical
    RK4 with `n_steps` equal steps (its error is O((duration / n_steps)^4), negligible at ~60
    steps per revolution). **Arguments:** `model`, `v` (flat state), `duration` (s, > 0),
    `n_steps` (>= 1). **Returns:** `RigidMotion`.
    """
    check_range("duration", duration, unit="s")
    if int(n_steps) < 1:
        raise ValueError(f"n_steps = {n_steps} is invalid: need >= 1")
    xo, qb, psi, y, _ = unpack(model, jnp.asarray(v))
    z0 = jnp.concatenate([xo, qb, jnp.atleast_1d(psi)])
    h = float(duration) / int(n_steps)
    zs = _rigid_rk4(model, y, z0, jnp.asarray(h), int(n_steps))
    ts = h * jnp.arange(int(n_steps) + 1)
    return RigidMotion(ts, zs[:, :3], zs[:, 3:7], zs[:, 7])


def rigid_flagellum_swimmer(model: FlickSwimmer, hook_model=None):
    """The paper's rigid-flagellum swimmer (Eq 7; `jaxflick.swim.Swimmer`) built from the
    coupled model's own discretization, the reference for `critical_kh` at that resolution.

    R_c: the body points' resistance about the hook's base (the joint); R_f: the rigid
    flagellum's, from the rod's centreline blobs and quadrature on the nodes from the hook's
    end on (hook nodes left out), about the hook's end, in the reference shape's axes. As in
    the paper, no body-flagellum interaction, and the hook's length and drag are neglected;
    `stability.critical_kh` of this swimmer is the k_H* that the coupled onset k_H** is
    compared with at the same hydrodynamic resolution. **Arguments:** `model`,
    `hook_model` (`swim.LinearHook()` by default). **Returns:** `jaxflick.swim.Swimmer` with
    the model's motor.
    """
    from ..swim import LinearHook, Swimmer

    x = model.rod.x_ref
    nh = model.n_hook
    r_f = rigid_resistance(model.coupling, x, None, x[nh], nodes=slice(nh, None))
    return Swimmer(
        body_resistance=hydro_matrices(model, x).r_body,
        flagellum_resistance=0.5 * (r_f + r_f.T),
        tip=x[-1] - x[nh],
        motor=model.motor,
        hook_model=LinearHook() if hook_model is None else hook_model,
    )
