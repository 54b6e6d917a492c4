"""The hook as an inextensible Kirchhoff rod: Eq 3 integrated from s = 0 (paper §II.A).

Nondimensional form (paper Eq 3): unit length L_H, unit force EI/L_H^2, unit moment EI/L_H.
Then

    d_i' = kappa x d_i,                       kappa = kappa_j d_j   (lab-frame Darboux vector)
    kappa_1' = F.d2 - kappa_2 kappa_3 (Gamma - 1)
    kappa_2' = -F.d1 + kappa_1 kappa_3 (Gamma - 1)
    kappa_3' = 0,          x' = d3,           F' = 0 (F = F_0, constant)

with the body-frame curvature components kappa_i and Gamma = GJ/EI. These follow from the
Kirchhoff balance (Eq 2) M' + d3 x F = 0 and the constitutive law (Eq 1)
M = kappa_1 d1 + kappa_2 d2 + Gamma kappa_3 d3 written in body components.

Integration: the default "rk4" is the classical fixed-step RK4 written as a `lax.scan`
(diffrax 0.7 has no classical RK4; the same tableau is available through diffrax as
"diffrax_rk4", which gives the same numbers but costs several times more per step on this
small system: 3-15x measured, see benchmarks/results_hook.md); "tsit5" is diffrax's adaptive
Tsit5. All are differentiable (rk4 and diffrax_rk4 in forward and reverse mode, tsit5 in
reverse mode).

Conventions (documented choices):
- The undeformed hook lies along +x. The initial frame is d1(0) = y, d2(0) = z, d3(0) = x
  (right-handed: d1 x d2 = d3).
- The moment at s = 0 is M(0) = (motor_sign x + m z) / k_h, i.e. the motor torque M_M along
  x with sign `motor_sign` and the perpendicular torque M_app = m |M_M| along +z, in units of
  EI/L_H (k_h = EI/(|M_M| L_H)). The initial curvature follows from Eq 1:
  kappa(0) = (M0.y, M0.z, M0.x / Gamma) = (0, m/k_h, motor_sign/(k_h Gamma)).
- `frames[..., i, :]` is d_{i+1} in lab components (rows of a rotation matrix).
- End angles (Fig 2): d3(L_H) = cos(theta) x + sin(theta) cos(phi) y + sin(theta) sin(phi) z.
"""

from __future__ import annotations

import functools
from typing import ClassVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._checks import (
    check_force,
    check_gamma,
    check_k_h,
    check_m,
    check_motor_sign,
    check_n_steps,
    check_solver,
)

# Below this |(d3_y, d3_z)| the end tangent is treated as on the x axis, where phi is
# undefined; phi is then the m -> 0+ limit, the direction of d(d3_perp)/dm (see end_angles).
PHI_SINGULAR_TOL = 1e-12

#: reasons indexed by `HookSolution.result`; 0 = successful
SOLVE_RESULTS = (
    "successful",
    "tsit5 stopped early (max_steps reached: raise n_steps or loosen rtol/atol)",
    "non-finite state (k_h or the loads out of the solver's reach)",
)

_rk4_tableau = diffrax.ButcherTableau(
    a_lower=(np.array([0.5]), np.array([0.0, 0.5]), np.array([0.0, 0.0, 1.0])),
    b_sol=np.array([1 / 6, 1 / 3, 1 / 3, 1 / 6]),
    # Embedded midpoint rule (2nd order), only used by adaptive controllers.
    b_error=np.array([1 / 6, 1 / 3 - 1.0, 1 / 3, 1 / 6]),
    c=np.array([0.5, 0.5, 1.0]),
)


class RK4(diffrax.AbstractERK):
    """The classical fourth-order Runge-Kutta method (the paper's integrator, §II.A).

    diffrax 0.7 has no classical RK4, so it is defined here from its Butcher tableau.
    """

    tableau: ClassVar[diffrax.ButcherTableau] = _rk4_tableau
    interpolation_cls: ClassVar = diffrax.ThirdOrderHermitePolynomialInterpolation.from_k

    def order(self, terms):
        del terms
        return 4


class HookSolution(eqx.Module):
    """Solution of Eq 3 along the hook (nondimensional: s in [0, 1] is s/L_H).

    **Fields** (leading batch dims `...` if the inputs were arrays):
    - `s`: (..., n_save) arclength.
    - `x`: (..., n_save, 3) centreline position, x(0) = 0.
    - `frames`: (..., n_save, 3, 3); `frames[..., k, i, :]` is d_{i+1}(s_k) in lab components.
    - `kappa`: (..., n_save, 3) body-frame curvature/twist components (kappa_1, kappa_2, kappa_3).
    - `result`: (...) int code indexing `SOLVE_RESULTS` (0: successful).
    """

    s: jax.Array
    x: jax.Array
    frames: jax.Array
    kappa: jax.Array
    result: jax.Array

    @property
    def d3(self):
        """Tangent d3(s): (..., n_save, 3)."""
        return self.frames[..., 2, :]


def _rhs(s, y, args):
    """Right-hand side of Eq 3 for state (frames D (3,3) rows d_i, kappa (3,), x (3,))."""
    del s
    D, kap, _ = y
    F, gamma = args
    w = D.T @ kap  # lab-frame Darboux vector kappa_j d_j
    dD = jnp.cross(w[None, :], D)
    g1 = gamma - 1.0
    dk = jnp.stack(
        [
            jnp.dot(F, D[1]) - kap[1] * kap[2] * g1,
            -jnp.dot(F, D[0]) + kap[0] * kap[2] * g1,
            jnp.zeros_like(kap[2]),
        ]
    )
    return dD, dk, D[2]


def _rhs_tangent(s, y, args):
    """Eq 3 together with its first variation (forward sensitivity) along a tangent."""
    y0, dy = y
    f, df = jax.jvp(lambda z: _rhs(s, z, args), (y0,), (dy,))
    return f, df


def _state_from_moment(M0, gamma):
    """Initial state for a general nondimensional moment M0 (lab frame) at s = 0 (Eq 1)."""
    D0 = jnp.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]], dtype=jnp.float64)
    kap0 = jnp.stack([M0[1], M0[2], M0[0] / gamma])
    return (D0, kap0, jnp.zeros(3, dtype=jnp.float64))


def _solver_setup(solver, n_steps, rtol, atol):
    if solver == "diffrax_rk4":
        return dict(
            solver=RK4(),
            dt0=1.0 / n_steps,
            stepsize_controller=diffrax.ConstantStepSize(),
            max_steps=n_steps,
            # Fixed steps: differentiate through the steps directly, which supports forward
            # mode (jvp/jacfwd) as well as reverse mode.
            adjoint=diffrax.DirectAdjoint(),
        )
    return dict(
        solver=diffrax.Tsit5(),
        dt0=1.0 / n_steps,
        stepsize_controller=diffrax.PIDController(rtol=rtol, atol=atol),
        max_steps=64 * n_steps,
        # Adaptive steps: checkpointed reverse mode (jax.grad); forward mode is not supported.
        adjoint=diffrax.RecursiveCheckpointAdjoint(),
    )


def _tree_axpy(a, x, y):
    return jax.tree_util.tree_map(lambda xi, yi: yi + a * xi, x, y)


def _rk4_scan(rhs, y0, args, n_steps, n_save):
    """Classical RK4 (same tableau as `RK4`) as a lax.scan over n_steps equal steps.

    Returns the states at s = 0, 1/(n_save-1), ..., 1 (leading axis n_save), or at s = 1
    only (leading axis 1) when n_save is None; n_steps is then rounded up to a multiple of
    n_save - 1 so that every output is a step point.
    """
    n_out = 1 if n_save is None else n_save - 1
    per = -(-n_steps // n_out)  # ceil
    h = 1.0 / (per * n_out)

    def step(y, _):
        k1 = rhs(None, y, args)
        k2 = rhs(None, _tree_axpy(0.5 * h, k1, y), args)
        k3 = rhs(None, _tree_axpy(0.5 * h, k2, y), args)
        k4 = rhs(None, _tree_axpy(h, k3, y), args)
        incr = jax.tree_util.tree_map(
            lambda a, b, c, d: (a + 2 * b + 2 * c + d) / 6, k1, k2, k3, k4
        )
        return _tree_axpy(h, incr, y), None

    def segment(y, _):
        y, _ = jax.lax.scan(step, y, None, length=per)
        return y, y

    yend, ys = jax.lax.scan(segment, y0, None, length=n_out)
    if n_save is None:
        return ys
    return jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), y0, ys)


def _integrate(rhs, y0, args, solver, n_steps, rtol, atol, n_save=None, with_result=False):
    """Integrate ds y = rhs(s, y, args) over s in [0, 1]; outputs as `_rk4_scan`, and with
    `with_result` also the `SOLVE_RESULTS` code (max_steps of tsit5, a non-finite state)."""
    if solver == "rk4":
        ys = _rk4_scan(rhs, y0, args, n_steps, n_save)
        stopped = jnp.asarray(False)
    else:
        if n_save is None:
            saveat = diffrax.SaveAt(t1=True)
        else:
            saveat = diffrax.SaveAt(ts=jnp.linspace(0.0, 1.0, n_save))
        sol = diffrax.diffeqsolve(
            diffrax.ODETerm(rhs),
            t0=0.0,
            t1=1.0,
            y0=y0,
            args=args,
            saveat=saveat,
            throw=not with_result,
            **_solver_setup(solver, n_steps, rtol, atol),
        )
        ys = sol.ys
        stopped = sol.result != diffrax.RESULTS.successful
    if not with_result:
        return ys
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in jax.tree_util.tree_leaves(ys)]))
    return ys, jnp.where(stopped, 1, jnp.where(finite, 0, 2))


def _as_f64(*xs):
    return tuple(jnp.asarray(x, dtype=jnp.float64) for x in xs)


@functools.partial(jax.jit, static_argnames=("n_steps", "solver", "n_save", "throw"))
def _solve_jit(k_h, m, force, gamma, motor_sign, *, n_steps, solver, n_save, rtol, atol, throw):
    def one(k_h, m, force, gamma, motor_sign):
        y0 = _state_from_moment(jnp.stack([motor_sign, jnp.zeros_like(m), m]) / k_h, gamma)
        (D, kap, X), code = _integrate(
            _rhs, y0, (force, gamma), solver, n_steps, rtol, atol, n_save, with_result=True
        )
        s = jnp.linspace(0.0, 1.0, n_save)
        return HookSolution(s=s, x=X, frames=D, kappa=kap, result=code)

    sol = _vectorize(one, k_h, m, force, gamma, motor_sign)
    if throw:
        worst = jnp.max(sol.result)
        x = eqx.branched_error_if(
            sol.x, worst > 0, worst, [f"hook.solve: {r}" for r in SOLVE_RESULTS]
        )
        sol = eqx.tree_at(lambda t: t.x, sol, x)
    return sol


def _vectorize(one, k_h, m, force, gamma, motor_sign):
    """Broadcast a scalar-parameter function over the batch shape of its arguments (vmap)."""
    batch = jnp.broadcast_shapes(
        k_h.shape, m.shape, force.shape[:-1], gamma.shape, motor_sign.shape
    )
    k_h, m, gamma, motor_sign = (
        jnp.broadcast_to(a, batch).reshape(-1) for a in (k_h, m, gamma, motor_sign)
    )
    force = jnp.broadcast_to(force, batch + (3,)).reshape(-1, 3)
    out = jax.vmap(one)(k_h, m, force, gamma, motor_sign)
    return jax.tree_util.tree_map(lambda leaf: leaf.reshape(batch + leaf.shape[1:]), out)


def _check_common(k_h, m, force, gamma, motor_sign, n_steps, solver):
    check_k_h(k_h)
    check_m(m)
    check_force(force)
    check_gamma(gamma)
    check_motor_sign(motor_sign)
    check_n_steps(n_steps)
    check_solver(solver)


def solve(
    k_h,
    m,
    *,
    force=(0.0, 0.0, 0.0),
    gamma=1.0,
    motor_sign=1.0,
    n_steps: int = 512,
    solver: str = "rk4",
    n_save: int = 65,
    rtol=1e-10,
    atol=1e-12,
    throw: bool = True,
) -> HookSolution:
    """Integrate the hook's Kirchhoff equations (paper Eq 3) from s = 0 to s = L_H.

    Nondimensional (unit length L_H, unit force EI/L_H^2, unit moment EI/L_H); initial
    moment M(0) = (motor_sign x + m z)/k_h, constant force F = `force`; initial frame
    d1 = y, d2 = z, d3 = x (module docstring).

    **Arguments:**
    - `k_h`: EI/(|M_M| L_H) > 0, scalar or array.
    - `m`: M_app/|M_M| (perpendicular torque along +z), scalar or array.
    - `force`: F_0 L_H^2/EI, shape (3,) or (..., 3): the force applied on the cell body by the
      hook (= the constant internal force F(s), Eq 2); F_x > 0 means the hook is in tension.
    - `gamma`: GJ/EI > 0.
    - `motor_sign`: sgn(M_M), +1 or -1.
    - `n_steps`: RK4 steps (rk4, diffrax_rk4), or initial step 1/n_steps and at most
      64 n_steps steps (tsit5). Static.
    - `solver`: "rk4" (default: classical fixed-step RK4, the paper's choice, as a lax.scan),
      "diffrax_rk4" (the same method through `diffrax.diffeqsolve`; identical results to
      round-off, several times slower here because of diffrax's per-step overhead on this
      small system) or "tsit5" (diffrax adaptive Tsit5 with `rtol`/`atol`; reverse-mode
      differentiation only).
    - `n_save`: number of equally spaced output points (static). With "rk4" n_steps is
      rounded up to a multiple of n_save - 1 so that outputs are step points; with the
      diffrax solvers outputs between steps are dense-output interpolants.

    - `throw`: raise when an integration fails (tsit5 at its step limit, a non-finite
      state); with False, see `HookSolution.result`.

    **Returns:** a `HookSolution` with `s`, `x`, `frames`, `kappa`, `result` (batch shape =
    broadcast shape of the arguments).
    **Raises:** `ValueError` for bad arguments; an equinox runtime error with the reason when
    `throw` and an integration fails.
    """
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    _check_common(k_h, m, force, gamma, motor_sign, n_steps, solver)
    check_n_steps(n_save, "n_save")
    if n_save < 2:
        raise ValueError(f"n_save = {n_save!r} is invalid: it must be an integer >= 2")
    k_h, m, force, gamma, motor_sign, rtol, atol = _as_f64(
        k_h, m, force, gamma, motor_sign, rtol, atol
    )
    return _solve_jit(
        k_h,
        m,
        force,
        gamma,
        motor_sign,
        n_steps=n_steps,
        solver=solver,
        n_save=n_save,
        rtol=rtol,
        atol=atol,
        throw=throw,
    )


def _end_general(M0, dM0, force, gamma, n_steps, solver, rtol, atol):
    """End tangent d3(1), its derivative along the moment direction dM0, and x(1).

    One integration of Eq 3 with the initial moment M0 (nondimensional, lab frame) carrying
    the forward sensitivity of the state to M0 along dM0.
    """
    y0 = _state_from_moment(M0, gamma)
    dy0 = jax.jvp(lambda M: _state_from_moment(M, gamma), (M0,), (dM0,))[1]
    (D, _, X), (dD, _, _) = _integrate(
        _rhs_tangent, (y0, dy0), (force, gamma), solver, n_steps, rtol, atol
    )
    return D[-1, 2], dD[-1, 2], X[-1]


def _end_tangents(k_h, m, force, gamma, motor_sign, n_steps, solver, rtol, atol):
    """d3(1) and d d3(1)/dm for one (scalar) parameter set, in one integration."""
    zero = jnp.zeros_like(m)
    M0 = jnp.stack([motor_sign, zero, m]) / k_h
    dM0 = jnp.stack([zero, zero, 1.0 / k_h + zero])
    d3, dd3, _ = _end_general(M0, dM0, force, gamma, n_steps, solver, rtol, atol)
    return d3, dd3


def angles_from_direction(d, dd=None):
    """Polar angles (theta, phi) of unit vector(s) `d` (Fig 2), gradient-safe.

    theta = atan2(|d_perp|, d_x), phi = atan2(d_z, d_y). Where |d_perp| < PHI_SINGULAR_TOL
    phi is undefined; if `dd` (a tangent, e.g. d d/dm) is given, phi is the direction of its
    perpendicular part there (the one-sided limit), else 0. At the singular point the
    gradient of theta is set to 0 (theta has a kink there) and all gradients stay finite.

    **Arguments:** `d` (..., 3); optional `dd` (..., 3). **Returns:** (theta, phi), shapes (...).
    """
    d = jnp.asarray(d)
    a, b, c = d[..., 0], d[..., 1], d[..., 2]
    pp = b * b + c * c
    big = pp > PHI_SINGULAR_TOL**2
    rho = jnp.where(big, jnp.sqrt(jnp.where(big, pp, 1.0)), 0.0)
    theta = jnp.arctan2(rho, a)
    phi_regular = jnp.arctan2(jnp.where(big, c, 0.0), jnp.where(big, b, 1.0))
    if dd is None:
        phi_limit = jnp.zeros_like(phi_regular)
    else:
        db, dc = dd[..., 1], dd[..., 2]
        ok = db * db + dc * dc > 0
        phi_limit = jnp.arctan2(jnp.where(ok, dc, 0.0), jnp.where(ok, db, 1.0))
    phi = jnp.where(big, phi_regular, phi_limit)
    return theta, phi


@functools.partial(jax.jit, static_argnames=("n_steps", "solver", "phi_limit"))
def _end_angles_jit(k_h, m, force, gamma, motor_sign, *, n_steps, solver, rtol, atol, phi_limit):
    def plain(k_h, m, force, gamma, motor_sign):
        M0 = jnp.stack([motor_sign, jnp.zeros_like(m), m]) / k_h
        D, _, _ = _integrate(
            _rhs, _state_from_moment(M0, gamma), (force, gamma), solver, n_steps, rtol, atol
        )
        d3 = D[-1, 2]
        return angles_from_direction(d3), d3[1] ** 2 + d3[2] ** 2 <= PHI_SINGULAR_TOL**2

    def limit(k_h, m, force, gamma, motor_sign):
        d3, dd3 = _end_tangents(k_h, m, force, gamma, motor_sign, n_steps, solver, rtol, atol)
        return angles_from_direction(d3, dd3)[1]

    batch = jnp.broadcast_shapes(
        k_h.shape, m.shape, force.shape[:-1], gamma.shape, motor_sign.shape
    )
    k_h, m, gamma, motor_sign = (
        jnp.broadcast_to(a, batch).reshape(-1) for a in (k_h, m, gamma, motor_sign)
    )
    force = jnp.broadcast_to(force, batch + (3,)).reshape(-1, 3)
    args = (k_h, m, force, gamma, motor_sign)
    (theta, phi), singular = jax.vmap(plain)(*args)
    if phi_limit:
        # The sensitivity integration (several times the cost) runs only when some entry
        # has d3(L_H) on the x axis. (Under an outer jax.vmap the predicate is batched and
        # both branches run.)
        phi = jax.lax.cond(
            jnp.any(singular),
            lambda: jnp.where(singular, jax.vmap(limit)(*args), phi),
            lambda: phi,
        )
    return theta.reshape(batch), phi.reshape(batch)


def end_angles(
    k_h,
    m,
    *,
    force=(0.0, 0.0, 0.0),
    gamma=1.0,
    motor_sign=1.0,
    n_steps: int = 512,
    solver: str = "rk4",
    rtol=1e-10,
    atol=1e-12,
    phi_limit: bool = True,
):
    """Polar angles (theta_M, phi_M) of the hook end tangent d3(L_H) (paper Fig 2, Eq 3).

    d3(L_H) = cos(theta) x + sin(theta) cos(phi) y + sin(theta) sin(phi) z, from one
    integration of Eq 3 (see `solve` for the conventions). Pure and jit-compiled; arrays
    broadcast (and `jax.vmap` works); differentiable in `k_h`, `m`, `force`, `gamma`.

    phi is undefined where d3(L_H) lies on the x axis (theta = 0, e.g. m = 0 with a force
    along x). There phi is defined as its one-sided limit m -> 0+: the direction of the
    perpendicular part of d d3(L_H)/dm, from a second integration that carries the forward
    sensitivity (several times the work of the plain solve; it runs only when some entry
    of the batch needs it). For gamma = 1, F = 0 this limit is
    motor_sign/(2 k_h). theta has a kink at theta = 0 (theta(-m) = theta(m)); its gradient
    is returned as 0 there. Gradients are finite everywhere. With `phi_limit=False` (static)
    the sensitivity is never computed and phi is returned as 0 where it is undefined.

    **Arguments:** as `solve` (no `n_save`), plus `phi_limit`. The default n_steps = 512
    (RK4) gives end-tangent errors of about 1e-8 at 1/k_h = 10, m = 0.5 and about 2e-11 at
    1/k_h = 3 (measured against `exact_end_direction`; the error falls as n_steps^-4).

    **Returns:** `(theta, phi)` in radians, each of the broadcast batch shape.
    """
    _check_common(k_h, m, force, gamma, motor_sign, n_steps, solver)
    k_h, m, force, gamma, motor_sign, rtol, atol = _as_f64(
        k_h, m, force, gamma, motor_sign, rtol, atol
    )
    if not isinstance(phi_limit, bool):
        raise ValueError(f"phi_limit = {phi_limit!r} is invalid: it must be True or False")
    return _end_angles_jit(
        k_h,
        m,
        force,
        gamma,
        motor_sign,
        n_steps=n_steps,
        solver=solver,
        rtol=rtol,
        atol=atol,
        phi_limit=phi_limit,
    )
