"""Figure of a 1-D or 2-D parameter sweep (`jaxflick.sweep`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["fig_sweep"]


def fig_sweep(data: dict) -> Figure:
    """One output of a 1-D (line) or 2-D (colour map) grid sweep; failed points marked x.

    **Arguments:** `data` (e.g. `SweepResult.figure_data()`) with keys `axes` (list of one
    or two `(label, values (n_i,))`), `values` (grid-shaped array, NaN where failed),
    `failed` (bool, grid-shaped), `label` (the output's axis or colour-bar label), and
    optionally `title`.
    **Returns:** `matplotlib.figure.Figure`.
    """
    axes = data["axes"]
    values = np.asarray(data["values"], float)
    failed = np.asarray(data["failed"], bool)
    if len(axes) not in (1, 2) or values.shape != tuple(len(v) for _, v in axes):
        raise ValueError(
            f"fig_sweep needs 1 or 2 axes matching values.shape; got {len(axes)} axes and "
            f"values of shape {values.shape}"
        )
    fig = Figure(figsize=(5.2, 3.8), constrained_layout=True)
    ax = fig.subplots()
    if len(axes) == 1:
        ((xl, x),) = axes
        x = np.asarray(x, float)
        ax.plot(x, values, "o-", color="tab:blue", ms=4, lw=1.2)
        if failed.any():
            y0 = np.nanmin(values) if np.isfinite(values).any() else 0.0
            ax.plot(x[failed], np.full(failed.sum(), y0), "x", color="tab:red", label="failed")
            ax.legend(fontsize=8)
        ax.set_xlabel(xl)
        ax.set_ylabel(data["label"])
    else:
        (xl, x), (yl, y) = axes
        x, y = np.asarray(x, float), np.asarray(y, float)
        mesh = ax.pcolormesh(x, y, values.T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=data["label"])
        if failed.any():
            gx, gy = np.meshgrid(x, y, indexing="ij")
            ax.plot(gx[failed], gy[failed], "x", color="tab:red", ms=6, label="failed")
            ax.legend(fontsize=8, loc="upper right")
        ax.set_xlabel(xl)
        ax.set_ylabel(yl)
    if data.get("title"):
        ax.set_title(data["title"], fontsize=9)
    return fig
