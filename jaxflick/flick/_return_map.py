"""The return map of the coupled swimmer at the motor-angle section, and its shape chart.

**Section and map.** In a forward run the motor angle psi grows monotonically (psi_dot > 0),
so psi serves as the independent variable: dv/dpsi = f(v) / psi_dot(v), with f the coupled
swimmer's right-hand side (`_dynamics` module doc) and the time an extra state (dt/dpsi = 1 /
psi_dot). One revolution, psi -> psi + 2 pi, is then exactly one passage between sections
psi = 0 mod 2 pi, with no event detection: `n_steps` equal ROS2 steps in psi
(`jaxflick.rod.rosenbrock_solve`, every step accepted, the hydrodynamic matrices evaluated at the
stage point and reused at the next step as `simulate`'s "reuse" stepper, the banded elastic
Jacobian coloured). The return map P is a pure function of the shape, jit-able and
differentiable in forward mode (`jax.jvp`, `jax.jacfwd`). The hook stiffness must be constant
(`ConstantStiffness`): with EI(t) there is no periodic orbit.

**Shape coordinates** (`ShapeChart`). The shape is the rod's nodes 1..N in the motor frame:
positions Y_k and frames p_k (`unpack`). u = (Y / L_H (3N), g (3N)): positions in units of
the hook length L_H, frames as p_k = n([1, g_k / 2]) c_k (n: normalization) with g_k = 2
tan(phi_k / 2) e_k the Gibbs vector of the rotation (angle phi_k about e_k) from a centre frame
c_k: equal to the rotation vector (rad) to first order, regular for |phi_k| < pi.

**Neutral multipliers that symmetry gives, and why none is left in P:**
- The lab pose (x_o, q_b): Stokes flow and the swimmer are invariant under rigid motions, so
  the pose never enters the shape dynamics and the full-state map has 6 neutral multipliers
  (3 translations, 3 rotations; on the unit circle). u drops the pose: each revolution starts
  at the origin with the identity orientation, and its rigid drift is reported
  (`PeriodicOrbit.displacement`, `rotation`).
- The quaternion norms: the flow preserves |p_k| (N multipliers exactly 1) and the stepper's
  projection resets it (multipliers 0). The chart has 3 coordinates per frame, tangent to
  the unit sphere.
- The phase along the orbit (the multiplier 1 of an autonomous periodic orbit seen at a fixed
  time): the section is psi itself, so there is none. The shape dynamics in the motor frame
  depend on psi only through the discretized body (an exactly axisymmetric body would make
  them autonomous and the orbit an equilibrium, again without a neutral direction).
- Node 0, the hook base, is the joint, fixed in the motor frame (`_dynamics`): no rigid
  motion of the rod relative to the body is free. Every multiplier of P is physical.

**Extrapolation in the step** (`richardson`). The map's global error in the psi step h is
c2 h^2 + c3 h^3 + ... (ROS2 is second order), and the leading multipliers of a slow,
oscillating mode converge slowly in `n_steps` (the stepper damps it). One compiled piece of
`n_steps` steps over any psi interval gives the maps P_k with the revolution cut into k
pieces (k n_steps steps); Richardson's combinations cancel the leading terms: level 1
(4 P_2 - P_1) / 3 (error O(h^3)), level 2 (32 P_4 - 12 P_2 + P_1) / 21 (cancels h^3 too).
The combination is itself a smooth map of the shape, so its fixed point and its Jacobian's
eigenvalues (the orbit and multipliers) carry the higher order; comparing levels measures
the error that remains.

The orbit and its multipliers: `_floquet`; the onset k_H**: `_onset`. References:
docs/references.md, "Coupled model, its stability".
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ..geometry import qconj, qmul, qnormalize, qrotate
from ..rod import rosenbrock_solve
from ._dynamics import _derivs, _mats_of, _project, _rhs, pack, unpack
from ._model import FlickSwimmer
from ._stiffness import ConstantStiffness

__all__ = ["RICHARDSON_WEIGHTS", "Revolution", "ShapeChart", "shape_chart", "return_map"]

_TWO_PI = 2.0 * np.pi
#: atol that turns rosenbrock_solve's error control off (every step accepted unless non-finite)
_NO_CONTROL = 1e300
#: Richardson weights {pieces k: weight of P_k} by level (module doc): level 1 cancels the h^2
#: term of the global error, level 2 the h^3 term too
#: the default map: 8 pieces of 24 ROS2 steps (192 per revolution), chosen from the step
#: convergence of the leading multiplier (benchmarks/flick_floquet.py --convergence, results
#: in benchmarks/results_flick_floquet_convergence*.md); check other models likewise
DEFAULT_STEPS, DEFAULT_PIECES = 24, 8
RICHARDSON_WEIGHTS = {
    0: {1: 1.0},
    1: {1: -1.0 / 3.0, 2: 4.0 / 3.0},
    2: {1: 1.0 / 21.0, 2: -12.0 / 21.0, 4: 32.0 / 21.0},
}


def _f64(x):
    """A strongly typed float64 scalar (a weakly typed Python float would retrace the jit)."""
    return jnp.asarray(x, dtype=jnp.float64)


# ------------------------------------------------------------------------------ the map
#: the elastic Jacobian of the ROS2 W-matrix (`simulate`'s `jacobian`)
_JACOBIAN = "coloured"


def _system(model):
    """(fun, derivs, aux, project) of `rosenbrock_solve` for w = (v, t) with psi as the variable."""
    t0 = jnp.asarray(0.0)  # constant EI: the right-hand side does not depend on t

    def extend(f):
        return jnp.concatenate([f, jnp.ones(1)]) / f[7]  # f[7] = psi_dot

    def fun(s, w, mats):
        del s
        return extend(_rhs(model, t0, w[:-1], mats))

    def derivs(s, w, mats):
        del s
        f, _, jm = _derivs(model, t0, w[:-1], mats, _JACOBIAN)
        g = extend(f)
        # d(f_ext / psi_dot)/dv = (J_ext - g (d psi_dot/dv)^T) / psi_dot; t is not an input
        j_ext = jnp.concatenate([jm, jnp.zeros((1, jm.shape[1]))])
        jv = (j_ext - jnp.outer(g, jm[7])) / f[7]
        return g, jnp.zeros_like(g), jnp.concatenate([jv, jnp.zeros((jv.shape[0], 1))], 1)

    def aux(w):
        return _mats_of(model, w[:-1])

    def project(w):
        return jnp.concatenate([_project(model, w[:-1]), w[-1:]])

    return fun, derivs, aux, project


def _flow(model, v0, psi1, n_steps):
    """Flat state v0 (motor angle psi0 = v0[7]) carried to psi1 > psi0 in `n_steps` equal ROS2
    steps of psi. Returns (states (n_steps, n_state) at the step ends, times (n_steps,) s)."""
    psi0 = v0[7]
    h = (psi1 - psi0) / n_steps
    ts = (psi0 + h * jnp.arange(1, n_steps + 1)).at[-1].set(psi1)
    fun, derivs, aux, project = _system(model)
    ws, st = rosenbrock_solve(
        fun,
        psi0,
        jnp.concatenate([v0, jnp.zeros(1)]),
        ts,
        rtol=0.0,
        atol=_NO_CONTROL,
        dt0=1.5 * h,  # > h: every step is clipped to end on the next ts
        dt_max=1.5 * h,
        max_steps=n_steps,
        project=project,
        derivs=derivs,
        aux=aux,
    )
    ws = eqx.error_if(
        ws,
        st["hit_max_steps"],
        "flick return map: a step gave a non-finite state (motor not turning forward, or "
        "too few steps per revolution)",
    )
    return ws[:, :-1], ws[:, -1]


class Revolution(NamedTuple):
    """One revolution from `return_map`: `state` (n_state,) the flat state at psi + 2 pi (pose
    carried on), `period` (s), `states` (n_steps, n_state) at the ends of the psi steps and
    `times` (n_steps,) s since the start."""

    state: jnp.ndarray
    period: jnp.ndarray
    states: jnp.ndarray
    times: jnp.ndarray


def _check_model(model):
    if not isinstance(model, FlickSwimmer):
        raise ValueError(f"model must be a FlickSwimmer; got {type(model).__name__}")
    if not isinstance(model.hook_stiffness, ConstantStiffness):
        raise ValueError(
            f"model.hook_stiffness = {type(model.hook_stiffness).__name__} is invalid: a "
            "periodic orbit needs ConstantStiffness"
        )


def _check_int(name, value, low):
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < low:
        raise ValueError(f"{name} = {value!r} is invalid: it must be an integer >= {low}")


def _check_richardson(richardson):
    if isinstance(richardson, bool) or richardson not in RICHARDSON_WEIGHTS:
        raise ValueError(
            f"richardson = {richardson!r} is invalid: it must be one of "
            f"{sorted(RICHARDSON_WEIGHTS)} (extrapolation levels)"
        )


def return_map(
    model: FlickSwimmer,
    v,
    *,
    n_steps: int = DEFAULT_STEPS,
    richardson: int = 0,
    pieces: int = DEFAULT_PIECES,
) -> Revolution:
    """One revolution of the coupled swimmer, motor angle psi -> psi + 2 pi (module doc).

    **Arguments:** `model` (constant hook stiffness, forward run), `v` (flat state, `unpack`;
    its psi is where the revolution starts), `n_steps` (static int >= 4, ROS2 steps per piece;
    the default map is `DEFAULT_STEPS` x `DEFAULT_PIECES`),
    `richardson` (0, 1, 2: extrapolation level in the step, module doc), `pieces` (int >= 1:
    the revolution in that many pieces of `n_steps` steps, one compiled piece).
    **Returns:** `Revolution`; with `richardson` > 0 or `pieces` > 1 its `state` and `period`
    are those of that map, `states` and `times` those of the plain `n_steps` revolution.
    **Raises:** `ValueError` for bad arguments.
    """
    _check_model(model)
    _check_int("n_steps", n_steps, 4)
    _check_richardson(richardson)
    _check_int("pieces", pieces, 1)
    v = jnp.asarray(v, float)
    _, states, times = _carry(model, v, v[7] + _TWO_PI, n_steps)
    if richardson == 0 and pieces == 1:
        return Revolution(states[-1], times[-1], states, times)
    chart = shape_chart(model, v)
    u = chart.coordinates(model, v)
    p, x, q, period = _map_coordinates(model, chart, u, n_steps, richardson, pieces)
    xo, qb = v[:3], unpack(model, v)[1]
    end = chart.state(model, p, v[7] + _TWO_PI)
    end = end.at[:3].set(xo + qrotate(qb, x)).at[3:7].set(qmul(qb, q))
    return Revolution(end, period, states, times)


def _carry(model, v, psi1, n_steps):
    """Flat state v carried from its psi to psi1 (> psi) by the compiled revolution, its pose
    composed on afterwards (the shape dynamics do not depend on it). Returns (shape
    coordinates at psi1 in the chart of v, states (n_steps, n_state), times (n_steps,))."""
    chart = shape_chart(model, v)
    u = chart.coordinates(model, v)
    (p, (states, times)), _ = _revolution_jvp(
        model, chart, u, jnp.zeros_like(u), _f64(v[7]), _f64(psi1), int(n_steps)
    )
    _check_forward(times)
    xo, qb = v[:3], unpack(model, v)[1]
    n = states.shape[0]
    pos = xo + qrotate(jnp.broadcast_to(qb, (n, 4)), states[:, :3])
    quat = qmul(jnp.broadcast_to(qb, (n, 4)), states[:, 3:7])
    return p, states.at[:, :3].set(pos).at[:, 3:7].set(quat), times


# ------------------------------------------------------------------------------ the chart
class ShapeChart(eqx.Module):
    """Coordinates u (6N,) of the rod's shape at a section (module doc): u = (Y / L_H (N, 3)
    flattened, g (N, 3) flattened), g_k the Gibbs vector (rad to first order) of frame k
    relative to `centre`. **Fields:** `centre` (N, 4) the frames at g = 0, `length` (m) the
    unit of the positions (the hook length)."""

    centre: jnp.ndarray
    length: jnp.ndarray

    @property
    def size(self) -> int:
        """Number of coordinates, 6N."""
        return 6 * self.centre.shape[0]

    def coordinates(self, model: FlickSwimmer, v):
        """u (6N,) of the flat state v (pose and psi ignored)."""
        _, _, _, y, p = unpack(model, v)
        r = qmul(p, qconj(self.centre))
        g = 2.0 * r[:, 1:] / r[:, :1]
        return jnp.concatenate([(y / self.length).reshape(-1), g.reshape(-1)])

    def state(self, model: FlickSwimmer, u, psi=0.0):
        """The flat state with shape u, motor angle psi, body at the origin, identity pose."""
        del model
        n = self.centre.shape[0]
        y = u[: 3 * n].reshape(n, 3) * self.length
        g = u[3 * n :].reshape(n, 3)
        r = qnormalize(jnp.concatenate([jnp.ones((n, 1)), 0.5 * g], 1))
        return pack(jnp.zeros(3), jnp.array([1.0, 0.0, 0.0, 0.0]), psi, y, qmul(r, self.centre))

    def split(self, du):
        """(node displacements (N, 3) m, frame rotations (N, 3) rad) of a coordinate change du
        (6N,) (real or complex), to first order about the centre."""
        n = self.centre.shape[0]
        return du[: 3 * n].reshape(n, 3) * self.length, du[3 * n :].reshape(n, 3)


def shape_chart(model: FlickSwimmer, v) -> ShapeChart:
    """The `ShapeChart` centred on the frames of the flat state v, positions in hook lengths."""
    _, _, _, _, p = unpack(model, jnp.asarray(v, float))
    return ShapeChart(p, jnp.sum(model.rod.ds[: model.n_hook]))


def _revolution(model, chart, u, psi0, psi1, n_steps):
    """Shape u (chart coordinates) at motor angle psi0, pose at the origin, carried to psi1:
    (coordinates at psi1, (states (n_steps, n_state), times (n_steps,)))."""
    states, times = _flow(model, chart.state(model, u, psi0), psi1, n_steps)
    return chart.coordinates(model, states[-1]), (states, times)


def _revolution_jvp_impl(model, chart, u, du, psi0, psi1, n_steps):
    """((coordinates at psi1, (states, times)), their tangent along du) of `_revolution`."""
    p, dp, aux = jax.jvp(
        lambda x: _revolution(model, chart, x, psi0, psi1, n_steps), (u,), (du,), has_aux=True
    )
    return (p, aux), dp


#: the ONE compiled revolution (with its tangent; a zero tangent for the map alone), shared
#: by `return_map`, the carry to the section, Newton-Krylov and Arnoldi
_revolution_jvp = jax.jit(_revolution_jvp_impl, static_argnames=("n_steps",))


def _pieces_jvp(model, chart, u, du, n_steps, pieces):
    """P_k (k = `pieces` equal psi intervals of `n_steps` steps, one compiled piece) from the
    section psi = 0 and its tangent: (P_k(u), DP_k du, body displacement (3,) and rotation (4,)
    over the revolution in its axes at the start, period)."""
    x, q, period = jnp.zeros(3), jnp.array([1.0, 0.0, 0.0, 0.0]), 0.0
    for k in range(pieces):
        psi0, psi1 = _f64(_TWO_PI * k / pieces), _f64(_TWO_PI * (k + 1) / pieces)
        (u, (states, times)), du = _revolution_jvp(model, chart, u, du, psi0, psi1, n_steps)
        _check_forward(times)
        x, q = x + qrotate(q, states[-1, :3]), qmul(q, states[-1, 3:7])
        period = period + times[-1]
    return u, du, x, q, period


def _extrapolated_jvp(model, chart, u, du, n_steps, richardson, pieces=1):
    """The Richardson combination (`RICHARDSON_WEIGHTS`) of the maps with `pieces` x k pieces,
    of their tangents, body motions (the rotation renormalized) and periods."""
    out = None
    for k, w in RICHARDSON_WEIGHTS[richardson].items():
        part = _pieces_jvp(model, chart, u, du, n_steps, pieces * k)
        out = [w * a for a in part] if out is None else [o + w * a for o, a in zip(out, part)]
    p, dp, x, q, period = out
    return p, dp, x, qnormalize(q), period


def _map_jvp(model, chart, u, du, n_steps, richardson=0, pieces=1):
    """(P(u), DP(u) du) with the section psi = 0 -> 2 pi (in `pieces` pieces of `n_steps`
    steps, extrapolated at `richardson`)."""
    return _extrapolated_jvp(model, chart, u, du, int(n_steps), richardson, pieces)[:2]


def _map_coordinates(model, chart, u, n_steps, richardson=0, pieces=1):
    """(P(u), body displacement (3,) and rotation (4,) over the revolution in its axes at the
    start, period) by the compiled revolution piece (`pieces`, `richardson` as `_map_jvp`)."""
    p, _, x, q, period = _extrapolated_jvp(
        model, chart, u, jnp.zeros_like(u), int(n_steps), richardson, pieces
    )
    return p, x, q, period


def _check_forward(times):
    """The time must grow along the revolution (psi_dot > 0 at every step end)."""
    dt = np.diff(np.concatenate([[0.0], np.asarray(times)]))
    if not np.all(dt > 0):
        raise ValueError(
            f"psi_dot changed sign during the revolution (time steps {dt.min():.2e} s): the "
            "motor must drive forward and the start state must be free of fast transients "
            "(a longer warmup, a guess closer to the orbit)"
        )
