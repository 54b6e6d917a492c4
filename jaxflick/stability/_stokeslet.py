"""k_H* and its sensitivities through the regularized-Stokeslet resistances.

The body and flagellum 6 x 6 matrices come from the meshes and the dense Stokeslet solve at a
static resolution (`stokeslet_resistances`), differentiated exactly (the dense solve's
identity dR = dK^T X + X^T dK - X^T dG X / mu, reusing the LU); `kh_sensitivities_stokeslet`
pushes them through the implicit derivative of k_H* (`_critical`), and `kh_star_stokeslet` is
the matching k_H* for finite-difference checks.
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp

from .._validate import check_range, raise_on_result
from ._critical import (
    CRITICAL_RESULTS,
    GEOMETRY_PARAMETERS,
    _check_scan,
    _checked_sensitivities,
    _critical_core_jit,
    _kstar_diff,
    _scan_grid,
)
from ._map import _check_n_steps

_BODY_PARAMETERS = ("body_length", "body_width")
_FLAGELLUM_PARAMETERS = ("pitch", "helix_radius", "contour_length", "filament_radius")


def _stokeslet_resolution(n_body, n_rings, n_per_ring, body_eps_ratio, flagellum_eps_ratio):
    """Static mesh sizes (Python ints) and eps ratios; n_rings default: the Table I rule."""
    from .. import params as prm
    from .. import stokes

    n_body = stokes.DEFAULT_N_BODY if n_body is None else int(n_body)
    n_per_ring = stokes.DEFAULT_N_PER_RING if n_per_ring is None else int(n_per_ring)
    n_rings = stokes.default_rings(prm.Flagellum(), n_per_ring) if n_rings is None else int(n_rings)
    body_eps_ratio = stokes.BODY_EPS_RATIO if body_eps_ratio is None else float(body_eps_ratio)
    flagellum_eps_ratio = (
        stokes.FLAGELLUM_EPS_RATIO if flagellum_eps_ratio is None else float(flagellum_eps_ratio)
    )
    if n_body < 12 or n_rings < 2 or n_per_ring < 3:
        raise ValueError(
            f"n_body = {n_body}, n_rings = {n_rings}, n_per_ring = {n_per_ring} are invalid: "
            "need n_body >= 12, n_rings >= 2, n_per_ring >= 3"
        )
    check_range("body_eps_ratio", body_eps_ratio, high=10.0)
    check_range("flagellum_eps_ratio", flagellum_eps_ratio, high=10.0)
    return n_body, n_rings, n_per_ring, body_eps_ratio, flagellum_eps_ratio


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
    body_eps_ratio=None,
    flagellum_eps_ratio=None,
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
    `body_eps_ratio`, `flagellum_eps_ratio` (defaults `stokes.BODY_EPS_RATIO`,
    `stokes.FLAGELLUM_EPS_RATIO`), `tangents` (False: matrices only),
    `derivative` ("adjoint" or "direct", see above).
    **Returns:** `(R_body (6, 6), R_flag (6, 6), dR)` with `dR[name] = (dR_body/d ln p,
    dR_flag/d ln p)`, each (6, 6) (`{}` when `tangents` is False).
    """
    nb, nr, npr, ebr, efr = _stokeslet_resolution(
        n_body, n_rings, n_per_ring, body_eps_ratio, flagellum_eps_ratio
    )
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
        Rb = _body_jvp(lb, jnp.zeros(2), nb, ebr, derivative)[0]
        Rf = _flag_jvp(lf, jnp.zeros(4), nr, npr, efr, derivative)[0]
        return Rb, Rf, dR
    for i, name in enumerate(_BODY_PARAMETERS):
        Rb, t = _body_jvp(lb, jnp.eye(2)[i], nb, ebr, derivative)
        dR[name] = (t, z6)
    for i, name in enumerate(_FLAGELLUM_PARAMETERS):
        Rf, t = _flag_jvp(lf, jnp.eye(4)[i], nr, npr, efr, derivative)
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
    body_eps_ratio=None,
    flagellum_eps_ratio=None,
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
    `n_per_ring`, `body_eps_ratio`, `flagellum_eps_ratio` (see `stokeslet_resistances`),
    `k_range`, `n_scan`, `n_steps` as `critical_kh`.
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
        params,
        n_body=n_body,
        n_rings=n_rings,
        n_per_ring=n_per_ring,
        body_eps_ratio=body_eps_ratio,
        flagellum_eps_ratio=flagellum_eps_ratio,
    )
    sw = _stokeslet_swimmer(Rb, Rf, params, hook_model, motor)
    dRb = jnp.stack([dR[n][0] for n in names])
    dRf = jnp.stack([dR[n][1] for n in names])
    grads, lk = _directional_jit(sw, dRb, dRf, _scan_grid(k_range, int(n_scan)), n_steps)
    return _checked_sensitivities(lk, grads, names, "kh_sensitivities_stokeslet")


def kh_star_stokeslet(
    params=None,
    *,
    hook_model=None,
    motor=None,
    n_body=None,
    n_rings=None,
    n_per_ring=None,
    body_eps_ratio=None,
    flagellum_eps_ratio=None,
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
        body_eps_ratio=body_eps_ratio,
        flagellum_eps_ratio=flagellum_eps_ratio,
        tangents=False,
    )
    sw = _stokeslet_swimmer(Rb, Rf, params, hook_model, motor)
    k, _, _, code = _critical_core_jit(
        sw, _scan_grid(k_range, int(n_scan)), n_steps, rtol, atol, max_steps
    )
    raise_on_result(k, code, CRITICAL_RESULTS, "kh_star_stokeslet", "widen k_range")
    return float(k)
