"""`mptc new --base floating` for files whose feet have no collision geometry (issue 21):
feet from the links' visual geometry, a bare leg's link frame as a point foot, a biped on
bare legs refused naming them, the plant reading the visuals of a file without collision
geometry, and example-robot-data's Alexander (visual meshes only) standing through the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mptc import robots
from mptc.errors import ModelError

INERTIAL = (
    '<inertial><mass value="{m}"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" '
    'iyz="0"/></inertial>'
)
FOOT_BOX = (0.2, 0.1, 0.02)  # [m] the feet's visual box


def _file_axes(v: tuple[float, float, float], y_up: bool) -> str:
    """World (x forward, y left, z up) coordinates as the file writes them: as they are, or,
    for a file drawn with y up (the base turned by Rx(90 deg) stands it), (x, z, -y)."""
    x, y, z = v
    return " ".join(str(c) for c in ((x, z, -y) if y_up else (x, y, z)))


def _leg(side: str, y: float, x: float, foot: str, y_up: bool = False) -> str:
    """A leg of hip (revolute), shin (revolute) and ankle (revolute) links under ``base``;
    ``foot`` is the foot link's geometry elements."""
    out = ""
    parent = "base"
    axis = _file_axes((0, 1, 0), y_up)
    for k, (link, xyz) in enumerate(
        [("hip", (x, y, -0.05)), ("shin", (0, 0, -0.3)), ("foot", (0, 0, -0.3))]
    ):
        name = f"{side}_{link}"
        body = foot if link == "foot" else ""
        out += f'<link name="{name}">{INERTIAL.format(m=1.0)}{body}</link>'
        out += (
            f'<joint name="{side}_j{k}" type="revolute"><parent link="{parent}"/>'
            f'<child link="{name}"/><origin xyz="{_file_axes(xyz, y_up)}"/><axis xyz="{axis}"/>'
            '<limit effort="200" lower="-1" upper="1" velocity="10"/></joint>'
        )
        parent = name
    return out


def _urdf(
    tmp_path: Path,
    legs: list[tuple[str, float, float]],
    foot: str,
    base: str,
    y_up: bool = False,
) -> Path:
    """A floating robot file: a base box (``base``: its geometry) and ``legs`` (side, y, x),
    drawn with z up or (``y_up``) with y up."""
    text = f'<robot name="bot"><link name="base">{INERTIAL.format(m=10.0)}{base}</link>'
    text += "".join(_leg(side, y, x, foot, y_up) for side, y, x in legs) + "</robot>"
    f = tmp_path / "bot.urdf"
    f.write_text(text)
    return f


def _box(tag: str, size: tuple[float, float, float], z: float, y_up: bool = False) -> str:
    """A ``tag`` (visual, collision) box of ``size`` (world axes) centred ``z`` below the link."""
    dims = _file_axes(size, y_up).replace("-", "")
    at = _file_axes((0, 0, z), y_up)
    return f'<{tag}><origin xyz="{at}"/><geometry><box size="{dims}"/></geometry></{tag}>'


BIPED = [("l", 0.1, 0.0), ("r", -0.1, 0.0)]
QUADRUPED = [("fl", 0.1, 0.2), ("fr", -0.1, 0.2), ("rl", 0.1, -0.2), ("rr", -0.1, -0.2)]
BASE_COLLISION = _box("collision", (0.3, 0.3, 0.1), 0.0)


def _load(path: Path):
    return robots.load(str(path), floating_base=True)


def test_feet_with_only_visual_geometry_are_found_from_it(tmp_path: Path) -> None:
    """The base has collision geometry, the feet only a visual box: the feet are the visual
    boxes' bottoms (before: the base's box was the robot's lowest geometry, "not legged")."""
    from mptc.starter_floating import SOLE_FRACTION, find_feet

    foot = _box("visual", FOOT_BOX, -0.01)
    robot = _load(_urdf(tmp_path, BIPED, foot, BASE_COLLISION))
    feet = find_feet(robot, robot.q_reference)
    assert [(f.frame, f.kind, f.source) for f in feet] == [
        ("l_foot", "surface", "visual"),
        ("r_foot", "surface", "visual"),
    ]
    for f in feet:
        assert f.half_lengths == pytest.approx([SOLE_FRACTION * s / 2 for s in FOOT_BOX[:2]])
        assert f.xyz == pytest.approx([0.0, 0.0, -0.02], abs=1e-9)  # the box's bottom face


def test_a_foot_whose_collision_mesh_cannot_be_read_gets_its_visual_geometry(
    tmp_path: Path,
) -> None:
    from mptc.starter_floating import find_feet

    missing = (
        '<collision><geometry><mesh filename="package://nowhere/foot.stl"/></geometry></collision>'
    )
    robot = _load(_urdf(tmp_path, BIPED, missing + _box("visual", FOOT_BOX, -0.01), BASE_COLLISION))
    feet = find_feet(robot, robot.q_reference)
    assert [(f.kind, f.source) for f in feet] == [("surface", "visual")] * 2


def test_collision_geometry_wins_over_visual_geometry(tmp_path: Path) -> None:
    """A foot with both: its collision box (smaller) is the sole, not its visual one."""
    from mptc.starter_floating import find_feet

    foot = _box("visual", FOOT_BOX, -0.01) + _box("collision", (0.1, 0.06, 0.02), -0.01)
    robot = _load(_urdf(tmp_path, BIPED, foot, BASE_COLLISION))
    feet = find_feet(robot, robot.q_reference)
    assert {f.source for f in feet} == {"collision"}
    assert feet[0].half_lengths == pytest.approx([0.04, 0.024])


def test_bare_legs_of_a_quadruped_are_point_feet_at_their_frames(tmp_path: Path) -> None:
    """No geometry on the legs at all: the lowest link frame of each leg is a point foot, a
    ball of BALL_RADIUS_M whose bottom is at the frame (the plant needs a geometry)."""
    from mptc.starter_floating import BALL_RADIUS_M, find_feet

    robot = _load(_urdf(tmp_path, QUADRUPED, "", BASE_COLLISION))
    q = robot.q_reference
    feet = find_feet(robot, q)
    assert [f.frame for f in feet] == ["fl_foot", "fr_foot", "rl_foot", "rr_foot"]
    for f in feet:
        assert (f.kind, f.source, f.radius) == ("point", "frame", BALL_RADIUS_M)
        pl = robot.placement_at(robot.model.getFrameId(f.frame, pin.FrameType.BODY), q)
        centre = pl.rotation @ f.xyz + pl.translation
        assert centre - pl.translation == pytest.approx([0, 0, BALL_RADIUS_M], abs=1e-9)


def test_a_biped_on_bare_legs_is_refused_naming_the_links(tmp_path: Path) -> None:
    from mptc.starter import starter_scenario

    path = _urdf(tmp_path, BIPED, "", "")
    with pytest.raises(
        ModelError, match=r"no geometry \(l_foot, r_foot.*declare the soles by hand"
    ):
        starter_scenario("x", str(path), _load(path))


def test_the_starter_comment_says_the_feet_came_from_visual_geometry(tmp_path: Path) -> None:
    from mptc.starter import starter_scenario

    path = _urdf(tmp_path, BIPED, _box("visual", FOOT_BOX, -0.01), BASE_COLLISION)
    text = starter_scenario("x", str(path), _load(path))
    header = text.split("\nname:", 1)[0]
    flat = " ".join(line.removeprefix("# ") for line in header.splitlines())
    assert "found from its visual geometry (the link has no collision geometry" in flat
    feet = header.split("# Feet:", 1)[1].split("# Gains:", 1)[0]
    assert max(len(line) for line in feet.splitlines()) <= 92  # wrapped


def test_the_plant_reads_the_visuals_of_a_file_without_collision_geometry(tmp_path: Path) -> None:
    """A URDF with no <collision> element: the plant's geoms are its visuals (a knee on the
    floor is seen); with one collision element, the visuals stay out."""
    from mptc.sim.mujoco_source import parse_source

    shin = _box("visual", (0.05, 0.05, 0.3), -0.15)
    none = _load(_urdf(tmp_path, BIPED, shin, ""))
    assert len(parse_source(none, True)[0].compile().geom_bodyid) == 2
    assert len(parse_source(none, True, visual=False)[0].compile().geom_bodyid) == 0
    some = _load(_urdf(tmp_path, BIPED, shin, BASE_COLLISION))
    assert len(parse_source(some, True)[0].compile().geom_bodyid) == 1


ALEXANDER = "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf"


def test_alexander_with_visual_meshes_only_stands_through_the_cli(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """example-robot-data's Alexander has no <collision> element: `mptc new` finds its soles
    from the visual meshes, and the file as written stands 1 s (the soles carry the weight)."""
    from mptc.cli import main

    monkeypatch.chdir(tmp_path)
    urdf = str(robots.robots_dir() / ALEXANDER)
    assert main(["new", "alex", "--robot", urdf, "--base", "floating"]) == 0
    text = (tmp_path / "alex.yaml").read_text()
    assert "its visual geometry" in text and "type: surface" in text
    code = main(["run", "alex.yaml", "--out", "out", "--set", "duration=1", "--no-plots"])
    assert code == 0
    m = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert m["fell"] is False and m["qp_failures"] == 0
    assert m["max_com_error_m"] < 0.01
    assert np.isclose(m["contact_force_sum_over_weight"], 1.0, atol=0.05)


def test_a_file_drawn_with_y_up_stands_turned_upright(tmp_path: Path) -> None:
    """The same biped drawn with y up (legs along -y): with z up its lowest links are one
    side's (no two legs); the starter turns the base by base_rpy = [pi/2, 0, 0] and the
    written scenario starts with both soles flat on the floor."""
    from mptc.scenarios import loader
    from mptc.starter import starter_scenario

    foot = _box("visual", FOOT_BOX, -0.01, y_up=True)
    path = _urdf(tmp_path, BIPED, foot, _box("collision", (0.3, 0.3, 0.1), 0.0, True), True)
    text = starter_scenario("x", str(path), _load(path))
    flat = " ".join(line.removeprefix("# ") for line in text.splitlines())
    assert "base_rpy: [1.570796, 0, 0]" in text and "drawn with +y up" in flat
    built = loader.build(*loader.load(__import__("yaml").safe_load(text)))
    robot = built.model
    for name in ("l_foot_sole", "r_foot_sole"):
        pl = robot.placement_at(robot.model.getFrameId(name), built.q0)
        assert pl.translation[2] == pytest.approx(0.0, abs=1e-6)  # on the floor
        assert pl.rotation[2, 2] == pytest.approx(1.0, abs=1e-6)  # flat


def test_base_rpy_needs_a_floating_base(tmp_path: Path) -> None:
    from mptc.errors import ScenarioError
    from mptc.scenarios import loader

    f = tmp_path / "s.yaml"
    f.write_text(
        "name: t\nrobot: panda\nduration: 0.01\ninitial_state: {base_rpy: [0, 0, 1]}\n"
        "tasks:\n  - {name: p, type: joint, joints: all, K: 1, D: 0.1}\n"
    )
    with pytest.raises(ScenarioError) as exc:
        loader.build(*loader.load(str(f)))
    assert exc.value.key == "initial_state.base_rpy" and "floating-base" in str(exc.value)


def test_the_plant_weighs_a_massless_link_between_two_joints(tmp_path: Path) -> None:
    """A 2-DoF hip made of two 1-DoF joints through a link with no <inertial> (human.urdf's
    ``*_virtual``): MuJoCo refuses a massless moving body; the plant gives it 1e-9 kg and
    its mass matrix stays Pinocchio's (before: "mass and inertia of moving bodies")."""
    import mujoco

    from mptc.sim.mujoco_build import build_mjmodel
    from mptc.sim.mujoco_convert import index_map, pin_dynamics_from_mj

    text = (
        f'<robot name="hip"><link name="base">{INERTIAL.format(m=5.0)}</link>'
        '<link name="virtual"/>'
        f'<link name="thigh">{INERTIAL.format(m=2.0)}</link>'
        '<joint name="hz" type="revolute"><parent link="base"/><child link="virtual"/>'
        '<axis xyz="0 0 1"/><limit effort="10" lower="-1" upper="1" velocity="1"/></joint>'
        '<joint name="hx" type="revolute"><parent link="virtual"/><child link="thigh"/>'
        '<origin xyz="0 0 -0.1"/><axis xyz="1 0 0"/>'
        '<limit effort="10" lower="-1" upper="1" velocity="1"/></joint></robot>'
    )
    (tmp_path / "hip.urdf").write_text(text)
    robot = _load(tmp_path / "hip.urdf")
    m, _ = build_mjmodel(robot, floor=False)
    q = robot.q_reference.copy()
    q[7:] = [0.3, -0.4]  # the joints (after the base position and quaternion)
    M_mj, _ = pin_dynamics_from_mj(m, mujoco.MjData(m), index_map(m, robot), q, np.zeros(robot.nv))
    M_pin = pin.crba(robot.model, robot.model.createData(), q)
    M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
    np.testing.assert_allclose(M_mj, M_pin, atol=1e-8)


@settings(max_examples=30, deadline=None)
@given(rpy=st.lists(st.floats(-3.1, 3.1), min_size=3, max_size=3))
def test_base_rpy_is_the_initial_base_orientation(rpy: list[float]) -> None:
    """Any roll-pitch-yaw: the initial base rotation is Rz Ry Rx of it, the joints untouched."""
    from mptc.scenarios import schema as S
    from mptc.scenarios.build_robot import build_initial_state

    robot = robots.load("go2")
    q, _ = build_initial_state(S.InitialState(base_rpy=rpy), robot, "<test>")
    R = pin.Quaternion(q[3:7]).toRotationMatrix()
    np.testing.assert_allclose(R, pin.rpy.rpyToMatrix(*rpy), atol=1e-9)
    np.testing.assert_array_equal(q[7:], robot.q_reference[7:])
    assert abs(np.linalg.norm(q[3:7]) - 1.0) < 1e-12
