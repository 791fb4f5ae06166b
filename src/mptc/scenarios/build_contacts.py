"""Section ``contacts``: the contacts of the QP (sole surfaces or points); on a walk, the
contacts on the soles follow the walk's activation schedule."""

from __future__ import annotations

from mptc.contacts import Contact, PointContact, SurfaceContact
from mptc.errors import ScenarioError
from mptc.model import RobotModel
from mptc.scenarios import schema as S
from mptc.scenarios.common import at_key
from mptc.walking.walk import Walk


def contacts_from(specs: list[S.ContactSpec], model: RobotModel, file: str) -> list[Contact]:
    """Contact objects of the QP from their specs (typed errors name the contact key)."""
    out: list[Contact] = []
    for i, c in enumerate(specs):
        key = f"contacts[{i}]"
        with at_key(file, key):
            if c.type == "surface":
                if c.length is None or c.width is None:
                    raise ScenarioError(
                        "a surface contact needs 'length' and 'width' [m]", file, key
                    )
                out.append(
                    SurfaceContact(
                        model, c.frame, c.length, c.width, c.mu, c.f_min, c.f_max, c.name
                    )
                )
            else:
                out.append(PointContact(model, c.frame, c.mu, c.f_min, c.f_max, c.name))
    return out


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
