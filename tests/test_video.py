"""Offscreen video of a MuJoCo run (no GPU, no display) and the viewer's clear refusal."""

from __future__ import annotations

import av
import numpy as np

from mptc.cli import main

FPS = 30  # frames per simulated second (VideoRecorder's default)
SIZE = (360, 480)  # (height, width) of a frame


def _render(tmp_path, scenario: str, *overrides: str) -> list[np.ndarray]:
    """Run ``scenario`` with ``--set`` ``overrides`` into an MP4; its decoded RGB frames."""
    video = tmp_path / f"{scenario}.mp4"
    sets = [arg for kv in overrides for arg in ("--set", kv)]
    args = ["run", scenario, *sets, "--video", str(video), "--quiet", "--no-plots"]
    assert main([*args, "--out", str(tmp_path / "run")]) == 0
    return [f.to_ndarray(format="rgb24") for f in av.open(str(video)).decode(video=0)]


def _assert_shows_the_robot(frame: np.ndarray) -> None:
    """The robot: a bright, structured region in the middle of a dark scene."""
    img = frame.astype(float)
    h, w, _ = img.shape
    centre = img[h // 4 : 3 * h // 4, w // 3 : 2 * w // 3].mean(axis=2)
    assert centre.max() > 150 and centre.std() > 20
    assert img[: h // 10].mean() < centre.mean()


def _floor_between_the_legs(frame: np.ndarray) -> int:
    """Pixels of floor seen between the outermost robot pixels of the rows of the shins."""
    grey = frame.astype(float).mean(axis=2)
    h, w = grey.shape
    floor = np.median(grey[-h // 10 :])
    robot = np.abs(grey[int(0.66 * h) : int(0.8 * h), w // 4 : 3 * w // 4] - floor) > 8
    gaps = 0
    for row in robot:
        cols = np.flatnonzero(row)
        if cols.size:
            gaps += cols[-1] - cols[0] + 1 - cols.size
    return int(gaps)


def _legs_opened(at_rest: np.ndarray) -> int:
    """Floor between the legs above which they count as apart (3x that of ``at_rest``)."""
    return 3 * max(_floor_between_the_legs(at_rest), 10)


def test_video_of_talos_stand_shows_the_robot(tmp_path):
    frames = _render(tmp_path, "talos-stand", "duration=0.5")
    assert len(frames) >= 14
    _assert_shows_the_robot(frames[len(frames) // 2])
    # the control of the walking test below: standing (CoM sway) never opens the legs
    assert max(map(_floor_between_the_legs, frames)) < _legs_opened(frames[0])


def test_video_of_talos_walk_shows_a_step(tmp_path):
    # one step: the left foot swings over 0.5-1.3 s (t_init 0.5 s, T_SS 0.8 s)
    frames = _render(tmp_path, "talos-walk", "walking.steps=1", "duration=1.0")
    assert len(frames) >= 30 and all(f.shape == (*SIZE, 3) for f in frames)
    _assert_shows_the_robot(frames[0])
    _assert_shows_the_robot(frames[round(0.9 * FPS)])  # mid-swing
    # at rest the legs overlap in the camera's view; in the second half of the swing the
    # left leg is lifted and forward and the floor shows between the legs (~7x)
    swing = frames[round(0.8 * FPS) :]
    assert max(map(_floor_between_the_legs, swing)) > _legs_opened(frames[0])


def test_view_without_display_says_why(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert main(["run", "talos-stand", "--view", "--set", "duration=0.01", "--quiet"]) == 2
    assert "needs a display" in capsys.readouterr().err


def test_video_of_a_pinocchio_run(tmp_path):
    frames = _render(tmp_path, "fixed-base-regulation", "duration=0.3")
    assert len(frames) >= 9 and np.asarray(frames[-1]).std() > 10
