// Dynamics::Impl: one system's pinocchio::Model (read only, shared by threads) and a
// pinocchio::Data of its own, with the work arrays of its KKT solve. Included by the units that
// call Pinocchio (dynamics.cpp, lie.cpp); the others see Dynamics only through engine.hpp.
//
// Pinocchio's algorithms are called with the argument types of the explicit instantiations in
// libpinocchio_default (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION declares them extern), so they
// are linked, not compiled again here: configuration and velocity vectors as
// Eigen::Ref<const Eigen::VectorXd> (cref below), Jacobians as Eigen::Matrix<double, 6, -1>.
#pragma once

#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <vector>

#include "engine.hpp"

namespace coopid {

using CRef = Eigen::Ref<const Eigen::VectorXd>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

inline CRef cref(const VectorXd& x) { return CRef(x); }

struct Dynamics::Impl {
  const pinocchio::Model& model;
  pinocchio::Data data;
  // the frames whose placements the step reads (welds, object, base), updated alone
  std::vector<pinocchio::FrameIndex> step_frames;
  bool base_task;
  Mat6X Je, Jg, Jf;
  // the KKT factorisation (Dynamics::factor)
  MatrixXd K, Z, Zd, kw, kg, kx, Jdi, St;
  VectorXd fb, fx, qtmp, w1, g1, x1;
  Eigen::PartialPivLU<MatrixXd> lu;
  Eigen::LLT<MatrixXd> llt_S;
  bool use_lu = false;

  Impl(const CoopidEngineSystem& s, bool base_task_)
      : model(*static_cast<const pinocchio::Model*>(s.model)), data(model), base_task(base_task_) {}
};

}  // namespace coopid
