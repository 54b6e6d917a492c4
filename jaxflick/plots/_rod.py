"""Fig 4 (flexible vs rigid flagellum endpoint displacement vs k_H) and movie frames."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure


def fig4(k_h, displacement, *, k_star=None, length=None, note="", arclength=None):
    """Endpoint displacement |r - r0| at s = L vs k_H (paper Fig 4).

    **Arguments:** `k_h` (K,), `displacement` (K,) in m, `k_star` (our k_H*, drawn as a line),
    `length` (flagellum length, m; adds a right axis in units of L), `note` (source of the base
    motion, printed on the figure), `arclength` (K,) max relative arclength change (annotated).
    **Returns:** `matplotlib.figure.Figure`.
    """
    k_h = np.asarray(k_h, float)
    d = np.asarray(displacement, float) * 1e6
    fig = Figure(figsize=(5.2, 3.8), constrained_layout=True)
    ax = fig.add_subplot()
    order = np.argsort(k_h)
    ax.plot(k_h[order], d[order], "o-", color="C3", label="flexible vs rigid flagellum")
    if k_star is not None and np.isfinite(k_star):
        ax.axvline(k_star, color="0.5", ls="--", label=f"our $k_H^*$ = {k_star:.3f}")
    if arclength is not None:
        for k, dd, a in zip(k_h, d, np.asarray(arclength)):
            ax.annotate(
                f"{100 * a:.2f}%",
                (k, dd),
                textcoords="offset points",
                xytext=(3, 4),
                fontsize=6,
                color="0.4",
            )
    ax.set_xlabel("$k_H$")
    ax.set_ylabel(r"$|\mathbf{r}-\mathbf{r}_0|_{s=L}$ ($\mu$m)")
    ax.set_title("Fig 4: bending at half a precession period", fontsize=9)
    ax.legend(fontsize=7)
    if note:
        fig.text(0.01, 0.005, note, fontsize=5.5, color="0.3", va="bottom")
    return fig


def frame_figure(flex, rigid, *, title="", lim=None):
    """One movie frame: flexible (red) and rigid (grey) centrelines, (n, 3) in m, 3-D view."""
    fig = Figure(figsize=(4.5, 4.0), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    _draw(ax, flex, rigid, lim)
    ax.set_title(title, fontsize=8)
    return fig


def _draw(ax, flex, rigid, lim):
    f, r = np.asarray(flex) * 1e6, np.asarray(rigid) * 1e6
    ax.plot(r[:, 0], r[:, 1], r[:, 2], color="0.6", lw=2, label="rigid")
    ax.plot(f[:, 0], f[:, 1], f[:, 2], color="C3", lw=1.5, label="flexible")
    if lim is not None:
        (x0, x1), (y0, y1), (z0, z1) = lim
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_zlim(z0, z1)
    ax.set_xlabel("x (um)", fontsize=7)
    ax.set_ylabel("y (um)", fontsize=7)
    ax.set_zlabel("z (um)", fontsize=7)
    ax.tick_params(labelsize=6)
    ax.legend(fontsize=6, loc="upper left")


def save_animation(fig, draw, n_frames, path, fps):
    """Render `draw(i)` for i < n_frames on `fig` into `path`: a GIF (Pillow; the figure
    drawn once per frame), or `.mp4` via FFMpegWriter (ffmpeg on PATH, else `ValueError`).
    **Returns:** the path."""
    import shutil
    from pathlib import Path

    from matplotlib import animation
    from PIL import Image

    path = Path(path)
    if path.suffix == ".mp4":
        if shutil.which("ffmpeg") is None:
            raise ValueError(f"{path}: writing MP4 needs ffmpeg on PATH; use a .gif path")
        anim = animation.FuncAnimation(fig, draw, frames=n_frames, blit=False)
        anim.save(str(path), writer=animation.FFMpegWriter(fps=fps))
        return path
    canvas = fig.canvas
    frames = []
    for i in range(n_frames):
        draw(i)
        canvas.draw()
        rgba = Image.frombuffer("RGBA", canvas.get_width_height(), canvas.buffer_rgba())
        frames.append(rgba.convert("RGB"))
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=int(1000 / fps), loop=0)
    return path


def write_movie(path, ts, flex, rigid, *, title="", fps=12):
    """Animate flexible vs rigid centrelines (T, n, 3) m over times ts (T,) into `path`.

    GIF via PillowWriter; a `.mp4` path uses FFMpegWriter (requires ffmpeg on PATH). The
    axes are laid out once, on the first frame; later frames move the two lines and the
    title only. **Returns:** the path written.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    flex, rigid = np.asarray(flex) * 1e6, np.asarray(rigid) * 1e6
    allp = np.concatenate([flex, rigid], axis=1).reshape(-1, 3)
    lo, hi = allp.min(0), allp.max(0)
    c, half = (lo + hi) / 2, (hi - lo).max() / 2 + 0.1
    lim = [(c[i] - half, c[i] + half) for i in range(3)]
    fig = Figure(figsize=(4.5, 4.0), constrained_layout=True)
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(projection="3d")
    _draw(ax, flex[0] * 1e-6, rigid[0] * 1e-6, lim)
    line_rigid, line_flex = ax.lines
    heading = ax.set_title(f"{title}  t = {1e3 * ts[0]:.2f} ms", fontsize=8)
    fig.canvas.draw()
    fig.set_layout_engine("none")  # keep the first frame's layout: the limits are fixed

    def draw(i):
        line_rigid.set_data_3d(rigid[i, :, 0], rigid[i, :, 1], rigid[i, :, 2])
        line_flex.set_data_3d(flex[i, :, 0], flex[i, :, 1], flex[i, :, 2])
        heading.set_text(f"{title}  t = {1e3 * ts[i]:.2f} ms")
        return []

    return save_animation(fig, draw, len(ts), path, fps)
