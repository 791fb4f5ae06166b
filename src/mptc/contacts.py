"""Contacts of a floating-base robot: the wrenches w_EE of eqs. (48)-(50) and their limits.

Wrenches are expressed in the contact frame (z: the surface normal pointing into the robot,
origin at the contact point / sole centre): w = [f_x, f_y, f_z, m_x, m_y, m_z] [N, Nm].
They enter the generalized forces as tau_ext = L^T w with L the LOCAL frame Jacobian
(rows [linear; angular] in the contact frame) -- the columns of U = [S^T, L_EE^T] (eq. 48).

Every contact has an activation s in [0, 1]. Fully active (s = 1): f_min <= f_z <= f_max.
While ramping (s < 1): s f_min <= f_z <= s f_ramp, where f_ramp [N] is the force scale of
the ramp (the robot's weight unless given), so the load moves off or onto
the contact at a rate of about f_ramp / ramp duration; at s = 0 all wrench components are
forced to zero. Ramping s (``ramp_to``) activates or releases a contact without torque jumps;
a schedule s(t) (``follow``) replaces ramps.

A contact owns what the QP of eq. (50) needs of it (:class:`Contact`): its generator L
(``generator``), its linear constraints G w <= h (``constraints``) and its activation.
**Adding a contact type** is one subclass with ``dim`` and ``constraints``.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable, Sequence

import numpy as np
import pinocchio as pin

from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.reals import (
    CONTACT_F_MAX,
    CONTACT_F_MIN,
    FINITE,
    FRICTION,
    LENGTH,
    Real,
    force_range_problem,
)

#: [N] a contact's ramp force scale ``f_ramp``
_F_RAMP = Real(gt=0.0, unit="N")
#: [m] a point contact's ball radius (0: a point on the floor itself)
_RADIUS = Real(ge=0.0, unit="m")

_LOCAL = pin.ReferenceFrame.LOCAL
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def snap_activation(s: float) -> float:
    """An activation within round-off (1e-12) of 0 or 1 made exact. A contact counts as fully
    active (f_z up to f_max rather than s f_ramp, see the module docstring) only at exactly
    1, and a ramp formula or an interpolation evaluated at a ramp's start gives 1 - 1e-16."""
    if s > 1.0 - 1e-12:
        return 1.0
    if s < 1e-12:
        return 0.0
    return s


class PiecewiseLinear:
    """s(t) linear between knots (t_i, s_i), constant outside them (as ``numpy.interp`` for
    one scalar t, without its array conversions: it is evaluated every control tick)."""

    def __init__(self, knots: Sequence[float], values: Sequence[float]) -> None:
        t, v = [float(x) for x in knots], [float(x) for x in values]
        if not t or len(t) != len(v) or any(b <= a for a, b in zip(t, t[1:], strict=False)):
            raise ConfigurationError(
                "PiecewiseLinear needs equally many knots and values, knots strictly increasing"
            )
        self.knots, self.values = t, v

    def __call__(self, t: float) -> float:
        tk, vk = self.knots, self.values
        i = bisect.bisect_right(tk, t)
        if i == 0:
            return vk[0]
        if i == len(tk):
            return vk[-1]
        t0, t1 = tk[i - 1], tk[i]
        return vk[i - 1] + (vk[i] - vk[i - 1]) * (t - t0) / (t1 - t0)


class Contact:
    """A contact at ``frame``: activation, the wrench-to-generalized-force map L and
    constraints G w <= h.

    ``mu``: friction coefficient; ``f_min``, ``f_max`` [N]: normal force bounds when fully
    active (``f_min`` defaults to the class's ``default_f_min``); ``name`` (default: the
    frame); ``f_ramp`` [N]: force scale of ramps (module docstring). Subclasses set ``dim``
    (3: force, 6: wrench) and give their constraint matrix (:meth:`constraint_matrix`, rows 0
    and 1 the normal-force bounds) or override :meth:`constraints`.
    """

    dim: int
    name: str
    frame: str
    default_f_min: float = 0.0
    #: the wrench is expressed in world axes (a point on a floor: z up), not the frame's
    world_axes: bool = False
    #: height [m] of the contact point above the floor when it touches (a ball foot's radius)
    floor_height: float = 0.0

    def __init__(
        self,
        model: RobotModel,
        frame: str,
        mu: float = 0.7,
        f_min: float | None = None,
        f_max: float = 5000.0,
        name: str | None = None,
        f_ramp: float | None = None,
    ) -> None:
        if not isinstance(frame, str):
            raise ConfigurationError(
                f"{type(self).__name__}: frame must be a frame name (str), e.g. one of "
                f"model.frame_names, got {frame!r} ({type(frame).__name__})"
            )
        if f_min is None:
            f_min = self.default_f_min
        who = f"contact {name or frame!r}:"
        # the ranges of the scenario keys contacts[i].mu / f_min / f_max (mptc.reals)
        self.mu = FRICTION.check(mu, f"{who} friction coefficient mu")
        self.f_min = CONTACT_F_MIN.check(f_min, f"{who} f_min")
        self.f_max = CONTACT_F_MAX.check(f_max, f"{who} f_max")
        if f_ramp is not None:
            _F_RAMP.check(f_ramp, f"{who} ramp force scale f_ramp")
        problem = force_range_problem(self.f_min, self.f_max)
        if problem is not None:
            raise ConfigurationError(f"{who} {problem}")
        self.frame = frame
        self.frame_id = model.frame_id(frame)
        self.name = name or frame
        #: force scale of activation ramps [N] (module docstring): the robot's weight by default
        self.f_ramp = float(f_ramp) if f_ramp is not None else model.mass * 9.81
        self._ramp = (0.0, 1.0, 1.0, 0.0)  # (t0, s0, s1, duration)
        #: the activation schedule s(t) set by :meth:`follow` (replaces ramps), or None
        self.schedule: Callable[[float], float] | None = None
        self.G = self.constraint_matrix()

    # ------------------------------------------------------------------ activation
    def follow(self, schedule: Callable[[float], float] | None) -> None:
        """Take the activation s(t) from ``schedule`` (e.g. a walking contact schedule, see
        :class:`PiecewiseLinear`) instead of ramps; None goes back to ramps."""
        self.schedule = schedule

    def ramp_to(self, target: float, t0: float, duration: float) -> None:
        """Ramp the activation linearly from its value at t0 to ``target`` over ``duration`` [s]."""
        for arg, val in (("target", target), ("t0", t0), ("duration", duration)):
            FINITE.check(val, f"contact {self.name!r}: ramp_to {arg}")
        if not 0.0 <= target <= 1.0:
            raise ConfigurationError(
                f"contact {self.name!r}: activation must be in [0, 1], got {target}"
            )
        self._ramp = (float(t0), self.activation(t0), float(target), max(float(duration), 0.0))

    def activation(self, t: float) -> float:
        """Activation s(t) in [0, 1]: from ``schedule`` if set, else from the last ramp."""
        if self.schedule is not None:
            return snap_activation(float(self.schedule(t)))
        t0, s0, s1, d = self._ramp
        if d <= 0.0 or t >= t0 + d:
            return s1 if t >= t0 else s0
        if t <= t0:
            return s0
        return snap_activation(s0 + (s1 - s0) * (t - t0) / d)

    # ------------------------------------------------------------------ maps
    def generator(self, model: RobotModel) -> np.ndarray:
        """L (dim x nv): tau_ext = L^T w, w in the contact frame (at the last model.update).

        L = [R^T J_lin; R^T J_ang] with the world-aligned frame Jacobian: the frame's LOCAL
        Jacobian, one Pinocchio call (rows 3: force only)."""
        J = model.local_jacobian(self.frame_id)
        return J[:3] if self.dim == 3 else J

    def normal_bounds(self, s: float) -> tuple[float, float]:
        """(lower, upper) bound of f_z [N] at activation s (see module docstring)."""
        if s >= 1.0:
            return self.f_min, self.f_max
        return s * self.f_min, s * min(self.f_ramp, self.f_max)

    def constraint_matrix(self) -> np.ndarray:
        """G of :meth:`constraints` (built once): rows 0 and 1 are -f_z <= -lower and
        f_z <= upper (:meth:`normal_bounds`), the other rows have h = 0 (cone, CoP, ...)."""
        raise NotImplementedError(f"{type(self).__name__} gives no constraint matrix")

    def constraints(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """(G, h) of G w <= h at activation s. G is the same array while it does not change
        (the QP caches what it builds from it); h is new at every call. A contact type with
        other rows overrides this."""
        h = np.zeros(self.G.shape[0])
        lo, hi = self.normal_bounds(s)
        h[0], h[1] = -lo, hi
        return self.G, h


class SurfaceContact(Contact):
    """A rectangular sole of ``length`` x ``width`` [m] centred at the frame origin.

    Constraints on w (all linear, G w <= h): s f_min <= f_z <= s f_max; the linearised
    friction cone |f_x|, |f_y| <= mu f_z (inscribed pyramid); the centre of pressure inside
    the sole, |m_y| <= (length/2) f_z and |m_x| <= (width/2) f_z; and the yaw torque
    |m_z| <= mu_yaw f_z with mu_yaw = mu min(length, width) / 2 (a conservative bound of the
    exact wrench cone of Caron et al., ICRA 2015).
    """

    dim = 6
    default_f_min = 5.0

    def __init__(
        self,
        model: RobotModel,
        frame: str,
        length: float,
        width: float,
        mu: float = 0.7,
        f_min: float | None = None,
        f_max: float = 5000.0,
        name: str | None = None,
        f_ramp: float | None = None,
    ) -> None:
        """``length``, ``width`` [m] of the sole; the other arguments are :class:`Contact`'s."""
        who = f"contact {name or frame!r}:"
        for arg, val in (("length", length), ("width", width)):
            if LENGTH.problem(val) == "must be a number":
                LENGTH.check(val, f"{who} {arg}")  # raises, naming the argument
        if LENGTH.problem(length) or LENGTH.problem(width):
            raise ConfigurationError(
                f"{who} sole length and width must be {LENGTH.describe()}, got {length} x {width}"
            )
        self.length, self.width = float(length), float(width)
        self.half_length, self.half_width = 0.5 * self.length, 0.5 * self.width
        super().__init__(model, frame, mu, f_min, f_max, name, f_ramp)
        self.mu_yaw = self.mu * min(self.half_length, self.half_width)

    def constraint_matrix(self) -> np.ndarray:
        X, Y, m = self.half_length, self.half_width, self.mu
        myaw = m * min(X, Y)
        #                fx   fy    fz   mx   my   mz
        return np.array(
            [
                [0, 0, -1, 0, 0, 0],
                [0, 0, 1, 0, 0, 0],
                [1, 0, -m, 0, 0, 0],
                [-1, 0, -m, 0, 0, 0],
                [0, 1, -m, 0, 0, 0],
                [0, -1, -m, 0, 0, 0],
                [0, 0, -Y, 1, 0, 0],
                [0, 0, -Y, -1, 0, 0],
                [0, 0, -X, 0, 1, 0],
                [0, 0, -X, 0, -1, 0],
                [0, 0, -myaw, 0, 0, 1],
                [0, 0, -myaw, 0, 0, -1],
            ],
            dtype=float,
        )

    def cop(self, w: np.ndarray) -> np.ndarray:
        """Centre of pressure [m] in the contact frame (x, y), NaN without normal force."""
        fz = w[2]
        if fz <= 1e-9:
            return np.full(2, np.nan)
        return np.array([-w[4] / fz, w[3] / fz])


class PointContact(Contact):
    """A point contact: force only, friction pyramid |f_x|, |f_y| <= mu f_z, s f_min <= f_z <= s f_max.

    The force is in the frame's axes, or with ``world_axes=True`` in world axes (z up, the
    floor's normal, whatever the link's orientation: a quadruped's foot frame turns with its
    shank): L is then the world-aligned Jacobian's linear rows. ``radius`` [m]: a ball foot
    centred at the point (the floor is ``radius`` below it when touching; the simulator's
    geometry and the contact metrics use it); 0 for a point on the floor itself.
    """

    dim = 3

    def __init__(
        self,
        model: RobotModel,
        frame: str,
        mu: float = 0.7,
        f_min: float | None = None,
        f_max: float = 5000.0,
        name: str | None = None,
        f_ramp: float | None = None,
        *,
        world_axes: bool = False,
        radius: float = 0.0,
    ) -> None:
        _RADIUS.check(radius, f"contact {name or frame!r}: radius")
        self.world_axes = bool(world_axes)
        self.floor_height = float(radius)
        super().__init__(model, frame, mu, f_min, f_max, name, f_ramp)

    def generator(self, model: RobotModel) -> np.ndarray:
        """L (3 x nv): the frame's LOCAL linear Jacobian rows, or with ``world_axes`` the
        world-aligned ones (tau_ext = L^T f, f in world axes)."""
        if not self.world_axes:
            return super().generator(model)
        return model.frame(self.frame_id).J[:3]

    def constraint_matrix(self) -> np.ndarray:
        m = self.mu
        return np.array(
            [[0, 0, -1], [0, 0, 1], [1, 0, -m], [-1, 0, -m], [0, 1, -m], [0, -1, -m]], dtype=float
        )
