"""Floquet analysis of the coupled swimmer: periodic orbit and multipliers.

The return map P and its chart: `_return_map`.

**Periodic orbit** (`periodic_orbit`): the fixed point u* = P(u*) by inexact Newton-Krylov,
each Newton step (DP - I) du = -(P(u) - u) solved by GMRES on matrix-free JVPs of P, from a
short `simulate` run carried to the next section (`_krylov.newton_krylov`).
**Multipliers** (`floquet`): eigenvalues of the Hessenberg matrix of an Arnoldi iteration
(classical Gram-Schmidt twice) on JVPs of P at u*; the leading ones converge first since
most multipliers of the stiff elastic modes are ~0. GMRES is written on the same Arnoldi
process, with the least-squares residual checked at every step, so it stops at the first JVP
that reaches the tolerance (lineax's GMRES runs whole restart cycles plus a residual product;
here one JVP is a whole revolution). Newton, GMRES and Arnoldi are host loops around ONE
compiled JVP of P (and the compiled revolution of `return_map`): compiling the revolution's
JVP dominates the first call, and a loop compiled around it would compile it again for every
solver.
References: docs/references.md, "Coupled model, its stability" (Sanchez et al. 2004,
Viswanath 2007, the ARPACK guide).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._validate import check_range
from ._dynamics import body_frame_rod, initial_state, unpack
from ._krylov import arnoldi, newton_krylov
from ._model import FlickSwimmer
from ._return_map import (
    _TWO_PI,
    DEFAULT_PIECES,
    DEFAULT_STEPS,
    ShapeChart,
    _carry,
    _check_int,
    _check_model,
    _check_richardson,
    _map_coordinates,
    _map_jvp,
    shape_chart,
)
from ._simulate import simulate

__all__ = ["PeriodicOrbit", "periodic_orbit", "FloquetResult", "floquet", "mode_shape"]


# ------------------------------------------------------------------------------ the orbit
class PeriodicOrbit(eqx.Module):
    """The swimmer's relative periodic orbit at the section psi = 0 mod 2 pi.

    **Attributes:** `state` (n_state,) flat state on the orbit at psi = 0 (body at the origin,
    identity pose); `chart` (`ShapeChart` centred on it); `residual` |P(u) - u| (2-norm in
    the chart's nondimensional coordinates) at the last Newton iterate; `newton_steps`;
    `jvps` (JVPs of P in the GMRES solves); `maps` (evaluations of P without tangent);
    `converged` (residual <= tol); `period` (s, of one revolution); `displacement` (3,) m and
    `rotation` (4,) quaternion: the rigid motion of the body over one revolution, in its axes
    at the start; `k_h` (EI / (|M_M| L_H) of the model); `n_steps`, `richardson`, `pieces`
    (the map whose fixed point it is).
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
    n_steps: int = eqx.field(static=True)
    richardson: int = eqx.field(static=True)
    pieces: int = eqx.field(static=True)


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
    n_steps: int = DEFAULT_STEPS,
    richardson: int = 0,
    pieces: int = DEFAULT_PIECES,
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
    - `n_steps`: ROS2 steps per revolution piece (static int >= 4; default with `pieces`:
      `DEFAULT_STEPS` x `DEFAULT_PIECES` = 192 steps per revolution, `_return_map`).
    - `richardson`: extrapolation level of the map in the step, 0, 1 or 2 (`_return_map`
      module doc: P itself, (4 P_2 - P_1) / 3, (32 P_4 - 12 P_2 + P_1) / 21).
    - `pieces`: the revolution in that many pieces of `n_steps` steps (int >= 1; the map of
      `n_steps` x `pieces` steps from one compiled piece).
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
    _check_richardson(richardson)
    _check_int("pieces", pieces, 1)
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
    steps = (int(n_steps), richardson, int(pieces))

    def evaluate(u):  # P(u) - u and `_map_coordinates` at u
        m = _map_coordinates(model, chart, jnp.asarray(u), *steps)
        return np.asarray(m[0]) - u, m

    def linearize(u):  # d -> (DP(u) - I) d
        u = jnp.asarray(u)
        return lambda d: np.asarray(_map_jvp(model, chart, u, jnp.asarray(d), *steps)[1]) - d

    u, res, it, jvps, (_, x_end, q_end, period) = newton_krylov(
        evaluate,
        linearize,
        np.asarray(chart.coordinates(model, v)),
        float(tol),
        int(max_newton),
        min(int(krylov_dim), chart.size),
        float(gmres_rtol),
    )
    v_star = chart.state(model, u)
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
        maps=jnp.asarray(it + 1),
        converged=jnp.asarray(converged),
        period=period,
        displacement=x_end * 1e-6,
        rotation=q_end,
        k_h=model.k_h(0.0),
        n_steps=int(n_steps),
        richardson=int(richardson),
        pieces=int(pieces),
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


def _ritz(model, chart, v_star, steps, krylov_dim, start):
    """Arnoldi on JVPs of P at the orbit: (Ritz values, residual bounds, vectors, steps),
    largest modulus first."""
    u_star = chart.coordinates(model, v_star)

    def matvec(d):
        return _map_jvp(model, chart, u_star, jnp.asarray(d), *steps)[1]

    q, h, k, breakdown = arnoldi(matvec, start, krylov_dim)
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
    n_steps: int | None = None,
    richardson: int | None = None,
    pieces: int | None = None,
    seed: int = 0,
    **orbit_kwargs,
) -> FloquetResult:
    """Leading Floquet multipliers of the forward run's periodic orbit (module doc).

    Eigenvalues of the `krylov_dim` x `krylov_dim` Hessenberg matrix of Arnoldi on JVPs of
    the return map P at the fixed point (its chart centred there), from a random start.
    They are the multipliers of the discrete (or extrapolated) map: `n_steps` and `richardson`
    set how close they are to the flow's, so compare two of them
    (benchmarks/results_flick_floquet*.md).

    **Arguments:** `model`; `orbit` (default: `periodic_orbit(model, n_steps=n_steps,
    richardson=richardson, pieces=pieces, **orbit_kwargs)`); `n_multipliers` (k >= 1,
    < `krylov_dim`); `krylov_dim` (Arnoldi steps, in [k + 1, 6N]); `n_steps`, `richardson`,
    `pieces` (the map: default the orbit's, else 24, 0, 8; an orbit of another map is an
    error); `seed` (the random start vector).
    **Returns:** `FloquetResult`.
    **Raises:** `ValueError` for bad arguments.
    """
    _check_model(model)
    if orbit is not None:
        for name, value in (("n_steps", n_steps), ("richardson", richardson), ("pieces", pieces)):
            if value is not None and value != getattr(orbit, name):
                raise ValueError(
                    f"{name} = {value!r} is invalid: the orbit is the fixed point of the map "
                    f"with {name} = {getattr(orbit, name)}"
                )
        n_steps, richardson, pieces = orbit.n_steps, orbit.richardson, orbit.pieces
    n_steps = DEFAULT_STEPS if n_steps is None else n_steps
    richardson = 0 if richardson is None else richardson
    pieces = DEFAULT_PIECES if pieces is None else pieces
    _check_int("n_steps", n_steps, 4)
    _check_richardson(richardson)
    _check_int("pieces", pieces, 1)
    _check_int("n_multipliers", n_multipliers, 1)
    _check_int("krylov_dim", krylov_dim, n_multipliers + 1)
    size = 6 * (model.n_nodes - 1)
    if krylov_dim > size:
        raise ValueError(
            f"krylov_dim = {krylov_dim} is invalid: at most the {size} shape coordinates"
        )
    if orbit is None:
        orbit = periodic_orbit(
            model, n_steps=n_steps, richardson=richardson, pieces=pieces, **orbit_kwargs
        )
    chart = orbit.chart
    start = np.random.default_rng(int(seed)).standard_normal(chart.size)
    steps = (int(n_steps), richardson, int(pieces))
    lam, resid, modes, k = _ritz(model, chart, orbit.state, steps, int(krylov_dim), start)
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


def mode_shape(model: FlickSwimmer, result: FloquetResult, index: int = 0):
    """The rod on the orbit and the shape of one Floquet mode, at the section, body axes.

    **Arguments:** `model` (the analysed swimmer), `result` (`floquet`'s), `index` (0: the
    leading multiplier's mode).
    **Returns:** `(centreline (N+1, 3) m, displacement (N+1, 3) complex m)`: the orbit's rod
    nodes (node 0 the hook's joint with the motor) and the mode's node displacement
    (first-order, the Ritz vector of unit norm in the chart's coordinates; 0 at the joint).
    """
    _check_int("index", index, 0)
    if index >= result.modes.shape[0]:
        raise ValueError(
            f"index = {index} is invalid: the result holds {result.modes.shape[0]} modes"
        )
    _, _, psi, y, p = unpack(model, result.orbit.state)
    x, _ = body_frame_rod(model, psi, y, p)
    d, _ = result.orbit.chart.split(np.asarray(result.modes[index]))
    return np.asarray(x), np.concatenate([np.zeros((1, 3), complex), np.asarray(d)])
