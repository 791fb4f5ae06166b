"""A run as a rerun recording (``.rrd``): the robot in 3-D, targets, CoM, DCM, contact forces
and the Lyapunov curves on one ``time`` timeline.

Why rerun: one file that opens in rerun's desktop viewer (``rerun FILE.rrd``), in a browser
(``rerun --web-viewer FILE.rrd``, also from a headless machine: open the printed address) or
in a notebook, with the 3-D scene and the time-series curves side by side on one timeline
scrubbed together; and the file reads back from Python (:func:`read_recording`), so tests
and scripts can check what it holds. It needs the ``view`` extra:
``pip install "mptc[view]"`` (rerun-sdk, ~185 MB).

Entities (positions in the world, metres; the scene's z axis up):

=============================  ==========================================================
``world/robot/<shape>``        the robot's shapes (:mod:`mptc.view.geometry`): a static
                               mesh or primitive and its placement per tick (Transform3D);
                               ``world/robot/skeleton`` (lines between joint origins)
                               when no shape could be read
``world/targets/<task>``       each Cartesian task's target pose (log ``cartesian_target``;
                               Transform3D, a point, and axes for orientation rows)
``world/frames/<task>``        the task frame's pose at the tick (``cartesian_pose``)
``world/com``, ``world/com_ref``  centre of mass (log ``com``, else from q), its reference
``world/dcm``, ``world/dcm_ref``  DCM (log ``dcm``; floating base otherwise c + sqrt(c_z/g) cdot)
``world/contacts/<contact>``   the contact frame (Transform3D at ``contact_pos``) with the
                               measured force as an arrow in its axes,
                               vector = ``FORCE_SCALE`` * ``wrench_meas[:, k, :3]`` [m per N];
                               ``.../commanded``: ``wrench_cmd`` the same way
``lyapunov/<key>``             V [J], Vdot, Vdot_cmd, Vdot_des [W] (Scalars)
``task_error/<task>``          the log's ``task_error`` of each task
=============================  ==========================================================
"""

from __future__ import annotations

import os
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from mptc.errors import ConfigurationError
from mptc.model import RobotModel
from mptc.view.geometry import RobotGeometry, Shape, robot_geometry
from mptc.view.scene import FORCE_SCALE, cartesian_tasks, dcm, pose_rotations

if TYPE_CHECKING:
    from mptc.scenarios.spec import RunSpec

TIMELINE = "time"
#: opacity (0-255) of the robot's shapes: the CoM, targets and force arrows inside it show
ROBOT_ALPHA = 110
LYAPUNOV_KEYS = ("V", "Vdot", "Vdot_cmd", "Vdot_des")
COLOURS = {
    "target": (230, 40, 200),
    "frame": (40, 200, 230),
    "com": (40, 200, 60),
    "com_ref": (150, 240, 150),
    "dcm": (250, 140, 20),
    "dcm_ref": (250, 210, 150),
    "force": (240, 60, 40),
    "force_cmd": (60, 90, 240),
}


def _rerun() -> Any:
    from mptc.extras import needs

    with needs("view"):  # MissingExtraError naming the extra
        import rerun as rr
    return rr


def check_path(path: str | Path) -> Path:
    """The recording's path, refused unless it ends in .rrd; rerun must be installed."""
    p = Path(path)
    if p.suffix.lower() != ".rrd":
        raise ConfigurationError(f"the recording file must end in .rrd, got {p}")
    if p.exists() and p.is_dir():
        raise ConfigurationError(f"--record {p} is a folder; give a file ending in .rrd")
    _rerun()
    return p


def entity_name(name: str) -> str:
    """A task, contact or shape name as one entity path part (no '/', spaces or quotes)."""
    return re.sub(r"[^A-Za-z0-9_.-]", "_", name) or "_"


def _rgba(c: tuple[int, ...]) -> list[int]:
    return [*c[:3], c[3] if len(c) > 3 else 255]


def _static_shape(rr: Any, s: Shape) -> Any:
    rgba = [*_rgba(s.rgba)[:3], ROBOT_ALPHA]  # see-through: markers inside the robot show
    if s.kind == "mesh":
        return rr.Mesh3D(
            vertex_positions=s.vertices, triangle_indices=s.triangles, albedo_factor=rgba
        )
    if s.kind == "box":
        return rr.Boxes3D(half_sizes=[s.size], colors=[rgba], fill_mode="solid")
    if s.kind == "sphere":
        return rr.Ellipsoids3D(half_sizes=[[s.size[0]] * 3], colors=[rgba], fill_mode="solid")
    r, h = float(s.size[0]), float(s.size[1])
    if s.kind == "cylinder":
        return rr.Cylinders3D(lengths=[2 * h], radii=[r], colors=[rgba], fill_mode="solid")
    # capsule: rerun's starts at its origin and goes +z; ours is centred
    return rr.Capsules3D(lengths=[2 * h], radii=[r], translations=[[0, 0, -h]], colors=[rgba])


def _send(rec: Any, path: str, times: Any, columns: Any) -> None:
    rec.send_columns(path, indexes=[times], columns=columns)


def _transforms(rr: Any, pos: np.ndarray, rot: np.ndarray) -> Any:
    return rr.Transform3D.columns(translation=pos, mat3x3=rot)


def write_recording(
    path: str | Path,
    model: RobotModel,
    log: dict[str, np.ndarray],
    *,
    cartesian: list[tuple[str, bool]] | None = None,
    task_names: list[str] | None = None,
    contacts: list[tuple[str, str]] | None = None,
    dcm_b: float | None = None,
    floor: bool | None = None,
    name: str = "mptc run",
    geometry: RobotGeometry | None = None,
) -> Path:
    """Write the rerun recording of a logged run (one time point per row of ``log["t"]``).

    ``log``: a run's log (``mptc.run.run(...).log`` or ``read_run(DIR)[1]``; ``t`` and ``q``
    needed, every other key drawn when present, see the module table); ``cartesian``: (name,
    has orientation rows) of the ``cartesian_target`` / ``cartesian_pose`` columns, in their
    order (default: ``log["cartesian_task_names"]`` of a run folder, axes drawn for all);
    ``task_names``: the names of the ``task_error`` columns (default: ``log["task_names"]``); ``contacts``: (name, frame) of the ``wrench_*`` / ``contact_pos``
    columns, in their order; ``dcm_b``: the walking plan's DCM time constant [s]; ``floor``:
    draw the floor z = 0 (default: for a floating base). Written atomically (a ``.partial``
    file renamed into place). Returns the path."""
    rr = _rerun()
    out = check_path(path)
    t = np.asarray(log.get("t", ()), dtype=float)
    if "q" not in log or t.ndim != 1 or len(t) == 0 or len(log["q"]) != len(t):
        raise ConfigurationError(
            "a recording needs a log with at least one row of 't' and 'q' (the run logged none)"
        )
    q = np.asarray(log["q"], dtype=float)
    if task_names is None and "task_names" in log:
        task_names = [str(n) for n in log["task_names"]]
    geometry = geometry if geometry is not None else robot_geometry(model)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    rec = rr.RecordingStream("mptc", recording_id=str(log.get("run_id", "")) or None)
    rec.save(str(tmp))
    try:
        rec.send_recording_name(name)
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        times = rr.TimeColumn(TIMELINE, duration=t)
        _robot(rec, rr, geometry, q, t, times)
        if floor if floor is not None else model.floating_base:
            rec.log(
                "world/floor",
                rr.Boxes3D(
                    centers=[[0, 0, -0.005]],
                    half_sizes=[[1.5, 1.5, 0.005]],
                    colors=[[90, 90, 100, 255]],
                    fill_mode="solid",
                ),
                static=True,
            )
        _points(rec, rr, model, log, q, times, dcm_b)
        if cartesian is None and "cartesian_task_names" in log:
            cartesian = [(str(n), True) for n in log["cartesian_task_names"]]
        _targets(rec, rr, log, cartesian or [], times)
        _contacts(rec, rr, model, log, contacts or [], q, times)
        for key in LYAPUNOV_KEYS:
            if key in log:
                _send(rec, f"lyapunov/{key}", times, rr.Scalars.columns(scalars=log[key]))
        errors = log.get("task_error")
        if errors is not None and task_names:
            for k, tname in enumerate(task_names):
                col = rr.Scalars.columns(scalars=np.asarray(errors)[:, k])
                _send(rec, f"task_error/{entity_name(tname)}", times, col)
        rec.send_blueprint(_layout(model, geometry, q[0], bool(task_names)), make_active=False)
        rec.flush()
    except BaseException:
        rec.disconnect()
        tmp.unlink(missing_ok=True)  # no half-written file left behind
        raise
    rec.disconnect()
    os.replace(tmp, out)
    return out


def _layout(model: RobotModel, geometry: RobotGeometry, q0: np.ndarray, errors: bool) -> Any:
    """The viewer's layout: the 3-D scene (looking at the robot from the front left, as the
    videos do) beside the Lyapunov curves and the task errors."""
    import rerun.blueprint as rrb

    placed = geometry.placements(q0) if geometry.shapes else []
    points = np.array([p for p, _ in placed]) if placed else geometry.skeleton(q0).reshape(-1, 3)
    centre = 0.5 * (points.min(axis=0) + points.max(axis=0))
    size = float(np.ptp(points, axis=0).max()) if len(points) > 1 else 1.0
    eye = centre + max(size, 0.5) * np.array([1.25, -1.25, 0.4])
    curves = [rrb.TimeSeriesView(origin="lyapunov", name="Lyapunov V [J], rates [W]")]
    if errors:
        curves.append(rrb.TimeSeriesView(origin="task_error", name="task errors"))
    scene = rrb.Spatial3DView(
        origin="world",
        name=model.name,
        eye_controls=rrb.EyeControls3D(position=eye, look_target=centre, eye_up=[0, 0, 1]),
    )
    return rrb.Blueprint(
        rrb.Horizontal(scene, rrb.Vertical(*curves), column_shares=[3, 2]), collapse_panels=True
    )


def _robot(
    rec: Any, rr: Any, geometry: RobotGeometry, q: np.ndarray, t: np.ndarray, times: Any
) -> None:
    if not geometry.shapes:  # skeleton: one line per joint, per tick
        for ti, qi in zip(t, q, strict=True):
            rec.set_time(TIMELINE, duration=float(ti))
            rec.log("world/robot/skeleton", rr.LineStrips3D(geometry.skeleton(qi), radii=0.01))
        rec.reset_time()
        if geometry.note:
            rec.log("world/robot/note", rr.TextDocument(geometry.note), static=True)
        return
    place = [geometry.placements(qi) for qi in q]
    used: set[str] = set()
    for k, s in enumerate(geometry.shapes):
        ent = entity_name(s.name)
        while ent in used:
            ent += "_"
        used.add(ent)
        path = f"world/robot/{ent}"
        rec.log(path, _static_shape(rr, s), static=True)
        pos = np.array([p[k][0] for p in place])
        rot = np.array([p[k][1] for p in place])
        _send(rec, path, times, _transforms(rr, pos, rot))


def _points(
    rec: Any,
    rr: Any,
    model: RobotModel,
    log: dict,
    q: np.ndarray,
    times: Any,
    dcm_b: float | None,
) -> None:
    com = log.get("com")
    com_vel = None
    if com is None or "dcm" not in log:  # from the state: CoM and its velocity
        import pinocchio as pin

        data = model.model.createData()
        v = np.asarray(log.get("v", np.zeros((len(q), model.nv))), dtype=float)
        cv = [
            (pin.centerOfMass(model.model, data, qi, vi).copy(), data.vcom[0].copy())
            for qi, vi in zip(q, v, strict=True)
        ]
        if com is None:
            com = np.array([c for c, _ in cv])
        com_vel = np.array([w for _, w in cv])
    series = {"com": com, "com_ref": log.get("com_ref"), "dcm_ref": log.get("dcm_ref")}
    if "dcm" in log:
        series["dcm"] = log["dcm"]
    elif model.floating_base and com_vel is not None:
        series["dcm"] = np.array([dcm(c, w, dcm_b) for c, w in zip(com, com_vel, strict=True)])
    for key, pts in series.items():
        if pts is None:
            continue
        rec.log(
            f"world/{key}",
            rr.Points3D.from_fields(radii=0.035, colors=[_rgba(COLOURS[key])]),
            static=True,
        )
        _send(rec, f"world/{key}", times, rr.Points3D.columns(positions=np.asarray(pts)))


def _frame_rotations(model: RobotModel, q: np.ndarray, frame: str) -> np.ndarray:
    """(N, 3, 3) world rotations of ``frame`` at each configuration of ``q``."""
    import pinocchio as pin

    data, fid = model.model.createData(), model.frame_id(frame)
    rot = []
    for qi in q:
        pin.framesForwardKinematics(model.model, data, qi)
        rot.append(data.oMf[fid].rotation.copy())
    return np.array(rot)


def _targets(rec: Any, rr: Any, log: dict, cartesian: list[tuple[str, bool]], times: Any) -> None:
    if not cartesian or "cartesian_target" not in log:
        return
    for k, (task, has_orientation) in enumerate(cartesian):
        ent = entity_name(task)
        for kind, key in (("targets", "cartesian_target"), ("frames", "cartesian_pose")):
            poses = np.asarray(log[key])[:, k]
            path = f"world/{kind}/{ent}"
            colour = _rgba(COLOURS["target" if kind == "targets" else "frame"])
            rec.log(path, rr.Points3D([[0, 0, 0]], radii=0.03, colors=[colour]), static=True)
            if has_orientation:
                rec.log(path, rr.TransformAxes3D(0.1), static=True)
            _send(rec, path, times, _transforms(rr, poses[:, :3], pose_rotations(poses)))


def _contacts(
    rec: Any,
    rr: Any,
    model: RobotModel,
    log: dict,
    contacts: list[tuple[str, str]],
    q: np.ndarray,
    times: Any,
) -> None:
    if "wrench_meas" not in log:
        return
    for k, (cname, frame) in enumerate(contacts):
        path = f"world/contacts/{entity_name(cname)}"
        rot = _frame_rotations(model, q, frame)
        _send(rec, path, times, _transforms(rr, np.asarray(log["contact_pos"])[:, k], rot))
        zero = np.zeros((len(q), 3))
        for sub, key, colour in (
            ("", "wrench_meas", "force"),
            ("/commanded", "wrench_cmd", "force_cmd"),
        ):
            if key not in log:
                continue
            vec = FORCE_SCALE * np.asarray(log[key])[:, k, :3]
            ent = path + sub
            rec.log(
                ent,
                rr.Arrows3D.from_fields(radii=0.015, colors=[_rgba(COLOURS[colour])]),
                static=True,
            )
            _send(rec, ent, times, rr.Arrows3D.columns(origins=zero, vectors=vec))


class RunRecorder:
    """Records a run for rerun: made before the run (a bad path or a missing rerun fail
    before anything is simulated, the robot's shapes are read once), :meth:`close` writes
    the file from the run's log. Made by ``mptc.run.run(..., record=FILE)`` and
    ``mptc run SCENARIO --record FILE.rrd``."""

    def __init__(self, built: RunSpec, path: str | Path) -> None:
        self.path = check_path(path)
        self.built = built
        self.geometry = robot_geometry(built.model)  # read (and warned about) before the run

    def close(self, log: dict[str, np.ndarray]) -> Path:
        b = self.built
        contacts = [(c.name, c.frame) for c in getattr(b.controller, "contacts", [])]
        walk = getattr(b, "walk", None)
        cartesian = [
            (t.name, bool({"rx", "ry", "rz"} & set(t.axes))) for t in cartesian_tasks(b.stack)
        ]
        return write_recording(
            self.path,
            b.model,
            log,
            cartesian=cartesian,
            task_names=[e.task.name for e in b.stack.entries],
            contacts=contacts,
            dcm_b=walk.plan.b if walk is not None else None,
            name=f"{b.settings.name} ({b.controller_kind}, {b.weighting})",
            geometry=self.geometry,
        )


def read_recording(path: str | Path) -> dict[str, dict[str, Any]]:
    """What a recording holds, per entity path (without the leading '/'): ``{component:
    list of one array per time point}`` with ``"time"`` the time points [s] (sorted), and
    ``"static"``: ``{component: array}`` for what is logged once (meshes, colours).
    Components are named as rerun names them (``"Points3D:positions"``,
    ``"Transform3D:translation"``, ``"Arrows3D:vectors"``, ``"Scalars:scalars"``, ...);
    rerun stores positions as float32. Uses rerun's chunk reader (``rerun.chunk.RrdReader``)."""
    _rerun()
    try:
        from rerun.chunk import RrdReader
    except ImportError:
        raise ConfigurationError(
            "reading a recording back needs a rerun-sdk with rerun.chunk.RrdReader: "
            "pip install -U rerun-sdk"
        ) from None
    out: dict[str, dict[str, Any]] = {}
    for chunk in RrdReader(str(path)).stream():
        ent = chunk.entity_path.lstrip("/")
        batch = chunk.to_record_batch()
        entry = out.setdefault(ent, {"static": {}})
        names = [n for n in batch.schema.names if not n.startswith("rerun.controls")]
        if chunk.is_static:
            for n in names:
                entry["static"][n] = _values(batch.column(n))[-1]
            continue
        if TIMELINE not in chunk.timeline_names:
            continue
        import pyarrow as pa

        seconds = (1e-9 * np.asarray(batch.column(TIMELINE).cast(pa.int64()))).tolist()
        rows = entry.setdefault("_rows", {})
        timelines = set(chunk.timeline_names)  # rerun's own log_time, log_tick besides ours
        columns = {n: _values(batch.column(n)) for n in names if n not in timelines}
        for i, ts in enumerate(seconds):  # chunks of one entity at one time point: one row
            rows.setdefault(ts, {}).update({n: col[i] for n, col in columns.items()})
    for entry in out.values():
        rows = entry.pop("_rows", {})
        if rows:
            order = sorted(rows)
            entry["time"] = np.array(order)
            for comp in {c for r in rows.values() for c in r}:
                entry[comp] = [rows[ts].get(comp) for ts in order]
    return out


def _values(column: Any) -> list[Any]:
    """One numpy array (or None) per row of an arrow list column."""
    return [None if v is None else np.array(v) for v in column.to_pylist()]


__all__ = ["write_recording", "read_recording", "RunRecorder", "check_path", "entity_name"]
