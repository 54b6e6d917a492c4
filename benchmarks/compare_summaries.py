"""Compare two `reproduce` summary.json trees number by number.

Usage: `python benchmarks/compare_summaries.py A.json B.json [--rtol 1e-12] [--atol 0]
[--ignore KEY ...]`.

Walks both JSON trees together and prints every difference: a number with
|a - b| > atol + rtol * max(|a|, |b|), a string or boolean that differs, a key or list entry
present in one tree only, or a type change. Keys whose name contains "wall" or "timing"
(wall-clock times) are skipped, and so are keys named with `--ignore` (e.g. `code_hash`, which
changes with any edit of the package). Exit status 0 when the trees agree, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import sys


def _skipped(key, ignore=()) -> bool:
    k = str(key).lower()
    return "wall" in k or "timing" in k or str(key) in ignore


def compare(a, b, rtol: float, atol: float, path: str = "$", ignore=()) -> list[str]:
    """Differences between JSON values `a` and `b`, one line each (empty when they agree)."""
    out: list[str] = []
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        if a != b or type(a) is not type(b):
            out.append(f"{path}: {a!r} != {b!r}")
        return out
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        fa, fb = float(a), float(b)
        if math.isnan(fa) or math.isnan(fb):
            if not (math.isnan(fa) and math.isnan(fb)):
                out.append(f"{path}: {a!r} != {b!r}")
        elif math.isinf(fa) or math.isinf(fb):
            if fa != fb:
                out.append(f"{path}: {a!r} != {b!r}")
        elif abs(fa - fb) > atol + rtol * max(abs(fa), abs(fb)):
            rel = abs(fa - fb) / max(abs(fa), abs(fb))
            out.append(f"{path}: {a!r} != {b!r} (relative difference {rel:.3e})")
        return out
    if type(a) is not type(b):
        out.append(f"{path}: type {type(a).__name__} != {type(b).__name__}")
        return out
    if isinstance(a, dict):
        for k in sorted(set(a) | set(b), key=str):
            if _skipped(k, ignore):
                continue
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'B' if k not in a else 'A'}")
                continue
            out += compare(a[k], b[k], rtol, atol, f"{path}.{k}", ignore)
        return out
    if isinstance(a, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            out += compare(x, y, rtol, atol, f"{path}[{i}]", ignore)
        return out
    if a != b:
        out.append(f"{path}: {a!r} != {b!r}")
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("a", help="first summary.json")
    p.add_argument("b", help="second summary.json")
    p.add_argument("--rtol", type=float, default=1e-12, help="relative tolerance (default 1e-12)")
    p.add_argument("--atol", type=float, default=0.0, help="absolute tolerance (default 0)")
    p.add_argument("--ignore", action="append", default=[], help="key name to skip (repeatable)")
    args = p.parse_args(argv)
    with open(args.a) as fa, open(args.b) as fb:
        diffs = compare(json.load(fa), json.load(fb), args.rtol, args.atol, ignore=args.ignore)
    for line in diffs:
        print(line)
    print(f"{len(diffs)} difference(s) at rtol = {args.rtol:g}, atol = {args.atol:g}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
