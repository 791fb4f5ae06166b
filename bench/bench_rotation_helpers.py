"""The libraries' rotation helpers against the hand-written ones they replaced, in ONE process.

mptc.sim.mujoco_convert converts the MuJoCo state to Pinocchio's every tick (free-flyer
base: a quaternion conjugate, two rotations, a cross product) and mptc.walking builds yaw
rotations for every footstep reference. The hand-written versions (kept here only as the
baseline: numpy expressions of the textbook formulas) and the library calls now in the
package (``mujoco.mju_negQuat`` + ``mju_normalize4``, ``mju_cross``, ``pin.Quaternion
.toRotationMatrix``, ``pin.rpy.rpyToMatrix``) are timed alternately call by call on the same
random inputs, after checking that they agree (to 1e-12), then the per-tick conversions of
talos (``mj_to_pin_state``, ``mj_to_pin_acceleration``, ``velocity_transform``) with the old
and the new helpers swapped in (the old acceleration conversion wrote its cross product
inline; here the old ``cross3`` stands for it). Prints medians [us] and the ratio new/old.

Measured on this 2-core machine (N=20000 x 3 rounds): quaternion -> matrix 2.87 -> 1.90 us
(0.66), cross product 1.45 -> 1.19 (0.82), unit conjugate 0.76 -> 1.07 (1.41: two MuJoCo
calls, kept: the library call), yaw rotation 1.11 -> 0.42 (0.37); talos's per-tick state,
acceleration and velocity-transform conversions 21.1 -> 20.2 us (0.95).

    python bench/bench_rotation_helpers.py            # N=20000 calls x 3 rounds
    python bench/bench_rotation_helpers.py --n 50000 --rounds 5
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable

import numpy as np
from _timing import calibration_ms

from mptc.sim import mujoco_convert as mc
from mptc.walking import footsteps


# ---------------------------------------------------------------- the hand-written baseline
def old_quat_xyzw_to_matrix(x: float, y: float, z: float, w: float) -> np.ndarray:
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz, wx, wy, wz = x * y, x * z, y * z, w * x, w * y, w * z
    return np.array(
        [
            [1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)],
            [2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)],
            [2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)],
        ]
    )


def old_cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def old_conj_unit(quat_wxyz: np.ndarray) -> np.ndarray:
    w, x, y, z = quat_wxyz.tolist()
    s = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
    return np.array((w * s, -x * s, -y * s, -z * s))


def old_rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


OLD = {"quat_xyzw_to_matrix": old_quat_xyzw_to_matrix, "cross3": old_cross3}
OLD["_conj_unit"] = old_conj_unit
NEW = {k: getattr(mc, k) for k in OLD}


def _alternate(old: Callable[[int], object], new: Callable[[int], object], n: int, rounds: int):
    """Median [us] of old and new, called alternately on input i = 0 .. n-1, per round."""
    med_old, med_new = [], []
    for _ in range(rounds):
        to, tn = np.empty(n), np.empty(n)
        for i in range(n):
            t0 = time.perf_counter()
            old(i)
            t1 = time.perf_counter()
            new(i)
            t2 = time.perf_counter()
            to[i], tn[i] = t1 - t0, t2 - t1
        med_old.append(1e6 * float(np.median(to)))
        med_new.append(1e6 * float(np.median(tn)))
    return float(np.median(med_old)), float(np.median(med_new))


def _swap(helpers: dict) -> None:
    for k, f in helpers.items():
        setattr(mc, k, f)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    n = args.n
    quats = rng.normal(size=(n, 4))
    quats /= np.linalg.norm(quats, axis=1, keepdims=True)
    vecs = rng.normal(size=(n, 2, 3))
    yaws = rng.uniform(-math.pi, math.pi, n)
    for i in range(200):  # the same results first
        q, (a, b), y = quats[i], vecs[i], float(yaws[i])
        assert np.abs(old_quat_xyzw_to_matrix(*q) - mc.quat_xyzw_to_matrix(*q)).max() < 1e-12
        assert np.abs(old_cross3(a, b) - mc.cross3(a, b)).max() < 1e-12
        assert np.abs(old_conj_unit(q) - mc._conj_unit(q)).max() < 1e-12
        assert np.abs(old_rot_z(y) - footsteps.rot_z(y)).max() < 1e-12
    print(f"calibration loop: {calibration_ms():.1f} ms; N={n} x {args.rounds} rounds")
    rows = [
        (
            "quaternion -> matrix",
            lambda i: old_quat_xyzw_to_matrix(*quats[i]),
            lambda i: mc.quat_xyzw_to_matrix(*quats[i]),
        ),
        (
            "cross product",
            lambda i: old_cross3(vecs[i, 0], vecs[i, 1]),
            lambda i: mc.cross3(vecs[i, 0], vecs[i, 1]),
        ),
        (
            "unit conjugate",
            lambda i: old_conj_unit(quats[i]),
            lambda i: mc._conj_unit(quats[i]),
        ),
        ("yaw rotation", lambda i: old_rot_z(yaws[i]), lambda i: footsteps.rot_z(yaws[i])),
    ]
    from mptc import robots
    from mptc.sim.mujoco_sim import MujocoSimulator

    robot = robots.load("talos")
    sim = MujocoSimulator(robot)
    imap = sim.imap
    nq, nv = sim.model.nq, sim.model.nv
    qpos = np.tile(sim.model.qpos0, (n, 1))
    qpos[:, 3:7] = quats
    qvel, qacc = rng.normal(size=(n, nv)), rng.normal(size=(n, nv))
    pin_q = [mc.mj_to_pin_state(imap, qpos[i], qvel[i])[0] for i in range(min(n, 2000))]
    assert nq == qpos.shape[1]

    def per_tick(helpers: dict, i: int) -> None:
        _swap(helpers)
        q, v = mc.mj_to_pin_state(imap, qpos[i], qvel[i])
        mc.mj_to_pin_acceleration(imap, qpos[i], qvel[i], qacc[i])
        mc.velocity_transform(imap, pin_q[i % len(pin_q)], v)

    rows.append(
        (
            "talos state+acc+X per tick",
            lambda i: per_tick(OLD, i),
            lambda i: per_tick(NEW, i),
        )
    )
    print(f"{'what':30s} {'old [us]':>10s} {'new [us]':>10s} {'new/old':>8s}")
    for name, old, new in rows:
        mo, mn = _alternate(old, new, n, args.rounds)
        print(f"{name:30s} {mo:10.2f} {mn:10.2f} {mn / mo:8.3f}")
    _swap(NEW)


if __name__ == "__main__":
    main()
