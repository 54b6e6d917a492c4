"""Quantities a sweep evaluates (`Quantity`, `register`) and three built in: hook end
angles, k_H*, hook loads (the coupled onset is in `_coupled`); validation of the points
against a quantity."""

from __future__ import annotations

import dataclasses
import functools
import json
from collections.abc import Callable, Mapping

import jax
import jax.numpy as jnp
import numpy as np

from ..params import CellBody, Flagellum, Fluid
from ._points import _GEOMETRY, _STIFFNESS, OUTPUTS, PARAMETERS, Points, _defaults


# ------------------------------------------------------------------------------ quantities
@dataclasses.dataclass(frozen=True, eq=False)  # hashed by identity (compiled-program cache)
class Quantity:
    """A quantity a sweep can evaluate.

    **Fields:**
    - `name`, `description`.
    - `parameters`: names (keys of `PARAMETERS`) it accepts; `required`: those without a
      default; missing others take Table I values (`jaxflick.params`).
    - `outputs`: output column names (keys of `OUTPUTS`); `main`: the one plotted.
    - `options`: option name -> default (JSON values: str, int, float, lists).
    - `prepare(rows, options) -> dict`: host side, once per chunk and process, for the
      process's own rows (dict name -> (r,) SI arrays); returns per-point arrays (leading
      axis r), e.g. resistance matrices. May be expensive (Stokeslet solves), never traced.
    - `compute(inputs, options) -> (outputs, result)`: traceable (jit, shard_map) over a
      batch of `prepare`'s arrays; `outputs` name -> (b,) and `result` (b,) int codes
      indexing `reasons` (0: ok). Each point's outputs must not depend on the others.
    - `reasons`: text per result code (or a function returning it, resolved on first use,
      so that importing this module stays light); `finish(table, given, values) -> dict`: optional
      host-side extra output columns from the complete table, the names the user gave and
      the outputs.
    - `choices`: option name -> allowed values (checked before computing).
    - `needs_stiffness`: the quantity uses k_H (given, or EI / (|M_M| L_H) from `hook_ei`,
      `hook_length`, `motor_torque`, Table I where missing); False: only when given.
    """

    name: str
    description: str
    parameters: tuple[str, ...]
    outputs: tuple[str, ...]
    prepare: Callable
    compute: Callable
    options: Mapping = dataclasses.field(default_factory=dict)
    required: tuple[str, ...] = ()
    reasons: tuple[str, ...] | Callable[[], tuple[str, ...]] = ("ok",)
    main: str = ""
    finish: Callable | None = None
    needs_stiffness: bool = False
    choices: Mapping = dataclasses.field(default_factory=dict)


QUANTITIES: dict[str, Quantity] = {}


def register(quantity: Quantity) -> Quantity:
    """Add `quantity` to `QUANTITIES` (a new name; its parameters and outputs must be known)."""
    if quantity.name in QUANTITIES:
        raise ValueError(f"quantity {quantity.name!r} is already registered")
    unknown = [p for p in quantity.parameters if p not in PARAMETERS]
    unknown += [o for o in quantity.outputs if o not in OUTPUTS]
    if unknown:
        raise ValueError(
            f"quantity {quantity.name!r} uses unknown names {unknown}; add them to "
            "PARAMETERS / OUTPUTS first"
        )
    QUANTITIES[quantity.name] = quantity
    return quantity


def _nonfinite(values):
    """Result code 1 where any output is non-finite."""
    ok = functools.reduce(lambda a, b: a & b, [jnp.isfinite(v) for v in values.values()])
    return jnp.where(ok, 0, 1)


# k_H from the hook (EI, L_H) and the motor torque, where k_h is not given
def _k_h_of(rows):
    if "k_h" in rows:
        return np.asarray(rows["k_h"])
    return rows["hook_ei"] / (np.abs(rows["motor_torque"]) * rows["hook_length"])


# ---- end angles (hook.end_angles, Eq 3)
def _prep_end_angles(rows, options):
    del options
    return {
        "k_h": _k_h_of(rows),
        "m": np.asarray(rows["m"]),
        "gamma": np.asarray(rows["gamma"]),
        "sign": -np.sign(rows["motor_torque"]),  # sgn(M_M), M_M = -torque (params.Motor)
    }


def _compute_end_angles(inp, options):
    from .. import hook

    theta, phi = hook.end_angles(
        inp["k_h"],
        inp["m"],
        gamma=inp["gamma"],
        motor_sign=inp["sign"],
        n_steps=int(options["n_steps"]),
        solver=options["solver"],
    )
    out = {"theta": theta, "phi": phi}
    return out, _nonfinite(out)


# ---- critical stiffness k_H* (stability.critical_kh_batch)
def _body(length, width):
    return CellBody(length=length, width=width)


def _flagellum(pitch, helix_radius, length, filament_radius):
    return Flagellum(
        pitch=pitch, helix_radius=helix_radius, length=length, filament_radius=filament_radius
    )


_BODY_COLUMNS = ("body_length", "body_width")
_FLAGELLUM_COLUMNS = ("pitch", "helix_radius", "flagellum_length", "filament_radius")


def _unique_rows(rows, names):
    """(unique (u, k) array of the named columns, inverse (r,) index)."""
    a = np.stack([np.asarray(rows[n]) for n in names], axis=1)
    return np.unique(a, axis=0, return_inverse=True)


def _resolution(options, *names, **renamed):
    """The options set (not None) as keywords: `names` as they are, `renamed` option name ->
    keyword name."""
    pairs = [(n, n) for n in names] + list(renamed.items())
    return {kw: options[n] for n, kw in pairs if options.get(n) is not None}


@jax.jit
def _spheroid_matrices(fluid, length, width):
    """(r, 6, 6) closed-form body resistances (one compiled program for every sweep)."""
    from .. import stokes

    return jax.vmap(lambda a, b: stokes.spheroid_resistance(_body(a, b), fluid, gap=0.0))(
        length, width
    )


@functools.partial(jax.jit, static_argnames="n")
def _rft_matrices(fluid, pitch, helix_radius, length, filament_radius, *, n):
    """(r, 6, 6) resistive-force flagellum resistances, as
    `swim.Swimmer.from_params(flagellum_method="rft")`."""
    from .. import rft

    return jax.vmap(
        lambda *a: rft.centreline_resistance(_flagellum(*a), fluid, n=n, spin_drag=True)
    )(pitch, helix_radius, length, filament_radius)


def _body_matrices(rows, options, fluid):
    from .. import stokes

    if options["body_model"] == "spheroid":
        return np.asarray(_spheroid_matrices(fluid, *[jnp.asarray(rows[c]) for c in _BODY_COLUMNS]))
    uniq, inv = _unique_rows(rows, _BODY_COLUMNS)
    kw = _resolution(options, n_body="n", body_eps_ratio="eps_ratio")
    mats = [np.asarray(stokes.body_resistance(_body(*u), fluid, gap=0.0, **kw)) for u in uniq]
    return np.stack(mats)[inv.ravel()]


def _flagellum_matrices(rows, options, fluid):
    from .. import stokes

    if options["flagellum_model"] == "rft":
        cols = [jnp.asarray(rows[c]) for c in _FLAGELLUM_COLUMNS]
        return np.asarray(_rft_matrices(fluid, *cols, n=int(options["n_rft"])))
    uniq, inv = _unique_rows(rows, _FLAGELLUM_COLUMNS)
    kw = _resolution(options, "n_rings", "n_per_ring", flagellum_eps_ratio="eps_ratio")
    mats = [np.asarray(stokes.flagellum_resistance(_flagellum(*u), fluid, **kw)) for u in uniq]
    return np.stack(mats)[inv.ravel()]


def _prep_kh_star(rows, options):
    fluid = Fluid()  # k_H* does not depend on the viscosity (the dynamics scale with it)
    return {
        "Rb": _body_matrices(rows, options, fluid),
        "Rf": _flagellum_matrices(rows, options, fluid),
    }


def _hook_model(name):
    from .. import swim

    return swim.ExactHook() if name == "exact" else swim.LinearHook(name)


def _compute_kh_star(inp, options):
    from .. import stability, swim

    template = swim.Swimmer(
        body_resistance=inp["Rb"][0],
        flagellum_resistance=inp["Rf"][0],
        tip=jnp.zeros(3),
        hook_model=_hook_model(options["hook_model"]),
    )
    k, code = stability.critical_kh_batch(
        template,
        inp["Rb"],
        flagellum_resistances=inp["Rf"],
        k_range=tuple(options["k_range"]),
        n_scan=int(options["n_scan"]),
        n_steps=int(options["n_steps"]),
        rtol=float(options["rtol"]),
        atol=float(options["atol"]),
        max_steps=int(options["max_steps"]),
        throw=False,
    )
    return {"k_h_star": k}, code


def _kh_star_reasons():
    from ..stability import CRITICAL_RESULTS

    return ("ok",) + tuple(CRITICAL_RESULTS[1:])


def _finish_kh_star(full, given, values):
    if not any(p in given for p in _STIFFNESS):
        return {}
    k = _k_h_of(full)
    ks = values["k_h_star"]
    return {"unstable": np.where(np.isfinite(ks), (k < ks).astype(float), np.nan)}


# ---- hook loads at a swimming speed (stokes.loads_at_speed / rft.loads_at_speed)
def _prep_loads(rows, options):
    if options["model"] == "rft":
        return {k: np.asarray(rows[k]) for k in _GEOMETRY + ("speed", "viscosity")}
    from .. import stokes

    kw = _resolution(
        options, "n_body", "n_rings", "n_per_ring", "body_eps_ratio", "flagellum_eps_ratio"
    )
    n_ph = int(options["phases"])
    phases = tuple(2 * np.pi * np.arange(n_ph) / n_ph)
    out = {"F_x": [], "M_x": [], "rotation_rate": []}
    for i in range(len(rows["speed"])):
        r = {k: float(v[i]) for k, v in rows.items()}
        res = stokes.loads_at_speed(
            _body(*[r[c] for c in _BODY_COLUMNS]),
            _flagellum(*[r[c] for c in _FLAGELLUM_COLUMNS]),
            Fluid(viscosity=r["viscosity"]),
            r["speed"],
            phases=phases,
            **kw,
        )
        out["F_x"].append(float(res.F_x))
        out["M_x"].append(float(res.M_x))
        out["rotation_rate"].append(float(res.omega))
    return {k: np.asarray(v) for k, v in out.items()}


def _compute_loads(inp, options):
    if options["model"] == "rft":
        from .. import rft

        def one(p):
            r = rft.loads_at_speed(
                _body(*[p[c] for c in _BODY_COLUMNS]),
                _flagellum(*[p[c] for c in _FLAGELLUM_COLUMNS]),
                Fluid(viscosity=p["viscosity"]),
                p["speed"],
                options["coefficients"],
            )
            return {"F_x": r.F_x, "M_x": r.M_x, "rotation_rate": r.omega}

        out = jax.vmap(one)(inp)
    else:
        out = dict(inp)  # the Stokeslet solves ran in `prepare`
    return out, _nonfinite(out)


register(
    Quantity(
        name="end_angles",
        description="polar angles (theta, phi) of the hook end tangent d3(L_H) under the motor "
        "torque and a bending torque m |M_M| (hook.end_angles, paper Eq 3, Fig 2)",
        parameters=("k_h", "hook_ei", "hook_length", "motor_torque", "m", "gamma"),
        required=("m",),
        outputs=("theta", "phi"),
        options={"n_steps": 512, "solver": "rk4"},
        prepare=_prep_end_angles,
        compute=_compute_end_angles,
        reasons=("ok", "non-finite end angles (raise n_steps)"),
        main="theta",
        needs_stiffness=True,
        choices={"solver": ("rk4", "diffrax_rk4", "tsit5")},
    )
)
register(
    Quantity(
        name="kh_star",
        description="critical hook stiffness k_H* of the rigid-flagellum swimmer "
        "(stability.critical_kh_batch, paper §III.A); with k_h (or hook_ei, hook_length, "
        "motor_torque) given, also `unstable` = k_h < k_H*",
        parameters=_GEOMETRY + _STIFFNESS,
        outputs=("k_h_star",),
        options={
            "body_model": "stokeslet",
            "flagellum_model": "stokeslet",
            "hook_model": "ours",
            "k_range": [0.25, 2.0],
            "n_scan": 10,
            "n_steps": 32,
            "rtol": 1e-10,
            "atol": 1e-10,
            "max_steps": 30,
            "n_body": None,
            "n_rings": None,
            "n_per_ring": None,
            "body_eps_ratio": None,
            "flagellum_eps_ratio": None,
            "n_rft": 400,
        },
        prepare=_prep_kh_star,
        compute=_compute_kh_star,
        reasons=_kh_star_reasons,
        main="k_h_star",
        finish=_finish_kh_star,
        choices={
            "body_model": ("stokeslet", "spheroid"),
            "flagellum_model": ("stokeslet", "rft"),
            "hook_model": ("ours", "paper", "tangent", "exact"),
        },
    )
)
register(
    Quantity(
        name="hook_loads",
        description="axial hook force F_x and torque M_x of a forward run at the swimming speed "
        "(model 'stokes': regularized-Stokeslet free swimmer, stokes.loads_at_speed, "
        "rotation_rate of the flagellum relative to the body; 'rft': the 1D model of Son et "
        "al., rft.loads_at_speed, rotation_rate in the lab frame; paper §I.A)",
        parameters=_GEOMETRY + ("speed", "viscosity"),
        required=("speed",),
        outputs=("F_x", "M_x", "rotation_rate"),
        options={
            "model": "stokes",
            "coefficients": "gray-hancock",
            "phases": 1,
            "n_body": None,
            "n_rings": None,
            "n_per_ring": None,
            "body_eps_ratio": None,
            "flagellum_eps_ratio": None,
        },
        prepare=_prep_loads,
        compute=_compute_loads,
        reasons=("ok", "non-finite loads"),
        main="F_x",
        choices={"model": ("stokes", "rft"), "coefficients": ("gray-hancock", "lighthill")},
    )
)


def _get(quantity) -> Quantity:
    if isinstance(quantity, Quantity):
        return quantity
    if quantity not in QUANTITIES:
        raise ValueError(
            f"quantity = {quantity!r} is invalid: it must be one of {sorted(QUANTITIES)}"
        )
    return QUANTITIES[quantity]


def _options(q: Quantity, options) -> dict:
    options = dict(options or {})
    unknown = sorted(set(options) - set(q.options))
    if unknown:
        raise ValueError(
            f"options {unknown} are not options of quantity {q.name!r}; valid: {sorted(q.options)}"
        )
    out = {**q.options, **options}
    for key, choices in q.choices.items():
        if out[key] not in choices:
            raise ValueError(f"options[{key!r}] = {out[key]!r} is invalid: one of {choices}")
    out = {k: (list(v) if isinstance(v, tuple) else v) for k, v in out.items()}
    json.dumps(out)  # options must be JSON values (they key the chunk files)
    return out


def _describe(cols, i) -> str:
    return ", ".join(f"{k} = {float(v[i]):.6g}" for k, v in cols.items())


def _complete(q: Quantity, points: Points) -> tuple[dict[str, np.ndarray], set]:
    """All of the quantity's parameters per point (given, else Table I), validated.

    **Raises:** `ValueError` naming the first invalid point and the violated range.
    """
    given = set(points.columns)
    extra = sorted(given - set(q.parameters))
    if extra:
        raise ValueError(
            f"points give {extra}, not parameters of quantity {q.name!r}; it takes "
            f"{list(q.parameters)}"
        )
    missing = [p for p in q.required if p not in given]
    if missing:
        raise ValueError(f"quantity {q.name!r} needs the parameters {missing} in the points")
    if "k_h" in given and given & {"hook_ei", "hook_length"}:
        raise ValueError(
            "points give both k_h and hook_ei/hook_length; give either k_h or the hook's EI "
            "and length (k_h = EI / (|M_M| L_H))"
        )
    n = points.n
    defaults = _defaults()
    stiff = q.needs_stiffness or bool(given & set(_STIFFNESS))
    cols = {}
    for p in q.parameters:
        if p in given:
            cols[p] = np.asarray(points.columns[p], float)
        elif p in _STIFFNESS and (
            not stiff or p == "k_h" or ("k_h" in given and p != "motor_torque")
        ):
            continue  # k_h is derived below; EI and L_H are not needed when k_h is given
        elif p in defaults:
            cols[p] = np.full(n, defaults[p])
    for p, v in cols.items():
        spec = PARAMETERS[p]
        lo_ok = v >= spec.low if spec.low_inclusive else v > spec.low
        hi_ok = v <= spec.high if spec.high_inclusive else v < spec.high
        bad = ~(np.isfinite(v) & lo_ok & hi_ok)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            lb = "[" if spec.low_inclusive else "("
            hb = "]" if spec.high_inclusive else ")"
            u = f" {spec.unit.si}" if spec.unit.si else ""
            raise ValueError(
                f"point {i} ({_describe(cols, i)}) is invalid: {p} = {float(v[i])!r}{u} must "
                f"be finite and in {lb}{spec.low}, {spec.high}{hb}{u} ({spec.doc})"
            )
    pairs = (("body_width", "body_length"), ("filament_radius", "helix_radius"))
    for small, large in pairs:
        if small in cols and large in cols:
            bad = cols[small] > cols[large] if small == "body_width" else cols[small] >= cols[large]
            if bad.any():
                i = int(np.flatnonzero(bad)[0])
                rel = "exceeds" if small == "body_width" else "is not below"
                raise ValueError(
                    f"point {i} ({_describe(cols, i)}) is invalid: {small} = "
                    f"{float(cols[small][i])!r} m {rel} {large} = {float(cols[large][i])!r} m"
                )
    if stiff and "k_h" not in cols:
        k = _k_h_of(cols)
        bad = ~((k > 0) & (k <= PARAMETERS["k_h"].high))
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise ValueError(
                f"point {i} ({_describe(cols, i)}) is invalid: k_h = EI/(|M_M| L_H) = "
                f"{float(k[i])!r} must be in (0, {PARAMETERS['k_h'].high}]"
            )
        cols["k_h"] = k
    return {p: cols[p] for p in q.parameters if p in cols}, given
