"""Fair gains: MPTC's impedance and the matched ID gains of a campaign, at the initial state.

An ID task given no ``id_gains`` gets kp = Lambda_k^-1 K, kd = Lambda_k^-1 D at the first state
(:meth:`mptc.laws.IDLaw.match_gains`; Lambda_k^-1 = J_k M^-1 J_k^T). Then, at that state, the
MPTC task's closed-loop error dynamics xddot_err = -Lambda_k^-1 (K x_err + D xdot_err) (eq. 17
without coupling terms) and ID's xddot_err = -(kp x_err + kd xdot_err) (eq. 52) are the same.
:func:`gain_table` writes both down per task, with Lambda_k^-1 computed here from J and M
(not the stack's own), and :func:`check_matched` refuses a campaign whose ID laws
(``controller: id`` or the scenario's own, e.g. a walk's hybrid) are not matched, naming the
task: the check to run before a campaign (``mptc sweep gains CAMPAIGN``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mptc.errors import GainError
from mptc.sweep.campaign import LoadedCampaign, Variant

#: largest relative difference of kp from Lambda^-1 K (and kd from Lambda^-1 D) called matched
MATCH_RTOL = 1e-6


@dataclass(frozen=True)
class TaskGains:
    """One task of one variant at the initial state: its law, MPTC's K and D, the matched
    acceleration gains Lambda^-1 K and Lambda^-1 D, and (ID laws) the kp, kd it runs with."""

    variant: str
    task: str
    law: str  # "mptc" or "id"
    K: np.ndarray
    D: np.ndarray
    Li_K: np.ndarray  # Lambda_k^-1 K [1/s^2]: MPTC's closed-loop stiffness at the first state
    Li_D: np.ndarray  # Lambda_k^-1 D [1/s]
    kp: np.ndarray | None
    kd: np.ndarray | None

    @property
    def mismatch(self) -> float:
        """max(|kp - Lambda^-1 K| / |Lambda^-1 K|, same for kd) (0 for an MPTC law)."""
        if self.kp is None or self.kd is None:
            return 0.0
        return max(_relative(self.kp, self.Li_K), _relative(self.kd, self.Li_D))


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    scale = max(float(np.abs(b).max()), 1e-300)
    return float(np.abs(a - b).max()) / scale


def gain_table(lc: LoadedCampaign, variant: Variant) -> list[TaskGains]:
    """Every task of ``variant``'s scenario of trial 0, its gains at the initial state (the
    ID laws matched as the first tick would: :meth:`mptc.stack.TaskStack.prepare_laws`)."""
    from mptc import backends
    from mptc.laws import IDLaw
    from mptc.scenarios import loader
    from mptc.stack import StackedTerms

    scenario = loader.load(lc.scenario, lc.overrides(variant, lc.sample(0)))[0]
    built = loader.build(scenario, loader.DICT_SOURCE, variant.controller)
    stack, model = built.stack, built.stack.model
    terms = model.update(built.q0, built.v0)
    stack.prepare_laws()
    lay = stack.layout()
    st = StackedTerms(lay, model, terms, 0.0, laws=False, backend=backends.NUMPY)
    Minv_Jt = np.linalg.solve(np.asarray(terms.M), st.J.T)
    out = []
    for (a, b), e in zip(lay.bounds, stack.entries, strict=True):
        Li = st.J[a:b] @ Minv_Jt[:, a:b]  # J_k M^-1 J_k^T, from the model's terms
        law = e.law
        kp, kd = (law.kp, law.kd) if isinstance(law, IDLaw) else (None, None)
        out.append(TaskGains(variant.name, e.task.name, "id" if kp is not None else "mptc",
                             law.K, law.D, Li @ law.K, Li @ law.D, kp, kd))  # fmt: skip
    return out


def check_matched(lc: LoadedCampaign, variants: list[str] | None = None) -> list[TaskGains]:
    """:func:`gain_table` of every variant (or of those named), checked by :func:`verify`."""
    rows = [g for v in pick_variants(lc, variants) for g in gain_table(lc, v)]
    verify(lc.name, rows)
    return rows


def pick_variants(lc: LoadedCampaign, names: list[str] | None) -> list[Variant]:
    """The campaign's variants named in ``names`` (all for None); ConfigurationError naming
    the campaign's variants for an unknown name."""
    from mptc.errors import ConfigurationError

    if not names:
        return list(lc.spec.variants)
    known = {v.name: v for v in lc.spec.variants}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ConfigurationError(
            f"campaign {lc.name!r} has no variant {unknown[0]!r}; its variants: {list(known)}"
        )
    return [known[n] for n in dict.fromkeys(names)]


def verify(campaign: str, rows: list[TaskGains]) -> None:
    """GainError naming the variant and task when an ID law's kp, kd differ from
    Lambda^-1 K, Lambda^-1 D by more than :data:`MATCH_RTOL` (its scenario gives
    ``id_gains``: drop them, ``tasks.<i>.id_gains=null``)."""
    for g in rows:
        if g.mismatch > MATCH_RTOL:
            raise GainError(
                f"campaign {campaign!r}, variant {g.variant!r}, task {g.task!r}: the ID gains "
                f"are not matched to MPTC's impedance at the initial state (kp, kd differ from "
                f"Lambda^-1 K, Lambda^-1 D by {g.mismatch:.3g} relative); the scenario gives "
                "id_gains: drop them (--set tasks.<i>.id_gains=null in the campaign's set) "
                "for a gain-fair comparison"
            )


def _diag(x: np.ndarray | None) -> str:
    if x is None:
        return "-"
    d = np.diag(x)
    return " ".join(f"{v:.4g}" for v in d[:6]) + (" ..." if len(d) > 6 else "")


def format_table(rows: list[TaskGains]) -> str:
    """A markdown table of :func:`gain_table` rows (diagonals; first six entries)."""
    lines = ["| variant | task | law | K | D | Lambda^-1 K | kp | Lambda^-1 D | kd | mismatch |",
             "|---|---|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for g in rows:
        lines.append(
            f"| {g.variant} | {g.task} | {g.law} | {_diag(g.K)} | {_diag(g.D)} | "
            f"{_diag(g.Li_K)} | {_diag(g.kp)} | {_diag(g.Li_D)} | {_diag(g.kd)} | "
            f"{g.mismatch:.1e} |"
        )
    return "\n".join(lines)
