// mptc._kernel: the dense linear algebra of one control tick, compiled (C++, pybind11, Eigen).
//
// Each function is the counterpart of a numpy code path that stays in the package as the
// reference (and as the fallback when this module is not built):
//
//   stacked_terms  -- stages 2 and 3 of mptc.stack.StackedTerms: the task-space terms of
//                     mptc.taskspace.stacked_task_space and the forces of the laws with a
//                     compiled_form (mptc.laws: MPTC eq. 17, ID eq. 52), all rows at once;
//   qp_cost        -- the cost of the QP of eq. (50), mptc.weighting.Weighting.qp_cost;
//   qp_cost_pwow   -- the same cost for the default PWOW weighting, from a factorisation
//                     that needs neither T nor W (far fewer flops).
//
// Why compiled: at Talos size (53 task rows, nv = 38) these are ~30 numpy calls of a few
// microseconds each, dominated by per-call overhead and by dense products with
// block-diagonal matrices. Here each task block is handled on its own, with no call
// overhead, and the PWOW cost is formed from a Cholesky factor instead of T^T W T. The
// numbers agree with the numpy path to round-off (tests/test_kernel.py).
//
// Who does what. Every product, factorisation and solve is done here, by Eigen (fixed-size
// code for the 3- and 6-row task blocks, dynamic-size otherwise) or by short loops over
// rows; the module calls no BLAS and starts no thread. (Up to 0.2 it sent its larger
// products to SciPy's OpenBLAS; that pool starts a thread per core, and beside a second
// process that also runs BLAS threads the tick went from ~0.2 ms to several ms. A control
// tick must not depend on a thread pool it does not own.) Single-threaded Eigen is slower
// than OpenBLAS per flop, so the kernel does fewer flops instead, by using the structure the
// task rows have:
//
//   * Per task block k, each tick, one pass over its rows of J (and of Jdot) finds the
//     columns where the block has a nonzero entry (its support S_k) and whether every row
//     is a unit selection row (one entry, = 1.0: PostureTask, JointTask). That pass is
//     exact for any J a task writes (dense rows, arbitrary values, zero rows, NaN counts as
//     nonzero), so nothing about a task's structure is assumed or declared.
//   * J_k M^-1 = J_k[:, S_k] M^-1[S_k, :]: rows of M^-1 for a selection block (a copy),
//     d x |S_k| x nv for a sparse block (a foot: 12 of 38 columns), the plain product for a
//     dense one (CoM). Li_k = J_k M^-1 J_k^T likewise on S_k only (for a selection block
//     the submatrix M^-1[sel, sel]).
//   * The Coriolis action y_k = J_k M^-1 C z_k - Jdot_k z_k (z_k = T_k^T xd_k) is formed
//     block by block (the 0.2 kernel formed the n x m product P and kept its block
//     diagonal), Jdot_k on its own support (a posture's Jdot is zero).
//   * qp_cost_pwow: J M^-1 L^T on the support of the contact generators L, the triangular
//     solves by rows (forward substitution, row-major friendly), H = 2 B^T B as a
//     symmetric rank update (lower triangle only, mirrored).
//   * qp_cost: T U with U's unit selection columns (the actuated joints, S^T) copied and
//     the rest (L^T) on its row support; W split into its diagonal blocks (found from its
//     zero pattern, exact for any W) and only the lower triangle of
//     T_u^T (W + W^T) T_u formed, which is H + H^T of the numpy path.
//
// Arrays are row-major (numpy's C order) and are not copied on the way in.
//
// Two builds of this one source (setup.py): mptc._kernel for the portable baseline
// (x86-64-v2) and, on x86-64, mptc._kernel_v3 (-march=x86-64-v3: AVX2, FMA; no AVX-512),
// which mptc.kernel loads when cpu_features() below says the CPU and OS support it.

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdint>
#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>
#include <utility>

namespace py = pybind11;

using RMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec = Eigen::VectorXd;
using CMat = Eigen::Ref<const RMat>;
using CVec = Eigen::Ref<const Vec>;
using Index = Eigen::Index;

// ------------------------------------------------------------------ row structure
// The structure of a block of rows R (d x nc): the ascending columns where some row has a
// nonzero entry, and whether every row is a unit selection row (exactly one nonzero entry,
// equal to 1.0), with that entry's column per row. Exact for any values: NaN and Inf count
// as nonzero (they then propagate as in the dense product), -0.0 as zero (it adds nothing).
struct Support {
  std::vector<Index> cols;
  std::vector<Index> sel;
  bool selection = false;
  bool dense = false;  // cols holds every column
};

template <class Rows>
void find_support(const Rows& R, Support& s, std::vector<double>& acc) {
  const Index d = R.rows(), nc = R.cols();
  acc.assign(static_cast<size_t>(nc), 0.0);
  double* __restrict col = acc.data();
  s.cols.clear();
  s.sel.assign(static_cast<size_t>(d), -1);
  bool selection = d > 0;
  for (Index i = 0; i < d; ++i) {
    // this pass runs on every row of J and Jdot each tick, so it is written to vectorise
    // (64-bit lanes, no branches): per column the sum of |x| (zero exactly when every entry
    // is, no cancellation: NaN and Inf stay nonzero), per row the count of nonzero entries,
    // of entries equal to 1.0 and the sum of the nonzero entries' columns (the column of a
    // row's only nonzero entry)
    const double* __restrict r = R.data() + i * R.outerStride();
    int64_t count = 0, ones = 0, col_sum = 0;
    for (Index c = 0; c < nc; ++c) {
      const double x = r[c];
      const int64_t nz = x != 0.0;
      col[c] += std::fabs(x);
      count += nz;
      ones += x == 1.0;
      col_sum += nz * c;
    }
    if (count == 1 && ones == 1)
      s.sel[i] = col_sum;
    else
      selection = false;
  }
  for (Index c = 0; c < nc; ++c)
    if (col[c] != 0.0) s.cols.push_back(c);
  // a selection block has distinct columns (T_k's identity columns need it; a repeated
  // column makes Li_k singular anyway)
  s.selection = selection && static_cast<Index>(s.cols.size()) == d;
  s.dense = static_cast<Index>(s.cols.size()) == nc;
}

// Rows a..a+D of a matrix expression: a fixed-size block for D > 0, a dynamic one otherwise.
template <int D, class M>
auto rows_of(M& m, Index a, Index d) {
  if constexpr (D == Eigen::Dynamic) {
    return m.middleRows(a, d);
  } else {
    (void)d;
    return m.template middleRows<D>(a);
  }
}

// out = R Minv for rows R with support s (R is zero outside s.cols): a copy of rows of Minv
// for a selection block, the plain product for a dense one, else the sum over the support
// of R(:, c) Minv(c, :) (row-major axpys of length nv).
template <class Rows, class Out>
void rows_times(const Rows& R, const Support& s, const CMat& Minv, Out&& out) {
  const Index d = R.rows();
  if (s.selection) {
    for (Index i = 0; i < d; ++i) out.row(i) = Minv.row(s.sel[i]);
  } else if (s.dense) {
    if constexpr (std::decay_t<Out>::RowsAtCompileTime == Eigen::Dynamic)
      out.noalias() = R * Minv;
    else  // coefficient-based, vectorised along the rows of Minv (no GEMM packing)
      out.noalias() = R.lazyProduct(Minv);
  } else {
    out.setZero();
    for (const Index c : s.cols) {
      const auto m = Minv.row(c);
      for (Index i = 0; i < d; ++i) {
        const double r = R(i, c);
        if (r != 0.0) out.row(i) += r * m;
      }
    }
  }
}

// ------------------------------------------------------------------ task blocks
// Task block k (rows a..a+d, support s): JMinv_k = J_k M^-1, Li_k = J_k M^-1 J_k^T, its
// Cholesky factor Lc_k, M_k = Li_k^-1 (eq. 9) and T_k = M_k J_k M^-1 (eq. 12); false when
// Li_k is not positive definite or fails the conditioning test
// trace(Li_k) trace(M_k) eps_rel < 1 (as mptc.linalg.damped_spd_inverse). D is the block
// size for fixed-size Eigen code (small blocks), or Eigen::Dynamic.
template <int D, class JRows>
bool task_block(Index a, Index d, const JRows& J, const Support& s, const CMat& Minv,
                RMat& JMinv, double* Li, double* Mk, double* Lc, RMat& T, double eps_rel) {
  const auto Jk = rows_of<D>(J, a, d);
  auto JMk = rows_of<D>(JMinv, a, d);
  rows_times(Jk, s, Minv, JMk);
  using Small = Eigen::Matrix<double, D, D>;
  Small factor(d, d);  // Li_k, then its Cholesky factor in place
  if (s.selection) {
    for (Index i = 0; i < d; ++i)
      for (Index j = 0; j < d; ++j) factor(i, j) = JMk(i, s.sel[j]);
  } else if (s.dense) {
    if constexpr (D == Eigen::Dynamic)
      factor.noalias() = JMk * Jk.transpose();
    else
      factor.noalias() = JMk.lazyProduct(Jk.transpose());
  } else {
    const Index ns = static_cast<Index>(s.cols.size());
    Eigen::Matrix<double, D, Eigen::Dynamic> Jr(d, ns), Mr(d, ns);
    for (Index c = 0; c < ns; ++c) {
      Jr.col(c) = Jk.col(s.cols[c]);
      Mr.col(c) = JMk.col(s.cols[c]);
    }
    if constexpr (D == Eigen::Dynamic)
      factor.noalias() = Mr * Jr.transpose();
    else
      factor.noalias() = Mr.lazyProduct(Jr.transpose());
  }
  Eigen::Map<RMat> Lk(Li, d, d), inv(Mk, d, d);
  Lk = factor;
  Eigen::LLT<Eigen::Ref<Small>> llt(factor);  // in place
  if (llt.info() != Eigen::Success) return false;
  Small Minv_k = Small::Identity(d, d);
  llt.solveInPlace(Minv_k);
  if (!(Lk.trace() * Minv_k.trace() * eps_rel < 1.0)) return false;
  inv = Minv_k;
  Eigen::Map<RMat>(Lc, d, d) = factor.template triangularView<Eigen::Lower>();
  auto Tk = rows_of<D>(T, a, d);
  if (s.selection) {
    // T_k = M_k M^-1[sel, :]: on the columns sel that is M_k Li_k = I, exactly in exact
    // arithmetic (numpy's product gives I to round-off, ~cond(Li_k) eps); only the other
    // columns are a product
    const Index nv = T.cols(), no = nv - d;
    std::vector<unsigned char> in_sel(static_cast<size_t>(nv), 0);
    for (const Index c : s.sel) in_sel[c] = 1;
    std::vector<Index> other;
    other.reserve(static_cast<size_t>(no));
    for (Index c = 0; c < nv; ++c)
      if (!in_sel[c]) other.push_back(c);
    Eigen::Matrix<double, D, Eigen::Dynamic> Jo(d, no);
    for (Index c = 0; c < no; ++c) Jo.col(c) = JMk.col(other[c]);
    const Eigen::Matrix<double, D, Eigen::Dynamic> To = Minv_k * Jo;
    for (Index c = 0; c < no; ++c) Tk.col(other[c]) = To.col(c);
    for (Index i = 0; i < d; ++i)
      for (Index j = 0; j < d; ++j) Tk(i, s.sel[j]) = i == j ? 1.0 : 0.0;
  } else if constexpr (D == Eigen::Dynamic) {
    Tk.noalias() = Minv_k * JMk;
  } else {
    Tk.noalias() = Minv_k.lazyProduct(JMk);
  }
  return true;
}

// Task-space terms (eqs. 5-12) and desired forces (eq. 17 / 52) of all task rows.
//
// Inputs: Minv, C (nv x nv), tau_g, v (nv); JJ = [J; Jdot] (2n x nv); buf = [x_err | xd_err |
// xd_ref | xdd_ref] (4n); the task block sizes; gains: per block the row-major d x 2d
// [A_k | B_k], packed one after the other, = [K_k | D_k] for an MPTC block, [P_ID | D_ID] for an
// ID block (see mptc.stack.StackLayout.kernel_gains); pmask (n) = 1 on rows whose C_k xd_k term
// acts (non-ID rows), 0 on ID rows; eps_rel of the task-inertia conditioning test.
//
// Returns (JMinv, Li, Mk, T, Qv, T tau_g, Qv + xdd_ref, y, f_des, Lc) with Li, Mk and Lc the
// tasks' blocks J_k M^-1 J_k^T, M_k and the lower Cholesky factor of Li_k (row-major d x d
// blocks packed one after the other: mptc.taskspace.StackedTaskSpace expands Li and Mk on
// demand, qp_cost_pwow reads Lc), y_k = Q_k T_k^T xd_k (so C_k xd_k = M_k y_k); or None
// when a task block fails the Cholesky or the conditioning test trace(Li_k) trace(Li_k^-1)
// eps_rel < 1: the caller then takes the numpy path, which damps that block
// (mptc.linalg.damped_spd_inverse). Inconsistent sizes raise ValueError.
py::object stacked_terms(CMat Minv, CMat C, CVec tau_g, CVec v, CMat JJ, CVec buf,
                         const std::vector<int>& sizes, CVec gains, CVec pmask, double eps_rel) {
  const Index nv = Minv.rows();
  const Index n = JJ.rows() / 2;
  const Index m = static_cast<Index>(sizes.size());
  // per task block, row-major d x d, packed one after the other (Li, Mk, Lc; gains 2x)
  Index n_rows = 0, n_packed = 0;
  for (const int d : sizes) {
    if (d <= 0) throw std::invalid_argument("stacked_terms: block sizes must be > 0");
    n_rows += d;
    n_packed += static_cast<Index>(d) * d;
  }
  if (Minv.cols() != nv || C.rows() != nv || C.cols() != nv || tau_g.size() != nv ||
      v.size() != nv || JJ.cols() != nv || JJ.rows() != 2 * n || n_rows != n ||
      buf.size() != 4 * n || pmask.size() != n || gains.size() != 2 * n_packed)
    throw std::invalid_argument("stacked_terms: inconsistent sizes");
  const auto J = JJ.topRows(n);
  const auto Jdot = JJ.bottomRows(n);
  RMat JMinv(n, nv);
  Vec Li(n_packed);  // J_k M^-1 J_k^T (the inverse of eq. 9)
  Vec Mk(n_packed);  // M_k (eq. 9)
  Vec Lc(n_packed);  // the lower Cholesky factor of Li_k
  RMat T(n, nv);     // rows of T_k = M_k J_k M^-1 (eq. 12)
  std::vector<Index> starts(m);
  std::vector<Index> offsets(m);  // of each block in the packed arrays
  std::vector<Support> jdot_support(m);
  std::vector<double> mark;
  Support s;
  Index a = 0, o = 0;
  for (Index k = 0; k < m; ++k) {
    const int d = sizes[k];
    starts[k] = a;
    offsets[k] = o;
    find_support(J.middleRows(a, d), s, mark);
    find_support(Jdot.middleRows(a, d), jdot_support[k], mark);
    double *li = Li.data() + o, *mk = Mk.data() + o, *lc = Lc.data() + o;
    bool ok;
    switch (d) {  // fixed-size Eigen code for the common 3- and 6-row tasks (no call overhead)
      case 3:
        ok = task_block<3>(a, d, J, s, Minv, JMinv, li, mk, lc, T, eps_rel);
        break;
      case 6:
        ok = task_block<6>(a, d, J, s, Minv, JMinv, li, mk, lc, T, eps_rel);
        break;
      default:
        ok = task_block<Eigen::Dynamic>(a, d, J, s, Minv, JMinv, li, mk, lc, T, eps_rel);
    }
    if (!ok) return py::none();
    a += d;
    o += static_cast<Index>(d) * d;
  }
  // Jdot_k u on the support of Jdot_k (a posture's Jdot is zero)
  auto jdot_times = [&](Index k, const auto& u, Index i) {
    double acc = 0.0;
    for (const Index c : jdot_support[k].cols) acc += Jdot(i, c) * u[c];
    return acc;
  };
  const Vec Cv = C * v;
  Vec Qv = JMinv * Cv;  // Q v = (J M^-1 C - Jdot) v (eq. 6)
  for (Index k = 0; k < m; ++k)
    for (Index i = starts[k]; i < starts[k] + sizes[k]; ++i) Qv[i] -= jdot_times(k, v, i);
  Vec Ttau_g = T * tau_g;
  Vec base = Qv + buf.segment(3 * n, n);
  // y_k = Q_k (T_k^T xd_k) = J_k M^-1 C z_k - Jdot_k z_k with z_k = T_k^T xd_k: the z_k as
  // the columns of Z, all C z_k in one product, then each block's rows on their own
  const auto xd = buf.segment(n, n);
  Eigen::MatrixXd Z(nv, m);
  for (Index k = 0; k < m; ++k)
    Z.col(k).noalias() = T.middleRows(starts[k], sizes[k]).transpose() *
                         xd.segment(starts[k], sizes[k]);
  const Eigen::MatrixXd CZ = C * Z;
  Vec y(n);
  for (Index k = 0; k < m; ++k) {
    const Index s0 = starts[k], d = sizes[k];
    y.segment(s0, d).noalias() = JMinv.middleRows(s0, d) * CZ.col(k);
    for (Index i = s0; i < s0 + d; ++i) y[i] -= jdot_times(k, Z.col(k), i);
  }
  // per block, r_k = A_k x_err,k + B_k xd_err,k: the impedance force K x + D xd of an MPTC
  // block (g_top), the acceleration P_ID x + D_ID xd of an ID block (g_bot)
  Vec gtop = Vec::Zero(n), gbot = Vec::Zero(n);
  const double* gp = gains.data();
  for (Index k = 0; k < m; ++k) {
    const Index s0 = starts[k], d = sizes[k];
    const Eigen::Map<const RMat> AB(gp, d, 2 * d);
    gp += 2 * d * d;
    auto r = (pmask[s0] != 0.0 ? gtop : gbot).segment(s0, d);
    r.noalias() = AB.leftCols(d) * buf.segment(s0, d);
    r.noalias() += AB.rightCols(d) * xd.segment(s0, d);
  }
  // f_des = g_top + T tau_g + M_k (Qv + xdd_ref + pmask * y + g_bot)
  const Vec z = y.cwiseProduct(pmask) + base + gbot;
  Vec f = gtop + Ttau_g;
  for (Index k = 0; k < m; ++k) {
    const Index s0 = starts[k], d = sizes[k];
    const Eigen::Map<const RMat> Mk_k(Mk.data() + offsets[k], d, d);
    f.segment(s0, d).noalias() += Mk_k * z.segment(s0, d);
  }
  return py::make_tuple(std::move(JMinv), std::move(Li), std::move(Mk), std::move(T),
                        std::move(Qv), std::move(Ttau_g), std::move(base), std::move(y),
                        std::move(f), std::move(Lc));
}

// ------------------------------------------------------------------------ QP cost
// The QP's regularisation R = eps (tr(H) / n_u) I (see mptc.solvers.qp), added in place.
static void regularise(RMat& H, double eps) {
  const double scale = eps * std::max(H.trace() / static_cast<double>(H.rows()), 1e-12);
  H.diagonal().array() += scale;
}

// The strictly upper triangle of H := its lower triangle (H exactly symmetric).
static void mirror_lower(RMat& H) {
  for (Index i = 0; i < H.rows(); ++i)
    for (Index j = i + 1; j < H.cols(); ++j) H(i, j) = H(j, i);
}

// Out (r x q) = X (r x nc) Y^T for Y (q x nc) whose nonzero columns are s.cols: on the
// support only (gathered), or the plain product when Y is dense.
template <class Out>
void times_transpose_on_support(const CMat& X, const CMat& Y, const Support& s, Out&& out) {
  if (s.dense) {
    out.noalias() = X * Y.transpose();
    return;
  }
  const Index ns = static_cast<Index>(s.cols.size());
  RMat Xs(X.rows(), ns), Ys(Y.rows(), ns);
  for (Index c = 0; c < ns; ++c) {
    Xs.col(c) = X.col(s.cols[c]);
    Ys.col(c) = Y.col(s.cols[c]);
  }
  out.noalias() = Xs * Ys.transpose();
}

// The diagonal blocks of a square W, from its zero pattern (exact for any W, symmetric or
// not): row b starts a block when no nonzero entry couples a row or column < b with one
// >= b. Consecutive blocks are merged up to ~`merge` rows (a diagonal W is not done as
// rank-1 updates). Returns the block starts and the end.
static std::vector<Index> diagonal_blocks(const CMat& W, Index merge) {
  const Index n = W.rows();
  std::vector<Index> lo(n), hi(n);  // first and last nonzero column of each row
  for (Index i = 0; i < n; ++i) {
    Index l = i, h = i;
    for (Index j = 0; j < n; ++j)
      if (W(i, j) != 0.0) {
        l = std::min(l, j);
        h = std::max(h, j);
      }
    lo[i] = l;
    hi[i] = h;
  }
  std::vector<Index> suffix_lo(n + 1, n);
  for (Index i = n - 1; i >= 0; --i) suffix_lo[i] = std::min(suffix_lo[i + 1], lo[i]);
  std::vector<Index> cuts{0};
  Index reach = -1;
  for (Index b = 1; b <= n; ++b) {
    reach = std::max(reach, hi[b - 1]);
    const bool cut = b == n || (reach < b && suffix_lo[b] >= b);
    if (cut && (b == n || b - cuts.back() >= merge)) cuts.push_back(b);
  }
  return cuts;
}

// The QP cost of eq. (50), doubled: H = 2 T_u^T W T_u + R and g = -2 T_u^T W f_des with
// T_u = T U (eq. 24), for any weighting W; H is exactly symmetric (H + H^T of the numpy
// path, formed as the lower triangle of T_u^T (W + W^T) T_u, block by block of W).
py::tuple qp_cost(CMat T, CMat U, CMat W, CVec f_des, double eps) {
  if (U.rows() != T.cols() || W.rows() != T.rows() || W.cols() != T.rows() ||
      f_des.size() != T.rows())
    throw std::invalid_argument("qp_cost: inconsistent sizes");
  const Index n = T.rows(), nv = T.cols(), n_u = U.cols();
  // T_u = T U: U's unit selection columns (S^T) are columns of T; the others (L^T) on the
  // rows where they are nonzero
  RMat Tu(n, n_u);
  std::vector<Index> count(n_u, 0), row(n_u, -1);
  std::vector<unsigned char> unit(n_u, 1), used(nv, 0);
  for (Index i = 0; i < nv; ++i)
    for (Index j = 0; j < n_u; ++j) {
      const double x = U(i, j);
      if (x != 0.0) {
        ++count[j];
        row[j] = i;
        unit[j] = unit[j] && x == 1.0;
      }
    }
  std::vector<Index> rest;
  for (Index j = 0; j < n_u; ++j) {
    if (count[j] == 1 && unit[j]) {
      Tu.col(j) = T.col(row[j]);
    } else if (count[j] == 0) {
      Tu.col(j).setZero();
    } else {
      rest.push_back(j);
      for (Index i = 0; i < nv; ++i)
        if (U(i, j) != 0.0) used[i] = 1;
    }
  }
  if (!rest.empty()) {
    std::vector<Index> rows;
    for (Index i = 0; i < nv; ++i)
      if (used[i]) rows.push_back(i);
    const Index ns = static_cast<Index>(rows.size()), nr = static_cast<Index>(rest.size());
    RMat Ts(n, ns), Us(ns, nr);
    for (Index c = 0; c < ns; ++c) {
      Ts.col(c) = T.col(rows[c]);
      for (Index j = 0; j < nr; ++j) Us(c, j) = U(rows[c], rest[j]);
    }
    const RMat P = Ts * Us;
    for (Index j = 0; j < nr; ++j) Tu.col(rest[j]) = P.col(j);
  }
  // per diagonal block b of W: H += T_u,b^T (W_bb + W_bb^T) T_u,b (lower), g += T_u,b^T W_bb f_b
  RMat H = RMat::Zero(n_u, n_u);
  Vec Wf(n);
  const std::vector<Index> cuts = diagonal_blocks(W, 8);
  for (size_t b = 0; b + 1 < cuts.size(); ++b) {
    const Index s0 = cuts[b], d = cuts[b + 1] - cuts[b];
    const auto Wb = W.block(s0, s0, d, d);
    const RMat Ws = Wb + Wb.transpose();
    const RMat V = Ws * Tu.middleRows(s0, d);
    H.triangularView<Eigen::Lower>() += Tu.middleRows(s0, d).transpose() * V;
    Wf.segment(s0, d).noalias() = Wb * f_des.segment(s0, d);
  }
  mirror_lower(H);
  regularise(H, eps);
  Vec g = Tu.transpose() * Wf;
  g *= -2.0;
  return py::make_tuple(std::move(H), std::move(g));
}

// The same cost for the PWOW weighting W_k = psi_k M_k^-1 = psi_k Li_k (eqs. 41, 45), without
// T or W: with A = J M^-1 U, T_u,k = M_k A_k and M_k Li_k M_k = M_k, so
//   H = 2 sum_k psi_k A_k^T M_k A_k (+ R) = 2 B^T B,  B_k = sqrt(psi_k) Lc_k^-1 A_k
//   (Li_k = Lc_k Lc_k^T),
//   g = -2 sum_k psi_k A_k^T M_k Li_k f_k = -2 A^T (psi f_des).
// U = [S^T, L^T] with S^T the actuated rows n_base.. of the identity: A = [JMinv[:, n_base:],
// JMinv L^T]. Inputs: JMinv (n x nv), Lc (the packed lower factors of the Li_k, from
// stacked_terms), sizes, psi_rows (psi_k on task k's rows), L (n_w x nv: the contact
// generators, tau_ext = L^T w), n_base, f_des, eps of the regularisation.
py::tuple qp_cost_pwow(CMat JMinv, CVec Lc, const std::vector<int>& sizes, CVec psi_rows,
                       CMat L, Index n_base, CVec f_des, double eps) {
  const Index n = JMinv.rows();
  const Index n_act = JMinv.cols() - n_base;
  const Index n_w = L.rows();
  Index n_packed = 0, n_rows = 0;
  for (const int d : sizes) {
    if (d <= 0) throw std::invalid_argument("qp_cost_pwow: block sizes must be > 0");
    n_rows += d;
    n_packed += static_cast<Index>(d) * d;
  }
  if (n_base < 0 || n_act < 0 || (n_w > 0 && L.cols() != JMinv.cols()) || n_rows != n ||
      Lc.size() != n_packed || psi_rows.size() != n || f_des.size() != n)
    throw std::invalid_argument("qp_cost_pwow: inconsistent sizes");
  const Index n_u = n_act + n_w;
  RMat A(n, n_u);
  A.leftCols(n_act) = JMinv.rightCols(n_act);
  if (n_w > 0) {  // J M^-1 L^T on the columns where L is nonzero (the base and the legs)
    Support s;
    std::vector<double> acc;
    find_support(L, s, acc);
    times_transpose_on_support(JMinv, L, s, A.rightCols(n_w));
  }
  Vec g = -2.0 * (A.transpose() * psi_rows.cwiseProduct(f_des));
  // B_k = sqrt(psi_k) Lc_k^-1 A_k in place, by forward substitution on whole rows of A
  Index a = 0;
  const double* Lk = Lc.data();
  for (const int d : sizes) {
    for (Index i = 0; i < d; ++i) {
      auto ri = A.row(a + i);
      for (Index j = 0; j < i; ++j) ri -= Lk[i * d + j] * A.row(a + j);
      ri /= Lk[i * d + i];
    }
    A.middleRows(a, d) *= std::sqrt(psi_rows[a]);
    a += d;
    Lk += static_cast<Index>(d) * d;
  }
  // H = 2 B^T B: lower triangle (a symmetric rank-n update), mirrored
  RMat H = RMat::Zero(n_u, n_u);
  H.selfadjointView<Eigen::Lower>().rankUpdate(A.transpose(), 2.0);
  mirror_lower(H);
  regularise(H, eps);
  return py::make_tuple(std::move(H), std::move(g));
}

// ------------------------------------------------------------------------ joint limits
// The counterparts of mptc.solvers.limits.acceleration_bounds and JointLimits.excess (the
// numpy reference; same formulas, same order of operations): a tick evaluates them once or
// twice on ~30 joints, where numpy's per-call cost (~1-2 us per operation) made the
// joint-limit rows cost ~100 us a tick.

// One side's bound hi of qdd (mptc.solvers.limits.upper_acceleration_bound).
static inline double upper_bound(double q, double v, double q_max, double v_max, double a_max,
                                 double dt) {
  const double dt2 = dt * dt;
  const double room = q_max - q - dt * v;
  const double b = dt * (2.0 * v + a_max * dt);
  const double disc = b * b - 4.0 * dt2 * (v * v - 2.0 * a_max * room);
  const double viab = std::max(-v / dt, (std::sqrt(std::max(disc, 0.0)) - b) / (2.0 * dt2));
  return std::min(std::min(2.0 * room / dt2, viab), (v_max - v) / dt);
}

// (lo, hi) of qdd per joint (mptc.solvers.limits.acceleration_bounds).
py::tuple joint_acceleration_bounds(CVec q, CVec v, CVec q_min, CVec q_max, CVec v_max,
                                    CVec a_max, double dt) {
  const Index n = q.size();
  if (v.size() != n || q_min.size() != n || q_max.size() != n || v_max.size() != n ||
      a_max.size() != n)
    throw std::invalid_argument("joint_acceleration_bounds: inconsistent sizes");
  if (!(dt > 0.0)) throw std::invalid_argument("joint_acceleration_bounds: dt must be > 0");
  Vec lo(n), hi(n);
  for (Index i = 0; i < n; ++i) {
    double h = upper_bound(q[i], v[i], q_max[i], v_max[i], a_max[i], dt);
    double l = -upper_bound(-q[i], -v[i], -q_min[i], v_max[i], a_max[i], dt);
    if (l > h) {  // outside the limits: keep lo <= hi, towards the inside
      const double mid = 0.5 * (l + h);
      l = h = mid;
    }
    lo[i] = l;
    hi[i] = h;
  }
  return py::make_tuple(std::move(lo), std::move(hi));
}

// Per joint, how far qdd leaves the bounds, checked on the state it leads to
// (mptc.solvers.limits.JointLimits.excess).
Vec joint_limit_excess(CVec qdd, CVec q, CVec v, CVec q_min, CVec q_max, CVec v_max,
                       CVec inv_2a, double dt, bool any_position) {
  const Index n = q.size();
  if (qdd.size() != n || v.size() != n || q_min.size() != n || q_max.size() != n ||
      v_max.size() != n || inv_2a.size() != n)
    throw std::invalid_argument("joint_limit_excess: inconsistent sizes");
  Vec out(n);
  for (Index i = 0; i < n; ++i) {
    const double v1 = v[i] + dt * qdd[i];
    const double ev = std::abs(v1) - v_max[i];
    if (!any_position) {
      out[i] = ev;
      continue;
    }
    const double q1 = q[i] + 0.5 * dt * (v[i] + v1);
    const double s = q1 + v1 * std::abs(v1) * inv_2a[i];
    out[i] = std::max(std::max(std::max(q1, s) - q_max[i], q_min[i] - std::min(q1, s)), ev);
  }
  return out;
}

// ------------------------------------------------------------------ CPU features
// What this CPU (and its operating system) supports of x86-64-v3, the target of the
// mptc._kernel_v3 variant (setup.py): mptc.kernel loads that variant only when every entry is
// true. Read with CPUID and XGETBV, the instructions the compiler's own dispatch
// (__builtin_cpu_supports) uses: the AVX state must be enabled by the OS (XCR0 bits 1 and 2,
// OSXSAVE), else AVX / AVX2 / FMA / F16C code faults even on a CPU that has them. The
// names are those of -march=x86-64-v3 (GCC's i386 ISA levels): AVX, AVX2, BMI1, BMI2, F16C,
// FMA, LZCNT (ABM), MOVBE, XSAVE (+ OS support). Empty off x86-64.
#if defined(__x86_64__) || defined(_M_X64)
#if defined(_MSC_VER)
#include <immintrin.h>
#include <intrin.h>
static void cpuid(unsigned leaf, unsigned sub, unsigned r[4]) {
  int x[4];
  __cpuidex(x, static_cast<int>(leaf), static_cast<int>(sub));
  for (int i = 0; i < 4; ++i) r[i] = static_cast<unsigned>(x[i]);
}
static unsigned long long xcr0() { return _xgetbv(0); }
#else
#include <cpuid.h>
static void cpuid(unsigned leaf, unsigned sub, unsigned r[4]) {
  __cpuid_count(leaf, sub, r[0], r[1], r[2], r[3]);
}
static unsigned long long xcr0() {
  unsigned lo, hi;
  __asm__ volatile("xgetbv" : "=a"(lo), "=d"(hi) : "c"(0));  // only called when OSXSAVE
  return (static_cast<unsigned long long>(hi) << 32) | lo;
}
#endif
static std::vector<std::pair<std::string, bool>> cpu_features() {
  unsigned r[4] = {0, 0, 0, 0};
  cpuid(0, 0, r);
  const unsigned max_leaf = r[0];
  cpuid(0x80000000u, 0, r);
  const unsigned max_ext = r[0];
  unsigned l1[4] = {0, 0, 0, 0}, l7[4] = {0, 0, 0, 0}, e1[4] = {0, 0, 0, 0};
  if (max_leaf >= 1) cpuid(1, 0, l1);
  if (max_leaf >= 7) cpuid(7, 0, l7);
  if (max_ext >= 0x80000001u) cpuid(0x80000001u, 0, e1);
  auto bit = [](unsigned reg, int b) { return ((reg >> b) & 1u) != 0; };
  const bool osxsave = bit(l1[2], 27);
  const bool os_avx = osxsave && (xcr0() & 0x6) == 0x6;  // XMM and YMM state enabled
  return {
      {"avx", bit(l1[2], 28)},   {"avx2", bit(l7[1], 5)},   {"bmi1", bit(l7[1], 3)},
      {"bmi2", bit(l7[1], 8)},   {"f16c", bit(l1[2], 29)},  {"fma", bit(l1[2], 12)},
      {"lzcnt", bit(e1[2], 5)},  {"movbe", bit(l1[2], 22)}, {"xsave", bit(l1[2], 26)},
      {"os_avx_state", os_avx},
  };
}
#else
static std::vector<std::pair<std::string, bool>> cpu_features() { return {}; }
#endif

#ifndef MPTC_KERNEL_SOURCE_SHA256
#define MPTC_KERNEL_SOURCE_SHA256 ""
#endif
// the compiler flags this module was built with (set by setup.py; mptc doctor shows them)
#ifndef MPTC_KERNEL_FLAGS
#define MPTC_KERNEL_FLAGS "unknown"
#endif
// the module's name and variant (setup.py): the portable mptc._kernel, the x86-64-v3
// mptc._kernel_v3 (same source), or a -march=native mptc._kernel (MPTC_NATIVE_KERNEL=1)
#ifndef MPTC_KERNEL_MODULE
#define MPTC_KERNEL_MODULE _kernel
#endif
#ifndef MPTC_KERNEL_VARIANT
#define MPTC_KERNEL_VARIANT "portable"
#endif

PYBIND11_MODULE(MPTC_KERNEL_MODULE, mod) {
  mod.doc() = "Compiled dense linear algebra of the mptc control tick (see mptc.kernel).";
  // the SHA-256 of the source this module was built from (set by setup.py): mptc.kernel
  // refuses a module built from another version of _kernel.cpp
  mod.attr("source_sha256") = MPTC_KERNEL_SOURCE_SHA256;
  mod.attr("variant") = MPTC_KERNEL_VARIANT;
  mod.def("build_flags", [] { return std::string(MPTC_KERNEL_FLAGS); },
          "The compiler flags of this build, e.g. '-O3 -DNDEBUG -march=x86-64-v2 ...'.");
  mod.def("cpu_features", &cpu_features,
          "[(name, supported)] of what x86-64-v3 needs, for this CPU and OS (CPUID, XGETBV); "
          "empty off x86-64.");
  mod.def("stacked_terms", &stacked_terms, py::arg("Minv"), py::arg("C"), py::arg("tau_g"),
          py::arg("v"), py::arg("JJ"), py::arg("buf"), py::arg("sizes"), py::arg("gains"),
          py::arg("pmask"), py::arg("eps_rel"),
          "Task-space terms and desired forces of all task rows (eqs. 5-12, 17, 52); None "
          "when a task block needs damping.");
  mod.def("qp_cost", &qp_cost, py::arg("T"), py::arg("U"), py::arg("W"), py::arg("f_des"),
          py::arg("eps"),
          "(H, g) of the QP of eq. (50), doubled and regularised: H = 2 T_u^T W T_u + R, "
          "g = -2 T_u^T W f_des.");
  mod.def("qp_cost_pwow", &qp_cost_pwow, py::arg("JMinv"), py::arg("Lc"), py::arg("sizes"),
          py::arg("psi_rows"), py::arg("L"), py::arg("n_base"), py::arg("f_des"), py::arg("eps"),
          "qp_cost for the PWOW weighting, from J M^-1 and the Cholesky factor of Li.");
  mod.def("joint_acceleration_bounds", &joint_acceleration_bounds, py::arg("q"), py::arg("v"),
          py::arg("q_min"), py::arg("q_max"), py::arg("v_max"), py::arg("a_max"), py::arg("dt"),
          "(lo, hi) of qdd per joint: mptc.solvers.limits.acceleration_bounds, compiled.");
  mod.def("joint_limit_excess", &joint_limit_excess, py::arg("qdd"), py::arg("q"), py::arg("v"),
          py::arg("q_min"), py::arg("q_max"), py::arg("v_max"), py::arg("inv_2a"), py::arg("dt"),
          py::arg("any_position"),
          "Per joint, how far qdd leaves its bounds: mptc.solvers.limits.JointLimits.excess.");
}
