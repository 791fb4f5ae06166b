"""Targets, CoM, DCM and contact forces drawn into a MuJoCo video frame.

:class:`Overlay` computes the markers of a tick from the run's state (:mod:`mptc.view.scene`)
and :func:`draw` adds them to MuJoCo's abstract scene (``mjv_initGeom`` / ``mjv_connector``
on ``scene.geoms[scene.ngeom]``) after ``Renderer.update_scene`` and before ``render``:

* each Cartesian task's target: a magenta sphere (position rows) and its axes as red, green,
  blue capsules (orientation rows);
* the CoM: a green sphere; its reference (contact runs): a pale green one;
* the DCM (floating base): an orange sphere;
* each contact's measured force: a red arrow from the contact frame's origin,
  ``FORCE_SCALE`` m per newton.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from mptc.tasks import CoMTask
from mptc.view.scene import FORCE_SCALE, LiveScene, cartesian_tasks, targets_at

if TYPE_CHECKING:
    from mptc.scenarios.spec import RunSpec

Colour = tuple[float, float, float, float]
RGBA: dict[str, Colour] = {
    "target": (0.9, 0.15, 0.8, 0.9),
    "com": (0.15, 0.85, 0.25, 1.0),
    "com_ref": (0.6, 0.95, 0.6, 0.7),
    "dcm": (1.0, 0.55, 0.1, 1.0),
    "force": (0.95, 0.2, 0.15, 1.0),
}
#: a target's x, y, z axes
AXES_RGBA: tuple[Colour, Colour, Colour] = (
    (0.9, 0.1, 0.1, 1.0),
    (0.1, 0.8, 0.1, 1.0),
    (0.1, 0.3, 0.95, 1.0),
)
AXIS_LENGTH = 0.12  # [m] of a target's drawn axes


@dataclass
class Marker:
    """A sphere (``to`` None, ``size`` its radius [m]) or a capsule/arrow from ``pos`` to
    ``to`` (``size`` its width [m]; ``arrow`` for an arrow head)."""

    pos: np.ndarray
    rgba: Colour
    size: float
    to: np.ndarray | None = None
    arrow: bool = False


class Overlay:
    """The markers of a run at a tick (:meth:`markers`)."""

    def __init__(self, built: RunSpec) -> None:
        from mptc.sim.base import ContactSimulator

        walk = getattr(built, "walk", None)
        self.scene = LiveScene(built.model, walk.plan.b if walk is not None else None)
        self.tasks = cartesian_tasks(built.stack)
        self.floating = built.model.floating_base
        sim = built.simulator
        self.sim = sim if isinstance(sim, ContactSimulator) else None
        self.contacts = [c.frame for c in getattr(built.controller, "contacts", [])]
        self.com_task = next(
            (e.task for e in built.stack.entries if isinstance(e.task, CoMTask)), None
        )

    def markers(self, t: float, q: np.ndarray, v: np.ndarray) -> list[Marker]:
        sc = self.scene
        sc.update(q, v)
        out: list[Marker] = []
        for tg in targets_at(self.tasks, t):
            if tg.has_position:
                out.append(Marker(tg.position, RGBA["target"], 0.03))
            if tg.has_orientation:
                for k in range(3):
                    end = tg.position + AXIS_LENGTH * tg.rotation[:, k]
                    out.append(Marker(tg.position, AXES_RGBA[k], 0.006, end))
        out.append(Marker(sc.com, RGBA["com"], 0.035))
        if self.com_task is not None:
            out.append(Marker(np.asarray(self.com_task.reference(t)[0]), RGBA["com_ref"], 0.025))
        if self.floating:
            out.append(Marker(sc.dcm, RGBA["dcm"], 0.03))
        if self.sim is not None and self.contacts:
            for frame, w in self.sim.contact_wrenches(self.contacts).items():
                f = np.asarray(w[:3], dtype=float)
                if float(f @ f) > 1.0:  # > 1 N: a foot in the air shows no arrow
                    p = sc.placement(frame).translation.copy()
                    out.append(Marker(p, RGBA["force"], 0.015, p + FORCE_SCALE * f, arrow=True))
        return out


def draw(scene: Any, markers: list[Marker]) -> int:
    """Add ``markers`` to MuJoCo's ``MjvScene`` (as many as it has room for); returns how
    many were added."""
    import mujoco

    eye = np.eye(3).ravel()
    added = 0
    for m in markers:
        if scene.ngeom >= scene.maxgeom:
            break
        g = scene.geoms[scene.ngeom]
        rgba = np.asarray(m.rgba, dtype=np.float32)
        pos = np.asarray(m.pos, dtype=float)
        if m.to is None:
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.full(3, m.size), pos, eye, rgba)
        else:
            kind = mujoco.mjtGeom.mjGEOM_ARROW if m.arrow else mujoco.mjtGeom.mjGEOM_CAPSULE
            mujoco.mjv_initGeom(g, kind, np.zeros(3), np.zeros(3), eye, rgba)
            mujoco.mjv_connector(g, kind, m.size, pos, np.asarray(m.to, dtype=float))
        scene.ngeom += 1
        added += 1
    return added


__all__ = ["Marker", "Overlay", "draw", "RGBA"]
