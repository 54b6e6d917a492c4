"""`jaxflick reproduce`: write every figure and summary.json."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper's figures and numbers into a folder",
        description=(
            "Run the pipeline (hook, hydrodynamics, stability, flexible flagellum, runs; the "
            "coupled-swimmer flick stage, about an hour, only when named: --stages ... flick) "
            "and write the figures as PNG plus summary.json (results only, the same for the "
            "same inputs and code), timings.json and report.md into --out. Finished stages are "
            "re-used on a second call with the same code; --force redoes them. --quick runs "
            "every stage with the same models at coarse resolutions (minutes)."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (results)")
    p.add_argument(
        "--quick", action="store_true", help="the same models at coarse resolutions (minutes)"
    )
    p.add_argument("--force", action="store_true", help="recompute finished stages")
    p.add_argument(
        "--stages",
        nargs="+",
        metavar="NAME",
        help="run only these stages: hook hydrodynamics stability flexible runs flick",
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    summary = reproduce(args.out, quick=args.quick, force=args.force, stages=args.stages)
    print(f"wrote {args.out / 'summary.json'} ({len(summary['stages'])} stages)")
    return 0
