"""The Panda hand + posture stack with MPTCLaw vs IDLaw and PWOW vs identity weighting.

Shows: mptc.with_law(stack, "mptc" | "id") keeps each task's impedance and weight and swaps
the law; TaskStack(weighting="pwow" | "identity") changes how the conflicting tasks are
traded off. One figure (hand error and V = result.lyapunov.V over time) and a small table.

Run:  python examples/02_compare_laws_and_weightings.py [--duration 2.0] \
          [--out examples_out/compare.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from mptc import (  # noqa: E402
    CartesianTask,
    Controller,
    MPTCLaw,
    PostureTask,
    TaskStack,
    robots,
    with_law,
)
from mptc.errors import SolverError  # noqa: E402
from mptc.references import MinimumJerk  # noqa: E402


def simulate(model, law: str, weighting: str, duration: float, dt: float) -> dict:
    hand = CartesianTask(model, "panda_hand", axes=["x", "y", "z"])
    p0 = hand.position(0.0)[0]
    goal = p0 + np.array([0.0, 0.10, 0.0])
    hand.set_reference(MinimumJerk(p0, goal, 0.0, 1.0))
    stack = TaskStack(model, weighting=weighting)
    stack.add(hand, MPTCLaw(K=800, D=80))
    stack.add(PostureTask(model), MPTCLaw(K=20, D=4), weight=0.1)
    ctrl = Controller(with_law(stack, law))
    pm, data = model.model, model.model.createData()
    q, v = model.q_reference.copy(), np.zeros(model.nv)
    n = int(round(duration / dt))
    t, err, V = np.arange(n) * dt, np.full(n, np.nan), np.full(n, np.nan)
    diverged_at = None
    with np.errstate(all="ignore"):
        for i in range(n):
            try:
                res = ctrl.compute(q, v, t[i])
            except SolverError:  # non-finite torques: this combination diverged
                diverged_at = float(t[i])
                break
            err[i] = np.linalg.norm(goal - model.frame(hand.frame_id).placement.translation)
            V[i] = res.lyapunov.V
            if not (err[i] < 0.5 and np.isfinite(V[i])):  # hand 50 cm off: call it diverged
                diverged_at, err[i], V[i] = float(t[i]), np.nan, np.nan
                break
            v = v + dt * pin.aba(pm, data, q, v, res.tau)
            q = pin.integrate(pm, q, dt * v)
    return {"t": t, "err": err, "V": V, "diverged_at": diverged_at}


def run(duration: float = 2.0, dt: float = 1e-3, out: str = "examples_out/compare.png") -> dict:
    model = robots.load("panda")
    runs = {
        (law, w): simulate(model, law, w, duration, dt)
        for law in ("mptc", "id")
        for w in ("pwow", "identity")
    }
    fig, (ax1, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for (law, w), r in runs.items():
        ax1.plot(r["t"], 1e3 * r["err"], label=f"{law} / {w}")
        ax2.plot(r["t"], r["V"], label=f"{law} / {w}")
    ax2.set_yscale("log")
    ax1.set_ylabel("hand error to goal [mm]")
    ax2.set_ylabel("V [J]")
    ax2.set_xlabel("t [s]")
    ax1.legend()
    fig.tight_layout()
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    table = {
        f"{law}/{w}": {
            "final_error_m": float(r["err"][-1]),
            "final_V": float(r["V"][-1]),
            "max_V": float(np.nanmax(r["V"])),
            "diverged_at": r["diverged_at"],
            # largest rise of V per tick once the reference is at rest (t >= 1 s)
            "max_V_rise_after_1s": float(np.nanmax(np.diff(r["V"][r["t"] >= 1.0]), initial=0.0)),
        }
        for (law, w), r in runs.items()
    }
    return {"table": table, "figure": str(out)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=2.0, help="[s]")
    p.add_argument("--dt", type=float, default=1e-3, help="[s]")
    p.add_argument("--out", default="examples_out/compare.png", help="figure path")
    a = p.parse_args(argv)
    r = run(a.duration, a.dt, a.out)
    print(
        f"{'law / weighting':<16} {'final error [mm]':>17} {'final V [J]':>12} "
        f"{'max V [J]':>10}  diverged"
    )
    for k, row in r["table"].items():
        div = "-" if row["diverged_at"] is None else f"at {row['diverged_at']:.3f} s"
        print(
            f"{k:<16} {row['final_error_m'] * 1e3:>17.3f} {row['final_V']:>12.3e} "
            f"{row['max_V']:>10.3e}  {div}"
        )
    print(f"figure: {r['figure']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
