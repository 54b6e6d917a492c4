"""Recovery study of the stiffness fit: synthetic tables of known truth, fitted back.

For each criterion (dynamic, euler): N tables of 60 runs; truths EI_u, EI_w drawn
log-uniform over a decade where that criterion's thresholds lie for these runs; bodies drawn
from a pool of 48 Table-I-distributed bodies whose k_H* is computed once
(`jaxflick.fit.run_kh_star`, `fit.KH_SETTINGS`), speeds from `jaxflick.runs.draw_speeds`,
1D-model loads, labels with 15 % logistic load errors. Each table is fitted with
`fit_stiffness` (two stiffnesses, sharpness fitted, profile-likelihood intervals). Writes
`benchmarks/results_fit_recovery.md` and the figure (default docs/figures/fig_fit_recovery.png).

Usage: python benchmarks/fit_recovery.py [--quick] [--tables N] [--fig PATH]
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import jax
import numpy as np

from jaxflick import fit, runs
from jaxflick.plots import fig_fit_recovery

HERE = Path(__file__).resolve().parent
RANGES = {"dynamic": (1e-26, 1e-25), "euler": (3e-27, 3e-26)}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="8 tables per criterion")
    ap.add_argument("--tables", type=int, default=60, help="tables per criterion (60)")
    ap.add_argument("--fig", type=Path, default=HERE.parent / "docs/figures/fig_fit_recovery.png")
    ap.add_argument("--out", type=Path, default=HERE / "results_fit_recovery.md")
    args = ap.parse_args()
    n_tables = 8 if args.quick else args.tables
    t0 = time.perf_counter()
    pool = runs.synthetic_runs(0, 24, 24)
    ks = np.asarray(fit.run_kh_star(pool, **fit.KH_SETTINGS))
    t_pool = time.perf_counter() - t0
    studies, times = {}, {}
    for crit, rng in RANGES.items():
        t0 = time.perf_counter()
        studies[crit] = fit.recovery_study(
            n_tables,
            criterion=crit,
            ei_range=rng,
            n_runs=60,
            load_error=0.15,
            pool=pool,
            pool_kh_star=ks,
            seed=11,
            progress=True,
        )
        times[crit] = time.perf_counter() - t0
    args.fig.parent.mkdir(parents=True, exist_ok=True)
    fig_fit_recovery(studies).savefig(args.fig, dpi=150)
    lines = [
        "# Stiffness-fit recovery study (`benchmarks/fit_recovery.py`)",
        "",
        f"Machine: {platform.machine()}, 2 CPUs (shared), jax {jax.__version__}, backend cpu. "
        f"Command: `python benchmarks/fit_recovery.py{' --quick' if args.quick else ''}`.",
        "",
        f"{n_tables} synthetic tables per criterion, 60 runs each (half pre-flick), bodies from a "
        "pool of 48 Table-I-distributed bodies with their own k_H* (n_scan 4, 16 steps), speeds "
        "log-normal (median 50 um/s), 1D-model loads, labels drawn with 15 % logistic load "
        "errors (sharpness 6.7) and no flips; truths EI_u, EI_w log-uniform over the decade "
        "given. Fit: two stiffnesses, sharpness fitted with its weak prior, 68 % / 95 % "
        "profile-likelihood intervals (one-sided bounds where a side is open). Coverage counts "
        "every interval (bounds included) containing the truth; bias is the mean "
        "log10(estimate / truth) over the two-sided values.",
        "",
        "| criterion | truths (N m^2) | intervals | two-sided values | coverage 68 % | "
        "coverage 95 % | coverage 68 / 95 % (values only) | bias (decades) | rms error "
        "(decades) | wall time (s) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for crit, st in studies.items():
        n_val = int(np.sum(st.kind == "value"))
        lines.append(
            f"| {crit} | {RANGES[crit][0]:.0e}-{RANGES[crit][1]:.0e} | {st.kind.size} | {n_val} | "
            f"{st.coverage_68:.3f} | {st.coverage_95:.3f} | {st.coverage_value_68:.3f} / "
            f"{st.coverage_value_95:.3f} | {st.bias_log10:+.4f} | {st.rmse_log10:.4f} | "
            f"{times[crit]:.0f} |"
        )
    lines += [
        "",
        f"Pool k_H* (48 bodies, one vmapped batch, cached after the first run): {t_pool:.0f} s. "
        f"Nominal coverage 0.68 and 0.95; the bar is within 10 points. Figure: "
        f"`{args.fig.name}` (estimates with 95 % intervals against the truth; coverage bars).",
    ]
    args.out.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
