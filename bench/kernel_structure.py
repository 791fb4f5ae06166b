"""The compiled kernel of this tree against an older one, in ONE process, on the same inputs.

Made for the change that took the kernel off SciPy's OpenBLAS (no BLAS binding, no thread
pool: every product in Eigen, single-threaded) and made it use the structure of the task
rows (per block the nonzero columns of J_k, unit selection rows; see _kernel.cpp). Both
modules are loaded into this process:

* ``old``: ``_kernel.cpp`` at ``--old-ref`` (default ``main``), compiled here as
  ``_kernel_old`` with the portable flags of setup.py (``-O3 -DNDEBUG -march=x86-64-v2
  -mtune=generic``) and, when it has ``bind_blas``, bound to SciPy's BLAS as mptc.kernel
  did;
* ``new``: ``mptc._kernel`` as imported (build it first: ``python setup.py build_ext
  --inplace`` with PYTHONPATH=src);
* ``new-v3`` (``--v3``): this tree's ``_kernel.cpp`` compiled with ``-march=x86-64-v3``
  (AVX2 + FMA), to see what a second, dispatched build would gain.

The inputs are recorded from the QP ticks of the Talos stand stack of bench/bench_qp_tick.py
(50 perturbed states). Then, alternating the modules call by call (the order flips every
call): ``stacked_terms`` and ``qp_cost_pwow`` (``--calls`` each, >= 10,000), and the whole
``QPController.compute`` tick with mptc.kernel's functions pointed at one module or the
other (``--ticks``). Printed: p50 / p99 / max [us] per module, the ratio new / old of the
p50s, and the largest relative difference of the outputs (the torques for the tick).

``--beside`` starts a second process running bench/bench_qp_tick.py (``--n 20000 --rounds 1
--q-scale 0.005 --v-scale 0.05``) and measures while it runs; both run without
OPENBLAS_CORETYPE and OPENBLAS_L2_SIZE (the user's environment: they are removed from this
process's environment before SciPy loads, and from the child's). Without ``--beside`` the
machine is whatever it is (the header prints the load average).

    PYTHONPATH=src python bench/kernel_structure.py                 # idle
    PYTHONPATH=src python bench/kernel_structure.py --beside --v3   # with a BLAS neighbour

Compiling needs pybind11 and Eigen headers (``--include DIR`` adds folders; by default the
ones pybind11 and setup.py's eigen_include() find). The compiled modules are cached in
``--cache`` (default /tmp/mptc-kernel-structure), keyed by the source's hash and the flags.
``--variants`` compares the two builds setup.py makes of this tree instead (build them first,
as above): ``portable`` (``mptc._kernel``, x86-64-v2) and ``v3`` (``mptc._kernel_v3``,
x86-64-v3), both imported directly, whatever mptc.kernel chose::

    PYTHONPATH=src python bench/kernel_structure.py --variants

Prints what it measured; asserts nothing.
"""

from __future__ import annotations

import os
import sys

if __name__ == "__main__":  # before numpy / SciPy load OpenBLAS (see the docstring)
    for _var in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE"):
        os.environ.pop(_var, None)

import argparse
import hashlib
import importlib.util
import subprocess
import sysconfig
import time
from pathlib import Path
from types import ModuleType

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
PORTABLE = ["-O3", "-DNDEBUG", "-march=x86-64-v2", "-mtune=generic"]
V3 = ["-O3", "-DNDEBUG", "-march=x86-64-v3", "-mtune=generic"]


def include_dirs(extra: list[str]) -> list[str]:
    out = list(extra)
    try:
        import pybind11

        out.append(pybind11.get_include())
    except ImportError:
        pass
    for entry in sys.path:
        p = Path(entry) / "cmeel.prefix" / "include" / "eigen3"
        if (p / "Eigen" / "Dense").is_file():
            out.append(str(p))
    out += [p for p in ("/usr/include/eigen3", "/usr/local/include/eigen3") if Path(p).is_dir()]
    out.append(sysconfig.get_paths()["include"])
    return out


def build(source: str, name: str, flags: list[str], includes: list[str], cache: Path) -> Path:
    """Compile ``source`` (the text of a _kernel.cpp) as the module ``name``; cached."""
    text = source.replace("PYBIND11_MODULE(_kernel, mod)", f"PYBIND11_MODULE({name}, mod)")
    flags = [*flags, f"-DMPTC_KERNEL_MODULE={name}"]  # the source of this tree reads it
    key = hashlib.sha256((text + " ".join(flags)).encode()).hexdigest()[:16]
    out = cache / key / f"{name}{sysconfig.get_config_var('EXT_SUFFIX')}"
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    src = out.parent / f"{name}.cpp"
    src.write_text(text)
    label = " ".join(flags)
    cmd = [
        os.environ.get("CXX", "g++"), *flags, "-fPIC", "-shared", "-std=c++17",
        "-fvisibility=hidden", f'-DMPTC_KERNEL_FLAGS="{label}"',
        *[f"-I{d}" for d in includes], str(src), "-o", str(out),
    ]  # fmt: skip
    print(f"compiling {name} ({label}) ...", flush=True)
    subprocess.run(cmd, check=True)
    return out


def load(path: Path, name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    if hasattr(mod, "bind_blas"):  # the 0.2 kernel: its products on SciPy's OpenBLAS
        from scipy.linalg import cython_blas

        capi = cython_blas.__pyx_capi__  # type: ignore[attr-defined]
        mod.bind_blas(capi["dgemm"], capi["dsyrk"], capi["dtrsm"])
    return mod


def rel_diff(a: object, b: object) -> float:
    if a is None or b is None:
        return 0.0 if a is b else float("inf")
    if isinstance(a, tuple):
        return max(rel_diff(x, y) for x, y in zip(a, b, strict=True))  # type: ignore[arg-type]
    a, b = np.asarray(a), np.asarray(b)
    return float(np.abs(a - b).max(initial=0.0) / max(1.0, np.abs(b).max(initial=0.0)))


def stats(t: list[float]) -> str:
    x = np.asarray(t) * 1e6
    return f"p50 {np.median(x):8.1f}  p99 {np.percentile(x, 99):8.1f}  max {x.max():9.1f}"


def alternate(fns: dict[str, object], inputs: list[tuple], n: int) -> dict[str, list[float]]:
    """Per-call times of every function, calls alternating (order rotated every call)."""
    names = list(fns)
    out: dict[str, list[float]] = {k: [] for k in names}
    pc = time.perf_counter
    for i in range(n):
        args = inputs[i % len(inputs)]
        for j in range(len(names)):
            k = names[(i + j) % len(names)]
            f = fns[k]
            t0 = pc()
            f(*args)  # type: ignore[operator]
            out[k].append(pc() - t0)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old-ref", default="main", help="git ref of the old _kernel.cpp (main)")
    ap.add_argument("--calls", type=int, default=10000, help="calls per function and module")
    ap.add_argument("--ticks", type=int, default=10000, help="QPController.compute per module")
    ap.add_argument("--beside", action="store_true", help="a second process runs the bench")
    ap.add_argument("--v3", action="store_true", help="also an x86-64-v3 build of this tree")
    ap.add_argument("--variants", action="store_true", help="portable vs v3 of setup.py's build")
    ap.add_argument("--q-scale", type=float, default=0.005, help="tick states (bench_qp_tick)")
    ap.add_argument("--v-scale", type=float, default=0.05, help="tick states (bench_qp_tick)")
    ap.add_argument("--include", action="append", default=[], help="extra include folder")
    ap.add_argument("--cache", type=Path, default=Path("/tmp/mptc-kernel-structure"))
    a = ap.parse_args()

    import mptc
    from mptc import kernel

    print(f"mptc {mptc.__file__}; new kernel: {kernel.status().reason}, "
          f"{kernel.status().build_flags}")  # fmt: skip
    if not kernel.in_use():
        raise SystemExit("the new kernel is not in use (build it; MPTC_KERNEL=0?)")
    includes = include_dirs(a.include)
    mods: dict[str, ModuleType]
    if a.variants:
        import importlib

        mods = {k: importlib.import_module(f"mptc.{m}")
                for k, m in (("portable", "_kernel"), ("v3", "_kernel_v3"))}  # fmt: skip
    else:
        old_src = subprocess.run(
            ["git", "-C", str(ROOT), "show", f"{a.old_ref}:src/mptc/_kernel.cpp"],
            check=True, capture_output=True, text=True,
        ).stdout  # fmt: skip
        mods = {
            "old": load(build(old_src, "_kernel_old", PORTABLE, includes, a.cache), "_kernel_old"),
            "new": kernel._compiled,  # type: ignore[dict-item]
        }
    if a.v3 and not a.variants:
        new_src = (ROOT / "src" / "mptc" / "_kernel.cpp").read_text()
        mods["new-v3"] = load(build(new_src, "_kernel_v3", V3, includes, a.cache), "_kernel_v3")

    from kernel_flags import record_inputs

    calls = record_inputs()
    print(f"recorded {len(calls['stacked_terms'])} stacked_terms and "
          f"{len(calls['qp_cost_pwow'])} qp_cost_pwow inputs (bench_qp_tick states)")  # fmt: skip

    child = None
    if a.beside:
        env = {
            k: v
            for k, v in os.environ.items()
            if k not in ("OPENBLAS_CORETYPE", "OPENBLAS_L2_SIZE")
        }
        cmd = [sys.executable, str(HERE / "bench_qp_tick.py"), "--n", "20000", "--rounds", "1",
               "--q-scale", "0.005", "--v-scale", "0.05"]  # fmt: skip
        child = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        time.sleep(8.0)  # past its set-up and warm-up
        print(f"beside: pid {child.pid} running {' '.join(cmd[1:])}")
    print(f"load average {os.getloadavg()[0]:.2f}; OPENBLAS_CORETYPE / OPENBLAS_L2_SIZE unset; "
          f"modules {', '.join(f'{k}: {m.build_flags()}' for k, m in mods.items())}")  # fmt: skip
    base = next(iter(mods))  # the reference: old, or portable
    try:
        for key in ("stacked_terms", "qp_cost_pwow"):
            inputs = calls[key]
            fns = {k: getattr(m, key) for k, m in mods.items()}
            ref = [fns[base](*x) for x in inputs]
            for k, f in fns.items():
                if k != base:
                    d = max(rel_diff(f(*x), r) for x, r in zip(inputs, ref, strict=True))
                    print(f"{key}: {k} vs {base}, largest relative difference {d:.1e}")
            t = alternate(fns, inputs, a.calls)
            for k in fns:
                p50 = np.median(t[k]) / np.median(t[base])
                print(f"  {key:14s} {k:8s} {stats(t[k])}   [us, {a.calls} calls]  "
                      f"p50 / {base} {p50:.2f}")  # fmt: skip
        tick(mods, a.ticks, a.q_scale, a.v_scale)
    finally:
        if child is not None:
            still = child.poll() is None
            child.terminate()
            child.wait()
            print(f"beside: {'was still running (stopped)' if still else 'had ended early'}")


def tick(mods: dict[str, ModuleType], n: int, q_scale: float, v_scale: float) -> None:
    """QPController.compute with each module as the controller's backend, alternating ticks
    (the modules of the two first entries of ``mods``: old / new, or portable / v3)."""
    from bench_qp_tick import build, states

    from mptc import backends

    class ModuleBackend(backends.CompiledBackend):
        def __init__(self, mod: ModuleType) -> None:
            self.stacked_terms = mod.stacked_terms  # type: ignore[method-assign]
            self.qp_cost = mod.qp_cost  # type: ignore[method-assign]
            self.qp_cost_pwow = mod.qp_cost_pwow  # type: ignore[method-assign]

    model, ctrl = build()
    sts = states(model, q_scale=q_scale, v_scale=v_scale)
    names = list(mods)[:2]
    base = names[0]
    bk = {k: ModuleBackend(mods[k]) for k in names}

    def point(k: str) -> None:
        ctrl.backend = bk[k]

    taus: dict[str, list[np.ndarray]] = {k: [] for k in names}
    for k in names:
        point(k)
        for i, (q, v) in enumerate(sts):
            taus[k].append(np.copy(ctrl.compute(q, v, 1e-3 * i).tau))
    d = max(rel_diff(x, y) for x, y in zip(taus[names[1]], taus[base], strict=True))
    print(f"QPController.compute (--q-scale {q_scale} --v-scale {v_scale}): {names[1]} vs "
          f"{base}, largest relative torque difference {d:.1e}")  # fmt: skip
    for i in range(300):  # warm-up
        point(names[i % 2])
        q, v = sts[i % len(sts)]
        ctrl.compute(q, v, 1e-3 * i)
    t: dict[str, list[float]] = {k: [] for k in names}
    pc = time.perf_counter
    for i in range(n):
        q, v = sts[i % len(sts)]
        for j in range(2):
            k = names[(i + j) % 2]
            point(k)
            t0 = pc()
            ctrl.compute(q, v, 1e-3 * i)
            t[k].append(pc() - t0)
    for k in names:
        p50 = np.median(t[k]) / np.median(t[base])
        print(f"  {'compute':14s} {k:8s} {stats(t[k])}   [us, {n} ticks]  p50 / {base} {p50:.2f}")


if __name__ == "__main__":
    main()
