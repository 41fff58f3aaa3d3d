"""``caranx animate``: a free-swimming run written as a video with the frames asked for."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image


def test_animate_writes_a_gif_of_the_run(run_cli, tmp_path):
    out = tmp_path / "swim.gif"
    code, stdout, err = run_cli(
        "animate", "--out", str(out), "--duration", "0.5", "--warmup", "0.5", "--fps", "8"
    )
    assert code == 0, err
    with Image.open(out) as im:
        assert im.n_frames == 5  # 0.5 s at 8 fps, both ends
        im.seek(0)
        first = np.asarray(im.convert("RGB")).astype(int)
        im.seek(4)
        last = np.asarray(im.convert("RGB")).astype(int)
    assert np.abs(first - last).mean() > 0.5  # the fish moved between the first and last frame
    assert "5 frames at 8 fps" in stdout


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--out", "x.avi"], "--out must end in .mp4 or .gif"),
        (["--out", "x.gif", "--view", "side"], "--view must be one of top, 3d"),
        (["--out", "x.gif", "--fps", "0"], "--fps must be > 0"),
    ],
)
def test_animate_bad_input(run_cli, tmp_path, args, needle):
    code, _, err = run_cli("animate", *args)
    assert code == 2 and needle in err and err.count("\n") == 1
