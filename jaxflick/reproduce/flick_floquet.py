"""Reproduce stage `flick-floquet` (beyond the paper): the onset of the flick in the coupled
body + hook + flagellum model by Floquet analysis of the forward run.

`flick.critical_kh`: the relative periodic orbit of the forward run (Newton-Krylov on the
once-per-revolution return map), its leading Floquet multipliers (Arnoldi) and the k_H**
where the leading pair leaves the unit circle (Illinois iteration on max|multiplier| - 1).
Full mode: the coupled model's default resolution (hook 20, flagellum 30, body 200 points),
192 map steps per revolution, and a second search at the "helix" resolution (hook 6,
flagellum 30, body 100: the smallest whose flagellum resolves the helix; no side analyses)
for the change of k_H** with resolution; quick mode: the small test resolution (flagellum 6
segments, not a helix) with 96 steps, one resolution (the change is not computed; the
change to still finer resolutions is estimated apart by single analyses:
benchmarks/flick_floquet_resolution.py). Writes
fig_flick_floquet.png (multipliers on both sides of the onset, max|multiplier| against
k_H, the critical mode) and compares k_H** with two rigid-flagellum k_H*: that of the
paper's Eq 7 swimmer built from the coupled model's own discretization
(`flick.rigid_flagellum_swimmer`, the like-for-like reference: at the small resolution the
flagellum's 6 segments do not resolve the helix and this k_H* is far below the converged
one) and that of the `stability` stage's surface-Stokeslet swimmer, both computed here. An
opt-in stage in both modes (`--stages flick-floquet`): about an hour in full mode on 2
cores (8 analyses at the default resolution, ~5 at the helix one).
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
#: full mode's second resolution and its bracket, as multiples of the first's k_H**
COARSER = "helix"
COARSER_RANGE = (0.97, 1.06)


def run(out: Path, quick: bool) -> dict:
    from .. import stability
    from ..flick import (
        DEFAULT_PIECES,
        DEFAULT_STEPS,
        RESOLUTIONS,
        critical_kh,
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
    change = None
    if not quick:
        nh_c, nf_c, nb_c = RESOLUTIONS[COARSER]
        coarse = critical_kh(
            flick_swimmer(n_hook=nh_c, n_flagellum=nf_c, n_body=nb_c),
            k_range=tuple(f * float(crit.k_h) for f in COARSER_RANGE),
            probe=None,
            n_steps=n_steps,
            pieces=pieces,
            k_tol=K_TOL[quick],
            progress=True,
        )
        change = {
            "coarser_resolution": dict(n_hook=nh_c, n_flagellum=nf_c, n_body=nb_c),
            "coarser_kh_star": float(coarse.k_h),
            "change": float(crit.k_h) / float(coarse.k_h) - 1.0,
            "note": f"k_H** at this stage's resolution over that at the {COARSER!r} one, - 1",
        }
    rigid, _ = build_swimmer(quick=False)  # the stability stage's full-mode model
    k_rigid = float(stability.critical_kh(rigid).k_h)
    k_same = float(stability.critical_kh(rigid_flagellum_swimmer(model)).k_h)
    k_star = float(crit.k_h)
    x, d = mode_shape(model, crit.analysis)
    below, above = (k_star * (1 - PROBE), k_star * (1 + PROBE))
    note = (
        f"coupled model at hook/flagellum/body {n_hook}/{n_flag}/{n_body} points, "
        f"{n_steps * pieces} map steps per revolution, constant motor torque"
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
            "resolution); its change with resolution: coupled_kh_star_resolution_change "
            "(full mode only)",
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
