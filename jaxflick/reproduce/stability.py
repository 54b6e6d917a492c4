"""Reproduce stage "stability": k_H*, Floquet multipliers, orbit centre and Fig 3 (b, c, d).

Both modes: regularized-Stokeslet resistance matrices (`stokes.body_resistance` with the
flagellum at the pole, gap 0, and `stokes.flagellum_resistance`, cached on disk) and our own
linear hook response (`hook.linear_response`). Full mode uses the `stokes` default
resolutions; quick mode the same model on the coarser `QUICK_RESOLUTION` (about 8x cheaper
solves; its k_H* is compared with the default's by a validation test), shorter runs and a
coarser sweep. The resolution is written into the summary.
Full mode also reports d ln k_H*/d ln p for the six geometric parameters, through the
Stokeslet assembly (`stability.kh_sensitivities_stokeslet`, default resolution: the same
matrices as k_H*) and through closed-form + RFT (`stability.kh_sensitivities`), ~3 min.
"""

from __future__ import annotations

import pathlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._io import save_figure
from ._paper import KH_STAR

# Static Stokeslet resolution of the full-mode sensitivities
# (`stability.kh_sensitivities_stokeslet`); {} = the `stokes` defaults, the same matrices as
# the full-mode k_H*.
SENSITIVITY_RESOLUTION: dict = {}


def sensitivities(quick: bool) -> dict:
    """Summary entries: d ln k_H*/d ln p through the Stokeslet assembly and through RFT.

    Full mode only (minutes of autodiff through the dense Stokeslet solve); quick mode
    returns {} so the tests stay fast.
    """
    if quick:
        return {}
    import time

    from .. import stability as st

    t0 = time.perf_counter()
    k_s, sens_s = st.kh_sensitivities_stokeslet(**SENSITIVITY_RESOLUTION)
    t_s = time.perf_counter() - t0
    build, table1 = st.geometry_builder()
    k_r, sens_r = st.kh_sensitivities(build, table1)
    return {
        "kh_sensitivities_stokeslet": {
            "kh_star": k_s,
            "d_ln_kh_d_ln_p": sens_s,
            "sum": float(sum(sens_s.values())),
            "resolution": dict(SENSITIVITY_RESOLUTION) or "stokes defaults",
            "note": "forward-mode autodiff through the regularized-Stokeslet mesh, assembly "
            "and LU solve + implicit derivative of rho(k*, p) = 1; the sum is 0 by scale "
            "invariance (k* is dimensionless)",
        },
        "kh_sensitivities_rft": {
            "kh_star": k_r,
            "d_ln_kh_d_ln_p": sens_r,
            "note": "same, through the closed-form spheroid + resistive-force-theory matrices",
        },
        "timings": {"kh_sensitivities_stokeslet_s": round(t_s, 2)},
    }


# Quick mode: the same model on coarser meshes (body points; flagellum points per ring, the
# ring spacing following them, at most 1.3 filament radii apart).
QUICK_RESOLUTION = {
    "body_kwargs": {"n": 200},
    "flagellum_kwargs": {"n_per_ring": 5, "max_spacing_ratio": 1.3},
}


def build_swimmer(quick: bool, hook_model=None):
    """The Table I mean-geometry swimmer of the stage and a description of its resolution.

    **Returns:** `(swimmer, source)`, `source` a string naming the model and resolution.
    """
    from .. import params, swim

    body, flag, fluid = params.CellBody(), params.Flagellum(), params.Fluid()
    resolution = QUICK_RESOLUTION if quick else {}
    sw = swim.Swimmer.from_params(body, flag, fluid, hook_model, **resolution)
    detail = (
        f"body n = {resolution['body_kwargs']['n']}, flagellum "
        f"{resolution['flagellum_kwargs']['n_per_ring']} points per ring"
        if quick
        else "stokes default resolutions"
    )
    return sw, (
        "regularized Stokeslets (stokes.body_resistance, gap 0; stokes.flagellum_resistance; "
        f"{detail})"
    )


def stage_critical(quick: bool):
    """`stability.critical_kh` of the stage swimmer (`build_swimmer(quick)`), cached on disk.

    The stability and flexible stages both need it; the entry is keyed by the mode and the
    package code (`_cache.code_hash`), which determine the swimmer, so whichever stage comes
    second reads it instead of compiling and running the search again.
    **Returns:** `stability.CriticalResult`.
    """
    from .. import stability as st
    from .._cache import cached_arrays

    def compute():
        crit = st.critical_kh(build_swimmer(quick)[0])
        return {f: getattr(crit, f) for f in _CRITICAL_FIELDS}

    arrays = cached_arrays(
        "stage_critical_kh", {"stage": "stability", "quick": bool(quick)}, compute
    )
    return st.CriticalResult(**{f: jnp.asarray(arrays[f]) for f in _CRITICAL_FIELDS})


_CRITICAL_FIELDS = (
    "k_h",
    "newton_steps",
    "bracket",
    "multipliers",
    "multipliers_below",
    "multipliers_above",
    "complex_pair",
    "result",
)


def compute(quick: bool) -> dict:
    """Everything Fig 3 and the summary need, as a dict (see `plots.fig3`)."""
    from .. import stability as st

    sw, source = build_swimmer(quick)
    crit = stage_critical(quick)
    k_star = float(crit.k_h)
    flo = {k: st.floquet(sw, k) for k in (1.0, 0.36)}
    spr = 16
    n_k, n_rev = (40, 60.0) if quick else (64, 300.0)
    # one vmapped sweep (one compilation) also gives the panel (b), (c) trajectories
    ks = np.unique(np.concatenate([np.linspace(0.3, 1.0, n_k - 2), [0.36, 1.0]]))
    sweep = st.precession_sweep(
        sw, ks, n_revolutions=n_rev, samples_per_revolution=spr, keep_trajectories=True
    )
    trs = sweep.trajectories

    def pick(k):
        i = int(np.argmin(np.abs(ks - k)))
        return jax.tree_util.tree_map(lambda x: x[i], trs)

    traj_b, traj_c = pick(1.0), pick(0.36)
    n_b = n_c = n_rev
    # The sense of the phi_M rotation (docs/references.md pitfall): the inconsistent, reversed sense
    # for comparison with the paper's amplitude (full mode only).
    reversed_max = float("nan")
    if not quick:
        from .. import swim

        rev = eqx.tree_at(lambda m: m.hook_model, sw, swim.LinearHook(reverse_phi=True))
        tr_rev = swim.simulate(
            rev, 0.36, n_rev, samples_per_revolution=spr, throw=False, max_steps=int(100 * n_rev)
        )
        reversed_max = float(np.nanmax(np.asarray(tr_rev.theta)))
    below = (ks < k_star) & np.asarray(sweep.success)
    return dict(
        swimmer=sw,
        source=source,
        crit=crit,
        k_star=k_star,
        floquet=flo,
        traj_b=traj_b,
        traj_c=traj_c,
        k_b=1.0,
        k_c=0.36,
        samples_per_rev=spr,
        transient_b=n_b - 2,
        last_b=2,
        transient_c=n_c * 0.7,
        last_c=n_c * 0.3,
        k_sweep=ks,
        theta_min=np.asarray(sweep.theta_min),
        theta_max=np.asarray(sweep.theta_max),
        radius=np.asarray(sweep.radius),
        max_deflection=float(np.max(np.asarray(sweep.theta_max)[below]))
        if np.any(below)
        else float("nan"),
        n_revolutions_sweep=n_rev,
        reversed_max=reversed_max,
        n_failed=int(np.sum(~np.asarray(sweep.success))),
        k_failed_max=float(np.max(ks[~np.asarray(sweep.success)]))
        if np.any(~np.asarray(sweep.success))
        else float("nan"),
        motor_torque=float(sw.motor.torque),
    )


def _c(z):
    z = complex(z)
    return [round(z.real, 6), round(z.imag, 6)]


def run(out: pathlib.Path, quick: bool) -> dict:
    """Write fig3.png into `out` and return the summary entries (k_H*, multipliers, theta*)."""
    from ..plots import fig3

    out = pathlib.Path(out)
    d = compute(quick)
    save_figure(fig3(d), out / "fig3.png", dpi=130)
    crit, flo = d["crit"], d["floquet"]
    return sensitivities(quick) | {
        "resistance_source": d["source"],
        "resolution": QUICK_RESOLUTION if quick else "stokes defaults",
        "hook_model": "linear, our coefficients (hook.linear_response, anchored fit, m_max 0.5)",
        "kh_star": {
            "ours": d["k_star"],
            "paper": KH_STAR,
            "note": "root of max|Floquet multiplier| - 1 by Newton with implicit derivative; "
            f"{int(crit.newton_steps)} Newton steps; {d['source']}",
        },
        "multipliers_at_kh_star": [_c(z) for z in np.asarray(crit.multipliers)],
        "multipliers_below_kh_star": [_c(z) for z in np.asarray(crit.multipliers_below)],
        "multipliers_above_kh_star": [_c(z) for z in np.asarray(crit.multipliers_above)],
        "neimark_sacker_complex_pair": bool(crit.complex_pair),
        "multipliers_kh_1.0": [_c(z) for z in np.asarray(flo[1.0].multipliers)],
        "multipliers_kh_0.36": [_c(z) for z in np.asarray(flo[0.36].multipliers)],
        "theta_star_deg": {
            "ours": float(np.degrees(max(float(f.theta_star) for f in flo.values()))),
            "paper": 0.01,
            "note": "orbit centre (time-mean axis over one revolution), max over k_H = 1, 0.36;"
            " paper: theta* < 0.01 deg",
        },
        "orbit_theta_deg_kh_1.0": float(np.degrees(flo[1.0].theta_range[1])),
        "max_precession_deflection_deg": {
            "ours": float(np.degrees(d["max_deflection"])),
            "paper": 60.0,
            "note": "largest theta_max over the sweep for k_H < k_H* after "
            f"{d['n_revolutions_sweep']:.0f} revolutions from the axis; paper: 'well below "
            "60 deg'. Beyond ~55 deg the linear hook fit itself is outside its validity.",
        },
        "theta_max_kh_0.36_deg": float(np.degrees(np.nanmax(np.asarray(d["traj_c"].theta)))),
        "theta_max_kh_0.36_reversed_phi_sense_deg": {
            "ours": float(np.degrees(d["reversed_max"])) if quick is False else None,
            "paper": 60.0,
            "note": "same run with the phi_M rotation of Eq 6 in the sense opposite to our "
            "hook solution (LinearHook(reverse_phi=True)); NaN in quick mode",
        },
        "sweep_runs_stopped": {
            "count": d["n_failed"],
            "largest_k_h": d["k_failed_max"] if np.isfinite(d["k_failed_max"]) else None,
            "note": "runs whose flagellum swung so far (theta -> 180 deg, far outside the "
            "linear hook's validity) that the step limit was reached; excluded from the max "
            "deflection and drawn as gaps in Fig 3d",
        },
    }
