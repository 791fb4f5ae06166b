"""Plant errors a simulator adds to the controller's model: per-joint values (torque offsets,
friction) by joint name, and per-link mass / centre-of-mass / inertia errors, applied to the
plant's own model only (a ``pin.Model`` copy, or the ``mjModel`` body arrays).

A link error changes the link's *own* inertia (the URDF ``<inertial>`` of that link), in the
link's frame: mass m -> mass_scale m, CoM c -> c + com_offset [m], rotational inertia about the
CoM I_c -> inertia_scale I_c. Pinocchio merges links welded to a joint's body into one inertia
(the merged links' own inertias are kept on their fixed-joint frames), MuJoCo keeps them as
bodies; :func:`link_inertia` recovers the link's own part so that both plants change equally.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError, UnknownFrameError, UnknownJointError
from mptc.model import RobotModel


@dataclass(frozen=True)
class LinkError:
    """Error of one link's own inertia: ``mass_scale`` (> 0), ``com_offset`` [m] (xyz, link
    frame), ``inertia_scale`` (> 0, of the rotational inertia about the CoM)."""

    mass_scale: float = 1.0
    com_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_scale: float = 1.0

    @property
    def is_zero(self) -> bool:
        return self.mass_scale == 1.0 and self.inertia_scale == 1.0 and not any(self.com_offset)


@dataclass(frozen=True)
class PlantErrors:
    """What a simulator adds to its plant beyond the global scales and frictions.

    ``torque_delay`` [s], ``actuator_bandwidth`` [Hz] or None (:mod:`mptc.sim.actuators`);
    ``torque_offset`` [Nm], ``viscous_friction`` [Nms/rad], ``coulomb_friction`` [Nm]: n_act
    vectors (``robot.joint_names`` order) or None; ``links``: link name -> :class:`LinkError`.
    """

    torque_delay: float = 0.0
    actuator_bandwidth: float | None = None
    torque_offset: np.ndarray | None = None
    viscous_friction: np.ndarray | None = None
    coulomb_friction: np.ndarray | None = None
    links: Mapping[str, LinkError] = field(default_factory=dict)


def joint_vector(
    values: float | Mapping[str, float], joint_names: Sequence[str], what: str
) -> np.ndarray:
    """An n_act vector from a scalar (every joint) or a {joint name or glob pattern: value}
    dict (0 for the joints not named; an exact name beats a pattern, a later pattern an
    earlier one). Raises UnknownJointError (listing the valid names) for a key that matches
    no actuated joint; ``what`` names the quantity in that message."""
    if not isinstance(values, Mapping):
        return np.full(len(joint_names), float(values))
    index = {n: i for i, n in enumerate(joint_names)}
    out = np.zeros(len(joint_names))
    exact = [(k, x) for k, x in values.items() if k in index]
    for key, x in values.items():
        if key in index:
            continue
        hits = fnmatch.filter(joint_names, key)
        if not hits:
            raise UnknownJointError(key, joint_names)
        out[[index[n] for n in hits]] = float(x)
    for key, x in exact:
        out[index[key]] = float(x)
    return out


def _dyn(Y: pin.Inertia) -> np.ndarray:
    return np.asarray(Y.toDynamicParameters(), float)


def link_inertia(model: pin.Model, link: str) -> tuple[int, pin.SE3, pin.Inertia]:
    """(parent joint id, placement of the link frame in that joint's frame, the link's own
    inertia in the link frame). Raises UnknownFrameError (listing the links) for an unknown
    name and ConfigurationError for a link welded to the world (no effect on the dynamics)."""
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    if link not in links:
        raise UnknownFrameError(link, links, what="link")
    frame = model.frames[model.getFrameId(link, pin.FrameType.BODY)]
    j = frame.parentJoint
    if j == 0:
        raise ConfigurationError(
            f"link {link!r} is welded to the world: its inertia does not act on the dynamics; "
            "give a link that moves"
        )
    parent = model.frames[frame.parentFrame]
    if parent.type == pin.FrameType.FIXED_JOINT and parent.parentJoint == j:
        own_in_joint = parent.placement.act(parent.inertia)  # a link merged into joint j
    else:  # the joint's own child link: joint inertia minus the merged links
        p = _dyn(model.inertias[j])
        for f in model.frames:
            if f.type == pin.FrameType.FIXED_JOINT and f.parentJoint == j:
                p = p - _dyn(f.placement.act(f.inertia))
        own_in_joint = pin.Inertia.FromDynamicParameters(p)
    return j, frame.placement, frame.placement.actInv(own_in_joint)


def changed_inertia(Y: pin.Inertia, err: LinkError) -> pin.Inertia:
    """The inertia of :class:`LinkError` ``err`` applied to ``Y`` (in the same frame)."""
    return pin.Inertia(
        Y.mass * err.mass_scale,
        Y.lever + np.asarray(err.com_offset, float),
        Y.inertia * err.inertia_scale,
    )


def with_link_errors(robot: RobotModel, links: Mapping[str, LinkError]) -> RobotModel:
    """A copy of ``robot`` whose links have the errors ``links`` (the original is untouched)."""
    out = robot.copy()
    model = out.model
    for name, err in links.items():
        j, X, own = link_inertia(model, name)
        delta = _dyn(X.act(changed_inertia(own, err))) - _dyn(X.act(own))
        model.inertias[j] = pin.Inertia.FromDynamicParameters(_dyn(model.inertias[j]) + delta)
    return out


def apply_link_errors_mj(m, links: Mapping[str, LinkError], names: Sequence[str]) -> None:
    """Apply ``links`` to MuJoCo model ``m`` in place: body_mass, body_ipos (the offset in the
    body frame, which is the link frame) and body_inertia of the body named like the link.
    Raises UnknownFrameError listing the bodies (``names``) for an unknown one."""
    import mujoco

    for name, err in links.items():
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise UnknownFrameError(name, names, what="link")
        m.body_mass[b] *= err.mass_scale
        m.body_ipos[b] += np.asarray(err.com_offset, float)
        m.body_inertia[b] *= err.inertia_scale


__all__ = [
    "LinkError",
    "PlantErrors",
    "joint_vector",
    "link_inertia",
    "changed_inertia",
    "with_link_errors",
    "apply_link_errors_mj",
]
