"""Reproduce stage `flick` (beyond the paper): the coupled body + flexible hook + flagellum.

Runs `jaxflick.flick.run_flick` (torque-speed motor law, steric contact, runs end where the
rod leaves the model's validity). Full mode:
- onset: k_H = 0.35, 0.45, 0.55, 0.7 for 15 ms each (~17 revolutions) from a 2.9 deg hook
  tilt, the growth rate of the hook-deflection amplitude of each and the onset k_H where it
  changes sign (rtol 1e-3, whose damping of the growing mode puts it well below the Floquet
  onset k_H** of the `flick-floquet` stage; kept as the transient-based estimate);
- flicks: k_H = 0.25 (15 ms) and 0.3 (20 ms) from a 17 deg hook tilt at the default
  resolution with the third-order stepper at rtol 1e-3 (converged: `FLICK_RESOLUTION`,
  `FLICK_STEPPER`, `FLICK_RTOL`), with the first
  time the flagellum deflection reaches 60 deg and the body's reorientation then;
- the reorientation against body size (k_H = 0.25, body lengths 2.4, 3.2 (Table I), 4.0 um;
  15, 15, 20 ms);
- winding: k_H = 0.25 stiffening toward the wound hook's k_H = 1.1 (EI_w at 2000 pN nm).
Writes the flick deflection figure, the onset figure, the trajectory, the reorientation
figure and a movie of the k_H = 0.25 flick. Quick mode: a 0.3 ms stiff-hook (k_H = 1)
window at the quick resolution (a check that the coupled model runs; no flick). The stage
is opt-in in both modes (`reproduce.OPT_IN`: `--stages flick`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import finite_or_none, save_figure
from ._paper import KH_STAR

STIFF = 1.0
ONSET_KS = (0.35, 0.45, 0.55, 0.7)  # 15 ms each, growth rate of the hook amplitude
FLICK_RUNS = ((0.25, 15e-3), (0.3, 20e-3))  # (k_H, duration s) from a large tilt
FLICK_TILT = 0.3  # rad (17 deg)
WIND_DURATION = 15e-3
#: the flick runs' resolution, stepper and step control, converged
#: (benchmarks/results_flick_resolution.md: the flick time changes by < 1.5% to finer
#: flagellum, body or hook; ROS34PW2 at rtol 1e-3 is within 0.1% of itself at 1e-4 and of ROS2
#: at 1e-4 and 1e-5, in about half ROS2's time at 1e-4; ROS2 at 1e-3 delays it by 10%)
FLICK_RESOLUTION = "default"  # (20, 30, 200)
FLICK_STEPPER = "ros34pw2"
FLICK_RTOL = 1e-3
BODY_RUNS = ((2.4e-6, 15e-3), (3.2e-6, 15e-3), (4.0e-6, 20e-3))  # (length m, duration s)
WOUND_K_H = 1.1  # EI_w = 2.2e-25 N m^2 at 2000 pN nm


def _summary(r, dur):
    fa = r.flagellum_angle
    return dict(
        duration_ms=1e3 * dur,
        simulated_ms=1e3 * float(r.ts[-1]),
        max_flagellum_deflection_deg=float(np.max(fa)),
        max_hook_deflection_deg=float(np.max(r.hook_angle)),
        final_reorientation_deg=float(r.reorientation[-1]),
        flick=bool(np.isfinite(r.flick_time)),
        flick_time_ms=finite_or_none(1e3 * r.flick_time),
        flick_reorientation_deg=finite_or_none(r.flick_reorientation),
        max_motor_rate_hz=float(np.max(np.abs(r.motor_rate))),
        stopped_invalid_ms=finite_or_none(1e3 * r.stop_time),
        steps=r.num_steps,
    )


def run(out: Path, quick: bool) -> dict:
    from ..flick import growth_rate, onset, run_flick
    from ..params import CellBody
    from ..plots import (
        fig_flick_deflection,
        fig_flick_reorientation,
        fig_flick_trajectory,
        write_run_movie,
    )

    out = Path(out)
    resolution = "quick" if quick else "default"
    summary, rates, result = {}, {}, {}
    if quick:
        r = run_flick(STIFF, duration=0.3e-3, n_save=7, resolution=resolution)
        summary[f"k_h_{STIFF:g}"] = _summary(r, 0.3e-3)
        shown = [dict(k_h=STIFF, ts=r.ts, angle=r.flagellum_angle)]
        movie_run, movie_title = r, f"k_H = {STIFF:g}"
    else:
        onset_shown = []
        for k_h in ONSET_KS:
            r = run_flick(k_h, duration=15e-3, n_save=61, resolution=resolution)
            summary[f"k_h_{k_h:g}"] = _summary(r, 15e-3)
            onset_shown.append(dict(k_h=k_h, ts=r.ts, angle=r.hook_angle))
            rates[k_h] = growth_rate(r.ts, r.hook_angle)
            summary[f"k_h_{k_h:g}"]["growth_rate_per_s"] = rates[k_h]
        k_on = onset(list(rates), list(rates.values()))
        fig = fig_flick_deflection(
            onset_shown,
            onset=k_on,
            note=f"15 ms from a 2.9 deg tilt, (hook, flagellum, body) = {r.resolution}, "
            "rtol 1e-3: damps the growing mode",
            ylabel="hook deflection (deg)",
        )
        save_figure(fig, out / "fig_flick_onset.png", dpi=150)
        result["onset_k_h"] = dict(
            ours=k_on,
            paper=KH_STAR,
            note=(
                "onset of growth of the hook deflection amplitude in the coupled model "
                "(flexible hook and flagellum, body interaction; 15 ms runs at k_H = "
                + ", ".join(f"{k:g}" for k in rates)
                + ", rtol 1e-3, sign change interpolated) vs the paper's linearized k_H*; "
                "the step control damps the growing mode, so this lies well below the "
                "Floquet onset (coupled_kh_star, flick-floquet stage)"
            ),
        )

        def tilted(k_h, dur, **kw):  # a flick run: 17 deg tilt, saved every 0.1 ms
            return run_flick(
                k_h,
                duration=dur,
                n_save=1 + round(dur / 1e-4),
                resolution=FLICK_RESOLUTION,
                tilt=FLICK_TILT,
                rtol=FLICK_RTOL,
                stepper=FLICK_STEPPER,
                **kw,
            )

        shown, flicks = [], {}
        for k_h, dur in FLICK_RUNS:
            r = flicks[k_h] = tilted(k_h, dur)
            summary[f"flick_k_h_{k_h:g}"] = _summary(r, dur)
            shown.append(dict(k_h=k_h, ts=r.ts, angle=r.flagellum_angle))
        wound = tilted(0.25, WIND_DURATION, wound_k_h=WOUND_K_H, tau=2e-3)
        summary["winding_0.25_to_1.1_tau_2ms"] = _summary(wound, WIND_DURATION)
        shown.append(
            dict(
                k_h=0.2501,
                ts=wound.ts,
                angle=wound.flagellum_angle,
                label=(f"$k_H$ = 0.25 -> {WOUND_K_H:g} (winding, tau = 2 ms)"),
            )
        )
        reo, flicked = [], []
        for length, dur in BODY_RUNS:
            table_i = np.isclose(length, float(CellBody().length)) and dur == 15e-3
            r = flicks[0.25] if table_i else tilted(0.25, dur, body=CellBody(length=length))
            s = _summary(r, dur)
            summary[f"body_{1e6 * length:.1f}um_k_h_0.25"] = s
            reo.append(s["flick_reorientation_deg"] if s["flick"] else s["final_reorientation_deg"])
            flicked.append(s["flick"])
        best = max(flicks.values(), key=lambda r: float(np.max(r.flagellum_angle)))
        result["flick_flagellum_deflection_deg"] = dict(
            ours=float(np.max(best.flagellum_angle)),
            paper=90.0,
            note=(
                "largest flagellum deflection of the flick runs (k_H = "
                + ", ".join(f"{k:g}" for k in flicks)
                + ", Table I body) vs the ~90 deg seen in flicks (paper §I, Son et al.); "
                "each run ends at its duration or where the rod leaves the model"
            ),
        )
        lengths = [length for length, _ in BODY_RUNS]
        fig = fig_flick_reorientation(
            lengths,
            reo,
            flicked=flicked,
            note="k_H = 0.25, 17 deg initial hook tilt; body turn when the flagellum is at 60 deg",
        )
        save_figure(fig, out / "fig_flick_reorientation.png", dpi=150)
        result["reorientation_vs_body_length"] = dict(
            body_length_um=[1e6 * x for x in lengths],
            reorientation_deg=reo,
            at_flick=flicked,
        )
        movie_run, movie_title = flicks[0.25], "k_H = 0.25"
    note = f"resolution (hook, flagellum, body) = {movie_run.resolution}"
    if quick:
        note += "; quick: 0.3 ms stiff-hook window, no flick"
    else:
        note += (
            f"; from a {np.degrees(FLICK_TILT):.0f} deg hook tilt, {FLICK_STEPPER} at rtol "
            f"{FLICK_RTOL:g}"
        )
    fig = fig_flick_deflection(shown, note=note)
    save_figure(fig, out / "fig_flick_deflection.png", dpi=150)
    fig = fig_flick_trajectory(
        movie_run.centre,
        movie_run.axis,
        movie_run.ts,
        title=f"{movie_title}: body-centre trajectory",
    )
    save_figure(fig, out / "fig_flick_trajectory.png", dpi=150)
    movie = out / "movie_flick.gif"
    write_run_movie(movie, movie_run, title=movie_title)
    figures = ["fig_flick_deflection.png", "fig_flick_trajectory.png"]
    if not quick:
        figures += ["fig_flick_onset.png", "fig_flick_reorientation.png"]
    result.update(
        runs=summary,
        resolution=list(movie_run.resolution),
        flick_rtol=None if quick else FLICK_RTOL,
        flick_stepper=None if quick else FLICK_STEPPER,
        figures=figures,
        movies=[movie.name],
        note=(
            "beyond the paper; runs end where the rod leaves the model's validity "
            "(flick.hook_contact)"
        ),
    )
    return result
