"""Offscreen video of a MuJoCo run (no GPU, no display) and the viewer's clear refusal."""

from __future__ import annotations

import av
import numpy as np

from mptc.cli import main


def test_video_of_talos_stand_shows_the_robot(tmp_path, capsys):
    video = tmp_path / "stand.mp4"
    code = main(
        [
            "run",
            "talos-stand",
            "--set",
            "duration=0.5",
            "--video",
            str(video),
            "--quiet",
            "--no-plots",
            "--out",
            str(tmp_path / "run"),
        ]
    )
    assert code == 0
    frames = [f.to_ndarray(format="rgb24") for f in av.open(str(video)).decode(video=0)]
    assert len(frames) >= 14  # 30 frames per simulated second
    img = frames[len(frames) // 2].astype(float)
    h, w, _ = img.shape
    centre = img[h // 4 : 3 * h // 4, w // 3 : 2 * w // 3].mean(axis=2)
    # the robot: a bright, structured region in the middle of a dark scene
    assert centre.max() > 150 and centre.std() > 20
    assert img[: h // 10].mean() < centre.mean()


def test_view_without_display_says_why(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "talos-stand", "--view", "--set", "duration=0.01", "--quiet"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_video_of_a_pinocchio_run(tmp_path):
    video = tmp_path / "reg.mp4"
    assert (
        main(
            [
                "run",
                "fixed-base-regulation",
                "--set",
                "duration=0.3",
                "--video",
                str(video),
                "--quiet",
                "--no-plots",
                "--out",
                str(tmp_path / "run"),
            ]
        )
        == 0
    )
    frames = [f.to_ndarray(format="rgb24") for f in av.open(str(video)).decode(video=0)]
    assert len(frames) >= 9 and np.asarray(frames[-1]).std() > 10
