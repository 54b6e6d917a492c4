"""Benchmark the regularized-Stokeslet operators.

Run: `python benchmarks/stokes.py [--quick] [--full] [--out benchmarks/results_stokes.md]`.

For N surface points of a sphere (3N unknowns):
* dense assembly: jit-compiled `stokes.assemble` against a straightforward NumPy broadcast
  implementation of the same matrix, run in the same process (ratio NumPy / JAX);
* dense LU factorization rate (GFLOP/s, 2 n^3 / 3 flops for n = 3N; the package's dense
  solve) against the dgemm rate (2 n^3 flops) of NumPy's BLAS measured in the same run;
* peak memory of the compiled assembly + factorization (XLA memory analysis: arguments,
  outputs, temporaries) against the matrix's own size;
* compile time separately from run time (median of repeats after a warm-up);
* `--full`: the blocked matrix-free matvec for N = 8000 and 20000 (time per product, XLA
  temporary memory; the matrix itself would need 28.8 GB at N = 20000).
"""

from __future__ import annotations

import argparse
import platform
import resource
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxflick  # noqa: F401  (float64)
from jaxflick import mesh
from jaxflick.stokes._assembly import _assemble, _matvec


def numpy_assemble(p, eps):
    d = p[:, None, :] - p[None, :, :]
    r2 = np.sum(d**2, -1)
    den = (r2 + eps**2) ** 1.5
    h1 = (r2 + 2 * eps**2) / (8 * np.pi * den)
    h2 = 1 / (8 * np.pi * den)
    g = h1[:, :, None, None] * np.eye(3) + h2[:, :, None, None] * d[..., :, None] * d[..., None, :]
    n = len(p)
    return g.transpose(0, 2, 1, 3).reshape(3 * n, 3 * n)


def timeit(fn, repeats=3):
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        out = fn()
        jax.block_until_ready(out)
        ts.append(time.perf_counter() - t)
    return float(np.median(ts)), out


def dgemm_rate(n=3000):
    a = np.random.default_rng(0).standard_normal((n, n))
    b = a.copy()
    a @ b
    t, _ = timeit(lambda: a @ b, 3)
    return 2 * n**3 / t / 1e9


@jax.jit
def _chol(g):
    # the package's dense path (stokes.solve): LU, LAPACK getrf (2 n^3 / 3 flops)
    return jax.scipy.linalg.lu_factor(g)[0]


@jax.jit
def _assemble_chol(p, e):
    return jax.scipy.linalg.lu_factor(_assemble(p, e))[0]


def dense_row(n):
    pts, _, h = mesh.ellipsoid(1e-6, 1e-6, n)
    e = jnp.full((n,), 0.35 * float(h))
    t0 = time.perf_counter()
    comp = _assemble.lower(pts, e).compile()
    t_comp = time.perf_counter() - t0
    t_jax, g = timeit(lambda: comp(pts, e))
    p_np = np.asarray(pts)
    t_np, g_np = timeit(lambda: numpy_assemble(p_np, 0.35 * float(h)), 2 if n <= 2000 else 1)
    assert np.allclose(np.asarray(g), g_np, rtol=1e-12, atol=1e-12 * np.abs(g_np).max())
    del g_np
    t0 = time.perf_counter()
    cc = _chol.lower(g).compile()
    t_cc = time.perf_counter() - t0
    t_chol, _ = timeit(lambda: cc(g), 2)
    m = 3 * n
    gflops = 2 * m**3 / 3 / t_chol / 1e9
    mem = _assemble_chol.lower(pts, e).compile().memory_analysis()
    peak = mem.argument_size_in_bytes + mem.output_size_in_bytes + mem.temp_size_in_bytes
    mat = m * m * 8
    return {
        "N": n,
        "compile_s": t_comp + t_cc,
        "assemble_s": t_jax,
        "numpy_s": t_np,
        "speedup": t_np / t_jax,
        "chol_s": t_chol,
        "gflops": gflops,
        "peak_over_matrix": peak / mat,
        "matrix_GB": mat / 1e9,
    }


def matfree_row(n, block=256):
    pts, _, h = mesh.ellipsoid(1e-6, 1e-6, n)
    e = jnp.full((n,), 0.35 * float(h))
    f = jnp.ones((n, 3))
    t0 = time.perf_counter()
    comp = _matvec.lower(pts, e, f, block).compile()
    t_comp = time.perf_counter() - t0
    t_mv, _ = timeit(lambda: comp(pts, e, f), 2)
    mem = comp.memory_analysis()
    return {
        "N": n,
        "compile_s": t_comp,
        "matvec_s": t_mv,
        "temp_GB": mem.temp_size_in_bytes / 1e9,
        "matrix_GB": (3 * n) ** 2 * 8 / 1e9,
    }


def gmres_row(n, rtol=1e-8):
    """One rigid-translation solve through lineax GMRES on the matrix-free operator."""
    import lineax as lx

    pts, _, h = mesh.ellipsoid(1e-6, 1e-6, n)
    ell = 0.35 * float(h)
    p, e = pts / ell, jnp.full((n,), 1.0)  # the nondimensional form stokes.solve uses
    b = jnp.tile(jnp.array([1.0, 0.0, 0.0]), n)
    op = lx.FunctionLinearOperator(
        lambda f: _matvec(p, e, f.reshape(n, 3), 256), jax.ShapeDtypeStruct((3 * n,), jnp.float64)
    )
    solver = lx.GMRES(rtol=rtol, atol=rtol, restart=60)

    def solve(b):
        sol = lx.linear_solve(op, b, solver)
        return sol.value, sol.stats["num_steps"]

    t0 = time.perf_counter()
    x, steps = jax.jit(solve)(b)
    jax.block_until_ready(x)
    t = time.perf_counter() - t0
    drag = float(jnp.sum(x[0::3])) * ell * 1e-3  # f = mu ell G~^-1 u, mu = 1e-3, U = 1 m/s
    rel = drag / (6 * np.pi * 1e-3 * 1e-6) - 1
    return {"N": n, "s": t, "steps": int(steps), "rel": rel}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="N = 500, 1000 only")
    ap.add_argument("--full", action="store_true", help="add matrix-free N = 8000, 20000")
    ap.add_argument("--out", default=None, help="write the Markdown table here")
    ap.add_argument("--skip-dense", action="store_true", help="only the matrix-free rows")
    args = ap.parse_args(argv)
    sizes = (500, 1000) if args.quick else (1000, 2000, 4000)
    rate = dgemm_rate(1500 if args.quick else 3000)
    rows = [] if args.skip_dense else [dense_row(n) for n in sizes]
    lines = [
        f"# benchmarks/stokes.py results ({platform.node() or 'machine'}, "
        f"{jax.devices()[0].platform}, jax {jax.__version__}, {time.strftime('%Y-%m-%d')})",
        "",
        f"NumPy dgemm rate measured in the same run: **{rate:.1f} GFLOP/s**.",
        "",
        "| N (3N unknowns) | compile (s) | JAX assembly (s) | NumPy assembly (s) | speed-up | "
        "LU (s) | GFLOP/s | of dgemm | peak mem / matrix | matrix (GB) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['N']} | {r['compile_s']:.2f} | {r['assemble_s']:.3f} | {r['numpy_s']:.3f} | "
            f"{r['speedup']:.1f}x | {r['chol_s']:.2f} | {r['gflops']:.1f} | "
            f"{100 * r['gflops'] / rate:.0f}% | {r['peak_over_matrix']:.2f} | "
            f"{r['matrix_GB']:.3f} |"
        )
    if args.full:
        lines += [
            "",
            "| matrix-free N | compile (s) | matvec (s) | XLA temp (GB) | "
            "dense matrix would be (GB) |",
            "|---|---|---|---|---|",
        ]
        for n in (8000, 20000):
            r = matfree_row(n)
            lines.append(
                f"| {r['N']} | {r['compile_s']:.2f} | {r['matvec_s']:.2f} | "
                f"{r['temp_GB']:.3f} | {r['matrix_GB']:.1f} |"
            )
    lines.append("")
    lines.append(
        f"Process peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6:.2f}"
        " GB (includes the NumPy baseline's temporaries)."
    )
    text = "\n".join(lines)
    print(text)
    if args.out:
        with open(args.out, "a" if args.skip_dense else "w") as fh:
            fh.write(text + "\n")


if __name__ == "__main__":
    main()
