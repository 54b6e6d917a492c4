"""Figures of the simulated flick (beyond the paper): deflection vs time, trajectory,
reorientation vs body size, the Floquet analysis of the forward run, and the movie of body,
hook and flagellum."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def fig_flick_deflection(
    runs, *, k_star=None, onset=None, note="", ylabel="flagellum deflection (deg)"
):
    """Deflection angle (deg; flagellum or hook, `ylabel`) against time for several k_H.

    **Arguments:** `runs` list of dicts with `k_h`, `ts` (s), `angle` (deg), optional `label`;
    `k_star` (the linearized model's k_H*), `onset` (the onset k_H estimated from the
    growth rates of these runs), `note`.
    **Returns:** `Figure`.
    """
    fig = Figure(figsize=(5.4, 3.8), constrained_layout=True)
    ax = fig.add_subplot()
    for i, r in enumerate(sorted(runs, key=lambda r: r["k_h"])):
        lab = r.get("label", f"$k_H$ = {r['k_h']:.3g}")
        ax.plot(1e3 * np.asarray(r["ts"]), r["angle"], color=f"C{i}", label=lab)
    top = max(float(np.max(r["angle"])) for r in runs)
    if top > 30.0:  # the flick threshold, drawn when the data come near it
        ax.axhline(60.0, color="0.6", ls=":", lw=1)
        ax.text(0.0, 61, "60 deg (flick)", fontsize=6, color="0.4")
    ax.set_xlabel("t (ms)")
    ax.set_ylabel(ylabel)
    title = "Coupled swimmer: flexible hook + flagellum, free body"
    if k_star is not None:
        title += f"\nlinearized $k_H^*$ = {k_star:.3f}"
    if onset is not None and np.isfinite(onset):
        title += f"\ngrowth-rate onset of these runs $k_H$ = {onset:.3f}"
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=7)
    if note:
        ax.text(0.99, 0.01, note, transform=ax.transAxes, fontsize=5.5, color="0.3", ha="right")
    return fig


def fig_flick_trajectory(centre, axis, ts, *, title=""):
    """Body-centre trajectory (T, 3) m, projected on the x-y and x-z planes, with the body
    axis (T, 3) drawn every few samples. **Returns:** `Figure`."""
    c = np.asarray(centre) * 1e6
    a = np.asarray(axis)
    fig = Figure(figsize=(7.0, 3.2), constrained_layout=True)
    step = max(1, len(c) // 12)
    for j, (i1, i2, lab) in enumerate(((0, 1, "y"), (0, 2, "z"))):
        ax = fig.add_subplot(1, 2, j + 1)
        sc = ax.scatter(c[:, i1], c[:, i2], c=1e3 * np.asarray(ts), s=4, cmap="viridis")
        ax.quiver(
            c[::step, i1],
            c[::step, i2],
            a[::step, i1],
            a[::step, i2],
            angles="xy",
            scale=12,
            width=0.004,
            color="0.3",
        )
        ax.set_xlabel(r"x ($\mu$m)")
        ax.set_ylabel(f"{lab} ($\\mu$m)")
        ax.set_aspect("equal", adjustable="datalim")
        if j == 1:
            fig.colorbar(sc, ax=ax, label="t (ms)")
    fig.suptitle(title or "Body-centre trajectory (arrows: body axis, toward the hook)", fontsize=8)
    return fig


def fig_flick_reorientation(body_lengths, angles, *, flicked=None, note=""):
    """Cell reorientation angle (deg) against body length (m); `flicked` (bool per point):
    filled where the run reached the flick, open where the value is the run's last.
    **Returns:** `Figure`."""
    fig = Figure(figsize=(4.6, 3.4), constrained_layout=True)
    ax = fig.add_subplot()
    x = 1e6 * np.asarray(body_lengths)
    y = np.asarray(angles, float)
    ax.plot(x, y, "-", color="C2")
    done = np.ones(len(x), bool) if flicked is None else np.asarray(flicked, bool)
    ax.plot(x[done], y[done], "o", color="C2", label="at the flick (60 deg)")
    if not np.all(done):
        ax.plot(x[~done], y[~done], "o", mfc="white", color="C2", label="no flick: end of run")
    ax.legend(fontsize=7)
    ax.set_xlabel(r"body length ($\mu$m)")
    ax.set_ylabel("reorientation angle (deg)")
    ax.set_title("Reorientation by a simulated flick" + (f"\n{note}" if note else ""), fontsize=7)
    return fig


def _ellipse(centre, axis, a, b, n=60):
    """Outline of the body's section through its axis in the x-y plane (2, n), um."""
    ax2 = np.asarray(axis[:2], float)
    nrm = np.linalg.norm(ax2)
    ax2 = np.array([1.0, 0.0]) if nrm < 1e-9 else ax2 / nrm
    perp = np.array([-ax2[1], ax2[0]])
    th = np.linspace(0, 2 * np.pi, n)
    return centre[:2, None] + a * np.cos(th) * ax2[:, None] + b * np.sin(th) * perp[:, None]


def write_flick_movie(path, ts, rod_x, centre, axis, body_a, body_b, *, n_hook, title="", fps=12):
    """Animate the swimmer (x-y projection, lab frame): body outline, hook (red), flagellum.

    **Arguments:** `ts` (T,), `rod_x` (T, N+1, 3) m, `centre`, `axis` (T, 3), `body_a`,
    `body_b` semi-axes (m), `n_hook`. GIF via Pillow; `.mp4` needs ffmpeg.
    **Returns:** the path.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from ._rod import save_animation

    rx = np.asarray(rod_x) * 1e6
    c = np.asarray(centre) * 1e6
    a, b = 1e6 * float(body_a), 1e6 * float(body_b)
    pts = np.concatenate([rx.reshape(-1, 3), c])
    lo, hi = pts.min(0) - a, pts.max(0) + a
    fig = Figure(figsize=(5.0, 4.0), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()

    def draw(i):
        ax.clear()
        e = _ellipse(c[i], np.asarray(axis[i]), a, b)
        ax.fill(e[0], e[1], color="0.85", ec="0.4")
        ax.plot(rx[i, n_hook:, 0], rx[i, n_hook:, 1], color="C0", lw=1.5)
        ax.plot(rx[i, : n_hook + 1, 0], rx[i, : n_hook + 1, 1], color="C3", lw=3)
        ax.plot(c[: i + 1, 0], c[: i + 1, 1], color="C2", lw=0.8)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_xlabel(r"x ($\mu$m)")
        ax.set_ylabel(r"y ($\mu$m)")
        ax.set_title(f"{title}  t = {1e3 * ts[i]:.2f} ms", fontsize=8)
        return []

    return save_animation(fig, draw, len(ts), path, fps)


def write_run_movie(path, run, *, title=""):
    """`write_flick_movie` of one `jaxflick.flick.FlickRun`. **Returns:** the path."""
    m = run.model
    return write_flick_movie(
        path,
        run.ts,
        run.rod_x,
        run.centre,
        run.axis,
        m.body.a,
        m.body.b,
        n_hook=m.n_hook,
        title=title,
    )


def fig_flick_floquet(spectra, rho, mode, *, k_star=None, rigid_k_star=None, note=""):
    """The coupled swimmer's Floquet analysis: (a) the leading multipliers near the unit
    circle for several k_H (the rest listed by modulus); (b) the spectral radius against k_H,
    with the onset k_H** where it crosses 1; (c, d) the leading mode: the orbit's rod at the
    section and the real and imaginary parts of the mode's displacement (body axes, side and
    end views).

    **Arguments:** `spectra` list of dicts `k_h`, `multipliers` (complex array); `rho` dict
    `k_h` (n,), `rho` (n,); `mode` dict `k_h`, `centreline` (N+1, 3) m, `displacement` (N+1,
    3) complex m, `n_hook` (hook segments: the first n_hook + 1 nodes are the hook);
    `k_star` (k_H** of this model), `rigid_k_star` (the rigid-flagellum k_H* of the same
    hydrodynamic mesh, for reference); `note` (resolution, map).
    **Returns:** `Figure`.
    """
    fig = Figure(figsize=(9.0, 7.2), constrained_layout=True)
    ax, bx, cx, dx = (fig.add_subplot(2, 2, i) for i in (1, 2, 3, 4))
    spectra = sorted(spectra, key=lambda d: d["k_h"])
    lead = np.concatenate([np.asarray(sp["multipliers"])[:2] for sp in spectra])
    others = np.concatenate([np.abs(np.asarray(sp["multipliers"])[2:]) for sp in spectra])
    half = 1.3 * max(float(np.max(np.abs(lead.imag))), 0.02)
    th = np.linspace(0.0, 2 * np.pi, 2000)
    ax.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8)
    for i, sp in enumerate(spectra):
        z = np.asarray(sp["multipliers"])[:2]
        ax.plot(
            z.real, z.imag, "o", ms=6, mfc="none", color=f"C{i}", label=f"$k_H$ = {sp['k_h']:.3g}"
        )
    ax.set_xlim(1.0 - 1.2 * half, 1.0 + 0.6 * half)
    ax.set_ylim(-half, half)
    ax.set_xlabel("Re $\\mu$")
    ax.set_ylabel("Im $\\mu$")
    title = "(a) leading Floquet multipliers and the unit circle"
    if others.size:
        title += f"\nthe others: |$\\mu$| <= {float(np.max(others)):.2g}"
    ax.set_title(title, fontsize=8)
    ax.legend(fontsize=7)
    order = np.argsort(np.asarray(rho["k_h"]))
    k, r = np.asarray(rho["k_h"])[order], np.asarray(rho["rho"])[order]
    bx.plot(k, r, "o-", ms=3, color="C0")
    bx.axhline(1.0, color="0.6", lw=0.8)
    if k_star is not None:
        bx.axvline(k_star, color="C3", ls="--", lw=1, label=f"$k_H^{{**}}$ = {k_star:.3f}")
    if rigid_k_star is not None:
        bx.axvline(
            rigid_k_star,
            color="0.4",
            ls=":",
            lw=1,
            label=f"rigid $k_H^*$, same mesh = {rigid_k_star:.3f}",
        )
    bx.set_xlabel("$k_H$")
    bx.set_ylabel("max |$\\mu$|")
    bx.set_title("(b) spectral radius of the orbit", fontsize=8)
    bx.legend(fontsize=7)
    x = np.asarray(mode["centreline"]) * 1e6
    d = np.asarray(mode["displacement"]) * 1e6
    nh = int(mode["n_hook"])
    scale = 0.15 * np.ptp(x[:, 0]) / max(float(np.max(np.abs(d))), 1e-30)
    views = ((cx, (0, 2), "(c)", "side"), (dx, (1, 2), "(d)", "end"))
    for axis, (i, j), tag, view in views:
        axis.plot(x[: nh + 1, i], x[: nh + 1, j], color="k", lw=2.0, label="hook")
        axis.plot(x[nh:, i], x[nh:, j], color="0.45", lw=1.0, label="flagellum")
        for part, style, lab in ((d.real, "C3", "+ Re mode"), (d.imag, "C0", "+ Im mode")):
            y = x + scale * part
            axis.plot(y[:, i], y[:, j], color=style, lw=0.9, ls="--", label=lab)
        axis.set_aspect("equal", adjustable="datalim")
        axis.set_xlabel("xyz"[i] + " (um)")
        axis.set_ylabel("xyz"[j] + " (um)")
        axis.set_title(f"{tag} leading mode at $k_H$ = {mode['k_h']:.3g}, {view} view", fontsize=8)
    cx.legend(fontsize=7)
    if note:
        fig.text(0.995, 0.003, note, fontsize=6, color="0.3", ha="right", va="bottom")
    return fig
