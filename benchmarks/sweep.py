"""Benchmark: a sharded k_H* sweep over 32 cell geometries on 1 vs 2 host (CPU) devices, and
on 2 processes of 1 device each (the multi-host path, `jax.distributed` on this machine).

    python benchmarks/sweep.py [--quick] [--out benchmarks/results_sweep.md]

Each configuration runs in its own process(es) (the device count is fixed when JAX starts:
`XLA_FLAGS=--xla_force_host_platform_device_count=N`), one after the other, same settings:
`jaxflick.sweep.sweep("kh_star", ...)` over 8 body lengths x 4 body widths (closed-form
spheroid + resistive-force matrices, tangent hook, the package's default scan and steps), all
32 points in one chunk. Per process: the first call (compile + run), then the best of
`--repeat` warm calls (run only; the compiled program is reused); compile = first - warm.
Memory per chunk: XLA's memory analysis of the compiled chunk program (arguments, outputs,
temporaries of the partitioned program, i.e. per device) and the process's peak RSS. CPU
use: the process's CPU time over wall time in the warm calls (1.0: one core busy). In the
2-process configuration both processes run the sweep at once, each on its own half of every
chunk, gathered with gloo; process 0's numbers are reported. The bound of a perfect 2-way
split: the two halves of the grid, each alone on one device. Results are compared point by
point with the 1-device run. --quick: 8 geometries, one warm repeat.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OPTIONS = {"body_model": "spheroid", "flagellum_model": "rft", "hook_model": "tangent"}


def _halves(n_geo: int, repeat: int) -> dict:
    """The two halves of the grid (the blocks a 2-way split computes), each alone on one
    device, one after the other in this process (same shapes: one compilation)."""
    from jaxflick import sweep as sw

    pts = _points(n_geo)
    kw = dict(options=OPTIONS, chunk_size=pts.n // 2, progress=False)
    half = [
        sw.table({k: v[i * pts.n // 2 : (i + 1) * pts.n // 2] for k, v in pts.columns.items()})
        for i in (0, 1)
    ]
    sw.sweep("kh_star", half[0], **kw)  # compile
    warm = []
    for h in half:
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            sw.sweep("kh_star", h, **kw)
            times.append(time.perf_counter() - t0)
        warm.append(min(times))
    return {"halves_warm_s": warm, "peak_rss_mb": _rss_mb()}


def _rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _points(n_geo: int):
    import numpy as np

    from jaxflick import sweep as sw

    nl = 8 if n_geo >= 32 else 4
    return sw.grid(
        body_length=np.linspace(2.4e-6, 4.0e-6, nl),
        body_width=np.linspace(0.9e-6, 1.3e-6, n_geo // nl),
    )


def _worker(n_geo: int, repeat: int, coordinator: str = "", process_id: int = 0) -> dict:
    import tempfile

    import jax
    import numpy as np

    if coordinator:
        from jaxflick.sweep import initialize_distributed

        initialize_distributed(coordinator, num_processes=2, process_id=process_id)

    # A fresh persistent compilation cache: the timed first call compiles from scratch, and
    # the memory analysis below (an ahead-of-time compile of the same program) loads it.
    jax.config.update("jax_compilation_cache_dir", tempfile.mkdtemp(prefix="jf-bench-xla-"))

    from jaxflick import sweep as sw
    from jaxflick.sweep._engine import _local_mesh, _program
    from jaxflick.sweep._quantities import _complete, _options

    pts = _points(n_geo)
    kw = dict(options=OPTIONS, chunk_size=pts.n, progress=False)
    t0 = time.perf_counter()
    first = sw.sweep("kh_star", pts, **kw)
    t_first = time.perf_counter() - t0
    warm, cpu = [], []
    for _ in range(repeat):
        r0 = resource.getrusage(resource.RUSAGE_SELF)
        t0 = time.perf_counter()
        res = sw.sweep("kh_star", pts, **kw)
        warm.append(time.perf_counter() - t0)
        r1 = resource.getrusage(resource.RUSAGE_SELF)
        cpu.append((r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime) / warm[-1])
    assert np.array_equal(res.values["k_h_star"], first.values["k_h_star"], equal_nan=True)
    # XLA's memory analysis of the chunk program (the one the sweep compiled and cached)
    q = sw.QUANTITIES["kh_star"]
    opts = _options(q, OPTIONS)
    mesh = _local_mesh(tuple(jax.devices()))
    cols, _ = _complete(q, pts)
    block = pts.n // jax.process_count()  # this process's block of the one chunk
    rows = np.arange(block * jax.process_index(), block * (jax.process_index() + 1))
    inputs = q.prepare({k: v[rows] for k, v in cols.items()}, opts)
    prog = _program(q, json.dumps(opts, sort_keys=True), mesh)
    t0 = time.perf_counter()
    try:
        mem = prog.lower(inputs).compile().memory_analysis()
        mem_b = {
            k: int(getattr(mem, f"{k}_size_in_bytes", 0) or 0)
            for k in ("argument", "output", "temp", "generated_code")
        }
    except Exception as err:  # memory analysis is backend-dependent
        mem_b = {"argument": -1, "output": -1, "temp": -1, "error": repr(err)}
    t_mem = time.perf_counter() - t0
    return {
        "devices": len(jax.devices()),
        "processes": jax.process_count(),
        "cpu_per_wall": cpu[int(np.argmin(warm))],
        "points": pts.n,
        "first_s": t_first,
        "warm_s": min(warm),
        "warm_all_s": warm,
        "k_h_star": res.values["k_h_star"].tolist(),
        "failed": int((~res.ok).sum()),
        "memory": mem_b,
        "memory_analysis_s": t_mem,
        "peak_rss_mb": _rss_mb(),
    }


def _spawn(n_dev: int, n_geo: int, repeat: int, n_proc: int = 1, halves: bool = False) -> dict:
    """Run the worker with `n_dev` host devices per process in `n_proc` processes at once;
    process 0's result."""
    import socket

    env = dict(os.environ)
    env["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={n_dev}"
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, __file__, "--halves" if halves else "--worker", str(n_geo), str(repeat)]
    if n_proc > 1:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            coordinator = f"127.0.0.1:{s.getsockname()[1]}"
        cmds = [cmd + [coordinator, str(i)] for i in range(n_proc)]
    else:
        cmds = [cmd]
    procs = [
        subprocess.Popen(c, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        for c in cmds
    ]
    outs = [p.communicate() for p in procs]
    for p, (_, err) in zip(procs, outs):
        if p.returncode != 0:
            raise RuntimeError(err)
    return json.loads(outs[0][0].strip().splitlines()[-1])


def main(argv=None):
    if argv is None and len(sys.argv) > 1 and sys.argv[1] == "--halves":
        print(json.dumps(_halves(int(sys.argv[2]), int(sys.argv[3]))))
        return
    if argv is None and len(sys.argv) > 1 and sys.argv[1] == "--worker":
        extra = (sys.argv[4], int(sys.argv[5])) if len(sys.argv) > 5 else ()
        print(json.dumps(_worker(int(sys.argv[2]), int(sys.argv[3]), *extra)))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="8 geometries, one warm repeat")
    ap.add_argument("--repeat", type=int, default=5, help="warm repeats (best is reported)")
    ap.add_argument(
        "--out",
        default=str(Path(__file__).with_name("results_sweep.md")),
        help="markdown file for the results",
    )
    args = ap.parse_args(argv)
    n_geo, repeat = (8, 1) if args.quick else (32, args.repeat)
    load0 = os.getloadavg()
    t0 = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    configs = {  # label: (devices per process, processes)
        "1 process x 1 device": (1, 1),
        "1 process x 2 devices": (2, 1),
        "2 processes x 1 device": (1, 2),
    }
    runs = {}
    for label, (n_dev, n_proc) in configs.items():
        runs[label] = _spawn(n_dev, n_geo, repeat, n_proc)
        print(f"{label}: {runs[label]}", flush=True)
    halves = _spawn(1, n_geo, repeat, halves=True)
    print(f"halves: {halves}", flush=True)
    bound = max(halves["halves_warm_s"])
    load1 = os.getloadavg()
    import numpy as np

    base = runs["1 process x 1 device"]
    k1 = np.array(base["k_h_star"])
    diffs = {
        label: float(np.nanmax(np.abs(np.array(r["k_h_star"]) - k1))) for label, r in runs.items()
    }
    ratio = {label: base["warm_s"] / r["warm_s"] for label, r in runs.items()}
    import jax

    lines = [
        f"## Sharded sweep (`jaxflick.sweep`): k_H* over {n_geo} geometries, 1 vs 2 devices "
        "and 2 processes",
        "",
        f"Command: `python benchmarks/sweep.py{' --quick' if args.quick else ''}`; {t0}; "
        f"machine {platform.machine()}, {os.cpu_count()} CPUs (shared), jax {jax.__version__}, "
        "backend cpu, host devices from `--xla_force_host_platform_device_count`, "
        "single-threaded OpenBLAS. **No GPU was available** for this run, so the GPU "
        "comparison the benchmark asks for is not measured. Load average (1 min) "
        f"{load0[0]:.1f} at the start, {load1[0]:.1f} at the end (other jobs on the 2 cores).",
        "",
        f"Sweep: `kh_star`, {n_geo} points (body length 2.4-4.0 um x width 0.9-1.3 um), "
        "closed-form spheroid + RFT matrices, tangent hook, n_scan 10, n_steps 32, one chunk "
        f"of all points (padded to a multiple of the device count). Each configuration in its "
        "own process(es), one after the other; the 2 processes (the multi-host path: "
        "`jax.distributed` on this machine, gloo) run at once, each computing its half of the "
        "chunk on its own device, gathered once.",
        "",
        "| configuration | first call, compile + run (s) | warm run (s) | compile (s) | "
        "CPU time / wall (warm) | ratio to 1 x 1 (warm) | "
        "XLA memory per device for one chunk: arguments / outputs / temporaries (kB) | "
        "peak RSS (MB) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for label, r in runs.items():
        m = r["memory"]
        lines.append(
            f"| {label} | {r['first_s']:.1f} | {r['warm_s']:.2f} | "
            f"{r['first_s'] - r['warm_s']:.1f} | {r['cpu_per_wall']:.2f} | "
            f"{ratio[label]:.2f}x | {m['argument'] / 1e3:.1f} / "
            f"{m['output'] / 1e3:.2f} / {m['temp'] / 1e3:.1f} | {r['peak_rss_mb']:.0f} |"
        )
    h0, h1 = halves["halves_warm_s"]
    lines += [
        "",
        f"A perfect 2-way split is bounded by the slower half: the first and the second half "
        f"of the grid (the blocks the two devices or processes get), each alone on one device "
        f"in one process, take {h0:.2f} s and {h1:.2f} s warm, so the best ratio a split can "
        f"reach here is {base['warm_s'] / bound:.2f}x (the points differ in cost, and a "
        "vmapped batch's cost is not proportional to its size).",
        "",
        f"Warm-run ratio 1 device / 2 devices in one process: "
        f"**{ratio['1 process x 2 devices']:.2f}x**; 1 device / 2 processes of 1 device: "
        f"**{ratio['2 processes x 1 device']:.2f}x** (aim: >= 1.6x on 2 cores; the bound above: "
        f"{base['warm_s'] / bound:.2f}x). k_H* identical to the 1 x 1 run to "
        + ", ".join(f"{d:.1e} ({lb})" for lb, d in diffs.items() if lb != "1 process x 1 device")
        + " (max abs); failed points: "
        + ", ".join(str(r["failed"]) for r in runs.values())
        + ".",
        "",
        "The ratios compare processes, not calls in one process (a JAX process has a fixed "
        "device count). With other jobs holding the 2 cores, two devices or processes do not "
        "get a core each, which the load average above shows; the warm times are the best of "
        "the repeats. The resistance matrices are computed in `prepare` (one vmapped call "
        "per process, inside the warm time).",
    ]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
