"""Reproduce stage `flick` (beyond the paper): the coupled body + flexible hook + flagellum.

Runs `jaxflick.flick.run_flick` from a 2.9 deg hook tilt: a stiff hook (k_H = 1, stable
forward run) and, in full mode, an unwound-like soft hook (k_H = 0.18, EI_u at 2000 pN nm)
up to 0.4 ms, before the hook collapse our model shows at ~0.45 ms (issue 8 note: the motor
then spins up without bound under the constant torque). Writes the hook-deflection figure,
the trajectory and a movie of the first run. Quick mode: a 0.3 ms stiff-hook window at the
quick resolution (a check that the coupled model runs; no flick).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

SOFT, STIFF = 0.18, 1.0


def run(out: Path, quick: bool) -> dict:
    from ..flick import run_flick
    from ..plots._flick import fig_flick_deflection, fig_flick_trajectory, write_flick_movie

    out = Path(out)
    if quick:
        cases = [(STIFF, 0.3e-3, 7)]
        resolution = "quick"
    else:
        cases = [(STIFF, 3e-3, 31), (SOFT, 0.4e-3, 9)]
        resolution = "default"
    runs, summary = [], {}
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
    note = f"resolution (hook, flagellum, body) = {runs[0]['r']['resolution']}"
    if quick:
        note += "; quick: 0.3 ms stiff-hook window, no flick"
    fig = fig_flick_deflection(runs, note=note, ylabel="hook deflection (deg)")
    fig.savefig(out / "fig_flick_deflection.png", dpi=150)
    first = runs[0]["r"]
    fig = fig_flick_trajectory(
        first["centre"], first["axis"], first["ts"], title=f"k_H = {STIFF}: body-centre trajectory"
    )
    fig.savefig(out / "fig_flick_trajectory.png", dpi=150)
    m = first["model"]
    movie = out / "movie_flick.gif"
    write_flick_movie(
        movie,
        first["ts"],
        first["rod_x"],
        first["centre"],
        first["axis"],
        m.body.a,
        m.body.b,
        n_hook=m.n_hook,
        title=f"k_H = {STIFF}",
    )
    return dict(
        runs=summary,
        resolution=list(first["resolution"]),
        figures=["fig_flick_deflection.png", "fig_flick_trajectory.png"],
        movies=[movie.name],
        note=(
            "beyond the paper: no paper numbers to compare; no flick is simulated yet (the soft "
            "hook collapses at ~0.45 ms); the onset k_H of the full model and the "
            "reorientation against body size are not computed (issue 8)"
        ),
    )
