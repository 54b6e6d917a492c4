"""Fig 1 panel for the mean geometry: hook loads against the static Euler/Greenhill criterion."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from ..hook import critical_loads
from ..params import EI_EULER_SON, EI_UNWOUND, Hook

__all__ = ["fig1_mean"]


def fig1_mean(points, *, ei=EI_UNWOUND, ei_dashed=EI_EULER_SON, hook_length=None, speed=None):
    """Fig 1 panel: F/F_cr against M/M_cr (normalized with `ei`), Euler lines, model points.

    **Arguments:** `points`: dict label -> (F_x in N, M_x in N m, marker style dict or None),
    e.g. the regularized-Stokeslet and 1D-model loads of the mean geometry; `ei` (normalization
    and solid Euler line, default EI_u), `ei_dashed` (dashed line, default 1e-26 N m^2, drawn in
    the `ei` normalization as the paper does), `hook_length` (m, default `Hook().length`),
    `speed` (m/s, for the title).

    **Returns:** `matplotlib.figure.Figure`. Paper Fig 1 (main panel; the per-run points come
    with the runs stage).
    """
    hook_length = Hook().length if hook_length is None else hook_length
    f_cr, m_cr = (float(x) for x in critical_loads(ei, hook_length))
    scale = ei_dashed / ei
    fig = Figure(figsize=(5.0, 4.0), constrained_layout=True)
    ax = fig.add_subplot()
    x = np.linspace(0, 1.0, 200)
    ax.plot(x, np.clip(1 - x**2, 0, None), "k-", label=f"Euler, EI = {ei:.2g} N m$^2$")
    xd = np.linspace(0, scale, 200)
    ax.plot(
        xd, scale * (1 - (xd / scale) ** 2), "k--", label=f"Euler, EI = {ei_dashed:.2g} N m$^2$"
    )
    xmax = 1.1
    for label, (force, torque, style) in points.items():
        style = dict(style or {})
        ax.plot([abs(torque) / m_cr], [abs(force) / f_cr], linestyle="none", label=label, **style)
        xmax = max(xmax, 1.1 * abs(torque) / m_cr)
    ax.set_xlabel(r"$M_x / M_{cr}$")
    ax.set_ylabel(r"$F_x / F_{cr}$")
    ax.set_xlim(0, xmax)
    ax.set_ylim(0, 1.1)
    title = "Mean Table I geometry"
    if speed is not None:
        title += f" at {speed * 1e6:.0f} $\\mu$m/s"
    ax.set_title(title + f" ($F_{{cr}}$, $M_{{cr}}$ with EI = {ei:.2g})", fontsize=9)
    ax.legend(fontsize=7, loc="upper right")
    return fig
