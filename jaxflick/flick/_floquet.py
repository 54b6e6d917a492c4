"""Floquet analysis of the coupled swimmer: return map, periodic orbit, multipliers, k_H**.

**Section and map.** In a forward run the motor angle psi grows monotonically (psi_dot > 0),
so psi serves as the independent variable: dv/dpsi = f(v) / psi_dot(v), with f the coupled
swimmer's right-hand side (`_dynamics` module doc) and the time an extra state (dt/dpsi = 1 /
psi_dot). One revolution, psi -> psi + 2 pi, is then exactly one passage between sections
psi = 0 mod 2 pi, with no event detection: `n_steps` equal ROS2 steps in psi
(`jaxflick.rod.ros2_solve`, every step accepted, the hydrodynamic matrices evaluated at the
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

**Periodic orbit** (`periodic_orbit`): the fixed point u* = P(u*) by inexact Newton-Krylov,
each Newton step (DP - I) du = -(P(u) - u) solved by GMRES on matrix-free JVPs of P, from a
short `simulate` run carried to the next section. **Multipliers** (`floquet`): eigenvalues
of the Hessenberg matrix of an Arnoldi iteration (classical Gram-Schmidt twice) on JVPs of P at
u*; the leading ones converge first since most multipliers of the stiff elastic modes are ~0.
GMRES is written on the same Arnoldi process, with the least-squares residual checked at every
step, so it stops at the first JVP that reaches the tolerance (lineax's GMRES runs whole
restart cycles plus a residual product; here one JVP is a whole revolution). Newton, GMRES
and Arnoldi are host loops around ONE compiled JVP of P (and the compiled revolution of
`return_map`): compiling the revolution's JVP dominates the first call, and a loop compiled
around it would compile it again for every solver. **Onset**
(`critical_kh`): k_H** is the root of max|multiplier|(k_H) - 1 by the Illinois (safeguarded
secant) iteration inside a bracket, each evaluation continuing the orbit from the nearest
one. References: docs/references.md, "Coupled model, its stability" (Sanchez et al. 2004,
Viswanath 2007, the ARPACK guide).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ..geometry import qconj, qmul, qnormalize, qrotate
from ..rod import ros2_solve
from ._dynamics import _derivs, _mats_of, _project, _rhs, initial_state, pack, simulate, unpack
from ._model import FlickSwimmer
from ._stiffness import ConstantStiffness

__all__ = [
    "Revolution",
    "ShapeChart",
    "shape_chart",
    "return_map",
    "PeriodicOrbit",
    "periodic_orbit",
    "FloquetResult",
    "floquet",
    "CriticalResult",
    "critical_kh",
    "with_k_h",
]

_TWO_PI = 2.0 * np.pi
#: atol that turns ros2_solve's error control off (every step accepted unless non-finite)
_NO_CONTROL = 1e300


def _f64(x):
    """A strongly typed float64 scalar (a weakly typed Python float would retrace the jit)."""
    return jnp.asarray(x, dtype=jnp.float64)


# ------------------------------------------------------------------------------ the map
#: the elastic Jacobian of the ROS2 W-matrix (`simulate`'s `jacobian`)
_JACOBIAN = "coloured"


def _system(model):
    """(fun, derivs, aux, project) of `ros2_solve` for w = (v, t) with psi as the variable."""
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
    ws, st = ros2_solve(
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


def return_map(model: FlickSwimmer, v, *, n_steps: int = 32) -> Revolution:
    """One revolution of the coupled swimmer, motor angle psi -> psi + 2 pi (module doc).

    **Arguments:** `model` (constant hook stiffness, forward run), `v` (flat state, `unpack`;
    its psi is where the revolution starts), `n_steps` (static int >= 4, ROS2 steps).
    **Returns:** `Revolution`.
    **Raises:** `ValueError` for bad arguments.
    """
    _check_model(model)
    _check_int("n_steps", n_steps, 4)
    v = jnp.asarray(v, float)
    _, states, times = _carry(model, v, v[7] + _TWO_PI, n_steps)
    return Revolution(states[-1], times[-1], states, times)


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


def _map_jvp(model, chart, u, du, n_steps):
    """(P(u), DP(u) du) with the section psi = 0 -> 2 pi."""
    (p, _), dp = _revolution_jvp(model, chart, u, du, _f64(0.0), _f64(_TWO_PI), n_steps)
    return p, dp


def _arnoldi(matvec, v0, m, stop=None):
    """Up to `m` steps of Arnoldi on `matvec` from v0, classical Gram-Schmidt twice (CGS2).

    A host loop (NumPy) around `matvec`, so one compiled JVP of P serves every Krylov
    iteration. Stops early at breakdown (an invariant subspace: |w| <= 1e-13 |A q_j|) or when
    `stop(h, j)` is true after column j. **Returns:** (q (k+1, n) orthonormal rows, h (k+1, k)
    upper Hessenberg with A q[:k]^T = q^T h, k the steps taken (= matvecs), breakdown).
    """
    v0 = np.asarray(v0, float)
    q = np.zeros((m + 1, v0.size))
    h = np.zeros((m + 1, m))
    q[0] = v0 / np.linalg.norm(v0)
    for j in range(m):
        w = np.asarray(matvec(q[j]), float)
        w_norm = np.linalg.norm(w)
        for _ in range(2):  # CGS2: the second pass restores orthogonality to round-off
            c = q[: j + 1] @ w
            w = w - c @ q[: j + 1]
            h[: j + 1, j] += c
        beta = np.linalg.norm(w)
        h[j + 1, j] = beta
        if beta <= 1e-13 * w_norm:
            return q[: j + 1], h[: j + 1, : j + 1], j + 1, True
        q[j + 1] = w / beta
        if stop is not None and stop(h[: j + 2, : j + 1], j):
            return q[: j + 2], h[: j + 2, : j + 1], j + 1, False
    return q, h, m, False


def _gmres(matvec, b, m, rtol):
    """min |b - A x| over the Krylov space of A and b (x0 = 0, no restart, at most m steps),
    stopping at the first step whose least-squares residual is <= rtol |b|. **Returns:**
    (x, matvecs, relative residual)."""
    b = np.asarray(b, float)
    beta = np.linalg.norm(b)

    def lsq(h):
        e1 = np.zeros(h.shape[0])
        e1[0] = beta
        y = np.linalg.lstsq(h, e1, rcond=None)[0]
        return y, np.linalg.norm(e1 - h @ y)

    q, h, k, _ = _arnoldi(matvec, b, m, lambda h, j: lsq(h)[1] <= rtol * beta)
    y, res = lsq(h)
    return q[: y.size].T @ y, k, res / beta


# ------------------------------------------------------------------------------ the orbit
class PeriodicOrbit(eqx.Module):
    """The swimmer's relative periodic orbit at the section psi = 0 mod 2 pi.

    **Attributes:** `state` (n_state,) flat state on the orbit at psi = 0 (body at the origin,
    identity pose); `chart` (`ShapeChart` centred on it); `residual` |P(u) - u| (2-norm in
    the chart's nondimensional coordinates) at the last Newton iterate; `newton_steps`;
    `jvps` (JVPs of P in the GMRES solves); `maps` (evaluations of P without tangent);
    `converged` (residual <= tol); `period` (s, of one revolution); `displacement` (3,) m and
    `rotation` (4,) quaternion: the rigid motion of the body over one revolution, in its axes
    at the start; `k_h` (EI / (|M_M| L_H) of the model).
    """

    state: jnp.ndarray
    chart: ShapeChart
    residual: jnp.ndarray
    newton_steps: jnp.ndarray
    jvps: jnp.ndarray
    maps: jnp.ndarray
    converged: jnp.ndarray
    period: jnp.ndarray
    displacement: jnp.ndarray
    rotation: jnp.ndarray
    k_h: jnp.ndarray


def _newton_krylov(model, chart, u, r, n_steps, tol, max_newton, krylov_dim, gmres_rtol):
    """Inexact Newton from u with residual r = P(u) - u. Returns (u, |r|, steps, JVPs, maps).

    Stops at tol, at max_newton, or when a step no longer reduces the residual (0.9x)."""
    res, prev = float(np.linalg.norm(r)), np.inf
    it = jvps = maps = 0
    while res > tol and it < max_newton and res < 0.9 * prev and np.isfinite(res):

        def matvec(d, u=u):
            return _map_jvp(model, chart, u, jnp.asarray(d), n_steps)[1] - d

        du, k, _ = _gmres(matvec, -r, krylov_dim, gmres_rtol)
        u = u + jnp.asarray(du)
        r = _map_coordinates(model, chart, u, n_steps)[0] - u
        prev, res = res, float(jnp.linalg.norm(r))
        it, jvps, maps = it + 1, jvps + k, maps + 1
    return u, res, it, jvps, maps


def _map_coordinates(model, chart, u, n_steps):
    """(P(u), flat end state, period) by the compiled revolution."""
    (p, (states, times)), _ = _revolution_jvp(
        model, chart, u, jnp.zeros_like(u), _f64(0.0), _f64(_TWO_PI), int(n_steps)
    )
    _check_forward(times)
    return p, states[-1], times[-1]


def _check_forward(times):
    """The time must grow along the revolution (psi_dot > 0 at every step end)."""
    dt = np.diff(np.concatenate([[0.0], np.asarray(times)]))
    if not np.all(dt > 0):
        raise ValueError(
            f"psi_dot changed sign during the revolution (time steps {dt.min():.2e} s): the "
            "motor must drive forward and the start state must be free of fast transients "
            "(a longer warmup, a guess closer to the orbit)"
        )


def _carry_to_section(model, v, n_steps):
    """v carried forward to the next section psi = 0 mod 2 pi (unchanged if on one)."""
    psi = float(v[7])
    gap = (-psi) % _TWO_PI
    if gap < 1e-9 or _TWO_PI - gap < 1e-9:
        return v
    return _carry(model, v, psi + gap, n_steps)[1][-1]


def periodic_orbit(
    model: FlickSwimmer,
    *,
    guess=None,
    warmup: float = 1e-3,
    tilt: float = 0.0,
    n_steps: int = 32,
    tol: float = 1e-10,
    max_newton: int = 12,
    krylov_dim: int = 40,
    gmres_rtol: float = 1e-6,
    throw: bool = True,
) -> PeriodicOrbit:
    """The relative periodic orbit of a forward run: the fixed point of the return map P.

    Inexact Newton on P(u) - u = 0 in the shape coordinates of `ShapeChart`, each linear
    step by GMRES on JVPs of P (module doc), from a `simulate` run of `warmup` from `guess`
    (or `initial_state(model, tilt)`), carried on to the next section.

    **Arguments:**
    - `model`: the swimmer (`ConstantStiffness` hook; motor driving forward).
    - `guess`: flat state to start from (e.g. a neighbouring k_H's `PeriodicOrbit.state`;
      default `initial_state(model, tilt)`), run for `warmup` (s, > 0; 0 allowed with a
      guess: none) by `simulate` and carried on to the next section.
    - `tilt` (rad): the initial hook deflection when `guess` is None.
    - `n_steps`: ROS2 steps per revolution (static int >= 4).
    - `tol`: Newton stops at |P(u) - u| <= tol (nondimensional 2-norm).
    - `max_newton` (>= 1), `krylov_dim` (most GMRES steps per Newton step, >= 2),
      `gmres_rtol` (relative residual of each linear solve, in (0, 1)).
    - `throw`: raise when Newton does not reach `tol` (else see `converged`).

    **Returns:** `PeriodicOrbit`.
    **Raises:** `ValueError` for bad arguments, or where psi_dot changes sign (a motor that
    does not drive forward); `RuntimeError` when Newton fails and `throw`.
    """
    _check_model(model)
    _check_int("n_steps", n_steps, 4)
    _check_int("max_newton", max_newton, 1)
    _check_int("krylov_dim", krylov_dim, 2)
    check_range("tol", tol, high=1.0)
    check_range("gmres_rtol", gmres_rtol, high=1.0, high_inclusive=False)
    check_range("warmup", warmup, low_inclusive=guess is not None, high=1.0, unit="s")
    # the warm-up relaxes the fast modes (the hook's twist, stretching) that a fixed step in
    # psi cannot follow: e.g. a neighbouring k_H's orbit carries the other k_H's twist
    v = initial_state(model, tilt) if guess is None else jnp.asarray(guess, float)
    if warmup > 0:
        v = jnp.asarray(simulate(model, np.array([0.0, float(warmup)]), state0=v).ys[-1])
    if not float(v[7]) >= 0.0:
        raise ValueError(
            f"motor angle psi = {float(v[7])!r} at the start (guess or warm-up end) is "
            "invalid: need psi >= 0, a motor turning forward"
        )
    v = _carry_to_section(model, v, n_steps)
    chart = shape_chart(model, v)
    u0 = chart.coordinates(model, v)
    p0, _, period = _map_coordinates(model, chart, u0, n_steps)
    u, res, it, jvps, maps = _newton_krylov(
        model,
        chart,
        u0,
        p0 - u0,
        int(n_steps),
        float(tol),
        int(max_newton),
        min(int(krylov_dim), chart.size),
        float(gmres_rtol),
    )
    v_star = chart.state(model, u)
    _, v_end, period = _map_coordinates(model, chart, u, n_steps)
    converged = bool(res <= tol)
    if throw and not converged:
        raise RuntimeError(
            f"periodic_orbit: Newton-Krylov stopped at residual {float(res):.3e} > tol = "
            f"{tol:.1e} after {int(it)} steps; raise max_newton or krylov_dim, or start "
            "closer (guess, warmup)"
        )
    return PeriodicOrbit(
        state=v_star,
        chart=shape_chart(model, v_star),
        residual=jnp.asarray(res),
        newton_steps=jnp.asarray(it),
        jvps=jnp.asarray(jvps),
        maps=jnp.asarray(maps + 2),
        converged=jnp.asarray(converged),
        period=period,
        displacement=v_end[:3] * 1e-6,
        rotation=unpack(model, v_end)[1],
        k_h=model.k_h(0.0),
    )


# ------------------------------------------------------------------------------ multipliers
class FloquetResult(eqx.Module):
    """The leading Floquet multipliers of the coupled swimmer's periodic orbit.

    **Attributes:** `orbit` (`PeriodicOrbit`); `multipliers` (k,) complex, largest modulus
    first; `spectral_radius` (largest modulus); `ritz_residuals` (k,) |DP x - rho x| of each
    unit Ritz vector x (the Arnoldi error bound); `modes` (k, 6N) complex Ritz vectors in the
    orbit's chart coordinates (`ShapeChart.split` gives node displacements and frame
    rotations); `angle` (rad, |arg| of the leading multiplier: the turn of the mode per
    revolution); `krylov_steps` (Arnoldi steps = JVPs of P; fewer than `krylov_dim` at
    breakdown, when the Krylov space is invariant because all but a few multipliers vanish to
    round-off: those are then exact, and any missing ones are reported as 0); `k_h`.
    """

    orbit: PeriodicOrbit
    multipliers: jnp.ndarray
    spectral_radius: jnp.ndarray
    ritz_residuals: jnp.ndarray
    modes: jnp.ndarray
    angle: jnp.ndarray
    krylov_steps: jnp.ndarray
    k_h: jnp.ndarray


def _ritz(model, chart, v_star, n_steps, krylov_dim, start):
    """Arnoldi on JVPs of P at the orbit: (Ritz values, residual bounds, vectors, steps),
    largest modulus first."""
    u_star = chart.coordinates(model, v_star)

    def matvec(d):
        return _map_jvp(model, chart, u_star, jnp.asarray(d), n_steps)[1]

    q, h, k, breakdown = _arnoldi(matvec, start, krylov_dim)
    lam, y = np.linalg.eig(h[:k, :k])
    order = np.argsort(-np.abs(lam))
    lam, y = lam[order], y[:, order]
    # |DP x - lam x| = |h_{k+1,k}| |y_k| for the unit Ritz vector x (0 at breakdown: exact)
    resid = (0.0 if breakdown else abs(h[k, k - 1])) * np.abs(y[k - 1])
    return lam, resid, (q[:k].T @ y).T, k


def floquet(
    model: FlickSwimmer,
    *,
    orbit: PeriodicOrbit | None = None,
    n_multipliers: int = 6,
    krylov_dim: int = 30,
    n_steps: int = 32,
    seed: int = 0,
    **orbit_kwargs,
) -> FloquetResult:
    """Leading Floquet multipliers of the forward run's periodic orbit (module doc).

    Eigenvalues of the `krylov_dim` x `krylov_dim` Hessenberg matrix of Arnoldi on JVPs of
    the return map P at the fixed point (its chart centred there), from a random start.
    They are the multipliers of the discrete map: `n_steps` sets how close they are to the
    flow's, so compare two values of it (benchmarks/results_flick_floquet*.md).

    **Arguments:** `model`; `orbit` (default: `periodic_orbit(model, n_steps=n_steps,
    **orbit_kwargs)`); `n_multipliers` (k >= 1, < `krylov_dim`); `krylov_dim` (Arnoldi steps,
    in [k + 1, 6N]); `n_steps` (ROS2 steps per revolution, as the orbit's); `seed` (the
    random start vector).
    **Returns:** `FloquetResult`.
    **Raises:** `ValueError` for bad arguments.
    """
    _check_model(model)
    _check_int("n_steps", n_steps, 4)
    _check_int("n_multipliers", n_multipliers, 1)
    _check_int("krylov_dim", krylov_dim, n_multipliers + 1)
    size = 6 * (model.n_nodes - 1)
    if krylov_dim > size:
        raise ValueError(
            f"krylov_dim = {krylov_dim} is invalid: at most the {size} shape coordinates"
        )
    if orbit is None:
        orbit = periodic_orbit(model, n_steps=n_steps, **orbit_kwargs)
    chart = orbit.chart
    start = np.random.default_rng(int(seed)).standard_normal(chart.size)
    lam, resid, modes, k = _ritz(model, chart, orbit.state, int(n_steps), int(krylov_dim), start)
    k_out = int(n_multipliers)
    # at breakdown (the Krylov space invariant) the missing multipliers are 0 to round-off
    pad = max(0, k_out - lam.size)
    lam = np.concatenate([lam, np.zeros(pad)])
    resid = np.concatenate([resid, np.zeros(pad)])
    modes = np.concatenate([modes, np.zeros((pad, chart.size))])
    return FloquetResult(
        orbit=orbit,
        multipliers=jnp.asarray(lam[:k_out]),
        spectral_radius=jnp.asarray(np.abs(lam[0])),
        ritz_residuals=jnp.asarray(resid[:k_out]),
        modes=jnp.asarray(modes[:k_out]),
        angle=jnp.asarray(np.abs(np.angle(lam[0]))),
        krylov_steps=jnp.asarray(k),
        k_h=orbit.k_h,
    )


# ------------------------------------------------------------------------------ onset
def with_k_h(model: FlickSwimmer, k_h: float) -> FlickSwimmer:
    """The model with a constant hook EI = k_h |M_M| L_H (`FlickSwimmer.k_h`); no retrace."""
    check_range("k_h", k_h, high=100.0)
    per_k = model.hook_stiffness.EI(jnp.asarray(0.0)) / model.k_h(0.0)  # |M_M| L_H
    return eqx.tree_at(
        lambda m: m.hook_stiffness, model, ConstantStiffness(float(k_h) * float(per_k))
    )


class CriticalResult(eqx.Module):
    """k_H** of the coupled swimmer, where max|multiplier| of its orbit crosses 1.

    **Attributes:** `k_h` (k_H**); `iterations` (Illinois steps after the bracket's two ends);
    `bracket` (2,) the last interval holding the root; `multipliers` (k,) complex at k_h,
    `multipliers_below` / `multipliers_above` (k,) at k_h (1 -+ `probe`); `angle` (rad per
    revolution, |arg| of the critical multiplier) and `frequency` (Hz, angle / (2 pi period):
    the rate at which the growing mode turns relative to the orbit); `period` (s, of the orbit
    at k_h); `complex_pair` (bool: the critical multiplier is complex, a Neimark-Sacker
    crossing); `residual` (max|multiplier| - 1 at k_h); `analyses` (Floquet analyses run,
    each an orbit by Newton-Krylov and an Arnoldi iteration); `jvps` (JVPs of P in all).
    """

    k_h: jnp.ndarray
    iterations: jnp.ndarray
    bracket: jnp.ndarray
    multipliers: jnp.ndarray
    multipliers_below: jnp.ndarray
    multipliers_above: jnp.ndarray
    angle: jnp.ndarray
    frequency: jnp.ndarray
    period: jnp.ndarray
    complex_pair: jnp.ndarray
    residual: jnp.ndarray
    analyses: jnp.ndarray
    jvps: jnp.ndarray


def critical_kh(
    model: FlickSwimmer,
    *,
    k_range=(0.2, 0.6),
    probe: float = 0.05,
    k_tol: float = 1e-5,
    max_iterations: int = 20,
    n_multipliers: int = 6,
    krylov_dim: int = 30,
    n_steps: int = 32,
    **orbit_kwargs,
) -> CriticalResult:
    """Critical hook stiffness k_H** of the coupled swimmer (module doc).

    Not yet validated: the multipliers of the fixed-step map change with `n_steps` at the
    resolutions tried, and no test has run this function; check the leading multiplier's
    convergence in `n_steps` (`floquet`) before trusting a k_H** from it.

    The root of g(k_H) = max|multiplier|(k_H) - 1 of `floquet`, inside `k_range` (the soft
    end unstable, g > 0, and the stiff end stable, g < 0), by the Illinois iteration (false
    position with the retained end's value halved when it is kept twice: superlinear and
    never leaves the bracket); the multipliers on both sides come from two more analyses.

    **Arguments:** `model` (template: its hook EI is replaced, `with_k_h`); `k_range` (lo,
    hi), 0 < lo < hi; `probe` relative offset of the side analyses, in (0, 0.5); `k_tol`
    (stop when the bracket or the step is below k_tol x k_H); `max_iterations`;
    `n_multipliers`, `krylov_dim`, `n_steps` as `floquet`; `orbit_kwargs` for
    `periodic_orbit`.
    **Returns:** `CriticalResult`.
    **Raises:** `ValueError` for bad arguments or no sign change of g over `k_range`;
    `RuntimeError` if the iteration does not converge.
    """
    _check_model(model)
    lo, hi = (float(k) for k in k_range)
    check_range("k_range[0]", lo, high=100.0)
    check_range("k_range[1]", hi, low=lo, high=100.0)
    check_range("probe", probe, high=0.5, high_inclusive=False)
    check_range("k_tol", k_tol, high=0.1)
    _check_int("max_iterations", max_iterations, 1)
    done = {}  # k -> FloquetResult

    def analyse(k):
        # each k_H from its own start (`periodic_orbit`'s warm-up from `initial_state`): the
        # orbit of another k_H carries another static hook twist, and the map from it alone
        # meets psi_dot < 0 while that twist settles
        m = with_k_h(model, k)
        orbit = periodic_orbit(m, n_steps=n_steps, **orbit_kwargs)
        fl = floquet(
            m, n_multipliers=n_multipliers, krylov_dim=krylov_dim, n_steps=n_steps, orbit=orbit
        )
        done[k] = fl
        return float(fl.spectral_radius) - 1.0

    g_hi = analyse(hi)
    g_lo = analyse(lo)
    if not (g_lo > 0.0 > g_hi):
        raise ValueError(
            f"k_range = ({lo}, {hi}) does not bracket k_H**: max|multiplier| - 1 is {g_lo:+.3e} "
            f"at {lo} and {g_hi:+.3e} at {hi}; need > 0 at the soft end, < 0 at the stiff end"
        )
    a, ga, b, gb = lo, g_lo, hi, g_hi
    side = 0
    c, gc = b, gb
    it = 0
    while True:
        if it >= max_iterations:
            raise RuntimeError(
                f"critical_kh: no convergence in {max_iterations} iterations; bracket "
                f"({a:.6g}, {b:.6g}), g = ({ga:+.2e}, {gb:+.2e})"
            )
        c_new = (a * gb - b * ga) / (gb - ga)
        step = abs(c_new - c)
        c = c_new
        gc = analyse(c)
        it += 1
        if gc * gb > 0:  # c replaces b; a kept
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:  # c replaces a; b kept
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
        if gc == 0.0 or abs(b - a) <= k_tol * c or step <= k_tol * c:
            break
    fl = done[c]
    below = analyse(c * (1 - probe))
    above = analyse(c * (1 + probe))
    del below, above
    fb, fa = done[c * (1 - probe)], done[c * (1 + probe)]
    period = fl.orbit.period
    lead = fl.multipliers[0]
    return CriticalResult(
        k_h=jnp.asarray(c),
        iterations=jnp.asarray(it),
        bracket=jnp.asarray(sorted((a, b))),
        multipliers=fl.multipliers,
        multipliers_below=fb.multipliers,
        multipliers_above=fa.multipliers,
        angle=fl.angle,
        frequency=fl.angle / (_TWO_PI * period),
        period=period,
        complex_pair=jnp.abs(jnp.imag(lead)) > 1e-8 * jnp.abs(lead),
        residual=jnp.asarray(gc),
        analyses=jnp.asarray(len(done)),
        jvps=jnp.asarray(sum(int(f.orbit.jvps) + int(f.krylov_steps) for f in done.values())),
    )
