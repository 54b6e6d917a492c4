"""Critical stiffness k_H* (root of max|multiplier| - 1), batch over bodies, sensitivities.

See the package docstring of `jaxflick.stability` (paper §III.A).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from .._validate import check_range, raise_on_result
from ..swim import Swimmer
from ._map import _check_n_steps, _floquet_core, floquet, spectral_radius


def _rho_minus_one(k_h, sw, n_steps):
    """g(k_h) = spectral radius of dP/dc at the fixed point - 1 (tight inner tolerances);
    NaN where the fixed point failed."""
    _, J, _, failed, _ = _floquet_core(sw, k_h, n_steps, 1e-12, 1e-13, 40)
    return jnp.where(failed, jnp.nan, spectral_radius(J) - 1.0)


# Result codes of the k_H* search (`critical_kh_batch(..., throw=False)`): index -> reason.
CRITICAL_RESULTS = (
    "converged",
    "stable over the whole scan grid: no crossing of max|multiplier| = 1 in k_range",
    "unstable already at the stiff end k_range[1]",
    "Newton did not converge within max_steps",
    "non-finite k_h or rho (the fixed point of the return map failed at some k_h)",
)


def _critical_core(sw, k_grid, n_steps, rtol, atol, max_steps):
    """Bracketing walk down `k_grid` then Newton, in ONE while loop around jvp(g).

    Every iteration evaluates (g, dg/dk) = jax.jvp(g) at the current k (dg/dk by forward-mode
    differentiation through the diffrax revolution and, by the implicit function theorem,
    through the optimistix fixed point). Phase 0 walks the descending grid until g > 0 (the
    first unstable stiffness from above) and starts Newton at the log-linear interpolation of
    the bracket; phase 1 is Newton, k <- k - g / g'. One instance of jvp(g) in the graph keeps
    the compile time down. Returns (k*, Newton steps, bracket (2,), result code): the code
    indexes `CRITICAL_RESULTS` (0 converged); nothing raises here.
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
        grid_out = (st["phase"] == 0) & ~found & (st["i"] + 1 >= n_grid)
        stiff_end = (st["i"] == 0) & (g > 0)  # unstable already at the stiff end
        ran_out = grid_out | stiff_end
        # phase 1: Newton
        step = g / dg
        k_newton = k - step
        conv = (st["phase"] == 1) & (jnp.abs(step) <= atol + rtol * jnp.abs(k))
        bad = ~jnp.isfinite(g) | ((st["phase"] == 1) & ~jnp.isfinite(dg))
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
            "done": conv | ran_out | bad | (n_newton >= max_steps),
            "code": jnp.select(
                [bad | ~jnp.isfinite(k_new), stiff_end, grid_out, (n_newton >= max_steps) & ~conv],
                [4, 2, 1, 3],
                0,
            ),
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
        "code": jnp.asarray(0),
    }
    st = jax.lax.while_loop(cond, body, st0)
    return st["k_prev"], st["n_newton"], st["bracket"], st["code"]


def _kstar_or_nan(sw, k_grid, n_steps, rtol, atol, max_steps):
    k, _, _, code = _critical_core(sw, k_grid, n_steps, rtol, atol, max_steps)
    return jnp.where(code == 0, k, jnp.nan)


def _kstar_diff(sw, k_grid, n_steps=32, rtol=1e-10, atol=1e-10, max_steps=30):
    """k* as a function of the swimmer, forward-mode differentiable (implicit derivative);
    NaN (value and derivative) where the search fails, checked by the callers."""
    f = jax.custom_jvp(lambda s, g: _kstar_or_nan(s, g, n_steps, rtol, atol, max_steps))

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
    (bool: a complex pair crosses the unit circle, Neimark-Sacker), `result` (int code
    indexing `CRITICAL_RESULTS`, 0 converged; with `throw=False` a failed search returns
    NaN k_h and multipliers with its code)."""

    k_h: jnp.ndarray
    newton_steps: jnp.ndarray
    bracket: jnp.ndarray
    multipliers: jnp.ndarray
    multipliers_below: jnp.ndarray
    multipliers_above: jnp.ndarray
    complex_pair: jnp.ndarray
    result: jnp.ndarray = eqx.field(default=0, converter=jnp.asarray)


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
def _critical_core_jit(sw, k_grid, n_steps, rtol, atol, max_steps):
    return _critical_core(sw, k_grid, n_steps, rtol, atol, max_steps)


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
    throw: bool = True,
) -> CriticalResult:
    """Critical hook stiffness k_H*: the root of max|multiplier|(k_h) - 1 (paper §III.A).

    Walking down a log-spaced grid of `n_scan` values from k_range[1] brackets the stiffest
    k_h where the orbit is unstable; Newton then converges from the interpolated crossing, its
    derivative d rho/d k_h by forward-mode differentiation through the fixed point (implicit
    function theorem, optimistix ImplicitAdjoint) and the diffrax revolution: no finite
    differences. The multipliers at and on both sides of k_H* come from `floquet`.
    For derivatives of k_H* with respect to the swimmer use `kh_sensitivities` (implicit).

    **Arguments:** `swimmer`, `k_range` (lo, hi) > 0, `n_scan` >= 2, `probe` relative offset
    for the side multipliers, `n_steps` per revolution, Newton `rtol`, `atol`, `max_steps`,
    `throw` (raise when the search fails; False: return the result with its code).
    **Returns:** `CriticalResult`.
    **Raises:** `ValueError` for bad settings; `RuntimeError` with the reason
    (`CRITICAL_RESULTS`) when the search fails and `throw` is True.
    """
    _check_scan(k_range, n_scan)
    check_range("probe", probe, low=0.0, high=0.5)
    _check_n_steps(n_steps)
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    k, nit, bracket, code = _critical_core_jit(
        swimmer, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps
    )
    if int(code) != 0:
        if throw:
            raise_on_result(
                k,
                code,
                CRITICAL_RESULTS,
                "critical_kh",
                "widen k_range or raise max_steps; throw=False returns the result with its code",
            )
        nan = jnp.full(2, jnp.nan + 0j)
        return CriticalResult(jnp.nan, nit, bracket, nan, nan, nan, jnp.asarray(False), code)
    fl = [floquet(swimmer, kk, n_steps=n_steps) for kk in (k, k * (1 - probe), k * (1 + probe))]
    m = fl[0].multipliers
    return CriticalResult(
        k,
        nit,
        bracket,
        m,
        fl[1].multipliers,
        fl[2].multipliers,
        jnp.abs(jnp.imag(m[0])) > 0,
        code,
    )


@eqx.filter_jit
def _batch_jit(sw, body_resistances, flagellum_resistances, k_grid, n_steps, rtol, atol, max_steps):
    def one(Rb, Rf):
        s = eqx.tree_at(lambda m: (m.body_resistance, m.flagellum_resistance), sw, (Rb, Rf))
        return _critical_core(s, k_grid, n_steps, rtol, atol, max_steps)

    k, _, _, code = jax.vmap(one)(body_resistances, flagellum_resistances)
    return k, code


def critical_kh_batch(
    swimmer: Swimmer,
    body_resistances,
    *,
    flagellum_resistances=None,
    k_range=(0.25, 2.0),
    n_scan: int = 10,
    n_steps: int = 32,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_steps: int = 30,
    throw: bool = True,
):
    """k_H* for a batch of cell bodies (and flagella), vmapped under one compilation.

    **Arguments:** `swimmer` (template: flagellum, hook model, motor torque),
    `body_resistances` (B, 6, 6) body resistance matrices about the attachment point (e.g.
    `jax.vmap(lambda b: stokes.spheroid_resistance(b, fluid, gap=0.0))(bodies)` for a batched
    `CellBody`, or stacked `stokes.body_resistance` results), `flagellum_resistances`
    (B, 6, 6) per-point flagellum matrices (default: the template's for every point), `throw`
    (True: a point that fails raises; False: see Returns), other arguments as `critical_kh`.
    **Returns:** (B,) critical k_h; with `throw=False`, `(k_h, result)`: `k_h` (B,) NaN where
    the search failed and `result` (B,) int codes indexing `CRITICAL_RESULTS` (0 converged).
    **Raises:** `ValueError` for bad shapes or scan settings (before tracing).
    """
    R = jnp.asarray(body_resistances, float)
    if R.ndim != 3 or R.shape[1:] != (6, 6):
        raise ValueError(f"body_resistances has shape {R.shape}; expected shape (B, 6, 6)")
    if flagellum_resistances is None:
        F = jnp.broadcast_to(jnp.asarray(swimmer.flagellum_resistance, float), R.shape)
    else:
        F = jnp.asarray(flagellum_resistances, float)
        if F.shape != R.shape:
            raise ValueError(
                f"flagellum_resistances has shape {F.shape}; expected {R.shape} (as "
                "body_resistances)"
            )
    _check_scan(k_range, n_scan)
    _check_n_steps(n_steps)
    if not isinstance(throw, bool):
        raise ValueError(f"throw = {throw!r} is invalid: it must be True or False")
    k, code = _batch_jit(
        swimmer, R, F, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps
    )
    if throw:
        return raise_on_result(
            k,
            code,
            CRITICAL_RESULTS,
            "critical_kh_batch",
            "widen k_range or raise max_steps; throw=False reports the failing points instead",
        )
    return jnp.where(code == 0, k, jnp.nan), code


GEOMETRY_PARAMETERS = (
    "body_length",
    "body_width",
    "pitch",
    "helix_radius",
    "contour_length",
    "filament_radius",
)


def geometry_builder(hook_model=None, *, motor=None, n_rft: int = 400):
    """A differentiable `build(params) -> Swimmer` for `kh_sensitivities`.

    Closed-form spheroid body (`stokes.spheroid_resistance`, gap 0) and resistive-force-theory
    flagellum (`rft.centreline_resistance` with spin drag): both differentiable in the geometry (the
    Stokeslet matrices need concrete point counts). Parameters (SI): `GEOMETRY_PARAMETERS`;
    missing ones take Table I values. **Returns:** `(build, table1)`, table1 the default dict.
    """
    from .. import params as prm
    from .. import rft, stokes, swim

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
            flagellum_resistance=rft.centreline_resistance(flag, fluid, n=n_rft, spin_drag=True),
            tip=jnp.zeros(3),
            motor=prm.Motor() if motor is None else motor,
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
    return _checked_sensitivities(lk, grads, names, "kh_sensitivities")


def _checked_sensitivities(lk, grads, names, where):
    """(k*, {name: d ln k*/d ln p}) from ln k* and its gradient; raises where k* failed."""
    if not bool(jnp.isfinite(lk)):
        raise RuntimeError(
            f"{where}: the k_H* search failed (no crossing of max|multiplier| = 1 in k_range, "
            "or Newton did not converge); widen k_range"
        )
    return float(jnp.exp(lk)), {n: float(g) for n, g in zip(names, grads)}
