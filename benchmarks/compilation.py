"""Persistent compilation cache: the same command in a cold and in a warm new process.

Each command runs three times as its own process, all sharing one warm array cache (so the
resistance matrices and runs are not recomputed and only compilation differs): with the
compilation cache disabled, then with an empty compilation cache (cold: compiles and stores),
then again (warm: loads the compiled code). Wall time of each process, and cold / warm.

Usage: python benchmarks/compilation.py [--quick]
"""

from __future__ import annotations

import argparse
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


def _run(args, env) -> float:
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "jaxflick.cli", *args],
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    return time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="the stability command only")
    args = parser.parse_args()
    names = ["stability"] if args.quick else list(COMMANDS)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = dict(os.environ, JAXFLICK_CACHE=str(Path(tmp) / "arrays"))
        base.pop("JAX_COMPILATION_CACHE_DIR", None)
        for name in names:
            cmd = COMMANDS[name]
            off = _run(cmd, dict(base, JAXFLICK_COMPILATION_CACHE="off"))  # also warms arrays
            off = _run(cmd, dict(base, JAXFLICK_COMPILATION_CACHE="off"))
            env = dict(base, JAXFLICK_COMPILATION_CACHE=str(Path(tmp) / f"xla-{name}"))
            cold = _run(cmd, env)
            warm = _run(cmd, env)
            rows.append((name, off, cold, warm))
            print(
                f"{name}: disabled {off:.1f} s, cold {cold:.1f} s, warm {warm:.1f} s, "
                f"cold / warm {cold / warm:.2f}x",
                flush=True,
            )
    lines = [
        "# Persistent compilation cache",
        "",
        "`python benchmarks/compilation.py`: each command as a new process with the array "
        "cache warm (only compilation differs); 2 shared CPU cores, load average "
        f"{os.getloadavg()[0]:.1f} at the end.",
        "",
        "| command | cache disabled (s) | cold cache (s) | warm cache (s) | cold / warm |",
        "|---|---|---|---|---|",
    ]
    for name, off, cold, warm in rows:
        lines.append(
            f"| `jaxflick {' '.join(COMMANDS[name])}` | {off:.1f} | {cold:.1f} | "
            f"{warm:.1f} | {cold / warm:.2f}x |"
        )
    (HERE / "results_compilation.md").write_text("\n".join(lines) + "\n")
    print(f"wrote {HERE / 'results_compilation.md'}")


if __name__ == "__main__":
    main()
