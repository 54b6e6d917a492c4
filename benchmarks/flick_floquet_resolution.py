"""Resolution dependence of the coupled onset k_H** by single Floquet analyses (jaxflick.flick).

    python benchmarks/flick_floquet_resolution.py --k-h K --slope S
        --resolution NH NF NB [--resolution NH NF NB ...] [--tag NAME]
    python benchmarks/flick_floquet_resolution.py --search LO HI [--k-tol T]
        --resolution NH NF NB [--resolution NH NF NB ...] [--tag NAME]

At one k_H (the onset k_H** found at the first resolution), `flick.floquet` (default map) of
the coupled swimmer (Table I, constant motor torque 2000 pN nm) at each resolution: the
leading multiplier there, and the onset's shift estimated to first order from it,
dk = (max|mu| - 1) / S, with S = -d max|mu| / d k_H at the onset (from the onset search's
analyses on both sides of it). With the rigid-flagellum k_H* of each resolution
(`flick.rigid_flagellum_swimmer`). Writes results_flick_floquet_resolution[_TAG].md and .json.

With `--search LO HI`: the whole onset search (`flick.critical_kh` in (LO, HI), no side
analyses) at each resolution instead, k_H** itself rather than a first-order estimate.
Writes results_flick_floquet_onset[_TAG].md and .json (the .json after every resolution).

With `--secant K0 --slope S`: k_H** by `flick.critical_kh_secant` at each resolution, for
resolutions where an analysis is too costly for a bracketed search: the first analysis at K0
(the onset at a coarser resolution), the second one Newton step on with the slope S, then
secant steps on the last two analyses, until the root predicted from the last two is within
k_tol x k_H of the last analysed k_H. `--newton-tol` is the orbits' Newton tolerance. Writes
results_flick_floquet_onset[_TAG].md and .json (the .json after every resolution);
`--report` rewrites the .md from the .json (also of a search that stopped before its end,
whose .json holds the analyses it finished).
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


def _swimmer(nh, nf, nb):
    """The coupled swimmer (Table I, constant motor torque 2000 pN nm) at hook / flagellum /
    body resolution nh / nf / nb, and the rigid-flagellum k_H* of the same discretization."""
    m = F.flick_swimmer(motor=Motor(2000e-21), n_hook=nh, n_flagellum=nf, n_body=nb)
    return m, float(stability.critical_kh(F.rigid_flagellum_swimmer(m)).k_h)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--k-h", type=float)
    ap.add_argument("--slope", type=float)
    ap.add_argument("--search", type=float, nargs=2, default=None, help="k_range of a search")
    ap.add_argument("--secant", type=float, default=None, help="first k_H of a secant search")
    ap.add_argument("--k-tol", type=float, default=1e-3, help="relative k_tol of a search")
    ap.add_argument("--newton-tol", type=float, default=1e-10, help="the orbits' Newton tol")
    ap.add_argument("--resolution", type=int, nargs=3, action="append", required=True)
    ap.add_argument("--tag", default="")
    ap.add_argument("--report", action="store_true", help="with --secant: the .md from the .json")
    args = ap.parse_args()
    if args.search is not None:
        return main_search(args)
    if args.secant is not None:
        if args.slope is None:
            ap.error("--secant needs --slope")
        return main_secant(args)
    if args.k_h is None or args.slope is None:
        ap.error("--k-h and --slope are needed without --search")
    load = os.getloadavg()[0]
    rows = []
    for nh, nf, nb in args.resolution:
        m, k_rigid = _swimmer(nh, nf, nb)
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


def critical_row(r):
    """The JSON-ready numbers of a `flick.CriticalResult` (k_H**, its bracket, the critical
    multiplier, its turn, the analyses)."""
    lead = complex(np.asarray(r.multipliers)[0])
    return dict(
        k_h=float(r.k_h),
        bracket=[float(x) for x in np.asarray(r.bracket)],
        multiplier=[lead.real, lead.imag],
        residual=float(r.residual),
        angle=float(r.angle),
        frequency=float(r.frequency),
        period=float(r.period),
        analyses=int(r.analyses),
        jvps=int(r.jvps),
        k_values=[float(x) for x in np.asarray(r.k_values)],
        spectral_radii=[float(x) for x in np.asarray(r.spectral_radii)],
    )


def main_search(args):
    load = os.getloadavg()[0]
    tag = f"_{args.tag}" if args.tag else ""
    rows = []
    for nh, nf, nb in args.resolution:
        m, k_rigid = _swimmer(nh, nf, nb)
        t0 = time.perf_counter()
        r = F.critical_kh(
            m, k_range=tuple(args.search), k_tol=args.k_tol, probe=None, progress=True
        )
        rows.append(
            dict(
                resolution=[nh, nf, nb],
                **critical_row(r),
                rigid_k_h=k_rigid,
                wall=time.perf_counter() - t0,
            )
        )
        print(json.dumps(rows[-1]), flush=True)
        (HERE / f"results_flick_floquet_onset{tag}.json").write_text(
            json.dumps(dict(k_range=args.search, k_tol=args.k_tol, rows=rows), indent=1)
        )
    res_args = " ".join(f"--resolution {a} {b} {c}" for a, b, c in args.resolution)
    lines = [
        "# The coupled onset k_H** by whole onset searches at several resolutions",
        "",
        f"`python benchmarks/flick_floquet_resolution.py --search {args.search[0]} "
        f"{args.search[1]} --k-tol {args.k_tol} {res_args}`, 2 shared CPU cores, load average "
        f"{load:.1f} at the start. `flick.critical_kh` (default map, 192 steps per revolution; "
        "no side analyses) at each resolution; rigid k_H*: `flick.rigid_flagellum_swimmer` of "
        "the same resolution.",
        "",
        "| resolution (hook/flagellum/body) | k_H** | bracket | leading multiplier | rad per "
        "revolution | Hz | rigid k_H* | k_H** / rigid k_H* - 1 | analyses (JVPs) | wall (min) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        mu = complex(*r["multiplier"])
        lines.append(
            f"| {'/'.join(map(str, r['resolution']))} | {r['k_h']:.4f} | "
            f"{r['bracket'][0]:.4f}-{r['bracket'][1]:.4f} | {mu.real:.5f} {mu.imag:+.5f}i | "
            f"{r['angle']:.4f} | {r['frequency']:.1f} | {r['rigid_k_h']:.4f} | "
            f"{100 * (r['k_h'] / r['rigid_k_h'] - 1):+.1f}% | {r['analyses']} ({r['jvps']}) | "
            f"{r['wall'] / 60:.0f} |"
        )
    (HERE / f"results_flick_floquet_onset{tag}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def _analysis_row(fl):
    """The JSON-ready numbers of one Floquet analysis (`flick.FloquetResult`)."""
    mu = np.asarray(fl.multipliers)
    orb = fl.orbit
    return dict(
        k_h=float(fl.k_h),
        rho=float(fl.spectral_radius),
        multiplier=[float(mu[0].real), float(mu[0].imag)],
        ritz_residual=float(np.asarray(fl.ritz_residuals)[0]),
        angle=float(fl.angle),
        period=float(orb.period),
        newton_steps=int(orb.newton_steps),
        orbit_residual=float(orb.residual),
        newton_jvps=int(orb.jvps),
        arnoldi_jvps=int(fl.krylov_steps),
    )


def main_secant(args):
    tag = f"_{args.tag}" if args.tag else ""
    path = HERE / f"results_flick_floquet_onset{tag}.json"
    if args.report:
        return write_secant_report(args, json.loads(path.read_text()))
    out = dict(
        secant=args.secant,
        slope=args.slope,
        k_tol=args.k_tol,
        newton_tol=args.newton_tol,
        load=os.getloadavg()[0],
        rows=[],
    )
    for nh, nf, nb in args.resolution:
        m, k_rigid = _swimmer(nh, nf, nb)
        t0 = time.perf_counter()
        r = F.critical_kh_secant(
            m, args.secant, args.slope, k_tol=args.k_tol, progress=True, tol=args.newton_tol
        )
        an = [_analysis_row(fl) for fl in r.history]
        (k1, g1), (k2, g2) = ((a["k_h"], a["rho"] - 1.0) for a in an[-2:])
        out["rows"].append(
            dict(
                resolution=[nh, nf, nb],
                rigid_k_h=k_rigid,
                analyses=an,
                k_h=float(r.k_h),
                residual=float(r.residual),
                root_of_last_two=k2 - g2 * (k2 - k1) / (g2 - g1),
                bracketed=r.bracketed,
                slope=-(g2 - g1) / (k2 - k1),
                wall=time.perf_counter() - t0,
            )
        )
        print(json.dumps(out["rows"][-1]), flush=True)
        path.write_text(json.dumps(out, indent=1))
    write_secant_report(args, out)


def write_secant_report(args, out):
    """results_flick_floquet_onset[_TAG].md from the secant searches' JSON."""
    tag = f"_{args.tag}" if args.tag else ""
    rows, k_tol = out["rows"], out["k_tol"]
    res_args = " ".join(f"--resolution {a} {b} {c}" for a, b, c in args.resolution)
    lines = [
        "# The coupled onset k_H** by secant searches at finer resolutions",
        "",
        f"`python benchmarks/flick_floquet_resolution.py --secant {out['secant']} --slope "
        f"{out['slope']} --k-tol {k_tol} --newton-tol {out['newton_tol']} {res_args}`, 2 "
        "shared CPU cores"
        + (f", load average {out['load']:.1f} at the start. " if "load" in out else ". ")
        + "`flick.critical_kh_secant`: the secant iteration on max|mu| - 1 of `flick.floquet` "
        f"(default map, 192 steps per revolution), from k_H = {out['secant']} and one Newton "
        f"step with the slope {out['slope']}; stopped when the root of the last two "
        f"analyses is within {k_tol} k_H of the last one. Rigid k_H*: "
        "`flick.rigid_flagellum_swimmer` of the same resolution.",
        "",
        "| resolution (hook/flagellum/body) | analysis | k_H | max\\|mu\\| - 1 | leading "
        "multiplier (Ritz residual) | Newton steps (JVPs), orbit residual | Arnoldi JVPs |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        for i, a in enumerate(r["analyses"]):
            mu = complex(*a["multiplier"])
            lines.append(
                f"| {'/'.join(map(str, r['resolution']))} | {i + 1} | {a['k_h']:.5f} | "
                f"{a['rho'] - 1:+.2e} | {mu.real:.5f} {mu.imag:+.5f}i ({a['ritz_residual']:.0e}) "
                f"| {a['newton_steps']} ({a['newton_jvps']}), {a['orbit_residual']:.0e} | "
                f"{a['arnoldi_jvps']} |"
            )
    lines += [
        "",
        "| resolution (hook/flagellum/body) | k_H** | root of the last two | bracketed | "
        "slope -d max\\|mu\\|/dk_H | rigid k_H* | k_H** / rigid k_H* - 1 | wall (min) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "k_h" not in r:  # a search that stopped before its end (its analyses are above)
            lines.append(
                f"| {'/'.join(map(str, r['resolution']))} | not finished after "
                f"{len(r['analyses'])} analyses | | | | {r['rigid_k_h']:.4f} | | |"
            )
            continue
        lines.append(
            f"| {'/'.join(map(str, r['resolution']))} | {r['k_h']:.4f} | "
            f"{r['root_of_last_two']:.5f} | {'yes' if r['bracketed'] else 'no'} | "
            f"{r['slope']:.4f} | {r['rigid_k_h']:.4f} | "
            f"{100 * (r['k_h'] / r['rigid_k_h'] - 1):+.1f}% | {r['wall'] / 60:.0f} |"
        )
    (HERE / f"results_flick_floquet_onset{tag}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
