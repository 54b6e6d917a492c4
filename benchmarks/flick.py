"""Benchmark of jaxflick.flick (body + flexible hook + flexible flagellum, full interaction).

    python benchmarks/flick.py [--quick] [--window 1e-3]

1. The coupled hydrodynamic matrices (`hydro_matrices`: rod-rod and rod-body kernels with
   segment spreading, the body Schur complement) in JAX (jit) against a plain NumPy
   implementation of the same computation, run in the same process: ratio of run times;
   compile time reported separately; the two results agree to round-off (checked).
2. Time integration: wall time per simulated millisecond at the default resolution
   (hook 20, flagellum 30, body 200 points) for k_H = 1 (stable run), compile time (first
   call over a tiny window) separately; the 50 ms projection against the issue's aim (30
   minutes on 2 cores) and the peak memory (ru_maxrss) against 24 GB.
Writes benchmarks/results_flick.md.
"""

from __future__ import annotations

import os

for _v in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):
    os.environ.setdefault(_v, "1")

import argparse  # noqa: E402
import resource  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import equinox as eqx  # noqa: E402
import jax  # noqa: E402
import numpy as np  # noqa: E402

import jaxflick  # noqa: E402, F401
from jaxflick import flick as F  # noqa: E402
from jaxflick.flick._model import sub_points  # noqa: E402

HERE = Path(__file__).resolve().parent


def _np_pair_blocks(xa, ea, xb, eb, with_torque_source):
    """NumPy regularized Stokeslet / rotlet / dipole blocks (Cortez 2005; Olson et al. 2013)."""
    d = xa[:, None, :] - xb[None, :, :]
    e2 = 0.5 * (ea[:, None] ** 2 + eb[None, :] ** 2)
    r2 = np.sum(d * d, -1)
    dd = r2 + e2
    s = np.sqrt(dd)
    h1 = (r2 + 2 * e2) / (8 * np.pi * dd * s)
    h2 = 1 / (8 * np.pi * dd * s)
    eye = np.eye(3)
    st = h1[..., None, None] * eye + h2[..., None, None] * d[..., :, None] * d[..., None, :]
    q = (2 * r2 + 5 * e2) / (8 * np.pi * dd**2 * s)
    cx = np.zeros(d.shape + (3,))
    cx[..., 0, 1], cx[..., 0, 2] = -d[..., 2], d[..., 1]
    cx[..., 1, 0], cx[..., 1, 2] = d[..., 2], -d[..., 0]
    cx[..., 2, 0], cx[..., 2, 1] = -d[..., 1], d[..., 0]
    rot = -0.5 * q[..., None, None] * cx
    if not with_torque_source:
        return np.concatenate([st, rot], -2)  # (na, nb, 6, 3)
    d72 = dd**3 * s
    d1 = (10 * e2**2 - 7 * e2 * r2 - 2 * r2**2) / (8 * np.pi * d72)
    d2 = (21 * e2 + 6 * r2) / (8 * np.pi * d72)
    dip = 0.25 * (
        d1[..., None, None] * eye + d2[..., None, None] * d[..., :, None] * d[..., None, :]
    )
    top = np.concatenate([st, rot], -1)
    bot = np.concatenate([rot, dip], -1)
    return np.concatenate([top, bot], -2)  # (na, nb, 6, 6)


def numpy_hydro(model, x):
    """The same G, M_eff, R_b as `hydro_matrices`, in NumPy."""
    mu = float(model.viscosity)
    sub = np.asarray(sub_points(x, model.rod.ds, model.n_sub))
    n, q = sub.shape[:2]
    pts = sub.reshape(-1, 3)
    ep = np.repeat(np.asarray(model.node_eps), q)
    rr = _np_pair_blocks(pts, ep, pts, ep, True).reshape(n, q, n, q, 6, 6).mean((1, 3))
    a_rr = rr.transpose(0, 2, 1, 3).reshape(6 * n, 6 * n) / mu
    bp, be = np.asarray(model.body_points), np.asarray(model.body_eps)
    rb = _np_pair_blocks(pts, ep, bp, be, False).reshape(n, q, bp.shape[0], 6, 3).mean(1)
    a_rb = rb.transpose(0, 2, 1, 3).reshape(6 * n, 3 * bp.shape[0]) / mu
    k = np.zeros((bp.shape[0], 3, 6))
    k[:, :, :3] = np.eye(3)
    k[:, 0, 4], k[:, 0, 5] = bp[:, 2], -bp[:, 1]
    k[:, 1, 3], k[:, 1, 5] = -bp[:, 2], bp[:, 0]
    k[:, 2, 3], k[:, 2, 4] = bp[:, 1], -bp[:, 0]
    k = k.reshape(-1, 6)
    binv = np.asarray(model.body_inverse)
    c = binv @ a_rb.T
    return a_rb @ (binv @ k), a_rr - a_rb @ c, k.T @ binv @ k


def bench_matrices(model, reps):
    x = model.rod.x_ref
    f = eqx.filter_jit(F.hydro_matrices)
    t = time.perf_counter()
    jax.block_until_ready(f(model, x))
    first = time.perf_counter() - t
    t = time.perf_counter()
    for _ in range(reps):
        out = jax.block_until_ready(f(model, x))
    t_jax = (time.perf_counter() - t) / reps
    t = time.perf_counter()
    for _ in range(reps):
        ref = numpy_hydro(model, x)
    t_np = (time.perf_counter() - t) / reps
    err = max(
        float(np.max(np.abs(np.asarray(a) - b)) / np.max(np.abs(b)))
        for a, b in zip((out.g, out.m_eff, out.r_body), ref)
    )
    return dict(compile=first - t_jax, jax=t_jax, numpy=t_np, err=err)


def bench_run(model, window, n_save):
    ts = np.linspace(0.0, window, n_save)
    t = time.perf_counter()
    F.simulate(model, ts[:2] * 1e-3, chunk=1)  # same compiled program, negligible window
    compile_t = time.perf_counter() - t
    sol = F.simulate(model, ts, chunk=1)
    return dict(compile=compile_t, wall=sol.wall_time, steps=sol.num_steps, window=window)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="quick resolution, short window")
    ap.add_argument("--window", type=float, default=None, help="simulated time (s)")
    args = ap.parse_args()
    res = F.RESOLUTIONS["quick" if args.quick else "default"]
    window = args.window or (2e-4 if args.quick else 1e-3)
    k_h, torque = 1.0, 2000e-21
    model = F.flick_swimmer(
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
        motor_torque=torque,
        hook_stiffness=F.ConstantStiffness(k_h * torque * 1e-7),
    )
    load = os.getloadavg()[0]
    mb = bench_matrices(model, 3 if args.quick else 10)
    print("matrices", mb, flush=True)
    rb = bench_run(model, window, 3 if args.quick else 6)
    print("run", rb, flush=True)
    per_ms = rb["wall"] / (1e3 * window)
    rss_gb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    lines = [
        "# Flick simulation (`jaxflick.flick`) benchmark",
        "",
        f"`python benchmarks/flick.py{' --quick' if args.quick else ''}`, 2 CPU cores, float64,"
        f" single-threaded OpenBLAS, load average {load:.1f} at the start. Resolution: hook "
        f"{res[0]}, flagellum {res[1]} segments, body {res[2]} points; k_H = {k_h}, motor "
        f"torque {torque * 1e21:.0f} pN nm (stable forward run).",
        "",
        "| computation | JAX | NumPy baseline | NumPy / JAX | compile (s) |",
        "|---|---|---|---|---|",
        f"| coupled hydrodynamic matrices (Schur complement), one evaluation | "
        f"{1e3 * mb['jax']:.1f} ms | {1e3 * mb['numpy']:.1f} ms | "
        f"{mb['numpy'] / mb['jax']:.1f}x | {mb['compile']:.1f} |",
        "",
        f"JAX and NumPy matrices agree to {mb['err']:.1e} (max relative).",
        "",
        "| time integration | value |",
        "|---|---|",
        f"| compile (s) | {rb['compile']:.1f} |",
        f"| simulated window | {1e3 * window:.2f} ms, {rb['steps']} steps |",
        f"| wall per simulated ms | {per_ms:.1f} s |",
        f"| 50 ms projected | {50 * per_ms / 60:.1f} min (aim: 30 min) |",
        f"| peak memory (ru_maxrss) | {rss_gb:.2f} GB (aim: 24 GB) |",
        "",
        "The projection assumes the step count per millisecond of this stable run; a flick "
        "(large deflection) takes smaller steps.",
    ]
    name = "results_flick_quick.md" if args.quick else "results_flick.md"
    (HERE / name).write_text("\n".join(lines) + "\n")
    print(f"wrote {HERE / name}")


if __name__ == "__main__":
    main()
