"""Paper Fig 3 (b, c, d): flagellar orbits and precession of the rigid-flagellum swimmer."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

__all__ = ["fig3"]


def _trace(ax, traj, n_transient_rev, n_last_rev, samples_per_rev, title):
    tip = np.asarray(traj.tip) * 1e6
    n_tr = int(n_transient_rev * samples_per_rev) + 1
    n_last = int(n_last_rev * samples_per_rev) + 1
    ax.plot(tip[:n_tr, 1], tip[:n_tr, 2], color="tab:blue", lw=0.6, label="transient")
    ax.plot(tip[-n_last:, 1], tip[-n_last:, 2], color="tab:red", lw=1.2, label="long time")
    ax.plot([0], [0], "k+", ms=6)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel(r"tip $y$ ($\mu$m)")
    ax.set_ylabel(r"tip $z$ ($\mu$m)")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, loc="upper right")


def fig3(data: dict) -> Figure:
    """Fig 3 b, c, d from precomputed data (see `jaxflick.reproduce.stability`).

    **Arguments:** `data` with keys
    - `traj_b`, `traj_c`: `swim.Trajectory` at k_H = `k_b` (orbit) and `k_c` (precession),
      started along x; `samples_per_rev`; `transient_b`, `transient_c` (revolutions drawn as the
      transient); `last_b`, `last_c` (revolutions drawn as the long-time motion);
    - `k_sweep` (n,), `theta_min`, `theta_max` (n,) in rad, `radius` (n,) in m (long-time
      window of each run); `k_star` (critical stiffness, marked); `motor_torque` (N m).
    **Returns:** `matplotlib.figure.Figure` with three panels.
    """
    fig = Figure(figsize=(11, 3.6), constrained_layout=True)
    ax_b, ax_c, ax_d = fig.subplots(1, 3)
    mm = abs(float(data["motor_torque"])) * 1e21
    _trace(
        ax_b,
        data["traj_b"],
        data["transient_b"],
        data["last_b"],
        data["samples_per_rev"],
        f"(b) $k_H$ = {data['k_b']:g}: orbit ($M_M$ = {mm:.0f} pN nm)",
    )
    _trace(
        ax_c,
        data["traj_c"],
        data["transient_c"],
        data["last_c"],
        data["samples_per_rev"],
        f"(c) $k_H$ = {data['k_c']:g}: precession",
    )
    k = np.asarray(data["k_sweep"])
    ax_d.plot(k, np.degrees(data["theta_min"]), color="tab:red", lw=1.2, label=r"$\theta_p^{min}$")
    ax_d.plot(
        k,
        np.degrees(data["theta_max"]),
        color="tab:red",
        lw=1.2,
        ls="--",
        label=r"$\theta_p^{max}$",
    )
    ax_d.set_xlabel(r"$k_H$")
    ax_d.set_ylabel(r"deflection $\theta$ (deg)", color="tab:red")
    ax_d.axvline(
        float(data["k_star"]),
        color="k",
        ls=":",
        lw=1,
        label=rf"$k_H^*$ = {float(data['k_star']):.3f}",
    )
    ax_r = ax_d.twinx()
    ax_r.plot(k, np.asarray(data["radius"]) * 1e6, color="tab:blue", lw=1.2, label="R")
    ax_r.set_ylabel(r"end-point radius $R$ ($\mu$m)", color="tab:blue")
    ax_d.set_title("(d) trajectory size vs stiffness", fontsize=9)
    h1, l1 = ax_d.get_legend_handles_labels()
    h2, l2 = ax_r.get_legend_handles_labels()
    ax_d.legend(h1 + h2, l1 + l2, fontsize=7, loc="upper right")
    return fig
