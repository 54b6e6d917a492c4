"""Poincare map of the flagellum orientation, periodic orbits, Floquet multipliers and k_H*.

Paper §III.A (Eq 13, Fig 3): the orbit of the flagellum axis is a fixed point of a
once-per-revolution map; it loses stability at k_H* (the paper finds ~0.552 for the mean
geometry) where a complex pair of multipliers leaves the unit circle (Neimark-Sacker) and the
orbit becomes precession.

Section and chart (singularity-free version of Eq 13): the spin phase gamma is the azimuth
about the body axis x of the flagellum's material y axis u = Q e_y. The dynamics of
`jaxflick.swim` are integrated with gamma as the independent variable (dq/dgamma =
(dq/dt)/(dgamma/dt), with the time as an extra state), from gamma = 0 to 2 pi: exactly one
revolution, no event detection. On the section gamma = 0 the orientation is fixed by the axis r
alone; the chart is c = (r_y, r_z), regular on the axis (unlike the paper's (theta, phi)):
Q = [r, u, r x u] with u = unit(-r_y, r_x, 0). The return map P: c -> c' is differentiable
(diffrax ForwardMode), its fixed point c* is found by optimistix Newton, and the multipliers are
the eigenvalues of jax.jacfwd(P)(c*). k_H* is the root of rho(k_h) - 1 (rho the spectral
radius) by optimistix Newton, whose derivative goes by implicit differentiation through c*
(optimistix ImplicitAdjoint): no finite differences.

Cross-checks with the paper's own methods (host-side NumPy analysis of `swim.simulate`
trajectories): `line_map` (the 1-D line Poincare map g of §III.A) and `section_points` (direct
long time evolution sampled once per revolution).
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optimistix as optx

from ._validate import check_range
from .swim import (
    Swimmer,
    _qmul,
    _rates,
    quaternion_from_axis,
    quaternion_to_matrix,
    simulate,
)

__all__ = [
    "CriticalResult",
    "FloquetResult",
    "critical_kh",
    "critical_kh_batch",
    "floquet",
    "fixed_point",
    "geometry_builder",
    "GEOMETRY_PARAMETERS",
    "kh_sensitivities",
    "line_map",
    "precession_sweep",
    "return_map",
    "section_orientation",
    "section_points",
    "spectral_radius",
]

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
    A = quaternion_to_matrix(qa)
    chi = jnp.arctan2(u @ A[:, 2], u @ A[:, 1])
    return _qmul(qa, jnp.array([jnp.cos(chi / 2), jnp.sin(chi / 2), 0.0, 0.0]))


def _gamma_field(sw, Rc, Rf, hk):
    def f(g, y, args):
        del g, args
        q = y["q"]
        _, Oc, Of, _, _ = _rates(sw, Rc, Rf, hk, q)
        Om = Of - Oc
        u = quaternion_to_matrix(q)[:, 1]
        du = jnp.cross(Om, u)
        gdot = (u[1] * du[2] - u[2] * du[1]) / (u[1] ** 2 + u[2] ** 2)
        dq = 0.5 * _qmul(jnp.concatenate([jnp.zeros(1), Om]), q)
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
    )
    return sol


def _map(sw, Rc, Rf, hk, c, n_steps):
    sol = _revolution(sw, Rc, Rf, hk, c, n_steps)
    q = sol.ys["q"][-1]
    return quaternion_to_matrix(q)[1:, 0], sol.ys["t"][-1]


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


def _fixed_point(sw, Rc, Rf, hk, c0, n_steps, rtol, atol, max_steps):
    def resid(c, args):
        del args
        return _map(sw, Rc, Rf, hk, c, n_steps)[0] - c

    sol = optx.root_find(
        resid,
        optx.Newton(rtol=rtol, atol=atol),
        c0,
        max_steps=max_steps,
        adjoint=optx.ImplicitAdjoint(),
        throw=True,
    )
    return sol.value, sol.stats["num_steps"]


def _floquet_core(sw, k_h, n_steps, rtol, atol, max_steps):
    Rc, Rf, tau = sw._scaled()
    hk = sw.hook_model.prepare(k_h)
    c0 = jnp.array([1e-7, 0.0])
    c, nit = _fixed_point(sw, Rc, Rf, hk, c0, n_steps, rtol, atol, max_steps)
    J = jax.jacfwd(lambda x: _map(sw, Rc, Rf, hk, x, n_steps)[0])(c)
    return c, J, nit, (Rc, Rf, hk, tau)


class FloquetResult(eqx.Module):
    """Periodic orbit and its stability at one k_h.

    `c` (2,) fixed point (section chart); `jacobian` (2, 2) dP/dc at c; `multipliers` (2,)
    complex eigenvalues; `spectral_radius` max |multiplier|; `theta_star` orbit centre angle
    (rad): angle between x and the mean of r over one revolution (time average); `theta_range`
    (2,) min and max of theta along the orbit (rad); `period` (s); `newton_steps`.
    """

    c: jnp.ndarray
    jacobian: jnp.ndarray
    multipliers: jnp.ndarray
    spectral_radius: jnp.ndarray
    theta_star: jnp.ndarray
    theta_range: jnp.ndarray
    period: jnp.ndarray
    newton_steps: jnp.ndarray


def floquet(
    swimmer: Swimmer,
    k_h,
    *,
    n_steps: int = 32,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_steps: int = 40,
) -> FloquetResult:
    """Fixed point of the return map (optimistix Newton) and its Floquet multipliers.

    **Arguments:** `swimmer`, `k_h` (scalar; vmappable), `n_steps` steps per revolution,
    Newton `rtol`, `atol`, `max_steps` (non-convergence raises).
    **Returns:** `FloquetResult`.
    """
    _check_n_steps(n_steps)
    return _floquet_jit(swimmer, jnp.asarray(k_h, float), n_steps, rtol, atol, max_steps)


@eqx.filter_jit
def _floquet_jit(swimmer, k_h, n_steps, rtol, atol, max_steps):
    c, J, nit, (Rc, Rf, hk, tau) = _floquet_core(swimmer, k_h, n_steps, rtol, atol, max_steps)
    grid = jnp.linspace(0.0, _TWO_PI, 4 * n_steps + 1)
    sol = _revolution(swimmer, Rc, Rf, hk, c, n_steps, saveat=diffrax.SaveAt(ts=grid))
    qs, ts = sol.ys["q"], sol.ys["t"]
    rs = jax.vmap(lambda q: quaternion_to_matrix(q)[:, 0])(qs)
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
    )


def fixed_point(swimmer: Swimmer, k_h, **kwargs):
    """The periodic orbit's section point c* (2,) (see `floquet` for the arguments)."""
    return floquet(swimmer, k_h, **kwargs).c


def _rho_minus_one(k_h, sw, n_steps):
    """g(k_h) = spectral radius of dP/dc at the fixed point - 1 (tight inner tolerances)."""
    _, J, _, _ = _floquet_core(sw, k_h, n_steps, 1e-12, 1e-13, 40)
    return spectral_radius(J) - 1.0


def _critical_loop(sw, k_grid, n_steps, rtol, atol, max_steps):
    """Bracketing walk down `k_grid` then Newton, in ONE while loop around jvp(g).

    Every iteration evaluates (g, dg/dk) = jax.jvp(g) at the current k (dg/dk by forward-mode
    differentiation through the diffrax revolution and, by the implicit function theorem,
    through the optimistix fixed point). Phase 0 walks the descending grid until g > 0 (the
    first unstable stiffness from above) and starts Newton at the log-linear interpolation of
    the bracket; phase 1 is Newton, k <- k - g / g'. One instance of jvp(g) in the graph keeps
    the compile time down. Returns (k*, Newton steps, bracket (2,)).
    """
    n_grid = k_grid.shape[0]

    def gg(k):
        return jax.jvp(lambda x: _rho_minus_one(x, sw, n_steps), (k,), (jnp.ones_like(k),))

    def cond(st):
        return ~st["done"]

    def body(st):
        g, dg = gg(st["k"])
        k = st["k"]
        # phase 0: walking the grid from the stiff end
        found = (st["phase"] == 0) & (g > 0) & (st["i"] > 0)
        w = st["g_prev"] / (st["g_prev"] - g)
        k_interp = jnp.exp(jnp.log(st["k_prev"]) + w * (jnp.log(k) - jnp.log(st["k_prev"])))
        nxt = jnp.minimum(st["i"] + 1, n_grid - 1)
        ran_out = (st["phase"] == 0) & ~found & (st["i"] + 1 >= n_grid)
        ran_out = ran_out | ((st["i"] == 0) & (g > 0))  # unstable already at the stiff end
        # phase 1: Newton
        step = g / dg
        k_newton = k - step
        conv = (st["phase"] == 1) & (jnp.abs(step) <= atol + rtol * jnp.abs(k))
        k_new = jnp.where(st["phase"] == 1, k_newton, jnp.where(found, k_interp, k_grid[nxt]))
        bracket = jnp.where(found, jnp.stack([k, st["k_prev"]]), st["bracket"])
        n_newton = st["n_newton"] + (st["phase"] == 1)
        return {
            "i": st["i"] + 1,
            "phase": jnp.where(found | (st["phase"] == 1), 1, 0),
            "k": k_new,
            "k_prev": k,
            "g_prev": g,
            "bracket": bracket,
            "n_newton": n_newton,
            "done": conv | ran_out | (n_newton >= max_steps),
            "failed": ran_out | ((n_newton >= max_steps) & ~conv) | ~jnp.isfinite(k_new),
        }

    st0 = {
        "i": jnp.asarray(0),
        "phase": jnp.asarray(0),
        "k": k_grid[0],
        "k_prev": k_grid[0],
        "g_prev": jnp.asarray(-1.0),
        "bracket": jnp.stack([k_grid[-1], k_grid[0]]),
        "n_newton": jnp.asarray(0),
        "done": jnp.asarray(False),
        "failed": jnp.asarray(False),
    }
    st = jax.lax.while_loop(cond, body, st0)
    k = eqx.error_if(
        st["k_prev"],
        st["failed"],
        "critical_kh: no crossing of max|multiplier| = 1 on the scan grid, or Newton did not "
        "converge (widen k_range or raise max_steps)",
    )
    return k, st["n_newton"], st["bracket"]


def _kstar_diff(sw, k_grid, n_steps=32, rtol=1e-10, atol=1e-10, max_steps=30):
    """k* as a function of the swimmer, forward-mode differentiable (implicit derivative)."""
    f = jax.custom_jvp(lambda s, g: _critical_loop(s, g, n_steps, rtol, atol, max_steps)[0])

    @f.defjvp
    def _(primals, tangents):
        s, g = primals
        k = f(s, g)
        _, g_p = jax.jvp(lambda x: _rho_minus_one(k, x, n_steps), (s,), (tangents[0],))
        _, g_k = jax.jvp(lambda x: _rho_minus_one(x, s, n_steps), (k,), (jnp.ones_like(k),))
        return k, -g_p / g_k

    return f(sw, k_grid)


class CriticalResult(eqx.Module):
    """k_H* and diagnostics: `k_h` (critical stiffness), `newton_steps`, `bracket` (2,) the
    grid interval that started Newton, `multipliers` (2,) complex at k_h,
    `multipliers_below`/`multipliers_above` (2,) at k_h (1 -+ `probe`), `complex_pair`
    (bool: a complex pair crosses the unit circle, Neimark-Sacker)."""

    k_h: jnp.ndarray
    newton_steps: jnp.ndarray
    bracket: jnp.ndarray
    multipliers: jnp.ndarray
    multipliers_below: jnp.ndarray
    multipliers_above: jnp.ndarray
    complex_pair: jnp.ndarray


def _scan_grid(k_range, n_scan):
    """Descending log-spaced grid from k_range[1] to k_range[0]."""
    lo, hi = k_range
    return jnp.exp(jnp.linspace(jnp.log(hi), jnp.log(lo), n_scan))


def _check_scan(k_range, n_scan):
    check_range("k_range[0]", k_range[0], low=0.0)
    check_range("k_range[1]", k_range[1], low=float(k_range[0]))
    if int(n_scan) < 2:
        raise ValueError(f"n_scan = {n_scan!r} is invalid: it must be an integer >= 2")


@eqx.filter_jit
def _critical_jit(sw, k_grid, n_steps, rtol, atol, max_steps):
    return _critical_loop(sw, k_grid, n_steps, rtol, atol, max_steps)


def critical_kh(
    swimmer: Swimmer,
    *,
    k_range=(0.25, 2.0),
    n_scan: int = 10,
    probe: float = 0.05,
    n_steps: int = 32,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_steps: int = 30,
) -> CriticalResult:
    """Critical hook stiffness k_H*: the root of max|multiplier|(k_h) - 1 (paper §III.A).

    Walking down a log-spaced grid of `n_scan` values from k_range[1] brackets the stiffest
    k_h where the orbit is unstable; Newton then converges from the interpolated crossing, its
    derivative d rho/d k_h by forward-mode differentiation through the fixed point (implicit
    function theorem, optimistix ImplicitAdjoint) and the diffrax revolution: no finite
    differences. The multipliers at and on both sides of k_H* come from `floquet`.
    For derivatives of k_H* with respect to the swimmer use `kh_sensitivities` (implicit).

    **Arguments:** `swimmer`, `k_range` (lo, hi) > 0, `n_scan` >= 2, `probe` relative offset
    for the side multipliers, `n_steps` per revolution, Newton `rtol`, `atol`, `max_steps`
    (no bracket or no convergence raises).
    **Returns:** `CriticalResult`.
    """
    _check_scan(k_range, n_scan)
    check_range("probe", probe, low=0.0, high=0.5)
    _check_n_steps(n_steps)
    k, nit, bracket = _critical_jit(
        swimmer, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps
    )
    fl = [floquet(swimmer, kk, n_steps=n_steps) for kk in (k, k * (1 - probe), k * (1 + probe))]
    m = fl[0].multipliers
    return CriticalResult(
        k, nit, bracket, m, fl[1].multipliers, fl[2].multipliers, jnp.abs(jnp.imag(m[0])) > 0
    )


@eqx.filter_jit
def _batch_jit(sw, body_resistances, k_grid, n_steps, rtol, atol, max_steps):
    def one(Rb):
        s = eqx.tree_at(lambda m: m.body_resistance, sw, Rb)
        return _critical_loop(s, k_grid, n_steps, rtol, atol, max_steps)[0]

    return jax.vmap(one)(body_resistances)


def critical_kh_batch(
    swimmer: Swimmer,
    body_resistances,
    *,
    k_range=(0.25, 2.0),
    n_scan: int = 10,
    n_steps: int = 32,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_steps: int = 30,
):
    """k_H* for a batch of cell bodies, vmapped under one compilation.

    **Arguments:** `swimmer` (template: flagellum, hook model, motor torque),
    `body_resistances` (B, 6, 6) body resistance matrices about the attachment point (e.g.
    `jax.vmap(lambda b: stokes.spheroid_resistance(b, fluid, gap=0.0))(bodies)` for a batched
    `CellBody`, or stacked `stokes.body_resistance` results), other arguments as `critical_kh`.
    **Returns:** (B,) critical k_h.
    """
    R = jnp.asarray(body_resistances, float)
    if R.ndim != 3 or R.shape[1:] != (6, 6):
        raise ValueError(f"body_resistances has shape {R.shape}; expected shape (B, 6, 6)")
    _check_scan(k_range, n_scan)
    _check_n_steps(n_steps)
    return _batch_jit(swimmer, R, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps)


GEOMETRY_PARAMETERS = (
    "body_length",
    "body_width",
    "pitch",
    "helix_radius",
    "contour_length",
    "filament_radius",
)


def geometry_builder(hook_model=None, *, motor_torque=-2000e-21, n_rft: int = 400):
    """A differentiable `build(params) -> Swimmer` for `kh_sensitivities`.

    Closed-form spheroid body (`stokes.spheroid_resistance`, gap 0) and resistive-force-theory
    flagellum (`swim.rft_flagellum_resistance`): both differentiable in the geometry (the
    Stokeslet matrices need concrete point counts). Parameters (SI): `GEOMETRY_PARAMETERS`;
    missing ones take Table I values. **Returns:** `(build, table1)`, table1 the default dict.
    """
    from . import params as prm
    from . import stokes, swim

    b0, f0 = prm.CellBody(), prm.Flagellum()
    table1 = {
        "body_length": float(b0.length),
        "body_width": float(b0.width),
        "pitch": float(f0.pitch),
        "helix_radius": float(f0.helix_radius),
        "contour_length": float(f0.length),
        "filament_radius": float(f0.filament_radius),
    }

    def build(p):
        q = {**table1, **p}
        body = prm.CellBody(length=q["body_length"], width=q["body_width"])
        flag = prm.Flagellum(
            pitch=q["pitch"],
            helix_radius=q["helix_radius"],
            length=q["contour_length"],
            filament_radius=q["filament_radius"],
        )
        fluid = prm.Fluid()
        return swim.Swimmer(
            body_resistance=stokes.spheroid_resistance(body, fluid, gap=0.0),
            flagellum_resistance=swim.rft_flagellum_resistance(flag, fluid, n=n_rft),
            tip=jnp.zeros(3),
            motor_torque=motor_torque,
            hook_model=swim.LinearHook() if hook_model is None else hook_model,
        )

    return build, table1


def kh_sensitivities(build, params, *, k_range=(0.25, 2.0), n_scan: int = 10, n_steps: int = 32):
    """Logarithmic sensitivities d ln k_H* / d ln p of k_H* to named parameters.

    Forward-mode autodiff through `build` (the resistance assembly) and the implicit
    derivative of the root k_H* (dk* = -g_p dp / g_k, g = rho - 1) and, inside g, of the
    fixed point. Forward mode only (the revolution uses diffrax ForwardMode).

    **Arguments:** `build(params) -> Swimmer` (differentiable in `params`), `params` a dict
    name -> positive scalar, other arguments as `critical_kh`.
    **Returns:** `(k_star, {name: d ln k*/d ln p})`.
    """
    _check_scan(k_range, n_scan)
    _check_n_steps(n_steps)
    names = sorted(params)
    p0 = jnp.array([float(params[n]) for n in names])
    k_grid = _scan_grid(k_range, int(n_scan))

    def f(logp):
        sw = build(dict(zip(names, jnp.exp(logp))))
        v = jnp.log(_kstar_diff(sw, k_grid, n_steps))
        return v, v

    grads, lk = jax.jit(jax.jacfwd(f, has_aux=True))(jnp.log(p0))
    return float(jnp.exp(lk)), {n: float(g) for n, g in zip(names, grads)}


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
) -> dict:
    """Long-time trajectory size against k_h from one vmapped set of runs (paper Fig 3d).

    Each run starts with the flagellum along x (as in the paper) and lasts `n_revolutions`;
    the long-time window is the last `window` fraction. Near k_H* the growth per revolution is
    ~|multiplier| - 1, so runs there have not saturated: compare with the multipliers.

    **Arguments:** `swimmer`, `k_values` (n,), `n_revolutions`, `window` in (0, 1],
    `samples_per_revolution`, `rtol`, `atol` (static), `keep_trajectories`,
    `max_steps_per_revolution` (step limit; a run at the aligned rate needs ~30).
    **Returns:** dict of (n,) arrays: `theta_min`, `theta_max` (rad) and `radius` (m; largest
    distance of the flagellum end point from the body axis) in the window, `theta_max_all`
    (rad, whole run), `success` (bool; a run that hit the step limit -- the flagellum
    swinging far past the hook's validity -- has NaN window values and is reported, not
    hidden); with `keep_trajectories`, `trajectories` (a batched `swim.Trajectory`).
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
    out = {
        "theta_min": jnp.where(tr.success, jnp.min(th, axis=1), nan),
        "theta_max": jnp.where(tr.success, jnp.max(th, axis=1), nan),
        "radius": jnp.where(tr.success, jnp.max(rad, axis=1), nan),
        "theta_max_all": jnp.max(
            jnp.where(ok & jnp.isfinite(tr.theta), tr.theta, -jnp.inf), axis=1
        ),
        "success": tr.success,
    }
    if keep_trajectories:
        out["trajectories"] = tr
    return out


# ------------------------------------------------------------------ host-side cross-checks
def _cubic_root_and_value(a4, z4):
    """Given 4 samples (at s = -1, 0, 1, 2) of a(s), z(s) with a(0) < 0 <= a(1): the value of
    z at the root of the cubic interpolant of a in [0, 1] (bisection)."""
    s_nodes = np.array([-1.0, 0.0, 1.0, 2.0])
    ca = np.polyfit(s_nodes, a4, 3)
    cz = np.polyfit(s_nodes, z4, 3)
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.polyval(ca, mid) < 0:
            lo = mid
        else:
            hi = mid
    return float(np.polyval(cz, 0.5 * (lo + hi)))


def section_points(traj, *, gamma0: float = 0.0):
    """Axis charts c_n = (r_y, r_z) where the spin phase crosses gamma0 + 2 pi n (n >= 1).

    Direct long-time evolution sampled once per revolution (host-side, NumPy), from a
    `swim.Trajectory` (use >= 32 samples per revolution). **Returns:** (N, 2) array.
    """
    g = np.asarray(traj.spin_phase) - gamma0
    r = np.asarray(traj.r)
    out = []
    n = 1
    for i in range(1, len(g) - 2):
        while g[i] < 2 * np.pi * n <= g[i + 1]:
            a4 = g[i - 1 : i + 3] - 2 * np.pi * n
            out.append([_cubic_root_and_value(a4, r[i - 1 : i + 3, j]) for j in (1, 2)])
            n += 1
    return np.asarray(out)


def line_map(traj, c_star, tangent, *, window):
    """The paper's 1-D line Poincare map (§III.A) from a trajectory near an orbit.

    The line passes through the orbit point c_star (2,) normal to the orbit's chart tangent
    `tangent` (2,); zeta_n are the successive crossings of the axis trajectory with the line
    in the orbit's direction of motion, while |zeta| < `window`. The sequence of one linear
    coordinate of a 2-D linear map obeys its characteristic recurrence, so a least-squares fit
    zeta_{n+1} = p zeta_n + q zeta_{n-1} + s gives the line-map multipliers mu (roots of
    mu^2 - p mu - q), to compare with the Floquet multipliers; |g~| = max |mu|.

    **Returns:** dict with `zeta` (N,), `mu` (2,) complex, `g_tilde` = max |mu|.
    """
    t = np.asarray(tangent, float)
    t = t / np.linalg.norm(t)
    nrm = np.array([-t[1], t[0]])
    d = np.asarray(traj.r)[:, 1:] - np.asarray(c_star)[None, :]
    a = d @ t
    z = d @ nrm
    zeta = []
    for i in range(1, len(a) - 2):
        if a[i] < 0 <= a[i + 1] and abs(z[i]) < window:
            zeta.append(_cubic_root_and_value(a[i - 1 : i + 3], z[i - 1 : i + 3]))
        elif a[i] < 0 <= a[i + 1] and len(zeta) > 0:
            break
    zeta = np.asarray(zeta)
    if zeta.size < 6:
        raise ValueError(f"line_map found {zeta.size} crossings; need >= 6 (run longer)")
    A = np.stack([zeta[1:-1], zeta[:-2], np.ones(zeta.size - 2)], axis=1)
    (p, q, _), *_ = np.linalg.lstsq(A, zeta[2:], rcond=None)
    mu = np.roots([1.0, -p, -q])
    return {"zeta": zeta, "mu": mu, "g_tilde": float(np.max(np.abs(mu)))}
