// The engine's parts as its translation units share them. Only Eigen is included here: the
// Pinocchio calls live in dynamics.cpp, lie.cpp and model.cpp (behind Dynamics::Impl), so the
// other units compile without Pinocchio's headers.
//
// Each part transcribes one Python function (the specification):
//
//   Dynamics::constraint_terms / full_terms   coopid.dynamics.constraint_terms / compute_terms
//   Dynamics::factor / kkt_solve / forward    coopid.dynamics.kkt_solve / forward_dynamics
//   Dynamics::integrate / dexp_inv            coopid.lie.integrate / dexp_inv
//   Dynamics::base_wrenches, momentum, ...    coopid.grasp.base_wrenches, coopid.dynamics
//   Controller::command                       coopid.controller.CooperativeController.command
//   solve_task, min_norm_lstsq                coopid.controller.solve_task, numpy's lstsq
//   Loop (loop.cpp)                           coopid.simulator.closed_loop, project, _record
#pragma once

#include <Eigen/Core>

#include <memory>
#include <vector>

#include "coopid_engine.h"

namespace coopid {

using Eigen::MatrixXd;
using Eigen::VectorXd;

// coopid.controller.RANK_TOLERANCE and solve_task's default damping
constexpr double RANK_TOLERANCE = 1e-10;
constexpr double DAMPING = 1e-6;

// NaN-propagating max |x_i| (numpy's max of abs)
double max_abs(const VectorXd& x);
// Python's float x % y for y > 0, and coopid.controller.wrap_angle
double pymod(double x, double y);
double wrap_angle(double a);

// The closed-chain terms at one state (coopid.dynamics.Terms)
struct Terms {
  // ConstraintTerms
  MatrixXd M, Jc;
  VectorXd h, drift, vrel, perr;
  // the task part of compute_terms
  std::vector<Eigen::Matrix3d> rot;
  std::vector<Eigen::Vector3d> gpt;
  MatrixXd G, Jo, Jb;
  VectorXd opose, ovel, oacc, bpose, bvel, bacc;
  Eigen::Matrix3d Ro;
};

// One system's model with Pinocchio data of its own: the terms at a state, the KKT solve on the
// terms factored last, the configuration maps and the quantities the recording reads.
class Dynamics {
 public:
  // base_task: compute the base frame's task terms (read by a flying base's controller, station
  // keeping and the recording only)
  Dynamics(const CoopidEngineSystem& system, bool base_task);
  ~Dynamics();
  Dynamics(const Dynamics&) = delete;
  Dynamics& operator=(const Dynamics&) = delete;

  const CoopidEngineSystem& s;
  const int nq, nv, nu, nc, d, ng, ps;  // ps: pose size (3 or 7)

  // pose_errors: also the grasp pose errors perr (log6), which a held Runge-Kutta stage needs
  // only for Baumgarte correction
  void constraint_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool pose_errors = true);
  void full_terms(const VectorXd& q, const VectorXd& v, Terms& t);
  // Factors the KKT matrix of `t`, the terms computed last; false when it is singular
  bool factor(const Terms& t);
  // [x; lam] for the matrix factored last, one column per right-hand side
  void kkt_solve(const MatrixXd& B, MatrixXd& out);
  void kkt_solve(const VectorXd& b, VectorXd& out);
  // forward_dynamics on the factored matrix
  void forward(const Terms& t, const VectorXd& u, double bg_kp, double bg_kd, VectorXd& vdot, VectorXd& lam);

  // coopid.lie
  void integrate(const VectorXd& q, const VectorXd& theta, VectorXd& out);
  void dexp_inv(const VectorXd& q, const VectorXd& theta, const VectorXd& v, VectorXd& out);

  // coopid.grasp.base_wrenches (out: na x d); then momentum and kinetic_energy at the same
  // (q, v), from the kinematics its rnea leaves
  void base_wrenches(const VectorXd& q, const VectorXd& v, const VectorXd& vdot, const VectorXd& lam, double* out);
  void momentum(double* out);
  double kinetic_energy();

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// min-norm least-squares solution of A x = b (numpy.linalg.lstsq's)
VectorXd min_norm_lstsq(const MatrixXd& A, const VectorXd& b);
// coopid.controller.solve_task: u for T u = r with the optional secondary task P u = p;
// returns whether T was rank-deficient
bool solve_task(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* p, VectorXd& u);
// u = T^-1 r by LU with partial pivoting; false when u is not finite (numpy.linalg.solve's
// LinAlgError)
bool lu_solve(const MatrixXd& T, const VectorXd& r, VectorXd& u);

// coopid.controller.CooperativeController with the settings of one run
class Controller {
 public:
  Controller(const CoopidEngineSystem& system, const CoopidEngineRun& run);
  // command() at trajectory sample `idx`: commanded and applied inputs, and the object's pose
  // error when err is given. `t` are the terms of the controller's model at (q, v), factored
  // in `dyn` (its model's Dynamics).
  void command(int idx, const VectorXd& q, const VectorXd& v, const Terms& t, Dynamics& dyn, VectorXd& u_cmd,
               VectorXd& u, VectorXd* err);
  // coopid.poses.pose_error(desired, actual)
  VectorXd pose_error(const double* desired, const VectorXd& actual) const;
  // Terms.wrench_map: f = W lam (the wrenches on the object, world axes)
  MatrixXd wrench_map(const Terms& t) const;
  int rank_deficient = 0;  // calls solved by damped least squares

 private:
  MatrixXd internal_rows(const MatrixXd& G) const;
  VectorXd internal_setpoint(const Terms& t) const;
  const CoopidEngineSystem& s_;
  const CoopidEngineRun& r_;
  const int nv_, nu_, nc_, d_, ng_, ps_;
  MatrixXd rhs_, sol_;  // the affine map's right-hand sides [S^T, -h; 0, -drift] and solution
};

// The pose vector (x, y, gamma) or (xyz, quaternion x y z w) of a frame from its rotation and
// translation (coopid.system.System.pose_vector)
void pose_vector(bool spatial, const Eigen::Matrix3d& R, const Eigen::Vector3d& p, VectorXd& out);

}  // namespace coopid
