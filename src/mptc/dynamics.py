"""The optional compiled dynamics pass ``mptc._dynamics``: one C++ call per tick instead of
the Pinocchio Python calls of :meth:`mptc.model.RobotModel.update` and the queries after it.

``mptc._dynamics.Dynamics(serialized_model, frames_lwa, frames_local, centroidal,
joint_jacobians_pass=False)`` (built by ``pip install`` from ``src/mptc/_dynamics.cpp``
against the ``pin`` wheel's libpinocchio) holds a copy of the model and its ``pinocchio.Data``.
Its ``update(q, v)`` returns, in fresh numpy arrays (C order, float64) at every call::

    (Minv (nv, nv), tau_g (nv,), C (nv, nv),
     lwa:   tuple, per frames_lwa id:   (R (3, 3), p (3,), J (6, nv), Jdot (6, nv)),
     local: tuple, per frames_local id: J (6, nv),
     centroidal: (com (3,), Ag (6, nv), dAg (6, nv), mass: float) or None)

-- the same numbers, bit for bit, as ``RobotModel.update`` (computeMinverse,
computeGeneralizedGravity, computeCoriolisMatrix), ``RobotModel.frame`` (LOCAL_WORLD_ALIGNED
placement, J, Jdot), ``Contact.generator`` (the LOCAL frame Jacobian) and
``mptc.model.centroidal`` (computeCentroidalMapTimeVariation on a Data of its own).
``mass_matrix(q)`` is M (crba) on a third Data. Wrong sizes of q or v raise ValueError; an
unknown frame id raises ValueError when the object is made.

``set_rows(n, items)`` and ``update_rows(q, v, refs)`` add the stacked task rows (eq. 4, 7)
of the built-in task kinds to the same call (:class:`mptc.tasks.base.RowProgram`):
:meth:`DynamicsPass.update_with_rows` is the compiled backend's stage 1 for those tasks.

The model reaches C++ through Pinocchio's binary serialisation (:func:`serialize_model`), so
every double is the Python model's, whatever built it (URDF, MJCF, reduced, scaled, added
frames). :func:`for_robot` makes one for a :class:`~mptc.model.RobotModel`.

The module is refused (:func:`status` says why) when it is not built, was built from another
version of ``_dynamics.cpp``, or against another Pinocchio than the one imported (Model and
Data cross between this module and libpinocchio: their layouts must be the same).
"""

from __future__ import annotations

import hashlib
import importlib.util
from collections.abc import Sequence
from functools import partial
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from mptc.errors import TaskReferenceError
from mptc.model import (
    CentroidalTerms,
    DynamicsTerms,
    FrameTerms,
    centroidal_asked,
    set_centroidal,
)
from mptc.tasks.base import ROWS_FRAME, ROWS_JOINT, compiled_rows_of

if TYPE_CHECKING:
    from mptc.layout import StackLayout
    from mptc.model import RobotModel

_SOURCE = Path(__file__).with_name("_dynamics.cpp")

#: why the compiled dynamics pass could not be loaded ("" when it was)
_not_loaded = ""


def _load() -> ModuleType | None:
    global _not_loaded
    if importlib.util.find_spec("mptc._dynamics") is None:
        _not_loaded = (
            "not built: mptc was installed without mptc._dynamics (no C++17 compiler, no "
            "Pinocchio headers, or the compile failed: `pip install -v .` shows why)"
        )
        return None
    try:
        from mptc import _dynamics
    except ImportError as exc:
        _not_loaded = f"built but cannot be loaded: {exc}"
        return None
    if _SOURCE.is_file():
        sha = hashlib.sha256(_SOURCE.read_bytes()).hexdigest()
        if getattr(_dynamics, "source_sha256", "") != sha:
            _not_loaded = f"stale: built from another version of {_SOURCE.name}; rebuild it"
            return None
    built_with = getattr(_dynamics, "pinocchio_version", "")
    if built_with != pin.__version__:
        _not_loaded = (
            f"built against Pinocchio {built_with}, but Pinocchio "
            f"{pin.__version__} is imported; rebuild it"
        )
        return None
    return _dynamics


_compiled: ModuleType | None = _load()


def available() -> bool:
    """True when ``mptc._dynamics`` is built, current and loads."""
    return _compiled is not None


def status() -> str:
    """ "available", or why the compiled dynamics pass is not."""
    return "available" if _compiled is not None else _not_loaded


def serialize_model(model: pin.Model) -> bytes:
    """``model`` in Pinocchio's binary archive (exact: the doubles' bytes)."""
    buf = pin.serialization.StreamBuffer()
    model.saveToBinary(buf)
    return bytes(buf.tobytes())


def for_robot(
    robot,
    frames_lwa: Sequence[int] = (),
    frames_local: Sequence[int] = (),
    centroidal: bool = False,
):
    """A ``mptc._dynamics.Dynamics`` of ``robot`` (a :class:`~mptc.model.RobotModel`) for
    the given frame ids; it makes the same Pinocchio passes as ``robot.update`` (also the
    extra Jacobian pass ``robot`` makes when computeCoriolisMatrix does not leave them).
    RuntimeError when the module is not available (:func:`status`)."""
    if _compiled is None:
        raise RuntimeError(f"mptc._dynamics is not available: {_not_loaded}")
    return _compiled.Dynamics(
        serialize_model(robot.model),
        [int(f) for f in frames_lwa],
        [int(f) for f in frames_local],
        bool(centroidal),
        not robot._coriolis_sets_jacobians,
    )


class TickRows:
    """Stage 1's rows written by the compiled pass (:meth:`DynamicsPass.update_with_rows`):
    ``buf`` = [x_err | zeros (the place of xd_err) | xd_ref | xdd_ref] (4 n), ``JJ`` =
    [J; Jdot] (2 n, nv), for ``layout``; the rows of the entries where ``written`` is False
    are zero, for their task's ``write_rows``."""

    __slots__ = ("layout", "buf", "JJ", "written")

    def __init__(
        self, layout: StackLayout, buf: np.ndarray, JJ: np.ndarray, written: tuple[bool, ...]
    ) -> None:
        self.layout, self.buf, self.JJ, self.written = layout, buf, JJ, written


class _RowSet:
    """The tasks of one layout whose rows the compiled object writes, and their references."""

    def __init__(self, dyn: Any, lay: StackLayout, lwa: Sequence[int], cen: bool) -> None:
        items, tasks, written = [], [], []
        for (a, _), e in zip(lay.bounds, lay.entries, strict=True):
            prog = compiled_rows_of(e.task)
            ok = prog is not None and (
                prog.frame in lwa if prog.kind == ROWS_FRAME else prog.kind == ROWS_JOINT or cen
            )
            written.append(ok)
            if ok:
                assert prog is not None
                items.append(prog.item(a))
                tasks.append((e.task, prog.n_refs))
        dyn.set_rows(lay.n, items)
        self.dyn, self.layout, self.tasks = dyn, lay, tasks
        self.written = tuple(written)
        self.n_refs = sum(n for _, n in tasks)
        self.any = bool(tasks)

    def references(self, t: float) -> np.ndarray:
        """Every written task's :meth:`~mptc.tasks.base.Task.reference_pieces` at t, flat."""
        pieces: list[np.ndarray] = []
        for task, _ in self.tasks:
            pieces.extend(task.reference_pieces(t))
        refs = np.concatenate(pieces) if pieces else np.zeros(0)
        if refs.shape != (self.n_refs,):
            for task, n in self.tasks:  # name the task whose reference is off
                got = sum(np.size(p) for p in task.reference_pieces(t))
                if got != n:
                    raise TaskReferenceError(
                        f"task {task.name!r}: its reference gave {got} numbers at t={t}, the "
                        f"task needs {n}: a reference's value, velocity and acceleration must "
                        "each have the task's size"
                    )
        return refs


class DynamicsPass:
    """:meth:`RobotModel.update <mptc.model.RobotModel.update>` of one robot through
    ``mptc._dynamics``, for the frames and terms its controller's tick asks for (the compiled
    backend's model stage, :mod:`mptc.backends`).

    The first tick runs the Python pass and records what the tick asked of the model: the
    frames (LOCAL_WORLD_ALIGNED placements, J, Jdot), the LOCAL Jacobians (contact
    generators) and the centroidal terms; every later tick makes one C++ call for them and
    installs the same terms (:meth:`RobotModel.set_terms`), bit for bit. A query for anything
    else (a frame added to the stack later) is still answered exactly: the model refreshes its
    ``pin.Data`` (:meth:`RobotModel._refresh_data`), and the pass asks for that frame from the
    next tick on. A robot whose model changed (``add_frame`` makes a new ``pin.Data``) gets a
    new compiled object.
    """

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._dyn: Any = None
        self._lwa: list[int] = []
        self._local: list[int] = []
        self._centroidal = False
        self._data: Any = None
        self._misses = robot.frame_misses
        self._learn = True  # record what the next tick asks for
        self._rows: _RowSet | None = None

    def update(self, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
        robot = self.robot
        if self._learning():
            return robot.update(q, v)
        q, v = robot.check_state(q, v)
        return self._install(q, v, *self._dyn.update(q, v))

    def _learning(self) -> bool:
        """Whether this tick runs the Python pass (no compiled object for the robot's current
        model, or what the tick asks for is being learned)."""
        if self._dyn is None or self.robot.data is not self._data or self._learn:
            self._learn = True
        return self._learn

    def update_with_rows(
        self, q: np.ndarray, v: np.ndarray, lay: StackLayout, t: float
    ) -> tuple[DynamicsTerms, TickRows | None]:
        """:meth:`update` and, in the same call, the rows of ``lay``'s built-in tasks at time t
        (:class:`TickRows`; None on a tick that runs the Python pass, or when no task of the
        layout has compiled rows)."""
        robot = self.robot
        if self._learning():
            return robot.update(q, v), None
        rows = self._rows
        if rows is None or rows.layout is not lay or rows.dyn is not self._dyn:
            rows = self._rows = _RowSet(self._dyn, lay, self._lwa, self._centroidal)
        if not rows.any:
            return self.update(q, v), None
        refs = rows.references(t)
        q, v = robot.check_state(q, v)
        *parts, buf, JJ = self._dyn.update_rows(q, v, refs)
        return self._install(q, v, *parts), TickRows(lay, buf, JJ, rows.written)

    def _install(
        self, q: np.ndarray, v: np.ndarray, Minv, tau_g, C, lwa, local, cen
    ) -> DynamicsTerms:
        """The compiled call's terms installed on the robot (:meth:`RobotModel.set_terms`)."""
        robot = self.robot
        terms = DynamicsTerms._with_lazy_mass_matrix(
            partial(self._dyn.mass_matrix, q.copy()), Minv, C, tau_g
        )
        frames = terms.frames
        for fid, (R, p, J, Jd) in zip(self._lwa, lwa, strict=True):
            frames[fid] = FrameTerms.of_parts(R, p, J, Jd)
        terms.local = dict(zip(self._local, local, strict=True))
        terms.data_stale = True
        robot.set_terms(q, v, terms)
        if cen is not None:
            set_centroidal(robot, CentroidalTerms.from_parts(*cen))
        return terms

    def after_tick(self) -> None:
        """After a tick: (re)build the compiled object from what a learning tick asked for,
        or learn again when a query missed it."""
        robot = self.robot
        if robot.frame_misses != self._misses:
            self._misses = robot.frame_misses
            self._learn = True
            return
        if not self._learn:
            return
        terms = robot.terms
        if terms is None:
            return
        lwa, local = sorted(terms.frames), sorted(terms.local)
        cen = centroidal_asked(robot)
        same_model = robot.data is self._data
        if same_model:  # keep what earlier ticks asked for, too
            lwa = sorted(set(lwa) | set(self._lwa))
            local = sorted(set(local) | set(self._local))
            cen = cen or self._centroidal
        if not same_model or (lwa, local, cen) != (self._lwa, self._local, self._centroidal):
            self._dyn = for_robot(robot, lwa, local, cen)
            self._lwa, self._local, self._centroidal = lwa, local, cen
            self._data = robot.data
        self._learn = False
