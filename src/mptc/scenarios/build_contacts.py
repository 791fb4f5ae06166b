"""Section ``contacts``: the contacts of the QP (sole surfaces or points); on a walk, the
contacts on the soles follow the walk's activation schedule.

A contact sits at ``frame`` * ``offset``. With an ``offset`` the contact point is a new
operational frame of the Pinocchio model (:func:`add_contact_frames`, named after the
contact), added before any other section is built: tasks, events and the simulator's
collision geometry can name it like any frame, and its Jacobian is Pinocchio's own.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from mptc.contacts import Contact, PointContact, SurfaceContact
from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key
from mptc.walking.walk import Walk


def contact_frame(spec: S.ContactSpec) -> str:
    """The frame a contact acts at: its ``frame``, or with an ``offset`` the frame added for
    it (its ``name``, default ``<frame>_contact``)."""
    if spec.offset is None:
        return spec.frame
    return spec.name or f"{spec.frame}_contact"


def offset_placement(offset: S.Placement) -> pin.SE3:
    """The SE3 of an ``offset`` key: R = rpyToMatrix(rpy), translation xyz [m]."""
    return pin.SE3(pin.rpy.rpyToMatrix(np.asarray(offset.rpy, float)), np.asarray(offset.xyz))


def add_contact_frames(specs: list[S.ContactSpec], model: RobotModel, file: str) -> None:
    """Add the frame of every contact with an ``offset`` to ``model`` (frame * offset); an
    unknown frame is a ScenarioError at ``contacts[i].frame`` listing the valid frames, a new
    name that is already a frame one at ``contacts[i].name``."""
    for i, c in enumerate(specs):
        with at_key(file, f"contacts[{i}].frame"):
            model.frame_id(c.frame)
        if c.offset is None:
            continue
        name = contact_frame(c)
        if name in model.frame_names:
            raise ScenarioError(
                f"the contact's frame {name!r} (the frame added at frame * offset) is already "
                "a frame of the robot: give the contact another 'name'",
                file,
                f"contacts[{i}].name",
            )
        with at_key(file, f"contacts[{i}].offset"):
            model.add_frame(name, c.frame, offset_placement(c.offset))


def contacts_from(specs: list[S.ContactSpec], model: RobotModel, file: str) -> list[Contact]:
    """Contact objects of the QP from their specs (typed errors name the contact key);
    :func:`add_contact_frames` must have added the frames of contacts with an offset. A
    point contact's force is in world axes (z: the floor's normal)."""
    out: list[Contact] = []
    for i, c in enumerate(specs):
        key = f"contacts[{i}]"
        frame = contact_frame(c)
        with at_key(file, f"{key}.frame"):
            model.frame_id(frame)
        with at_key(file, key):
            if c.type == "surface":
                length, width = c.sole()
                out.append(
                    SurfaceContact(model, frame, length, width, c.mu, c.f_min, c.f_max, c.name)
                )
            else:
                out.append(
                    PointContact(
                        model,
                        frame,
                        c.mu,
                        c.f_min,
                        c.f_max,
                        c.name,
                        world_axes=True,
                        radius=c.radius or 0.0,
                    )
                )
    return out


def lowest_contact_height(specs: list[S.ContactSpec], model: RobotModel, q: np.ndarray) -> float:
    """The height [m] of the lowest contact at configuration ``q``: a sole's plane (its frame
    origin), a point less its ``radius`` (a ball foot's bottom)."""
    heights = []
    for c in specs:
        pl = model.placement_at(model.frame_id(contact_frame(c)), q)
        heights.append(float(pl.translation[2]) - (c.radius or 0.0))
    return min(heights)


def build_contacts(
    specs: list[S.ContactSpec], model: RobotModel, walk: Walk | None, file: str
) -> list[Contact]:
    """The contacts of key ``contacts``; with a ``walk``, each contact on a sole frame of the
    walk follows that foot's activation s(t) (:meth:`Walk.contact_activation`, ramps of
    ``walking.contact_ramp`` [s]); other contacts keep their ramps."""
    contacts = contacts_from(specs, model, file)
    if walk is not None and any(c.frame in walk.frames.values() for c in contacts):
        with at_key(file, "walking.contact_ramp"):
            schedules = walk.contact_activation()
        for c in contacts:
            if c.frame in schedules:
                c.follow(schedules[c.frame])
    return contacts
