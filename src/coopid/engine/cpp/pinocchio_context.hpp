// Dynamics::Impl: one system's pinocchio::Model (read only, shared by threads) and a
// pinocchio::Data of its own, with the work arrays of its KKT solve. Included by the units that
// call Pinocchio's algorithms (terms.cpp, dynamics.cpp); the others see Dynamics only through
// engine.hpp.
//
// Pinocchio's algorithms are called with the argument types of the explicit instantiations in
// libpinocchio_default (PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION declares them extern), so they
// are linked, not compiled again here: configuration and velocity vectors as
// Eigen::Ref<const Eigen::VectorXd> (cref below), Jacobians as Eigen::Matrix<double, 6, -1>.
#pragma once

#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/spatial.hpp>

#include <Eigen/LU>

#include <vector>

#include "engine.hpp"
#include "kkt.hpp"

namespace coopid {

using CRef = Eigen::Ref<const Eigen::VectorXd>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;

inline CRef cref(const VectorXd& x) { return CRef(x); }

struct Dynamics::Impl {
  const pinocchio::Model& model;
  pinocchio::Data data;
  // the frames whose placements the step reads, updated alone: the welds' (every stage), the
  // object's and base's (full_terms); the joints whose bias accelerations their frames read
  std::vector<pinocchio::FrameIndex> weld_frames, task_frames;
  std::vector<pinocchio::JointIndex> accel_joints;
  bool base_task;
  // The columns of each weld's J_e - J_g in the world-frame joint Jacobian data.J (the joints
  // supporting one frame and not the other; the common ones cancel), with their signs, and the
  // columns supporting the object and base frames
  std::vector<std::vector<std::pair<int, double>>> grasp_cols;
  std::vector<int> object_cols, base_cols;
  // the KKT factorisation (Dynamics::factor): the skyline Schur complement, or LU of the whole
  // matrix when that does not apply
  std::unique_ptr<Kkt> kkt;
  bool use_lu = false;
  MatrixXd K, Jdi, St;
  std::vector<int> act_v;  // the velocity entry of each input when S is a selection (else empty)
  VectorXd fb, fx, qtmp, g1, a1, l1;
  Eigen::PartialPivLU<MatrixXd> lu;

  Impl(const CoopidEngineSystem& s, bool base_task_)
      : model(*static_cast<const pinocchio::Model*>(s.model)), data(model), base_task(base_task_) {}
};

}  // namespace coopid
