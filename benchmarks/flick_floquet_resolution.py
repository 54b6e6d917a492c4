"""Resolution dependence of the coupled onset k_H** by single Floquet analyses (jaxflick.flick).

    python benchmarks/flick_floquet_resolution.py --k-h K --slope S
        --resolution NH NF NB [--resolution NH NF NB ...] [--tag NAME]

At one k_H (the onset k_H** found at the first resolution), `flick.floquet` (default map) of
the coupled swimmer (Table I, constant motor torque 2000 pN nm) at each resolution: the
leading multiplier there, and the onset's shift estimated to first order from it,
dk = (max|mu| - 1) / S, with S = -d max|mu| / d k_H at the onset (from the onset search's
analyses on both sides of it). With the rigid-flagellum k_H* of each resolution
(`flick.rigid_flagellum_swimmer`). Writes results_flick_floquet_resolution[_TAG].md and .json.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

import jaxflick  # noqa: F401
from jaxflick import flick as F
from jaxflick import stability
from jaxflick.params import Motor

HERE = Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k-h", type=float, required=True)
    ap.add_argument("--slope", type=float, required=True)
    ap.add_argument("--resolution", type=int, nargs=3, action="append", required=True)
    ap.add_argument("--tag", default="")
    args = ap.parse_args()
    load = os.getloadavg()[0]
    rows = []
    for nh, nf, nb in args.resolution:
        m = F.flick_swimmer(motor=Motor(2000e-21), n_hook=nh, n_flagellum=nf, n_body=nb)
        k_rigid = float(stability.critical_kh(F.rigid_flagellum_swimmer(m)).k_h)
        t0 = time.perf_counter()
        fl = F.floquet(F.with_k_h(m, args.k_h))
        wall = time.perf_counter() - t0
        lead = complex(np.asarray(fl.multipliers)[0])
        rho = float(fl.spectral_radius)
        row = dict(
            resolution=[nh, nf, nb],
            multiplier=[lead.real, lead.imag],
            rho=rho,
            shift=(rho - 1.0) / args.slope,
            rigid_k_h=k_rigid,
            period=float(fl.orbit.period),
            wall=wall,
        )
        rows.append(row)
        print(json.dumps(row), flush=True)
    tag = f"_{args.tag}" if args.tag else ""
    res_args = " ".join(f"--resolution {a} {b} {c}" for a, b, c in args.resolution)
    lines = [
        "# Resolution dependence of the coupled onset by single Floquet analyses",
        "",
        f"`python benchmarks/flick_floquet_resolution.py --k-h {args.k_h} --slope "
        f"{args.slope} {res_args}`, 2 shared CPU cores, load average {load:.1f} at the start. "
        f"`flick.floquet` (default map, 192 steps per revolution) at k_H = {args.k_h} (the "
        "onset at the first resolution); onset shift to first order dk = (max|mu| - 1) / S, "
        f"S = -d max|mu| / d k_H = {args.slope} at the onset (from its search). Rigid k_H*: "
        "`flick.rigid_flagellum_swimmer` of the same resolution.",
        "",
        "| resolution (hook/flagellum/body) | leading multiplier | max\\|mu\\| | estimated "
        "k_H** | rigid k_H* | estimated k_H** / rigid k_H* - 1 | wall (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mu = complex(*r["multiplier"])
        k_est = args.k_h + r["shift"]
        lines.append(
            f"| {'/'.join(map(str, r['resolution']))} | {mu.real:.5f} {mu.imag:+.5f}i | "
            f"{r['rho']:.5f} | {k_est:.4f} | {r['rigid_k_h']:.4f} | "
            f"{100 * (k_est / r['rigid_k_h'] - 1):+.1f}% | {r['wall']:.0f} |"
        )
    (HERE / f"results_flick_floquet_resolution{tag}.md").write_text("\n".join(lines) + "\n")
    (HERE / f"results_flick_floquet_resolution{tag}.json").write_text(
        json.dumps(dict(k_h=args.k_h, slope=args.slope, rows=rows), indent=1)
    )
    print("\n".join(lines))


if __name__ == "__main__":
    main()
