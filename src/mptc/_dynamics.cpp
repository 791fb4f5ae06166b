// mptc._dynamics: the per-tick dynamics pass of mptc.model.RobotModel in one compiled call.
//
// RobotModel.update(q, v) and the queries tasks and contacts make after it (model.frame,
// mptc.model.centroidal, Contact.generator) are ~10-20 Pinocchio Python calls per tick, each
// paying boost.python's conversion overhead. Dynamics.update(q, v) makes the same C++ calls,
// in the same order, on the same kinds of pinocchio::Data, and returns all of their results:
//
//   computeMinverse -> computeGeneralizedGravity -> computeCoriolisMatrix   (one Data)
//   per LWA frame:   updateFramePlacement, getFrameJacobian(LWA), getFrameJacobianTimeVariation(LWA)
//   per LOCAL frame: getFrameJacobian(LOCAL)
//   centroidal:      computeCentroidalMapTimeVariation on a second Data, computeTotalMass
//
// Dynamics.update_rows(q, v, refs) also writes the stacked task rows of eq. (4) and (7) of the
// built-in task kinds (the compiled form of their Task.write_rows, set once by set_rows): x_err,
// xd_ref, xdd_ref and [J; Jdot] of a joint, frame (Cartesian), CoM and angular-momentum task,
// from the references sampled in Python (refs: one flat vector). Rows of other tasks stay zero
// for Python to write (mptc.dynamics.DynamicsPass.update_with_rows).
//
// The model comes from Python through Pinocchio's own binary serialisation
// (pin.Model.saveToBinary into a pin.serialization.StreamBuffer): every double crosses bit
// for bit, whatever built the model (URDF, MJCF, reduced, scaled, added frames).
//
// The algorithms run in libpinocchio_default (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION: the
// headers declare them extern), i.e. the same machine code the Python bindings call, so the
// results are bit-identical to the Python path (tests/test_dynamics_compiled.py).
//
// ABI: Model and Data are built here from the headers and used by the library's code, so the
// headers must see what the library saw: the macros of pinocchio's CMake config (setup.py)
// and Eigen's default 16-byte static alignment (no AVX flags for this module, see setup.py).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <istream>
#include <iterator>
#include <ostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "pinocchio/multibody.hpp"
#include "pinocchio/serialization.hpp"
#include "pinocchio/algorithm/aba.hpp"
#include "pinocchio/algorithm/center-of-mass.hpp"
#include "pinocchio/algorithm/centroidal.hpp"
#include "pinocchio/algorithm/crba.hpp"
#include "pinocchio/algorithm/frames.hpp"
#include "pinocchio/algorithm/jacobian.hpp"
#include "pinocchio/algorithm/rnea.hpp"
#include "pinocchio/spatial/explog.hpp"

namespace py = pybind11;
namespace pin = pinocchio;

using Model = pin::Model;
using Data = pin::Data;
using Array = py::array_t<double, py::array::c_style>;
using InArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

namespace {

Array new_matrix(py::ssize_t rows, py::ssize_t cols) { return Array({rows, cols}); }
Array new_vector(py::ssize_t n) { return Array(n); }

// numpy C-order (row-major) copy of any Eigen matrix, element by element (exact)
template <typename M>
Array to_numpy(const Eigen::MatrixBase<M>& m) {
  Array out = new_matrix(m.rows(), m.cols());
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> dst(
      out.mutable_data(), m.rows(), m.cols());
  dst = m;
  return out;
}

template <typename V>
Array vec_to_numpy(const Eigen::MatrixBase<V>& x) {
  Array out = new_vector(x.size());
  Eigen::Map<Eigen::VectorXd>(out.mutable_data(), x.size()) = x;
  return out;
}

// the symmetric matrix of which Pinocchio filled the upper triangle, as the Python bindings
// return it (upper triangle kept, mirrored into the lower one)
template <typename M>
Array symmetric_to_numpy(const Eigen::MatrixBase<M>& m) {
  const Eigen::Index n = m.rows();
  Array out = new_matrix(n, n);
  double* d = out.mutable_data();
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = i; j < n; ++j) d[i * n + j] = d[j * n + i] = m(i, j);
  return out;
}

Eigen::VectorXd read_vector(const InArray& a, Eigen::Index size, const char* name) {
  if (a.ndim() != 1 || a.shape(0) != size) {
    std::ostringstream msg;
    msg << "mptc._dynamics: " << name << " must be a 1-D array of size " << size << ", got shape (";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) msg << (i ? ", " : "") << a.shape(i);
    msg << (a.ndim() == 1 ? ",)" : ")");
    throw py::value_error(msg.str());
  }
  return Eigen::Map<const Eigen::VectorXd>(a.data(), size);
}

Model load_model(const py::object& serialized) {
  Model model;
  try {
    if (py::isinstance<py::bytes>(serialized) || py::isinstance<py::bytearray>(serialized) ||
        py::isinstance<py::memoryview>(serialized)) {
      // Pinocchio's binary archive (pin.Model.saveToBinary(pin.serialization.StreamBuffer))
      py::buffer_info buf = py::buffer(serialized).request();
      boost::asio::streambuf sb;
      std::ostream os(&sb);
      os.write(static_cast<const char*>(buf.ptr), buf.size * buf.itemsize);
      model.loadFromBinary(sb);
    } else if (py::isinstance<py::str>(serialized)) {
      // the text archive (pin.Model.saveToString(); 17 significant digits: also exact)
      model.loadFromString(serialized.cast<std::string>());
    } else {
      throw py::type_error(
          "mptc._dynamics.Dynamics: serialized_model must be the bytes of "
          "pin.Model.saveToBinary (see mptc.dynamics.serialize_model) or the str of "
          "pin.Model.saveToString");
    }
  } catch (const py::error_already_set&) {
    throw;
  } catch (const py::builtin_exception&) {
    throw;
  } catch (const std::exception& exc) {
    throw py::value_error(std::string("mptc._dynamics: could not load the serialized model: ") +
                          exc.what());
  }
  if (model.nv == 0)
    throw py::value_error("mptc._dynamics: the model has no joints (nv = 0)");
  return model;
}

std::vector<pin::FrameIndex> check_frames(const Model& model, const std::vector<long>& ids,
                                          const char* which) {
  std::vector<pin::FrameIndex> out;
  out.reserve(ids.size());
  for (long id : ids) {
    if (id < 0 || id >= static_cast<long>(model.nframes)) {
      std::ostringstream msg;
      msg << "mptc._dynamics: unknown frame id " << id << " in " << which << " (the model has "
          << model.nframes << " frames, ids 0.." << model.nframes - 1 << ")";
      throw py::value_error(msg.str());
    }
    out.push_back(static_cast<pin::FrameIndex>(id));
  }
  return out;
}

// one built-in task's rows (Task.compiled_rows in Python; kinds as mptc.tasks.base.ROWS_*)
enum RowKind { ROWS_JOINT = 0, ROWS_FRAME = 1, ROWS_COM = 2, ROWS_ANGULAR_MOMENTUM = 3 };

struct RowItem {
  int kind = ROWS_JOINT;
  Eigen::Index offset = 0;   // its first row in the stack
  std::vector<int> rows;     // the rows kept of the kind's full block (frame 0..5, CoM 0..2)
  std::size_t slot = 0;      // frame: index into frames_lwa
  bool position = false;     // frame: the refs hold (p, pd, pdd)
  bool orientation = false;  // frame: the refs hold (R row-major, w, wd)
  std::vector<Eigen::Index> q_idx, v_idx;  // joint: per row
  std::vector<char> continuous;            // joint: q_idx is the cos of a (cos, sin) pair
  Eigen::Index n_refs = 0;                 // doubles it reads from refs
};

}  // namespace

class Dynamics {
 public:
  Dynamics(const py::object& serialized, const std::vector<long>& frames_lwa,
           const std::vector<long>& frames_local, bool centroidal, bool joint_jacobians_pass)
      : model_(load_model(serialized)),
        data_(model_),
        lwa_(check_frames(model_, frames_lwa, "frames_lwa")),
        local_(check_frames(model_, frames_local, "frames_local")),
        centroidal_(centroidal),
        joint_jacobians_pass_(joint_jacobians_pass),
        placements_(lwa_.size()),
        lwa_J_(lwa_.size(), pin::context::Matrix6xs::Zero(6, model_.nv)),
        lwa_dJ_(lwa_.size(), pin::context::Matrix6xs::Zero(6, model_.nv)),
        local_J_(local_.size(), pin::context::Matrix6xs::Zero(6, model_.nv)) {
    if (centroidal_) {
      cdata_.reset(new Data(model_));
      mass_ = pin::computeTotalMass(model_);
    }
  }

  // (Minv, tau_g, C, lwa, local, centroidal): see the module docstring of mptc.dynamics
  py::tuple update(const InArray& q_in, const InArray& v_in) {
    const Eigen::VectorXd q = read_vector(q_in, model_.nq, "q");
    const Eigen::VectorXd v = read_vector(v_in, model_.nv, "v");
    {
      py::gil_scoped_release nogil;  // the arrays above are copies: nothing Python is touched
      compute(q, v);
    }
    return pack();
  }

  // the row program of update_rows: n rows in all, items (kind, offset, rows, frame id,
  // position, orientation, q_idx, v_idx, continuous) as mptc.tasks.base.RowProgram
  void set_rows(long n, const std::vector<py::tuple>& items) {
    if (n < 0) throw py::value_error("mptc._dynamics.set_rows: n must be >= 0");
    std::vector<RowItem> out;
    Eigen::Index n_refs = 0;
    for (const py::tuple& t : items) {
      if (t.size() != 9) throw py::value_error("mptc._dynamics.set_rows: items have 9 fields");
      RowItem it;
      it.kind = t[0].cast<int>();
      it.offset = t[1].cast<long>();
      it.rows = t[2].cast<std::vector<int>>();
      const long frame = t[3].cast<long>();
      it.position = t[4].cast<bool>();
      it.orientation = t[5].cast<bool>();
      for (long i : t[6].cast<std::vector<long>>()) it.q_idx.push_back(i);
      for (long i : t[7].cast<std::vector<long>>()) it.v_idx.push_back(i);
      for (bool c : t[8].cast<std::vector<bool>>()) it.continuous.push_back(c ? 1 : 0);
      const Eigen::Index d = static_cast<Eigen::Index>(it.rows.size());
      if (it.offset < 0 || it.offset + d > n)
        throw py::value_error("mptc._dynamics.set_rows: an item's rows lie outside the stack");
      int full = 0;
      switch (it.kind) {
        case ROWS_JOINT:
          full = static_cast<int>(d);
          if (it.q_idx.size() != it.rows.size() || it.v_idx.size() != it.rows.size() ||
              it.continuous.size() != it.rows.size())
            throw py::value_error("mptc._dynamics.set_rows: a joint item needs one q, v index per row");
          for (std::size_t i = 0; i < it.rows.size(); ++i) {
            const Eigen::Index qi = it.q_idx[i] + (it.continuous[i] ? 1 : 0);
            if (it.q_idx[i] < 0 || qi >= model_.nq || it.v_idx[i] < 0 || it.v_idx[i] >= model_.nv)
              throw py::value_error("mptc._dynamics.set_rows: a joint index is out of range");
          }
          it.n_refs = 3 * d;
          break;
        case ROWS_FRAME: {
          full = 6;
          auto at = std::find(lwa_.begin(), lwa_.end(), static_cast<pin::FrameIndex>(frame));
          if (at == lwa_.end())
            throw py::value_error("mptc._dynamics.set_rows: a frame item's frame is not in frames_lwa");
          it.slot = static_cast<std::size_t>(at - lwa_.begin());
          if (!it.position && !it.orientation)
            throw py::value_error("mptc._dynamics.set_rows: a frame item needs position or orientation");
          it.n_refs = (it.position ? 9 : 0) + (it.orientation ? 15 : 0);
          for (int r : it.rows)
            if ((r < 3 && !it.position) || (r >= 3 && !it.orientation))
              throw py::value_error("mptc._dynamics.set_rows: a frame row has no reference");
          break;
        }
        case ROWS_COM:
          full = 3;
          it.n_refs = 9;
          break;
        case ROWS_ANGULAR_MOMENTUM:
          full = 3;
          it.n_refs = 6;
          if (d != 3) throw py::value_error("mptc._dynamics.set_rows: angular momentum has 3 rows");
          break;
        default:
          throw py::value_error("mptc._dynamics.set_rows: unknown row kind");
      }
      if ((it.kind == ROWS_COM || it.kind == ROWS_ANGULAR_MOMENTUM) && !centroidal_)
        throw py::value_error("mptc._dynamics.set_rows: CoM / momentum rows need centroidal=True");
      for (int r : it.rows)
        if (r < 0 || r >= full) throw py::value_error("mptc._dynamics.set_rows: a row is out of range");
      n_refs += it.n_refs;
      out.push_back(std::move(it));
    }
    items_ = std::move(out);
    n_rows_ = n;
    n_refs_ = n_refs;
  }

  // update(q, v) + (buf, JJ): buf = [x_err | 0 (xd_err) | xd_ref | xdd_ref] (4 n) and
  // JJ = [J; Jdot] (2 n x nv) of the set_rows items, zero on the rows of other tasks
  py::tuple update_rows(const InArray& q_in, const InArray& v_in, const InArray& refs_in) {
    const Eigen::VectorXd q = read_vector(q_in, model_.nq, "q");
    const Eigen::VectorXd v = read_vector(v_in, model_.nv, "v");
    const Eigen::VectorXd refs = read_vector(refs_in, n_refs_, "refs");
    const Eigen::Index n = n_rows_, nv = model_.nv;
    Array buf = new_vector(4 * n);
    Array JJ = new_matrix(2 * n, nv);
    double* b = buf.mutable_data();
    double* jj = JJ.mutable_data();
    {
      py::gil_scoped_release nogil;
      compute(q, v);
      std::fill(b, b + 4 * n, 0.0);
      std::fill(jj, jj + 2 * n * nv, 0.0);
      write_rows(q, refs.data(), b, jj);
    }
    py::tuple out = pack();
    return py::make_tuple(out[0], out[1], out[2], out[3], out[4], out[5], buf, JJ);
  }

  long n_rows() const { return static_cast<long>(n_rows_); }
  long n_refs() const { return static_cast<long>(n_refs_); }

 private:
  py::tuple pack() {
    Array Minv = symmetric_to_numpy(data_.Minv);
    Array tau_g = vec_to_numpy(data_.g);
    Array C = to_numpy(data_.C);
    py::tuple lwa(lwa_.size());
    for (std::size_t k = 0; k < lwa_.size(); ++k) {
      const pin::SE3& M = placements_[k];
      lwa[k] = py::make_tuple(to_numpy(M.rotation()), vec_to_numpy(M.translation()),
                              to_numpy(lwa_J_[k]), to_numpy(lwa_dJ_[k]));
    }
    py::tuple local(local_.size());
    for (std::size_t k = 0; k < local_.size(); ++k) local[k] = to_numpy(local_J_[k]);
    py::object cen = py::none();
    if (centroidal_)
      cen = py::make_tuple(vec_to_numpy(cdata_->com[0]), to_numpy(cdata_->Ag),
                           to_numpy(cdata_->dAg), mass_);
    return py::make_tuple(Minv, tau_g, C, lwa, local, cen);
  }

  // the rows of every item (the compiled Task.write_rows of each built-in kind)
  void write_rows(const Eigen::VectorXd& q, const double* ref, double* buf, double* JJ) const {
    const Eigen::Index n = n_rows_, nv = model_.nv;
    double* x_err = buf;
    double* xd_ref = buf + 2 * n;
    double* xdd_ref = buf + 3 * n;
    using RowMap = Eigen::Map<Eigen::Matrix<double, 1, Eigen::Dynamic>>;
    auto J_row = [&](Eigen::Index r) { return RowMap(JJ + r * nv, nv); };
    auto Jd_row = [&](Eigen::Index r) { return RowMap(JJ + (n + r) * nv, nv); };
    double e[6], vd[6], vdd[6];
    for (const RowItem& it : items_) {
      const Eigen::Index a = it.offset;
      const std::size_t d = it.rows.size();
      switch (it.kind) {
        case ROWS_JOINT:  // x_ref - q, wrapped on the circle for continuous joints
          for (std::size_t i = 0; i < d; ++i) {
            const Eigen::Index r = a + static_cast<Eigen::Index>(i);
            double err = ref[i] - q[it.q_idx[i]];
            if (it.continuous[i]) {
              const double dd = ref[i] - std::atan2(q[it.q_idx[i] + 1], q[it.q_idx[i]]);
              err = std::atan2(std::sin(dd), std::cos(dd));
            }
            x_err[r] = err;
            xd_ref[r] = ref[d + i];
            xdd_ref[r] = ref[2 * d + i];
            J_row(r)[it.v_idx[i]] = 1.0;
          }
          break;
        case ROWS_FRAME: {  // [p_ref - p; log3(R_ref R^T)], LOCAL_WORLD_ALIGNED J, Jdot
          const pin::SE3& M = placements_[it.slot];
          const double* r0 = ref;
          if (it.position) {
            for (int k = 0; k < 3; ++k) {
              e[k] = r0[k] - M.translation()[k];
              vd[k] = r0[3 + k];
              vdd[k] = r0[6 + k];
            }
            r0 += 9;
          }
          if (it.orientation) {
            const Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>> R_ref(r0);
            const Eigen::Matrix3d E = R_ref * M.rotation().transpose();
            const Eigen::Vector3d w = pin::log3(E);
            for (int k = 0; k < 3; ++k) {
              e[3 + k] = w[k];
              vd[3 + k] = r0[9 + k];
              vdd[3 + k] = r0[12 + k];
            }
          }
          for (std::size_t i = 0; i < d; ++i) {
            const int s = it.rows[i];
            const Eigen::Index r = a + static_cast<Eigen::Index>(i);
            x_err[r] = e[s];
            xd_ref[r] = vd[s];
            xdd_ref[r] = vdd[s];
            J_row(r) = lwa_J_[it.slot].row(s);
            Jd_row(r) = lwa_dJ_[it.slot].row(s);
          }
          break;
        }
        case ROWS_COM: {  // c_ref - c, J_com = A_g,lin / m (CentroidalTerms.from_parts)
          const double inv_m = 1.0 / mass_;
          for (std::size_t i = 0; i < d; ++i) {
            const int s = it.rows[i];
            const Eigen::Index r = a + static_cast<Eigen::Index>(i);
            x_err[r] = ref[s] - cdata_->com[0][s];
            xd_ref[r] = ref[3 + s];
            xdd_ref[r] = ref[6 + s];
            J_row(r) = cdata_->Ag.row(s) * inv_m;
            Jd_row(r) = cdata_->dAg.row(s) * inv_m;
          }
          break;
        }
        case ROWS_ANGULAR_MOMENTUM:  // x_err = 0, xd_ref = L_ref, J = A_g,ang
          for (std::size_t i = 0; i < 3; ++i) {
            const Eigen::Index r = a + static_cast<Eigen::Index>(i);
            xd_ref[r] = ref[i];
            xdd_ref[r] = ref[3 + i];
            J_row(r) = cdata_->Ag.row(3 + i);
            Jd_row(r) = cdata_->dAg.row(3 + i);
          }
          break;
      }
      ref += it.n_refs;
    }
  }

 public:
  // M (crba, upper triangle mirrored as the Python binding returns it) at q, on its own Data
  Array mass_matrix(const InArray& q_in) {
    const Eigen::VectorXd q = read_vector(q_in, model_.nq, "q");
    if (!mdata_) mdata_.reset(new Data(model_));
    {
      py::gil_scoped_release nogil;
      // as Ref<const VectorXd>: the template instantiated in libpinocchio_default
      const Eigen::Ref<const Eigen::VectorXd> qr(q);
      pin::crba(model_, *mdata_, qr, pin::Convention::LOCAL);
    }
    return symmetric_to_numpy(mdata_->M);
  }

  py::bytes model_binary() const {
    boost::asio::streambuf sb;
    model_.saveToBinary(sb);
    std::istream is(&sb);
    std::string s((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
    return py::bytes(s);
  }

  int nq() const { return model_.nq; }
  int nv() const { return model_.nv; }
  int nframes() const { return static_cast<int>(model_.nframes); }
  std::vector<long> frames_lwa() const { return {lwa_.begin(), lwa_.end()}; }
  std::vector<long> frames_local() const { return {local_.begin(), local_.end()}; }
  bool centroidal() const { return centroidal_; }
  double mass() const { return pin::computeTotalMass(model_); }

 private:
  void compute(const Eigen::VectorXd& q, const Eigen::VectorXd& v) {
    // the calls of RobotModel.update, in its order (computeCoriolisMatrix last: it leaves
    // data.J, data.dJ and data.oMi of (q, v) for the frame Jacobians)
    pin::computeMinverse(model_, data_, q);
    pin::computeGeneralizedGravity(model_, data_, q);
    pin::computeCoriolisMatrix(model_, data_, q, v);
    if (joint_jacobians_pass_) pin::computeJointJacobiansTimeVariation(model_, data_, q, v);
    for (std::size_t k = 0; k < lwa_.size(); ++k) {
      // RobotModel.frame: updateFramePlacement, getFrameJacobian, getFrameJacobianTimeVariation
      placements_[k] = pin::updateFramePlacement(model_, data_, lwa_[k]);
      // (zeroed first, as the bindings do: only the columns of the frame's joint chain are set)
      lwa_J_[k].setZero();
      pin::getFrameJacobian(model_, data_, lwa_[k], pin::LOCAL_WORLD_ALIGNED, lwa_J_[k]);
      lwa_dJ_[k].setZero();
      pin::getFrameJacobianTimeVariation(model_, data_, lwa_[k], pin::LOCAL_WORLD_ALIGNED,
                                         lwa_dJ_[k]);
    }
    for (std::size_t k = 0; k < local_.size(); ++k) {
      // Contact.generator: getFrameJacobian(LOCAL) (it updates that frame's oMf itself)
      local_J_[k].setZero();
      pin::getFrameJacobian(model_, data_, local_[k], pin::LOCAL, local_J_[k]);
    }
    if (centroidal_) pin::computeCentroidalMapTimeVariation(model_, *cdata_, q, v);
  }

  Model model_;
  Data data_;
  std::unique_ptr<Data> cdata_, mdata_;
  std::vector<pin::FrameIndex> lwa_, local_;
  bool centroidal_;
  bool joint_jacobians_pass_;
  double mass_ = 0.0;
  std::vector<pin::SE3> placements_;
  std::vector<pin::context::Matrix6xs> lwa_J_, lwa_dJ_, local_J_;
  std::vector<RowItem> items_;
  Eigen::Index n_rows_ = 0, n_refs_ = 0;
};

PYBIND11_MODULE(_dynamics, m) {
  m.doc() =
      "The per-tick dynamics pass of mptc.model.RobotModel (Minv, tau_g, C, frame "
      "kinematics, centroidal map) in one call to Pinocchio's C++ (see mptc.dynamics).";
  m.attr("pinocchio_version") = PINOCCHIO_VERSION;
#ifdef MPTC_DYNAMICS_SOURCE_SHA256
  m.attr("source_sha256") = MPTC_DYNAMICS_SOURCE_SHA256;
#endif
#ifdef MPTC_KERNEL_FLAGS
  m.def("build_flags", [] { return std::string(MPTC_KERNEL_FLAGS); });
#endif
  // module_local: an older build of this module (bench/old_vs_new.py) can load beside it
  py::class_<Dynamics>(m, "Dynamics", py::module_local())
      .def(py::init<const py::object&, const std::vector<long>&, const std::vector<long>&, bool,
                    bool>(),
           py::arg("serialized_model"), py::arg("frames_lwa") = std::vector<long>{},
           py::arg("frames_local") = std::vector<long>{}, py::arg("centroidal") = false,
           py::arg("joint_jacobians_pass") = false)
      .def("update", &Dynamics::update, py::arg("q"), py::arg("v"),
           "(Minv, tau_g, C, lwa, local, centroidal) at (q, v); fresh arrays every call. lwa: "
           "per frames_lwa entry (R (3,3), p (3,), J (6,nv), Jdot (6,nv)), LOCAL_WORLD_ALIGNED; "
           "local: per frames_local entry its LOCAL J (6,nv); centroidal: (com (3,), Ag (6,nv), "
           "dAg (6,nv), mass) or None.")
      .def("set_rows", &Dynamics::set_rows, py::arg("n"), py::arg("items"),
           "the rows update_rows writes: n rows in all, items (kind, offset, rows, frame id, "
           "position, orientation, q_idx, v_idx, continuous), see mptc.tasks.base.RowProgram")
      .def("update_rows", &Dynamics::update_rows, py::arg("q"), py::arg("v"), py::arg("refs"),
           "update(q, v) + (buf, JJ): buf = [x_err | zeros | xd_ref | xdd_ref] (4 n), JJ = "
           "[J; Jdot] (2 n, nv) of the set_rows items (zero on the other rows); refs: the "
           "items' references, concatenated (RowProgram.n_refs each)")
      .def_property_readonly("n_rows", &Dynamics::n_rows)
      .def_property_readonly("n_refs", &Dynamics::n_refs)
      .def("mass_matrix", &Dynamics::mass_matrix, py::arg("q"), "M(q) (crba), symmetric (nv, nv)")
      .def("model_binary", &Dynamics::model_binary,
           "the loaded model, re-serialised (Pinocchio binary archive): equal to the input bytes")
      .def_property_readonly("nq", &Dynamics::nq)
      .def_property_readonly("nv", &Dynamics::nv)
      .def_property_readonly("nframes", &Dynamics::nframes)
      .def_property_readonly("frames_lwa", &Dynamics::frames_lwa)
      .def_property_readonly("frames_local", &Dynamics::frames_local)
      .def_property_readonly("centroidal", &Dynamics::centroidal)
      .def_property_readonly("mass", &Dynamics::mass);
}
