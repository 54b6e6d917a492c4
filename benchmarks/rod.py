"""Benchmark of jaxflick.rod: wall time per simulated flagellar revolution (ROS2, coupling b),
compile time separately, the explicit forward Euler cost at its stability limit (equal or better
accuracy), coupling (a) mobility cost, and the centreline mobility vs a NumPy baseline.

    python benchmarks/rod.py [--quick]

Explicit Euler is stability bound: dt_E = 1.9 / |lambda_max| (lambda_max from the eigenvalues
of the Jacobian at t = 0); its time per revolution is (time per Euler step) x REV / dt_E, the
step cost measured on a 200-step run. At dt_E Euler's error is far below ROS2's tolerance, so
the ratio is a lower bound on the speed-up at equal accuracy.
"""

from __future__ import annotations

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np

import jaxflick  # noqa: F401
from jaxflick import rod as R
from jaxflick.params import Flagellum
from jaxflick.rod._dynamics import UM, _rhs, _to_body, initial_state

REV = 1e-2
OMEGA = 2 * np.pi / REV


def numpy_mobility(x, eps, mu):
    """Plain NumPy centreline Stokeslet block (the translational part) for the baseline."""
    d = x[:, None, :] - x[None, :, :]
    r2 = (d**2).sum(-1)
    den = (r2 + eps**2) ** 1.5 * 8 * np.pi
    h1 = (r2 + 2 * eps**2) / den
    h2 = 1 / den
    return (
        h1[..., None, None] * np.eye(3) + h2[..., None, None] * d[..., :, None] * d[..., None, :]
    ) / mu


def bench(n, revs, with_a):
    fl = Flagellum()
    rod = R.helix_rod(fl, n)
    cp = R.CentrelineCoupling(viscosity=1e-3, eps=3 * float(fl.filament_radius))
    base = R.PrecessingRotation(omega=OMEGA, cone_angle=0.3, precession_rate=OMEGA / 10)
    ts = jnp.array([0.0, revs * REV])
    t0 = time.perf_counter()
    sol = R.simulate(rod, cp, base, ts)
    jax.block_until_ready(sol.x)
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = R.simulate(rod, cp, base, ts)
    jax.block_until_ready(sol.x)
    run = time.perf_counter() - t0
    row = dict(
        n=n, compile=first - run, per_rev=run / revs, steps_per_rev=int(sol.num_steps) / revs
    )
    # explicit Euler at its stability limit
    s0 = initial_state(rod, base, 0.0)
    bx, bq = _to_body(base, 0.0, s0.x, s0.q)
    n1 = n + 1

    def fun(v):
        dx, dq = _rhs(
            0.0, (v[: 3 * n1].reshape(n1, 3), v[3 * n1 :].reshape(n1, 4)), (rod, cp, base)
        )
        return jnp.concatenate([dx.reshape(-1), dq.reshape(-1)])

    v0 = jnp.concatenate([(bx / UM).reshape(-1), bq.reshape(-1)])
    lam = np.abs(np.linalg.eigvals(np.asarray(jax.jacfwd(fun)(v0))).real).max()
    dt_e = 1.9 / lam
    eu = R.simulate_euler(rod, cp, base, 0.0, dt_e, 200)
    jax.block_until_ready(eu.x)
    t0 = time.perf_counter()
    eu = R.simulate_euler(rod, cp, base, 0.0, dt_e, 200)
    jax.block_until_ready(eu.x)
    per_step = (time.perf_counter() - t0) / 200
    row.update(dt_euler=dt_e, euler_per_rev=per_step * REV / dt_e)
    row["speedup"] = row["euler_per_rev"] / row["per_rev"]
    # NumPy baseline for the mobility assembly
    x = np.asarray(s0.x)
    mob = jax.jit(lambda x_, q_: cp.mobility(x_, q_))
    jax.block_until_ready(mob(s0.x, s0.q))
    t0 = time.perf_counter()
    for _ in range(20):
        jax.block_until_ready(mob(s0.x, s0.q))
    tj = (time.perf_counter() - t0) / 20
    t0 = time.perf_counter()
    for _ in range(20):
        numpy_mobility(x, float(cp.eps), 1e-3)
    row["mob_numpy_over_jax"] = (time.perf_counter() - t0) / 20 / tj
    if with_a:
        ds = float(rod.ds)
        a = float(fl.filament_radius)
        cpa = R.SegmentCoupling(
            viscosity=1e-3, radius=a, length=ds, eps=R.SegmentCoupling.default_eps(a, ds, 6, 3)
        )
        ma = jax.jit(lambda x_, q_: cpa.mobility(x_, q_))
        jax.block_until_ready(ma(s0.x, s0.q))
        t0 = time.perf_counter()
        jax.block_until_ready(ma(s0.x, s0.q))
        row["a_mobility_s"] = time.perf_counter() - t0
        row["a_per_rev_est"] = row["a_mobility_s"] * row["steps_per_rev"] * 2
    return row


def main():
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true")
    args = p.parse_args()
    sizes = (10, 20) if args.quick else (50, 100, 200)
    revs = 0.5 if args.quick else 1.0
    print(
        "| N | compile (s) | ROS2 (b) per revolution (s) | steps/rev | Euler dt (s) | Euler per "
        "rev (s, est.) | speed-up | mobility NumPy/JAX | (a) mobility (s) | (a) per rev (s, est.) |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n in sizes:
        r = bench(n, revs, with_a=n <= 50)
        print(
            f"| {r['n']} | {r['compile']:.1f} | {r['per_rev']:.2f} | {r['steps_per_rev']:.0f} | "
            f"{r['dt_euler']:.2e} | {r['euler_per_rev']:.1f} | {r['speedup']:.0f}x | "
            f"{r['mob_numpy_over_jax']:.1f} | {r.get('a_mobility_s', float('nan')):.3f} | "
            f"{r.get('a_per_rev_est', float('nan')):.1f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
