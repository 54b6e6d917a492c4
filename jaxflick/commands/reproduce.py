"""`jaxflick reproduce`: write every figure and summary.json."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "reproduce",
        help="reproduce the paper's figures and numbers into a folder",
        description=(
            "Run the whole pipeline (hook, hydrodynamics, stability, flexible flagellum, runs) "
            "and write the figures as PNG plus summary.json into --out. Finished stages are "
            "re-used on a second call; --force redoes them."
        ),
    )
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (results)")
    p.add_argument("--quick", action="store_true", help="small, fast sizes (minutes)")
    p.add_argument("--force", action="store_true", help="recompute finished stages")
    p.add_argument("--stages", nargs="+", metavar="NAME", help="run only these stages")
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from ..reproduce import reproduce

    summary = reproduce(args.out, quick=args.quick, force=args.force, stages=args.stages)
    print(f"wrote {args.out / 'summary.json'} ({len(summary['stages'])} stages)")
    return 0
