"""Where the coupled onset k_H** departs from the paper's rigid-flagellum k_H* (jaxflick.flick).

    python benchmarks/flick_onset_trace.py case --tag NAME --range LO HI [--scale S]
        [--resolution NH NF NB] [--no-interaction] [--k-tol T]
    python benchmarks/flick_onset_trace.py report

`case`: `flick.critical_kh` (default map, 192 steps per revolution) of the coupled swimmer
(Table I, constant motor torque 2000 pN nm) with the flagellum's EI and GJ `--scale` x
stiffer, with or without the body-rod hydrodynamic interaction (`flick_swimmer(interaction=
False)`), at a resolution; its result is added to results_flick_onset_trace.json under
`--tag`, with the rigid-flagellum k_H* of the same discretization
(`flick.rigid_flagellum_swimmer`, `stability.critical_kh`). `report` writes
results_flick_onset_trace.md from the JSON. Each case is one onset search: 10-20 min at the
small resolution on 2 cores.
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
from jaxflick.params import Flagellum, Motor

HERE = Path(__file__).resolve().parent
STORE = HERE / "results_flick_onset_trace.json"


def _model(scale, resolution, interaction):
    fl0 = Flagellum()
    fl = Flagellum(EI=scale * fl0.EI, GJ=scale * fl0.GJ, EA=fl0.EA, GA=fl0.GA)
    nh, nf, nb = resolution
    return F.flick_swimmer(
        flagellum=fl,
        motor=Motor(2000e-21),
        n_hook=nh,
        n_flagellum=nf,
        n_body=nb,
        interaction=interaction,
    )


def case(args):
    m = _model(args.scale, args.resolution, not args.no_interaction)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    r = F.critical_kh(m, k_range=tuple(args.range), k_tol=args.k_tol, progress=True)
    wall = time.perf_counter() - t0
    k_rigid = float(stability.critical_kh(F.rigid_flagellum_swimmer(m)).k_h)
    lead = complex(r.multipliers[0])
    row = dict(
        scale=args.scale,
        resolution=list(args.resolution),
        interaction=not args.no_interaction,
        k_range=list(args.range),
        k_tol=args.k_tol,
        k_h=float(r.k_h),
        rigid_k_h=k_rigid,
        multiplier=[lead.real, lead.imag],
        below=abs(complex(r.multipliers_below[0])),
        above=abs(complex(r.multipliers_above[0])),
        frequency=float(r.frequency),
        period=float(r.period),
        analyses=int(r.analyses),
        jvps=int(r.jvps),
        k_values=np.asarray(r.k_values).tolist(),
        radii=np.asarray(r.spectral_radii).tolist(),
        wall=wall,
        load=load,
    )
    store = json.loads(STORE.read_text()) if STORE.exists() else {}
    store[args.tag] = row
    STORE.write_text(json.dumps(store, indent=1))
    print(json.dumps(row))


def report(_args):
    store = json.loads(STORE.read_text())
    lines = [
        "# The coupled onset k_H** against the paper's rigid-flagellum model, term by term",
        "",
        "`python benchmarks/flick_onset_trace.py case ...` per row, then `... report`. "
        "`flick.critical_kh` (default map: 8 pieces of 24 ROS2 steps per revolution) of the "
        "coupled swimmer, Table I, constant motor torque 2000 pN nm; the flagellum's EI and "
        "GJ scaled (EA, GA Table I); with or without the body-rod hydrodynamic interaction. "
        "Rigid k_H*: `stability.critical_kh` of `flick.rigid_flagellum_swimmer` of the same "
        "model (the paper's Eq 7 swimmer from the same body points and flagellum blobs, our "
        "linear hook; no interaction, hook length neglected). Wall: the onset search, 2 "
        "shared CPU cores.",
        "",
        "| case | resolution | flagellum stiffness | interaction | k_H** | rigid k_H* | "
        "k_H** / k_H* - 1 | critical multiplier | \\|mu\\| at 0.95 / 1.05 k_H** | analyses "
        "| wall (min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for tag, r in store.items():
        mu = complex(*r["multiplier"])
        res = "/".join(str(n) for n in r["resolution"])
        lines.append(
            f"| {tag} | {res} | {r['scale']:g}x | {'yes' if r['interaction'] else 'no'} | "
            f"{r['k_h']:.4f} | {r['rigid_k_h']:.4f} | {100 * (r['k_h'] / r['rigid_k_h'] - 1):+.1f}%"
            f" | {mu.real:.5f} {mu.imag:+.5f}i | {r['below']:.4f} / {r['above']:.4f} | "
            f"{r['analyses']} | {r['wall'] / 60:.0f} |"
        )
    notes = [f"- {tag}: {r['source']}" for tag, r in store.items() if r.get("source")]
    if notes:
        lines += ["", "Rows not written by `case`:", "", *notes]
    (HERE / "results_flick_onset_trace.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("case")
    c.add_argument("--tag", required=True)
    c.add_argument("--range", type=float, nargs=2, required=True)
    c.add_argument("--scale", type=float, default=1.0)
    c.add_argument("--resolution", type=int, nargs=3, default=list(F.RESOLUTIONS["small"]))
    c.add_argument("--no-interaction", action="store_true")
    c.add_argument("--k-tol", type=float, default=1e-4)
    c.set_defaults(fn=case)
    sub.add_parser("report").set_defaults(fn=report)
    args = ap.parse_args()
    args.fn(args)


if __name__ == "__main__":
    main()
