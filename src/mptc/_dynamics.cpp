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
  py::class_<Dynamics>(m, "Dynamics")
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
