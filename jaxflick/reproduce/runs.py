"""Stage "runs": per-run hook loads and k_H*, Figs 1 and 5, stiffness fits (paper §I.A, §III.C).

Fed by the SYNTHETIC stand-in run table (`jaxflick/data/synthetic_runs.csv`; the per-run data
of Son et al. 2013 are not available): every summary entry carries `"synthetic": true` and the
figures say so. Nothing here is a measurement; the paper's statements about its runs are
compared as targets only.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .. import fit, runs
from ..params import EI_EULER_SON, EI_UNWOUND, EI_UNWOUND_SD, EI_WOUND, EI_WOUND_SD
from ..plots._runs import fig1_runs, fig5_runs

L_H = 100e-9

# (runs per phase or None for all, Stokeslet keywords, critical_kh keywords, bootstrap refits)
_QUICK = dict(
    n_per_phase=1, stokes={"n_body": 150}, kstar={"n_scan": 4, "n_steps": 16}, n_bootstrap=0
)
_FULL = dict(n_per_phase=None, stokes={}, kstar={}, n_bootstrap=200)


def _select(table: runs.Runs, n_per_phase):
    if n_per_phase is None:
        return table
    pre = np.flatnonzero(np.asarray(table.pre_flick))[:n_per_phase]
    post = np.flatnonzero(~np.asarray(table.pre_flick))[:n_per_phase]
    return table.take(list(pre) + list(post))


def _cmp(ours, paper, note, unit=""):
    out = {"ours": ours, "paper": paper, "note": note, "synthetic": True}
    if unit:
        out["unit"] = unit
    return out


def compute(quick: bool, *, table: runs.Runs | None = None, progress: bool = True) -> dict:
    """Every per-run quantity and fit of the stage, as arrays and `StiffnessFit`s (no files).

    **Arguments:** `quick` (small sizes); `table` (default: the shipped synthetic runs);
    `progress` (tqdm bars).

    **Returns:** dict with `runs`, `stokes` and `rft` loads, `kh_star`, `classes`
    (`runs.classify` with the Stokeslet loads, EI_u / EI_w), `classes_rft`, and `fits`
    (name -> `StiffnessFit`).
    """
    cfg = _QUICK if quick else _FULL
    table = runs.load_synthetic_runs() if table is None else table
    table = _select(table, cfg["n_per_phase"])
    rft_loads = runs.hook_loads(table, model="rft")
    st_loads = runs.hook_loads(
        table, model="stokes", stokes_kwargs=cfg["stokes"], progress=progress
    )
    ks = runs.critical_kh(table, **cfg["kstar"])
    classes = runs.classify(
        table, st_loads["M_x"], st_loads["F_x"], ks, ei_pre=EI_UNWOUND, ei_post=EI_WOUND
    )
    classes_rft = runs.classify(
        table,
        rft_loads["M_x"],
        rft_loads["F_x"],
        ks,
        ei_pre=EI_UNWOUND,
        ei_post=EI_WOUND,
        euler_ei=EI_EULER_SON,
    )
    data_st = fit.FitData.from_runs(table, np.abs(st_loads["M_x"]), st_loads["F_x"])
    data_rft = fit.FitData.from_runs(table, np.abs(rft_loads["M_x"]), rft_loads["F_x"])
    nb = cfg["n_bootstrap"]
    fits = {}
    jobs = [
        ("dynamic_two", data_st, dict(criterion="dynamic", kh_star=ks, stiffness="two")),
        ("dynamic_single", data_st, dict(criterion="dynamic", kh_star=ks, stiffness="single")),
        ("euler_two", data_st, dict(criterion="euler", stiffness="two")),
        ("euler_single", data_st, dict(criterion="euler", stiffness="single")),
        ("euler_two_rft", data_rft, dict(criterion="euler", stiffness="two")),
    ]
    from tqdm.auto import tqdm

    for name, data, kw in tqdm(jobs, desc="stiffness fits", unit="fit", disable=not progress):
        fits[name] = fit.fit_stiffness(data, n_bootstrap=nb, seed=1, **kw)
    return {
        "runs": table,
        "stokes": st_loads,
        "rft": rft_loads,
        "kh_star": ks,
        "classes": classes,
        "classes_rft": classes_rft,
        "fits": fits,
    }


def euler_line_inv_kh(force, torque, pre_flick, ei=EI_UNWOUND):
    """The Euler criterion in Fig 5's axes: 1/k_H = 2 pi sqrt(1 - <F/F_cr>), pre-flick mean."""
    pre = np.asarray(pre_flick)
    f_over = np.asarray(force)[pre] / (math.pi**2 * ei / L_H**2)
    return 2 * math.pi * math.sqrt(max(1.0 - float(np.mean(f_over)), 0.0))


def run(out: Path, quick: bool) -> dict:
    """Write fig1.png and fig5.png into `out`; return the stage's summary entries."""
    out = Path(out)
    res = compute(quick)
    table, st, rf, ks = res["runs"], res["stokes"], res["rft"], res["kh_star"]
    c, crf = res["classes"], res["classes_rft"]
    fig1_runs(table, st, rf).savefig(out / "fig1.png", dpi=150)
    fig5_runs(
        table,
        c["inv_kh"],
        c["inv_kh_star"],
        euler_inv_kh=euler_line_inv_kh(st["F_x"], st["M_x"], table.pre_flick),
    ).savefig(out / "fig5.png", dpi=150)
    pre = np.asarray(table.pre_flick)
    f_st, m_st = np.asarray(st["F_x"]), np.abs(np.asarray(st["M_x"]))
    f_rf, m_rf = np.asarray(rf["F_x"]), np.abs(np.asarray(rf["M_x"]))
    mean_pre_rft_euler = float(
        np.mean(f_rf[pre]) / (math.pi**2 * EI_EULER_SON / L_H**2)
        + (np.mean(m_rf[pre]) / (2 * math.pi * EI_EULER_SON / L_H)) ** 2
    )
    summary = {
        "synthetic": True,
        "source": table.source,
        "n_runs": {"pre_flick": c["n_pre"], "post_flick": c["n_post"]},
        "note": "SYNTHETIC stand-in runs (not measurements): counts and fits below test the "
        "pipeline, they do not reproduce Son et al.'s data",
        "stokes_F_x_range_pN": _cmp(
            [float(f_st.min() * 1e12), float(f_st.max() * 1e12)],
            [0.4, 1.7],
            "regularized Stokeslets, synthetic runs",
        ),
        "stokes_M_x_range_pN_nm": _cmp(
            [float(m_st.min() * 1e21), float(m_st.max() * 1e21)],
            [700.0, 2860.0],
            "regularized Stokeslets",
        ),
        "rft_F_x_range_pN": _cmp(
            [float(f_rf.min() * 1e12), float(f_rf.max() * 1e12)],
            [0.3, 1.3],
            "1D model, synthetic runs",
        ),
        "rft_M_x_range_pN_nm": _cmp(
            [float(m_rf.min() * 1e21), float(m_rf.max() * 1e21)],
            [300.0, 1200.0],
            "1D model, synthetic runs",
        ),
        "stokes_over_rft_F_x": _cmp(
            float(np.mean(f_st / f_rf)), 1.3, "mean per-run ratio (geometry-driven)"
        ),
        "stokes_over_rft_M_x": _cmp(
            float(np.mean(m_st / m_rf)), 2.4, "mean per-run ratio (geometry-driven)"
        ),
        "kh_star_mean": _cmp(
            float(np.mean(np.asarray(ks))),
            0.552,
            "mean k_H* over the runs' own bodies (paper: mean geometry)",
        ),
        "pre_flick_dynamically_unstable_fraction": _cmp(
            c["pre_dynamically_unstable"] / c["n_pre"],
            1.0,
            "1/k_H > 1/k_H* with Stokeslet M_x and EI_u",
        ),
        "post_flick_dynamically_stable_fraction": _cmp(
            c["post_dynamically_stable"] / c["n_post"], 1.0, "with EI_w"
        ),
        "pre_flick_beyond_euler_count": _cmp(
            c["pre_beyond_euler"], 1, "Stokeslet loads, EI_u (paper: exactly one)"
        ),
        "post_flick_beyond_euler_count": _cmp(c["post_beyond_euler"], 0, "EI_w"),
        "mean_pre_rft_euler_value_ei_1e-26": _cmp(
            mean_pre_rft_euler,
            1.0,
            "F/F_cr + (M/M_cr)^2 of the mean pre-flick 1D point with EI = 1e-26 (paper: just "
            "above 1)",
        ),
        "rft_pre_flick_beyond_euler_ei_1e-26_count": crf["pre_beyond_euler_other"],
        "fits": {},
    }
    # Son et al.'s reading: the EI at which the MEAN pre-flick 1D-model load sits on the Euler line
    mean_point = fit.FitData(
        torque=[float(np.mean(m_rf[pre]))],
        force=[float(np.mean(f_rf[pre]))],
        unstable=[1.0],
        pre_flick=[True],
    )
    ei_mean = float(fit.threshold_stiffness(np.zeros(3), mean_point, criterion="euler")[0])
    summary["son_mean_point_euler_EI_1d_loads"] = _cmp(
        ei_mean,
        EI_EULER_SON,
        "EI putting the mean pre-flick 1D-model load on the Euler line (Son et al.: 1e-26)",
        unit="N m^2",
    )
    son = res["fits"]["euler_two_rft"]
    summary["son_static_fit_EI_u_1d_loads"] = _cmp(
        son.get("EI_u"),
        EI_EULER_SON,
        "Euler criterion + 1D-model loads, as Son et al. (paper: EI ~ 1e-26 needed); "
        + son.summary()["parameters"]["EI_u"].get("label_bound", ""),
        unit="N m^2",
    )
    measured = {"EI_u": (EI_UNWOUND, EI_UNWOUND_SD), "EI_w": (EI_WOUND, EI_WOUND_SD)}
    for name, f in res["fits"].items():
        s = f.summary()
        s["measured_reference"] = {k: {"value": v, "sd": sd} for k, (v, sd) in measured.items()}
        summary["fits"][name] = s
    return summary
