"""Persistent compilation cache: the same command in a cold and in a warm new process.

Each command runs three times as its own process, all sharing one warm array cache (so the
resistance matrices and runs are not recomputed and only compilation differs): with the
compilation cache disabled, then with an empty compilation cache (cold: compiles and stores),
then again (warm: loads the compiled code). Wall time of each process, and cold / warm; and
where a process's time goes, from JAX's own monitoring events recorded in it: XLA compilation
(`backend_compile_duration`), lowering to MLIR (`jaxpr_to_mlir_module_duration`), tracing
(`jaxpr_trace_duration`, summed over every traced function, so a function traced inside
another counts in both) and the compile time the cache reports as saved.

Usage: python benchmarks/compilation.py [--quick | --commands stability flick]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

COMMANDS = {
    "stability": ["stability", "--no-sensitivities"],
    "flick": [
        "flick",
        "--k-h",
        "1",
        "--duration",
        "0.1",
        "--frames",
        "3",
        "--resolution",
        "quick",
        "--no-cache",
    ],
}


EVENTS = {
    "/jax/core/compile/backend_compile_duration": "compile",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower",
    "/jax/core/compile/jaxpr_trace_duration": "trace",
    "/jax/compilation_cache/compile_time_saved_sec": "saved",
}


def _child(cli_args) -> None:
    """Run the CLI in this process, summing JAX's duration events into $BREAKDOWN_JSON."""
    import jax

    totals = dict.fromkeys(EVENTS.values(), 0.0)

    def listen(event, duration, **_):
        if event in EVENTS:
            totals[EVENTS[event]] += duration

    jax.monitoring.register_event_duration_secs_listener(listen)
    from jaxflick import cli

    code = cli.main(cli_args)
    Path(os.environ["BREAKDOWN_JSON"]).write_text(json.dumps(totals))
    sys.exit(code)


def _run(args, env) -> tuple[float, dict]:
    out = Path(env["JAXFLICK_CACHE"]).parent / "breakdown.json"
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, __file__, "--child", *args],
        env=dict(env, BREAKDOWN_JSON=str(out)),
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0, json.loads(out.read_text())


def _parts(b) -> str:
    return f"{b['compile']:.1f} / {b['lower']:.1f} / {b['trace']:.1f}"


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        return _child(sys.argv[2:])
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="the stability command only")
    parser.add_argument("--commands", nargs="+", choices=list(COMMANDS), help="these only")
    args = parser.parse_args()
    names = args.commands or (["stability"] if args.quick else list(COMMANDS))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = dict(os.environ, JAXFLICK_CACHE=str(Path(tmp) / "arrays"))
        base.pop("JAX_COMPILATION_CACHE_DIR", None)
        for name in names:
            cmd = COMMANDS[name]
            off_env = dict(base, JAXFLICK_COMPILATION_CACHE="off")
            _run(cmd, off_env)  # warms the array cache
            off, b_off = _run(cmd, off_env)
            env = dict(base, JAXFLICK_COMPILATION_CACHE=str(Path(tmp) / f"xla-{name}"))
            cold, b_cold = _run(cmd, env)
            warm, b_warm = _run(cmd, env)
            rows.append((name, off, cold, warm, b_off, b_cold, b_warm))
            print(
                f"{name}: disabled {off:.1f} s, cold {cold:.1f} s, warm {warm:.1f} s, "
                f"cold / warm {cold / warm:.2f}x; compile / lower / trace (s): disabled "
                f"{_parts(b_off)}, cold {_parts(b_cold)}, warm {_parts(b_warm)}",
                flush=True,
            )
    opts = "" if args.commands is None else " --commands " + " ".join(names)
    lines = [
        "# Persistent compilation cache",
        "",
        f"`python benchmarks/compilation.py{opts}`: each command as a new process with the array "
        "cache warm (only compilation differs); 2 shared CPU cores, load average "
        f"{os.getloadavg()[0]:.1f} at the end.",
        "",
        "| command | cache disabled (s) | cold cache (s) | warm cache (s) | cold / warm |",
        "|---|---|---|---|---|",
    ]
    for name, off, cold, warm, *_ in rows:
        lines.append(
            f"| `jaxflick {' '.join(COMMANDS[name])}` | {off:.1f} | {cold:.1f} | "
            f"{warm:.1f} | {cold / warm:.2f}x |"
        )
    lines += [
        "",
        "Where each process's time goes (JAX's monitoring events, module doc): XLA compile / "
        "lowering to MLIR / tracing (summed over nested traces), seconds; and the compile time "
        "the warm cache reports as saved.",
        "",
        "| command | disabled | cold | warm | saved (warm) |",
        "|---|---|---|---|---|",
    ]
    for name, _, _, _, b_off, b_cold, b_warm in rows:
        lines.append(
            f"| `{name}` | {_parts(b_off)} | {_parts(b_cold)} | {_parts(b_warm)} | "
            f"{b_warm['saved']:.1f} |"
        )
    # a run of some commands only keeps the others' results: its own file
    name = "results_compilation" + ("" if args.commands is None else "_" + "_".join(names))
    (HERE / f"{name}.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {HERE / name}.md")


if __name__ == "__main__":
    main()
