"""jaxflick.plots: movies written frame by frame (one frame per saved time, frames that move)."""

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
