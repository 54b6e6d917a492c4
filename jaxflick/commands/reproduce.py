"""`jaxflick reproduce`: write every figure and summary.json."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

#: stages run at once by default: one worker process per core, at most two (each stage's
#: large linear algebra already uses the cores it finds)
DEFAULT_JOBS = max(1, min(2, os.cpu_count() or 1))


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"--jobs {text!r} is invalid: it must be an integer >= 1")
    return value


def register(subparsers):
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper's figures and numbers into a folder",
        description=(
            "Run the pipeline (hook, hydrodynamics, stability, flexible flagellum, runs; the "
            "coupled-swimmer flick stage, about half an hour, only when named: --stages ... flick; "
            "the coupled model's Floquet onset at two resolutions, hours (15-20 min with "
            "--quick), only when named, also with --quick: --stages flick-floquet) "
            "and write the figures as PNG plus summary.json (results only, the same for the "
            "same inputs and code), timings.json and report.md into --out. Finished stages are "
            "re-used on a second call with the same code; --force redoes them. --quick runs "
            "every stage with the same models at coarse resolutions (minutes). The stages run "
            "in --jobs worker processes at once."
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
        help="run only these stages: hook hydrodynamics stability flexible runs flick "
        "flick-floquet",
    )
    p.add_argument(
        "--jobs",
        type=_jobs,
        default=DEFAULT_JOBS,
        help=f"stages run at once, each in its own process (default {DEFAULT_JOBS}; 1: in turn)",
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    summary = reproduce(
        args.out, quick=args.quick, force=args.force, stages=args.stages, jobs=args.jobs
    )
    print(f"wrote {args.out / 'summary.json'} ({len(summary['stages'])} stages)")
    return 0
