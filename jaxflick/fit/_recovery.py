"""Recovery study: fit many synthetic tables of known truth and measure how often the
intervals contain the truth (coverage) and how far the estimates fall from it (bias)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import runs as _runs
from ._likelihood import FitData
from ._loads import HookLoads, hook_loads
from ._stiffness import fit_stiffness
from ._synthetic import label_runs

__all__ = ["RecoveryStudy", "recovery_study"]


class RecoveryStudy(NamedTuple):
    """Result of `recovery_study` (T tables, stiffnesses EI_u and EI_w).

    **Attributes:**
    - `truth`: (T, 2) true EI_u, EI_w (N m^2); `estimate`: (T, 2) profile-likelihood
      estimates (nan where the labels give only a bound).
    - `interval_68`, `interval_95`: (T, 2, 2) intervals (low, high; open sides 0 / inf).
    - `kind`: (T, 2) "value", "upper bound", "lower bound" or "unbounded".
    - `coverage_68`, `coverage_95`: fraction of the 2T intervals (bounds included) that
      contain the truth; `coverage_value_68`, `coverage_value_95`: the same over the
      two-sided intervals only.
    - `bias_log10`, `rmse_log10`: mean and rms of log10(estimate / truth) over the values.
    - `misclassified`: (T,) runs whose label the fit contradicts; `settings`: the arguments.
    """

    truth: np.ndarray
    estimate: np.ndarray
    interval_68: np.ndarray
    interval_95: np.ndarray
    kind: np.ndarray
    coverage_68: float
    coverage_95: float
    coverage_value_68: float
    coverage_value_95: float
    bias_log10: float
    rmse_log10: float
    misclassified: np.ndarray
    settings: dict


def _inside(iv, t):
    return (iv[..., 0] <= t) & (t <= iv[..., 1])


def recovery_study(
    n_tables: int,
    *,
    criterion: str = "dynamic",
    n_runs: int = 60,
    ei_range=(1e-26, 1e-25),
    noise: float = 0.0,
    load_error: float = 0.15,
    seed: int = 0,
    pool=None,
    pool_kh_star=None,
    loads: str = "rft",
    progress: bool = False,
) -> RecoveryStudy:
    """Draw `n_tables` synthetic tables with truths log-uniform in `ei_range`, fit each with
    `fit_stiffness` (two stiffnesses, sharpness fitted, profile intervals) and summarize.

    Every table draws `n_runs` runs: bodies from `pool` (a `Runs` table whose k_H* is
    `pool_kh_star`: k_H* is computed once per body, not per table), speeds from
    `jaxflick.runs.draw_speeds`, labels from `label_runs` at the table's truth.

    **Arguments:** `n_tables` (>= 1); `criterion` ("dynamic" or "euler"); `n_runs`;
    `ei_range` (N m^2); `noise`, `load_error` (as `synthetic_table`); `seed`; `pool`
    (default `jaxflick.runs.synthetic_runs(seed, 24, 24)`), `pool_kh_star` ((K,), needed for
    "dynamic"); `loads` ("rft" or "stokes"); `progress` (tqdm bar).

    **Returns:** `RecoveryStudy`.

    **Raises:** `ValueError` for bad sizes or a missing `pool_kh_star`.
    """
    if int(n_tables) != n_tables or n_tables < 1:
        raise ValueError(f"n_tables = {n_tables!r} is invalid: it must be an integer >= 1")
    pool = _runs.synthetic_runs(seed, 24, 24) if pool is None else pool
    if criterion == "dynamic":
        if pool_kh_star is None or np.shape(pool_kh_star) != (pool.n,):
            raise ValueError(f"pool_kh_star must have shape ({pool.n},) for criterion='dynamic'")
    rng = np.random.default_rng([int(seed), 2])
    lo, hi = (math.log10(v) for v in ei_range)
    out = {k: [] for k in ("truth", "est", "i68", "i95", "kind", "mis")}
    from tqdm.auto import tqdm

    for _ in tqdm(range(int(n_tables)), desc="recovery", unit="table", disable=not progress):
        truth = 10.0 ** rng.uniform(lo, hi, 2)
        idx = rng.integers(pool.n, size=n_runs)
        n_pre = (n_runs + 1) // 2
        table = _runs.Runs(
            run_id=tuple(f"r{i}" for i in range(n_runs)),
            pre_flick=np.arange(n_runs) < n_pre,
            body_length=np.asarray(pool.body_length)[idx],
            body_width=np.asarray(pool.body_width)[idx],
            speed=_runs.draw_speeds(rng, n_runs),
            synthetic=True,
        )
        ld = hook_loads(table, model=loads, cache=False)
        ld = HookLoads(np.asarray(ld.F_x), np.asarray(ld.M_x))
        ks = None if criterion == "euler" else np.asarray(pool_kh_star)[idx]
        flick, _ = label_runs(
            table,
            ld,
            ks,
            ei_u=truth[0],
            ei_w=truth[1],
            criterion=criterion,
            noise=noise,
            load_error=load_error,
            rng=rng,
        )
        data = FitData.from_runs(table, np.abs(ld.M_x), ld.F_x, unstable=flick.astype(float))
        res = fit_stiffness(data, criterion=criterion, kh_star=ks, throw=False)
        profs = [res.interval(n) for n in ("EI_u", "EI_w")]
        out["truth"].append(truth)
        out["est"].append([p.estimate for p in profs])
        out["i68"].append([p.interval_68 for p in profs])
        out["i95"].append([p.interval_95 for p in profs])
        out["kind"].append([p.kind for p in profs])
        out["mis"].append(res.misclassified)
    truth, est = np.asarray(out["truth"]), np.asarray(out["est"])
    i68, i95, kind = np.asarray(out["i68"]), np.asarray(out["i95"]), np.asarray(out["kind"])
    val = kind == "value"
    err = np.log10(est[val] / truth[val])
    c68, c95 = _inside(i68, truth), _inside(i95, truth)
    nan = float("nan")
    return RecoveryStudy(
        truth=truth,
        estimate=est,
        interval_68=i68,
        interval_95=i95,
        kind=kind,
        coverage_68=float(np.mean(c68)),
        coverage_95=float(np.mean(c95)),
        coverage_value_68=float(np.mean(c68[val])) if val.any() else nan,
        coverage_value_95=float(np.mean(c95[val])) if val.any() else nan,
        bias_log10=float(np.mean(err)) if err.size else nan,
        rmse_log10=float(np.sqrt(np.mean(err**2))) if err.size else nan,
        misclassified=np.asarray(out["mis"]),
        settings=dict(
            n_tables=int(n_tables),
            criterion=criterion,
            n_runs=int(n_runs),
            ei_range=list(ei_range),
            noise=noise,
            load_error=load_error,
            seed=seed,
            loads=loads,
            pool_size=pool.n,
        ),
    )
