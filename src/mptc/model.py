"""RobotModel: one Pinocchio model and the per-tick dynamics terms every task and law reads.

Conventions
-----------
* q, v follow Pinocchio (for a free flyer: position, quaternion x,y,z,w, then joints;
  velocity: base linear and angular velocity in the base frame, then joints).
* M [kg, kg m^2], C (Christoffel-consistent, so that Mdot - 2C is skew-symmetric),
  tau_g [N, Nm] gravity torques, all computed by :meth:`RobotModel.update` in one pass.
* Frame Jacobians are ``LOCAL_WORLD_ALIGNED``: rows [linear velocity of the frame origin
  in world axes; angular velocity in world axes].

(Over 400 lines: one class with its loading, per-tick update and the small queries tasks
and builders make of it; splitting it would scatter one object's invariants.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np
import pinocchio as pin

from mptc.errors import ModelError, StateError, UnknownFrameError, UnknownJointError
from mptc.linalg import real_array
from mptc.reals import MASS_SCALE

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class FrameTerms:
    """Kinematics of one frame at the current state (world-aligned, see module doc):
    ``placement`` (pin.SE3), ``J``, ``Jdot`` (6, nv)."""

    __slots__ = ("_placement", "_Rp", "J", "Jdot")

    def __init__(self, placement: pin.SE3, J: np.ndarray, Jdot: np.ndarray) -> None:
        self._placement: pin.SE3 | None = placement
        self._Rp: tuple[np.ndarray, np.ndarray] | None = None
        self.J, self.Jdot = J, Jdot

    @classmethod
    def of_parts(cls, R: np.ndarray, p: np.ndarray, J: np.ndarray, Jdot: np.ndarray) -> FrameTerms:
        """The same terms from the rotation and translation (the compiled pass); the SE3 is
        made when it is first read (most ticks never read it)."""
        self = cls.__new__(cls)
        self._placement, self._Rp, self.J, self.Jdot = None, (R, p), J, Jdot
        return self

    @property
    def placement(self) -> pin.SE3:
        M = self._placement
        if M is None:
            assert self._Rp is not None
            M = self._placement = pin.SE3(*self._Rp)
        return M

    def __repr__(self) -> str:
        return f"FrameTerms(placement={self.placement!r}, J={self.J!r}, Jdot={self.Jdot!r})"


@dataclass
class DynamicsTerms:
    """Joint-space dynamics at the current state: eq. (1) M qdd + C v + tau_g = tau.

    From :meth:`RobotModel.update`, ``M`` is computed on first access (the control tick does
    not need it), from a copy of that update's q and a private ``pin.Data``: the same matrix,
    whenever it is read.
    """

    M: np.ndarray
    Minv: np.ndarray
    C: np.ndarray
    tau_g: np.ndarray
    frames: dict[int, FrameTerms] = field(default_factory=dict)
    #: LOCAL frame Jacobians (6 x nv) asked for this tick (:meth:`RobotModel.local_jacobian`)
    local: dict[int, np.ndarray] = field(default_factory=dict)
    #: True when the terms came from the compiled pass (mptc.dynamics.DynamicsPass): the
    #: model's ``pin.Data`` is then not of this state until a query refreshes it
    data_stale: bool = False

    @classmethod
    def _with_lazy_mass_matrix(
        cls, mass_matrix, Minv: np.ndarray, C: np.ndarray, tau_g: np.ndarray
    ) -> DynamicsTerms:
        terms = cls.__new__(cls)
        terms.__dict__.update(
            Minv=Minv, C=C, tau_g=tau_g, frames={}, local={}, data_stale=False,
            _mass_matrix=mass_matrix,
        )  # fmt: skip
        return terms

    def __getattr__(self, name: str):  # only called when normal lookup fails
        if name == "M":
            fn = self.__dict__.pop("_mass_matrix", None)
            if fn is not None:
                M = self.__dict__["M"] = fn()
                return M
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")


class RobotModel:
    """A Pinocchio model with a fixed or floating base, and its per-tick dynamics terms.

    Build one with :mod:`mptc.robots` (``robots.load("talos_left_leg")``), from a URDF
    (:meth:`from_urdf`) or an MJCF file (:meth:`from_mjcf`), or wrap a ``pin.Model``.
    """

    def __init__(
        self,
        model: pin.Model,
        *,
        name: str = "robot",
        floating_base: bool | None = None,
        q_reference: np.ndarray | None = None,
        source: str = "",
    ) -> None:
        if model.nv == 0:  # Pinocchio's dynamics crash the process on a model without joints
            raise ModelError(
                f"robot {name!r} has no joints (nv = 0): a URDF/MJCF with at least one "
                "revolute, prismatic, continuous or free joint is needed"
            )
        self.model = model
        self.data = model.createData()
        self.name = name
        self.source = source
        #: folders that ``package://<pkg>/...`` mesh paths of ``source`` resolve against
        #: (each a package's parent folder, as Pinocchio's ``package_dirs``); the MuJoCo
        #: builder searches them first
        self.package_dirs: list[str] = []
        #: joints of ``source`` this model holds fixed at its reference posture (the scenario
        #: key ``robot.lock_joints``, :func:`mptc.robots.lock`); the MuJoCo plant welds them
        self.locked_joints: tuple[str, ...] = ()
        if floating_base is None:
            floating_base = (
                model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer"
            )
        self.floating_base = floating_base
        self.nq = model.nq
        self.nv = model.nv
        self.n_base = 6 if floating_base else 0
        self.n_act = self.nv - self.n_base
        q0 = pin.neutral(model) if q_reference is None else np.asarray(q_reference, float)
        if q0.shape != (self.nq,):
            raise ModelError(f"{name}: q_reference must have size nq={self.nq}, got {q0.shape}")
        self.q_reference = q0.copy()
        # actuated joints: every 1-DoF joint after the base, in velocity order
        self.joint_names: list[str] = []
        self._joint_v_index: dict[str, int] = {}
        first = 2 if floating_base else 1
        for jid in range(first, model.njoints):
            if model.nvs[jid] != 1:
                raise ModelError(
                    f"{name}: joint {model.names[jid]!r} has {model.nvs[jid]} DoF; "
                    "only 1-DoF actuated joints after the base are supported"
                )
            self.joint_names.append(model.names[jid])
            self._joint_v_index[model.names[jid]] = model.idx_vs[jid]
        self.frame_names: list[str] = [f.name for f in model.frames]
        # joint coordinates of the actuated joints (n_act, velocity order): the q index of each
        # (for a continuous joint, stored by Pinocchio as (cos, sin), the cos entry) and which
        # of them are continuous (nq 2, nv 1: its angle is atan2(sin, cos))
        ids = [model.getJointId(n) for n in self.joint_names]
        self._joint_q_first = np.array([model.idx_qs[j] for j in ids], dtype=int)
        self.continuous = np.array([model.nqs[j] == 2 for j in ids], dtype=bool)
        self._cont = np.flatnonzero(self.continuous)
        self._cont_cos = self._joint_q_first[self._cont]
        v_first = np.array([model.idx_vs[j] for j in ids], dtype=int)
        lo = np.asarray(model.lowerPositionLimit, float)[self._joint_q_first]
        hi = np.asarray(model.upperPositionLimit, float)[self._joint_q_first]
        lo[self._cont], hi[self._cont] = -np.inf, np.inf  # a continuous joint has no limit
        #: position limits [rad or m] of the actuated joints (-inf/inf: none); velocity
        #: limits [rad/s or m/s] (inf: none); Pinocchio reads both from the URDF / MJCF
        self.position_lower, self.position_upper = lo, hi
        self.velocity_limit = np.asarray(model.velocityLimit, float)[v_first].copy()
        self.effort_limit = np.asarray(model.effortLimit, float)[self.n_base :].copy()
        self.terms: DynamicsTerms | None = None
        #: frame queries a compiled pass was not asked for (each refreshed :attr:`data`)
        self.frame_misses = 0
        self._q: np.ndarray | None = None
        self._v: np.ndarray | None = None
        self._lazy_data: pin.Data | None = None  # for lazily computed terms (M)
        self._q_shape = (self.nq,)
        self._v_shape = (self.nv,)
        # computeCoriolisMatrix also leaves data.J, data.dJ and data.oMi of (q, v); checked once
        # per model (bit for bit) so that a Pinocchio without this property still works
        self._coriolis_sets_jacobians = self._check_coriolis_sets_jacobians()
        # Pinocchio 4's bindings return new arrays (no copy needed); older ones may return views
        self._pin_returns_copies = self._check_pin_returns_copies()

    # ------------------------------------------------------------------ loading
    @classmethod
    def from_urdf(
        cls,
        path: str,
        *,
        floating_base: bool = False,
        package_dirs: list[str] | None = None,
        name: str | None = None,
    ) -> RobotModel:
        """Load a URDF file; ``floating_base`` adds a free-flyer root joint; ``package_dirs``:
        folders holding the packages that ``package://`` mesh paths name (the dynamics need
        no mesh: they are used when a MuJoCo plant is built from the file)."""
        try:
            if floating_base:
                model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
            else:
                model = pin.buildModelFromUrdf(str(path))
        except Exception as exc:  # Pinocchio raises plain RuntimeError/ValueError
            raise ModelError(f"could not load URDF {path}: {exc}") from exc
        out = cls(model, name=name or str(path), floating_base=floating_base, source=str(path))
        out.package_dirs = [str(d) for d in (package_dirs or [])]
        return out

    @classmethod
    def from_mjcf(
        cls, path: str, *, floating_base: bool = False, name: str | None = None
    ) -> RobotModel:
        """Load an MJCF file (no ``<include>``). A ``<freejoint>`` (or ``<joint type="free">``)
        of the root body is the floating base; without one, ``floating_base`` adds a
        free-flyer root ``root_joint``."""
        try:
            built = pin.buildModelFromMJCF(str(path))
            model = built[0] if isinstance(built, tuple) else built
            if model.njoints > 1 and model.joints[1].shortname() == "JointModelFreeFlyer":
                return cls(model, name=name or str(path), floating_base=True, source=str(path))
            if floating_base:
                # Pinocchio 4: a root joint needs its name, and the call also returns the
                # MJCF's constraint models
                built = pin.buildModelFromMJCF(str(path), pin.JointModelFreeFlyer(), "root_joint")
                model = built[0] if isinstance(built, tuple) else built
            else:
                model = pin.buildModelFromMJCF(str(path))
        except Exception as exc:
            raise ModelError(f"could not load MJCF {path}: {exc}") from exc
        return cls(model, name=name or str(path), floating_base=floating_base, source=str(path))

    def reduced(
        self, keep_joints: list[str], q_lock: np.ndarray | None = None, name: str | None = None
    ) -> RobotModel:
        """A model with every actuated joint not in ``keep_joints`` locked at ``q_lock``."""
        for j in keep_joints:
            self.joint_v_index(j)
        q_lock = self.q_reference if q_lock is None else np.asarray(q_lock, float)
        lock_ids = [self.model.getJointId(n) for n in self.joint_names if n not in keep_joints]
        reduced = pin.buildReducedModel(self.model, lock_ids, q_lock)
        q_ref = pin.neutral(reduced)
        for n in keep_joints:
            jid = reduced.getJointId(n)
            q_ref[reduced.idx_qs[jid]] = q_lock[self.model.idx_qs[self.model.getJointId(n)]]
        if self.floating_base:
            q_ref[:7] = q_lock[:7]
        return RobotModel(
            reduced,
            name=name or f"{self.name}-reduced",
            floating_base=self.floating_base,
            q_reference=q_ref,
            source=self.source,
        )

    def scaled(self, mass_scale: float = 1.0, inertia_scale: float | None = None) -> RobotModel:
        """A copy whose link masses (and rotational inertias) are scaled: a plant with model error."""
        mass_scale = MASS_SCALE.check(mass_scale, "mass_scale", ModelError)
        inertia_scale = (
            mass_scale
            if inertia_scale is None
            else MASS_SCALE.check(inertia_scale, "inertia_scale", ModelError)
        )
        model = self.model.copy()
        for i in range(model.njoints):
            Y = model.inertias[i]
            model.inertias[i] = pin.Inertia(
                Y.mass * mass_scale, Y.lever.copy(), Y.inertia * inertia_scale
            )
        out = RobotModel(
            model,
            name=f"{self.name}-scaled",
            floating_base=self.floating_base,
            q_reference=self.q_reference,
            source=self.source,
        )
        out.package_dirs = list(self.package_dirs)
        return out

    def copy(self) -> RobotModel:
        """An independent copy (own ``pin.Model`` and ``pin.Data``) without reparsing any file:
        a simulator's robot must not share per-tick data with the controller's."""
        out = RobotModel(
            self.model.copy(),
            name=self.name,
            floating_base=self.floating_base,
            q_reference=self.q_reference,
            source=self.source,
        )
        out.package_dirs = list(self.package_dirs)
        return out

    def add_frame(self, name: str, parent: str, placement: pin.SE3) -> int:
        """Add the operational frame ``name`` at ``placement`` (in frame ``parent``'s axes [m])
        rigidly attached to ``parent``; returns its id. Call it before the first
        :meth:`update` (the per-tick data are made anew). ModelError when ``name`` exists."""
        if not isinstance(name, str) or not name:
            raise ModelError(f"{self.name}: a new frame needs a non-empty name, got {name!r}")
        pid = self.frame_id(parent)
        if self.model.existFrame(name):
            raise ModelError(
                f"{self.name}: a frame {name!r} exists already; give the new frame another name"
            )
        pf = self.model.frames[pid]
        frame = pin.Frame(
            name, pf.parentJoint, pid, pf.placement * placement, pin.FrameType.OP_FRAME
        )
        fid = int(self.model.addFrame(frame, False))
        self.data = self.model.createData()
        self.frame_names.append(name)
        self.terms, self._lazy_data = None, None
        for key in ("_centroidal", "_centroidal_data"):
            self.__dict__.pop(key, None)
        return fid

    def com_at(self, q: np.ndarray) -> np.ndarray:
        """Centre of mass [m] (world) at configuration ``q``; leaves :attr:`data` untouched."""
        return np.array(pin.centerOfMass(self.model, self.model.createData(), q))

    def placement_at(self, frame_id: int, q: np.ndarray) -> pin.SE3:
        """World placement of frame ``frame_id`` at ``q`` [m]; leaves :attr:`data` untouched."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, q)
        return data.oMf[frame_id].copy()

    # ------------------------------------------------------------------ names
    def frame_id(self, name: str) -> int:
        """Index of frame ``name``; raises UnknownFrameError listing the valid frames."""
        if not isinstance(name, str):
            raise ModelError(
                f"{self.name}: a frame is given by its name (a str), got {name!r} "
                f"({type(name).__name__}); valid frames are listed by model.frame_names"
            )
        if not self.model.existFrame(name):
            raise UnknownFrameError(name, self.frame_names)
        return self.model.getFrameId(name)

    def joint_v_index(self, name: str) -> int:
        """Index in v (and in the rows of M) of actuated joint ``name``."""
        try:
            return self._joint_v_index[name]
        except KeyError:
            raise UnknownJointError(name, self.joint_names) from None

    def joint_q_index(self, name: str) -> int:
        """Index in q of actuated joint ``name`` (for a continuous joint, whose q entries are
        (cos, sin), the cos entry: read angles with :meth:`joint_positions`)."""
        self.joint_v_index(name)
        return self.model.idx_qs[self.model.getJointId(name)]

    def joint_indices(self, names: list[str]) -> tuple[np.ndarray, np.ndarray]:
        """(q indices, v indices) of the given actuated joints."""
        return (
            np.array([self.joint_q_index(n) for n in names], dtype=int),
            np.array([self.joint_v_index(n) for n in names], dtype=int),
        )

    def state_from(
        self,
        names: list[str],
        positions: object,
        velocities: object = None,
        base_pose: object = None,
        base_twist: object = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(q, v) from a joint-state message: joint ``names`` with their ``positions`` (angles
        [rad], also of continuous joints; prismatic [m]) and ``velocities`` (default 0), and
        for a floating base its ``base_pose`` (a ``pin.SE3``, or [x, y, z, qx, qy, qz, qw],
        world) and ``base_twist`` ([v; w] in the base frame, Pinocchio's convention; default
        0). Every actuated joint must be named once: UnknownJointError for a name the robot
        does not have, StateError for missing or repeated ones or wrong sizes."""
        names = list(names)
        pos = real_array(positions, allow_bool=False).ravel()
        vel = np.zeros(len(names)) if velocities is None else real_array(velocities).ravel()
        if pos.shape != (len(names),) or vel.shape != (len(names),):
            raise StateError(
                f"{self.name}: {len(names)} joint names need as many positions and velocities, "
                f"got {pos.size} and {vel.size}"
            )
        for n in names:
            self.joint_v_index(n)  # UnknownJointError listing the valid names
        missing = [n for n in self.joint_names if n not in names]
        if missing or len(set(names)) != len(names):
            raise StateError(
                f"{self.name}: the joint state must name every actuated joint once; missing "
                f"{missing}, repeated {sorted({n for n in names if names.count(n) > 1})}"
            )
        q = np.array(pin.neutral(self.model))
        v = np.zeros(self.nv)
        for n, x, xd in zip(names, pos.tolist(), vel.tolist(), strict=True):
            iq, iv = self.joint_q_index(n), self.joint_v_index(n)
            if self.continuous[iv - self.n_base]:
                q[iq], q[iq + 1] = math.cos(x), math.sin(x)
            else:
                q[iq] = x
            v[iv] = xd
        if self.floating_base:
            if base_pose is None:
                raise StateError(f"{self.name}: a floating-base robot needs base_pose")
            if isinstance(base_pose, pin.SE3):
                q[:7] = pin.SE3ToXYZQUAT(base_pose)
            else:
                b = real_array(base_pose).ravel()
                if b.shape != (7,):
                    raise StateError(f"{self.name}: base_pose must be an SE3 or 7 numbers")
                q[:7] = b
            if base_twist is not None:
                tw = real_array(base_twist).ravel()
                if tw.shape != (6,):
                    raise StateError(f"{self.name}: base_twist must have 6 entries [v; w]")
                v[:6] = tw
        return self.check_state(q, v)

    def joint_continuous(self, names: list[str]) -> np.ndarray:
        """Per joint of ``names``: True for a continuous joint ((cos, sin) in q, nq 2, nv 1)."""
        return np.array([self.continuous[self.joint_v_index(n) - self.n_base] for n in names])

    def joint_units(self, names: list[str]) -> list[str]:
        """Per joint of ``names``: the unit of its coordinate, "m" for a prismatic joint, else
        "rad" (revolute and continuous)."""
        out = []
        for n in names:
            self.joint_v_index(n)
            kind = self.model.joints[self.model.getJointId(n)].shortname()
            out.append("m" if kind.startswith("JointModelP") and "Planar" not in kind else "rad")
        return out

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """The actuated joints' coordinates (n_act, ``joint_names`` order) of configuration
        ``q``: angles [rad] of revolute joints, atan2(sin, cos) in (-pi, pi] of continuous
        ones, displacements [m] of prismatic ones. Works on a (N, nq) array of rows too."""
        q = np.asarray(q, float)
        x = q[..., self._joint_q_first]
        if self._cont.size:
            c = self._cont_cos
            x[..., self._cont] = np.arctan2(q[..., c + 1], q[..., c])
        return x

    def integrate_joints(self, q: np.ndarray, dx: np.ndarray) -> np.ndarray:
        """``q`` moved by ``dx`` (n_act: [rad] / [m] per actuated joint) through
        ``pin.integrate`` on each joint's configuration space (a continuous joint's
        (cos, sin) stays on the unit circle)."""
        dv = np.zeros(self.nv)
        dv[self.n_base :] = dx
        return np.asarray(pin.integrate(self.model, np.asarray(q, float), dv), float)

    @property
    def mass(self) -> float:
        """Total mass of the moving bodies [kg] (bodies locked to a fixed base are not counted)."""
        return float(sum(Y.mass for Y in self.model.inertias[1:]))

    def _check_coriolis_sets_jacobians(self) -> bool:
        """True when computeCoriolisMatrix leaves the same frame J, Jdot and placements as
        computeJointJacobiansTimeVariation (so update() can skip the latter)."""
        model = self.model
        rng = np.random.default_rng(12345)
        lo = np.nan_to_num(np.asarray(model.lowerPositionLimit, float), posinf=1.0, neginf=-1.0)
        hi = np.nan_to_num(np.asarray(model.upperPositionLimit, float), posinf=1.0, neginf=-1.0)
        lo, hi = np.maximum(lo, -3.0), np.minimum(hi, 3.0)
        try:
            q = pin.normalize(model, lo + (hi - lo) * rng.uniform(size=self.nq))
        except Exception:  # pragma: no cover - exotic joints
            return False
        v = rng.standard_normal(self.nv)
        d1, d2 = model.createData(), model.createData()
        # d1: every term, then the Jacobians' own pass; d2: exactly the calls of update()
        pin.crba(model, d1, q)
        pin.computeMinverse(model, d1, q)
        pin.computeCoriolisMatrix(model, d1, q, v)
        pin.computeGeneralizedGravity(model, d1, q)
        pin.computeJointJacobiansTimeVariation(model, d1, q, v)
        pin.computeMinverse(model, d2, q)
        pin.computeGeneralizedGravity(model, d2, q)
        pin.computeCoriolisMatrix(model, d2, q, v)
        for fid in range(model.nframes):
            pin.updateFramePlacement(model, d1, fid)
            pin.updateFramePlacement(model, d2, fid)
            if not (
                np.array_equal(d1.oMf[fid].homogeneous, d2.oMf[fid].homogeneous)
                and np.array_equal(
                    pin.getFrameJacobian(model, d1, fid, LWA),
                    pin.getFrameJacobian(model, d2, fid, LWA),
                )
                and np.array_equal(
                    pin.getFrameJacobianTimeVariation(model, d1, fid, LWA),
                    pin.getFrameJacobianTimeVariation(model, d2, fid, LWA),
                )
            ):
                return False
        return True

    def _check_pin_returns_copies(self) -> bool:
        """True when crba, computeMinverse, computeCoriolisMatrix and computeGeneralizedGravity
        return arrays that own their memory and do not change on the next call."""
        model, data = self.model, self.model.createData()
        q1 = pin.neutral(model)
        q2 = pin.integrate(model, q1, np.full(self.nv, 0.3))
        v = np.full(self.nv, 0.7)
        fns = (
            lambda q: pin.crba(model, data, q),
            lambda q: pin.computeMinverse(model, data, q),
            lambda q: pin.computeCoriolisMatrix(model, data, q, v),
            lambda q: pin.computeGeneralizedGravity(model, data, q),
        )
        for fn in fns:
            a = fn(q1)
            a0 = np.array(a, copy=True)
            b = fn(q2)
            if not (a.flags.owndata and b is not a and np.array_equal(a, a0)):
                return False
        return True

    # ------------------------------------------------------------------ state
    def check_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Validate sizes and finiteness; return float arrays. Raises StateError."""
        if type(q) is not np.ndarray or q.dtype != np.float64:
            q = self._as_float("q", q)
        if type(v) is not np.ndarray or v.dtype != np.float64:
            v = self._as_float("v", v)
        # fast path: right shapes and a finite sum of all entries (Python floats: no numpy
        # warnings); any NaN/inf entry makes the sum NaN/inf, so a finite sum proves every entry
        # finite. Otherwise (also when huge finite entries overflow) the exact checks decide.
        if (
            q.shape == self._q_shape
            and v.shape == self._v_shape
            and math.isfinite(sum(q.tolist()) + sum(v.tolist()))
        ):
            if self.floating_base:
                self._check_quaternion(q)
            return q, v
        for label, arr, size in (("q", q, self.nq), ("v", v, self.nv)):
            if arr.ndim != 1 or arr.shape[0] != size:
                raise StateError(
                    f"{self.name}: {label} must have size {size}, got shape {arr.shape}"
                )
            if not np.isfinite(arr).all():
                bad = np.flatnonzero(~np.isfinite(arr)).tolist()
                raise StateError(f"{self.name}: {label} has NaN/inf entries at indices {bad}")
        if self.floating_base:
            self._check_quaternion(q)
        return q, v

    def _as_float(self, label: str, value: object) -> np.ndarray:
        """``value`` as a float array; StateError for strings, None, complex numbers ..."""
        try:
            return real_array(value, allow_bool=False)
        except (TypeError, ValueError):
            kind = getattr(value, "dtype", type(value).__name__)
            raise StateError(
                f"{self.name}: {label} must be a real vector of numbers (float64), got {kind} "
                f"{value!r:.200}"
            ) from None

    def _check_quaternion(self, q: np.ndarray) -> None:
        x, y, z, w = q[3:7].tolist()
        n = math.sqrt(x * x + y * y + z * z + w * w)
        if abs(n - 1.0) > 1e-3:
            raise StateError(
                f"{self.name}: base quaternion q[3:7] (x, y, z, w) must be unit, has norm {n:.6f}"
            )

    def update(self, q: np.ndarray, v: np.ndarray) -> DynamicsTerms:
        """Compute M^-1, C, tau_g and the kinematics for (q, v): one Pinocchio pass per term
        (M on first access of ``terms.M``, see :class:`DynamicsTerms`).

        Frame placements (``data.oMf``) are computed on demand, only for the frames asked for
        through :meth:`frame`; joint placements, J and Jdot of every joint are up to date.
        """
        q, v = self.check_state(q, v)
        model, data = self.model, self.data
        Minv = pin.computeMinverse(model, data, q)
        tau_g = pin.computeGeneralizedGravity(model, data, q)
        # last, so data.J / data.dJ / oMi are those of (q, v) (see _check_coriolis_sets_jacobians)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        if not self._pin_returns_copies:  # views into data: copy, the next tick overwrites them
            Minv, tau_g, C = Minv.copy(), tau_g.copy(), C.copy()
        if not self._coriolis_sets_jacobians:
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
        self._q, self._v = q, v
        # M (crba) only when someone reads terms.M
        self.terms = DynamicsTerms._with_lazy_mass_matrix(
            partial(self._mass_matrix, q.copy()), Minv, C, tau_g
        )
        return self.terms

    def _mass_matrix(self, q: np.ndarray) -> np.ndarray:
        data = self._lazy_data
        if data is None:
            data = self._lazy_data = self.model.createData()
        return np.array(pin.crba(self.model, data, q), dtype=float)

    @property
    def q(self) -> np.ndarray:
        if self._q is None:
            raise StateError("RobotModel.update(q, v) has not been called yet")
        return self._q

    @property
    def v(self) -> np.ndarray:
        if self._v is None:
            raise StateError("RobotModel.update(q, v) has not been called yet")
        return self._v

    def frame(self, frame_id: int) -> FrameTerms:
        """Placement, J and Jdot (world-aligned) of a frame at the last update, cached per tick."""
        terms = self.terms
        if terms is None:
            raise StateError("RobotModel.update(q, v) has not been called yet")
        ft = terms.frames.get(frame_id)
        if ft is None:
            if terms.data_stale:
                self._refresh_data(terms)
            ft = FrameTerms(
                placement=pin.updateFramePlacement(self.model, self.data, frame_id).copy(),
                J=pin.getFrameJacobian(self.model, self.data, frame_id, LWA),
                Jdot=pin.getFrameJacobianTimeVariation(self.model, self.data, frame_id, LWA),
            )
            terms.frames[frame_id] = ft
        return ft

    def local_jacobian(self, frame_id: int) -> np.ndarray:
        """The LOCAL Jacobian (6 x nv) of a frame at the last update, cached per tick (the
        contacts' generator L)."""
        terms = self.terms
        if terms is None:
            raise StateError("RobotModel.update(q, v) has not been called yet")
        J = terms.local.get(frame_id)
        if J is None:
            if terms.data_stale:
                self._refresh_data(terms)
            J = terms.local[frame_id] = pin.getFrameJacobian(
                self.model, self.data, frame_id, pin.ReferenceFrame.LOCAL
            )
        return J

    def _refresh_data(self, terms: DynamicsTerms) -> None:
        """Bring :attr:`data`'s joint placements, J and dJ to the state of ``terms`` (after a
        compiled pass, for a frame it was not asked for); the pass learns of the miss
        (:attr:`frame_misses`) and includes the frame from then on."""
        pin.computeJointJacobiansTimeVariation(self.model, self.data, self.q, self.v)
        terms.data_stale = False
        self.frame_misses += 1

    def set_terms(self, q: np.ndarray, v: np.ndarray, terms: DynamicsTerms) -> None:
        """Install terms computed elsewhere (the compiled pass, :mod:`mptc.dynamics`) for the
        checked state (q, v): the same as :meth:`update` would have computed."""
        self._q, self._v = q, v
        self.terms = terms

    def forward_dynamics(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Generalized accelerations of eq. (3), qdd = M^-1 (tau - C v - tau_g), by ABA."""
        return pin.aba(self.model, self.data, q, v, tau).copy()


class CentroidalTerms:
    """Centre of mass and centroidal momentum map at one state (world axes).

    com [m]; Jcom, Jdot_com (3 x nv) with com_dot = Jcom v; Ag, dAg (6 x nv): centroidal
    momentum matrix h = Ag v = [m com_dot; L] (linear [kg m/s], angular [kg m^2/s] about the
    CoM) and its time derivative (Orin and Goswami, 2008; Pinocchio ``dccrba``).
    """

    __slots__ = ("com", "Jcom", "Jdot_com", "Ag", "dAg", "mass")

    @classmethod
    def from_parts(
        cls, com: np.ndarray, Ag: np.ndarray, dAg: np.ndarray, mass: float
    ) -> CentroidalTerms:
        """The same object from terms computed elsewhere (the compiled pass)."""
        self = cls.__new__(cls)
        self.com, self.Ag, self.dAg, self.mass = com, Ag, dAg, mass
        inv_m = 1.0 / mass
        self.Jcom = Ag[:3] * inv_m
        self.Jdot_com = dAg[:3] * inv_m
        return self

    def __init__(self, model: pin.Model, data: pin.Data, q: np.ndarray, v: np.ndarray) -> None:
        pin.computeCentroidalMapTimeVariation(model, data, q, v)
        self.mass = pin.computeTotalMass(model)
        self.Ag = data.Ag.copy()
        self.dAg = data.dAg.copy()
        self.com = data.com[0].copy()  # set by dccrba
        inv_m = 1.0 / self.mass
        self.Jcom = self.Ag[:3] * inv_m
        self.Jdot_com = self.dAg[:3] * inv_m


def set_centroidal(robot: RobotModel, ct: CentroidalTerms) -> None:
    """Make ``ct`` the centroidal terms of the robot's current tick (the compiled pass)."""
    robot.__dict__["_centroidal"] = (robot.terms, ct)


def centroidal_asked(robot: RobotModel) -> bool:
    """Whether the centroidal terms of the current tick were computed (asked for)."""
    cache = robot.__dict__.get("_centroidal")
    return cache is not None and cache[0] is robot.terms


def centroidal(robot: RobotModel) -> CentroidalTerms:
    """Centroidal terms at the state of the last ``robot.update``, computed once per tick
    on a Data of their own (so the controller's kinematics are untouched)."""
    terms = robot.terms
    if terms is None:
        raise StateError("RobotModel.update(q, v) has not been called yet")
    cache = robot.__dict__.get("_centroidal")
    if cache is not None and cache[0] is terms:
        return cache[1]
    data = robot.__dict__.get("_centroidal_data")
    if data is None:
        data = robot.__dict__["_centroidal_data"] = robot.model.createData()
    ct = CentroidalTerms(robot.model, data, robot.q, robot.v)
    robot.__dict__["_centroidal"] = (terms, ct)
    return ct
