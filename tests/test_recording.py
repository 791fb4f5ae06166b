"""The rerun recording of a run (``--record FILE.rrd``), read back and checked against the log."""

from __future__ import annotations

import warnings

import numpy as np
import pinocchio as pin
import pytest

from mptc import robots
from mptc.cli import main
from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.run import read_run, run
from mptc.view.scene import FORCE_SCALE

rr = pytest.importorskip("rerun")

from mptc.view.recording import read_recording, write_recording  # noqa: E402

F32 = 2e-6  # rerun stores positions and vectors as float32: relative to metres / 1 m arrows


def _rows(entity: dict, component: str) -> np.ndarray:
    """(n, ...) array of one instance per time point."""
    return np.array([np.asarray(x)[0] for x in entity[component]])


@pytest.fixture(scope="module")
def stand(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "stand.rrd"
    res = run("talos-stand", progress=False, plots=False, overrides=["duration=0.1"], record=path)
    return res, read_recording(path)


def test_recording_of_talos_stand_holds_the_logged_run(stand):
    res, rec = stand
    log, n = res.log, len(res.log["t"])
    for ent in ("world/com", "world/com_ref", "world/dcm", "lyapunov/V", "lyapunov/Vdot"):
        assert ent in rec, ent
        # one time point per logged tick, at the logged times (ns resolution)
        assert len(rec[ent]["time"]) == n
        assert np.abs(rec[ent]["time"] - log["t"]).max() < 1e-9
    np.testing.assert_allclose(_rows(rec["world/com"], "Points3D:positions"), log["com"], atol=F32)
    V = np.array([x[0] for x in rec["lyapunov/V"]["Scalars:scalars"]])
    assert np.array_equal(V, log["V"])  # scalars are float64
    # the robot: every link mesh, placed per tick
    meshes = [e for k, e in rec.items() if k.startswith("world/robot/")]
    assert len(meshes) >= 40
    assert all(len(e["time"]) == n for e in meshes)
    assert sum("Mesh3D:vertex_positions" in e["static"] for e in meshes) >= 40
    # the contact forces: an arrow per sole in the contact frame, = the logged wrench
    names = [c.name for c in res.scenario.contacts]
    assert names == ["left_sole", "right_sole"] or len(names) == 2
    for k, c in enumerate(res.scenario.contacts):
        ent = rec[f"world/contacts/{c.name}"]
        assert len(ent["time"]) == n
        arrow = _rows(ent, "Arrows3D:vectors")
        np.testing.assert_allclose(arrow / FORCE_SCALE, log["wrench_meas"][:, k, :3], atol=0.05)
        np.testing.assert_allclose(arrow, FORCE_SCALE * log["wrench_meas"][:, k, :3], rtol=1e-6)
        where = _rows(ent, "Transform3D:translation")
        np.testing.assert_allclose(where, log["contact_pos"][:, k], atol=F32)
        assert log["wrench_meas"][:, k, 2].min() > 100  # standing: the arrows are not zero
        cmd = _rows(rec[f"world/contacts/{c.name}/commanded"], "Arrows3D:vectors")
        np.testing.assert_allclose(cmd, FORCE_SCALE * log["wrench_cmd"][:, k, :3], rtol=1e-6)


def test_recording_draws_the_cartesian_targets_and_frames(stand):
    res, rec = stand
    model = robots.load("talos")
    data = model.model.createData()
    for name in ("left_foot", "right_foot", "torso"):
        target, frame = rec[f"world/targets/{name}"], rec[f"world/frames/{name}"]
        assert len(target["time"]) == len(res.log["t"])
        assert "TransformAxes3D:axis_length" in target["static"]  # 6-D tasks: axes drawn
        pos = _rows(frame, "Transform3D:translation")
        # the frame's pose: forward kinematics of the logged q
        task = next(t for t in res.scenario.tasks if t.name == name)
        fid = model.frame_id(task.frame)
        for i in (0, len(pos) - 1):
            pin.framesForwardKinematics(model.model, data, res.log["q"][i])
            np.testing.assert_allclose(pos[i], data.oMf[fid].translation, atol=F32)
        # a standing foot's target stays where the foot is (mm)
        if name != "torso":
            assert np.abs(_rows(target, "Transform3D:translation") - pos).max() < 0.01


def test_recording_of_a_fixed_base_run_has_the_moving_target(tmp_path):
    path = tmp_path / "tracking.rrd"
    res = run(
        "fixed-base-tracking", progress=False, plots=False, overrides=["duration=0.2"], record=path
    )
    rec = read_recording(path)
    n = len(res.log["t"])
    cart = [k for k in rec if k.startswith("world/targets/")]
    assert cart, "the tracking scenario has a Cartesian task"
    target = _rows(rec[cart[0]], "Transform3D:translation")
    assert target.shape == (n, 3)
    assert np.ptp(target, axis=0).max() > 1e-4  # a moving reference moves in the recording
    assert "world/dcm" not in rec and "world/floor" not in rec  # fixed base: no DCM, no floor
    assert "world/com" in rec and len(rec["world/com"]["time"]) == n
    assert not any(k.startswith("world/contacts/") for k in rec)


def test_a_robot_without_shapes_is_drawn_as_a_skeleton(tmp_path):
    model = robots.load("panda")
    bare = RobotModel(model.model, name="bare", q_reference=model.q_reference)  # no source file
    q = np.array([bare.q_reference, bare.q_reference + 0.1])
    log = {"t": np.array([0.0, 0.01]), "q": q, "V": np.array([2.0, 1.0])}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no source is said in the recording, not warned
        write_recording(tmp_path / "bare.rrd", bare, log)
    rec = read_recording(tmp_path / "bare.rrd")
    strips = rec["world/robot/skeleton"]["LineStrips3D:strips"]
    assert len(strips) == 2 and len(strips[0]) == bare.model.njoints - 1
    assert "skeleton" in str(rec["world/robot/note"]["static"]["TextDocument:text"])
    assert not any(
        k.startswith("world/robot/") and "skeleton" not in k and "note" not in k for k in rec
    )


def test_bad_recording_paths_are_refused(tmp_path, capsys):
    assert main(["run", "fixed-base-regulation", "--record", str(tmp_path / "x.mp4")]) == 2
    assert "must end in .rrd" in capsys.readouterr().err
    with pytest.raises(ConfigurationError, match="push_test"):
        run("talos-push", progress=False, record=tmp_path / "push.rrd")
    with pytest.raises(ConfigurationError, match="at least one row"):
        write_recording(tmp_path / "empty.rrd", robots.load("ur5"), {"t": np.zeros(0)})


def test_cli_record_writes_one_file_per_compared_run(tmp_path, capsys):
    base = tmp_path / "rec.rrd"
    argv = ["run", "fixed-base-regulation", "--controller", "mptc,id", "--record", str(base)]
    argv += ["--set", "duration=0.02", "--out", str(tmp_path / "o"), "--quiet", "--no-plots"]
    assert main(argv) == 0
    for c in ("mptc", "id"):
        f = tmp_path / f"rec-fixed-base-regulation-{c}.rrd"
        _, log = read_run(tmp_path / "o" / f"fixed-base-regulation-{c}")
        times = read_recording(f)["lyapunov/V"]["time"]
        assert len(times) == len(log["t"]) and np.abs(times - log["t"]).max() < 1e-9


ARM_MJCF = """<mujoco model="arm"><worldbody><body name="base">
  <geom type="box" size="0.1 0.1 0.05"/>
  <body name="l1" pos="0 0 0.1"><joint name="j1" type="hinge" axis="0 0 1"/>
    <inertial pos="0 0 0.2" mass="1" diaginertia="0.01 0.01 0.01"/>
    <geom type="capsule" fromto="0 0 0 0 0 0.4" size="0.04"/>
    <body name="l2" pos="0 0 0.4"><joint name="j2" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0.15" mass="0.5" diaginertia="0.01 0.01 0.01"/>
      <geom type="cylinder" size="0.03 0.15" pos="0 0 0.15"/>
      <geom type="sphere" size="0.05" pos="0 0 0.3"/>
</body></body></body></worldbody></mujoco>"""


def test_a_user_mjcf_robot_is_recorded_with_its_primitive_shapes(tmp_path):
    f = tmp_path / "arm.xml"
    f.write_text(ARM_MJCF)
    model = RobotModel.from_mjcf(str(f))
    a, b = 0.3, 0.5
    log = {"t": np.array([0.0, 0.1]), "q": np.array([[0.0, 0.0], [a, b]])}
    write_recording(tmp_path / "arm.rrd", model, log)
    rec = read_recording(tmp_path / "arm.rrd")
    kinds = {k: next(iter(e["static"])).split(":")[0] for k, e in rec.items() if "robot/" in k}
    assert sorted(kinds.values()) == ["Boxes3D", "Capsules3D", "Cylinders3D", "Ellipsoids3D"]
    sphere = next(k for k, v in kinds.items() if v == "Ellipsoids3D")
    # the sphere: 0.3 m up link 2 (hinge y, b) on link 1 (hinge z, a) 0.5 m above the base
    expected = np.array(
        [0.3 * np.sin(b) * np.cos(a), 0.3 * np.sin(b) * np.sin(a), 0.5 + 0.3 * np.cos(b)]
    )
    got = _rows(rec[sphere], "Transform3D:translation")
    np.testing.assert_allclose(got[1], expected, atol=F32)
    np.testing.assert_allclose(got[0], [0.0, 0.0, 0.8], atol=F32)


def test_a_run_folder_is_recorded_afterwards_with_its_targets(tmp_path):
    out = tmp_path / "run"
    run("fixed-base-tracking", progress=False, plots=False, overrides=["duration=0.1"], out_dir=out)
    _, log = read_run(out)
    write_recording(tmp_path / "after.rrd", robots.load("talos_left_leg"), log)
    rec = read_recording(tmp_path / "after.rrd")
    target = _rows(rec["world/targets/foot"], "Transform3D:translation")
    np.testing.assert_allclose(target, log["cartesian_target"][:, 0, :3], atol=F32)
    frame = _rows(rec["world/frames/foot"], "Transform3D:translation")
    np.testing.assert_allclose(frame, log["cartesian_pose"][:, 0, :3], atol=F32)
    names = sorted(k.split("/")[-1] for k in rec if k.startswith("task_error/"))
    assert names == sorted(str(n) for n in log["task_names"])
