"""`jaxflick synth`: regenerate the SYNTHETIC stand-in run table (jaxflick/data)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers):
    p = subparsers.add_parser(
        "synth",
        help="regenerate the synthetic stand-in run table (CSV; not measurements)",
        description=(
            "Write the SYNTHETIC stand-in for the per-run data of Son, Guasto & Stocker (2013) "
            "as CSV: body sizes drawn from paper Table I, speeds uniform in 25-110 um/s, with a "
            "fixed seed (jaxflick.runs.synthetic_runs). With the default seed and sizes the "
            "output is byte-for-byte the shipped jaxflick/data/synthetic_runs.csv; --check "
            "compares instead of writing. The file says 'synthetic' in its header."
        ),
    )
    p.add_argument(
        "--out",
        type=Path,
        default=Path("synthetic_runs.csv"),
        help="output CSV path (default synthetic_runs.csv)",
    )
    p.add_argument("--seed", type=int, default=None, help="random seed (default 2013)")
    p.add_argument("--n-pre", type=int, default=None, help="pre-flick runs (default 12)")
    p.add_argument("--n-post", type=int, default=None, help="post-flick runs (default 12)")
    p.add_argument(
        "--check",
        action="store_true",
        help="compare the default output with the shipped file; exit 1 if different",
    )
    p.set_defaults(func=_main)


def _main(args: argparse.Namespace) -> int:
    from .. import runs

    kw = {
        k: v
        for k, v in (("seed", args.seed), ("n_pre", args.n_pre), ("n_post", args.n_post))
        if v is not None
    }
    text = runs.synthetic_csv_text(**kw)
    if args.check:
        shipped = runs.synthetic_csv_path()
        same = shipped.read_bytes() == text.encode()
        print(f"{shipped}: {'identical to' if same else 'DIFFERS from'} the generator output")
        return 0 if same else 1
    args.out.write_text(text, encoding="utf-8", newline="")
    n = text.count("\n") - sum(1 for line in text.splitlines() if line.startswith("#")) - 1
    print(f"wrote {args.out} ({n} SYNTHETIC runs)", file=sys.stdout)
    return 0
