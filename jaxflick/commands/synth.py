"""`jaxflick synth`: write a SYNTHETIC labelled run table with a known truth (CSV)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "synth",
        help="write a synthetic run table with a known truth (CSV; not measurements)",
        description=(
            "Write a SYNTHETIC run table: body sizes (paper Table I mean and sd) and speeds "
            "(log-normal, median 50 um/s) drawn with a seed, hook loads and k_H* from the "
            "package, and flick labels drawn by the chosen criterion at the chosen truth "
            "EI_u (pre-flick runs), EI_w (post-flick runs), with load errors and a label flip "
            "rate (jaxflick.fit.synthetic_table). The truth and the settings are written in "
            "the CSV header ('# truth.*', '# generator.*'), which the fit never reads. The "
            "defaults reproduce the shipped jaxflick/data/synthetic_runs.csv byte for byte; "
            "--check compares instead of writing."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("synthetic_runs.csv"), help="output CSV")
    p.add_argument(
        "--ei-u",
        type=float,
        default=None,
        help="true EI_u of pre-flick runs, N m^2 (default: the shipped table's)",
    )
    p.add_argument(
        "--ei-w",
        type=float,
        default=None,
        help="true EI_w of post-flick runs, N m^2 (default: the shipped table's)",
    )
    p.add_argument(
        "--criterion",
        choices=("dynamic", "euler"),
        default=None,
        help="criterion that draws the labels (default: the shipped table's, dynamic)",
    )
    p.add_argument(
        "--noise",
        type=float,
        default=None,
        help="label flip rate in [0, 0.5) (default: the shipped table's)",
    )
    p.add_argument(
        "--load-error",
        type=float,
        default=None,
        help="logistic scale of the margin noise; a run flicks with probability "
        "1/(1+exp(-margin/E)) (default: the shipped table's)",
    )
    p.add_argument(
        "--n-runs",
        type=int,
        default=None,
        help="number of runs, half pre-flick (default: the shipped table's)",
    )
    p.add_argument(
        "--seed", type=int, default=None, help="random seed (default: the shipped table's)"
    )
    p.add_argument(
        "--loads",
        choices=("rft", "stokes"),
        default=None,
        help="hook-load model of the labels: 1D (rft, fast; the shipped table's) or Stokeslets",
    )
    p.add_argument(
        "--check",
        action="store_true",
        help="compare the default output with the shipped file; exit 1 if different",
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from .. import fit, runs

    given = dict(
        ei_u=args.ei_u,
        ei_w=args.ei_w,
        criterion=args.criterion,
        noise=args.noise,
        load_error=args.load_error,
        n_runs=args.n_runs,
        seed=args.seed,
        loads=args.loads,
    )
    kw = {k: v for k, v in given.items() if v is not None}  # the others: fit.SHIPPED
    if args.check:
        text = fit.synthetic_csv_text()
        shipped = runs.synthetic_csv_path()
        same = shipped.read_bytes() == text.encode()
        print(f"{shipped}: {'identical to' if same else 'DIFFERS from'} the generator output")
        return 0 if same else 1
    text = fit.synthetic_csv_text(**kw)
    args.out.write_text(text, encoding="utf-8", newline="")
    n = text.count("\n") - sum(1 for line in text.splitlines() if line.startswith("#")) - 1
    n_flick = sum(1 for line in text.splitlines() if line.endswith(",yes"))
    print(f"wrote {args.out} ({n} SYNTHETIC runs, {n_flick} ending in a flick)", file=sys.stdout)
    return 0
