"""Figs 1 and 5 for a run table, and the recovery-study figure: computed data in, Figure out.

The per-run quantities come from `jaxflick.fit` (`classify`, `euler_inv_kh`,
`recovery_study`). When the runs are synthetic (`Runs.synthetic`) the title says "synthetic
example" and that Table S1 of Son et al. (2013) is needed for the real figure, and a
watermark is drawn across the axes.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["fig1_runs", "fig5_runs", "fig_fit_recovery"]

_PRE = {"color": "tab:red", "marker": "o", "label": "pre-flick (EI_u)"}
_POST = {"color": "tab:blue", "marker": "^", "label": "post-flick (EI_w)"}
SYNTHETIC_TITLE = "synthetic example: Table S1 of Son et al. (2013) is needed for the real figure"


def _synthetic_marks(fig, ax, synthetic, title):
    if synthetic:
        ax.text(
            0.5,
            0.5,
            "SYNTHETIC EXAMPLE",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=24,
            color="0.6",
            alpha=0.25,
            rotation=25,
            zorder=0,
        )
        title = f"{title}\n{SYNTHETIC_TITLE}"
    ax.set_title(title, fontsize=8)
    fig.tight_layout()


def fig1_runs(runs, classes_stokes, classes_rft, *, dashed_ratio=None, dashed_ei=None) -> Figure:
    """Fig 1: F/F_cr against M/M_cr for every run, with the Euler buckling line (paper §I.A).

    Open symbols: the 1D model (`classes_rft`); filled: regularized Stokeslets
    (`classes_stokes`). Solid line: F/F_cr + (M/M_cr)^2 = 1. Dashed (optional): the same
    criterion for a stiffness `dashed_ratio` times the pre-flick one, in the same axes,
    F/F_cr = r - (M/M_cr)^2 / r.

    **Arguments:** `runs` (`jaxflick.runs.Runs`); `classes_stokes`, `classes_rft`:
    `jaxflick.fit.RunClasses` (either may be None); `dashed_ratio` (r) and `dashed_ei`
    (its stiffness, N m^2, for the legend), or None.

    **Returns:** `matplotlib.figure.Figure`.
    """
    pre = np.asarray(runs.pre_flick)
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot()
    xmax = 0.0
    for c, filled, model in (
        (classes_rft, False, "1D model"),
        (classes_stokes, True, "regularized Stokeslets"),
    ):
        if c is None:
            continue
        x, y = np.asarray(c.m_over_mcr), np.asarray(c.f_over_fcr)
        xmax = max(xmax, float(x.max()))
        for mask, style in ((pre, _PRE), (~pre, _POST)):
            ax.scatter(
                x[mask],
                y[mask],
                marker=style["marker"],
                s=30,
                zorder=3,
                facecolors=style["color"] if filled else "none",
                edgecolors=style["color"],
                label=f"{style['label']}, {model}",
            )
    xs = np.linspace(0, max(1.05, 1.1 * xmax), 200)
    ax.plot(xs, 1 - xs**2, "k-", label="Euler criterion")
    if dashed_ratio is not None:
        r = float(dashed_ratio)
        lab = "Euler" if dashed_ei is None else f"Euler, EI = {dashed_ei:.0e} N m$^2$"
        ax.plot(xs, r - xs**2 / r, "k--", label=lab)
    ax.set_xlim(0, xs[-1])
    ax.set_ylim(0, 1.05)
    ax.set_xlabel(r"$M_x / M_{cr}$")
    ax.set_ylabel(r"$F_x / F_{cr}$")
    ax.legend(fontsize=6, loc="upper right")
    _synthetic_marks(fig, ax, bool(runs.synthetic), "Fig 1: hook loads of forward runs")
    return fig


def fig5_runs(runs, inv_kh, inv_kh_star, *, euler_inv_kh=None) -> Figure:
    """Fig 5: 1/k_H* of each run's geometry against its 1/k_H = M L_H / EI (paper §III.C).

    Dotted line 1/k_H* = 1/k_H: stable orbits above/left of it, dynamic instability
    below/right. Solid vertical line: the static Euler criterion in these axes
    (`euler_inv_kh`, from `jaxflick.fit.euler_inv_kh`; omitted when None). Open symbols:
    runs that did not end in a flick (when the table says).

    **Arguments:** `runs`; `inv_kh`, `inv_kh_star`: (n,) arrays; `euler_inv_kh`: float or None.

    **Returns:** `matplotlib.figure.Figure`.
    """
    pre = np.asarray(runs.pre_flick)
    flicked = np.asarray(runs.flicked)
    x, y = np.asarray(inv_kh), np.asarray(inv_kh_star)
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot()
    for mask, style in ((pre, _PRE), (~pre, _POST)):
        for fl, tag in ((True, "flick"), (False, "no flick")):
            sel = mask & (flicked == fl)
            if not sel.any():
                continue
            ax.scatter(
                x[sel],
                y[sel],
                marker=style["marker"],
                s=30,
                zorder=3,
                facecolors=style["color"] if fl else "none",
                edgecolors=style["color"],
                label=f"{style['label']}, {tag}",
            )
    hi = max(float(x.max()), float(y.max()), euler_inv_kh or 0.0) * 1.1
    ax.plot([0.0, hi], [0.0, hi], "k:", label=r"$1/k_H^* = 1/k_H$")
    if euler_inv_kh is not None:
        ax.axvline(euler_inv_kh, color="k", ls="-", label="Euler criterion")
    ax.set_xlim(0.0, hi)
    ax.set_ylim(0.0, max(float(y.max()) * 1.3, 2.5))
    ax.set_xlabel(r"$1/k_H = M_M L_H / EI$")
    ax.set_ylabel(r"$1/k_H^*$ (own body geometry)")
    ax.legend(fontsize=6, loc="lower right")
    _synthetic_marks(fig, ax, bool(runs.synthetic), "Fig 5: dynamic vs static criterion")
    return fig


def fig_fit_recovery(studies) -> Figure:
    """Recovery of known stiffnesses from synthetic tables: estimate vs truth, coverage.

    **Arguments:** `studies`: dict label -> `jaxflick.fit.RecoveryStudy`.

    **Returns:** `matplotlib.figure.Figure` (left: estimates with 95 % intervals, one-sided
    bounds as arrows; right: measured coverage against the nominal 68 % and 95 %).
    """
    fig = Figure(figsize=(9.0, 4.2))
    ax, bx = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    lo_all, hi_all = np.inf, 0.0
    for k, (label, st) in enumerate(studies.items()):
        col = f"C{k}"
        t = st.truth.ravel()
        est = st.estimate.ravel()
        iv = st.interval_95.reshape(-1, 2)
        val = st.kind.ravel() == "value"
        lo_all, hi_all = min(lo_all, t.min()), max(hi_all, t.max())
        ax.errorbar(
            t[val],
            est[val],
            yerr=[est[val] - iv[val, 0], iv[val, 1] - est[val]],
            fmt="o",
            ms=3,
            color=col,
            lw=0.8,
            label=f"{label}: value, 95 % interval",
        )
        for side, marker in ((iv[:, 1], "v"), (iv[:, 0], "^")):
            sel = ~val & np.isfinite(side) & (side > 0)
            ax.scatter(t[sel], side[sel], marker=marker, s=14, color=col, alpha=0.6)
        c = [st.coverage_68, st.coverage_95]
        bx.bar(np.array([0, 1]) + 0.35 * k, c, width=0.35, color=col, label=label)
    ax.plot([lo_all / 2, hi_all * 2], [lo_all / 2, hi_all * 2], "k:", lw=0.8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("true EI (N m$^2$)")
    ax.set_ylabel("fitted EI (N m$^2$); triangles: one-sided 95 % bounds")
    ax.legend(fontsize=6)
    for x, nominal in ((0, 0.68), (1, 0.95)):
        bx.hlines(nominal, x - 0.2, x + 0.55, color="k")
        bx.axhspan(nominal - 0.1, nominal + 0.1, xmin=0, xmax=1, color="0.9", zorder=0)
    bx.set_xticks([0.17, 1.17], ["68 % intervals", "95 % intervals"])
    bx.set_ylim(0, 1.05)
    bx.set_ylabel("coverage (fraction containing the truth)")
    bx.legend(fontsize=6, loc="lower right")
    ax.set_title("SYNTHETIC tables with known truth (recovery study)", fontsize=8)
    bx.set_title("nominal level (line) +- 10 points (band)", fontsize=8)
    fig.tight_layout()
    return fig
