"""Benchmark: rigid-flagellum swimmer dynamics and k_H* (jaxflick.swim / jaxflick.stability).

Rows (each against the same computation with SciPy solve_ivp + NumPy in this process):
1. one return-map evaluation (one revolution, after compilation);
2. a vmapped 64-value k_H sweep of time evolution (`--quick`: 16 values, fewer revolutions);
3. `critical_kh` end to end including compilation (baseline: the same bracket + Newton with
   the derivative of the spectral radius by central differences and fixed points by Newton
   with finite-difference Jacobians, all on solve_ivp).

The matrices are the closed-form spheroid + RFT helix (no Stokeslet solve in the timing) and
the tangent linear hook (no hook fit), so both sides integrate the same ODE. Usage:
`python benchmarks/swim.py [--quick]`; writes benchmarks/results_swim.md.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from scipy.integrate import solve_ivp

from jaxflick import stability as st
from jaxflick import swim
from jaxflick.stability._critical import _scan_grid
from jaxflick.swim import _simulate as swim_simulate

# ------------------------------------------------------------------ NumPy/SciPy reference


class NumpySwimmer:
    """Same nondimensional model as jaxflick.swim (tangent linear hook), in NumPy."""

    def __init__(self, sw: swim.Swimmer, k_h: float):
        Rc, Rf, tau = sw._scaled()
        self.Rc, self.Rf, self.tau = np.asarray(Rc), np.asarray(Rf), float(tau)
        self.sgn = float(np.sign(sw.hook_torque_x))
        self.set_k(k_h)

    def set_k(self, k_h):
        self.a_th = 2 * np.sin(0.5 / k_h)
        self.b_ph = 0.5 / k_h

    @staticmethod
    def qmat(q):
        w, x, y, z = q
        s = 2.0 / (q @ q)
        return np.array(
            [
                [1 - s * (y * y + z * z), s * (x * y - w * z), s * (x * z + w * y)],
                [s * (x * y + w * z), 1 - s * (x * x + z * z), s * (y * z - w * x)],
                [s * (x * z - w * y), s * (y * z + w * x), 1 - s * (x * x + y * y)],
            ]
        )

    @staticmethod
    def qmul(a, b):
        return np.concatenate(
            [[a[0] * b[0] - a[1:] @ b[1:]], a[0] * b[1:] + b[0] * a[1:] + np.cross(a[1:], b[1:])]
        )

    def omega(self, q):
        Q = self.qmat(q)
        r = Q[:, 0]
        xr = np.array([0.0, -r[2], r[1]])
        s = np.linalg.norm(xr)
        th = np.arctan2(s, r[0])
        ratio = 1.0 if s < 1e-12 else th / s
        phi = self.sgn * self.b_ph
        c, sn = np.cos(-phi), np.sin(-phi)
        rot = np.array([[1, 0, 0], [0, c, -sn], [0, sn, c]])
        Mc = np.array([self.sgn, 0, 0]) + rot @ (xr * ratio / self.a_th)
        Z, I3 = np.zeros((3, 3)), np.eye(3)
        QQ = np.block([[Q, Z], [Z, Q]])
        Rfb = QQ @ self.Rf @ QQ.T
        Rc = self.Rc
        A = np.block(
            [
                [Rc[:3, :3], Rc[:3, 3:], Z, -I3],
                [Rc[3:, :3], Rc[3:, 3:], Z, Z],
                [Rfb[:3, :3], Z, Rfb[:3, 3:], I3],
                [Rfb[3:, :3], Z, Rfb[3:, 3:], Z],
            ]
        )
        x = np.linalg.solve(A, np.concatenate([np.zeros(3), Mc, np.zeros(3), -Mc]))
        return x[6:9] - x[3:6]

    def f_time(self, t, q):
        om = self.omega(q)
        return 0.5 * self.qmul(np.concatenate([[0.0], om]), q)

    def f_gamma(self, g, y):
        q = y[:4]
        om = self.omega(q)
        u = self.qmat(q)[:, 1]
        du = np.cross(om, u)
        gdot = (u[1] * du[2] - u[2] * du[1]) / (u[1] ** 2 + u[2] ** 2)
        return np.concatenate([0.5 * self.qmul(np.concatenate([[0.0], om]), q) / gdot, [1 / gdot]])

    def section_q(self, c):
        return np.asarray(st.section_orientation(jnp.asarray(c)))

    def return_map(self, c, rtol=1e-10, atol=1e-12):
        y0 = np.concatenate([self.section_q(c), [0.0]])
        sol = solve_ivp(self.f_gamma, (0, 2 * np.pi), y0, method="DOP853", rtol=rtol, atol=atol)
        return self.qmat(sol.y[:4, -1])[1:, 0]

    def fixed_point(self, c0=np.array([1e-7, 0.0]), h=1e-7):
        c = c0.copy()
        for _ in range(10):
            F = self.return_map(c) - c
            J = np.empty((2, 2))
            for j in range(2):
                e = np.zeros(2)
                e[j] = h
                J[:, j] = (self.return_map(c + e) - self.return_map(c - e)) / (2 * h)
            dc = np.linalg.solve(J - np.eye(2), -F)
            c = c + dc
            if np.max(np.abs(dc)) < 1e-11:
                break
        return c, J

    def rho(self, k, h=1e-6):
        self.set_k(k)
        c, _ = self.fixed_point()
        J = np.empty((2, 2))
        for j in range(2):
            e = np.zeros(2)
            e[j] = h
            J[:, j] = (self.return_map(c + e) - self.return_map(c - e)) / (2 * h)
        return float(np.max(np.abs(np.linalg.eigvals(J)))) - 1

    def critical(self, grid):
        g_prev, k_prev = None, None
        for k in grid:
            g = self.rho(k)
            if g > 0 and k_prev is not None:
                break
            g_prev, k_prev = g, k
        w = g_prev / (g_prev - g)
        k = np.exp(np.log(k_prev) + w * (np.log(k) - np.log(k_prev)))
        for _ in range(20):
            g = self.rho(k)
            dk = 1e-5 * k
            dg = (self.rho(k + dk) - self.rho(k - dk)) / (2 * dk)
            step = g / dg
            k -= step
            if abs(step) < 1e-9 * k:
                break
        return k

    def simulate(self, k, t1, n):
        self.set_k(k)
        ts = np.linspace(0, t1, n)
        sol = solve_ivp(
            self.f_time,
            (0, t1),
            np.array([1.0, 0, 0, 0]),
            method="DOP853",
            t_eval=ts,
            rtol=1e-8,
            atol=1e-9,
        )
        return sol.y


def _timeit(f, repeat):
    best = np.inf
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes")
    args = ap.parse_args()
    import sys

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from _standins import helix_rft_resistance, spheroid_pole_resistance

    Rf, tip, _ = helix_rft_resistance()
    sw = swim.Swimmer(spheroid_pole_resistance(), Rf, tip, hook_model=swim.LinearHook("tangent"))
    ref = NumpySwimmer(sw, 0.7)
    rows = []
    c = jnp.array([1e-3, 2e-3])

    # 1. one revolution
    t0 = time.perf_counter()
    st.return_map(sw, 0.7, c)[0].block_until_ready()
    comp = time.perf_counter() - t0
    tj = _timeit(lambda: st.return_map(sw, 0.7, c)[0].block_until_ready(), 20)
    tn = _timeit(lambda: ref.return_map(np.asarray(c)), 3)
    err = np.max(np.abs(np.asarray(st.return_map(sw, 0.7, c)[0]) - ref.return_map(np.asarray(c))))
    rows.append(("one revolution (return map)", comp, tj, tn, f"max diff {err:.1e}"))

    # 2. vmapped sweep
    n_k, n_rev = (16, 20.0) if args.quick else (64, 50.0)
    ks = jnp.linspace(0.3, 1.0, n_k)
    run = jax.jit(
        jax.vmap(
            lambda k: (
                swim.simulate(sw, k, n_rev, samples_per_revolution=8, rtol=1e-8, atol=1e-9).theta
            )
        )
    )
    t0 = time.perf_counter()
    run(ks).block_until_ready()
    comp = time.perf_counter() - t0
    tj = _timeit(lambda: run(ks).block_until_ready(), 2)
    T = float(swim_simulate._aligned_revolution(sw, *sw._scaled()[:2]))
    n_base = 4 if args.quick else 8  # SciPy runs timed on a subset, scaled to n_k
    t0 = time.perf_counter()
    for k in np.asarray(ks[:n_base]):
        ref.simulate(float(k), n_rev * T, int(n_rev * 8) + 1)
    tn = (time.perf_counter() - t0) * n_k / n_base
    rows.append(
        (
            f"vmapped sweep, {n_k} k_H x {n_rev:.0f} rev",
            comp,
            tj,
            tn,
            f"SciPy timed on {n_base} runs x {n_k / n_base:.0f}",
        )
    )

    # 3. critical_kh incl. compile
    t0 = time.perf_counter()
    res = st.critical_kh(sw)
    res.k_h.block_until_ready()
    tj_total = time.perf_counter() - t0
    tj_warm = _timeit(lambda: st.critical_kh(sw).k_h.block_until_ready(), 1)
    grid = np.asarray(_scan_grid((0.25, 2.0), 10))
    t0 = time.perf_counter()
    k_np = ref.critical(grid)
    tn = time.perf_counter() - t0
    rows.append(
        (
            "critical_kh (end to end)",
            tj_total - tj_warm,
            tj_warm,
            tn,
            f"k* jax {float(res.k_h):.6f} vs scipy {k_np:.6f}; total incl. compile "
            f"{tj_total:.1f} s",
        )
    )

    lines = [
        "# benchmarks/swim.py results",
        "",
        f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs "
        f"(shared); JAX {jax.__version__}, float64, CPU. "
        f"Mode: {'quick' if args.quick else 'full'}.",
        "Closed-form spheroid + RFT matrices, tangent linear hook; JAX: diffrax Tsit5 "
        "(fixed 32 steps in the spin phase for the map, adaptive rtol 1e-8 for the sweep); "
        "baseline: SciPy solve_ivp DOP853 (rtol 1e-10 map, 1e-8 sweep) + NumPy.",
        "",
        "| computation | JAX compile (s) | JAX run (s) | SciPy/NumPy (s) | speed-up | note |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, comp, tj, tn, note in rows:
        lines.append(f"| {name} | {comp:.2f} | {tj:.4g} | {tn:.4g} | {tn / tj:.1f}x | {note} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if not args.quick:
        (Path(__file__).parent / "results_swim.md").write_text(text)


if __name__ == "__main__":
    main()
