"""Observed forward runs: the CSV schema, a validating loader and writer, synthetic tables.

- `Runs`, `load_runs`, `write_runs_csv`, `read_metadata`, `PHASES`: run tables (schema in
  `jaxflick.runs._table`'s docstring: run_id, phase, body_length_<unit>, body_width_<unit>,
  speed_<unit>, optional flagellum_length_<unit> and flick).
- `synthetic_runs`, `draw_speeds`, `load_synthetic_runs`, `synthetic_csv_path`: synthetic
  runs drawn from documented distributions (labelled tables with a known truth:
  `jaxflick.fit.synthetic_table`).

The per-run physics and the fits live in `jaxflick.fit`; `hook_loads`, `critical_kh` (=
`jaxflick.fit.run_kh_star`, k_H* of every run's body), `classify` and `synthetic_csv_text`
are also reachable here, loaded on first use.
"""

from ._synthetic import BODY_LENGTH_UM as BODY_LENGTH_UM
from ._synthetic import BODY_WIDTH_UM as BODY_WIDTH_UM
from ._synthetic import SPEED_LOG_SD as SPEED_LOG_SD
from ._synthetic import SPEED_MEDIAN_UM_PER_S as SPEED_MEDIAN_UM_PER_S
from ._synthetic import SYNTHETIC_SEED as SYNTHETIC_SEED
from ._synthetic import draw_speeds as draw_speeds
from ._synthetic import load_synthetic_runs as load_synthetic_runs
from ._synthetic import synthetic_csv_path as synthetic_csv_path
from ._synthetic import synthetic_runs as synthetic_runs
from ._table import PHASES as PHASES
from ._table import Runs as Runs
from ._table import csv_text as csv_text
from ._table import load_runs as load_runs
from ._table import read_metadata as read_metadata
from ._table import write_runs_csv as write_runs_csv

# names whose home is jaxflick.fit (one floor up): resolved lazily, so that data flows one way
_FROM_FIT = {
    "hook_loads": "hook_loads",
    "critical_kh": "run_kh_star",
    "classify": "classify",
    "synthetic_csv_text": "synthetic_csv_text",
}


def __getattr__(name):
    if name in _FROM_FIT:
        from .. import fit

        return getattr(fit, _FROM_FIT[name])
    raise AttributeError(f"module 'jaxflick.runs' has no attribute {name!r}")


__all__ = [
    "BODY_LENGTH_UM",
    "BODY_WIDTH_UM",
    "PHASES",
    "Runs",
    "SPEED_LOG_SD",
    "SPEED_MEDIAN_UM_PER_S",
    "SYNTHETIC_SEED",
    "classify",
    "critical_kh",
    "csv_text",
    "draw_speeds",
    "hook_loads",
    "load_runs",
    "load_synthetic_runs",
    "read_metadata",
    "synthetic_csv_path",
    "synthetic_csv_text",
    "synthetic_runs",
    "write_runs_csv",
]
