"""Figs 1 and 5: hook loads of observed runs against the static and dynamic criteria.

Both figures take per-run arrays (SI) so they can be drawn for any run table; when the runs
are the synthetic stand-in (`Runs.synthetic`) the title says SYNTHETIC and a watermark is
drawn across the axes.
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.figure import Figure

from ..params import EI_EULER_SON, EI_UNWOUND, EI_WOUND

__all__ = ["fig1_runs", "fig5_runs"]

_PRE = {"color": "tab:red", "marker": "o", "label": "pre-flick (EI_u)"}
_POST = {"color": "tab:blue", "marker": "^", "label": "post-flick (EI_w)"}


def _synthetic_marks(fig, ax, synthetic, title):
    if synthetic:
        ax.text(
            0.5,
            0.5,
            "SYNTHETIC DATA",
            transform=ax.transAxes,
            ha="center",
            va="center",
            fontsize=28,
            color="0.6",
            alpha=0.25,
            rotation=25,
            zorder=0,
        )
        title = f"{title}\nSYNTHETIC stand-in runs (not measurements)"
    ax.set_title(title, fontsize=9)
    fig.tight_layout()


def fig1_runs(
    runs,
    loads_stokes,
    loads_rft,
    *,
    ei_pre=EI_UNWOUND,
    ei_post=EI_WOUND,
    ei_dashed=EI_EULER_SON,
    hook_length=100e-9,
) -> Figure:
    """Fig 1: F/F_cr against M/M_cr for every run, with the Euler buckling lines (paper §I.A).

    Loads are normalized with F_cr = pi^2 EI/L_H^2 and M_cr = 2 pi EI/L_H, EI = `ei_pre`
    (EI_u) for pre-flick runs and `ei_post` (EI_w) for post-flick runs. Open symbols: the 1D
    model (`loads_rft`); filled: regularized Stokeslets (`loads_stokes`). Solid line: Euler
    F/F_cr + (M/M_cr)^2 = 1; dashed: the same criterion for EI = `ei_dashed` (1e-26) drawn in
    the EI_u-normalized axes, F/F_cr = r - (M/M_cr)^2 / r with r = ei_dashed / ei_pre.

    **Arguments:** `runs` (`jaxflick.runs.Runs`); `loads_stokes`, `loads_rft`: dicts with (n,)
    arrays `F_x` (N) and `M_x` (N m) (either may be None to omit it); stiffnesses (N m^2);
    `hook_length` (m).

    **Returns:** `matplotlib.figure.Figure`.
    """
    pre = np.asarray(runs.pre_flick)
    ei = np.where(pre, ei_pre, ei_post)
    f_cr = math.pi**2 * ei / hook_length**2
    m_cr = 2 * math.pi * ei / hook_length
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot()
    xmax = 0.0
    for loads, filled, model in (
        (loads_rft, False, "1D model"),
        (loads_stokes, True, "regularized Stokeslets"),
    ):
        if loads is None:
            continue
        x = np.abs(np.asarray(loads["M_x"])) / m_cr
        y = np.asarray(loads["F_x"]) / f_cr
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
    r = ei_dashed / ei_pre
    xs = np.linspace(0, max(1.05, 1.1 * xmax), 200)
    ax.plot(xs, 1 - xs**2, "k-", label="Euler criterion")
    ax.plot(xs, r - xs**2 / r, "k--", label=f"Euler, EI = {ei_dashed:.0e} N m$^2$")
    ax.set_xlim(0, xs[-1])
    ax.set_ylim(0, 1.05)
    ax.set_xlabel(r"$M_x / M_{cr}$")
    ax.set_ylabel(r"$F_x / F_{cr}$")
    ax.legend(fontsize=6, loc="upper right")
    _synthetic_marks(fig, ax, bool(runs.synthetic), "Fig 1: hook loads of forward runs")
    return fig


def fig5_runs(runs, inv_kh, inv_kh_star, *, euler_inv_kh=None) -> Figure:
    """Fig 5: 1/k_H* of each run's geometry against its 1/k_H = M L_H / EI (paper §III.C).

    Dotted line 1/k_H* = 1/k_H: stable orbits above/left of it, dynamic instability below/right.
    Solid vertical line: the static Euler criterion in these axes, 1/k_H = 2 pi sqrt(1 - F/F_cr)
    (`euler_inv_kh`, e.g. with the mean F/F_cr of the pre-flick runs; omitted when None).

    **Arguments:** `runs`; `inv_kh`, `inv_kh_star`: (n,) arrays; `euler_inv_kh`: float or None.

    **Returns:** `matplotlib.figure.Figure`.
    """
    pre = np.asarray(runs.pre_flick)
    x, y = np.asarray(inv_kh), np.asarray(inv_kh_star)
    fig = Figure(figsize=(5.2, 4.4))
    ax = fig.add_subplot()
    for mask, style in ((pre, _PRE), (~pre, _POST)):
        ax.scatter(
            x[mask],
            y[mask],
            marker=style["marker"],
            color=style["color"],
            s=30,
            zorder=3,
            label=style["label"],
        )
    hi = max(float(x.max()), float(y.max()), euler_inv_kh or 0.0) * 1.1
    lo = 0.0
    ax.plot([lo, hi], [lo, hi], "k:", label=r"$1/k_H^* = 1/k_H$")
    if euler_inv_kh is not None:
        ax.axvline(euler_inv_kh, color="k", ls="-", label="Euler criterion")
    ax.set_xlim(lo, hi)
    ax.set_ylim(lo, max(float(y.max()) * 1.3, 2.5))
    ax.set_xlabel(r"$1/k_H = M_M L_H / EI$")
    ax.set_ylabel(r"$1/k_H^*$ (own body geometry)")
    ax.legend(fontsize=7, loc="lower right")
    _synthetic_marks(fig, ax, bool(runs.synthetic), "Fig 5: dynamic vs static criterion")
    return fig
