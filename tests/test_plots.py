"""jaxflick.plots: movies written frame by frame (one frame per saved time, frames that move);
the Floquet figure drawn from given arrays."""

import numpy as np
from PIL import Image

from jaxflick.plots import write_movie


def test_write_movie_has_one_frame_per_time_and_the_lines_move(tmp_path):
    ts = np.linspace(0.0, 1e-3, 4)
    s = np.linspace(0.0, 1.0, 11)
    rigid = np.stack([np.stack([s, 0 * s, 0 * s], 1) * 1e-6] * 4)
    flex = rigid.copy()
    flex[:, :, 1] += np.outer(np.arange(4), s**2) * 0.2e-6  # bends more at every frame
    path = write_movie(tmp_path / "m.gif", ts, flex, rigid, title="test")
    with Image.open(path) as im:
        assert im.n_frames == 4
        frames = []
        for i in range(4):
            im.seek(i)
            frames.append(np.asarray(im.convert("RGB"), dtype=float))
    assert all(np.abs(frames[i + 1] - frames[i]).sum() > 0 for i in range(3))


def test_floquet_figure_draws_every_panel(tmp_path):
    """fig_flick_floquet from made-up arrays (a drawing check, no physics): four panels, the
    unit circle and the onset marker, a PNG written."""
    from jaxflick._io import save_figure
    from jaxflick.plots import fig_flick_floquet

    z = np.array([1.02 * np.exp(0.16j), 1.02 * np.exp(-0.16j), 0.3, 0.1])
    s = np.linspace(0.0, 1.0, 8)
    x = np.stack([s, 0.1 * s**2, 0.0 * s], 1) * 1e-6
    d = np.stack([0.0 * s, s, 1j * s], 1) * 1e-8
    fig = fig_flick_floquet(
        [dict(k_h=0.35, multipliers=z), dict(k_h=0.45, multipliers=0.95 * z)],
        dict(k_h=[0.35, 0.4, 0.45], rho=[1.02, 1.0, 0.97]),
        dict(k_h=0.4, centreline=x, displacement=d, n_hook=3),
        k_star=0.4,
        rigid_k_star=0.55,
        note="made-up arrays",
    )
    axes = fig.get_axes()
    assert len(axes) == 4
    circle = axes[0].get_lines()[0].get_xydata()
    np.testing.assert_allclose(np.hypot(circle[:, 0], circle[:, 1]), 1.0)
    assert any("0.400" in t.get_text() for t in axes[1].get_legend().get_texts())
    path = save_figure(fig, tmp_path / "floquet.png")
    assert path.stat().st_size > 10_000
