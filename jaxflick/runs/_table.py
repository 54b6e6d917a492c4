"""Run tables: the CSV schema, a validating loader and a writer.

A *run* is one forward run of one cell, before ("pre-flick") or after ("post-flick") a flick
(paper §I.A, §III.C; Son, Guasto & Stocker 2013, docs/references.md): its id, phase, cell-body
length 2a and width 2b, swimming speed, optionally its flagellum length and whether it ended
in a flick.

**CSV schema.** One header row, one data row per run. Lines starting with `#` are comments;
a comment of the form `# key: value` is metadata (`# synthetic: true` marks a synthetic table,
`# source: ...` says where it came from; other keys, such as a generator's truth, are not
read into `Runs`). Columns (case-insensitive, any order):

| column | meaning | units accepted (suffix) |
| --- | --- | --- |
| `run_id` | unique id (text) | |
| `phase` | `pre-flick` (hook stiffness EI_u) or `post-flick` (EI_w) | |
| `body_length_<unit>` | cell body length 2a | `m`, `mm`, `um`, `nm` |
| `body_width_<unit>` | cell body width 2b | `m`, `mm`, `um`, `nm` |
| `speed_<unit>` | swimming speed | `m_per_s`, `mm_per_s`, `um_per_s` |
| `flagellum_length_<unit>` (optional) | flagellum contour length | as for lengths |
| `flick` (optional) | `yes`/`no` (or `1`/`0`, `true`/`false`): the run ended in a flick | |

Without a `flick` column every pre-flick run is taken to end in a flick and no post-flick run
(the labels of Son et al.). Every row is validated: a missing or unknown column, an unreadable
unit, an unreadable, negative, zero or non-finite value, a width larger than the length, a
duplicate id, an unknown phase or flick value raises `ValueError` naming the file, the row
(data row number and file line) and the column. Nothing is silently dropped or filled in; an
optional column present in the header must be filled on every row.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._validate import check_shape
from ..params import CellBody, Flagellum

__all__ = ["PHASES", "Runs", "load_runs", "read_metadata", "write_runs_csv"]

PHASES = ("pre-flick", "post-flick")
_FLICK_VALUES = {"yes": True, "no": False, "true": True, "false": False, "1": True, "0": False}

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
    - `flick`: bool array (n,), True where the run ended in a flick, or None when the table
      has no such column (then `flicked` is `pre_flick`).
    - `synthetic`: True for the synthetic stand-in (static); `source`: provenance text (static).
    """

    run_id: tuple[str, ...] = eqx.field(static=True)
    pre_flick: jnp.ndarray = eqx.field(converter=lambda x: jnp.asarray(x, dtype=bool))
    body_length: jnp.ndarray = eqx.field(converter=jnp.asarray)
    body_width: jnp.ndarray = eqx.field(converter=jnp.asarray)
    speed: jnp.ndarray = eqx.field(converter=jnp.asarray)
    flagellum_length: jnp.ndarray | None = None
    flick: jnp.ndarray | None = eqx.field(
        default=None, converter=lambda x: None if x is None else jnp.asarray(x, dtype=bool)
    )
    synthetic: bool = eqx.field(static=True, default=False)
    source: str = eqx.field(static=True, default="")

    def __check_init__(self):
        n = len(self.run_id)
        for name in ("pre_flick", "body_length", "body_width", "speed"):
            check_shape(f"Runs.{name}", getattr(self, name), (n,))
        if self.flagellum_length is not None:
            check_shape("Runs.flagellum_length", self.flagellum_length, (n,))
        if self.flick is not None:
            check_shape("Runs.flick", self.flick, (n,))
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

    @property
    def flicked(self) -> np.ndarray:
        """(n,) bool labels: the `flick` column, or `pre_flick` when the table has none."""
        return np.asarray(self.pre_flick if self.flick is None else self.flick, dtype=bool)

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
            flick=None if self.flick is None else np.asarray(self.flick)[ix],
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
        if name in ("run_id", "phase", "flick"):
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
                accepted = ["run_id", "phase", "flick"] + [f"{q}_<unit>" for q in _QUANTITIES]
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
            elif quantity == "flick":
                if cell.lower() not in _FLICK_VALUES:
                    raise ValueError(
                        f"{where}, {col}: flick value {cell!r} is not readable; use yes or no "
                        "(or 1/0, true/false)"
                    )
                values[quantity].append(_FLICK_VALUES[cell.lower()])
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
        flick=None if "flick" not in values else np.asarray(values["flick"], dtype=bool),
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


def read_metadata(path) -> dict[str, str]:
    """The `# key: value` metadata lines of a run table (keys lower case), e.g. a generator's
    truth; `load_runs` does not pass them on, so a fit never sees them.

    **Arguments:** `path`: the CSV file. **Returns:** dict of strings.
    **Raises:** `ValueError` for an unreadable file.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"path = {str(path)!r} is not a readable file")
    meta = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        comment = line.strip()
        if comment.startswith("#") and ":" in comment:
            key, value = comment[1:].split(":", 1)
            meta.setdefault(key.strip().lower(), value.strip())
    return meta


def write_runs_csv(runs: Runs, path, *, comments: tuple[str, ...] = ()) -> None:
    """Write `runs` as CSV in micrometre units (lengths 4 decimals, speeds 3 decimals).

    **Arguments:** `runs`; `path`; `comments`: extra `# ...` header lines (metadata lines
    `# synthetic: ...` and `# source: ...` are written from the `Runs` fields).
    """
    Path(path).write_text(csv_text(runs, comments), encoding="utf-8", newline="")


def csv_text(runs: Runs, comments=()) -> str:
    """The CSV text `write_runs_csv` writes (the same arguments, no file)."""
    lines = [f"# {c}" for c in comments]
    lines.append(f"# synthetic: {'true' if runs.synthetic else 'false'}")
    if runs.source:
        lines.append(f"# source: {runs.source}")
    head = ["run_id", "phase", "body_length_um", "body_width_um", "speed_um_per_s"]
    if runs.flagellum_length is not None:
        head.append("flagellum_length_um")
    if runs.flick is not None:
        head.append("flick")
    lines.append(",".join(head))
    bl, bw, sp = (np.asarray(x) * 1e6 for x in (runs.body_length, runs.body_width, runs.speed))
    fl = None if runs.flagellum_length is None else np.asarray(runs.flagellum_length) * 1e6
    for i, rid in enumerate(runs.run_id):
        row = [rid, runs.phase[i], f"{bl[i]:.4f}", f"{bw[i]:.4f}", f"{sp[i]:.3f}"]
        if fl is not None:
            row.append(f"{fl[i]:.4f}")
        if runs.flick is not None:
            row.append("yes" if bool(runs.flick[i]) else "no")
        lines.append(",".join(row))
    return "\n".join(lines) + "\n"
