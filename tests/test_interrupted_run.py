"""Ctrl-C (SIGINT) at several points of `mptc run`: the output folder always holds either a
complete run (the previous one or the new one) or the simulated part of the new one marked
``"interrupted": true``; `mptc compare` refuses everything but complete runs (exit 2)."""

from __future__ import annotations

import itertools
import json
import os
import signal
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from mptc.cli import main
from mptc.run import outputs
from mptc.scenarios import loader
from mptc.sim.pinocchio_sim import PinocchioSimulator

# 0.3 s at dt 1 ms with twin runs for the two decoupling checks (events at 1 s and 2 s are
# moved into the run so that the twins differ)
SHORT = (
    Path(loader.scenario_path("fixed-base-regulation"))
    .read_text()
    .replace("duration: 5.0", "duration: 0.3")
    .replace("at: 1.0, task: A", "at: 0.1, task: A")
    .replace("at: 2.0", "at: 0.2")
    .replace("window: [1.0, 2.0]", "window: [0.1, 0.2]")
    .replace("window: [2.0, 3.0]", "window: [0.2, 0.3]")
)
TICKS = 301  # logged rows of a complete run


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    f = tmp_path / "short.yaml"
    f.write_text(SHORT)
    return f


def _run(scenario: Path, out: Path, *extra: str) -> int:
    return main(["run", str(scenario), "--out", str(out), "--quiet", "--no-plots", *extra])


def _state(out: Path) -> tuple[str, dict | None]:
    """'complete' | 'interrupted' | 'incomplete' and the metrics of the folder."""
    if not (out / "metrics.json").is_file():
        return "incomplete", None
    m = json.loads((out / "metrics.json").read_text())
    with np.load(out / "log.npz") as z:
        assert str(z["run_id"]) == m["run_id"]  # the two files are of one run
        rows = len(z["t"])
    if m["interrupted"]:
        assert rows <= TICKS  # a main run can be complete when a twin was cut
        return "interrupted", m
    assert rows == TICKS
    return "complete", m


def _no_temp_left(out: Path) -> None:
    assert not [p for p in out.parent.iterdir() if ".partial-" in p.name]


def _before_each_step(
    monkeypatch: pytest.MonkeyPatch, act: Callable[[int], None], cls: type = PinocchioSimulator
) -> None:
    """``cls.step`` calls ``act(k)`` before its k-th step (k = 1, 2, ... counted over the
    main run and its twins)."""
    real = cls.step
    calls = itertools.count(1)

    def step(self: object, tau: np.ndarray) -> None:
        act(next(calls))
        real(self, tau)

    monkeypatch.setattr(cls, "step", step)


def _interrupt(*args: object, **kwargs: object) -> None:
    raise KeyboardInterrupt


def _interrupt_step_after(
    monkeypatch: pytest.MonkeyPatch, n: int, cls: type = PinocchioSimulator
) -> None:
    """The simulator's step raises KeyboardInterrupt from its (n+1)-th call on."""

    def act(k: int) -> None:
        if k > n:
            raise KeyboardInterrupt

    _before_each_step(monkeypatch, act, cls)


def _signal_at_step(monkeypatch: pytest.MonkeyPatch, n: int, signum: int) -> None:
    """The process is sent ``signum`` (a real signal) before PinocchioSimulator's n-th step."""

    def act(k: int) -> None:
        if k == n:
            os.kill(os.getpid(), signum)

    _before_each_step(monkeypatch, act)


def _complete_run(scenario: Path, out: Path) -> dict:
    """A complete run of ``scenario`` into ``out``: its metrics."""
    assert _run(scenario, out) == 0
    state, m = _state(out)
    assert state == "complete" and m is not None
    return m


def _signal_while_moving_files_into_place(
    scenario: Path, out: Path, monkeypatch: pytest.MonkeyPatch, signum: int
) -> None:
    """A real ``signum`` during the renames into ``out``: they finish (the new run is
    complete, no temporary folder left), then the command stops with 130."""
    before = _complete_run(scenario, out)
    real = os.replace

    def replace(src: object, dst: object) -> None:
        os.kill(os.getpid(), signum)
        real(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(outputs.os, "replace", replace)
    assert _run(scenario, out) == 130
    monkeypatch.undo()
    state, m = _state(out)
    assert state == "complete" and m is not None and m["run_id"] != before["run_id"]
    _no_temp_left(out)


def test_a_complete_run_is_marked_not_interrupted_and_compares(scenario, tmp_path, capsys):
    out = tmp_path / "out"
    assert _run(scenario, out) == 0
    state, m = _state(out)
    assert state == "complete" and m is not None and m["interrupted"] is False
    _no_temp_left(out)
    assert main(["compare", str(out), "--out", str(tmp_path / "c")]) == 0


@pytest.mark.parametrize("n", [0, 1, 120, 300, 350, 700])
def test_sigint_during_simulation_writes_what_was_simulated(
    scenario, tmp_path, monkeypatch, capsys, n
):
    """n = 0, 1: before the first tick is logged; 120, 300: mid-run and at its last tick;
    350, 700: during the first and second twin run (the main run is complete)."""
    out = tmp_path / "out"
    before = _complete_run(scenario, out)
    _interrupt_step_after(monkeypatch, n)
    assert _run(scenario, out) == 130
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err
    state, m = _state(out)
    assert state == "interrupted" and m is not None
    assert m["run_id"] != before["run_id"]  # the new, partial run replaced the previous
    with np.load(out / "log.npz") as z:
        assert len(z["t"]) == min(n, TICKS)
        assert bool(z["interrupted"])
    _no_temp_left(out)
    # an interrupted run is refused by compare with a clear message, exit 2
    assert main(["compare", str(out)]) == 2
    assert "interrupted run" in capsys.readouterr().err


@pytest.mark.parametrize("where", ["savez", "plots", "metrics"])
def test_sigint_while_writing_keeps_the_previous_run(
    scenario, tmp_path, monkeypatch, capsys, where
):
    out = tmp_path / "out"
    before = _complete_run(scenario, out)
    if where == "savez":
        monkeypatch.setattr(outputs.np, "savez_compressed", _interrupt)
    elif where == "plots":
        monkeypatch.setattr(outputs, "_write_plots", _interrupt)
    else:  # the last file written into the temporary folder
        real = Path.write_text

        def write_text(self: Path, *a: object, **k: object) -> int:
            if self.name == "metrics.json":
                raise KeyboardInterrupt
            return real(self, *a, **k)  # type: ignore[arg-type]

        monkeypatch.setattr(Path, "write_text", write_text)
    extra = () if where != "plots" else ("--controller", "mptc")
    args = ["run", str(scenario), "--out", str(out), "--quiet", *extra]
    if where != "plots":
        args.append("--no-plots")
    assert main(args) == 130
    monkeypatch.undo()
    state, m = _state(out)
    assert state == "complete" and m is not None and m["run_id"] == before["run_id"]
    _no_temp_left(out)
    assert main(["compare", str(out), "--out", str(tmp_path / "c")]) == 0


def test_a_real_sigint_mid_run(scenario, tmp_path, monkeypatch, capsys):
    """SIGINT sent to the process at the 100th step (not a raised KeyboardInterrupt)."""
    _signal_at_step(monkeypatch, 100, signal.SIGINT)
    out = tmp_path / "out"
    assert _run(scenario, out) == 130
    state, m = _state(out)
    assert state == "interrupted" and m is not None and 0 < m["interrupted_at_s"] < 0.15
    _no_temp_left(out)


def test_sigint_while_moving_files_into_place_is_held_until_done(
    scenario, tmp_path, monkeypatch, capsys
):
    """A real SIGINT during the renames: they finish (the new run is complete), then the
    command stops with 130."""
    _signal_while_moving_files_into_place(scenario, tmp_path / "out", monkeypatch, signal.SIGINT)


def test_sigint_into_a_new_folder_leaves_no_folder_or_a_marked_one(
    scenario, tmp_path, monkeypatch, capsys
):
    out = tmp_path / "fresh"
    monkeypatch.setattr(outputs.np, "savez_compressed", _interrupt)
    assert _run(scenario, out) == 130
    assert not out.exists()
    _no_temp_left(out)


@pytest.mark.parametrize(
    "damage",
    ["no_log", "no_metrics", "truncated_log", "garbage_log", "bad_json", "other_run", "empty"],
)
def test_compare_refuses_incomplete_or_damaged_folders(scenario, tmp_path, capsys, damage):
    out = tmp_path / "out"
    assert _run(scenario, out) == 0
    log, met = out / "log.npz", out / "metrics.json"
    if damage == "no_log":
        log.unlink()
    elif damage == "no_metrics":
        met.unlink()
    elif damage == "truncated_log":
        log.write_bytes(log.read_bytes()[: log.stat().st_size // 2])
    elif damage == "garbage_log":
        data = bytearray(log.read_bytes())
        data[200:400] = b"\x00" * 200  # inside the compressed data: a zlib error
        log.write_bytes(bytes(data))
    elif damage == "bad_json":
        met.write_text(met.read_text()[:50])
    elif damage == "other_run":
        m = json.loads(met.read_text())
        m["run_id"] = "0" * 32
        met.write_text(json.dumps(m))
    else:
        met.write_text("")
    capsys.readouterr()
    assert main(["compare", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(out) in err and "Traceback" not in err
    assert any(w in err for w in ("incomplete", "damaged", "different runs", "missing"))


def test_sigint_during_a_push_sweep_writes_the_trials_so_far(tmp_path, monkeypatch, capsys):
    from mptc.sim.mujoco_sim import MujocoSimulator

    _interrupt_step_after(monkeypatch, 70, MujocoSimulator)  # the first trial has 51 ticks
    out = tmp_path / "push"
    sets = ["duration=0.05", "push_test.at=0.01", "push_test.duration=0.01"]
    sets += ["push_test.impulses=[1,2]", "push_test.directions=[[1,0,0]]"]
    args = ["run", "talos-push", "--out", str(out), "--quiet", "--no-plots"]
    assert main(args + [x for s in sets for x in ("--set", s)]) == 130
    m = json.loads((out / "metrics.json").read_text())
    assert m["interrupted"] is True
    assert [t["impulse_Ns"] for t in m["push_trials"]] == [1.0]
    with np.load(out / "log.npz") as z:
        assert str(z["run_id"]) == m["run_id"] and 0 < len(z["t"]) < 51


# ----------------------------------------------------------------------------- SIGTERM
# issue 19 item 8: SIGTERM acted like SIGKILL (nothing kept, not marked interrupted)


@pytest.fixture
def default_sigterm():
    """SIGTERM with its default handler for the test (what `mptc run` starts with), the
    runner's own handler back afterwards."""
    before = signal.signal(signal.SIGTERM, signal.SIG_DFL)
    yield
    signal.signal(signal.SIGTERM, before)


def test_a_real_sigterm_mid_run_keeps_what_was_simulated(
    scenario, tmp_path, monkeypatch, capsys, default_sigterm
):
    _signal_at_step(monkeypatch, 100, signal.SIGTERM)
    out = tmp_path / "out"
    assert _run(scenario, out) == 130
    assert "interrupted" in capsys.readouterr().err
    state, m = _state(out)
    assert state == "interrupted" and m is not None and 0 < m["interrupted_at_s"] < 0.15
    _no_temp_left(out)
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # restored after the run


def test_sigterm_in_run_scenario_raises_run_interrupted_with_the_result(
    scenario, tmp_path, monkeypatch, default_sigterm
):
    import mptc
    from mptc.errors import RunInterrupted

    _signal_at_step(monkeypatch, 50, signal.SIGTERM)
    with pytest.raises(RunInterrupted) as exc:
        mptc.run_scenario(scenario, out=tmp_path / "out", plots=False)
    res = exc.value.result
    assert res.metrics["interrupted"] is True and 0 < len(res.log["t"]) < TICKS  # type: ignore[attr-defined]
    assert _state(tmp_path / "out")[0] == "interrupted"
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_a_users_sigterm_handler_is_left_alone(scenario, tmp_path, monkeypatch):
    import mptc

    seen: list[int] = []
    before = signal.signal(signal.SIGTERM, lambda signum, frame: seen.append(signum))
    try:
        _signal_at_step(monkeypatch, 50, signal.SIGTERM)
        res = mptc.run_scenario(scenario, ["duration=0.1"], plots=False)
        assert res.metrics["interrupted"] is False and seen == [signal.SIGTERM]
    finally:
        signal.signal(signal.SIGTERM, before)


def test_sigterm_while_moving_files_into_place_is_held_until_done(
    scenario, tmp_path, monkeypatch, capsys, default_sigterm
):
    _signal_while_moving_files_into_place(scenario, tmp_path / "out", monkeypatch, signal.SIGTERM)


# ----------------------------------------------------------------------------- left-overs
def _dead_pid() -> int:
    import subprocess
    import sys

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def test_partial_folders_of_dead_writers_are_cleaned_on_the_next_write(scenario, tmp_path):
    """A writer killed with SIGKILL leaves ``.out.partial-*``; the next write into the same
    parent removes those whose writer is dead, and no other."""
    out = tmp_path / "out"
    host = outputs._host_tag()
    dead = tmp_path / f".out.partial-{_dead_pid()}-{host}-0badf00d"
    live = tmp_path / f".out.partial-{os.getpid()}-{host}-0000beef"  # a concurrent writer
    elsewhere = tmp_path / f".out.partial-{_dead_pid()}-{'f' * 8}-12345678"  # another host
    legacy_old, legacy_new = tmp_path / ".out.partial-abc123", tmp_path / ".out.partial-def456"
    other = tmp_path / ".other.partial-1-x-y"  # another folder's
    for d in (dead, live, elsewhere, legacy_old, legacy_new, other):
        d.mkdir()
        (d / "log.npz").write_bytes(b"half")
    day_ago = os.stat(legacy_old).st_mtime - 2 * outputs.STALE_PARTIAL_S
    os.utime(legacy_old, (day_ago, day_ago))
    assert _run(scenario, out) == 0
    left = sorted(p.name for p in tmp_path.iterdir() if p.name.startswith("."))
    assert left == sorted(d.name for d in (live, elsewhere, legacy_new, other))
    assert _state(out)[0] == "complete"


def test_the_partial_folder_names_its_writer(scenario, tmp_path, monkeypatch):
    seen: list[str] = []
    real = outputs._write_files

    def spy(result: object, built: object, tmp: Path, plots: bool) -> None:
        seen.append(tmp.name)
        real(result, built, tmp, plots)  # type: ignore[arg-type]

    monkeypatch.setattr(outputs, "_write_files", spy)
    assert _run(scenario, tmp_path / "out") == 0
    pid, host, _ = seen[0].removeprefix(".out.partial-").split("-")
    assert int(pid) == os.getpid() and host == outputs._host_tag()


@pytest.mark.parametrize("umask", [0o022, 0o002, 0o077])
def test_run_folders_get_the_users_umask(scenario, tmp_path, umask):
    """They were made 0700 whatever the umask (tempfile.mkdtemp renamed into place)."""
    before = os.umask(umask)
    try:
        out = tmp_path / "out"
        assert _run(scenario, out) == 0
    finally:
        os.umask(before)
    assert out.stat().st_mode & 0o777 == 0o777 & ~umask
    assert (out / "metrics.json").stat().st_mode & 0o777 == 0o666 & ~umask


# ----------------------------------------------------------------------------- read back
# issue 19 item 9: load_run accepted a log without t (then compare: KeyError), a 2.4 GB
# zip-bomb array (loaded in full), another run's log when metrics.json had no run_id, and
# "interrupted": "yes"


def _rewrite_log(log: Path, **arrays: np.ndarray | None) -> None:
    """log.npz with ``arrays`` replaced (None: removed)."""
    with np.load(log) as z:
        data = {k: z[k] for k in z.files}
    for k, a in arrays.items():
        if a is None:
            data.pop(k)
        else:
            data[k] = a
    np.savez_compressed(log, **data)


def _bomb(log: Path, key: str, shape: tuple[int, ...]) -> None:
    """Replace member ``key`` by a forged .npy whose header declares ``shape`` (float64)."""
    import io
    import zipfile

    with zipfile.ZipFile(log) as z:
        members = {n: z.read(n) for n in z.namelist() if n != f"{key}.npy"}
    head = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": shape}
    np.lib.format.write_array_header_1_0(head, header)
    with zipfile.ZipFile(log, "w", zipfile.ZIP_DEFLATED) as z:
        for n, b in members.items():
            z.writestr(n, b)
        z.writestr(f"{key}.npy", head.getvalue() + b"\0" * 4096)


def _edit_metrics(met: Path, **values: object) -> None:
    m = json.loads(met.read_text())
    for k, v in values.items():
        if v is None:
            m.pop(k)
        else:
            m[k] = v
    met.write_text(json.dumps(m))


DAMAGE = {
    # what is done to a complete run folder -> the file and the key the error must name
    "no_t": ("log.npz", "'t'"),
    "no_q": ("log.npz", "'q'"),
    "t_not_times": ("log.npz", "'t'"),
    "v_rows_differ": ("log.npz", "'v'"),
    "too_many_rows": ("log.npz", "'t'"),
    "bomb_t": ("log.npz", "'t'"),
    "bomb_table": ("log.npz", "'task_names'"),
    "bomb_wide": ("log.npz", "GiB"),
    "no_run_id": ("metrics.json", "'run_id'"),
    "no_run_id_other_log": ("metrics.json", "'run_id'"),
    "interrupted_yes": ("metrics.json", "'interrupted'"),
    "duration_text": ("metrics.json", "'duration_s'"),
    "duration_negative": ("metrics.json", "'duration_s'"),
    "duration_of_another_run": ("log.npz", "duration_s"),
}


@pytest.mark.parametrize("damage", sorted(DAMAGE))
def test_read_run_refuses_damaged_folders_naming_file_and_key(
    scenario, tmp_path, monkeypatch, capsys, damage
):
    import mptc
    from mptc.errors import ConfigurationError

    out = tmp_path / "out"
    assert _run(scenario, out) == 0
    log, met = out / "log.npz", out / "metrics.json"
    with np.load(log) as z:
        t, v = z["t"], z["v"]
    if damage == "no_t":
        _rewrite_log(log, t=None)
    elif damage == "no_q":
        _rewrite_log(log, q=None)
    elif damage == "t_not_times":
        _rewrite_log(log, t=np.array(["a"] * len(t)))
    elif damage == "v_rows_differ":
        _rewrite_log(log, v=v[:-3])
    elif damage == "too_many_rows":  # ten times the rows 0.3 s at 1 ms allow
        _rewrite_log(log, t=np.linspace(0.0, 0.3, 10 * TICKS))
    elif damage == "bomb_t":  # 2.4 GB declared: refused from the header, nothing allocated
        _bomb(log, "t", (300_000_000,))
    elif damage == "bomb_table":
        _bomb(log, "task_names", (300_000_000,))
    elif damage == "bomb_wide":
        _bomb(log, "q", (TICKS, 10**9))
    elif damage == "no_run_id":
        _edit_metrics(met, run_id=None)
    elif damage == "no_run_id_other_log":  # another run's log beside metrics without run_id
        other = tmp_path / "other"
        assert _run(scenario, other, "--set", "tasks.0.K=10") == 0
        log.write_bytes((other / "log.npz").read_bytes())
        _edit_metrics(met, run_id=None)
    elif damage == "interrupted_yes":
        _edit_metrics(met, interrupted="yes")
    elif damage == "duration_text":
        _edit_metrics(met, duration_s="0.3")
    elif damage == "duration_negative":
        _edit_metrics(met, duration_s=-1.0)
    else:
        _edit_metrics(met, duration_s=0.2)
    if damage.startswith("bomb"):
        real = np.load

        def load(file: object, *a: object, **k: object) -> object:
            assert Path(str(file)).name != "log.npz", "log.npz loaded before its headers"
            return real(file, *a, **k)  # type: ignore[arg-type]

        monkeypatch.setattr(np, "load", load)
    file, key = DAMAGE[damage]
    with pytest.raises(ConfigurationError) as exc:
        mptc.load_run(out)
    assert f"{out / file}" in str(exc.value) and key in str(exc.value), str(exc.value)
    assert "run the scenario again" in str(exc.value)
    capsys.readouterr()
    assert main(["compare", str(out)]) == 2
    err = capsys.readouterr().err
    assert file in err and key in err and "Traceback" not in err


@pytest.mark.parametrize("folder", [None, 3, 1.5, ["runs/a"], b"runs/a"])
def test_load_run_of_a_non_path_is_a_typed_error(folder):
    import mptc
    from mptc.errors import ConfigurationError

    with pytest.raises(ConfigurationError, match="a run folder is a path"):
        mptc.load_run(folder)  # type: ignore[arg-type]


def test_a_complete_folder_records_the_rates_that_bound_its_arrays(scenario, tmp_path):
    import mptc

    out = tmp_path / "out"
    assert _run(scenario, out) == 0
    m = mptc.load_run(out).metrics
    assert m["dt_s"] == pytest.approx(0.001) and m["log_dt_s"] == pytest.approx(0.001)
