"""The rigid-flagellum k_H* at the coupled model's own hydrodynamic resolutions (jaxflick.flick).

    python benchmarks/flick_rigid_kh.py [--quick: the same run, 2-3 min]

For each `flick.RESOLUTIONS` entry, `flick.rigid_flagellum_swimmer` (the paper's Eq 7 swimmer
from the coupled model's body points and flagellum centreline blobs, no body-flagellum
interaction, hook length neglected) and `stability.critical_kh` of it with our linear hook
and with the exact tangent hook; beside them the surface-Stokeslet swimmer of the stability
stage (`swim.Swimmer.from_params`, default mesh), computed here. This k_H* is the reference
that the coupled onset k_H** (`flick.critical_kh`) is compared with at the same resolution.
Writes results_flick_rigid_kh.md.
"""

from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import jaxflick as jf
from jaxflick import flick as F
from jaxflick import stability, swim
from jaxflick.params import Motor

HERE = Path(__file__).resolve().parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="accepted for run_all.sh; the same run")
    ap.parse_args()
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    tube = swim.Swimmer.from_params(jf.CellBody(), jf.Flagellum(), jf.Fluid())
    k_tube = float(stability.critical_kh(tube).k_h)
    a12_tube = float(tube.flagellum_resistance[0, 3])
    rows = []
    for name, (nh, nf, nb) in F.RESOLUTIONS.items():
        m = F.flick_swimmer(motor=Motor(2000e-21), n_hook=nh, n_flagellum=nf, n_body=nb)
        sw = F.rigid_flagellum_swimmer(m)
        crit = stability.critical_kh(sw)
        k_ours = float(crit.k_h)
        mu = complex(crit.multipliers[0])
        period = float(stability.floquet(sw, crit.k_h).period)
        turn = (abs(np.angle(mu)), abs(np.angle(mu)) / (2 * np.pi * period))
        sw_t = F.rigid_flagellum_swimmer(m, swim.LinearHook(coefficients="tangent"))
        k_tan = float(stability.critical_kh(sw_t).k_h)
        rf = np.asarray(sw.flagellum_resistance)
        rc = np.asarray(sw.body_resistance)
        rows.append((name, nh, nf, nb, k_ours, k_tan, rf, rc, turn))
        print(name, k_ours, k_tan, flush=True)
    rf_t, rc_t = np.asarray(tube.flagellum_resistance), np.asarray(tube.body_resistance)
    lines = [
        "# Rigid-flagellum k_H* at the coupled model's resolutions",
        "",
        f"`python benchmarks/flick_rigid_kh.py`, 2 CPU cores, float64, load average {load:.1f} "
        f"at the start, {time.perf_counter() - t0:.0f} s in all. `flick.rigid_flagellum_swimmer`"
        " of the coupled swimmer at each `flick.RESOLUTIONS` entry (Table I; body points with "
        "eps = 0.35 x spacing, flagellum centreline blobs eps = 1.65 a with per-node "
        "quadrature; no body-flagellum interaction, hook length neglected), "
        "`stability.critical_kh` with our linear hook (`LinearHook()`) and with the exact "
        "tangent hook (`LinearHook('tangent')`). Last row: the stability stage's "
        "surface-Stokeslet swimmer (`swim.Swimmer.from_params`, default mesh). Resistances "
        "about the joint (body) and the hook's end (flagellum), SI: A11 = R_f[0,0], A12 = "
        "R_f[0,3] (the thrust coupling), A22 = R_f[3,3], and the body's R_c[0,0].",
        "",
        "| resolution (hook/flagellum/body) | k_H* (our linear hook) | vs surface | k_H* "
        "(tangent hook) | critical pair at k_H*: rad per revolution, Hz | A11 (N s/m) | "
        "A12 (N s) | A22 (N m s) | R_c[0,0] (N s/m) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, nh, nf, nb, k, kt, rf, rc, (ang, hz) in rows:
        lines.append(
            f"| {name} ({nh}/{nf}/{nb}) | {k:.4f} | {100 * (k / k_tube - 1):+.1f}% | {kt:.4f} | "
            f"{ang:.4f}, {hz:.1f} | {rf[0, 0]:.4e} | {rf[0, 3]:.4e} | {rf[3, 3]:.4e} | "
            f"{rc[0, 0]:.4e} |"
        )
    lines.append(
        f"| surface Stokeslets (stability stage) | {k_tube:.4f} | | | | {rf_t[0, 0]:.4e} | "
        f"{a12_tube:.4e} | {rf_t[3, 3]:.4e} | {rc_t[0, 0]:.4e} |"
    )
    lines += [
        "",
        "The coarse resolutions' k_H* is low because their flagellum's thrust coupling A12 is: "
        "a coupled onset k_H** at one resolution is to be read against this column at the "
        "same resolution, not against the converged k_H*. The critical pair's turn per "
        "revolution at k_H* is the rigid model's precession at its onset (2 pi / angle "
        "revolutions per precession period; Hz: relative to the orbit, over the map's period "
        "there), to compare with the coupled model's critical pair at k_H**.",
    ]
    (HERE / "results_flick_rigid_kh.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
