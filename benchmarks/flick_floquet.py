"""Benchmark and convergence study of the coupled swimmer's Floquet analysis (jaxflick.flick).

    python benchmarks/flick_floquet.py [--quick] [--k-h K]
    python benchmarks/flick_floquet.py --convergence [--quick] [--k-h K]

1. One analysis (default): the periodic orbit by Newton-Krylov (`flick.periodic_orbit`) and
   6 leading multipliers by Arnoldi (`flick.floquet`) at one k_H, at the default resolution
   (`--quick`: hook 6, flagellum 6, body 60): wall time of the first call (compile included)
   and of a second, identical call (warm), Newton steps and JVP counts, against the aim of
   5 min on 2 cores. Writes results_flick_floquet.md (`_quick` with `--quick`).
2. Convergence in the step (`--convergence`): the leading multiplier and the period of the
   orbit for `n_steps` in `--steps` (one compiled revolution piece each), the revolution in
   `--pieces` pieces (n_steps x pieces steps per revolution), at the Richardson levels
   `--levels` (0: the plain map, 1, 2; `flick.return_map`), each orbit started from the one
   before. The last row is the reference of the error column.
   Writes results_flick_floquet_convergence.md (`_quick` with `--quick`).
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import jax.numpy as jnp
import numpy as np

import jaxflick  # noqa: F401
from jaxflick import flick as F

HERE = Path(__file__).resolve().parent
QUICK = (6, 6, 60)


def _model(args):
    res = QUICK if args.quick else F.RESOLUTIONS["default"]
    m = F.flick_swimmer(n_hook=res[0], n_flagellum=res[1], n_body=res[2])
    return F.with_k_h(m, args.k_h), res


def main_analysis(args):
    """One Floquet analysis, orbit + 6 multipliers, cold and warm (module doc, 1)."""
    model, res = _model(args)
    load = os.getloadavg()[0]
    rows = []
    guess = None
    for label in ("first call (compile included)", "second call (warm)"):
        t0 = time.perf_counter()
        orbit = F.periodic_orbit(model, guess=guess, richardson=args.richardson)
        t1 = time.perf_counter()
        fl = F.floquet(model, orbit=orbit)
        fl.multipliers.block_until_ready()
        t2 = time.perf_counter()
        rows.append((label, t1 - t0, t2 - t1, orbit, fl))
        print(label, f"orbit {t1 - t0:.1f} s, Arnoldi {t2 - t1:.1f} s", flush=True)
        guess = jnp.asarray(orbit.state)
    _, _, _, orbit, fl = rows[-1]
    q = " --quick" if args.quick else ""
    lines = [
        "# Floquet analysis of the coupled swimmer (`flick.periodic_orbit`, `flick.floquet`)",
        "",
        f"`python benchmarks/flick_floquet.py{q} --k-h {args.k_h} --richardson "
        f"{args.richardson}`, 2 CPU cores, float64, load average {load:.1f} at the start. "
        f"Resolution: hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points; the "
        "default map (8 pieces of 24 ROS2 steps per revolution), Richardson level "
        f"{args.richardson}, Arnoldi dimension 30. The warm call starts Newton from the orbit "
        "of the first (fewer Newton steps); the first starts from a 1 ms `simulate` run.",
        "",
        "| call | orbit (s) | Newton steps | JVPs (GMRES) | residual | Arnoldi (s) | JVPs |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, t_orb, t_arn, o, f in rows:
        lines.append(
            f"| {label} | {t_orb:.1f} | {int(o.newton_steps)} | {int(o.jvps)} | "
            f"{float(o.residual):.1e} | {t_arn:.1f} | {int(f.krylov_steps)} |"
        )
    mult = ", ".join(f"{complex(m):.5f}" for m in np.asarray(fl.multipliers))
    total = rows[0][1] + rows[0][2]
    lines += [
        "",
        f"Period {1e3 * float(orbit.period):.4f} ms; leading multipliers {mult} (|rho| = "
        f"{float(fl.spectral_radius):.5f}); largest Ritz residual "
        f"{float(np.max(np.asarray(fl.ritz_residuals))):.1e}.",
        f"One analysis from scratch: {total / 60:.1f} min (aim: 5 min at the default resolution).",
    ]
    name = "results_flick_floquet_quick.md" if args.quick else "results_flick_floquet.md"
    (HERE / name).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {HERE / name}")


def main_convergence(args):
    """Leading multiplier and period against n_steps and the Richardson level (module doc, 2)."""
    model, res = _model(args)
    load = os.getloadavg()[0]
    rows, guess = [], None
    for n in args.steps:
        for pieces in args.pieces:
            for level in args.levels:
                t0 = time.perf_counter()
                kw = dict(guess=guess, warmup=0.0) if guess is not None else {}
                orbit = F.periodic_orbit(model, n_steps=n, richardson=level, pieces=pieces, **kw)
                fl = F.floquet(model, orbit=orbit)
                wall = time.perf_counter() - t0
                lead = complex(np.asarray(fl.multipliers)[0])
                rows.append((n, pieces, level, lead, float(orbit.period), wall, int(orbit.jvps)))
                print(
                    n, pieces, level, f"{lead:.6f} |rho| {abs(lead):.6f} {wall:.0f} s", flush=True
                )
                guess = jnp.asarray(orbit.state)
    ref = rows[-1][3]
    q = " --quick" if args.quick else ""
    steps = " ".join(str(n) for n in args.steps)
    pcs = " ".join(str(n) for n in args.pieces)
    lvs = " ".join(str(n) for n in args.levels)
    lines = [
        "# Convergence of the coupled swimmer's Floquet multipliers in the step",
        "",
        f"`python benchmarks/flick_floquet.py --convergence{q} --k-h {args.k_h} --steps "
        f"{steps} --pieces {pcs} --levels {lvs}`, 2 CPU cores, float64, load average "
        f"{load:.1f} at the start. Resolution: "
        f"hook {res[0]}, flagellum {res[1]} segments, body {res[2]} points. Level 0 is the "
        "plain map P_1 of `pieces` pieces of n_steps ROS2 steps (n_steps x pieces steps per "
        "revolution); level 1 (4 P_2 - P_1) / 3 and level 2 (32 P_4 - 12 P_2 + P_1) / 21, P_k "
        "the revolution in k times as many pieces (`flick.return_map`). Error: |rho - "
        "rho_ref|, rho_ref the last row. Wall: orbit (Newton-Krylov) + Arnoldi, compile "
        "included in the first row of each n_steps.",
        "",
        "| n_steps | pieces | level | leading multiplier | abs | angle (rad) | error vs ref |"
        " period (ms) | JVPs (orbit) | wall (s) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, pieces, level, lead, period, wall, jvps in rows:
        lines.append(
            f"| {n} | {pieces} | {level} | {lead.real:.6f} {lead.imag:+.6f}i | {abs(lead):.6f} | "
            f"{abs(np.angle(lead)):.5f} | {abs(lead - ref):.1e} | {1e3 * period:.6f} | {jvps} "
            f"| {wall:.0f} |"
        )
    lines += extrapolation_lines(rows)
    name = "results_flick_floquet_convergence" + ("_quick" if args.quick else "") + args.tag + ".md"
    (HERE / name).write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"wrote {HERE / name}")


def extrapolated(rho1, rho2, ratio, order):
    """Richardson in the step on the multipliers: rho2 + (rho2 - rho1) / (ratio^order - 1), rho2
    with `ratio` times the steps of rho1, error of the given order in the step."""
    return rho2 + (rho2 - rho1) / (ratio**order - 1.0)


def extrapolation_lines(rows) -> list[str]:
    """The last two plain-map rows (level 0, same n_steps) extrapolated in the step, orders 2
    (ROS2's global order) and 3: their spread is the estimate's uncertainty."""
    plain = [r for r in rows if r[2] == 0]
    if len(plain) < 2 or plain[-1][0] != plain[-2][0]:
        return []
    (n, p1, _, r1, *_), (_, p2, _, r2, *_) = plain[-2], plain[-1]
    ratio = p2 / p1
    est = {q: extrapolated(r1, r2, ratio, q) for q in (2, 3)}
    text = "; ".join(
        f"order {q}: {z.real:.5f} {z.imag:+.5f}i, |rho| {abs(z):.5f}, angle {abs(np.angle(z)):.4f}"
        for q, z in est.items()
    )
    return [
        "",
        f"Extrapolated from the last two plain maps ({n * p1} and {n * p2} steps per "
        f"revolution) as rho_2 + (rho_2 - rho_1) / (r^p - 1), r = {ratio:g}: {text}.",
    ]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small resolution (6, 6, 60)")
    ap.add_argument("--k-h", type=float, default=0.5, help="k_H of the analysis")
    ap.add_argument("--richardson", type=int, default=0, help="level of the single analysis")
    ap.add_argument("--convergence", action="store_true", help="study in n_steps and level")
    ap.add_argument("--steps", type=int, nargs="+", default=[16, 24], help="n_steps values")
    ap.add_argument("--pieces", type=int, nargs="+", default=[1], help="pieces per revolution")
    ap.add_argument("--tag", default="", help="suffix of the results file name")
    ap.add_argument("--levels", type=int, nargs="+", default=[0, 1, 2], help="Richardson levels")
    args = ap.parse_args()
    return main_convergence(args) if args.convergence else main_analysis(args)


if __name__ == "__main__":
    main()
