"""`jaxflick fit runs.csv`: per-run hook loads and k_H*, then the stiffness fits, as a table."""

from __future__ import annotations

import argparse
import json
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "fit",
        help="fit hook stiffness EI to a table of pre-/post-flick runs",
        description=(
            "Read a run table (CSV; schema in jaxflick.runs: run_id, phase, body_length_<unit>, "
            "body_width_<unit>, speed_<unit>[, flagellum_length_<unit>]), compute every run's "
            "hook force and torque (regularized Stokeslets or the 1D model) and, for the dynamic "
            "criterion, its critical k_H*, then fit the hook bending stiffness so the criterion "
            "explains the labels (the flick column, or else pre-flick runs flick and post-flick "
            "runs do not). Prints every stiffness as a value with 68 % / 95 % profile-likelihood "
            "intervals, or as a one-sided bound where the labels bound it from one side only, "
            "and, with both criteria, the likelihood ratio dynamic vs Euler with its standard "
            "error. Use the shipped SYNTHETIC table with: jaxflick fit --synthetic."
        ),
    )
    p.add_argument("csv", type=Path, nargs="?", help="run table (CSV)")
    p.add_argument(
        "--synthetic",
        action="store_true",
        help="use the shipped synthetic stand-in table (not measurements)",
    )
    p.add_argument(
        "--loads",
        choices=("stokes", "rft"),
        default="stokes",
        help="hook-load model: regularized Stokeslets (default) or the 1D model",
    )
    p.add_argument(
        "--criterion",
        choices=("dynamic", "euler", "both"),
        default="both",
        help="stability criterion to fit (default both)",
    )
    p.add_argument(
        "--stiffness",
        choices=("two", "single", "both"),
        default="both",
        help="EI_u and EI_w (two), one EI (single), or both (default)",
    )
    p.add_argument(
        "--sharpness",
        type=float,
        default=None,
        help="fixed logistic sharpness (default: fitted with a weak prior)",
    )
    p.add_argument(
        "--bootstrap",
        type=int,
        default=0,
        metavar="B",
        help="stratified bootstrap refits over runs (default 0: profile likelihood only)",
    )
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    p.add_argument(
        "--mislabel",
        type=float,
        default=0.0,
        help="rate at which a label is wrong whatever the loads, in [0, 0.5) (default 0)",
    )
    p.add_argument(
        "--n-body",
        type=int,
        default=None,
        help="cell-body Stokeslet points (default: jaxflick.stokes default)",
    )
    p.add_argument("--n-scan", type=int, default=4, help="k_H* bracketing scan size (4)")
    p.add_argument("--n-steps", type=int, default=16, help="k_H* RK4 steps per revolution (16)")
    p.add_argument("--json", type=Path, default=None, help="also write the fits as JSON here")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from tqdm.auto import tqdm

    from .. import fit, runs

    if args.synthetic == (args.csv is not None):
        raise ValueError("give either a CSV path or --synthetic (exactly one)")
    table = runs.load_synthetic_runs() if args.synthetic else runs.load_runs(args.csv)
    crits = ("dynamic", "euler") if args.criterion == "both" else (args.criterion,)
    stiffs = ("two", "single") if args.stiffness == "both" else (args.stiffness,)
    if args.synthetic or table.synthetic:
        print("NOTE: SYNTHETIC run table (a stand-in, not measurements)")
    steps = (
        ["loads"]
        + (["k_H*"] if "dynamic" in crits else [])
        + [f"{c}/{s}" for c in crits for s in stiffs]
    )
    bar = tqdm(steps, desc="jaxflick fit", unit="step")
    stokes_kw = {} if args.n_body is None else {"n_body": args.n_body}
    loads = kstar = None
    results = {}
    for step in bar:
        bar.set_postfix_str(step)
        if step == "loads":
            loads = fit.hook_loads(table, model=args.loads, stokes_kwargs=stokes_kw, progress=True)
            data = fit.FitData.from_runs(table, abs(loads.M_x), loads.F_x)
        elif step == "k_H*":
            kstar = fit.run_kh_star(table, n_scan=args.n_scan, n_steps=args.n_steps)
        else:
            crit, stiff = step.split("/")
            results[step] = fit.fit_stiffness(
                data,
                criterion=crit,
                kh_star=kstar if crit == "dynamic" else None,
                stiffness=stiff,
                sharpness=args.sharpness,
                n_bootstrap=args.bootstrap,
                seed=args.seed,
                mislabel=args.mislabel,
            )
    bar.close()
    n_flick = int(sum(table.flicked))
    print(
        f"\n{table.n} runs ({int(sum(table.pre_flick))} pre-flick, {n_flick} ending in a flick), "
        f"loads: {args.loads}"
    )
    for res in results.values():
        print()
        print(res.table())
    out = {k: r.summary() for k, r in results.items()}
    for s in stiffs:
        if f"dynamic/{s}" in results and f"euler/{s}" in results:
            c = fit.compare_criteria(results[f"dynamic/{s}"], results[f"euler/{s}"])
            print(
                f"\n{s} stiffness: log likelihood ratio dynamic/Euler = {c.log_ratio:+.3f} +- "
                f"{c.sd:.3f} (z = {c.z:+.2f}): favoured {c.favoured}"
            )
            out[f"dynamic_vs_euler/{s}"] = c._asdict()
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=1, default=str))
        print(f"\nwrote {args.json}")
    return 0
