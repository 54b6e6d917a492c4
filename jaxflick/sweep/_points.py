"""Sweep parameters (names, units, valid ranges) and points (grids, tables, CSV files)."""

from __future__ import annotations

import csv
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..params import EI_UNWOUND, MOTOR_TORQUE_TYPICAL, CellBody, Flagellum, Fluid, Hook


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
        0.0,
        1e-12,
        "motor torque (params.Motor: > 0 drives a forward run)",
    ),
    "speed": Parameter(Unit("m_per_s", "um_per_s", 1e-6), 0.0, 1.0, "swimming speed"),
    "m": Parameter(_NONE, 0.0, 10.0, "bending torque M_app / |M_M|", low_inclusive=True),
    "gamma": Parameter(_NONE, 0.0, 1e3, "twist-to-bend ratio GJ / EI of the hook"),
    "viscosity": Parameter(Unit("Pa_s", "Pa_s", 1.0), 0.0, 1e3, "fluid viscosity"),
}

# Output columns: name -> unit (lab factor: lab value = SI / factor).
OUTPUTS: dict[str, Unit] = {
    "k_h_star": _NONE,
    "coupled_k_h_star": _NONE,
    "onset_frequency": Unit("Hz", "Hz", 1.0),
    "rigid_k_h_star": _NONE,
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
        "motor_torque": MOTOR_TORQUE_TYPICAL,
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
