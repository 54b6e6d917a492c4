"""Spin-phase Poincare section, return map, periodic orbit and Floquet multipliers.

See the package docstring of `jaxflick.stability` (paper §III.A, Eq 13).
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from .._validate import check_range, raise_on_result
from ..geometry import qmat, qmul
from ..swim import Swimmer, Trajectory, eq7_rates, quaternion_from_axis, simulate

_TWO_PI = 2 * jnp.pi


def section_orientation(c):
    """Flagellum orientation (quaternion (4,)) on the section gamma = 0 with axis chart c.

    **Arguments:** `c` (2,) = (r_y, r_z) of the flagellum axis r (|c| < 1, r_x > 0).
    **Returns:** q (4,) with Q e_x = r and Q e_y = unit(-r_y, r_x, 0) (azimuth 0 about x).
    """
    rx = jnp.sqrt(1.0 - c @ c)
    r = jnp.array([rx, c[0], c[1]])
    u = jnp.array([-c[0], rx, 0.0])
    u = u / jnp.sqrt(u @ u)
    qa = quaternion_from_axis(r)
    A = qmat(qa)
    chi = jnp.arctan2(u @ A[:, 2], u @ A[:, 1])
    return qmul(qa, jnp.array([jnp.cos(chi / 2), jnp.sin(chi / 2), 0.0, 0.0]))


def _gamma_field(sw, Rc, Rf, hk):
    def f(g, y, args):
        del g, args
        q = y["q"]
        _, Oc, Of, _, _ = eq7_rates(sw, Rc, Rf, hk, q)
        Om = Of - Oc
        u = qmat(q)[:, 1]
        du = jnp.cross(Om, u)
        gdot = (u[1] * du[2] - u[2] * du[1]) / (u[1] ** 2 + u[2] ** 2)
        dq = 0.5 * qmul(jnp.concatenate([jnp.zeros(1), Om]), q)
        return {"q": dq / gdot, "t": 1.0 / gdot}

    return f


def _revolution(sw, Rc, Rf, hk, c, n_steps, saveat=None):
    y0 = {"q": section_orientation(c), "t": jnp.zeros(())}
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(_gamma_field(sw, Rc, Rf, hk)),
        diffrax.Tsit5(),
        0.0,
        _TWO_PI,
        _TWO_PI / n_steps,
        y0,
        saveat=saveat if saveat is not None else diffrax.SaveAt(t1=True),
        stepsize_controller=diffrax.ConstantStepSize(),
        adjoint=diffrax.ForwardMode(),
        max_steps=n_steps + 2,
        throw=False,  # fixed steps cannot run out; a non-finite state propagates as NaN
    )
    return sol


def _map(sw, Rc, Rf, hk, c, n_steps):
    sol = _revolution(sw, Rc, Rf, hk, c, n_steps)
    q = sol.ys["q"][-1]
    return qmat(q)[1:, 0], sol.ys["t"][-1]


@eqx.filter_jit
def _return_map_jit(swimmer, k_h, c, n_steps):
    Rc, Rf, tau = swimmer._scaled()
    hk = swimmer.hook_model.prepare(k_h)
    cn, T = _map(swimmer, Rc, Rf, hk, c, n_steps)
    return cn, T * tau


def return_map(swimmer: Swimmer, k_h, c, *, n_steps: int = 32):
    """One revolution of the Poincare map (Eq 13 in the regular chart c = (r_y, r_z)).

    **Arguments:** `swimmer`, `k_h`, `c` (2,) axis chart on the section gamma = 0, `n_steps`
    (static) fixed Tsit5 steps in gamma per revolution.
    **Returns:** `(c_next (2,), period)`: the chart after one revolution and its duration (s).
    """
    _check_n_steps(n_steps)
    return _return_map_jit(swimmer, jnp.asarray(k_h, float), jnp.asarray(c, float), n_steps)


def _check_n_steps(n_steps):
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 4:
        raise ValueError(f"n_steps = {n_steps!r} is invalid: it must be an integer >= 4")


def spectral_radius(J):
    """max |eigenvalue| of a 2 x 2 matrix, in closed form (smooth on each side of disc = 0).

    For a complex pair (disc < 0) it is sqrt(det J) (the Neimark-Sacker case).
    """
    tr = J[0, 0] + J[1, 1]
    det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
    disc = tr**2 / 4 - det
    cplx = disc < 0
    rho_c = jnp.sqrt(jnp.where(cplx, det, 1.0))
    rho_r = jnp.abs(tr) / 2 + jnp.sqrt(jnp.where(cplx, 1.0, disc))
    return jnp.where(cplx, rho_c, rho_r)


# Result codes of `floquet`: index -> reason.
FLOQUET_RESULTS = (
    "converged",
    "Newton on the return map did not converge within max_steps, or the map is not finite",
)


def _fixed_point(sw, Rc, Rf, hk, c0, n_steps, rtol, atol, max_steps):
    """Fixed point of the map (optimistix Newton). Returns (c, steps, failed): failure is a
    flag, not a raise, and the derivative comes from the implicit function theorem written
    here (`_fixed_point_jvp`), so the compiled program holds no host callback (optimistix's
    ImplicitAdjoint solves its tangent system with lineax's raising `linear_solve`)."""
    return _fixed_point_ift(
        (sw, Rc, Rf, hk), c0, n_steps=n_steps, rtol=rtol, atol=atol, max_steps=max_steps
    )


@eqx.filter_custom_jvp
def _fixed_point_ift(args, c0, *, n_steps, rtol, atol, max_steps):
    def resid(c, _):
        return _map(*args, c, n_steps)[0] - c

    sol = optx.root_find(
        resid, optx.Newton(rtol=rtol, atol=atol), c0, max_steps=max_steps, throw=False
    )
    failed = (sol.result != optx.RESULTS.successful) | ~jnp.all(jnp.isfinite(sol.value))
    return sol.value, sol.stats["num_steps"], failed


@_fixed_point_ift.def_jvp
def _fixed_point_jvp(primals, tangents, *, n_steps, rtol, atol, max_steps):
    """dc* = (I - dP/dc)^-1 (dP/dargs . dargs) at the fixed point c* = P(c*, args)."""
    args, c0 = primals
    c, nit, failed = _fixed_point_ift(
        args, c0, n_steps=n_steps, rtol=rtol, atol=atol, max_steps=max_steps
    )
    diff, static = eqx.partition(args, eqx.is_inexact_array)
    t_diff = jax.tree_util.tree_map(
        lambda p, t: None if p is None else (jnp.zeros_like(p) if t is None else t),
        diff,
        tangents[0],
        is_leaf=lambda x: x is None,
    )
    _, dP = jax.jvp(lambda d: _map(*eqx.combine(d, static), c, n_steps)[0], (diff,), (t_diff,))
    J = jax.jacfwd(lambda x: _map(*args, x, n_steps)[0])(c)
    dc = jnp.linalg.solve(jnp.eye(c.shape[0]) - J, dP)
    return (c, nit, failed), (dc, None, None)


def _floquet_core(sw, k_h, n_steps, rtol, atol, max_steps):
    Rc, Rf, tau = sw._scaled()
    hk = sw.hook_model.prepare(k_h)
    c0 = jnp.array([1e-7, 0.0])
    c, nit, failed = _fixed_point(sw, Rc, Rf, hk, c0, n_steps, rtol, atol, max_steps)
    J = jax.jacfwd(lambda x: _map(sw, Rc, Rf, hk, x, n_steps)[0])(c)
    failed = failed | ~jnp.all(jnp.isfinite(J))
    return c, J, nit, failed, (Rc, Rf, hk, tau)


class FloquetResult(eqx.Module):
    """Periodic orbit and its stability at one k_h.

    `c` (2,) fixed point (section chart); `jacobian` (2, 2) dP/dc at c; `multipliers` (2,)
    complex eigenvalues; `spectral_radius` max |multiplier|; `theta_star` orbit centre angle
    (rad): angle between x and the mean of r over one revolution (time average); `theta_range`
    (2,) min and max of theta along the orbit (rad); `period` (s); `newton_steps`; `result`
    (int code indexing `FLOQUET_RESULTS`, 0 converged).
    """

    c: jnp.ndarray
    jacobian: jnp.ndarray
    multipliers: jnp.ndarray
    spectral_radius: jnp.ndarray
    theta_star: jnp.ndarray
    theta_range: jnp.ndarray
    period: jnp.ndarray
    newton_steps: jnp.ndarray
    result: jnp.ndarray = eqx.field(default=0, converter=jnp.asarray)


def floquet(
    swimmer: Swimmer,
    k_h,
    *,
    n_steps: int = 32,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_steps: int = 40,
    throw: bool = True,
) -> FloquetResult:
    """Fixed point of the return map (optimistix Newton) and its Floquet multipliers.

    **Arguments:** `swimmer`, `k_h` (scalar; vmappable), `n_steps` steps per revolution,
    Newton `rtol`, `atol`, `max_steps`, `throw` (True: a failed fixed point raises; False:
    the result carries its code).
    **Returns:** `FloquetResult`.
    **Raises:** `RuntimeError` with the reason (`FLOQUET_RESULTS`) when `throw` is True.
    """
    _check_n_steps(n_steps)
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    res = _floquet_jit(swimmer, jnp.asarray(k_h, float), n_steps, rtol, atol, max_steps)
    if throw:
        raise_on_result(
            res,
            res.result,
            FLOQUET_RESULTS,
            f"floquet at k_h = {k_h}",
            "raise max_steps or n_steps",
        )
    return res


@eqx.filter_jit
def _floquet_jit(swimmer, k_h, n_steps, rtol, atol, max_steps):
    c, J, nit, failed, (Rc, Rf, hk, tau) = _floquet_core(
        swimmer, k_h, n_steps, rtol, atol, max_steps
    )
    # the revolution's dense output on a 4x finer gamma grid (the same interpolant as
    # SaveAt(ts=...), whose run-time check of ts would put a host callback in the program)
    sol = _revolution(swimmer, Rc, Rf, hk, c, n_steps, saveat=diffrax.SaveAt(dense=True))
    ys = jax.vmap(sol.evaluate)(jnp.linspace(0.0, _TWO_PI, 4 * n_steps + 1))
    qs, ts = ys["q"], ys["t"]
    rs = jax.vmap(lambda q: qmat(q)[:, 0])(qs)
    # time average of r over the revolution (trapezoid in t)
    dt = jnp.diff(ts)
    rbar = jnp.sum(0.5 * (rs[1:] + rs[:-1]) * dt[:, None], axis=0) / ts[-1]
    th = jnp.arctan2(jnp.sqrt(rs[:, 1] ** 2 + rs[:, 2] ** 2), rs[:, 0])
    theta_star = jnp.arctan2(jnp.sqrt(rbar[1] ** 2 + rbar[2] ** 2), rbar[0])
    return FloquetResult(
        c=c,
        jacobian=J,
        multipliers=jnp.linalg.eigvals(J),
        spectral_radius=spectral_radius(J),
        theta_star=theta_star,
        theta_range=jnp.stack([jnp.min(th), jnp.max(th)]),
        period=ts[-1] * tau,
        newton_steps=nit,
        result=jnp.where(failed, 1, 0),
    )


def fixed_point(swimmer: Swimmer, k_h, **kwargs):
    """The periodic orbit's section point c* (2,) (see `floquet` for the arguments)."""
    return floquet(swimmer, k_h, **kwargs).c


@eqx.filter_jit
def _sweep_jit(sw, ks, n_revolutions, samples_per_revolution, rtol, atol, max_steps):
    return jax.vmap(
        lambda k: simulate(
            sw,
            k,
            n_revolutions,
            samples_per_revolution=samples_per_revolution,
            rtol=rtol,
            atol=atol,
            max_steps=max_steps,
            throw=False,
        )
    )(ks)


class PrecessionSweep(eqx.Module):
    """Long-time trajectory size against k_h (`precession_sweep`); (n,) arrays, one per k_h.

    **Attributes:** `theta_min`, `theta_max` (rad) and `radius` (m; largest distance of the
    flagellum end point from the body axis) in the long-time window (NaN where the run
    failed); `theta_max_all` (rad, whole run); `result` (int codes indexing
    `swim.SIMULATE_RESULTS`, 0 successful) and `success` (= result == 0); `trajectories` (a
    batched `swim.Trajectory`, or None unless kept).
    """

    theta_min: jnp.ndarray
    theta_max: jnp.ndarray
    radius: jnp.ndarray
    theta_max_all: jnp.ndarray
    result: jnp.ndarray
    trajectories: Trajectory | None = None

    @property
    def success(self):
        return self.result == 0


def precession_sweep(
    swimmer: Swimmer,
    k_values,
    *,
    n_revolutions: float = 300.0,
    window: float = 0.2,
    samples_per_revolution: int = 16,
    rtol: float = 1e-8,
    atol: float = 1e-9,
    keep_trajectories: bool = False,
    max_steps_per_revolution: int = 100,
) -> PrecessionSweep:
    """Long-time trajectory size against k_h from one vmapped set of runs (paper Fig 3d).

    Each run starts with the flagellum along x (as in the paper) and lasts `n_revolutions`;
    the long-time window is the last `window` fraction. Near k_H* the growth per revolution is
    ~|multiplier| - 1, so runs there have not saturated: compare with the multipliers.

    **Arguments:** `swimmer`, `k_values` (n,), `n_revolutions`, `window` in (0, 1],
    `samples_per_revolution`, `rtol`, `atol` (static), `keep_trajectories`,
    `max_steps_per_revolution` (step limit; a run at the aligned rate needs ~30).
    **Returns:** `PrecessionSweep` (a run that hit the step limit -- the flagellum swinging far
    past the hook's validity -- has NaN window values and is reported, not hidden); its
    `trajectories` with `keep_trajectories`.
    """
    check_range("window", window, low=0.0, high=1.0)
    check_range("n_revolutions", n_revolutions, low=0.0)
    ks = jnp.atleast_1d(jnp.asarray(k_values, float))
    tr = _sweep_jit(
        swimmer,
        ks,
        float(n_revolutions),
        int(samples_per_revolution),
        float(rtol),
        float(atol),
        int(max_steps_per_revolution * n_revolutions) + 100,
    )
    n = int(round(window * n_revolutions * samples_per_revolution)) + 1
    ok = tr.success[:, None]
    th = tr.theta[:, -n:]
    rad = jnp.sqrt(tr.tip[:, -n:, 1] ** 2 + tr.tip[:, -n:, 2] ** 2)
    nan = jnp.nan
    return PrecessionSweep(
        theta_min=jnp.where(tr.success, jnp.min(th, axis=1), nan),
        theta_max=jnp.where(tr.success, jnp.max(th, axis=1), nan),
        radius=jnp.where(tr.success, jnp.max(rad, axis=1), nan),
        theta_max_all=jnp.max(jnp.where(ok & jnp.isfinite(tr.theta), tr.theta, -jnp.inf), axis=1),
        result=tr.result,
        trajectories=tr if keep_trajectories else None,
    )
