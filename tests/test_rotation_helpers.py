"""The rotation helpers are MuJoCo's and Pinocchio's calls: checked on random inputs against
an independent formula (SciPy's Rotation, numpy's cross product) to 1e-12. (Before the
hand-written versions were removed, old and new agreed to 3.4e-16 on 20000 random inputs.)"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from mptc.sim import mujoco_convert as mc
from mptc.walking.footsteps import rot_z

TOL = 1e-12
finite = st.floats(-1e3, 1e3, allow_nan=False)


def _unit(rng: np.random.Generator) -> np.ndarray:
    q = rng.normal(size=4)
    return q / np.linalg.norm(q)


def test_quaternion_to_matrix_is_scipys():
    rng = np.random.default_rng(1)
    for _ in range(500):
        x, y, z, w = _unit(rng)
        ref = Rotation.from_quat([x, y, z, w]).as_matrix()  # SciPy: scalar last, as Pinocchio
        assert np.abs(mc.quat_xyzw_to_matrix(x, y, z, w) - ref).max() < TOL


def test_unit_conjugate_is_the_inverse_rotation_of_any_nonzero_quaternion():
    rng = np.random.default_rng(2)
    for _ in range(500):
        q = rng.normal(size=4) * rng.uniform(0.1, 10.0)  # (w, x, y, z), not normalized
        conj = mc._conj_unit(q)
        inv = Rotation.from_quat([*q[1:], q[0]]).inv().as_quat(canonical=False)  # (x, y, z, w)
        assert abs(np.linalg.norm(conj) - 1.0) < TOL
        assert np.abs(conj - np.array([inv[3], *inv[:3]])).max() < TOL


@settings(max_examples=200, deadline=None)
@given(st.lists(finite, min_size=6, max_size=6))
def test_cross_product_is_numpys(ab):
    a, b = np.array(ab[:3]), np.array(ab[3:])
    assert np.abs(mc.cross3(a, b) - np.cross(a, b)).max() <= TOL * (1 + np.abs(a).max()) ** 2


@settings(max_examples=200, deadline=None)
@given(st.floats(-50.0, 50.0, allow_nan=False))
def test_rot_z_is_the_yaw_rotation(yaw):
    ref = Rotation.from_euler("z", yaw).as_matrix()
    R = rot_z(yaw)
    assert R.shape == (3, 3) and np.abs(R - ref).max() < TOL
    assert np.abs(R @ np.array([1.0, 0.0, 0.0]) - [math.cos(yaw), math.sin(yaw), 0.0]).max() < TOL


def test_state_conversion_round_trips_through_the_helpers():
    """MuJoCo -> Pinocchio -> MuJoCo for talos with random base quaternions and velocities:
    the base linear velocity goes through the conjugate (R^T) and back (R)."""
    from mptc import robots
    from mptc.sim.mujoco_sim import MujocoSimulator

    sim = MujocoSimulator(robots.load("talos"))
    rng = np.random.default_rng(3)
    for _ in range(20):
        qpos = sim.model.qpos0.copy()
        qpos[3:7] = _unit(rng)
        qvel = rng.normal(size=sim.model.nv)
        q, v = mc.mj_to_pin_state(sim.imap, qpos, qvel)
        R = Rotation.from_quat(q[3:7]).as_matrix()
        assert np.abs(v[:3] - R.T @ qvel[:3]).max() < 1e-12
        back_pos, back_vel = mc.pin_to_mj_state(sim.imap, q, v, sim.model.qpos0)
        assert np.abs(back_pos - qpos).max() < 1e-12 and np.abs(back_vel - qvel).max() < 1e-12
        X, xdv = mc.velocity_transform(sim.imap, q, v)
        assert np.abs(X @ v - qvel).max() < 1e-12
        assert np.abs(xdv[:3] - R @ np.cross(v[3:6], v[:3])).max() < 1e-12
