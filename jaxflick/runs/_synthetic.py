"""Synthetic run tables: body sizes and speeds drawn from documented distributions.

The per-run table of Son et al. (2013, Table S1) is not available (docs/references.md,
"Experimental runs"), so the pipeline is demonstrated on synthetic tables with a known truth.
Geometry and speed are drawn here, independently of any hook load or stiffness:

- body length 2a and width 2b: normal with paper Table I's mean and sd (3.2 +- 0.5 um,
  1.2 +- 0.1 um), truncated at 2 sd;
- swimming speed: log-normal with median 50 um/s and sd 0.5 of its natural log, truncated
  at 2 sd (about 18-136 um/s), a broad spread of forward-run speeds fixed without reference
  to any load or to the paper's load ranges.

Labels (which runs flicked) are drawn by `jaxflick.fit.synthetic_table` from a stability
criterion at a chosen truth; this module only draws the runs and finds the shipped file.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import numpy as np

from ._table import Runs, load_runs

__all__ = [
    "BODY_LENGTH_UM",
    "BODY_WIDTH_UM",
    "SPEED_LOG_SD",
    "SPEED_MEDIAN_UM_PER_S",
    "SYNTHETIC_SEED",
    "draw_speeds",
    "load_synthetic_runs",
    "synthetic_csv_path",
    "synthetic_runs",
]

SYNTHETIC_SEED = 2013
BODY_LENGTH_UM = (3.2, 0.5)  # mean, sd (paper Table I)
BODY_WIDTH_UM = (1.2, 0.1)
SPEED_MEDIAN_UM_PER_S = 50.0
SPEED_LOG_SD = 0.5
_TRUNCATE_SD = 2.0


def _truncated_normal(rng, mean, sd, size, k=_TRUNCATE_SD):
    out = np.empty(size)
    for i in range(size):  # rejection sampling: deterministic for a given generator state
        while True:
            x = rng.normal(mean, sd)
            if abs(x - mean) <= k * sd:
                out[i] = x
                break
    return out


def _rounded(x, digits):
    return np.array([float(f"{v:.{digits}f}") for v in x])


def draw_speeds(rng, n: int) -> np.ndarray:
    """(n,) speeds in m/s from the documented log-normal (rounded as the CSV stores them)."""
    log_u = _truncated_normal(rng, np.log(SPEED_MEDIAN_UM_PER_S), SPEED_LOG_SD, n)
    return _rounded(np.exp(log_u), 3) * 1e-6


def synthetic_runs(seed: int = SYNTHETIC_SEED, n_pre: int = 12, n_post: int = 12) -> Runs:
    """Draw a SYNTHETIC run table (not measurements) without labels.

    Body sizes and speeds from the distributions of the module docstring, the same for both
    phases; values are rounded to the CSV's precision, so the written file loads back equal.

    **Arguments:** `seed` (NumPy `default_rng` seed, >= 0), `n_pre`, `n_post` (runs per
    phase, >= 1 each).

    **Returns:** `Runs` with `synthetic=True` and no `flick` column.

    **Raises:** `ValueError` for a bad seed or size.
    """
    for name, v in (("n_pre", n_pre), ("n_post", n_post)):
        if int(v) != v or v < 1:
            raise ValueError(f"{name} = {v!r} is invalid: it must be an integer >= 1")
    if int(seed) != seed or seed < 0:
        raise ValueError(f"seed = {seed!r} is invalid: it must be an integer >= 0")
    rng = np.random.default_rng(int(seed))
    n = int(n_pre) + int(n_post)
    length = _rounded(_truncated_normal(rng, *BODY_LENGTH_UM, n), 4) * 1e-6
    width = _rounded(_truncated_normal(rng, *BODY_WIDTH_UM, n), 4) * 1e-6
    speed = draw_speeds(rng, n)
    ids = tuple(f"syn-pre-{i + 1:02d}" for i in range(n_pre)) + tuple(
        f"syn-post-{i + 1:02d}" for i in range(n_post)
    )
    return Runs(
        run_id=ids,
        pre_flick=np.arange(n) < n_pre,
        body_length=length,
        body_width=width,
        speed=speed,
        synthetic=True,
        source=(
            f"SYNTHETIC, jaxflick.runs.synthetic_runs(seed={int(seed)}, n_pre={int(n_pre)}, "
            f"n_post={int(n_post)}); not measurements"
        ),
    )


def synthetic_csv_path() -> Path:
    """Path of the shipped synthetic CSV (jaxflick/data/synthetic_runs.csv)."""
    return Path(str(resources.files("jaxflick") / "data" / "synthetic_runs.csv"))


def load_synthetic_runs() -> Runs:
    """Load the shipped SYNTHETIC run table (`synthetic=True`; its truth stays in the header,
    readable with `jaxflick.runs.read_metadata`)."""
    return load_runs(synthetic_csv_path())
