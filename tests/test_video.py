"""``evaluate.py --video``: a GIF (and an MP4 where imageio-ffmpeg is) per controller, next to the direct
start."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from PIL import Image

import evaluate
from agents.video import write_videos
from crane_env import DEFAULT_PARAMS, simulate_direct_start


def test_video_writes_a_readable_gif_of_the_expected_frames(tmp_path):
    rc = evaluate.main(
        [
            "--controllers",
            "direct,zv",
            "--no-model",
            "--no-plots",
            "--horizon",
            "20",
            "--video",
            "--video-seconds",
            "2",
            "--video-fps",
            "5",
            "--video-scale",
            "0.5",
            "--out",
            str(tmp_path),
        ]
    )
    assert rc == 0
    with Image.open(
        tmp_path / "video_zv.gif"
    ) as gif:  # zv next to the direct start: two 600x420 panels at 0.5
        assert gif.format == "GIF" and gif.size == (600, 210)
        assert gif.n_frames == 11 and gif.info["duration"] == 200  # 0, 0.2, ..., 2.0 s
        gif.seek(10)
        last = np.asarray(gif.convert("RGB"))
    assert last.shape == (210, 600, 3) and (last != 255).any()
    with Image.open(tmp_path / "video_direct.gif") as gif:  # the direct start alone
        assert gif.size == (300, 210) and gif.n_frames == 11
    if importlib.util.find_spec("imageio_ffmpeg") is not None:
        import imageio.v2 as imageio

        with imageio.get_reader(tmp_path / "video_zv.mp4") as reader:
            frames = [f for f in reader]
        assert len(frames) == 11 and frames[0].shape == (210, 600, 3)


def test_video_rejects_bad_settings(tmp_path, capsys):
    for flag in ("--video-fps", "--video-seconds", "--video-scale"):
        assert (
            evaluate.main(
                [
                    "--controllers",
                    "direct",
                    "--no-model",
                    "--no-plots",
                    "--horizon",
                    "5",
                    "--video",
                    flag,
                    "0",
                    "--out",
                    str(tmp_path),
                ]
            )
            == 2
        )
        assert "must be a positive number" in capsys.readouterr().err
    assert (
        evaluate.main(["--controllers", "direct", "--no-model", "--video-fps", "5", "--out", str(tmp_path)])
        == 2
    )
    assert "--video-fps only applies with --video" in capsys.readouterr().err
    r = simulate_direct_start(DEFAULT_PARAMS, 1.0, 1e-3)
    with pytest.raises(ValueError, match="reference"):
        write_videos({"zv": r}, DEFAULT_PARAMS, tmp_path)
