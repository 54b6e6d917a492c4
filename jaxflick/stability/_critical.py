"""Critical stiffness k_H* (root of max|multiplier| - 1), batch over bodies, sensitivities.

See the package docstring of `jaxflick.stability` (paper §III.A).
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp

from .._validate import check_range
from ..swim import Swimmer
from ._map import _check_n_steps, _floquet_core, floquet, spectral_radius


def _rho_minus_one(k_h, sw, n_steps):
    """g(k_h) = spectral radius of dP/dc at the fixed point - 1 (tight inner tolerances)."""
    _, J, _, _ = _floquet_core(sw, k_h, n_steps, 1e-12, 1e-13, 40)
    return spectral_radius(J) - 1.0


# Result codes of the k_H* search (`critical_kh_batch(..., throw=False)`): index -> reason.
CRITICAL_RESULTS = (
    "converged",
    "stable over the whole scan grid: no crossing of max|multiplier| = 1 in k_range",
    "unstable already at the stiff end k_range[1]",
    "Newton did not converge within max_steps",
    "non-finite k_h (a fixed point or multiplier failed)",
)


def _critical_loop(sw, k_grid, n_steps, rtol, atol, max_steps):
    """`_critical_core` raising (eqx.error_if) where it fails. Returns (k*, steps, bracket)."""
    k, nit, bracket, code = _critical_core(sw, k_grid, n_steps, rtol, atol, max_steps)
    k = eqx.error_if(
        k,
        code != 0,
        "critical_kh: no crossing of max|multiplier| = 1 on the scan grid, or Newton did not "
        "converge (widen k_range or raise max_steps)",
    )
    return k, nit, bracket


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
            "code": jnp.select(
                [stiff_end, grid_out, (n_newton >= max_steps) & ~conv, ~jnp.isfinite(k_new)],
                [2, 1, 3, 4],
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
        return eqx.error_if(
            k,
            code != 0,
            "critical_kh_batch: no crossing of max|multiplier| = 1 on the scan grid, or Newton "
            "did not converge for some body (widen k_range or raise max_steps; throw=False "
            "reports the failing points instead)",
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
    return float(jnp.exp(lk)), {n: float(g) for n, g in zip(names, grads)}


# ------------------------------------------------------------ Stokeslet-based sensitivities

_BODY_PARAMETERS = ("body_length", "body_width")
_FLAGELLUM_PARAMETERS = ("pitch", "helix_radius", "contour_length", "filament_radius")


def _stokeslet_resolution(n_body, n_rings, n_per_ring, eps_ratio):
    """Static mesh sizes (Python ints) and eps ratio; n_rings default: the Table I rule."""
    from .. import params as prm
    from .. import stokes

    n_body = stokes.DEFAULT_N_BODY if n_body is None else int(n_body)
    n_per_ring = stokes.DEFAULT_N_PER_RING if n_per_ring is None else int(n_per_ring)
    n_rings = stokes.default_rings(prm.Flagellum(), n_per_ring) if n_rings is None else int(n_rings)
    eps_ratio = stokes.DEFAULT_EPS_RATIO if eps_ratio is None else float(eps_ratio)
    if n_body < 12 or n_rings < 2 or n_per_ring < 3:
        raise ValueError(
            f"n_body = {n_body}, n_rings = {n_rings}, n_per_ring = {n_per_ring} are invalid: "
            "need n_body >= 12, n_rings >= 2, n_per_ring >= 3"
        )
    check_range("eps_ratio", eps_ratio, high=10.0)
    return n_body, n_rings, n_per_ring, eps_ratio


def _table1():
    from .. import params as prm

    b0, f0 = prm.CellBody(), prm.Flagellum()
    return {
        "body_length": float(b0.length),
        "body_width": float(b0.width),
        "pitch": float(f0.pitch),
        "helix_radius": float(f0.helix_radius),
        "contour_length": float(f0.length),
        "filament_radius": float(f0.filament_radius),
    }


def _stokeslet_body_R(logp, n_body, eps_ratio, derivative="adjoint"):
    """Stokeslet body matrix (gap 0, about the pole) as a function of ln(length, width)."""
    from .. import params as prm
    from .. import stokes

    p = jnp.exp(logp)
    body = prm.CellBody(length=p[0], width=p[1])
    fluid = prm.Fluid()
    if derivative == "direct":
        return stokes.body_resistance(
            body, fluid, n=n_body, eps_ratio=eps_ratio, gap=0.0, cache=False
        )
    pts, e = stokes.body_points(body, n=n_body, eps_ratio=eps_ratio, gap=0.0)
    return stokes.dense_resistance(pts, e, fluid.viscosity)


def _stokeslet_flag_R(logp, n_rings, n_per_ring, eps_ratio, derivative="adjoint"):
    """Stokeslet flagellum matrix as a function of ln(pitch, helix radius, L, filament r)."""
    from .. import params as prm
    from .. import stokes

    p = jnp.exp(logp)
    flag = prm.Flagellum(pitch=p[0], helix_radius=p[1], length=p[2], filament_radius=p[3])
    fluid = prm.Fluid()
    if derivative == "direct":
        return stokes.flagellum_resistance(
            flag, fluid, n_rings=n_rings, n_per_ring=n_per_ring, eps_ratio=eps_ratio, cache=False
        )
    pts, e = stokes.flagellum_points(
        flag, n_rings=n_rings, n_per_ring=n_per_ring, eps_ratio=eps_ratio
    )
    return stokes.dense_resistance(pts, e, fluid.viscosity)


@functools.partial(jax.jit, static_argnames=("n_body", "eps_ratio", "derivative"))
def _body_jvp(logp, v, n_body, eps_ratio, derivative):
    return jax.jvp(lambda x: _stokeslet_body_R(x, n_body, eps_ratio, derivative), (logp,), (v,))


@functools.partial(jax.jit, static_argnames=("n_rings", "n_per_ring", "eps_ratio", "derivative"))
def _flag_jvp(logp, v, n_rings, n_per_ring, eps_ratio, derivative):
    return jax.jvp(
        lambda x: _stokeslet_flag_R(x, n_rings, n_per_ring, eps_ratio, derivative), (logp,), (v,)
    )


def stokeslet_resistances(
    params=None,
    *,
    n_body=None,
    n_rings=None,
    n_per_ring=None,
    eps_ratio=None,
    tangents: bool = True,
    derivative: str = "adjoint",
):
    """Regularized-Stokeslet body and flagellum matrices and their log-parameter derivatives.

    Body: `stokes.body_resistance(body, fluid, gap=0, n=n_body)` (flagellum at the pole, as in
    `Swimmer.from_params`); flagellum: `stokes.flagellum_resistance(..., n_rings=n_rings)`
    (static mesh: the ring count does not follow the contour length, so the mesh stays the
    same size and the assembly is differentiable). Derivatives by forward-mode autodiff
    (`jax.jvp`, one tangent per parameter, one compilation per surface) through the mesh
    (`stokes.body_points`, `stokes.flagellum_points`) and the dense Stokeslet assembly
    (`stokes.assemble`); the linear solve by `derivative`: "adjoint" (default) the exact
    identity dR = dK^T X + X^T dK - X^T dG X / mu reusing the primal LU (O(N^2) per tangent),
    "direct" plain jvp through `stokes.body_resistance` / `stokes.flagellum_resistance`
    including the LU factorization (O(N^3) per tangent; same numbers, for cross-checks).
    Both are computed traced (no disk cache, and `mesh.helix_tube`'s resolution check, which
    needs concrete values, is not applied).

    **Arguments:** `params` dict name -> value (SI) for names in `GEOMETRY_PARAMETERS`
    (missing: Table I), `n_body` (default `stokes.DEFAULT_N_BODY`), `n_rings` (default the
    Table I ring rule of `stokes.flagellum_resistance`, 321), `n_per_ring` (default 7),
    `eps_ratio` (default `stokes.DEFAULT_EPS_RATIO`), `tangents` (False: matrices only),
    `derivative` ("adjoint" or "direct", see above).
    **Returns:** `(R_body (6, 6), R_flag (6, 6), dR)` with `dR[name] = (dR_body/d ln p,
    dR_flag/d ln p)`, each (6, 6) (`{}` when `tangents` is False).
    """
    nb, nr, npr, er = _stokeslet_resolution(n_body, n_rings, n_per_ring, eps_ratio)
    q = {**_table1(), **(params or {})}
    unknown = set(q) - set(GEOMETRY_PARAMETERS)
    if unknown:
        raise ValueError(
            f"params has unknown names {sorted(unknown)}; valid: {GEOMETRY_PARAMETERS}"
        )
    for k in GEOMETRY_PARAMETERS:
        check_range(f"params[{k!r}]", q[k], unit="m")
    lb = jnp.log(jnp.array([q[k] for k in _BODY_PARAMETERS]))
    lf = jnp.log(jnp.array([q[k] for k in _FLAGELLUM_PARAMETERS]))
    z6 = jnp.zeros((6, 6))
    dR = {}
    if not tangents:
        Rb = _body_jvp(lb, jnp.zeros(2), nb, er, derivative)[0]
        Rf = _flag_jvp(lf, jnp.zeros(4), nr, npr, er, derivative)[0]
        return Rb, Rf, dR
    for i, name in enumerate(_BODY_PARAMETERS):
        Rb, t = _body_jvp(lb, jnp.eye(2)[i], nb, er, derivative)
        dR[name] = (t, z6)
    for i, name in enumerate(_FLAGELLUM_PARAMETERS):
        Rf, t = _flag_jvp(lf, jnp.eye(4)[i], nr, npr, er, derivative)
        dR[name] = (z6, t)
    return Rb, Rf, dR


def _stokeslet_swimmer(Rb, Rf, params, hook_model, motor):
    from .. import mesh, swim
    from .. import params as prm

    q = {**_table1(), **(params or {})}
    flag = prm.Flagellum(
        pitch=q["pitch"],
        helix_radius=q["helix_radius"],
        length=q["contour_length"],
        filament_radius=q["filament_radius"],
    )
    return swim.Swimmer(
        body_resistance=Rb,
        flagellum_resistance=Rf,
        tip=mesh.helix_centreline(flag, 200)[0][-1],  # output only
        motor=prm.Motor() if motor is None else motor,
        hook_model=swim.LinearHook() if hook_model is None else hook_model,
    )


@eqx.filter_jit
def _directional_jit(sw, dRb, dRf, k_grid, n_steps):
    """(ln k*, d ln k*/dc) along the tangents (dRb[i], dRf[i]), c (n,) at 0 (implicit)."""

    def f(c):
        s = eqx.tree_at(
            lambda m: (m.body_resistance, m.flagellum_resistance),
            sw,
            (
                sw.body_resistance + jnp.tensordot(c, dRb, 1),
                sw.flagellum_resistance + jnp.tensordot(c, dRf, 1),
            ),
        )
        v = jnp.log(_kstar_diff(s, k_grid, n_steps))
        return v, v

    return jax.jacfwd(f, has_aux=True)(jnp.zeros(dRb.shape[0]))


def kh_sensitivities_stokeslet(
    params=None,
    names=GEOMETRY_PARAMETERS,
    *,
    hook_model=None,
    motor=None,
    n_body=None,
    n_rings=None,
    n_per_ring=None,
    eps_ratio=None,
    k_range=(0.25, 2.0),
    n_scan: int = 10,
    n_steps: int = 32,
):
    """d ln k_H* / d ln p through the regularized-Stokeslet resistance assembly (paper §III.A).

    The chain rule in two exact forward-mode pieces: (1) `stokeslet_resistances` gives the
    Stokeslet matrices R_c, R_f and their tangents dR/d ln p by `jax.jvp` through the mesh,
    the assembly and the LU solve; (2) the root k* of rho(k, R) = 1 is differentiated along
    each tangent by the implicit function theorem (dk* = -(d rho/dR . dR) / (d rho/dk), the
    same custom JVP as `kh_sensitivities`, with d rho by forward mode through the diffrax
    revolution and the optimistix fixed point). No finite differences. With the default
    resolution (the `stokes` defaults, as `Swimmer.from_params`) k* is the full-mode k_H*.

    **Arguments:** `params` (dict, SI; missing names: Table I), `names` (subset of
    `GEOMETRY_PARAMETERS` to differentiate), `hook_model` (default `swim.LinearHook()`),
    `motor` (`params.Motor`, default Table I), the static resolution `n_body`, `n_rings`,
    `n_per_ring`, `eps_ratio` (see `stokeslet_resistances`), `k_range`, `n_scan`, `n_steps` as
    `critical_kh`.
    **Returns:** `(k_star, {name: d ln k*/d ln p})`.
    """
    names = tuple(names)
    bad = [n for n in names if n not in GEOMETRY_PARAMETERS]
    if bad or not names:
        raise ValueError(
            f"names = {names!r} is invalid: a non-empty subset of {GEOMETRY_PARAMETERS}"
        )
    _check_scan(k_range, n_scan)
    _check_n_steps(n_steps)
    Rb, Rf, dR = stokeslet_resistances(
        params, n_body=n_body, n_rings=n_rings, n_per_ring=n_per_ring, eps_ratio=eps_ratio
    )
    sw = _stokeslet_swimmer(Rb, Rf, params, hook_model, motor)
    dRb = jnp.stack([dR[n][0] for n in names])
    dRf = jnp.stack([dR[n][1] for n in names])
    grads, lk = _directional_jit(sw, dRb, dRf, _scan_grid(k_range, int(n_scan)), n_steps)
    return float(jnp.exp(lk)), {n: float(g) for n, g in zip(names, grads)}


def kh_star_stokeslet(
    params=None,
    *,
    hook_model=None,
    motor=None,
    n_body=None,
    n_rings=None,
    n_per_ring=None,
    eps_ratio=None,
    k_range=(0.25, 2.0),
    n_scan: int = 10,
    n_steps: int = 32,
    rtol: float = 1e-10,
    atol: float = 1e-10,
    max_steps: int = 30,
):
    """k_H* (float) at the given geometry with the same Stokeslet matrices as
    `kh_sensitivities_stokeslet` (same static resolution, same traced assembly); for the
    finite-difference checks. Arguments as there, Newton tolerances as `critical_kh`."""
    _check_scan(k_range, n_scan)
    _check_n_steps(n_steps)
    Rb, Rf, _ = stokeslet_resistances(
        params,
        n_body=n_body,
        n_rings=n_rings,
        n_per_ring=n_per_ring,
        eps_ratio=eps_ratio,
        tangents=False,
    )
    sw = _stokeslet_swimmer(Rb, Rf, params, hook_model, motor)
    k, _, _ = _critical_jit(sw, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps)
    return float(k)
