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
from pathlib import Path
from types import ModuleType

import pinocchio as pin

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
    if _dynamics.pinocchio_version != pin.__version__:
        _not_loaded = (
            f"built against Pinocchio {_dynamics.pinocchio_version}, but Pinocchio "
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
