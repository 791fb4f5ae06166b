"""The compiled dynamics pass (mptc._dynamics) against the Pinocchio Python calls it replaces.

For each robot and 20 random states, every output of ``Dynamics.update`` is compared with
what mptc computes through Pinocchio's Python bindings today: ``RobotModel.update`` (Minv,
tau_g, C; M on access), ``RobotModel.frame`` (LOCAL_WORLD_ALIGNED placement, J, Jdot),
``Contact.generator`` (the LOCAL frame Jacobian) and ``mptc.model.centroidal`` (com, Ag, dAg,
mass). Both run the same libpinocchio code on the same model, so the numbers are expected
bit for bit; the tolerance asserted is 1e-12 relative, and exactness is asserted separately.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from mptc import dynamics, robots
from mptc.contacts import SurfaceContact
from mptc.model import RobotModel, centroidal

pytestmark = pytest.mark.skipif(
    not dynamics.available(), reason=f"mptc._dynamics not usable: {dynamics.status()}"
)

DATA = Path(__file__).parent / "data"
N_STATES = 20
RTOL = 1e-12

#: an MJCF with every joint kind the loaders make of one: free root, hinge, slide, ball
MJCF = """<mujoco model="mixed_mjcf"><worldbody><body name="torso" pos="0 0 1">
<freejoint name="base_free"/><geom type="sphere" size="0.1" mass="5"/>
<body name="thigh"><joint name="hip" type="hinge" axis="0 1 0" range="-1.5 1.5"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.4" size="0.03" mass="1.2"/>
<body name="shank" pos="0 0 -0.4"><joint name="slider" type="slide" axis="0 0 1" range="-0.1 0.1"/>
<geom type="capsule" fromto="0 0 0 0 0 -0.3" size="0.03" mass="0.7"/>
<site name="foot" pos="0.02 0 -0.3"/></body></body>
<body name="arm" pos="0 0.15 0"><joint name="shoulder" type="hinge" axis="1 0 0"/>
<geom type="capsule" fromto="0 0 0 0 0.3 0" size="0.02" mass="0.4"/></body>
</body></worldbody></mujoco>
"""


def _states(robot: RobotModel, n: int = N_STATES, seed: int = 7):
    """n random (q, v): half pin.randomConfiguration within the (finite-made) limits, half
    pin.integrate of q_reference by a random velocity."""
    model = robot.model
    rng = np.random.default_rng(seed)
    lo = np.nan_to_num(np.asarray(model.lowerPositionLimit, float), posinf=3.0, neginf=-3.0)
    hi = np.nan_to_num(np.asarray(model.upperPositionLimit, float), posinf=3.0, neginf=-3.0)
    lo, hi = np.maximum(lo, -3.0), np.minimum(hi, 3.0)
    pin.seed(seed)
    out = []
    for i in range(n):
        if i % 2 == 0:
            q = pin.randomConfiguration(model, lo, hi)
        else:
            q = pin.integrate(model, robot.q_reference, 0.5 * rng.standard_normal(robot.nv))
        out.append((np.asarray(q, float), rng.standard_normal(robot.nv)))
    return out


def _close(name: str, got, want) -> None:
    got, want = np.asarray(got, float), np.asarray(want, float)
    assert got.shape == want.shape, f"{name}: shape {got.shape} != {want.shape}"
    scale = max(1.0, float(np.max(np.abs(want)))) if want.size else 1.0
    err = float(np.max(np.abs(got - want))) if want.size else 0.0
    assert err <= RTOL * scale, f"{name}: max error {err:.3e} (scale {scale:.3e})"


def _python_pass(robot: RobotModel, q, v, lwa, local, contacts):
    """Today's Python-call sequence: what the compiled pass must reproduce."""
    terms = robot.update(q, v)
    frames = []
    for f in lwa:
        ft = robot.frame(f)
        frames.append((ft.placement.rotation, ft.placement.translation, ft.J, ft.Jdot))
    if contacts is not None:
        locs = [c.generator(robot) for c in contacts]
    else:
        locs = [pin.getFrameJacobian(robot.model, robot.data, f, pin.LOCAL) for f in local]
    ct = centroidal(robot)
    return terms, frames, locs, ct


def _compare(robot: RobotModel, lwa: list[int], local: list[int], contacts=None, exact=False):
    dyn = dynamics.for_robot(robot, lwa, local, centroidal=True)
    assert dyn.model_binary() == dynamics.serialize_model(robot.model)  # exact transfer
    n_exact = n_total = 0
    for q, v in _states(robot):
        Minv, tau_g, C, frames, locs, cen = dyn.update(q, v)
        terms, frames_py, locs_py, ct = _python_pass(robot, q, v, lwa, local, contacts)
        pairs = [("Minv", Minv, terms.Minv), ("tau_g", tau_g, terms.tau_g), ("C", C, terms.C)]
        for k, f in enumerate(lwa):
            for label, a, b in zip(("R", "p", "J", "Jdot"), frames[k], frames_py[k], strict=True):
                pairs.append((f"frame {f} {label}", a, b))
        for k, f in enumerate(local):
            pairs.append((f"frame {f} LOCAL J", locs[k], locs_py[k]))
        com, Ag, dAg, mass = cen
        pairs += [("com", com, ct.com), ("Ag", Ag, ct.Ag), ("dAg", dAg, ct.dAg)]
        pairs += [("mass", mass, ct.mass), ("M", dyn.mass_matrix(q), terms.M)]
        for name, a, b in pairs:
            _close(f"{robot.name} {name}", a, b)
            n_total += 1
            n_exact += bool(np.array_equal(a, b))
        assert len(frames) == len(lwa) and len(locs) == len(local)
    if exact:
        assert n_exact == n_total, f"{n_total - n_exact} of {n_total} outputs not bit-exact"


# ----------------------------------------------------------------------------- robots
@pytest.fixture(scope="module")
def talos():
    return robots.load("talos")


def test_talos_balance_frames(talos):
    soles = [talos.frame_id("left_sole_link"), talos.frame_id("right_sole_link")]
    lwa = [*soles, talos.frame_id("torso_2_link")]
    contacts = [SurfaceContact(talos, n, 0.2, 0.1) for n in ("left_sole_link", "right_sole_link")]
    _compare(talos, lwa, soles, contacts, exact=True)


def test_talos_many_frames(talos):
    ids = list(range(0, talos.model.nframes, 7))
    _compare(talos, ids, ids[::-1])


def test_panda_fixed_base():
    panda = robots.load("panda")
    hand = panda.frame_id("panda_hand")
    _compare(panda, [hand, panda.frame_id("panda_link4")], [hand], exact=True)


def test_mixed_joints_urdf_nq_not_nv():
    robot = RobotModel.from_urdf(str(DATA / "mixed_joints.urdf"))
    assert robot.nq != robot.nv
    tool = robot.frame_id("tool")
    _compare(robot, [tool, robot.frame_id("link2")], [tool], exact=True)


def test_mixed_joints_urdf_floating():
    robot = RobotModel.from_urdf(str(DATA / "mixed_joints.urdf"), floating_base=True)
    tool = robot.frame_id("tool")
    _compare(robot, [tool], [tool, robot.frame_id("link3")])


def test_added_frame(talos):
    robot = talos.copy()
    fid = robot.add_frame(
        "toe_tip",
        "left_sole_link",
        pin.SE3(pin.rpy.rpyToMatrix(0.1, -0.2, 0.3), np.array([0.1, 0.02, -0.01])),
    )
    assert fid == robot.model.nframes - 1
    _compare(robot, [fid, robot.frame_id("right_sole_link")], [fid], exact=True)


def test_scaled_model(talos):
    robot = talos.scaled(1.3, 0.8)
    soles = [robot.frame_id("left_sole_link"), robot.frame_id("right_sole_link")]
    _compare(robot, soles, soles, exact=True)


def test_reduced_model(talos):
    legs = robots.load("talos_legs")
    soles = [legs.frame_id("left_sole_link"), legs.frame_id("right_sole_link")]
    _compare(legs, soles, soles)


def test_mjcf_model(tmp_path):
    path = tmp_path / "mixed.xml"
    path.write_text(MJCF)
    robot = RobotModel.from_mjcf(str(path))
    assert robot.floating_base
    foot = robot.frame_id("foot")
    _compare(robot, [foot, robot.frame_id("arm")], [foot], exact=True)


# ----------------------------------------------------------------------------- API
def test_fresh_arrays_every_call(talos):
    f = talos.frame_id("left_sole_link")
    dyn = dynamics.for_robot(talos, [f], [f], centroidal=True)
    (q1, v1), (q2, v2) = _states(talos, 2)
    out1 = dyn.update(q1, v1)
    keep = [np.array(a, copy=True) for a in (out1[0], out1[2], *out1[3][0], out1[4][0])]
    dyn.update(q2, v2)
    for a, b in zip((out1[0], out1[2], *out1[3][0], out1[4][0]), keep, strict=True):
        assert np.array_equal(a, b)  # an old tick's results are not overwritten
        assert a.flags.c_contiguous and a.flags.owndata and a.dtype == np.float64


def test_shapes_and_no_centroidal(talos):
    nv = talos.nv
    dyn = dynamics.for_robot(talos, [], [], centroidal=False)
    Minv, tau_g, C, frames, locs, cen = dyn.update(talos.q_reference, np.zeros(nv))
    assert Minv.shape == C.shape == (nv, nv) and tau_g.shape == (nv,)
    assert frames == () and locs == () and cen is None
    assert np.array_equal(Minv, Minv.T)
    assert (dyn.nq, dyn.nv, dyn.centroidal) == (talos.nq, nv, False)


def test_wrong_sizes_raise_value_error(talos):
    dyn = dynamics.for_robot(talos, [1], [1], centroidal=True)
    q, v = talos.q_reference, np.zeros(talos.nv)
    for bad_q, bad_v in (
        (q[:-1], v),
        (q, v[:-1]),
        (np.append(q, 0.0), v),
        (q.reshape(-1, 1), v),
        (np.zeros(0), v),
        (q, np.zeros((talos.nv, 2))),
    ):
        with pytest.raises(ValueError, match="must be a 1-D array of size"):
            dyn.update(bad_q, bad_v)
    with pytest.raises(ValueError, match="size 39"):
        dyn.mass_matrix(q[:5])
    with pytest.raises(TypeError):
        dyn.update("not a vector", v)
    # still usable afterwards, and lists / int arrays are converted
    out = dyn.update(list(q), np.zeros(talos.nv, dtype=int))
    assert np.isfinite(out[0]).all()


def test_unknown_frame_id_raises(talos):
    blob = dynamics.serialize_model(talos.model)
    D = dynamics._compiled.Dynamics
    for lwa, local in (([talos.model.nframes], []), ([], [-1]), ([0, 10**9], [])):
        with pytest.raises(ValueError, match="unknown frame id"):
            D(blob, lwa, local, False)


def test_bad_serialized_model_raises(talos):
    blob = dynamics.serialize_model(talos.model)
    D = dynamics._compiled.Dynamics
    for bad in (b"", b"garbage", blob[: len(blob) // 2], "not an archive"):
        with pytest.raises(ValueError, match="could not load the serialized model"):
            D(bad, [], [], False)
    with pytest.raises(TypeError):
        D(12, [], [], False)
    with pytest.raises(ValueError, match="no joints"):
        D(dynamics.serialize_model(pin.Model()), [], [], False)


def test_text_archive_is_exact_too(talos):
    f = talos.frame_id("left_sole_link")
    a = dynamics._compiled.Dynamics(talos.model.saveToString(), [f], [f], True)
    b = dynamics.for_robot(talos, [f], [f], centroidal=True)
    assert a.model_binary() == b.model_binary()
    q, v = _states(talos, 1)[0]
    for x, y in zip(a.update(q, v)[:3], b.update(q, v)[:3], strict=True):
        assert np.array_equal(x, y)
