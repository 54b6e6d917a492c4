"""Reproduce stage `flick` (beyond the paper): the coupled body + flexible hook + flagellum.

Runs `jaxflick.flick.run_flick` from a 2.9 deg hook tilt. Full mode: k_H = 0.35, 0.45, 0.55,
0.7 for 15 ms each (~17 revolutions), the growth rate of the hook-deflection amplitude of
each and the onset k_H where it changes sign (compared with the linearized k_H*), plus an
unwound-like soft hook (k_H = 0.18, EI_u at 2000 pN nm) up to 0.4 ms, before the hook
collapse our model shows at ~0.45 ms (issue 8 note). Writes the hook-deflection figure, the
trajectory and a movie of the first run. Quick mode: a 0.3 ms stiff-hook (k_H = 1) window at
the quick resolution (a check that the coupled model runs; no flick).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SOFT, STIFF = 0.18, 1.0
ONSET_KS = (0.35, 0.45, 0.55, 0.7)  # full mode: 15 ms each, growth rate of the hook amplitude


def run(out: Path, quick: bool) -> dict:
    from ..flick import growth_rate, onset, run_flick
    from ..plots._flick import fig_flick_deflection, fig_flick_trajectory, write_run_movie

    out = Path(out)
    if quick:
        cases = [(STIFF, 0.3e-3, 7)]
        resolution = "quick"
    else:
        cases = [(k, 15e-3, 61) for k in ONSET_KS] + [(SOFT, 0.4e-3, 9)]
        resolution = "default"
    runs, summary, rates = [], {}, {}
    for k_h, dur, n_save in cases:
        r = run_flick(k_h, duration=dur, n_save=n_save, resolution=resolution)
        runs.append(dict(k_h=k_h, ts=r["ts"], angle=r["hook_angle"], r=r))
        summary[f"k_h_{k_h:g}"] = dict(
            duration_ms=1e3 * dur,
            max_flagellum_deflection_deg=float(np.max(r["flagellum_angle"])),
            max_hook_deflection_deg=float(np.max(r["hook_angle"])),
            final_reorientation_deg=float(r["reorientation"][-1]),
            flick=bool(np.max(r["flagellum_angle"]) >= 60.0),
            steps=r["num_steps"],
            wall_time_s=r["wall_time"],
        )
        if dur >= 10e-3:
            rates[k_h] = growth_rate(r["ts"], r["hook_angle"])
            summary[f"k_h_{k_h:g}"]["growth_rate_per_s"] = rates[k_h]
    result = {}
    k_on = float("nan")
    if rates:
        k_on = onset(list(rates), list(rates.values()))
        result["onset_k_h"] = dict(
            ours=k_on,
            paper=0.552,
            note=(
                "onset of growth of the hook deflection amplitude in the coupled model "
                "(flexible hook and flagellum, body interaction; 15 ms runs at k_H = "
                + ", ".join(f"{k:g}" for k in rates)
                + ", sign change interpolated) vs the paper's linearized k_H* (ours 0.550)"
            ),
        )
    note = f"resolution (hook, flagellum, body) = {runs[0]['r']['resolution']}"
    if quick:
        note += "; quick: 0.3 ms stiff-hook window, no flick"
    shown = [r for r in runs if r["ts"][-1] >= 1e-3] or runs
    fig = fig_flick_deflection(
        shown, onset=k_on, k_star=None, note=note, ylabel="hook deflection (deg)"
    )
    fig.savefig(out / "fig_flick_deflection.png", dpi=150)
    first = runs[0]["r"]
    k_first = runs[0]["k_h"]
    fig = fig_flick_trajectory(
        first["centre"],
        first["axis"],
        first["ts"],
        title=f"k_H = {k_first:g}: body-centre trajectory",
    )
    fig.savefig(out / "fig_flick_trajectory.png", dpi=150)
    movie = out / "movie_flick.gif"
    write_run_movie(movie, first, title=f"k_H = {k_first:g}")
    result.update(
        runs=summary,
        resolution=list(first["resolution"]),
        figures=["fig_flick_deflection.png", "fig_flick_trajectory.png"],
        movies=[movie.name],
        note=(
            "beyond the paper: no flick (>= 60 deg) is simulated yet: below the onset the "
            "amplitude grows slowly, and the soft hook (k_H = 0.18) collapses at ~0.45 ms; "
            "reorientation against body size not computed (issue 8)"
        ),
    )
    return result
