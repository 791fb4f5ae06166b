// mptc._kernel: the dense linear algebra of one control tick, compiled (C++, pybind11).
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
// Who does what, by measurement at these sizes: matrix products of more than a few rows go
// to the BLAS that SciPy ships (bound at import from scipy.linalg.cython_blas, see bind_blas;
// its dgemm is 2-3x faster than Eigen's here), Cholesky factorisations and the small 3- and
// 6-row task blocks to Eigen (fixed-size code; LAPACK's potrf/potri cost ~10x more on a
// 20 x 20 block). Arrays are row-major (numpy's C order) and are not copied on the way in.

#include <pybind11/eigen.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

namespace py = pybind11;

using RMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Vec = Eigen::VectorXd;
using CMat = Eigen::Ref<const RMat>;
using CVec = Eigen::Ref<const Vec>;
using Index = Eigen::Index;

// ------------------------------------------------------------------------------ BLAS
// Fortran BLAS as scipy.linalg.cython_blas exports it (32-bit integers, column-major).
using dgemm_t = void(char*, char*, int*, int*, int*, double*, double*, int*, double*, int*,
                     double*, double*, int*);
using dsyrk_t = void(char*, char*, int*, int*, double*, double*, int*, double*, double*, int*);
using dtrsm_t = void(char*, char*, char*, char*, int*, int*, double*, double*, int*, double*,
                     int*);

struct Blas {
  dgemm_t* gemm = nullptr;
  dsyrk_t* syrk = nullptr;
  dtrsm_t* trsm = nullptr;
};
static Blas blas;

static void* capsule_pointer(const py::capsule& c) {
  void* p = PyCapsule_GetPointer(c.ptr(), PyCapsule_GetName(c.ptr()));
  if (p == nullptr) throw py::error_already_set();
  return p;
}

// Binds dgemm, dsyrk and dtrsm from scipy.linalg.cython_blas.__pyx_capi__ (mptc.kernel does
// this at import; the kernel's functions refuse to run before).
void bind_blas(const py::capsule& gemm, const py::capsule& syrk, const py::capsule& trsm) {
  blas.gemm = reinterpret_cast<dgemm_t*>(capsule_pointer(gemm));
  blas.syrk = reinterpret_cast<dsyrk_t*>(capsule_pointer(syrk));
  blas.trsm = reinterpret_cast<dtrsm_t*>(capsule_pointer(trsm));
}

static void require_blas() {
  if (blas.gemm == nullptr || blas.syrk == nullptr || blas.trsm == nullptr)
    throw std::runtime_error("mptc._kernel: BLAS not bound (import mptc.kernel first)");
}

// Row-major C (m x n) = alpha op(A) op(B) + beta C; A, B, C are row-major Eigen expressions
// with unit inner stride (matrices, middleRows, blocks). Column-major BLAS sees each
// row-major matrix as its transpose, so it computes C^T = op(B)^T op(A)^T: the operands
// swap, the transpose flags stay.
template <class MA, class MB, class MC>
void gemm(const MA& A, bool ta, const MB& B, bool tb, MC&& C, double alpha = 1.0,
          double beta = 0.0) {
  int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  int k = static_cast<int>(ta ? A.rows() : A.cols());
  if (m == 0 || n == 0) return;
  int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  int ldc = static_cast<int>(C.outerStride());
  char fa = ta ? 'T' : 'N', fb = tb ? 'T' : 'N';
  blas.gemm(&fb, &fa, &n, &m, &k, &alpha, const_cast<double*>(B.data()), &ldb,
            const_cast<double*>(A.data()), &lda, &beta, C.data(), &ldc);
}

// ------------------------------------------------------------------ task blocks
// Task block k (rows a..a+d): Li_k = J_k M^-1 J_k^T, its Cholesky factor Lc_k, M_k = Li_k^-1
// (eq. 9) and T_k = M_k J_k M^-1 (eq. 12); false when Li_k is not positive definite or fails
// the conditioning test trace(Li_k) trace(M_k) eps_rel < 1 (as mptc.linalg.damped_spd_inverse).
// D is the block size for fixed-size Eigen code (small blocks), or Eigen::Dynamic (BLAS
// products).
template <int D, class JRows>
bool task_block(Index a, Index d, const JRows& J, const RMat& JMinv, double* Li, double* Mk,
                double* Lc, RMat& T, double eps_rel) {
  Eigen::Map<RMat> Lk(Li, d, d), inv(Mk, d, d);
  if constexpr (D == Eigen::Dynamic) {
    gemm(JMinv.middleRows(a, d), false, J.middleRows(a, d), true, Lk);
  } else {
    Lk.noalias() = JMinv.middleRows(a, d) * J.middleRows(a, d).transpose();
  }
  Eigen::Matrix<double, D, D> factor = Lk;
  Eigen::LLT<Eigen::Ref<Eigen::Matrix<double, D, D>>> llt(factor);  // in place
  if (llt.info() != Eigen::Success) return false;
  inv.setIdentity();
  llt.solveInPlace(inv);
  if (!(Lk.trace() * inv.trace() * eps_rel < 1.0)) return false;
  Eigen::Map<RMat>(Lc, d, d) = factor.template triangularView<Eigen::Lower>();
  if constexpr (D == Eigen::Dynamic) {
    gemm(inv, false, JMinv.middleRows(a, d), false, T.middleRows(a, d));
  } else {
    T.middleRows(a, d).noalias() = inv * JMinv.middleRows(a, d);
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
  require_blas();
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
  gemm(J, false, Minv, false, JMinv);
  Vec Li(n_packed);  // J_k M^-1 J_k^T (the inverse of eq. 9)
  Vec Mk(n_packed);  // M_k (eq. 9)
  Vec Lc(n_packed);  // the lower Cholesky factor of Li_k
  RMat T(n, nv);     // rows of T_k = M_k J_k M^-1 (eq. 12)
  std::vector<Index> starts(m);
  std::vector<Index> offsets(m);  // of each block in the packed arrays
  Index a = 0, o = 0;
  for (Index k = 0; k < m; ++k) {
    const int d = sizes[k];
    starts[k] = a;
    offsets[k] = o;
    double *li = Li.data() + o, *mk = Mk.data() + o, *lc = Lc.data() + o;
    bool ok;
    switch (d) {  // fixed-size Eigen code for the common 3- and 6-row tasks (no call overhead)
      case 3:
        ok = task_block<3>(a, d, J, JMinv, li, mk, lc, T, eps_rel);
        break;
      case 6:
        ok = task_block<6>(a, d, J, JMinv, li, mk, lc, T, eps_rel);
        break;
      default:
        ok = task_block<Eigen::Dynamic>(a, d, J, JMinv, li, mk, lc, T, eps_rel);
    }
    if (!ok) return py::none();
    a += d;
    o += static_cast<Index>(d) * d;
  }
  Vec Qv = JMinv * (C * v);  // Q v = (J M^-1 C - Jdot) v (eq. 6)
  Qv.noalias() -= Jdot * v;
  Vec Ttau_g = T * tau_g;
  Vec base = Qv + buf.segment(3 * n, n);
  // y_k = Q_k (T_k^T xd_k) = J_k M^-1 C z_k - Jdot_k z_k with z_k = T_k^T xd_k: all z_k as
  // the columns of Z = T^T X (X: column k holds task k's rows of xd_err), then
  // P = J M^-1 (C Z) - Jdot Z, and y_i = P(i, task of row i)
  RMat X = RMat::Zero(n, m);
  for (Index k = 0; k < m; ++k)
    for (Index i = starts[k]; i < starts[k] + sizes[k]; ++i) X(i, k) = buf[n + i];
  RMat Z(nv, m), CZ(nv, m), P(n, m);
  gemm(T, true, X, false, Z);
  gemm(C, false, Z, false, CZ);
  gemm(JMinv, false, CZ, false, P);
  gemm(Jdot, false, Z, false, P, -1.0, 1.0);
  Vec y(n);
  for (Index k = 0; k < m; ++k)
    for (Index i = starts[k]; i < starts[k] + sizes[k]; ++i) y[i] = P(i, k);
  // per block, r_k = A_k x_err,k + B_k xd_err,k: the impedance force K x + D xd of an MPTC
  // block (g_top), the acceleration P_ID x + D_ID xd of an ID block (g_bot)
  const auto xd = buf.segment(n, n);
  Vec gtop = Vec::Zero(n), gbot = Vec::Zero(n);
  const double* gp = gains.data();
  for (Index k = 0; k < m; ++k) {
    const Index s = starts[k], d = sizes[k];
    const Eigen::Map<const RMat> AB(gp, d, 2 * d);
    gp += 2 * d * d;
    auto r = (pmask[s] != 0.0 ? gtop : gbot).segment(s, d);
    r.noalias() = AB.leftCols(d) * buf.segment(s, d);
    r.noalias() += AB.rightCols(d) * xd.segment(s, d);
  }
  // f_des = g_top + T tau_g + M_k (Qv + xdd_ref + pmask * y + g_bot)
  const Vec z = y.cwiseProduct(pmask) + base + gbot;
  Vec f = gtop + Ttau_g;
  for (Index k = 0; k < m; ++k) {
    const Index s = starts[k], d = sizes[k];
    const Eigen::Map<const RMat> Mk_k(Mk.data() + offsets[k], d, d);
    f.segment(s, d).noalias() += Mk_k * z.segment(s, d);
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

// The QP cost of eq. (50), doubled: H = 2 T_u^T W T_u + R and g = -2 T_u^T W f_des with
// T_u = T U (eq. 24), for any weighting W; H is exactly symmetric (H + H^T).
py::tuple qp_cost(CMat T, CMat U, CMat W, CVec f_des, double eps) {
  require_blas();
  if (U.rows() != T.cols() || W.rows() != T.rows() || W.cols() != T.rows() ||
      f_des.size() != T.rows())
    throw std::invalid_argument("qp_cost: inconsistent sizes");
  RMat Tu(T.rows(), U.cols()), TuW(U.cols(), W.cols()), H(U.cols(), U.cols());
  gemm(T, false, U, false, Tu);
  gemm(Tu, true, W, false, TuW);
  gemm(TuW, false, Tu, false, H);
  const RMat Ht = H.transpose();
  H += Ht;
  regularise(H, eps);
  Vec g = TuW * f_des;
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
  require_blas();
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
  if (n_w > 0) gemm(JMinv, false, L, true, A.rightCols(n_w));
  Vec g = -2.0 * (A.transpose() * psi_rows.cwiseProduct(f_des));
  // B_k = sqrt(psi_k) Lc_k^-1 A_k in place: row-major L X = A_k is, column-major,
  // X^T L^T = A_k^T, a right-side solve with the upper-triangular (column-major) L^T
  Index a = 0;
  const double* Lk = Lc.data();
  for (const int d : sizes) {
    char side = 'R', uplo = 'U', trans = 'N', diag = 'N';
    int rows = static_cast<int>(n_u), cols = d, ldl = d;
    int ldb = static_cast<int>(A.outerStride());
    double alpha = std::sqrt(psi_rows[a]);
    blas.trsm(&side, &uplo, &trans, &diag, &rows, &cols, &alpha, const_cast<double*>(Lk), &ldl,
              A.data() + a * ldb, &ldb);
    a += d;
    Lk += static_cast<Index>(d) * d;
  }
  // H = 2 B^T B: column-major, B is seen as B^T (n_u x n) and H = B^T (B^T)^T
  RMat H(n_u, n_u);
  {
    char uplo = 'U', trans = 'N';
    int nn = static_cast<int>(n_u), kk = static_cast<int>(n), ldb = static_cast<int>(n_u);
    double two = 2.0, zero = 0.0;
    blas.syrk(&uplo, &trans, &nn, &kk, &two, A.data(), &ldb, &zero, H.data(), &nn);
  }
  // column-major upper = row-major lower triangle: mirror it
  for (Index i = 0; i < n_u; ++i)
    for (Index j = i + 1; j < n_u; ++j) H(i, j) = H(j, i);
  regularise(H, eps);
  return py::make_tuple(std::move(H), std::move(g));
}

#ifndef MPTC_KERNEL_SOURCE_SHA256
#define MPTC_KERNEL_SOURCE_SHA256 ""
#endif
// the compiler flags this module was built with (set by setup.py; mptc doctor shows them)
#ifndef MPTC_KERNEL_FLAGS
#define MPTC_KERNEL_FLAGS "unknown"
#endif

PYBIND11_MODULE(_kernel, mod) {
  mod.doc() = "Compiled dense linear algebra of the mptc control tick (see mptc.kernel).";
  // the SHA-256 of the source this module was built from (set by setup.py): mptc.kernel
  // refuses a module built from another version of _kernel.cpp
  mod.attr("source_sha256") = MPTC_KERNEL_SOURCE_SHA256;
  mod.def("build_flags", [] { return std::string(MPTC_KERNEL_FLAGS); },
          "The compiler flags of this build, e.g. '-O3 -DNDEBUG -march=x86-64-v2 ...'.");
  mod.def("bind_blas", &bind_blas, py::arg("dgemm"), py::arg("dsyrk"), py::arg("dtrsm"),
          "Bind BLAS from scipy.linalg.cython_blas.__pyx_capi__ capsules (mptc.kernel does).");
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
}
