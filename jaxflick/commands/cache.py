"""`jaxflick cache info` / `jaxflick cache clear`: what the on-disk caches hold, and clearing."""

from __future__ import annotations

import argparse


def register(subparsers):
    p = subparsers.add_parser(
        "cache",
        help="show or clear the on-disk caches (arrays and compiled code)",
        description=(
            "The array cache ($JAXFLICK_CACHE, default ~/.cache/jaxflick) holds resistance "
            "matrices, per-run loads and coupled-swimmer runs, keyed by their inputs and a "
            "hash of the package source: entries of other code are stale and never served. "
            "Compiled code lives in $JAXFLICK_COMPILATION_CACHE (default <cache>/xla)."
        ),
    )
    action = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    action.add_parser("info", help="folders, entry counts (stale among them) and sizes")
    clear = action.add_parser("clear", help="delete cached arrays and compiled code")
    clear.add_argument(
        "--stale", action="store_true", help="delete only entries written by other code"
    )
    clear.add_argument("--keep-compiled", action="store_true", help="keep the compiled-code cache")
    p.set_defaults(func=_main)


def _mb(n: int) -> str:
    return f"{n / 1e6:.1f} MB"


def _main(args: argparse.Namespace) -> int:
    from .._cache import cache_clear, cache_info

    if args.action == "clear":
        removed = cache_clear(stale_only=args.stale, compiled=not args.keep_compiled)
        what = "stale " if args.stale else ""
        print(f"removed {removed} {what}cache entries")
    info = cache_info()
    print(
        f"array cache: {info.directory} ({info.entries} entries, {info.stale} stale, "
        f"{_mb(info.bytes)}); code hash {info.code_hash}"
    )
    for name, n in sorted(info.by_name.items()):
        print(f"  {name}: {n}")
    comp = info.compilation_directory
    print(f"compiled code: {comp if comp else 'disabled'} ({_mb(info.compilation_bytes)})")
    return 0
