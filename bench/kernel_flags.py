"""The compiled kernel built with the portable default flags against ``-march=native``.

Builds ``mptc._kernel`` twice from this source tree, each in its own temporary copy (so no
build folder is shared): the default (``-march=x86-64-v2 -mtune=generic`` on x86-64) and
``MPTC_NATIVE_KERNEL=1`` (``-march=native``), loads both modules into this process, records
the kernel's inputs over the QP ticks of the Talos stand stack (``bench_qp_tick.build``, 50
perturbed states), and times both variants' ``stacked_terms`` and ``qp_cost_pwow`` on the
same inputs, alternating variants round by round (the order flips every round). Prints per
variant and call the median [us] over all samples, the native / portable ratio, the largest
difference of their outputs, and how many AVX-512 instructions each module holds.

    python bench/kernel_flags.py                 # 2 builds (~1 min each), 5 rounds x 2000 calls
    python bench/kernel_flags.py --rounds 9 --n 5000
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path
from types import ModuleType

import numpy as np
from _timing import calibration_ms

ROOT = Path(__file__).resolve().parents[1]
VARIANTS = {"portable": {}, "native": {"MPTC_NATIVE_KERNEL": "1"}}
AVX512 = re.compile(r"%zmm\d|%k[0-7]\b")


def build_variant(name: str, env_extra: dict[str, str], work: Path) -> Path:
    """Build the wheel from a fresh copy of the tree; return the path of its _kernel module."""
    src = work / f"src-{name}"
    shutil.copytree(ROOT / "src", src / "src", ignore=shutil.ignore_patterns("*.so", "__pycache__"))
    for f in ("setup.py", "pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(ROOT / f, src / f)
    out = work / f"wheel-{name}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("MPTC_")} | env_extra
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(out), str(src)]
    subprocess.run(cmd, check=True, env=env)
    wheel = next(out.glob("mptc-*.whl"))
    dest = work / name
    with zipfile.ZipFile(wheel) as z:
        member = next(m for m in z.namelist() if re.fullmatch(r"mptc/_kernel\..*\.so", m))
        z.extract(member, dest)
    return dest / member


def load_variant(name: str, path: Path) -> ModuleType:
    """Import the module at ``path`` as ``<name>._kernel`` (its init function is PyInit__kernel)."""
    spec = importlib.util.spec_from_file_location(f"kernel_{name}._kernel", path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def record_inputs() -> dict[str, list[tuple]]:
    """The arguments of every kernel call over the QP ticks of the Talos stand stack."""
    from bench_qp_tick import build, states

    calls: dict[str, list[tuple]] = {"stacked_terms": [], "qp_cost_pwow": []}
    model, ctrl = build()
    backend = ctrl.backend  # the compiled backend: its functions are bound attributes
    originals = {k: getattr(backend, k) for k in calls}
    assert backend.name == "compiled", "the compiled kernel of this tree is not in use"

    def recorder(key: str):
        def call(*args):
            calls[key].append(tuple(np.copy(a) if isinstance(a, np.ndarray) else a for a in args))
            return originals[key](*args)

        return call

    for key in calls:
        setattr(backend, key, recorder(key))
    try:
        for i, (q, v) in enumerate(states(model)):
            ctrl.compute(q, v, t=1e-3 * i)
    finally:
        for key, fn in originals.items():
            setattr(backend, key, fn)
    return calls


def time_calls(fn, inputs: list[tuple], n: int) -> np.ndarray:
    """Per-call times [us] of ``n`` calls visiting the recorded inputs in turn."""
    out = np.empty(n)
    for i in range(n):
        args = inputs[i % len(inputs)]
        t0 = time.perf_counter()
        fn(*args)
        out[i] = time.perf_counter() - t0
    return out * 1e6


def max_difference(a: object, b: object) -> float:
    if a is None or b is None:
        return 0.0 if a is b else float("inf")
    if isinstance(a, tuple):
        return max(max_difference(x, y) for x, y in zip(a, b, strict=True))  # type: ignore[arg-type]
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b)), initial=0.0))


def avx512_count(path: Path) -> int | str:
    objdump = shutil.which("objdump")
    if objdump is None:
        return "objdump not found"
    asm = subprocess.run([objdump, "-d", str(path)], capture_output=True, text=True, check=True)
    return sum(1 for line in asm.stdout.splitlines() if AVX512.search(line))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=2000, help="calls per variant, call and round")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args()
    print(f"{platform.processor() or platform.machine()}, Python {platform.python_version()}")
    with tempfile.TemporaryDirectory(prefix="mptc-kernel-flags-") as tmp:
        mods = {}
        for name, env in VARIANTS.items():
            path = build_variant(name, env, Path(tmp))
            mods[name] = load_variant(name, path)
            print(f"{name}: {mods[name].build_flags()}; AVX-512 instructions: {avx512_count(path)}")
        calls = record_inputs()
        print(f"recorded {len(calls['stacked_terms'])} stacked_terms and "
              f"{len(calls['qp_cost_pwow'])} qp_cost_pwow calls (Talos stand QP ticks)")  # fmt: skip
        for key, inputs in calls.items():
            diff = max(
                max_difference(getattr(mods["native"], key)(*a), getattr(mods["portable"], key)(*a))
                for a in inputs
            )
            samples: dict[str, list[np.ndarray]] = {name: [] for name in mods}
            for r in range(args.rounds):
                order = list(mods) if r % 2 == 0 else list(mods)[::-1]
                for name in order:
                    fn = getattr(mods[name], key)
                    time_calls(fn, inputs, min(200, args.n))  # warm-up
                    samples[name].append(time_calls(fn, inputs, args.n))
            med = {name: float(np.median(np.concatenate(s))) for name, s in samples.items()}
            rounds = {name: [float(np.median(x)) for x in s] for name, s in samples.items()}
            ratio = med["native"] / med["portable"]
            print(f"{key}: portable {med['portable']:.2f} us, native {med['native']:.2f} us, "
                  f"native / portable {ratio:.3f} (round medians portable "
                  f"{', '.join(f'{x:.2f}' for x in rounds['portable'])}; native "
                  f"{', '.join(f'{x:.2f}' for x in rounds['native'])}); "
                  f"max output difference {diff:.1e}")  # fmt: skip
    print(f"calibration loop: {calibration_ms():.1f} ms")


if __name__ == "__main__":
    main()
