"""Overdamped dynamics of the rod in Stokes flow (Eqs B3-B4) and its stiff time stepping.

State y = (X (N+1, 3) in micrometres, q (N+1, 4) quaternions), time in seconds. At each
instant the rod's loads on the fluid L = (g, m) follow from the energy (`Rod.loads`), and
the couplings' mobility gives the node velocities [u; w] = M L (Eq B3: dX/dt = u; Eq B4:
dq/dt = 1/2 (0, w) q, i.e. dd_i/dt = w x d_i).

Base (s = 0): with a base motion, node 0 follows it exactly (position x_b + R(q_b) x_ref[0],
frame q_b q_ref[0]); its load (g_0, m_0), the reaction of the hook, is unknown and found from
the 6 x 6 condition that node 0 moves with the prescribed velocity and angular velocity:
M_00 L_0 = V_b - M_0r L_r. With `base=None` the rod is free (all loads elastic).

Integration frame: the state is kept in the frame co-moving with the base (see `_rhs`), so
the rigid flagellum is a fixed point and the error control sees only the deformation.

Quaternions: the exact flow of dq/dt = 1/2 (0, w) q keeps |q| constant; every use of q
goes through q / |q| (`qmat`, `nlerp`), so the dynamics do not depend on |q| and the small
drift of |q| left by the integrator is harmless; outputs are renormalized.

Time stepping: diffrax's L-stable ESDIRK `Kvaerno5` (or 3) with the Newton Jacobian of the
full state formed by JAX (`jacfwd` through the energy Hessian and the mobility), a PID
step-size controller on (rtol, atol), so the step is set by the motion rather than by the
stiff stretching/grid-bending modes (which relax in ~1e-9 s). `simulate_euler` is explicit
forward Euler with a fixed tiny step, for validation and benchmarks.
"""

from __future__ import annotations

import diffrax as dfx
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ..geometry import qconj, qdot_from_omega, qmul, qnormalize, qrotate
from ..stokes import rigid_node_modes
from ._base import AbstractBaseMotion
from ._coupling import AbstractCoupling
from ._elastic import Rod
from ._stepper import rosenbrock_solve

UM = 1e-6  # state length unit (m)


class RodState(eqx.Module):
    """Nodes `x` (N+1, 3) in m and unit quaternions `q` (N+1, 4)."""

    x: jnp.ndarray
    q: jnp.ndarray


def initial_state(rod: Rod, base: AbstractBaseMotion | None, t0=0.0) -> RodState:
    """The reference shape placed by the base pose at t0 (identity frame for base=None)."""
    if base is None:
        return RodState(rod.x_ref, rod.q_ref)
    xb, qb = base.pose(jnp.asarray(t0, dtype=jnp.float64))
    x = xb + qrotate(qb[None], rod.x_ref)
    q = qmul(jnp.broadcast_to(qb, rod.q_ref.shape), rod.q_ref)
    return RodState(x, q)


def rigid_state(rod: Rod, base: AbstractBaseMotion, t) -> RodState:
    """The rigid flagellum: reference shape carried by the base pose at time t."""
    return initial_state(rod, base, t)


def _apply_base(rod, base, t, x, q):
    xb, qb, vb, wb = base.state(t)
    r0 = qrotate(qb, rod.x_ref[0])
    x = x.at[0].set(xb + r0)
    q = q.at[0].set(qmul(qb, rod.q_ref[0]))
    v0 = jnp.concatenate([vb + jnp.cross(wb, r0), wb])
    return x, q, v0


def velocities(rod: Rod, coupling: AbstractCoupling, base, t, x, q, mob=None):
    """Node velocities u (N+1, 3) m/s, angular velocities w (N+1, 3) and loads (g, m).

    **Arguments:** `x` (N+1, 3) m, `q` (N+1, 4); with a base, node 0 is overwritten by it;
    `mob` a precomputed (frozen) mobility matrix (default: the coupling's at (x, q)).
    **Returns:** (u, w, g, m); g, m (N+1, 3) the loads on the fluid, node 0's being the base
    reaction that enforces the prescribed base velocity.
    """
    q = qnormalize(q)
    if base is not None:
        x, q, v0 = _apply_base(rod, base, t, x, q)
    g, m = rod.loads(x, q)
    mob = coupling.mobility(x, q) if mob is None else mob
    load = jnp.concatenate([g, m], axis=1).reshape(-1)
    if base is not None:
        rest = load.at[:6].set(0.0)
        l0 = jnp.linalg.solve(mob[:6, :6], v0 - mob[:6] @ rest)
        load = rest.at[:6].set(l0)
    vel = (mob @ load).reshape(-1, 6)
    lo = load.reshape(-1, 6)
    return vel[:, :3], vel[:, 3:], lo[:, :3], lo[:, 3:]


def _base_state(base, t):
    if base is None:
        z = jnp.zeros(3)
        return z, jnp.array([1.0, 0.0, 0.0, 0.0]), z, z
    return base.state(t)


def _to_lab(base, t, yx, yq):
    """Body-frame (co-moving with the base) nodes/frames -> lab nodes (m) and frames."""
    xb, qb, _, _ = _base_state(base, t)
    return xb + qrotate(qb[None], yx), qmul(jnp.broadcast_to(qb, yq.shape), yq)


def _to_body(base, t, x, q):
    xb, qb, _, _ = _base_state(base, t)
    qc = qconj(qb)
    return qrotate(qc[None], x - xb), qmul(jnp.broadcast_to(qc, q.shape), q)


def _rhs(t, y, args, mob=None):
    """Time derivative of the state in the frame co-moving with the base.

    The state is (Y, p): nodes Y (micrometres) and frames p in the base frame, so that
    X = x_b + R_b Y and q = q_b p; then dY/dt = R_b^T (u - V_b - W_b x (X - x_b)) and
    dp/dt = 1/2 (0, R_b^T (w - W_b)) p. The rigid flagellum is a fixed point, so the error
    control sees only the deformation (not the fast rigid spin), and steps are set by it.
    """
    rod, coupling, base = args
    yx, yq = y
    xb, qb, vb, wb = _base_state(base, t)
    x, q = _to_lab(base, t, yx * UM, yq)
    u, w, _, _ = velocities(rod, coupling, base, t, x, q, mob)
    qc = qconj(qb)
    du = qrotate(qc[None], u - vb - jnp.cross(wb, x - xb))
    dw = qrotate(qc[None], w - wb)
    return du / UM, qdot_from_omega(yq, dw)


#: reasons of `RodSolution.result` (index = code)
SIMULATE_RESULTS = (
    "successful",
    "the integration stopped early (max_steps reached or a failed step)",
)


class RodSolution(eqx.Module):
    """Time series: `ts` (T,) s, `x` (T, N+1, 3) m, `q` (T, N+1, 4) unit; `num_steps`,
    `num_rejected` (accepted / rejected steps of the adaptive integrator; Euler: fixed);
    `result` (int code indexing `SIMULATE_RESULTS`, 0: successful; the states after a
    failure are not meaningful)."""

    ts: jnp.ndarray
    x: jnp.ndarray
    q: jnp.ndarray
    num_steps: jnp.ndarray
    num_rejected: jnp.ndarray
    result: jnp.ndarray = eqx.field(default=0, converter=jnp.asarray)


def simulate(
    rod: Rod,
    coupling: AbstractCoupling,
    base: AbstractBaseMotion | None,
    ts,
    *,
    state0: RodState | None = None,
    rtol: float = 1e-3,
    atol: float = 1e-3,
    dt0: float = 1e-5,
    dt_max: float = 1e-3,
    solver: str = "ros2",
    max_steps: int = 100_000,
    loop: str = "while",
    jacobian: str = "frozen",
    adjoint: dfx.AbstractAdjoint | None = None,
    throw: bool = True,
) -> RodSolution:
    """Integrate the rod from ts[0] to ts[-1] with a stiff (implicit) adaptive integrator.

    **Arguments:** `rod`, `coupling` (a or b), `base` (prescribed base motion or None for a
    free rod), `ts` (T,) save times (s), `state0` (default: `initial_state(rod, base,
    ts[0])`), `rtol`/`atol` (step control on the base-frame state; atol in micrometres for
    positions and absolute for quaternion components; the defaults give ~1/90 revolution
    steps and ~1% error on the endpoint displacement, 1e-4 gives ~0.2%), `dt0`
    first step (s), `dt_max` largest step (s), `solver` ("ros2": linearly implicit Rosenbrock
    with JAX Jacobian, `rosenbrock_solve`; "ros34pw2": its third-order W-method, fewer
    steps at tight tolerances; "kvaerno5"/"kvaerno3": diffrax ESDIRK with
    Newton, slower), `max_steps`, `loop` (ros2/ros34pw2: "while", or "scan" for reverse-mode
    gradients), `jacobian` (ros2: "frozen" = mobility frozen in the Jacobian, a W-method
    Jacobian, ROS2 keeps order 2 for any Jacobian; "exact" = full jacfwd),
    `adjoint` (diffrax solvers only;
    default RecursiveCheckpointAdjoint), `throw` (raise when the integration stops early;
    False: return with the failure's code in `result`, e.g. inside `vmap`).
    **Returns:** `RodSolution` at `ts`.
    **Raises:** an equinox runtime error with the reason when `throw` and the run fails.
    """
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    solvers = ("ros2", "ros34pw2", "kvaerno5", "kvaerno3")
    if solver not in solvers:
        raise ValueError(f"solver = {solver!r} invalid; valid: {solvers}")
    if jacobian not in ("frozen", "exact"):
        raise ValueError(f"jacobian = {jacobian!r} invalid; valid: 'frozen', 'exact'")
    for name, v in (("rtol", rtol), ("atol", atol), ("dt0", dt0), ("dt_max", dt_max)):
        check_range(name, v, low=0.0)
    ts_np = np.asarray(ts, dtype=float)
    if ts_np.ndim != 1 or ts_np.size < 2 or np.any(np.diff(ts_np) <= 0):
        raise ValueError(
            f"ts must be a strictly increasing 1-D array of >= 2 times; got shape {ts_np.shape}"
        )
    f = jnp.asarray
    return _simulate(
        rod,
        coupling,
        base,
        f(ts, dtype=jnp.float64),
        state0,
        f(rtol),
        f(atol),
        f(dt0),
        f(dt_max),
        solver,
        int(max_steps),
        loop,
        jacobian,
        adjoint,
        throw,
    )


@eqx.filter_jit
def _simulate(
    rod,
    coupling,
    base,
    ts,
    state0,
    rtol,
    atol,
    dt0,
    dt_max,
    solver,
    max_steps,
    loop,
    jacobian,
    adjoint,
    throw,
):
    s0 = initial_state(rod, base, ts[0]) if state0 is None else state0
    s0 = RodState(*_to_body(base, ts[0], s0.x, s0.q))
    if solver in ("ros2", "ros34pw2"):
        n1 = s0.x.shape[0]
        args = (rod, coupling, base)

        def fun(t, v):
            dx, dq = _rhs(t, (v[: 3 * n1].reshape(n1, 3), v[3 * n1 :].reshape(n1, 4)), args)
            return jnp.concatenate([dx.reshape(-1), dq.reshape(-1)])

        def project(v):
            return jnp.concatenate(
                [v[: 3 * n1], qnormalize(v[3 * n1 :].reshape(n1, 4)).reshape(-1)]
            )

        def jac_frozen(t, v):
            # W-method Jacobian: mobility frozen at v (the stiff part is M d(loads)/dy)
            x, q = _to_lab(
                base, t, v[: 3 * n1].reshape(n1, 3) * UM, qnormalize(v[3 * n1 :].reshape(n1, 4))
            )
            if base is not None:
                x, q, _ = _apply_base(rod, base, t, x, q)
            mob = coupling.mobility(x, q)

            def f(vv):
                dx, dq = _rhs(
                    t, (vv[: 3 * n1].reshape(n1, 3), vv[3 * n1 :].reshape(n1, 4)), args, mob
                )
                return jnp.concatenate([dx.reshape(-1), dq.reshape(-1)])

            return jax.jacfwd(f)(v)

        v0 = jnp.concatenate([(s0.x / UM).reshape(-1), s0.q.reshape(-1)])
        ys, st = rosenbrock_solve(
            fun,
            ts[0],
            v0,
            ts,
            rtol=rtol,
            atol=atol,
            dt0=dt0,
            dt_max=dt_max,
            max_steps=max_steps,
            project=project,
            loop=loop,
            jac=None if jacobian == "exact" else jac_frozen,
            method=solver,
        )
        if throw:
            ys = eqx.error_if(ys, st["hit_max_steps"], "rod.simulate: max_steps reached")
        xs, qs = jax.vmap(lambda t, a, b: _to_lab(base, t, a * UM, qnormalize(b)))(
            ts, ys[:, : 3 * n1].reshape(-1, n1, 3), ys[:, 3 * n1 :].reshape(-1, n1, 4)
        )
        result = jnp.where(st["hit_max_steps"], 1, 0)
        return RodSolution(ts, xs, qs, st["accepted"], st["rejected"], result)
    y0 = (s0.x / UM, s0.q)
    slv = {"kvaerno5": dfx.Kvaerno5, "kvaerno3": dfx.Kvaerno3}[solver]()
    sol = dfx.diffeqsolve(
        dfx.ODETerm(_rhs),
        slv,
        ts[0],
        ts[-1],
        dt0,
        y0,
        args=(rod, coupling, base),
        saveat=dfx.SaveAt(ts=ts),
        stepsize_controller=dfx.PIDController(rtol=rtol, atol=atol),
        max_steps=max_steps,
        adjoint=dfx.RecursiveCheckpointAdjoint() if adjoint is None else adjoint,
        throw=throw,
    )
    xs, qs = jax.vmap(lambda t, a, b: _to_lab(base, t, a * UM, qnormalize(b)))(ts, *sol.ys)
    result = jnp.where(sol.result == dfx.RESULTS.successful, 0, 1)
    return RodSolution(
        ts, xs, qs, sol.stats["num_accepted_steps"], sol.stats["num_rejected_steps"], result
    )


@eqx.filter_jit
def simulate_euler(
    rod, coupling, base, t0, dt, n_steps: int, n_save: int = 2, state0: RodState | None = None
) -> RodSolution:
    """Explicit forward Euler with fixed step `dt` (s), `n_steps` steps, quaternions
    renormalized every step; saves `n_save` evenly spaced states (including t0 and the end).

    **Returns:** `RodSolution` (`num_steps` = n_steps).
    """
    if n_save < 2 or n_steps % (n_save - 1):
        raise ValueError(
            f"n_save = {n_save} must be >= 2 and n_steps = {n_steps} divisible by n_save - 1"
        )
    t0 = jnp.asarray(t0, dtype=jnp.float64)
    s0 = initial_state(rod, base, t0) if state0 is None else state0
    s0 = RodState(*_to_body(base, t0, s0.x, s0.q))
    args = (rod, coupling, base)
    inner = n_steps // (n_save - 1)

    def step(carry, _):
        t, y = carry
        dx, dq = _rhs(t, y, args)
        y = (y[0] + dt * dx, qnormalize(y[1] + dt * dq))
        return (t + dt, y), None

    def chunk(carry, _):
        carry, _ = jax.lax.scan(step, carry, None, length=inner)
        return carry, carry

    y0 = (s0.x / UM, s0.q)
    _, (tt, (xs, qs)) = jax.lax.scan(chunk, (t0, y0), None, length=n_save - 1)
    ts = jnp.concatenate([t0[None], tt])
    xs = jnp.concatenate([y0[0][None], xs]) * UM
    qs = jnp.concatenate([y0[1][None], qs])
    xs, qs = jax.vmap(lambda t, a, b: _to_lab(base, t, a, b))(ts, xs, qs)
    return RodSolution(ts, xs, qs, jnp.asarray(n_steps), jnp.asarray(0))


def endpoint_displacement(rod: Rod, base: AbstractBaseMotion, sol: RodSolution):
    """|r - r0| at s = L (T,), m: flexible endpoint vs the rigid flagellum at the same time."""
    rig = jax.vmap(lambda t: rigid_state(rod, base, t).x[-1])(sol.ts)
    return jnp.linalg.norm(sol.x[:, -1] - rig, axis=-1)


def arclength_change(sol: RodSolution):
    """Relative change of the polygon length (T,) and max |segment strain| (T,), vs t = ts[0]."""
    seg = jnp.linalg.norm(jnp.diff(sol.x, axis=1), axis=-1)
    total = jnp.sum(seg, axis=1)
    return total / total[0] - 1, jnp.max(jnp.abs(seg / seg[0] - 1), axis=1)


def total_load(x, g, m, origin):
    """Total force (3,) and torque (3,) about `origin` of node loads g, m (n, 3)."""
    return jnp.sum(g, 0), jnp.sum(m + jnp.cross(x - origin, g), 0)


def rigid_resistance(coupling: AbstractCoupling, x, q, origin, nodes: slice = slice(None)):
    """6 x 6 resistance of the rigid node set about `origin`: [F; T] = R [U; W] (on fluid).

    `nodes` (a slice of the N+1 nodes, default all): only these carry loads and move
    rigidly; the others are left out of the fluid (their rows and columns of the mobility).
    """
    mob = coupling.mobility(x, q)
    sel = np.arange(x.shape[0])[nodes]
    idx = (6 * sel[:, None] + np.arange(6)[None, :]).reshape(-1)
    kv = rigid_node_modes(x[sel], origin)
    return kv.T @ jnp.linalg.solve(mob[idx][:, idx], kv)
