"""Per-stack constants of the stacked tick: row blocks, law groups, weights, kernel gains.

Built by :meth:`mptc.stack.TaskStack.layout` and rebuilt when the stack's entries change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from mptc.laws import Law, LawRows, block_gain
from mptc.taskspace import _cholesky_groups, block_index
from mptc.weighting import MatrixWeighting

if TYPE_CHECKING:
    from mptc.stack import StackedTerms, StackEntry, TaskStack


class LawGroup:
    """The rows of all tasks whose laws share one class (vectorised law evaluation)."""

    def __init__(
        self,
        cls: type[Law] | None,
        ks: list[int],
        entries: tuple[StackEntry, ...],
        bounds: list[tuple[int, int]],
        n: int,
    ) -> None:
        self.cls = cls
        self.laws = [entries[k].law for k in ks]
        idx = np.concatenate([np.arange(*bounds[k]) for k in ks])
        self.all_rows = idx.shape[0] == n
        #: rows of the stack (all rows: a slice, no copies)
        self.rows: slice | np.ndarray = slice(None) if self.all_rows else idx
        self.ix = None if self.all_rows else np.ix_(idx, idx)
        self.bounds: list[tuple[int, int]] = []
        a = 0
        for k in ks:
            d = bounds[k][1] - bounds[k][0]
            self.bounds.append((a, a + d))
            a += d
        self._gains: dict[str, np.ndarray] = {}

    @property
    def law_class(self) -> type[Law]:
        assert self.cls is not None  # only the impedance group has none
        return self.cls

    def gain(self, name: str) -> np.ndarray:
        """Block diagonal of gain ``name`` over the group's laws (cached: the layout is
        rebuilt when a gain is assigned)."""
        G = self._gains.get(name)
        if G is None:
            G = self._gains[name] = block_gain(self.laws, name)
            G.setflags(write=False)
        return G

    def law_rows(self, st: StackedTerms) -> LawRows:
        """The group's :class:`~mptc.laws.LawRows` at tick ``st``."""
        r, ts = self.rows, st.ts
        Mk, Li = (ts.Mk, ts.Li) if self.ix is None else (ts.Mk[self.ix], ts.Li[self.ix])
        return LawRows(
            self.laws, self.bounds, st.x_err[r], st.xd_err[r], st.xdd_ref[r], ts.T_tau_g[r],
            ts.Qv[r], ts.coriolis_accel[r], Mk, Li, self.gain,
        )  # fmt: skip


class StackLayout:
    """Per-stack constants: row blocks, law groups, weights, the kernel's packed gains.

    Rebuilt whenever an entry, its task, law, a law's gain arrays (by identity) or weight
    changes (checked every tick, ~1 us).
    """

    def __init__(self, stack: TaskStack) -> None:
        self.entries = entries = tuple(stack.entries)
        self.key = [(e, e.task, e.law, e.law.gain_version, e.weight) for e in entries]
        self.weighting = stack.weighting_object
        dims = [e.task.dim for e in entries]
        self.n = n = sum(dims)
        if isinstance(self.weighting, MatrixWeighting):
            self.weighting.check_size(n)
        self.bounds: list[tuple[int, int]] = []
        a = 0
        for d in dims:
            self.bounds.append((a, a + d))
            a += d
        m = len(entries)
        mask = np.zeros((n, n))
        psi_mask = np.zeros((n, n))
        S = np.zeros((n, m))  # row -> task indicator: per-task sums as one product
        for k, ((a, b), e) in enumerate(zip(self.bounds, entries, strict=True)):
            mask[a:b, a:b] = 1.0
            psi_mask[a:b, a:b] = e.weight
            S[a:b, k] = 1.0
        self.mask, self.psi_mask, self.S = mask, psi_mask, S
        self.sizes = dims
        self.block_index = block_index(self.bounds)  # the kernel's packing of Li and Mk
        self.groups_chol = _cholesky_groups(self.bounds)  # Cholesky groups (numpy path)
        self.psi = np.array([e.weight for e in entries])
        self.psi_rows = S.dot(self.psi)  # psi_k on task k's rows
        self.zeros = np.zeros(n)
        classes: dict[type[Law], list[int]] = {}
        for k, e in enumerate(entries):
            classes.setdefault(type(e.law), []).append(k)
        self.law_groups = [LawGroup(c, ks, entries, self.bounds, n) for c, ks in classes.items()]
        #: every law's force is eq. (17) with its impedance: f_passive is f_des
        self.all_passive = all(g.cls is not None and g.cls.passive for g in self.law_groups)
        #: law groups the kernel does not evaluate (no compiled form): numpy on both paths
        self.uncompiled = [g for g in self.law_groups if g.law_class.compiled_form is None]
        #: all rows with their laws' impedance (K, D): eq. (17) for the Lyapunov monitor
        self.impedance = LawGroup(None, list(range(m)), entries, self.bounds, n)
        self._packed: tuple[np.ndarray, np.ndarray] | None = None
        #: True once every law has seen a state (TaskStack.prepare_laws)
        self.prepared = False
        for arr in (mask, psi_mask, S, self.psi, self.psi_rows, self.zeros, self.block_index):
            arr.setflags(write=False)

    @property
    def K(self) -> np.ndarray:
        """Block-diagonal impedance stiffness of all rows (eq. 13)."""
        return self.impedance.gain("K")

    @property
    def D(self) -> np.ndarray:
        """Block-diagonal impedance damping of all rows (eq. 13)."""
        return self.impedance.gain("D")

    def kernel_gains(self) -> tuple[np.ndarray, np.ndarray]:
        """(gains, pmask) of the compiled kernel (mptc._kernel.stacked_terms): per block the
        row-major [A_k | B_k] of its law's :meth:`~mptc.laws.Law.compiled_gains`, packed, and
        1 on rows of the "force" form (C_k xd acts), 0 elsewhere; zeros for a law without a
        compiled form (its rows are recomputed by the law)."""
        hit = self._packed
        if hit is not None:  # the layout is rebuilt when a gain is assigned
            return hit
        laws = [e.law for e in self.entries]
        parts, pmask = [], np.zeros(self.n)
        for (a, b), law in zip(self.bounds, laws, strict=True):
            if law.compiled_form is None:
                parts.append(np.zeros(2 * (b - a) ** 2))
                continue
            A, B = law.compiled_gains()
            parts.append(np.hstack((A, B)).ravel())
            pmask[a:b] = 1.0 if law.compiled_form == "force" else 0.0
        packed = np.concatenate(parts) if parts else np.zeros(0)
        packed.setflags(write=False)
        pmask.setflags(write=False)
        self._packed = (packed, pmask)
        return packed, pmask

    def matches(self, stack: TaskStack) -> bool:
        entries = stack.entries
        key = self.key
        if len(entries) != len(key) or stack.weighting_object is not self.weighting:
            return False
        for e, k in zip(entries, key):  # noqa: B905 (same lengths, checked above)
            law = e.law
            if (
                e is not k[0]
                or e.task is not k[1]
                or law is not k[2]
                or law.gain_version != k[3]
                or e.weight != k[4]
            ):
                return False
        return True
