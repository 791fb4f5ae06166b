"""mptc's Talos QP tick against TSID's Talos balance tick, in alternating rounds.

TSID from PyPI cannot be imported beside ``pin`` 4.x (it crashes on first use), so TSID runs
in a venv of its own (``--venv``, default /tmp/mptc-tsid-venv), made once and reused, in two
pip steps under the constraints C = pin 3.9.0, libpinocchio 3.9.0, cmeel-boost 1.89.0,
cmeel-urdfdom 4.0.1, cmeel-tinyxml2 10.0.0:

    python -m venv VENV
    VENV/bin/pip install -c C pin==3.9.0 cmeel-urdfdom==4.0.1 cmeel-urdfdom-headers \
        cmeel-eigen example-robot-data-loaders threadpoolctl
    PIP_CONSTRAINT=C CMEEL_RUN_TESTS=OFF CMEEL_JOBS=2 VENV/bin/pip install --no-cache-dir \
        tsid==1.9.0 libtsid==1.9.0

Why so: the ``tsid`` 1.9.0 wheel (Python bindings) is on the index, its C++ library
``libtsid`` 1.9.0 only as source, which pip builds (~10 min on 2 cores, cmeel's tests off).
The ``tsid`` wheel links ``libpinocchio_*.so.3``, boost 1.89 and ``liburdfdom_*.so.4.0``, so
the venv needs pin 3.9.0 (the last 3.x; it wants cmeel-boost 1.89) and cmeel-urdfdom 4.0.1
(pip would pick 6.0.0, whose libraries the wheel cannot load), which links tinyxml2 10
(pip would pick 11). ``libtsid`` must be built against those same libraries: its build
finds the venv's Pinocchio, which needs Eigen, the urdfdom headers and eiquadprog in the venv
too (step 1), and the constraints reach pip's isolated build environment through
PIP_CONSTRAINT. ``--no-cache-dir`` keeps pip from reusing a libtsid wheel built earlier
against other libraries. ``tsid`` 1.10.0 wants cmeel-boost 1.90, which
pin 3.9.0 does not take. The pip log stays in VENV/pip-install.log.

TSID tick (as TSID's ``exercizes/tsid_biped.py`` / ``talos_conf.py``): ``RobotWrapper`` of the
same ``talos_reduced.urdf`` mptc loads, ``InverseDynamicsFormulationAccForce``, a
``TaskComEquality`` (kp 10, w 1), a ``TaskJointPosture`` (TSID's Talos gain vector, kp 1,
w 0.1), two ``Contact6d`` on ``left_sole_link`` / ``right_sole_link`` (4 corner points of
mptc's 0.18 x 0.11 m sole, mu 0.3, f in [5, 1000] N, rigid, force regularisation 1e-5), and
``SolverHQuadProgFast`` (eiquadprog-fast); references at the reference posture. One tick =
``computeProblemData(t, q, v)`` + ``solver.solve`` + ``getActuatorForces``: 62 QP variables
(dv 38, forces 24), 18 equality rows (12 contact, 6 base dynamics), 34 inequality rows
(printed as "sizes"). TSID has no torque bounds here;
mptc's tick has them (simple bounds of its QP).

mptc tick: ``bench_qp_tick.py``'s Talos stack (CoM, angular momentum, torso, posture, two
6-D feet, two surface contacts; daqp), ``QPController.compute``.

States: 50 fixed-seed near-standing states q = integrate(q_reference, 0.005 N(0,1)),
v = 0.05 N(0,1), made here and handed to the TSID process in a file, so both tick at the
same (q, v). Rounds alternate (TSID, mptc, TSID, ...; ``--rounds`` each, ``--n`` ticks a
round after a warm-up); printed: p50 / p99 / max of each round, the ratios mptc/TSID per
round and over all ticks. Both processes run without OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE
and print their BLAS pools. ``--load``: the same rounds again beside a second mptc process
(``_timing.Load``).

    python bench/tsid_compare.py                      # 5 + 5 rounds x 2000 ticks, idle
    python bench/tsid_compare.py --load               # idle, then under load
    python bench/tsid_compare.py --n 500 --rounds 2   # a short check
    python bench/tsid_compare.py --blas-threads 1     # mptc's BLAS pools at one thread
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DEFAULT_VENV = "/tmp/mptc-tsid-venv"
#: what the venv gets (module docstring): pip's constraints, step 1, step 2
TSID_CONSTRAINTS = ["pin==3.9.0", "libpinocchio==3.9.0", "cmeel-boost==1.89.0",
                    "cmeel-urdfdom==4.0.1", "cmeel-tinyxml2==10.0.0"]  # fmt: skip
TSID_STEP1 = ["pin==3.9.0", "cmeel-urdfdom==4.0.1", "cmeel-urdfdom-headers", "cmeel-eigen",
              "eiquadprog", "example-robot-data-loaders", "threadpoolctl"]  # fmt: skip
TSID_STEP2 = ["tsid==1.9.0", "libtsid==1.9.0"]
SOLE = (0.18, 0.11)  # as bench_qp_tick.SOLE
#: TSID's talos_conf.py posture gains (32 joints of talos_reduced)
TALOS_POSTURE_GAINS = [10.0, 5.0, 5.0, 1.0, 1.0, 10.0, 10.0, 5.0, 5.0, 1.0, 1.0, 10.0,
                       5000.0, 5000.0, 500.0, 1000.0, 10.0, 10.0, 10.0, 10.0, 100.0, 50.0,
                       50.0, 100.0, 10.0, 10.0, 10.0, 10.0, 100.0, 50.0, 100.0, 100.0]  # fmt: skip


# ======================================================================= TSID side
def _tsid_worker(states_file: str, urdf: str, srdf_dir: str) -> int:
    """In the TSID venv: build the TSID tick, then answer ``run N OUT`` lines on stdin by
    timing N ticks into the .npy file OUT (``done FAILURES``); ``quit`` ends it."""
    import pinocchio as pin
    import tsid

    d = np.load(states_file)
    qs, vs, q_ref = d["q"], d["v"], d["q_ref"]
    robot = tsid.RobotWrapper(urdf, [srdf_dir], pin.JointModelFreeFlyer(), False)
    model = robot.model()
    v0 = np.zeros(robot.nv)
    form = tsid.InverseDynamicsFormulationAccForce("tsid", robot, False)
    form.computeProblemData(0.0, q_ref, v0)
    data = form.data()
    lx, ly = SOLE[0] / 2, SOLE[1] / 2
    points = np.zeros((3, 4))
    points[0, :] = [-lx, -lx, lx, lx]
    points[1, :] = [-ly, ly, -ly, ly]
    normal = np.array([0.0, 0.0, 1.0])
    contacts = []
    for side in ("left", "right"):
        frame = f"{side}_sole_link"
        c = tsid.Contact6d(f"contact_{side}", robot, frame, points, normal, 0.3, 5.0, 1000.0)
        c.setKp(10.0 * np.ones(6))
        c.setKd(2.0 * np.sqrt(10.0) * np.ones(6))
        c.setReference(robot.framePosition(data, model.getFrameId(frame)))
        form.addRigidContact(c, 1e-5)
        contacts.append(c)
    com = tsid.TaskComEquality("task-com", robot)
    com.setKp(10.0 * np.ones(3))
    com.setKd(2.0 * np.sqrt(10.0) * np.ones(3))
    form.addMotionTask(com, 1.0, 1, 0.0)
    posture = tsid.TaskJointPosture("task-posture", robot)
    gains = np.array(TALOS_POSTURE_GAINS[: robot.na] + [10.0] * max(0, robot.na - 32))
    posture.setKp(1.0 * gains)
    posture.setKd(2.0 * np.sqrt(gains))
    form.addMotionTask(posture, 0.1, 1, 0.0)
    com_traj = tsid.TrajectoryEuclidianConstant("traj_com", robot.com(data))
    com.setReference(com_traj.computeNext())
    post_traj = tsid.TrajectoryEuclidianConstant("traj_joint", q_ref[7:].copy())
    posture.setReference(post_traj.computeNext())
    solver = tsid.SolverHQuadProgFast("qp solver")
    solver.resize(form.nVar, form.nEq, form.nIn)
    sizes = f"nVar {form.nVar} nEq {form.nEq} nIn {form.nIn}"
    try:
        sys.path.insert(0, str(HERE))
        from _timing import blas_report

        blas = blas_report(import_scipy=False)
    except Exception as exc:  # noqa: BLE001
        blas = f"(no BLAS report: {exc})"
    from importlib.metadata import version

    print(f"ready pin {pin.__version__} tsid {version('tsid')} libtsid {version('libtsid')} "
          f"sizes {sizes} | {blas}", flush=True)  # fmt: skip
    pc = time.perf_counter
    k = len(qs)

    def tick(i: int) -> int:
        hqp = form.computeProblemData(1e-3 * i, qs[i % k], vs[i % k])
        sol = solver.solve(hqp)
        form.getActuatorForces(sol)
        return sol.status != 0

    for i in range(300):
        tick(i)
    for line in sys.stdin:
        cmd = line.split()
        if not cmd or cmd[0] == "quit":
            break
        n, out = int(cmd[1]), cmd[2]
        ts = np.empty(n)
        fails = 0
        for i in range(n):
            t0 = pc()
            hqp = form.computeProblemData(1e-3 * i, qs[i % k], vs[i % k])
            sol = solver.solve(hqp)
            form.getActuatorForces(sol)
            ts[i] = pc() - t0
            fails += sol.status != 0
        np.save(out, ts * 1e6)
        print(f"done {fails}", flush=True)
    return 0


# ======================================================================= venv
def venv_python(venv: Path) -> Path:
    return venv / "bin" / "python"


def venv_ok(venv: Path) -> bool:
    py = venv_python(venv)
    if not py.is_file():
        return False
    r = subprocess.run([str(py), "-c", "import tsid, pinocchio"], capture_output=True)
    return r.returncode == 0


def ensure_venv(venv: Path, env: dict[str, str]) -> None:
    """Make the TSID venv (module docstring) unless it works already; SystemExit(3) with
    pip's last lines when it cannot be made."""
    if venv_ok(venv):
        return
    print(f"making the TSID venv {venv} (once; libtsid builds from source: ~10 min) ...",
          flush=True)  # fmt: skip
    if not venv_python(venv).is_file():
        subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    cons = venv / "constraints.txt"
    cons.write_text("\n".join(TSID_CONSTRAINTS) + "\n")
    benv = dict(env, CMEEL_RUN_TESTS="OFF", CMEEL_JOBS=str(os.cpu_count() or 2))
    benv["PIP_CONSTRAINT"] = str(cons)
    pip = [str(venv_python(venv)), "-m", "pip", "install"]
    log = venv / "pip-install.log"
    with open(log, "w") as fh:
        for cmd in ([*pip, *TSID_STEP1], [*pip, "--no-cache-dir", *TSID_STEP2]):
            fh.write("$ " + " ".join(cmd) + "\n")
            fh.flush()
            r = subprocess.run(cmd, env=benv, stdout=fh, stderr=subprocess.STDOUT)
            if r.returncode != 0:
                break
    if r.returncode != 0 or not venv_ok(venv):
        err = subprocess.run(
            [str(venv_python(venv)), "-c", "import tsid, pinocchio"], capture_output=True,
            text=True,
        ).stderr.strip().splitlines()[-1:]  # fmt: skip
        tail = "".join(log.read_text(errors="replace").splitlines(True)[-30:])
        print(f"the TSID venv could not be made (pip exit {r.returncode}; import: {err}); "
              f"log {log}:\n{tail}")  # fmt: skip
        raise SystemExit(3)
    print("TSID venv ready", flush=True)


class TsidProcess:
    """The TSID worker in the venv, kept alive across rounds."""

    def __init__(self, venv: Path, states_file: str, urdf: str, srdf_dir: str, env) -> None:
        self.proc = subprocess.Popen(
            [str(venv_python(venv)), str(Path(__file__).resolve()), "--tsid-worker",
             states_file, urdf, srdf_dir],
            env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
        )  # fmt: skip
        line = self._read()
        if not line.startswith("ready"):
            self.close()
            raise SystemExit(f"the TSID process did not start: {line!r}")
        self.info = line[len("ready ") :]

    def _read(self) -> str:
        assert self.proc.stdout is not None
        return self.proc.stdout.readline().strip()

    def round(self, n: int, out: str) -> tuple[np.ndarray, int]:
        assert self.proc.stdin is not None
        self.proc.stdin.write(f"run {n} {out}\n")
        self.proc.stdin.flush()
        line = self._read()
        if not line.startswith("done"):
            raise SystemExit(f"the TSID process failed: {line!r}")
        return np.load(out), int(line.split()[1])

    def close(self) -> None:
        p = self.proc
        if p.poll() is None:
            try:
                assert p.stdin is not None
                p.stdin.write("quit\n")
                p.stdin.close()
                p.wait(10)
            except (BrokenPipeError, subprocess.TimeoutExpired, OSError):
                p.kill()
                p.wait()


# ======================================================================= comparison
def make_states(model, n: int = 50, seed: int = 7, q_scale: float = 0.005, v_scale: float = 0.05):
    from bench_qp_tick import states

    return states(model, n, seed, q_scale, v_scale)


def compare(a, tsid: TsidProcess, ctrl, sts, tmp: str) -> list[dict]:
    from _timing import summary
    from bench_qp_tick import run_ticks

    run_ticks(ctrl, sts, 300)
    rounds = []
    for r in range(a.rounds):
        ts_t, fail_t = tsid.round(a.n, os.path.join(tmp, f"tsid{r}.npy"))
        ts_m, ok_m = run_ticks(ctrl, sts, a.n)
        rounds.append({
            "tsid": summary([ts_t]), "mptc": summary([ts_m]), "tsid_samples": ts_t,
            "mptc_samples": ts_m, "tsid_fail": fail_t, "mptc_fail": a.n - ok_m,
        })  # fmt: skip
    return rounds


def print_rounds(kind: str, rounds: list[dict]) -> dict:
    from _timing import summary

    print(f"\n[{kind}] per round [us per tick]        TSID p50/p99/max        "
          "mptc p50/p99/max     mptc/TSID p50  p99")  # fmt: skip
    for i, r in enumerate(rounds):
        t, m = r["tsid"], r["mptc"]
        print(
            f"  round {i + 1}: {t['p50']:8.1f} {t['p99']:8.1f} {t['max']:9.1f}   "
            f"{m['p50']:8.1f} {m['p99']:8.1f} {m['max']:9.1f}   "
            f"{m['p50'] / t['p50']:6.2f} {m['p99'] / t['p99']:6.2f}"
        )
    t = summary([r["tsid_samples"] for r in rounds])
    m = summary([r["mptc_samples"] for r in rounds])
    ratios = [r["mptc"]["p50"] / r["tsid"]["p50"] for r in rounds]
    print(
        f"  all:     {t['p50']:8.1f} {t['p99']:8.1f} {t['max']:9.1f}   "
        f"{m['p50']:8.1f} {m['p99']:8.1f} {m['max']:9.1f}   "
        f"{m['p50'] / t['p50']:6.2f} {m['p99'] / t['p99']:6.2f}   "
        f"(per-round p50 ratio: median {np.median(ratios):.2f}, "
        f"range {min(ratios):.2f}-{max(ratios):.2f})"
    )
    fails = sum(r["tsid_fail"] for r in rounds), sum(r["mptc_fail"] for r in rounds)
    print(f"  ticks not solved: TSID {fails[0]}, mptc {fails[1]} of {t['n']} each")
    return {"tsid": t, "mptc": m, "ratio_p50": m["p50"] / t["p50"]}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--n", type=int, default=2000, help="ticks per round (default 2000)")
    p.add_argument("--rounds", type=int, default=5, help="rounds of each (default 5)")
    p.add_argument("--venv", default=DEFAULT_VENV, help=f"TSID venv (default {DEFAULT_VENV})")
    p.add_argument("--load", action="store_true", help="idle, then beside a second process")
    p.add_argument("--keep-env", action="store_true", help="keep OPENBLAS_CORETYPE/_L2_SIZE")
    p.add_argument(
        "--blas-threads", type=int, default=None,
        help="limit mptc's BLAS pools to N threads while timing (threadpoolctl; default: not)",
    )  # fmt: skip
    a = p.parse_args(argv)
    sys.path.insert(0, str(HERE))
    from _timing import Load, blas_limit, clean_env, header, reexec_clean

    reexec_clean(a.keep_env)
    env = os.environ.copy() if a.keep_env else clean_env()
    env.pop("PYTHONPATH", None)  # the venv must not see this environment's mptc / pin
    env.pop("MPTC_BENCH_CLEAN_ENV", None)
    venv = Path(a.venv)
    ensure_venv(venv, env)
    header(argv)
    from bench_qp_tick import build

    from mptc import robots

    model, ctrl = build("daqp")
    sts = make_states(model)
    urdf = robots.robots_dir() / "talos_data/robots/talos_reduced.urdf"
    with tempfile.TemporaryDirectory(prefix="mptc-tsid-") as tmp:
        sf = os.path.join(tmp, "states.npz")
        np.savez(sf, q=np.array([s[0] for s in sts]), v=np.array([s[1] for s in sts]),
                 q_ref=model.q_reference)  # fmt: skip
        tsid = TsidProcess(venv, sf, str(urdf), str(robots.robots_dir()), env)
        try:
            print(f"TSID process: {tsid.info}")
            print(f"mptc: nv {model.nv}, rows {ctrl.stack.dim}, n_u {ctrl.qp.n_u} (daqp); "
                  f"{a.rounds} x {a.n} ticks each, alternating; states q_scale 0.005, "
                  "v_scale 0.05")  # fmt: skip
            if a.blas_threads:
                print(f"mptc's BLAS pools limited to {a.blas_threads} thread(s) while timing")
            with blas_limit(a.blas_threads):
                out = {"idle": print_rounds("idle", compare(a, tsid, ctrl, sts, tmp))}
                if a.load:
                    with Load() as ld:
                        print(f"\nload: {ld.description}")
                        out["loaded"] = print_rounds("loaded", compare(a, tsid, ctrl, sts, tmp))
        finally:
            tsid.close()
    print("\nsummary (ratio = mptc p50 / TSID p50 over all ticks): " + ", ".join(
        f"{k} {v['ratio_p50']:.2f}" for k, v in out.items()))  # fmt: skip
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--tsid-worker":
        raise SystemExit(_tsid_worker(*sys.argv[2:]))
    raise SystemExit(main())
