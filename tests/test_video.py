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


def _frames_with_and_without_markers(tmp_path, scenario: str) -> tuple[np.ndarray, np.ndarray]:
    """The last frame of ``scenario`` (0.1 s) with the overlay, and the same state rendered
    by a second recorder without it (same camera, one run: the robot is the same)."""
    from mptc.run.loop import simulate
    from mptc.run.outputs import Display
    from mptc.scenarios import loader
    from mptc.video import VideoRecorder

    sc, file = loader.load(scenario, ["duration=0.1"])
    built = loader.build(sc, file)
    show = Display(built, tmp_path / "with.mp4", False)
    cam = show.video.cam
    fixed = cam.type == 0  # mjCAMERA_FREE: a fixed point (fixed base)
    plain = VideoRecorder(
        show.sim.model,
        show.sim.data,
        tmp_path / "plain.mp4",
        track_body=cam.trackbodyid,
        distance=cam.distance,
        title=show.video.title,
        lookat=np.array(cam.lookat) if fixed else None,
    )

    def tick(t, q, v, info):
        show.tick(t, q, v, info)
        plain.capture(t, "  ".join(f"{k} = {x:.3g}" for k, x in info.items()))

    simulate(built, False, "", tick)
    show.close()
    plain.close()
    assert show.video.frames == plain.frames >= 3
    return show.video.last_frame, plain.last_frame


def _pixels(img: np.ndarray, mask: np.ndarray, dominant: str) -> int:
    """Pixels of ``mask`` whose colour is clearly ``dominant`` (red, green or magenta)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    hue = {
        "red": (r > g + 80) & (r > b + 80),
        "green": (g > r + 60) & (g > b + 60),
        "magenta": (r > g + 80) & (b > g + 80),
    }[dominant]
    return int((hue & mask).sum())


def test_video_overlay_draws_targets_com_and_contact_forces(tmp_path):
    marked, plain = _frames_with_and_without_markers(tmp_path, "talos-stand")
    diff = np.abs(marked.astype(int) - plain).sum(axis=2) > 30
    assert 200 < diff.sum() < 0.05 * diff.size  # markers drawn, the robot still there
    assert _pixels(marked, diff, "green") > 20  # the CoM
    assert _pixels(marked, diff, "red") > 20  # the soles' force arrows
    assert _pixels(marked, diff, "magenta") > 5  # the feet's targets
    assert _pixels(plain, diff, "green") == 0  # none of it in the plain frame
    _assert_shows_the_robot(marked)


def test_video_overlay_of_a_fixed_base_run(tmp_path):
    marked, plain = _frames_with_and_without_markers(tmp_path, "fixed-base-tracking")
    diff = np.abs(marked.astype(int) - plain).sum(axis=2) > 30
    assert diff.sum() > 100
    assert _pixels(marked, diff, "magenta") > 5  # the sole task's target
    assert _pixels(marked, diff, "green") > 20  # the CoM


def test_overlay_markers_are_the_targets_com_and_forces_of_the_tick():
    import pinocchio as pin

    from mptc.scenarios import loader
    from mptc.view.overlay import FORCE_SCALE, RGBA, Overlay

    for name, arrows in (("fixed-base-tracking", 0), ("talos-stand", 2)):
        sc, file = loader.load(name)
        built = loader.build(sc, file)
        ov = Overlay(built)
        q, v, t = built.q0, built.v0, 0.3
        if arrows:  # a standing robot: the soles carry its weight after one step
            built.simulator.reset(q, v)
            built.controller.compute(q, v, 0.0)
            built.simulator.step(np.zeros(built.model.n_act))
        marks = ov.markers(t, q, v)
        assert sum(m.arrow for m in marks) == arrows
        com = next(m for m in marks if m.rgba == RGBA["com"])
        data = built.model.model.createData()
        np.testing.assert_allclose(
            com.pos, pin.centerOfMass(built.model.model, data, q), atol=1e-12
        )
        # one sphere per task with position rows, at its reference, in the tasks' order
        spheres = [m.pos for m in marks if m.rgba == RGBA["target"]]
        tracked = [k for k in ov.tasks if {"x", "y", "z"} & set(k.axes)]
        assert len(spheres) == len(tracked) >= 1
        for p, k in zip(spheres, tracked, strict=True):
            np.testing.assert_allclose(p, k.position(t)[0], atol=1e-15)
        for m in marks:
            if m.arrow:  # from the sole along the force, FORCE_SCALE m per N
                assert m.to is not None and 0.05 < (m.to - m.pos)[2] / FORCE_SCALE
