"""The coupled onset k_H** against body length and the hook's GJ / EI (jaxflick.flick).

    python benchmarks/flick_floquet_geometry.py [--body-length L ...] [--twist-ratio R ...]
        [--resolution NH NF NB] [--bracket LO HI] [--k-tol T] [--tag NAME]
    python benchmarks/flick_floquet_geometry.py --report [--tag NAME]

For each body length (um; the other parameters Table I) and each hook GJ / EI (at the Table I
body), one point: the paper's rigid-flagellum k_H* of the same discretization
(`flick.rigid_flagellum_swimmer`, `stability.critical_kh`; its linear hook is the paper's,
GJ = EI, whatever the coupled hook's ratio) with the precession of its critical pair (rad
per revolution, Hz relative to the orbit), and the coupled onset k_H** by the whole search
(`flick.critical_kh`, default map, no side analyses) in the bracket (LO, HI) x rigid k_H*,
with the turn of its critical pair. Constant motor torque 2000 pN nm; the helix resolution
(6, 30, 100) by default. Writes results_flick_floquet_geometry[_TAG].json after every point
and the .md at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
from flick_floquet_resolution import critical_row  # benchmarks/: on sys.path as a script

import jaxflick  # noqa: F401
from jaxflick import flick as F
from jaxflick import stability
from jaxflick.params import CellBody, Hook, Motor

HERE = Path(__file__).resolve().parent


def point(body_length, twist_ratio, res, bracket, k_tol):
    m = F.flick_swimmer(
        body=CellBody(length=body_length),
        hook=Hook(GJ=twist_ratio * Hook().EI),  # Table I length, radius and EI
        motor=Motor(2000e-21),
        n_hook=res[0],
        n_flagellum=res[1],
        n_body=res[2],
    )
    t0 = time.perf_counter()
    sw = F.rigid_flagellum_swimmer(m)
    crit = stability.critical_kh(sw)
    k_rigid = float(crit.k_h)
    mu_r = complex(crit.multipliers[0])
    period_r = float(stability.floquet(sw, crit.k_h).period)
    row = dict(
        body_length_um=1e6 * body_length,
        twist_ratio=twist_ratio,
        resolution=list(res),
        k_range_rigid=list(bracket),
        rigid_k_h=k_rigid,
        rigid_angle=abs(np.angle(mu_r)),
        rigid_hz=abs(np.angle(mu_r)) / (2 * np.pi * period_r),
    )
    try:
        r = F.critical_kh(
            m,
            k_range=(bracket[0] * k_rigid, bracket[1] * k_rigid),
            k_tol=k_tol,
            probe=None,
            progress=True,
        )
    except F.OnsetNotBracketedError as e:
        row.update(k_h=None, reason=str(e), wall=time.perf_counter() - t0)
        return row
    row.update(critical_row(r), wall=time.perf_counter() - t0)
    return row


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--body-length", type=float, nargs="*", default=[], help="um")
    ap.add_argument("--twist-ratio", type=float, nargs="*", default=[], help="hook GJ / EI")
    ap.add_argument("--resolution", type=int, nargs=3, default=list(F.RESOLUTIONS["helix"]))
    ap.add_argument("--bracket", type=float, nargs=2, default=[1.12, 1.36])
    ap.add_argument("--k-tol", type=float, default=2e-3)
    ap.add_argument("--tag", default="")
    ap.add_argument("--report", action="store_true", help="only the .md from the .json")
    args = ap.parse_args()
    if args.report:
        args.body_length, args.twist_ratio = [], []
    tag = f"_{args.tag}" if args.tag else ""
    path = HERE / f"results_flick_floquet_geometry{tag}.json"
    load = os.getloadavg()[0]
    table_i = Hook()
    points = [(1e-6 * L, float(table_i.GJ / table_i.EI)) for L in args.body_length]
    points += [(float(CellBody().length), r) for r in args.twist_ratio]
    old = json.loads(path.read_text())["rows"] if path.exists() else []
    rows = {(round(r["body_length_um"], 6), r["twist_ratio"]): r for r in old}
    for L, ratio in points:
        row = point(L, ratio, tuple(args.resolution), args.bracket, args.k_tol)
        # merged with what the file holds now (another process may have added points)
        now = json.loads(path.read_text())["rows"] if path.exists() else []
        rows.update({(round(r["body_length_um"], 6), r["twist_ratio"]): r for r in now})
        rows[(round(row["body_length_um"], 6), ratio)] = row
        print(json.dumps(row), flush=True)
        path.write_text(json.dumps(dict(rows=list(rows.values())), indent=1))
    lines = [
        "# The coupled onset k_H** against body length and the hook's GJ / EI",
        "",
        f"`python benchmarks/flick_floquet_geometry.py` (resolution "
        f"{'/'.join(map(str, args.resolution))}, k_tol {args.k_tol}; each point's search bracket "
        "as multiples of its rigid k_H* in the bracket column, '-' where the row does not "
        f"record it), 2 shared CPU cores, load average {load:.1f} at the "
        "start of the last invocation. Rigid: the paper's rigid-flagellum model of the same "
        "discretization (`flick.rigid_flagellum_swimmer`; its linear hook has GJ = EI); "
        "coupled: `flick.critical_kh` (192 map steps per revolution). Precession and onset "
        "turn: |arg| of the critical multiplier per revolution and its rate relative to the "
        "orbit.",
        "",
        "| body length (um) | hook GJ / EI | rigid k_H* | rigid precession (rad/rev, Hz) | "
        "bracket | k_H** | k_H** / rigid k_H* - 1 | onset turn (rad/rev, Hz) | "
        "revolution (ms) | analyses | wall (min) |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for (L, ratio), r in sorted(rows.items()):
        rigid = f"{r['rigid_k_h']:.4f} | {r['rigid_angle']:.3f}, {r['rigid_hz']:.1f}"
        k_range = r.get("k_range_rigid")
        bracket = f"{k_range[0]:g}-{k_range[1]:g}" if k_range else "-"
        if r.get("k_h") is None:
            lines.append(f"| {L:.2f} | {ratio:g} | {rigid} | {bracket} | not bracketed | | | | | |")
            continue
        lines.append(
            f"| {L:.2f} | {ratio:g} | {rigid} | {bracket} | {r['k_h']:.4f} | "
            f"{100 * (r['k_h'] / r['rigid_k_h'] - 1):+.1f}% | {r['angle']:.3f}, "
            f"{r['frequency']:.1f} | "
            f"{1e3 * r['period']:.3f} | {r['analyses']} | {r['wall'] / 60:.0f} |"
        )
    (HERE / f"results_flick_floquet_geometry{tag}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
