"""Dynamics of the coupled swimmer: force- and torque-free, motor torque between body and hook.

State (flat y): body pose (x_o (3) lab position of the hook base in micrometres, q_b (4) body
orientation), motor angle psi (rad, hook base relative to the body about the body's x axis),
and rod nodes 1..N in the *motor frame* (body rotated by psi about x): positions Y_k
(micrometres) and frames p_k. Node 0, the hook base, is the body-frame origin with frame
q_x(psi) q_ref[0] (a joint that turns only about the body axis). A stiff rod on its steady
orbit is then a near fixed point, so the step size is set by the deformation, not the spin.

At each instant, in body axes (`_model` module doc), with L_e the elastic loads of the rod
(node 0's slot zero) and l_0 the unknown total load of node 0 on the fluid, 13 unknowns z =
(xi = (U, W), l_0, psi_dot) solve 13 linear equations:
  force- and torque-free swimmer:  R_b xi + (P^T - G^T)(L_e + E_0 l_0) = 0      (6)
  node 0 moves with the joint:    G_0 xi + M_eff[0, :](L_e + E_0 l_0) = xi + psi_dot e_w   (6)
  motor torque on the hook base:  e_w . l_0 - e_w . m_0^elastic = T(psi_dot)   (1)
with e_w = (0, 0, 0, 1, 0, 0) and T the motor's torque-speed law (`FlickSwimmer.motor_torque_at`;
constant by default, as the paper). Then [u; w] = G xi + M_eff L for all nodes.
Time stepping: `_simulate`.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ..geometry import qaxisangle, qconj, qdot_from_omega, qmul, qnormalize, qrotate
from ..stokes import rigid_modes
from ._model import (
    FlickSwimmer,
    HydroMatrices,
    contact_energy,
    contact_forces,
    contact_jacobian,
    hydro_matrices,
    rod_body_mobility,
)

__all__ = [
    "Instant",
    "initial_state",
    "unpack",
    "body_frame_rod",
    "instantaneous",
    "lab_rod",
]

UM = 1e-6
EX = jnp.array([1.0, 0.0, 0.0])


def _sizes(model):
    return model.n_nodes - 1


def pack(xo, qb, psi, y, p):
    return jnp.concatenate([xo / UM, qb, jnp.atleast_1d(psi), (y / UM).reshape(-1), p.reshape(-1)])


def unpack(model: FlickSwimmer, v):
    """(x_o (3) m, q_b (4), psi, Y (N, 3) m, p (N, 4)) from the flat state."""
    n = _sizes(model)
    xo = v[:3] * UM
    qb = qnormalize(v[3:7])
    psi = v[7]
    y = v[8 : 8 + 3 * n].reshape(n, 3) * UM
    p = qnormalize(v[8 + 3 * n :].reshape(n, 4))
    return xo, qb, psi, y, p


def body_frame_rod(model: FlickSwimmer, psi, y, p):
    """Rod nodes (N+1, 3) and frames (N+1, 4) in body axes, node 0 the joint."""
    qpsi = qaxisangle(EX, psi)
    x = jnp.concatenate([jnp.zeros((1, 3)), qrotate(qpsi[None], y)])
    q0 = qmul(qpsi, model.rod.q_ref[0])
    q = jnp.concatenate([q0[None], qmul(jnp.broadcast_to(qpsi, p.shape), p)])
    return x, q


def initial_state(model: FlickSwimmer, tilt=0.0, azimuth=0.0, *, pretwist: bool = True):
    """Flat initial state: hook bent into a circular arc turning its end tangent by `tilt`
    (rad, in the plane of the body axis and (0, cos azimuth, sin azimuth)), the flagellum
    carried rigidly by the hook end; body at the origin, identity orientation, psi = 0.

    `pretwist`: the hook carries the static twist of the motor torque, T s / GJ at arclength
    s, so the motor torque is transmitted to the flagellum from the start (no twist shock).
    The tilt is the seed of the hook deflection (as the initial tilt of the stroboscopic
    map, paper Fig 3); the bent hook is not in equilibrium and relaxes or grows.
    """
    check_range("tilt", abs(float(tilt)), low=0.0, low_inclusive=True, high=np.pi / 2)
    rod = model.rod
    nh = model.n_hook
    xr = np.asarray(rod.x_ref)
    qr = jnp.asarray(rod.q_ref)
    ds_h = np.asarray(rod.ds)[:nh]
    lh = float(np.sum(ds_h))
    s = np.concatenate([[0.0], np.cumsum(ds_h)])
    gj = float(model.hook_twist_ratio * model.hook_stiffness.initial())
    twist = -float(model.motor_torque) * s / gj if pretwist else 0.0 * s
    nvec = np.array([0.0, np.cos(azimuth), np.sin(azimuth)])
    axis = jnp.asarray(np.cross([1.0, 0.0, 0.0], nvec))
    kap = float(tilt) / lh
    if kap == 0.0:
        hx = xr[: nh + 1]
    else:
        hx = (np.sin(kap * s) / kap)[:, None] * [1.0, 0, 0] + ((1 - np.cos(kap * s)) / kap)[
            :, None
        ] * nvec
    ex = jnp.asarray([1.0, 0.0, 0.0])

    def hook_frame(a, tw, q):
        return qmul(qaxisangle(axis, a), qmul(qaxisangle(ex, tw), q))

    q_hook = jax.vmap(hook_frame)(jnp.asarray(kap * s), jnp.asarray(twist), qr[: nh + 1])
    qt = qmul(qaxisangle(axis, jnp.asarray(float(tilt))), qaxisangle(ex, jnp.asarray(twist[-1])))
    rest = qrotate(qt[None], jnp.asarray(xr[nh + 1 :] - xr[nh])) + jnp.asarray(hx[nh])
    x = jnp.concatenate([jnp.asarray(hx), rest])
    q = jnp.concatenate([q_hook, qmul(jnp.broadcast_to(qt, qr[nh + 1 :].shape), qr[nh + 1 :])])
    return pack(jnp.zeros(3), jnp.array([1.0, 0, 0, 0]), 0.0, x[1:], q[1:])


def _solve_joint(model, mats, g, m):
    """The 13 x 13 system of the module doc: (xi, l_0, psi_dot) and all node loads L.

    With a torque-speed law the torque row reads e_w . l_0 - m_0x = T(psi_dot); T is
    piecewise linear, so the constant-torque solve is kept when its motor rate is below the
    knee and the solve with the linear branch is taken otherwise (psi_dot grows with the
    torque, so exactly one branch is consistent and the choice is continuous).
    """
    le = jnp.concatenate([g, m], 1).at[0].set(0.0).reshape(-1)
    e_w = jnp.zeros(6).at[3].set(1.0)
    pg = mats.p_t - mats.g.T  # (6, 6n)
    a = jnp.zeros((13, 13))
    a = a.at[:6, :6].set(mats.r_body)
    a = a.at[:6, 6:12].set(pg[:, :6])
    a = a.at[6:12, :6].set(mats.g[:6] - jnp.eye(6))
    a = a.at[6:12, 6:12].set(mats.m_eff[:6, :6])
    a = a.at[6:12, 12].set(-e_w)
    a = a.at[12, 6:12].set(e_w)
    b = jnp.concatenate(
        [-pg @ le, -mats.m_eff[:6] @ le, jnp.atleast_1d(model.motor_torque + m[0, 0])]
    )
    z = jnp.linalg.solve(a, b)
    if model.motor.knee_hz is not None:
        t0 = model.motor_torque
        knee, zero = 2 * jnp.pi * model.motor.knee_hz, 2 * jnp.pi * model.motor.zero_hz
        slope = jnp.abs(t0) / (zero - knee)  # -dT/dpsi_dot, in the driven sense
        z_lin = jnp.linalg.solve(
            a.at[12, 12].set(slope), b.at[12].set(t0 * zero / (zero - knee) + m[0, 0])
        )
        z = jnp.where(jnp.sign(t0) * z[12] > knee, z_lin, z)
    xi, l0, psidot = z[:6], z[6:12], z[12]
    loads = le.at[:6].set(l0)
    return xi, psidot, loads


class Instant(NamedTuple):
    """The coupled swimmer at one instant (`instantaneous`), body axes, SI units.

    **Attributes:**
    - `xi`: (6,) body velocity U (m/s) and angular velocity W (rad/s) about the hook base.
    - `psi_dot`: motor rate (rad/s, hook base relative to the body).
    - `loads`: (N+1, 6) rod loads on the fluid (force N, torque N m); node 0 includes the
      joint load.
    - `elastic`: (N+1, 6) elastic (plus contact) loads of the rod.
    - `velocities`: (N+1, 6) node velocities and angular velocities.
    - `x`: (N+1, 3) node positions (m); `q`: (N+1, 4) node frames.
    - `mats`: the `HydroMatrices` at this shape.
    """

    xi: jnp.ndarray
    psi_dot: jnp.ndarray
    loads: jnp.ndarray
    elastic: jnp.ndarray
    velocities: jnp.ndarray
    x: jnp.ndarray
    q: jnp.ndarray
    mats: HydroMatrices


def instantaneous(model: FlickSwimmer, t, v, mats=None, elastic=None, contact=None) -> Instant:
    """The swimmer's velocities and loads at time t and flat state v (module doc), compiled
    once per model shape.

    **Arguments:** `model`, `t` (s), `v` (flat state, `unpack`), optional `mats`
    (`HydroMatrices` at v's shape), `elastic` ((N+1, 6) elastic loads to use instead of the
    rod's, e.g. linearized for a Jacobian), `contact` ((N+1, 3) contact forces to use).
    **Returns:** `Instant`.

    These are the right-hand side's velocities at the state v. At a state saved by
    `simulate` they are not the trajectory's: the W-method ends each step O(h^2) off the
    quasi-static shape of the stiff elastic modes, and the velocity there is stiffness x
    offset, which does not vanish for a stiff rod (the body speed several % low with 0.1 ms
    steps). Mean speeds and rates come from the trajectory (net displacement, motor angle
    turned)."""
    t, v = jnp.asarray(t, float), jnp.asarray(v, float)
    return _instantaneous_jit(model, t, v, mats, elastic, contact)


def _instantaneous(model, t, v, mats=None, elastic=None, contact=None) -> Instant:
    """`instantaneous` traced inline (the right-hand side's own graph)."""
    _, _, psi, y, p = unpack(model, v)
    x, q = body_frame_rod(model, psi, y, p)
    mats = hydro_matrices(model, x) if mats is None else mats
    if elastic is None:
        g, m = model.rod_at(t).loads(x, q)
    else:
        g, m = elastic[:, :3], elastic[:, 3:]
    g = g + (contact_forces(model, x) if contact is None else contact)
    xi, psidot, loads = _solve_joint(model, mats, g, m)
    vel = (mats.g @ xi + mats.m_eff @ loads).reshape(-1, 6)
    return Instant(xi, psidot, loads.reshape(-1, 6), jnp.concatenate([g, m], 1), vel, x, q, mats)


_instantaneous_jit = eqx.filter_jit(_instantaneous)


def body_forces(model: FlickSwimmer, x, xi, loads):
    """Body surface point forces f (n_b, 3) = A_bb^{-1} (K xi - A_br L) (for diagnostics)."""
    k = rigid_modes(model.body_points, jnp.zeros(3))
    a_rb = rod_body_mobility(model, x)
    return (model.body_inverse @ (k @ xi - a_rb.T @ loads.reshape(-1))).reshape(-1, 3)


def _rhs(model, t, v, mats=None, elastic=None, contact=None):
    xo, qb, psi, y, p = unpack(model, v)
    st = _instantaneous(model, t, v, mats, elastic, contact)
    xi, psidot, vel, x = st.xi, st.psi_dot, st.velocities, st.x
    u, w = vel[:, :3], vel[:, 3:]
    uu, ww = xi[:3], xi[3:]
    qpsi_c = qconj(qaxisangle(EX, psi))
    urel = u - uu - jnp.cross(ww, x) - psidot * jnp.cross(EX, x)
    wrel = w - ww - psidot * EX
    dy = qrotate(qpsi_c[None], urel[1:]) / UM
    dp = qdot_from_omega(p, qrotate(qpsi_c[None], wrel[1:]))
    dxo = qrotate(qb, uu) / UM
    dqb = qdot_from_omega(qb, qrotate(qb, ww))
    return jnp.concatenate([dxo, dqb, jnp.atleast_1d(psidot), dy.reshape(-1), dp.reshape(-1)])


def _x_of(model, v):
    _, _, psi, y, p = unpack(model, v)
    return body_frame_rod(model, psi, y, p)[0]


def _mats_of(model, v):
    return hydro_matrices(model, _x_of(model, v))


def _elastic_loads(model, t, v):
    """Elastic loads (N+1, 6) of the rod on the fluid at the flat state v (body axes)."""
    _, _, psi, y, p = unpack(model, v)
    x, q = body_frame_rod(model, psi, y, p)
    g, m = model.rod_at(t).loads(x, q)
    return jnp.concatenate([g, m], 1)


def _colouring(model):
    """Seeds and decompression of the banded elastic Jacobian (NumPy, static).

    The loads of node r depend on nodes r-1, r, r+1 (the energy couples neighbours only),
    on psi (which turns every node) and not on the body pose. Nodes k = 1..N of one colour
    k mod 3 never share a row, so 1 + 3 x 7 directional derivatives give every column:
    seeds (n_state, 22), `col` (n_state,) the seed of each column (-1: zero column) and
    `mask` (6 (N+1), n_state) the rows each column reaches.
    """
    n = _sizes(model)
    n_state = 8 + 7 * n
    seeds = np.zeros((n_state, 22))
    col = np.full(n_state, -1)
    mask = np.zeros((6 * (n + 1), n_state), dtype=bool)
    seeds[7, 0], col[7], mask[:, 7] = 1.0, 0, True
    rows = np.repeat(np.arange(n + 1), 6)
    for k in range(1, n + 1):
        pos = [8 + 3 * (k - 1) + i for i in range(3)]
        idx = pos + [8 + 3 * n + 4 * (k - 1) + i for i in range(4)]
        for j, i in enumerate(idx):
            seeds[i, 1 + 7 * (k % 3) + j] = 1.0
            col[i] = 1 + 7 * (k % 3) + j
            mask[:, i] = np.abs(rows - k) <= 1
    return seeds, col, mask


def elastic_jacobian(model: FlickSwimmer, t, v):
    """d(elastic loads)/d(state) (6 (N+1), n_state) by 22 coloured directional derivatives
    (`_colouring`) instead of one per state variable; equals `jax.jacfwd` of the loads."""
    seeds, col, mask = _colouring(model)
    f = lambda vv: _elastic_loads(model, t, vv).reshape(-1)  # noqa: E731
    cols = jax.vmap(lambda s: jax.jvp(f, (v,), (s,))[1], out_axes=1)(jnp.asarray(seeds.T))
    cols = jnp.concatenate([cols, jnp.zeros((cols.shape[0], 1))], 1)  # col -1: zeros
    return jnp.where(jnp.asarray(mask), cols[:, jnp.asarray(col)], 0.0)


def _derivs(model, t, v, mats=None, jacobian="dense"):
    mats = _mats_of(model, v) if mats is None else mats
    if jacobian == "coloured":
        # J = d f / dv with the elastic and contact loads linearized around v: the elastic
        # part by colouring, the contact part as (d contact / dx) (dx / dv) (closed-form
        # blocks, `contact_jacobian`), zero (and skipped) while nothing touches
        el0 = _elastic_loads(model, t, v)
        jel = elastic_jacobian(model, t, v)
        x0 = _x_of(model, v)
        fc0 = contact_forces(model, x0)
        jx = jax.jacfwd(lambda vv: _x_of(model, vv).reshape(-1))(v)
        hc = jax.lax.cond(
            contact_energy(model, x0) > 0,
            lambda: contact_jacobian(model, x0),
            lambda: jnp.zeros((x0.size, x0.size)),
        )
        jc = hc @ jx
        f0, ft = jax.jvp(lambda tt: _rhs(model, tt, v, mats), (t,), (jnp.ones_like(t),))

        def lin(vv):
            dv = vv - v
            el = el0 + (jel @ dv).reshape(el0.shape)
            return _rhs(model, t, vv, mats, el, fc0 + (jc @ dv).reshape(fc0.shape))

        return f0, ft, jax.jacfwd(lin)(v)
    f0, ft = jax.jvp(lambda tt: _rhs(model, tt, v, mats), (t,), (jnp.ones_like(t),))
    jm = jax.jacfwd(lambda vv: _rhs(model, t, vv, mats))(v)
    return f0, ft, jm


def _project(model, v):
    n = _sizes(model)
    qb = qnormalize(v[3:7])
    p = qnormalize(v[8 + 3 * n :].reshape(n, 4)).reshape(-1)
    return v.at[3:7].set(qb).at[8 + 3 * n :].set(p)


def lab_rod(model: FlickSwimmer, v):
    """Rod nodes (N+1, 3) m and frames in the lab frame, and the body pose (x_o, q_b)."""
    xo, qb, psi, y, p = unpack(model, v)
    x, q = body_frame_rod(model, psi, y, p)
    return xo + qrotate(qb[None], x), qmul(jnp.broadcast_to(qb, q.shape), q), xo, qb
