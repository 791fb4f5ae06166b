"""Starter scenario files written by ``mptc new NAME --robot R``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mptc.errors import ModelError, ScenarioError
from mptc.model import RobotModel
from mptc.starter_design import StarterDesign, design_starter

if TYPE_CHECKING:
    from mptc.starter_floating import FloatingDesign

_FIXED = """# {name}: a starter scenario for {robot} (written by `mptc new`). Edit and run with
#   mptc check {name}.yaml     (validate without running; warns about unstable gains)
#   mptc run {name}.yaml       (simulate; writes metrics.json, log.npz and plots)
# Every key is described in docs/scenarios.md. Units: rad, m, s, N, Nm.
# The gains fit this robot: damping_ratio 1 (critically damped with the task inertia at the
# initial state), stiffness such that each task's fastest mode uses {fmin:g} to {fraction:g} of
# the {integrator} stability limit at dt = {dt:g} s ({note}).
name: {name}
description: >
  {robot}: a Cartesian position task on {frame} and a posture task, MPTC laws, PWOW weighting.
robot: {robot}
duration: 3.0                 # [s]
weighting: pwow               # pwow (eq. 41) | identity | acceleration
initial_state:
  q: reference                # the robot's reference posture{offset_comment}{offset}
simulator:
  type: pinocchio             # forward dynamics of eq. (3)
  dt: {dt:g}                   # [s]
  integrator: {integrator}             # controller evaluated at every stage
tasks:
  - name: tip
    type: cartesian
    frame: {frame}
    axes: {axes}           # any of x, y, z, rx, ry, rz
    K: {K_tip:.4g}                    # stiffness [N/m]
    damping_ratio: 1.0        # D from K and the task inertia (or give D [Ns/m])
    weight: 1.0               # psi_k
    # move {goal_cm:.3g} cm along {axis0} in 1 s (minimum jerk), starting from where the frame is
    position: {{type: min_jerk, start: initial, goal: {goal}, goal_is_offset: true,
               t_start: 0.5, duration: 1.0}}
  - name: posture
    type: joint
    joints: all
    K: {K_posture:.4g}                     # [Nm/rad]
    damping_ratio: 1.0        # (or give D [Nms/rad])
    weight: 0.01              # small: where it conflicts with the tip, the tip wins
    reference: {{type: constant, value: initial}}   # hold the initial posture
events: []
"""

_FLOATING = """# {name}: a starter scenario for the floating-base robot {label} (written by `mptc new`).
#   mptc check {name}.yaml     (validate without running; warns about unstable gains)
#   mptc run {name}.yaml       (simulate 5 s in MuJoCo; writes metrics.json, log.npz, plots)
# Every key is described in docs/scenarios.md. Units: rad, m, s, N, Nm.
{posture_comment}
{feet_comment}
# Gains: damping_ratio 1 everywhere (D from K and the task inertia at the initial state);
# the stiffness in proportion to the robot's mass ({mass:.3g} kg){gain_note}.
name: {name}
description: >
  {label} standing in MuJoCo: CoM, base orientation, posture and {n_feet} feet in one QP.
robot: {robot}
duration: 5.0                 # [s]
weighting: pwow
initial_state:
  q: reference{offset}
  on_ground: true             # the base moved down so that the lowest contact touches z = 0
simulator: {{type: mujoco, dt: 0.001}}
solver: {{type: qp, backend: daqp, torque_limits: {torque_limits}, joint_limits: true}}{torque_note}
contacts:
{contacts}
tasks:
  - {{name: com, type: com, K: {K_com:.4g}, damping_ratio: 1.0, weight: 10.0,
     reference: {{type: constant, value: initial}}}}
  - {{name: base, type: cartesian, frame: {base}, axes: [rx, ry, rz], K: {K_base:.4g}, damping_ratio: 1.0,
     weight: 1.0, orientation: {{rpy: initial}}}}
  - {{name: posture, type: joint, joints: all, K: {K_posture:.4g}, damping_ratio: 1.0, weight: 0.1,
     reference: {{type: constant, value: initial}}}}
{feet}
"""

#: stiffness per kg of robot: CoM [N/m/kg], base orientation [Nm/rad/kg] (~ Talos's, g1-stand's)
K_COM_PER_KG = 30.0
K_BASE_PER_KG = 3.0
#: posture stiffness [Nm/rad]
K_POSTURE_FLOATING = 10.0
#: foot task stiffness: position [N/m], orientation [Nm/rad]
K_FOOT = (1000.0, 100.0)


def starter_scenario(name: str, robot_name: str, robot: RobotModel) -> str:
    """The text of a commented starter scenario for ``robot`` (:func:`fixed_base_starter` for
    a fixed base, :func:`floating_base_starter` for a floating one)."""
    if not robot.floating_base:
        return fixed_base_starter(name, robot_name, robot)
    return floating_base_starter(name, robot_name, robot)


def _vec(x: object) -> str:
    return "[" + ", ".join(f"{float(v):.4g}" for v in np.asarray(x, float)) + "]"


def _robot_key(robot_name: str, robot: RobotModel, d: FloatingDesign) -> str:
    """The ``robot`` key: a built-in's name, else the file (under example-robot-data as
    ``example-robot-data/<path>``) with a floating base, the SRDF posture or MJCF keyframe,
    and ``repair_inertias: true`` when MuJoCo would refuse the file's inertias."""
    from mptc import robots

    if robot_name in robots.names():
        return robot_name

    def where(p: Path) -> str:
        p = p.resolve()
        root = robots.robots_dir().resolve()
        return f"{robots.ERD_PREFIX}{p.relative_to(root)}" if p.is_relative_to(root) else str(p)

    out = f"\n  file: {where(Path(robot_name))}\n  base: floating"
    if d.srdf is not None and d.reference is not None:
        out += f"\n  srdf: {where(d.srdf)}\n  reference: {d.reference}"
    elif d.reference is not None:  # an MJCF keyframe
        out += f"\n  reference: {d.reference}"
    if robot.locked_joints:
        out += (
            "\n  # these joints move no mass (their links have no <inertial>): held at the"
            "\n  # reference posture in the controller's model and the plant"
            f"\n  lock_joints: [{', '.join(robot.locked_joints)}]"
        )
    if d.repair_inertias:
        out += (
            "\n  # MuJoCo refuses some link inertias of this file (a negative principal moment or"
            "\n  # one above the sum of the two others): mptc raises the smaller moments just"
            "\n  # enough, the same for the controller's model and the plant (docs/scenarios.md)"
            "\n  repair_inertias: true"
        )
    return out


def _contact_lines(robot: RobotModel, feet: list) -> tuple[list[str], list[str]]:
    """(contact entries, contact frame names) of the feet."""
    lines, frames = [], []
    for f in feet:
        moved = np.abs(f.xyz).max() > 1e-6 or np.abs(f.rpy).max() > 1e-6
        if moved:
            stem = f"{f.frame}_{'sole' if f.kind == 'surface' else 'point'}"
            cname = stem if not robot.model.existFrame(stem) else f"{stem}_contact"
            head = f"name: {cname}, frame: {f.frame}, offset: {{xyz: {_vec(f.xyz)}"
            head += f", rpy: {_vec(f.rpy)}}}" if np.abs(f.rpy).max() > 1e-6 else "}"
        else:
            cname, head = f.frame, f"frame: {f.frame}"
        if f.kind == "surface":
            hl, box = f.half_lengths, f.box
            body = f"type: surface, half_lengths: {_vec(hl)}, box: {{size: {_vec(box)}}}, f_min: 5"
        else:
            body = "type: point" + (f", radius: {f.radius:.4g}" if f.radius else "") + ", f_min: 2"
        lines.append(f"  - {{{head},\n     {body}, mu: 0.7}}")
        frames.append(cname)
    return lines, frames


def _comment(text: str, width: int = 92) -> str:
    """``text`` as YAML comment lines of at most ``width`` characters."""
    import textwrap

    return "\n".join("# " + line for line in textwrap.wrap(text, width - 2))


def geometry_note(feet: list) -> str:
    """Which geometry of the file the feet were found from, and why (the starter's comment):
    "its collision geometry", or per foot where the feet differ."""
    from mptc.starter_floating import GEOMETRY_SOURCES

    sources = {f.source for f in feet}
    if len(sources) == 1:
        return GEOMETRY_SOURCES[sources.pop()]
    return "; ".join(f"{f.frame}: {GEOMETRY_SOURCES[f.source]}" for f in feet)


def floating_base_starter(name: str, robot_name: str, robot: RobotModel) -> str:
    """A standing starter for a floating-base robot: the posture and feet of
    :func:`mptc.starter_floating.design_floating`, contacts on the feet (surfaces for soles,
    points for ball or point feet), CoM, base orientation, posture and foot tasks, gains
    with ``damping_ratio`` 1 and stiffnesses from the robot's mass, lowered (halved) while
    `mptc check` warns about a task."""
    import pinocchio as pin

    from mptc import robots
    from mptc.starter_floating import design_floating

    d = design_floating(robot, builtin=robot_name in robots.names())
    mass = float(pin.computeTotalMass(robot.model))
    K = {"com": K_COM_PER_KG * mass, "base": K_BASE_PER_KG * mass, "posture": K_POSTURE_FLOATING}
    contacts, frames = _contact_lines(robot, d.feet)
    feet = []
    for f, frame in zip(d.feet, frames, strict=True):
        six = f.kind == "surface"
        axes = "" if six else " axes: [x, y, z],"
        kk = [K_FOOT[0]] * 3 + ([K_FOOT[1]] * 3 if six else [])
        feet.append(
            f"  - {{name: {frame}, type: cartesian, frame: {frame},{axes} K: {_vec(kk)},\n"
            f"     damping_ratio: 1.0, weight: 100.0, position: {{type: constant, value: initial}}"
            + (", orientation: {rpy: initial}}" if six else "}")
        )
    effort = np.asarray(robot.effort_limit, float)
    limited = bool(effort.size) and bool(np.all(np.isfinite(effort) & (effort > 0)))
    offsets = {j: x for j, x in d.q_offset.items() if abs(x) > 1e-6}
    offset = ""
    if d.base_rpy is not None:
        offset = (
            "\n  # the file is drawn with another axis than z up: the base turned upright"
            f"\n  base_rpy: [{', '.join(f'{x:.7g}' for x in d.base_rpy)}]"
        )
    if offsets:
        body = ",\n    ".join(f"{j}: {x:.4f}" for j, x in offsets.items())
        offset += f"\n  q_offset: {{\n    {body}}}"
    kinds = sorted({f.kind for f in d.feet})
    fields = dict(
        name=name,
        label=Path(robot_name).name,
        posture_comment=_comment(f"Posture: {d.note}."),
        feet_comment=_comment(
            f"Feet: the lowest link of each leg, found from {geometry_note(d.feet)}: "
            f"{len(d.feet)} {' and '.join(kinds)} contact(s) on "
            + ", ".join(f.frame for f in d.feet)
            + "."
        ),
        mass=mass,
        n_feet=len(d.feet),
        robot=_robot_key(robot_name, robot, d),
        offset=offset,
        torque_limits="true" if limited else "false",
        torque_note=""
        if limited
        else "\n# torque_limits off: the file gives no effort limit (> 0) for every joint",
        contacts="\n".join(contacts),
        base=d.base_frame,
        feet="\n".join(feet),
    )
    lowered: list[str] = []
    for _ in range(12):  # halve the stiffness of every task `mptc check` warns about
        text = _FLOATING.format(
            **fields,
            K_com=K["com"],
            K_base=K["base"],
            K_posture=K["posture"],
            gain_note="; lowered for `mptc check`: " + ", ".join(lowered) if lowered else "",
        )
        warned = _check_warnings(text)
        if not warned:
            return text
        for task in warned:
            if task in K:
                K[task] *= 0.5
                if task not in lowered:
                    lowered.append(task)
    return text


def _check_warnings(text: str) -> list[str]:
    """The tasks `mptc check` warns about for the scenario ``text``."""
    import yaml

    from mptc.gains import scenario_stability
    from mptc.scenarios import loader

    try:
        sc, file = loader.load(yaml.safe_load(text))
        return [r.task for r in scenario_stability(loader.build(sc, file)) if r.warning]
    except ScenarioError as exc:  # the robot file itself: say so, not "<dict>: at ..."
        why = str(exc).removeprefix(f"{loader.DICT_SOURCE}: ")
        raise ModelError(
            f"mptc new: the standing scenario for this robot cannot be built ({why}); "
            "the robot file needs fixing first (e.g. link inertias MuJoCo accepts)"
        ) from None


def fixed_base_starter(
    name: str, robot_name: str, robot: RobotModel, dt: float = 1e-3, integrator: str = "rk4"
) -> str:
    """A starter for a fixed-base robot: a Cartesian position task on the deepest frame and a
    posture task, from :func:`mptc.starter_design.design_starter` (posture, axes, gains)."""
    d: StarterDesign = design_starter(robot, dt, integrator)
    offsets = {j: float(x) for j, x in d.q_offset.items() if abs(x) > 1e-9}
    if offsets:
        body = ", ".join(f"{j}: {x:.4f}" for j, x in offsets.items())
        offset = f"\n  q_offset: {{{body}}}"
        comment = f"\n  # {d.posture_note}"
    else:
        offset, comment = "", ""
    goal = np.zeros(3)  # a position reference is 3-D (world), whatever the task's axes
    goal["xyz".index(d.axes[0])] = d.goal_m
    return _FIXED.format(
        name=name,
        robot=robot_name,
        frame=d.frame,
        axes="[" + ", ".join(d.axes) + "]",
        K_tip=d.K_tip,
        K_posture=d.K_posture,
        goal="[" + ", ".join(f"{g:.4g}" for g in goal) + "]",
        goal_cm=100 * d.goal_m,
        axis0=d.axes[0],
        offset=offset,
        offset_comment=comment,
        dt=dt,
        integrator=integrator,
        fraction=d.target_fraction,
        fmin=d.min_fraction,
        note=d.gain_note,
    )
