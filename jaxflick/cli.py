"""The `jaxflick` command line: `jaxflick reproduce` and one sub-command per capability."""

from __future__ import annotations

import argparse
import importlib
import sys

# Each module registers one sub-command (see jaxflick/commands).
_COMMANDS = (
    "jaxflick.commands.reproduce",
    "jaxflick.commands.loads",
    "jaxflick.commands.synth",
    "jaxflick.commands.fit",
    "jaxflick.commands.stability",
    "jaxflick.commands.flex",
    "jaxflick.commands.flick",
    "jaxflick.commands.cache",
    "jaxflick.commands.sweep",
)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    parser = argparse.ArgumentParser(
        prog="jaxflick",
        description="Differentiable models of the hook/flagellum instability behind bacterial "
        "flicks (Vibrio alginolyticus).",
    )
    parser.add_argument("--version", action="version", version=f"jaxflick {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except ValueError as err:
        print(f"jaxflick {args.command}: error: {err}", file=sys.stderr)
        return 2
    except OSError as err:  # a file that cannot be written or read: say which, keep the rest
        print(f"jaxflick {args.command}: error: {err.strerror or err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
