"""Reproduce stage `flick-floquet` (beyond the paper): the onset of the flick in the coupled
body + hook + flagellum model by Floquet analysis of the forward run.

`flick.critical_kh`: the relative periodic orbit of the forward run (Newton-Krylov on the
once-per-revolution return map), its leading Floquet multipliers (Arnoldi) and the k_H**
where the leading pair leaves the unit circle (Illinois iteration on max|multiplier| - 1).
Full mode: the coupled model's default resolution (hook 20, flagellum 30, body 200 points),
192 map steps per revolution, and then the "fine" one (hook 40, flagellum 40, body 400) by
the secant iteration from the default's k_H** and its slope (`flick.critical_kh_secant`;
no side analyses) for the change of k_H** with resolution; quick mode: the small test
resolution (flagellum 6 segments, not a helix) with 96 steps, one resolution (the change is
not computed). Writes
fig_flick_floquet.png (multipliers on both sides of the onset, max|multiplier| against
k_H, the critical mode) and compares k_H** with two rigid-flagellum k_H*: that of the
paper's Eq 7 swimmer built from the coupled model's own discretization
(`flick.rigid_flagellum_swimmer`, the like-for-like reference: at the small resolution the
flagellum's 6 segments do not resolve the helix and this k_H* is far below the converged
one) and that of the `stability` stage's surface-Stokeslet swimmer, both computed here. An
opt-in stage in both modes (`--stages flick-floquet`): hours in full mode on 2 cores (7
analyses at the default resolution, 2 or 3 at the fine one, where a JVP of the return map
costs several times the default's: benchmarks/results_flick_floquet_onset_fine.md).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._io import save_figure
from ._paper import KH_STAR

RESOLUTION = {False: "default", True: "small"}
#: soft end unstable, stiff end stable (benchmarks/results_flick_floquet_onset_default.md,
#: results_flick_onset_trace.md)
K_RANGE = {False: (0.64, 0.72), True: (0.35, 0.45)}
K_TOL = {False: 2e-4, True: 1e-3}
PROBE = 0.05  # the side analyses at k_H** (1 -+ PROBE)
#: full mode's second resolution (its search starts from the first's k_H**), its k_tol and
#: its orbits' Newton tolerance (the nondimensional residual; there Newton converges slowly,
#: benchmarks/results_flick_floquet_onset_fine.md)
FINER = "fine"
FINER_K_TOL = 1e-3
FINER_NEWTON_TOL = 1e-8


def run(out: Path, quick: bool) -> dict:
    from .. import stability
    from ..flick import (
        DEFAULT_PIECES,
        DEFAULT_STEPS,
        RESOLUTIONS,
        critical_kh,
        critical_kh_secant,
        flick_swimmer,
        mode_shape,
        rigid_flagellum_swimmer,
    )
    from ..plots import fig_flick_floquet
    from .stability import build_swimmer

    out = Path(out)
    n_hook, n_flag, n_body = RESOLUTIONS[RESOLUTION[quick]]
    model = flick_swimmer(n_hook=n_hook, n_flagellum=n_flag, n_body=n_body)
    # full mode: the default map; quick mode: half its steps per piece
    n_steps, pieces = (DEFAULT_STEPS // 2 if quick else DEFAULT_STEPS), DEFAULT_PIECES
    crit = critical_kh(
        model,
        k_range=K_RANGE[quick],
        probe=PROBE,
        n_steps=n_steps,
        pieces=pieces,
        k_tol=K_TOL[quick],
        progress=True,
    )
    k_star = float(crit.k_h)
    change = None
    if not quick:
        # the slope -d max|multiplier| / d k_H from the side analyses at (1 -+ PROBE) k_H**
        sides = (crit.multipliers_below, crit.multipliers_above)
        rho_below, rho_above = (float(np.abs(np.asarray(z)[0])) for z in sides)
        slope = (rho_below - rho_above) / (2 * PROBE * k_star)
        nh_f, nf_f, nb_f = RESOLUTIONS[FINER]
        fine = critical_kh_secant(
            flick_swimmer(n_hook=nh_f, n_flagellum=nf_f, n_body=nb_f),
            k_star,
            slope,
            n_steps=n_steps,
            pieces=pieces,
            k_tol=FINER_K_TOL,
            progress=True,
            tol=FINER_NEWTON_TOL,
        )
        change = {
            "finer_resolution": dict(n_hook=nh_f, n_flagellum=nf_f, n_body=nb_f),
            "finer_kh_star": float(fine.k_h),
            "finer_k_tol": FINER_K_TOL,
            "finer_newton_tol": FINER_NEWTON_TOL,
            "finer_analyses": int(fine.analyses),
            "finer_bracketed": fine.bracketed,
            "change": float(fine.k_h) / k_star - 1.0,
            "note": f"k_H** at the {FINER!r} resolution over that at this stage's, - 1",
        }
    rigid, _ = build_swimmer(quick=False)  # the stability stage's full-mode model
    k_rigid = float(stability.critical_kh(rigid).k_h)
    k_same = float(stability.critical_kh(rigid_flagellum_swimmer(model)).k_h)
    x, d = mode_shape(model, crit.analysis)
    below, above = (k_star * (1 - PROBE), k_star * (1 + PROBE))
    note = (
        f"coupled model at hook/flagellum/body {n_hook}/{n_flag}/{n_body} points, "
        f"{n_steps * pieces} map steps per revolution, constant motor torque"
    )
    if change is not None:
        note += (
            f"; at {nh_f}/{nf_f}/{nb_f} points k_H** = {change['finer_kh_star']:.4f} "
            f"({100 * change['change']:+.2f}%)"
        )
    fig = fig_flick_floquet(
        [
            dict(k_h=below, multipliers=np.asarray(crit.multipliers_below)),
            dict(k_h=k_star, multipliers=np.asarray(crit.multipliers)),
            dict(k_h=above, multipliers=np.asarray(crit.multipliers_above)),
        ],
        dict(k_h=np.asarray(crit.k_values), rho=np.asarray(crit.spectral_radii)),
        dict(k_h=k_star, centreline=x, displacement=d, n_hook=n_hook),
        k_star=k_star,
        rigid_k_star=k_same,
        note=note,
    )
    save_figure(fig, out / "fig_flick_floquet.png")
    lead = complex(crit.multipliers[0])
    return {
        "resolution": dict(
            n_hook=n_hook,
            n_flagellum=n_flag,
            n_body=n_body,
            steps_per_revolution=n_steps * pieces,
            k_tol=K_TOL[quick],
        ),
        "coupled_kh_star": {
            "ours": k_star,
            "paper": KH_STAR,
            "note": f"k_H** of the coupled model (flexible hook and flagellum, free body) at "
            f"the {RESOLUTION[quick]!r} resolution vs the paper's rigid-flagellum k_H*; read "
            "it against rigid_kh_star_same_resolution (the paper's model at this "
            "resolution); its change to the finer resolution: "
            "coupled_kh_star_resolution_change (full mode only)",
        },
        "coupled_kh_star_resolution_change": change,
        "rigid_kh_star": k_rigid,
        "rigid_kh_star_same_resolution": k_same,
        "coupled_over_rigid_same_resolution": k_star / k_same,
        "critical_multiplier": [lead.real, lead.imag],
        "complex_pair": bool(crit.complex_pair),
        "frequency_hz": float(crit.frequency),
        "period_ms": 1e3 * float(crit.period),
        "spectral_radius_below": float(np.abs(np.asarray(crit.multipliers_below)[0])),
        "spectral_radius_above": float(np.abs(np.asarray(crit.multipliers_above)[0])),
        "k_values": [float(k) for k in np.asarray(crit.k_values)],
        "spectral_radii": [float(r) for r in np.asarray(crit.spectral_radii)],
        "analyses": int(crit.analyses),
        "jvps": int(crit.jvps),
    }
