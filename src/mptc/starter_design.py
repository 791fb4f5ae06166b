"""The choices behind a fixed-base ``mptc new`` starter: tip frame, posture, axes and gains.

* **frame** -- the deepest frame of the kinematic tree (most joints between it and the
  root; the last one in model order among equals).
* **posture** -- the preferred posture (the SRDF's reference postures next to a user URDF,
  ``<dir>/../srdf/<stem>.srdf`` or ``<dir>/<stem>.srdf``, else the robot's reference posture)
  moved inside the joint limits by :data:`LIMIT_MARGIN` of each range; when the tip's
  position Jacobian is near singular there (smallest singular value below
  :data:`MIN_SIGMA_PER_REACH` times the reach), the best of :data:`N_CANDIDATES` seeded
  postures around it instead.
* **axes** -- x, y, z when the robot can move the tip along all three there, else the
  largest subset it can (a planar arm gets the two axes of its plane).
* **gains** -- damping ratio 1 for both tasks (:func:`mptc.gains.damping_from_ratio`);
  each stiffness the default (:data:`K_TIP`, :data:`K_POSTURE`) raised or lowered so that
  the task's fastest mode at the initial state has dt between :data:`MIN_FRACTION` and
  :data:`TARGET_FRACTION` of the integrator's stability limit
  (:func:`mptc.gains.sampled_stability`): gains in proportion to the robot's inertia and
  the loop's rate. With K = k I and
  zeta = 1 the modes are -omega_i (twice), omega_i^2 = k mu_i for the eigenvalues mu_i of
  Li = J M^-1 J^T, so k = (omega_max)^2 / mu_max.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from mptc.gains import damping_from_ratio, error_dynamics, sampled_stability, stability_limit
from mptc.model import LWA, RobotModel

#: default stiffnesses [N/m], [Nm/rad] (lowered to fit the robot, see module docstring)
K_TIP = 500.0
K_POSTURE = 20.0
#: the starter's fastest mode uses between MIN_FRACTION and TARGET_FRACTION of the
#: integrator's stability limit: well inside it, and stiff enough that a damping raised
#: tenfold (fastest mode ~20 times faster) crosses mptc.gains.WARN_STEP_FRACTION
TARGET_FRACTION = 0.25
MIN_FRACTION = 0.06
#: joints start this fraction of their range away from each limit
LIMIT_MARGIN = 0.1
#: a posture is near singular when sigma_min(J_pos) < this times the reach [m/rad per m]
MIN_SIGMA_PER_REACH = 0.1
N_CANDIDATES = 64
#: the tip moves by min(GOAL_M, GOAL_PER_REACH * reach)
GOAL_M = 0.05
GOAL_PER_REACH = 0.1
AXES = ("x", "y", "z")


@dataclass
class StarterDesign:
    """What :func:`design_starter` chose (see the module docstring)."""

    frame: str
    axes: list[str]
    q0: np.ndarray
    #: joint name -> offset [rad or m] of q0 from the robot's reference posture
    q_offset: dict[str, float]
    K_tip: float
    K_posture: float
    goal_m: float
    target_fraction: float
    min_fraction: float
    posture_note: str
    gain_note: str


def deepest_frame(robot: RobotModel) -> str:
    """The frame with the most joints between it and the root (the last among equals)."""
    m = robot.model
    depth = [0] * m.njoints
    for j in range(1, m.njoints):
        depth[j] = depth[m.parents[j]] + 1
    best = max(range(len(m.frames)), key=lambda i: (depth[m.frames[i].parentJoint], i))
    return m.frames[best].name


def srdf_postures(robot: RobotModel) -> list[tuple[str, np.ndarray]]:
    """(name, q) of the reference postures of an SRDF found next to the robot's URDF file."""
    src = Path(robot.source) if robot.source else None
    if src is None or src.suffix.lower() != ".urdf":
        return []
    for srdf in (src.parent.parent / "srdf" / f"{src.stem}.srdf", src.with_suffix(".srdf")):
        if srdf.is_file():
            model = pin.Model(robot.model)
            try:
                pin.loadReferenceConfigurations(model, str(srdf), False)
            except Exception:  # an SRDF Pinocchio cannot read offers no posture
                return []
            return [
                (f"SRDF posture {e.key()!r}", np.array(e.data(), float))
                for e in model.referenceConfigurations
            ]
    return []


def _inside_limits(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """q with every limited joint moved LIMIT_MARGIN of its range inside its limits."""
    x = robot.joint_positions(q)
    lo, hi = robot.position_lower, robot.position_upper
    ok = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    m = LIMIT_MARGIN * (hi - lo)
    target = x.copy()
    target[ok] = np.clip(x[ok], lo[ok] + m[ok], hi[ok] - m[ok])
    return robot.integrate_joints(q, target - x)


class _Tip:
    """The tip frame's position Jacobian and reach at a posture."""

    def __init__(self, robot: RobotModel, frame: str) -> None:
        self.model, self.data = robot.model, robot.model.createData()
        self.fid = robot.frame_id(frame)

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        return pin.computeFrameJacobian(self.model, self.data, q, self.fid, LWA)[:3]

    def reach(self, q: np.ndarray) -> float:
        pin.framesForwardKinematics(self.model, self.data, q)
        root = self.data.oMi[1].translation
        return float(np.linalg.norm(self.data.oMf[self.fid].translation - root))


def _sigma_min(J: np.ndarray, rows: tuple[int, ...]) -> float:
    return float(np.linalg.svd(J[list(rows)], compute_uv=False)[-1])


def _posture_and_axes(robot: RobotModel, tip: _Tip) -> tuple[np.ndarray, tuple[int, ...], str]:
    """(q0, axis rows, note): the first preferred posture inside the limits that is far from
    singular for the most axes, else the best seeded candidate around the first."""
    prefs = [(name, q) for name, q in srdf_postures(robot)]
    prefs.append(("the robot's reference posture", robot.q_reference))
    prefs = [(n, _inside_limits(robot, q)) for n, q in prefs]
    rng = np.random.default_rng(0)
    base = prefs[0][1]
    cands = [
        _inside_limits(robot, robot.integrate_joints(base, rng.uniform(-0.8, 0.8, robot.n_act)))
        for _ in range(N_CANDIDATES)
    ]
    for size in range(min(3, robot.n_act), 0, -1):
        subsets = list(itertools.combinations(range(3), size))
        for name, q in prefs:
            J, need = tip.jacobian(q), MIN_SIGMA_PER_REACH * tip.reach(q)
            rows = max(subsets, key=lambda r: _sigma_min(J, r))
            if _sigma_min(J, rows) >= need:
                return q, rows, f"posture: {name}, inside the joint limits"
        scored = [
            (_sigma_min(tip.jacobian(q), r), i, r) for i, q in enumerate(cands) for r in subsets
        ]
        s, i, rows = max(scored)
        if s >= MIN_SIGMA_PER_REACH * tip.reach(cands[i]):
            return cands[i], rows, f"posture moved off a singularity of {prefs[0][0]}"
    return base, (0,), f"posture: {prefs[0][0]} (no non-singular posture found)"


def _stiffness(
    default: float, Li: np.ndarray, dt: float, integrator: str, task: str
) -> tuple[float, str]:
    """(k, how): k I with damping ratio 1 puts Li's fastest mode between MIN_FRACTION and
    TARGET_FRACTION of the stability limit: the default, raised or lowered into that band."""
    unit = stability_limit(error_dynamics(np.eye(1), 2.0 * np.eye(1)), integrator, 1.0)
    mu = float(np.linalg.eigvalsh(Li)[-1])

    def k_at(fraction: float) -> float:
        return (fraction * unit / dt) ** 2 / mu

    k = float(np.clip(default, k_at(MIN_FRACTION), k_at(TARGET_FRACTION)))
    for _ in range(50):  # the analytic k is exact; guard against round-off at the band's top
        K = k * np.eye(Li.shape[0])
        D = damping_from_ratio(K, Li, 1.0, task)
        if sampled_stability(task, Li @ K, Li @ D, dt, integrator).step_fraction <= (
            TARGET_FRACTION * 1.001
        ):
            break
        k *= 0.9
    how = "lowered" if k < default else ("raised" if k > default else "default")
    return k, how


def design_starter(robot: RobotModel, dt: float = 1e-3, integrator: str = "rk4") -> StarterDesign:
    """The frame, posture, axes and gains of a fixed-base starter (module docstring)."""
    frame = deepest_frame(robot)
    tip = _Tip(robot, frame)
    q0, rows, note = _posture_and_axes(robot, tip)
    Minv = robot.update(q0, np.zeros(robot.nv)).Minv
    J = tip.jacobian(q0)[list(rows)]
    k_tip, how_tip = _stiffness(K_TIP, J @ Minv @ J.T, dt, integrator, "tip")
    k_post, how_post = _stiffness(K_POSTURE, Minv, dt, integrator, "posture")
    gain_note = f"tip stiffness: {how_tip}, posture stiffness: {how_post}"
    dq = pin.difference(robot.model, robot.q_reference, q0)[robot.n_base :]
    return StarterDesign(
        frame=frame,
        axes=[AXES[r] for r in rows],
        q0=q0,
        q_offset={j: float(x) for j, x in zip(robot.joint_names, dq, strict=True)},
        K_tip=k_tip,
        K_posture=k_post,
        goal_m=min(GOAL_M, GOAL_PER_REACH * tip.reach(q0)),
        target_fraction=TARGET_FRACTION,
        min_fraction=MIN_FRACTION,
        posture_note=note,
        gain_note=gain_note,
    )
