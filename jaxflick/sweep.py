"""Parameter sweeps sharded over devices and hosts, resumable, written as CSV + JSON.

A sweep evaluates one registered *quantity* at every point of a grid (`grid`: the outer
product of 1-D axes) or a table (`table`: one row per point, e.g. one row per imaged cell)
of parameters in SI units (`PARAMETERS`: body length and width, flagellum geometry, k_H or
the hook's EI and length, motor torque, swimming speed, ...). Quantities (`QUANTITIES`):

- `"kh_star"`: critical hook stiffness k_H* of the rigid-flagellum swimmer
  (`stability.critical_kh_batch`, paper §III.A) for each body and flagellum geometry;
- `"hook_loads"`: axial hook force F_x and torque M_x of a forward run at a swimming speed
  (`stokes.loads_at_speed` or the 1D model `rft.loads_at_speed`, paper §I.A);
- `"end_angles"`: polar angles of the hook end tangent (`hook.end_angles`, Eq 3, Fig 2).

A new quantity (e.g. the onset of the coupled model of `jaxflick.flick`) is added with
`register(Quantity(...))`: a host-side `prepare` (per-point inputs, e.g. resistance matrices,
computed only for the points of this process) and a traceable `compute` over a batch of
points returning its outputs and a result code per point.

**How it runs.** The points are cut into chunks of `chunk_size` (bounding memory). Each chunk
is padded to a fixed size, a multiple of the device count, and laid out along a 1-D
`jax.sharding.Mesh` of `jax.devices()` (all hosts' devices after `initialize_distributed`)
with `NamedSharding(mesh, P("points"))`; the vmapped `compute` is `jax.jit`-compiled with
that sharding for inputs and outputs, so XLA's SPMD partitioner gives each device its slice
of the point axis (the vmapped loops' stopping tests are reduced across devices: every
device iterates until the slowest point of the chunk is done, finished points frozen), and
the results are gathered (`multihost_utils.process_allgather` across hosts). `jax.shard_map`
is not used: equinox's closure conversion inside the optimistix/lineax solves of `kh_star`
rejects the manual-axis types shard_map gives its arguments. `prepare` runs on the host,
per process and only for the rows of its own devices: closed-form and resistive-force
matrices in one vmapped call, regularized-Stokeslet solves in a host loop over distinct
geometries (each cached on disk by `jaxflick.stokes`). Per-point results do not depend on
how points are split over devices (tested to 1e-12 for 1, 2 and 4 devices).

**Resuming.** With `out_dir`, every finished chunk is written at once to
`out_dir/chunks/` (an `.npz` keyed by the quantity, its options, the chunk's points and a
hash of the jaxflick sources, `_cache.code_hash`); a rerun with the same settings loads the
finished chunks and computes only the missing ones. Then `results.csv` (one row per point:
index, parameters, outputs, `status`, `reason`) and `settings.json` are written.

**Bad input** raises `ValueError` before any computation, naming the first invalid point.
A point whose computation fails (no crossing of the unit circle, no convergence, a
non-finite result) gets NaN outputs, `status = failed` and the reason; the others are kept.
"""

from __future__ import annotations

import csv
import dataclasses
import functools
import io
import json
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from . import __version__
from ._cache import code_hash, key_hash, read_entry, write_entry
from .params import EI_UNWOUND, MOTOR_TORQUE_TYPICAL, CellBody, Flagellum, Fluid, Hook

__all__ = [
    "OUTPUTS",
    "PARAMETERS",
    "QUANTITIES",
    "Points",
    "Quantity",
    "SweepResult",
    "grid",
    "initialize_distributed",
    "read_table",
    "register",
    "sweep",
    "table",
]

_FORMAT = 1  # chunk-file layout version


# ------------------------------------------------------------------------------ parameters
class Unit(NamedTuple):
    """Column units: `si` and `lab` suffixes ("" for dimensionless) and `factor` (lab -> SI)."""

    si: str
    lab: str
    factor: float


class Parameter(NamedTuple):
    """A sweep parameter: `unit`, valid SI range from `low` to `high` (ends included as
    `low_inclusive`, `high_inclusive` say), `doc`."""

    unit: Unit
    low: float
    high: float
    doc: str
    low_inclusive: bool = False
    high_inclusive: bool = True


_UM = Unit("m", "um", 1e-6)
_NONE = Unit("", "", 1.0)

PARAMETERS: dict[str, Parameter] = {
    "body_length": Parameter(_UM, 0.0, 1e-3, "cell body length 2a"),
    "body_width": Parameter(_UM, 0.0, 1e-3, "cell body width 2b (<= body_length)"),
    "pitch": Parameter(_UM, 0.0, 1e-3, "helical pitch of the flagellum"),
    "helix_radius": Parameter(_UM, 0.0, 1e-3, "helix radius of the flagellum"),
    "flagellum_length": Parameter(_UM, 0.0, 1e-3, "flagellum contour length"),
    "filament_radius": Parameter(_UM, 0.0, 1e-3, "filament radius (< helix_radius)"),
    "hook_length": Parameter(_UM, 0.0, 1e-3, "hook length L_H"),
    "hook_ei": Parameter(Unit("N_m2", "pN_nm2", 1e-30), 0.0, 1e-15, "hook bending stiffness EI"),
    "k_h": Parameter(_NONE, 0.0, 100.0, "k_H = EI / (|M_M| L_H)"),
    "motor_torque": Parameter(
        Unit("N_m", "pN_nm", 1e-21),
        -1e-12,
        0.0,
        "motor torque M_M (< 0, the paper's CCW)",
        high_inclusive=False,
    ),
    "speed": Parameter(Unit("m_per_s", "um_per_s", 1e-6), 0.0, 1.0, "swimming speed"),
    "m": Parameter(_NONE, 0.0, 10.0, "bending torque M_app / |M_M|", low_inclusive=True),
    "gamma": Parameter(_NONE, 0.0, 1e3, "twist-to-bend ratio GJ / EI of the hook"),
    "viscosity": Parameter(Unit("Pa_s", "Pa_s", 1.0), 0.0, 1e3, "fluid viscosity"),
}

# Output columns: name -> unit (lab factor: lab value = SI / factor).
OUTPUTS: dict[str, Unit] = {
    "k_h_star": _NONE,
    "unstable": _NONE,
    "F_x": Unit("N", "pN", 1e-12),
    "M_x": Unit("N_m", "pN_nm", 1e-21),
    "rotation_rate": Unit("rad_per_s", "Hz", 2 * math.pi),
    "theta": Unit("rad", "deg", math.pi / 180),
    "phi": Unit("rad", "deg", math.pi / 180),
}


def _defaults() -> dict[str, float]:
    """Table I values (`jaxflick.params`) for every parameter that has one."""
    b, f, h, w = CellBody(), Flagellum(), Hook(), Fluid()
    return {
        "body_length": float(b.length),
        "body_width": float(b.width),
        "pitch": float(f.pitch),
        "helix_radius": float(f.helix_radius),
        "flagellum_length": float(f.length),
        "filament_radius": float(f.filament_radius),
        "hook_length": float(h.length),
        "hook_ei": EI_UNWOUND,
        "motor_torque": -MOTOR_TORQUE_TYPICAL,
        "gamma": 1.0,
        "viscosity": float(w.viscosity),
    }


_GEOMETRY = (
    "body_length",
    "body_width",
    "pitch",
    "helix_radius",
    "flagellum_length",
    "filament_radius",
)
_STIFFNESS = ("k_h", "hook_ei", "hook_length", "motor_torque")


# ------------------------------------------------------------------------------ points
class Points(NamedTuple):
    """Sweep points: `columns` name -> (n,) SI values; `axes` ((name, values), ...) for a
    grid (row-major: the last axis varies fastest), None for a table."""

    columns: dict[str, np.ndarray]
    axes: tuple[tuple[str, np.ndarray], ...] | None = None

    @property
    def n(self) -> int:
        """Number of points."""
        return len(next(iter(self.columns.values())))

    @property
    def shape(self) -> tuple[int, ...] | None:
        """Grid shape, None for a table."""
        return None if self.axes is None else tuple(len(v) for _, v in self.axes)


def _column(name, values) -> np.ndarray:
    try:
        a = np.asarray(values, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name} = {values!r} is invalid: it must be numbers ({err})") from None
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} has shape {a.shape}; expected a non-empty 1-D array")
    return a


def grid(**axes) -> Points:
    """The outer product of 1-D axes, name=values (SI); row-major (the last varies fastest).

    **Example:** `grid(body_length=np.linspace(2.4e-6, 4e-6, 5), body_width=[1e-6, 1.2e-6])`.
    """
    if not axes:
        raise ValueError("grid() needs at least one axis, e.g. grid(body_length=[...])")
    ax = tuple((name, _column(name, v)) for name, v in axes.items())
    mesh = np.meshgrid(*[v for _, v in ax], indexing="ij")
    return Points({name: m.ravel() for (name, _), m in zip(ax, mesh)}, ax)


def table(columns: Mapping[str, Sequence[float]]) -> Points:
    """A table of points: name -> (n,) SI values, all of the same length (one row per point)."""
    cols = {name: _column(name, v) for name, v in columns.items()}
    if not cols:
        raise ValueError("table() needs at least one column")
    lengths = {name: len(v) for name, v in cols.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"table columns have different lengths {lengths}; all must be equal")
    return Points(cols)


def _parse_column(raw: str, where: str) -> tuple[str, float]:
    name = raw.strip()
    low = name.lower()
    for p, spec in PARAMETERS.items():
        if low == p and spec.unit.si == "":
            return p, 1.0
        if low.startswith(p + "_"):
            suffix = name[len(p) + 1 :]
            for unit, factor in ((spec.unit.si, 1.0), (spec.unit.lab, spec.unit.factor)):
                if unit and suffix.lower() == unit.lower():
                    return p, factor
    accepted = [
        p if s.unit.si == "" else f"{p}_{s.unit.si} or {p}_{s.unit.lab}"
        for p, s in PARAMETERS.items()
    ]
    raise ValueError(f"{where}: unknown column {raw!r}; accepted columns: {accepted}")


def read_table(path) -> Points:
    """Points from a CSV file: a header of parameter names with unit suffixes (SI or lab,
    e.g. `body_length_m` or `body_length_um`; dimensionless: the bare name), one row per
    point; lines starting with `#` are comments; a column `index` or `id` is ignored."""
    path = Path(path)
    rows, header = [], None
    with path.open(newline="") as fh:
        reader = csv.reader(fh)
        for cells in reader:
            if not cells or all(not c.strip() for c in cells):
                continue
            if cells[0].lstrip().startswith("#"):
                continue
            if header is None:
                header = []
                for j, c in enumerate(cells):
                    where = f"{path}, header column {j + 1}"
                    header.append(
                        None if c.strip().lower() in ("index", "id") else _parse_column(c, where)
                    )
                continue
            if len(cells) != len(header):
                raise ValueError(
                    f"{path}, line {reader.line_num}: {len(cells)} fields, header has {len(header)}"
                )
            rows.append((reader.line_num, cells))
    if header is None or not rows:
        raise ValueError(f"{path}: needs a header row and at least one data row")
    cols = {}
    for j, h in enumerate(header):
        if h is None:
            continue
        name, factor = h
        vals = []
        for line, cells in rows:
            try:
                vals.append(float(cells[j]) * factor)
            except ValueError:
                raise ValueError(
                    f"{path}, line {line}, column {name!r}: {cells[j]!r} is not a number"
                ) from None
        cols[name] = vals
    return table(cols)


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
        "sign": np.sign(rows["motor_torque"]),
    }


def _compute_end_angles(inp, options):
    from . import hook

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


def _resolution(options, *names):
    return {n: options[n] for n in names if options.get(n) is not None}


def _body_matrices(rows, options, fluid):
    from . import stokes

    if options["body_model"] == "spheroid":
        f = jax.vmap(lambda *a: stokes.spheroid_resistance(_body(*a), fluid, gap=0.0))
        return np.asarray(jax.jit(f)(*[jnp.asarray(rows[c]) for c in _BODY_COLUMNS]))
    uniq, inv = _unique_rows(rows, _BODY_COLUMNS)
    kw = _resolution(options, "n_body", "eps_ratio")
    if "n_body" in kw:
        kw["n"] = kw.pop("n_body")
    mats = [np.asarray(stokes.body_resistance(_body(*u), fluid, gap=0.0, **kw)) for u in uniq]
    return np.stack(mats)[inv.ravel()]


def _flagellum_matrices(rows, options, fluid):
    from . import stokes, swim

    if options["flagellum_model"] == "rft":
        n = int(options["n_rft"])
        f = jax.vmap(lambda *a: swim.rft_flagellum_resistance(_flagellum(*a), fluid, n=n))
        return np.asarray(jax.jit(f)(*[jnp.asarray(rows[c]) for c in _FLAGELLUM_COLUMNS]))
    uniq, inv = _unique_rows(rows, _FLAGELLUM_COLUMNS)
    kw = _resolution(options, "n_rings", "n_per_ring", "eps_ratio")
    mats = [np.asarray(stokes.flagellum_resistance(_flagellum(*u), fluid, **kw)) for u in uniq]
    return np.stack(mats)[inv.ravel()]


def _prep_kh_star(rows, options):
    fluid = Fluid()  # k_H* does not depend on the viscosity (the dynamics scale with it)
    return {
        "Rb": _body_matrices(rows, options, fluid),
        "Rf": _flagellum_matrices(rows, options, fluid),
    }


def _hook_model(name):
    from . import swim

    return swim.ExactHook() if name == "exact" else swim.LinearHook(name)


def _compute_kh_star(inp, options):
    from . import stability, swim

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
    from .stability import CRITICAL_RESULTS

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
    from . import stokes

    kw = _resolution(options, "n_body", "n_rings", "n_per_ring", "eps_ratio")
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
        from . import rft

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
            "eps_ratio": None,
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
            "eps_ratio": None,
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


# ------------------------------------------------------------------------------ engine
def initialize_distributed(
    coordinator_address: str | None = None,
    num_processes: int | None = None,
    process_id: int | None = None,
) -> None:
    """Join a multi-host run (`jax.distributed.initialize`): call once per process, before
    any JAX computation and before importing other jaxflick modules (some create arrays at
    import, which starts JAX's backend), then `sweep` uses every host's devices.

    Missing arguments come from the environment: `JAX_COORDINATOR_ADDRESS` (host:port of
    process 0), `JAX_NUM_PROCESSES`, `JAX_PROCESS_ID`; else JAX's cluster detection (under
    SLURM: `SLURM_JOB_ID`, `SLURM_STEP_NODELIST`, `SLURM_NTASKS`, `SLURM_PROCID`,
    `SLURM_LOCALID`, `SLURM_STEP_NUM_NODES`; the coordinator is the first node of the step).
    On CPU hosts the cross-process gather uses gloo collectives (set here).
    """
    env = os.environ
    if num_processes is None and env.get("JAX_NUM_PROCESSES"):
        num_processes = int(env["JAX_NUM_PROCESSES"])
    if process_id is None and env.get("JAX_PROCESS_ID"):
        process_id = int(env["JAX_PROCESS_ID"])
    if env.get("JAX_PLATFORMS", "cpu").split(",")[0] in ("", "cpu"):
        jax.config.update("jax_cpu_collectives_implementation", "gloo")
    jax.distributed.initialize(
        coordinator_address=coordinator_address,
        num_processes=num_processes,
        process_id=process_id,
    )


@functools.lru_cache(maxsize=16)
def _program(q: Quantity, options_json: str, mesh: Mesh):
    """One compiled program per quantity, options and mesh: the batch compute, jit-compiled
    with its inputs and outputs sharded along the point axis of `mesh`."""
    options = json.loads(options_json)

    def local(inputs):
        return q.compute(inputs, options)

    sharding = NamedSharding(mesh, P("points"))
    return jax.jit(local, in_shardings=sharding, out_shardings=sharding)


def _slice0(index, lo, n):
    s = index[0] if isinstance(index, tuple) else index
    start, stop, _ = s.indices(n)
    return slice(start - lo, stop - lo)


def _run_chunk(q, options, cols, rows, mesh, chunk_size):
    """Outputs and result codes of the points `rows` (indices), on every device of `mesh`.

    Every chunk is padded (with copies of its last point) to the same size, a multiple of
    the device count, so that one compilation serves all chunks."""
    n_dev = mesh.devices.size
    m = len(rows)
    n_pad = -(-chunk_size // n_dev) * n_dev
    idx = np.concatenate([rows, np.full(n_pad - m, rows[-1])])  # pad with the last point
    sharding = NamedSharding(mesh, P("points"))
    local = sharding.addressable_devices_indices_map((n_pad,))
    spans = sorted(_slice0(ix, 0, n_pad) for ix in local.values())
    lo, hi = spans[0].start, spans[-1].stop
    if sum(s.stop - s.start for s in spans) != hi - lo:
        raise RuntimeError("this process's devices do not hold a contiguous block of points")
    inputs = q.prepare({k: v[idx[lo:hi]] for k, v in cols.items()}, options)
    garr = {
        k: jax.make_array_from_callback(
            (n_pad,) + np.shape(a)[1:],
            sharding,
            lambda ix, a=np.asarray(a): a[_slice0(ix, lo, n_pad)],
        )
        for k, a in inputs.items()
    }
    out, code = _program(q, json.dumps(options, sort_keys=True), mesh)(garr)
    if jax.process_count() > 1:
        from jax.experimental import multihost_utils

        out, code = multihost_utils.process_allgather((out, code), tiled=True)
    arrays = {k: np.asarray(v, float)[:m] for k, v in out.items()}
    code = np.asarray(code, int)[:m]
    for k in arrays:
        arrays[k] = np.where(code == 0, arrays[k], np.nan)
    arrays["result"] = code
    return arrays


class SweepResult(NamedTuple):
    """What a sweep returns.

    **Fields:**
    - `quantity`: its name; `points`: the `Points` swept; `parameters`: name -> (n,) SI
      values of every parameter used (given or Table I default).
    - `values`: output name -> (n,) SI values (NaN where the point failed).
    - `result`: (n,) int codes (0: ok) indexing `reasons`.
    - `computed_chunks`, `loaded_chunks`: chunk indices computed now / read from disk.
    - `settings`: the JSON-able settings (also `settings.json`); `files`: name -> path.
    """

    quantity: str
    points: Points
    parameters: dict[str, np.ndarray]
    values: dict[str, np.ndarray]
    result: np.ndarray
    reasons: tuple[str, ...]
    computed_chunks: tuple[int, ...]
    loaded_chunks: tuple[int, ...]
    settings: dict
    files: dict[str, Path]

    @property
    def ok(self) -> np.ndarray:
        """(n,) True where the point succeeded."""
        return self.result == 0

    @property
    def reason(self) -> list[str]:
        """Per-point reason text ("ok" for a success)."""
        return [self.reasons[c] for c in self.result]

    def figure_data(self, name: str | None = None, *, units: str = "si") -> dict:
        """Data for `jaxflick.plots.fig_sweep` (1-D and 2-D grids only): output `name`
        (default the quantity's main output) in `units` ("si" or "lab")."""
        if self.points.shape is None or len(self.points.shape) > 2:
            raise ValueError(
                "figure_data needs a 1-D or 2-D grid sweep; this sweep has "
                f"{'a table' if self.points.shape is None else self.points.shape}"
            )
        name = name or _get(self.quantity).main
        if name not in self.values:
            raise ValueError(f"name = {name!r} is invalid: one of {sorted(self.values)}")
        shape = self.points.shape

        def label(n, unit):
            u = unit.si if units == "si" else unit.lab
            return f"{n} ({u.replace('_per_', '/').replace('_', ' ')})" if u else n

        f = 1.0 if units == "si" else None
        axes = [
            (label(n, PARAMETERS[n].unit), v / (f or PARAMETERS[n].unit.factor))
            for n, v in self.points.axes
        ]
        out_unit = OUTPUTS[name]
        return {
            "axes": axes,
            "values": (self.values[name] / (f or out_unit.factor)).reshape(shape),
            "failed": (~self.ok).reshape(shape),
            "label": label(name, out_unit),
            "title": f"{self.quantity}: {self.points.n} points",
        }


def _csv_text(res: SweepResult, units: str) -> str:
    def head(name, unit):
        u = unit.si if units == "si" else unit.lab
        return f"{name}_{u}" if u else name

    def scale(unit):
        return 1.0 if units == "si" else unit.factor

    def num(x):  # SI: exact round trip; lab: 15 digits (drops the unit conversion's last bit)
        return repr(float(x)) if units == "si" else repr(float(f"{x:.15g}"))

    pcols = list(res.parameters)
    ocols = list(res.values)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(
        ["index"]
        + [head(p, PARAMETERS[p].unit) for p in pcols]
        + [head(o, OUTPUTS[o]) for o in ocols]
        + ["status", "reason"]
    )
    for i in range(res.points.n):
        row = [str(i)]
        row += [num(res.parameters[p][i] / scale(PARAMETERS[p].unit)) for p in pcols]
        row += [num(res.values[o][i] / scale(OUTPUTS[o])) for o in ocols]
        c = int(res.result[i])
        row += ["ok", ""] if c == 0 else ["failed", res.reasons[c]]
        w.writerow(row)
    return buf.getvalue()


def sweep(
    quantity: str | Quantity,
    points: Points | Mapping,
    *,
    options: Mapping | None = None,
    out_dir=None,
    chunk_size: int = 64,
    devices: Sequence | None = None,
    progress: bool = True,
    on_chunk: Callable[[int, dict], None] | None = None,
    csv_units: str = "si",
) -> SweepResult:
    """Evaluate `quantity` at every point, sharded over devices, resumable (module doc).

    **Arguments:**
    - `quantity`: a name in `QUANTITIES` ("kh_star", "hook_loads", "end_angles") or a
      `Quantity`.
    - `points`: `grid(...)`, `table(...)`, `read_table(path)`, or a dict (as `table`); SI.
    - `options`: the quantity's options (see `QUANTITIES[name].options`), e.g.
      `{"body_model": "spheroid", "flagellum_model": "rft"}` for closed-form k_H*.
    - `out_dir`: folder for `chunks/`, `results.csv`, `settings.json` (None: nothing
      written, nothing resumed).
    - `chunk_size`: points per chunk (>= 1): memory is bounded by one chunk's work.
    - `devices`: devices to shard over (default `jax.devices()`, all hosts').
    - `progress`: a tqdm bar (points done, rate, ETA) on process 0.
    - `on_chunk(index, arrays)`: called after each newly computed (and written) chunk.
    - `csv_units`: "si" (column suffixes `_m`, `_N_m`, ...) or "lab" (`_um`, `_pN_nm`, ...).

    **Returns:** `SweepResult`.

    **Raises:** `ValueError` for an unknown quantity, option or parameter, or an invalid
    point (named by its index and values), before anything is computed.
    """
    q = _get(quantity)
    opts = _options(q, options)
    if not isinstance(points, Points):
        points = table(points)
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, int) or chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size!r} is invalid: it must be an integer >= 1")
    if csv_units not in ("si", "lab"):
        raise ValueError(f"csv_units = {csv_units!r} is invalid: it must be 'si' or 'lab'")
    cols, given = _complete(q, points)
    devs = list(jax.devices() if devices is None else devices)
    mesh = Mesh(np.asarray(devs, dtype=object), ("points",))
    n = points.n
    chunks = [np.arange(s, min(s + chunk_size, n)) for s in range(0, n, chunk_size)]
    src = code_hash()
    keys = [
        {
            "format": _FORMAT,
            "quantity": q.name,
            "options": opts,
            "source": src,
            "points": {k: v[r] for k, v in sorted(cols.items())},
        }
        for r in chunks
    ]
    out_dir = None if out_dir is None else Path(out_dir)
    paths = [
        None if out_dir is None else out_dir / "chunks" / f"{q.name}-{i:05d}-{key_hash(k)}.npz"
        for i, k in enumerate(keys)
    ]
    done = [None if p is None else read_entry(p, k) for p, k in zip(paths, keys)]
    if jax.process_count() > 1:  # every process computes the same chunks: process 0 decides
        from jax.experimental import multihost_utils

        mask = np.array([d is not None for d in done])
        mask = np.asarray(multihost_utils.broadcast_one_to_all(mask))
        done = [d if m else None for d, m in zip(done, mask)]
    loaded = tuple(i for i, d in enumerate(done) if d is not None)
    lead = jax.process_index() == 0
    from tqdm.auto import tqdm

    t0 = time.perf_counter()
    bar = tqdm(
        total=n,
        initial=sum(len(chunks[i]) for i in loaded),
        unit="point",
        desc=f"sweep {q.name}",
        disable=not (progress and lead),
    )
    computed = []
    try:
        for i, rows in enumerate(chunks):
            if done[i] is not None:
                continue
            arrays = _run_chunk(q, opts, cols, rows, mesh, chunk_size)
            if paths[i] is not None and lead:
                write_entry(paths[i], keys[i], arrays)
            done[i] = arrays
            computed.append(i)
            bar.update(len(rows))
            if on_chunk is not None:
                on_chunk(i, arrays)
    finally:
        bar.close()
    names = list(q.outputs)
    values = {o: np.concatenate([d[o] for d in done]) for o in names}
    result = np.concatenate([d["result"] for d in done]).astype(int)
    if q.finish is not None:
        values.update(q.finish(cols, given, values))
    settings = {
        "quantity": q.name,
        "description": q.description,
        "options": opts,
        "parameters_given": sorted(given),
        "parameters": {p: PARAMETERS[p].doc for p in cols},
        "grid": None if points.axes is None else {name: v.tolist() for name, v in points.axes},
        "n_points": n,
        "chunk_size": chunk_size,
        "n_chunks": len(chunks),
        "computed_chunks": computed,
        "loaded_chunks": list(loaded),
        "failed_points": int(np.sum(result != 0)),
        "devices": len(devs),
        "processes": jax.process_count(),
        "platform": devs[0].platform,
        "source_hash": src,
        "jaxflick_version": __version__,
        "csv_units": csv_units,
        "wall_time_s": time.perf_counter() - t0,
    }
    files = {}
    res = SweepResult(
        q.name,
        points,
        cols,
        values,
        result,
        q.reasons() if callable(q.reasons) else tuple(q.reasons),
        tuple(computed),
        loaded,
        settings,
        files,
    )
    if out_dir is not None and lead:
        out_dir.mkdir(parents=True, exist_ok=True)
        files["csv"] = out_dir / "results.csv"
        files["settings"] = out_dir / "settings.json"
        files["csv"].write_text(_csv_text(res, csv_units))
        files["settings"].write_text(json.dumps(settings, indent=2) + "\n")
    return res
