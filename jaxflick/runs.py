"""Observed forward runs: schema, validating CSV loader, synthetic stand-in, per-run physics.

A *run* is one forward run of one cell, before ("pre-flick") or after ("post-flick") a flick
(paper §I.A, §III.C; Son, Guasto & Stocker 2013, Nature Physics 9, 494, Table S1): its id,
phase, cell-body length 2a and width 2b, swimming speed, and optionally its flagellum length.

**CSV schema.** One header row, one data row per run. Lines starting with `#` are comments;
a comment of the form `# key: value` is metadata (`# synthetic: true` marks a stand-in table,
`# source: ...` says where it came from). Columns (case-insensitive, any order):

| column | meaning | units accepted (suffix) |
| --- | --- | --- |
| `run_id` | unique id (text) | |
| `phase` | `pre-flick` or `post-flick` | |
| `body_length_<unit>` | cell body length 2a | `m`, `mm`, `um`, `nm` |
| `body_width_<unit>` | cell body width 2b | `m`, `mm`, `um`, `nm` |
| `speed_<unit>` | swimming speed | `m_per_s`, `mm_per_s`, `um_per_s` |
| `flagellum_length_<unit>` (optional) | flagellum contour length | as for lengths |

So `body_length_um` and `body_length_m` are both accepted (SI or micrometres). Every row is
validated: a missing or unknown column, an unreadable unit, an unreadable, negative, zero or
non-finite value, a width larger than the length, a duplicate id or an unknown phase raises
`ValueError` naming the file, the row (data row number and file line) and the column.
Nothing is silently dropped or filled in; an optional column present in the header must be
filled on every row.

**Synthetic stand-in.** The per-run table of Son et al. is not available (REFERENCES.md,
"Experimental runs"). `synthetic_runs` draws a stand-in with a fixed seed; the shipped file
`jaxflick/data/synthetic_runs.csv` is its output (`jaxflick synth` regenerates it) and says
"synthetic" in its header. Every summary or figure fed by it must say so (`Runs.synthetic`).

**Per-run physics.** `hook_loads` (F_x, M_x of every run at its speed: regularized Stokeslets
via `jaxflick.stokes.loads_at_speed`, or the 1D model via `jaxflick.rft.loads_at_speed`;
paper §I.A, Fig 1), `critical_kh` (k_H* of every run's own body, one vmapped
`jaxflick.stability.critical_kh_batch` call; §III.C, Fig 5) and `classify` (dynamic and Euler
verdicts with the phase's stiffness). Expensive results are cached on disk
(`jaxflick._cache.cached_arrays`).
"""

from __future__ import annotations

import csv
import io
import math
from importlib import resources
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._cache import cached_arrays
from ._validate import check_shape
from .params import CellBody, Flagellum, Fluid

__all__ = [
    "PHASES",
    "Runs",
    "SYNTHETIC_SEED",
    "classify",
    "critical_kh",
    "hook_loads",
    "load_runs",
    "load_synthetic_runs",
    "synthetic_csv_path",
    "synthetic_csv_text",
    "synthetic_runs",
    "write_runs_csv",
]

PHASES = ("pre-flick", "post-flick")

# Units accepted in column-name suffixes, as factors to SI.
_LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "nm": 1e-9}
_SPEED_UNITS = {"m_per_s": 1.0, "mm_per_s": 1e-3, "um_per_s": 1e-6}
# quantity -> (unit table, required, upper bound in SI)
_QUANTITIES = {
    "body_length": (_LENGTH_UNITS, True, 1e-3),
    "body_width": (_LENGTH_UNITS, True, 1e-3),
    "speed": (_SPEED_UNITS, True, 1.0),
    "flagellum_length": (_LENGTH_UNITS, False, 1e-3),
}


class Runs(eqx.Module):
    """A table of forward runs as arrays in SI units, ready for `vmap`.

    **Fields** (n = number of runs):
    - `run_id`: tuple of n unique strings (static).
    - `pre_flick`: bool array (n,), True for pre-flick (flick-triggering) runs.
    - `body_length`, `body_width`: arrays (n,), cell body 2a and 2b in m.
    - `speed`: array (n,), swimming speed in m/s.
    - `flagellum_length`: array (n,) in m, or None when the table has no such column (the
      Table I flagellum is then used for every run).
    - `synthetic`: True for the synthetic stand-in (static); `source`: provenance text (static).
    """

    run_id: tuple[str, ...] = eqx.field(static=True)
    pre_flick: jnp.ndarray = eqx.field(converter=lambda x: jnp.asarray(x, dtype=bool))
    body_length: jnp.ndarray = eqx.field(converter=jnp.asarray)
    body_width: jnp.ndarray = eqx.field(converter=jnp.asarray)
    speed: jnp.ndarray = eqx.field(converter=jnp.asarray)
    flagellum_length: jnp.ndarray | None = None
    synthetic: bool = eqx.field(static=True, default=False)
    source: str = eqx.field(static=True, default="")

    def __check_init__(self):
        n = len(self.run_id)
        for name in ("pre_flick", "body_length", "body_width", "speed"):
            check_shape(f"Runs.{name}", getattr(self, name), (n,))
        if self.flagellum_length is not None:
            check_shape("Runs.flagellum_length", self.flagellum_length, (n,))
        if len(set(self.run_id)) != n:
            dup = sorted({r for r in self.run_id if self.run_id.count(r) > 1})
            raise ValueError(f"Runs.run_id has duplicate ids {dup}; ids must be unique")

    @property
    def n(self) -> int:
        """Number of runs."""
        return len(self.run_id)

    @property
    def phase(self) -> tuple[str, ...]:
        """Phase of every run, "pre-flick" or "post-flick"."""
        return tuple(PHASES[0] if p else PHASES[1] for p in np.asarray(self.pre_flick))

    def bodies(self) -> CellBody:
        """The cell bodies as one batched `CellBody` (fields of shape (n,)), for `vmap`."""
        return CellBody(length=self.body_length, width=self.body_width)

    def flagella(self, template: Flagellum | None = None) -> Flagellum:
        """One batched `Flagellum` (every field of shape (n,)), for `vmap`.

        **Arguments:** `template`: the flagellum geometry and stiffness (default Table I); its
        `length` is replaced by each run's `flagellum_length` when the table has one.

        **Returns:** a `Flagellum` whose array fields all have shape (n,).
        """
        template = Flagellum() if template is None else template
        fields = {
            name: jnp.broadcast_to(getattr(template, name), (self.n,))
            for name in (
                "pitch",
                "filament_radius",
                "helix_radius",
                "length",
                "EI",
                "GJ",
                "EA",
                "GA",
                "taper",
            )
        }
        if self.flagellum_length is not None:
            fields["length"] = self.flagellum_length
        return Flagellum(**fields)

    def take(self, index) -> Runs:
        """The runs at integer positions `index` (a sequence), in that order."""
        index = [int(i) for i in index]
        ix = np.asarray(index, dtype=int)
        return Runs(
            run_id=tuple(self.run_id[i] for i in index),
            pre_flick=np.asarray(self.pre_flick)[ix],
            body_length=self.body_length[ix],
            body_width=self.body_width[ix],
            speed=self.speed[ix],
            flagellum_length=None if self.flagellum_length is None else self.flagellum_length[ix],
            synthetic=self.synthetic,
            source=self.source,
        )


# ----------------------------------------------------------------------------------------
# Loader


def _parse_header(cells, where):
    """Map header cells to (quantity, SI factor) per column; raise on anything unreadable."""
    columns = []
    seen = {}
    for j, raw in enumerate(cells):
        name = raw.strip().lower()
        col = f"column {j + 1} {raw.strip()!r}"
        if name in ("run_id", "phase"):
            quantity, factor = name, None
        else:
            for q, (units, _, _) in _QUANTITIES.items():
                if name == q or name.startswith(q + "_"):
                    unit = name[len(q) + 1 :]
                    if unit not in units:
                        raise ValueError(
                            f"{where}, {col}: unit {unit!r} of quantity {q!r} is not readable; "
                            f"write the column as {q}_<unit> with <unit> one of {sorted(units)}"
                        )
                    quantity, factor = q, units[unit]
                    break
            else:
                accepted = ["run_id", "phase"] + [f"{q}_<unit>" for q in _QUANTITIES]
                raise ValueError(
                    f"{where}, {col}: unknown column; accepted columns are {accepted} "
                    "(nothing is ignored silently: remove or rename it)"
                )
        if quantity in seen:
            raise ValueError(
                f"{where}, {col}: quantity {quantity!r} already given by column "
                f"{seen[quantity] + 1}; give each quantity once"
            )
        seen[quantity] = j
        columns.append((quantity, factor, raw.strip()))
    for q in ("run_id", "phase") + tuple(q for q, v in _QUANTITIES.items() if v[1]):
        if q not in seen:
            hint = "" if q in ("run_id", "phase") else f" (as {q}_<unit>)"
            raise ValueError(f"{where}: required column {q!r}{hint} is missing")
    return columns


def _read_table(text: str, name: str):
    """Parse CSV text into (metadata, columns, list of (line, cells)); header errors raise."""
    meta = {}
    header = None
    rows = []
    reader = csv.reader(io.StringIO(text))
    for cells in reader:
        line = reader.line_num
        if not cells or all(not c.strip() for c in cells):
            continue  # blank line: no data in it
        if cells[0].lstrip().startswith("#"):
            comment = ",".join(cells).lstrip()[1:].strip()
            if ":" in comment:
                key, value = comment.split(":", 1)
                meta.setdefault(key.strip().lower(), value.strip())
            continue
        if header is None:
            header = _parse_header(cells, f"{name}, row 0 (header, line {line})")
            continue
        rows.append((line, cells))
    if header is None:
        raise ValueError(f"{name}: no header row found; the file needs a header and data rows")
    if not rows:
        raise ValueError(f"{name}: the header has no data rows below it")
    return meta, header, rows


def _runs_from_text(text: str, name: str) -> Runs:
    meta, header, rows = _read_table(text, name)
    values = {q: [] for q, _, _ in header}
    ids = {}
    for k, (line, cells) in enumerate(rows, start=1):
        where = f"{name}, row {k} (line {line})"
        if len(cells) != len(header):
            raise ValueError(
                f"{where}: has {len(cells)} fields but the header has {len(header)} columns"
            )
        for (quantity, factor, column), raw in zip(header, cells):
            cell = raw.strip()
            col = f"column {column!r}"
            if quantity == "run_id":
                if not cell:
                    raise ValueError(f"{where}, {col}: empty run id")
                if cell in ids:
                    raise ValueError(
                        f"{where}, {col}: duplicate run id {cell!r} (also row {ids[cell]}); "
                        "ids must be unique"
                    )
                ids[cell] = k
                values[quantity].append(cell)
            elif quantity == "phase":
                phase = cell.lower()
                if phase not in PHASES:
                    raise ValueError(
                        f"{where}, {col}: unknown phase {cell!r}; valid phases are {PHASES}"
                    )
                values[quantity].append(phase == PHASES[0])
            else:
                if not cell:
                    raise ValueError(
                        f"{where}, {col}: empty value; every row needs a value (an optional "
                        "column, once present, must be filled on every row)"
                    )
                try:
                    x = float(cell)
                except ValueError:
                    raise ValueError(f"{where}, {col}: value {cell!r} is not a number") from None
                if not math.isfinite(x) or x <= 0:
                    raise ValueError(
                        f"{where}, {col}: value {cell!r} is invalid; it must be finite and > 0"
                    )
                si = x * factor
                high = _QUANTITIES[quantity][2]
                if si > high:
                    raise ValueError(
                        f"{where}, {col}: value {cell!r} = {si!r} SI exceeds the plausible "
                        f"maximum {high!r}; check the unit in the column name"
                    )
                values[quantity].append(si)
        if values["body_width"][-1] > values["body_length"][-1]:
            raise ValueError(
                f"{where}, columns 'body_width' and 'body_length': width "
                f"{values['body_width'][-1]!r} m exceeds length {values['body_length'][-1]!r} "
                "m; the body is a prolate ellipsoid (width <= length)"
            )
    synthetic_flag = meta.get("synthetic", "false").lower()
    if synthetic_flag not in ("true", "false"):
        raise ValueError(
            f"{name}: metadata '# synthetic: {meta['synthetic']}' must be 'true' or 'false'"
        )
    return Runs(
        run_id=tuple(values["run_id"]),
        pre_flick=np.asarray(values["phase"], dtype=bool),
        body_length=np.asarray(values["body_length"], dtype=np.float64),
        body_width=np.asarray(values["body_width"], dtype=np.float64),
        speed=np.asarray(values["speed"], dtype=np.float64),
        flagellum_length=None
        if "flagellum_length" not in values
        else np.asarray(values["flagellum_length"], dtype=np.float64),
        synthetic=synthetic_flag == "true",
        source=meta.get("source", ""),
    )


def load_runs(path) -> Runs:
    """Load and validate a run table (CSV, schema in the module docstring).

    **Arguments:** `path`: the CSV file.

    **Returns:** `Runs` in SI units. `Runs.synthetic` is True only when the file's metadata
    says `# synthetic: true`.

    **Raises:** `ValueError` naming the file, row and column for any invalid entry.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is not a readable file")
    return _runs_from_text(path.read_text(encoding="utf-8"), str(path))


def write_runs_csv(runs: Runs, path, *, comments: tuple[str, ...] = ()) -> None:
    """Write `runs` as CSV in micrometre units (lengths 4 decimals, speeds 3 decimals).

    **Arguments:** `runs`; `path`; `comments`: extra `# ...` header lines (metadata lines
    `# synthetic: ...` and `# source: ...` are written from the `Runs` fields).
    """
    Path(path).write_text(_csv_text(runs, comments), encoding="utf-8", newline="")


def _csv_text(runs: Runs, comments=()) -> str:
    lines = [f"# {c}" for c in comments]
    lines.append(f"# synthetic: {'true' if runs.synthetic else 'false'}")
    if runs.source:
        lines.append(f"# source: {runs.source}")
    head = ["run_id", "phase", "body_length_um", "body_width_um", "speed_um_per_s"]
    if runs.flagellum_length is not None:
        head.append("flagellum_length_um")
    lines.append(",".join(head))
    bl, bw, sp = (np.asarray(x) * 1e6 for x in (runs.body_length, runs.body_width, runs.speed))
    fl = None if runs.flagellum_length is None else np.asarray(runs.flagellum_length) * 1e6
    for i, rid in enumerate(runs.run_id):
        row = [rid, runs.phase[i], f"{bl[i]:.4f}", f"{bw[i]:.4f}", f"{sp[i]:.3f}"]
        if fl is not None:
            row.append(f"{fl[i]:.4f}")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------------------
# Synthetic stand-in

SYNTHETIC_SEED = 2013
_SYN_N = (12, 12)
# Table I: 2a = 3.2 +- 0.5 um, 2b = 1.2 +- 0.1 um (mean +- sd); truncated at +-2 sd.
_SYN_LENGTH_UM = (3.2, 0.5)
_SYN_WIDTH_UM = (1.2, 0.1)
# Speeds uniform in the range that makes the hook loads span the paper's ranges (REFERENCES.md).
_SYN_SPEED_UM_PER_S = (25.0, 110.0)


def _truncated_normal(rng, mean, sd, size, k=2.0):
    out = np.empty(size)
    for i in range(size):  # rejection sampling: deterministic for a given generator state
        while True:
            x = rng.normal(mean, sd)
            if abs(x - mean) <= k * sd:
                out[i] = x
                break
    return out


def synthetic_runs(
    seed: int = SYNTHETIC_SEED, n_pre: int = _SYN_N[0], n_post: int = _SYN_N[1]
) -> Runs:
    """Draw a SYNTHETIC stand-in run table (not measurements; REFERENCES.md "Experimental runs").

    Body length 2a and width 2b are normal with Table I's mean and sd (3.2 +- 0.5 um,
    1.2 +- 0.1 um), truncated at 2 sd; speeds are uniform in 25-110 um/s, the range that makes
    the hook loads span the paper's F_x and M_x ranges. The same distribution is used for both
    phases: nothing about the labels is built into the data. Values are rounded to the CSV's
    precision, so `load_runs` of the written file returns exactly this table.

    **Arguments:** `seed` (NumPy `default_rng` seed), `n_pre`, `n_post` (number of runs per
    phase, >= 1 each).

    **Returns:** `Runs` with `synthetic=True`.
    """
    for name, v in (("n_pre", n_pre), ("n_post", n_post)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= 1")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed = {seed!r} is invalid: it must be an integer >= 0")
    rng = np.random.default_rng(int(seed))
    n = int(n_pre) + int(n_post)
    length = _truncated_normal(rng, *_SYN_LENGTH_UM, n)
    width = _truncated_normal(rng, *_SYN_WIDTH_UM, n)
    speed = rng.uniform(*_SYN_SPEED_UM_PER_S, n)
    ids = tuple(f"syn-pre-{i + 1:02d}" for i in range(n_pre)) + tuple(
        f"syn-post-{i + 1:02d}" for i in range(n_post)
    )
    # round to what the CSV stores, so file and generator agree exactly
    length = np.array([float(f"{x:.4f}") for x in length]) * 1e-6
    width = np.array([float(f"{x:.4f}") for x in width]) * 1e-6
    speed = np.array([float(f"{x:.3f}") for x in speed]) * 1e-6
    return Runs(
        run_id=ids,
        pre_flick=np.arange(n) < n_pre,
        body_length=length,
        body_width=width,
        speed=speed,
        synthetic=True,
        source=(
            f"SYNTHETIC stand-in, jaxflick.runs.synthetic_runs(seed={int(seed)}, "
            f"n_pre={int(n_pre)}, n_post={int(n_post)}); not measurements"
        ),
    )


def synthetic_csv_text(
    seed: int = SYNTHETIC_SEED, n_pre: int = _SYN_N[0], n_post: int = _SYN_N[1]
) -> str:
    """The CSV text of `synthetic_runs(seed, n_pre, n_post)`, as shipped in jaxflick/data."""
    runs = synthetic_runs(seed, n_pre, n_post)
    comments = (
        "SYNTHETIC run table: a stand-in for the per-run data of Son, Guasto & Stocker (2013),",
        "which are not available. NOT MEASUREMENTS. Body sizes drawn from paper Table I",
        "(2a = 3.2 +- 0.5 um, 2b = 1.2 +- 0.1 um, truncated at 2 sd), speeds uniform in",
        "25-110 um/s. Regenerate with: jaxflick synth --out synthetic_runs.csv",
    )
    return _csv_text(runs, comments)


def synthetic_csv_path() -> Path:
    """Path of the shipped synthetic CSV (jaxflick/data/synthetic_runs.csv)."""
    return Path(str(resources.files("jaxflick") / "data" / "synthetic_runs.csv"))


def load_synthetic_runs() -> Runs:
    """Load the shipped SYNTHETIC run table (`synthetic=True`)."""
    return load_runs(synthetic_csv_path())


# ----------------------------------------------------------------------------------------
# Per-run physics: hook loads (paper §I.A, Fig 1) and k_H* (paper §III.C, Fig 5)

_LOAD_MODELS = ("stokes", "rft")


def _run_key(runs: Runs, flagellum: Flagellum, fluid: Fluid) -> dict:
    from . import __version__

    f = runs.flagella(flagellum)
    return {
        # the package version: a new release never re-uses loads or k_H* of an older one
        "jaxflick_version": __version__,
        "body_length": np.asarray(runs.body_length),
        "body_width": np.asarray(runs.body_width),
        "speed": np.asarray(runs.speed),
        "viscosity": np.asarray(fluid.viscosity),
        "flagellum": {
            k: np.asarray(getattr(f, k))
            for k in ("pitch", "filament_radius", "helix_radius", "length", "taper")
        },
    }


def hook_loads(
    runs: Runs,
    *,
    model: str = "stokes",
    flagellum: Flagellum | None = None,
    fluid: Fluid | None = None,
    coefficients: str = "gray-hancock",
    stokes_kwargs: dict | None = None,
    cache: bool = True,
    progress: bool = False,
) -> dict:
    """Axial hook force F_x and torque M_x of every run at its measured speed (paper §I.A).

    `model="stokes"`: the full regularized-Stokeslet swimmer, body + rigid flagellum with all
    hydrodynamic interactions, omega chosen so the swimming speed matches
    (`jaxflick.stokes.loads_at_speed`; one dense solve per body geometry, each cached on disk,
    and the per-run table cached as a whole with `jaxflick._cache.cached_arrays`).
    `model="rft"`: the 1D resistive-force model of Son et al. (`jaxflick.rft.loads_at_speed`),
    vmapped over the runs.

    **Arguments:** `runs`; `model`; `flagellum` (template, default Table I; per-run lengths
    from the table); `fluid` (default water); `coefficients` (RFT drag coefficients);
    `stokes_kwargs` (resolution keywords of `stokes.loads_at_speed`, e.g. `n_body`,
    `n_per_ring`, `phases`); `cache`; `progress` (tqdm bar over the Stokeslet solves).

    **Returns:** dict of (n,) arrays `F_x` (N, compression > 0) and `M_x` (N m, = -M_M).
    """
    if model not in _LOAD_MODELS:
        raise ValueError(f"model = {model!r} is invalid: it must be one of {_LOAD_MODELS}")
    flagellum = Flagellum() if flagellum is None else flagellum
    fluid = Fluid() if fluid is None else fluid
    bodies, flagella = runs.bodies(), runs.flagella(flagellum)
    if model == "rft":
        from . import rft

        def one(body, flag, speed):
            out = rft.loads_at_speed(body, flag, fluid, speed, coefficients)
            return out["F_x"], out["M_x"]

        f_x, m_x = jax.jit(jax.vmap(one))(bodies, flagella, runs.speed)
        return {"F_x": f_x, "M_x": m_x}

    from . import stokes

    kw = dict(stokes_kwargs or {})
    kw.setdefault("cache", cache)

    def compute():
        from tqdm.auto import tqdm

        rows = []
        for i in tqdm(range(runs.n), desc="Stokeslet loads", unit="run", disable=not progress):
            body_i = jax.tree_util.tree_map(lambda x: x[i], bodies)
            flag_i = jax.tree_util.tree_map(lambda x: x[i], flagella)
            out = stokes.loads_at_speed(body_i, flag_i, fluid, runs.speed[i], **kw)
            rows.append((float(out["F_x"]), float(out["M_x"])))
        arr = np.asarray(rows)
        return {"F_x": arr[:, 0], "M_x": arr[:, 1]}

    key = dict(
        _run_key(runs, flagellum, fluid),
        stokes_kwargs={
            k: (list(v) if isinstance(v, tuple) else v)
            for k, v in sorted(kw.items())
            if k != "cache"
        },
    )
    arrays = cached_arrays("run_loads_stokes", key, compute, enabled=cache)
    return {k: jnp.asarray(v) for k, v in arrays.items()}


def critical_kh(
    runs: Runs,
    *,
    flagellum: Flagellum | None = None,
    fluid: Fluid | None = None,
    body_method: str = "spheroid",
    body_kwargs: dict | None = None,
    flagellum_kwargs: dict | None = None,
    hook_model=None,
    cache: bool = True,
    **kwargs,
):
    """Critical hook stiffness k_H* of every run for its own body geometry (paper §III.C).

    The template swimmer (flagellum, hook model) is built once with
    `jaxflick.swim.Swimmer.from_params`; the cell-body resistance matrices of all runs
    (closed-form spheroid, vmapped, or regularized Stokeslets per body, cached) are passed to
    `jaxflick.stability.critical_kh_batch`: one vmapped, single-compilation call, whose result
    is differentiable (implicit differentiation of the Floquet root). k_H* does not depend on
    the motor torque (the dynamics at fixed k_H are linear in M_M), so runs differ only by
    their bodies (and flagella, when the table gives flagellum lengths: one batch per length).

    **Arguments:** `runs`; `flagellum`, `fluid` (defaults Table I, water); `body_method`
    ("spheroid" or "stokeslet"); `body_kwargs`, `flagellum_kwargs` (resolution keywords);
    `hook_model` (default `LinearHook()`); `cache`: store the (n,) result on disk with
    `jaxflick._cache.cached_arrays`, keyed by every input (a warm call skips the compilation);
    further keywords go to `critical_kh_batch` (`k_range`, `n_scan`, `n_steps`, ...).

    **Returns:** (n,) array of k_H*. Differentiable (implicit) when called with `cache=False`
    on traced inputs through `jaxflick.stability.critical_kh_batch` directly.
    """
    if body_method not in ("spheroid", "stokeslet"):
        raise ValueError(
            f"body_method = {body_method!r} is invalid: it must be 'spheroid' or 'stokeslet'"
        )
    flagellum = Flagellum() if flagellum is None else flagellum
    fluid = Fluid() if fluid is None else fluid
    bk = {"gap": 0.0, **(body_kwargs or {})}  # the paper attaches the flagellum at the pole
    bodies = runs.bodies()

    def compute():
        return {
            "kh_star": _critical_kh_compute(
                runs,
                bodies,
                flagellum,
                fluid,
                body_method,
                bk,
                flagellum_kwargs,
                hook_model,
                kwargs,
            )
        }

    key = dict(
        _run_key(runs, flagellum, fluid),
        body_method=body_method,
        body_kwargs=_plain(bk),
        flagellum_kwargs=_plain(flagellum_kwargs or {}),
        hook_model=str(hook_model),
        kwargs=_plain(kwargs),
    )
    return jnp.asarray(cached_arrays("run_kh_star", key, compute, enabled=cache)["kh_star"])


def _plain(d: dict) -> dict:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in sorted(d.items())}


def _critical_kh_compute(
    runs, bodies, flagellum, fluid, body_method, bk, flagellum_kwargs, hook_model, kwargs
):
    from . import stability, stokes
    from .swim import Swimmer

    if body_method == "spheroid":
        rb = jax.vmap(lambda b: stokes.spheroid_resistance(b, fluid, **bk))(bodies)
    else:
        rb = jnp.stack(
            [
                stokes.body_resistance(jax.tree_util.tree_map(lambda x: x[i], bodies), fluid, **bk)
                for i in range(runs.n)
            ]
        )
    lengths = (
        np.full(runs.n, float(flagellum.length))
        if runs.flagellum_length is None
        else np.asarray(runs.flagellum_length)
    )
    out = np.zeros(runs.n)
    for length in np.unique(lengths):  # one batch per distinct flagellum
        idx = np.flatnonzero(lengths == length)
        flag = eqx.tree_at(lambda f: f.length, flagellum, jnp.asarray(length))
        template = Swimmer.from_params(
            CellBody(),
            flag,
            fluid,
            hook_model,
            body_method="spheroid",
            flagellum_kwargs=flagellum_kwargs,
        )
        out[idx] = np.asarray(stability.critical_kh_batch(template, rb[idx], **kwargs))
    return out


def classify(
    runs: Runs, torque, force, kh_star, *, ei_pre, ei_post, hook_length=100e-9, euler_ei=None
) -> dict:
    """Per-run stability verdicts with the phase's stiffness (paper §III.C, Figs 1 and 5).

    **Arguments:** `runs`; `torque` M_x (n,) N m; `force` F_x (n,) N; `kh_star` (n,);
    `ei_pre`, `ei_post` (N m^2) the stiffness of pre- and post-flick runs (e.g. EI_u, EI_w);
    `hook_length` (m); `euler_ei`: optional other EI for all runs (e.g. 1e-26) for the Euler
    count.

    **Returns:** dict with (n,) arrays `inv_kh` (1/k_H = M L_H / EI), `inv_kh_star`,
    `dynamic_unstable` (1/k_H > 1/k_H*), `euler_value` (F/F_cr + (M/M_cr)^2), `euler_unstable`
    (>= 1), optionally `euler_value_other`, and counts per phase (ints).
    """
    from . import hook

    pre = np.asarray(runs.pre_flick)
    ei = np.where(pre, ei_pre, ei_post)
    m = np.abs(np.asarray(torque))
    inv_kh = m * hook_length / ei
    inv_ks = 1.0 / np.asarray(kh_star)
    dyn = inv_kh > inv_ks
    eu = np.asarray(hook.euler_criterion(np.asarray(force), m, ei, hook_length))
    out = {
        "inv_kh": inv_kh,
        "inv_kh_star": inv_ks,
        "dynamic_unstable": dyn,
        "euler_value": eu,
        "euler_unstable": eu >= 1.0,
        "n_pre": int(pre.sum()),
        "n_post": int((~pre).sum()),
        "pre_dynamically_unstable": int(np.sum(dyn & pre)),
        "post_dynamically_stable": int(np.sum(~dyn & ~pre)),
        "pre_beyond_euler": int(np.sum((eu >= 1.0) & pre)),
        "post_beyond_euler": int(np.sum((eu >= 1.0) & ~pre)),
    }
    if euler_ei is not None:
        other = np.asarray(hook.euler_criterion(np.asarray(force), m, euler_ei, hook_length))
        out["euler_value_other"] = other
        out["pre_beyond_euler_other"] = int(np.sum((other >= 1.0) & pre))
    return out
