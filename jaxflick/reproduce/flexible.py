"""Stage "flexible": paper §III.B, Fig 4 and Movies S1-S5 (flexible vs rigid flagellum).

For each k_H the rigid swimmer (`jaxflick.swim.precessing_window`, hook `LinearHook`, the
stability stage's swimmer) runs through its transient; the flagellum's lab pose (attachment point
`position`, orientation body_q * q) over the following window drives the base of the
flexible rod (`jaxflick.rod`, centreline coupling (b)), started in the rigid configuration.
Window (documented definition of the paper's "half of a precessional rotation"): the rod
starts in the rigid configuration and runs for half a precession period, T_p / 2 = pi / |phi'|,
phi' the azimuth rate of the flagellum axis about the body axis fitted over the last
`FIT_REVS` revolutions before the window end (capped at `MAX_WINDOW_REVS` revolutions, and
flagged when capped); for orbits (k_H > k_H*, no precession) the matching time is the half
period of the slowest precessing case. The window ends at the end of the rigid transient or,
where the (consistent-sense) rigid precession grows without bound, when its amplitude theta
first reaches `THETA_REF_DEG` = 55 deg (the linearized hook of the rigid model holds only
below ~55 deg, docs/references.md, so base motions beyond it are artefacts of the linearization),
whichever comes first. Fig 4: |r - r0| at s = L at the window end. The k_H* line is the
stage swimmer's `stability.critical_kh` (`reproduce.stability.stage_critical`, shared with
the stability stage through the disk cache).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._io import save_figure
from ._paper import KH_STAR

PAPER_MAX_ARCLENGTH = 2e-3
THETA_REF_DEG = 55.0  # window end: rigid precession amplitude reaches this (see docstring)
FIT_REVS = 20  # revolutions over which the precession rate is fitted
MAX_WINDOW_REVS = 40.0  # full mode; quick mode caps at 1.5


def compute(quick: bool) -> dict:
    import jax.numpy as jnp

    from .. import params, swim
    from .. import rod as R

    flag, fluid = params.Flagellum(), params.Fluid()
    n_seg = 10 if quick else 30
    ks = [0.6, 0.4] if quick else [0.8, 0.6, 0.55, 0.5, 0.4, 0.36]
    max_revs = 1.5 if quick else MAX_WINDOW_REVS
    n_transient = 30.0 if quick else 200.0
    rod = R.helix_rod(flag, n_seg)
    cp = R.centreline_coupling(rod, fluid.viscosity)
    from .stability import build_swimmer, stage_critical

    sw, sw_src = build_swimmer(quick)
    source = f"rigid swimmer (jaxflick.swim.simulate, LinearHook); resistance: {sw_src}"
    k_star = float(stage_critical(quick).k_h)
    windows = {
        k: swim.precessing_window(
            sw, k, n_transient, theta_ref_deg=THETA_REF_DEG, fit_revs=FIT_REVS
        )
        for k in ks
    }
    results = []
    for k in ks:
        t, xb, qb, half, t_rev, theta = windows[k]
        results.append(
            dict(
                k=k,
                t=t,
                xb=xb,
                qb=qb,
                half=half,
                t_rev=t_rev,
                precessing=half > 1.5 * t_rev,
                theta_max=float(theta[-64 * 4 :].max()),
                theta_ref_reached=bool(theta[-1] >= THETA_REF_DEG),
            )
        )
    halves = [r["half"] for r in results if r["precessing"]]
    match = max(halves) if halves else 2 * results[0]["t_rev"]
    out = []
    for r in results:
        dur = min(r["half"] if r["precessing"] else match, max_revs * r["t_rev"])
        t = r["t"]
        # the window (plus a 2-revolution margin) must lie inside the rigid trajectory
        dur = min(dur, t[-1] - t[0] - 2 * r["t_rev"])
        i0 = int(np.searchsorted(t, t[-1] - dur - 2 * r["t_rev"]))
        i0 = max(0, min(i0, len(t) - 8))
        base = R.BaseMotion(t[i0:] - t[i0], r["xb"][i0:], r["qb"][i0:])
        n_save = 16 if quick else 121
        ts = jnp.linspace(0.0, dur, n_save)
        sol = R.simulate(rod, cp, base, ts)
        disp = np.asarray(R.endpoint_displacement(rod, base, sol))
        stretch, seg = R.arclength_change(sol)
        rig = np.asarray(jnp.stack([R.rigid_state(rod, base, tt).x for tt in ts]))
        out.append(
            dict(
                k=r["k"],
                duration=float(dur),
                duration_revs=float(dur / r["t_rev"]),
                truncated=bool(dur < (r["half"] if r["precessing"] else match)),
                precessing=bool(r["precessing"]),
                theta_max_deg=r["theta_max"],
                theta_ref_reached=r["theta_ref_reached"],
                half_period_revs=(
                    float(r["half"] / r["t_rev"]) if math.isfinite(r["half"]) else None
                ),
                displacement=float(disp[-1]),
                disp_t=disp,
                ts=np.asarray(ts),
                flex=np.asarray(sol.x),
                rigid=rig,
                arclength=float(np.max(np.abs(np.asarray(seg)))),
                steps=int(sol.num_steps),
            )
        )
    return dict(rod=rod, cases=out, source=source, n_seg=n_seg, k_star=k_star)


def run(out: Path, quick: bool) -> dict:
    from ..plots import fig4, write_movie

    out = Path(out)
    res = compute(quick)
    cases = res["cases"]
    ks = [c["k"] for c in cases]
    disp = [c["displacement"] for c in cases]
    arc = [c["arclength"] for c in cases]
    k_star = res["k_star"]
    note = (
        f"base motion: {res['source']}; N = {res['n_seg']} segments, coupling (b) eps = 1.65a, "
        "loads spread per node"
    )
    if any(c["truncated"] for c in cases):
        note += "; windows capped (quick)" if quick else "; some windows capped"
    fig = fig4(ks, disp, k_star=k_star, note=note[:220], arclength=arc)
    save_figure(fig, out / "fig4_flexible_flagellum.png", dpi=150)
    movies = []
    for c in cases:
        if c is cases[0] or not quick:
            step = 1
            p = out / f"movie_flexible_kH_{c['k']:.2f}.gif"
            write_movie(
                p,
                c["ts"][::step],
                c["flex"][::step],
                c["rigid"][::step],
                title=f"k_H = {c['k']:.2f}",
            )
            movies.append(p.name)
    summary = {
        "base_motion_source": res["source"],
        "n_segments": res["n_seg"],
        "coupling": "centreline regularized Stokeslets + rotlets + dipoles "
        "(rod.centreline_coupling: eps = 1.65 a, loads spread over each node's arclength)",
        "endpoint_displacement_um": {f"{c['k']:.2f}": 1e6 * c["displacement"] for c in cases},
        "window_revolutions": {f"{c['k']:.2f}": c["duration_revs"] for c in cases},
        "precessing": {f"{c['k']:.2f}": c["precessing"] for c in cases},
        "window_truncated": {f"{c['k']:.2f}": c["truncated"] for c in cases},
        "half_precession_period_revolutions": {
            f"{c['k']:.2f}": c["half_period_revs"] for c in cases
        },
        "window_end_theta_deg": {f"{c['k']:.2f}": c["theta_max_deg"] for c in cases},
        "window_end_at_theta_ref": {f"{c['k']:.2f}": c["theta_ref_reached"] for c in cases},
        "window_definition": (
            "rod from the rigid configuration over half a precession period (azimuth rate "
            f"fitted over {FIT_REVS} revolutions; capped at {MAX_WINDOW_REVS:g} revolutions in "
            "full mode, 1.5 in quick); orbits: the slowest precessing case's half period; the "
            f"window ends where the rigid amplitude first reaches {THETA_REF_DEG:g} deg, else "
            "at the end of the rigid transient"
        ),
        "max_arclength_change": {
            "ours": float(max(arc)),
            "paper": PAPER_MAX_ARCLENGTH,
            "note": "max |segment strain| over all Fig 4 runs; paper: at most 0.2%",
        },
        "k_star_line": {
            "ours": k_star,
            "paper": KH_STAR,
            "note": "k_H* of the stage swimmer (stability.critical_kh), drawn in Fig 4",
        },
        "movies": movies,
        "implicit_steps": {f"{c['k']:.2f}": c["steps"] for c in cases},
    }
    return summary
