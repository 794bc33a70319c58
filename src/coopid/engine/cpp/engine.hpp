// The engine's parts as its translation units share them. Only Eigen is included here: the
// Pinocchio calls live in terms.cpp, dynamics.cpp and model.cpp (behind Dynamics::Impl), so the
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
using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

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
  // ConstraintTerms (M only when Dynamics::fill_mass asked for it)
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
  // same_q: the configuration terms (crba's M, joint placements and Jacobians, the welds'
  // placements, Jc and perr) are already at q (the projection left them there): only the
  // velocity terms and the task frames are computed
  void constraint_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool pose_errors = true,
                        bool same_q = false);
  void full_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool same_q = false);
  // The configuration part of constraint_terms alone: crba at q (M, the joint placements and the
  // world-frame joint Jacobians), the welds' placements, Jc and perr. What the test for a
  // projection and a Gauss-Newton step of it read; constraint_terms with same_q completes the terms
  void grasp_errors(const VectorXd& q, Terms& t);
  // Factors the KKT matrix of `t`, the terms computed last; false when it is singular
  bool factor(Terms& t);
  // t.M from the last crba (constraint_terms keeps it in Pinocchio's data; only the projection
  // and a singular KKT matrix read it)
  void fill_mass(Terms& t);
  // [x; lam] for the matrix factored last, one column per right-hand side (row-major, the layout
  // the solve works in: no copies in or out)
  void kkt_solve(const RowMatrixXd& B, RowMatrixXd& out);
  // The projection's velocity step v - M^-1 Jc^T (Jc M^-1 Jc^T)^-1 Jc v, on the factored terms
  void project_velocity(const Terms& t, VectorXd& v);
  // coopid.disturbances.push_force: adds J^T w to tau for a wrench w (d: world axes at the origin of
  // frame `frame`), at the q of the last constraint_terms / full_terms (whose crba left oMi and J there)
  void add_frame_wrench(int frame, const double* w, VectorXd& tau);
  // forward_dynamics on the factored matrix; `passive`: generalised forces added (the plant's
  // joint damping and friction), or null
  void forward(const Terms& t, const VectorXd& u, double bg_kp, double bg_kd, VectorXd& vdot, VectorXd& lam,
               const VectorXd* passive = nullptr);

  // coopid.lie
  void integrate(const VectorXd& q, const VectorXd& theta, VectorXd& out);
  void dexp_inv(const VectorXd& q, const VectorXd& theta, const VectorXd& v, VectorXd& out);

  // coopid.grasp.base_wrenches (out: na x d); then momentum and kinetic_energy at the same
  // (q, v), from the kinematics its rnea leaves
  void base_wrenches(const VectorXd& q, const VectorXd& v, const VectorXd& vdot, const VectorXd& lam, double* out);
  void momentum(double* out);
  double kinetic_energy();

  // The velocity entries of the joints supporting the object's (base's) frame: Terms::Jo's (Jb's)
  // only nonzero columns
  const std::vector<int>& object_cols() const;
  const std::vector<int>& base_cols() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// min-norm least-squares solution of A x = b (numpy.linalg.lstsq's)
VectorXd min_norm_lstsq(const MatrixXd& A, const VectorXd& b);
// The same for an A of full column rank (m >= n), by Cholesky of A^T A; min_norm_lstsq when
// A^T A is not positive definite
VectorXd least_squares(const MatrixXd& A, const VectorXd& b);
// The same for an A of full row rank, A^T (A A^T)^-1 b by Cholesky; min_norm_lstsq when A A^T is
// not positive definite
VectorXd min_norm_full_rank(const MatrixXd& A, const VectorXd& b);
// coopid.controller.solve_task: u for T u = r with the optional secondary task P u = p;
// returns whether T was rank-deficient
bool solve_task(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* p, VectorXd& u);
// solve_task past its fast paths: the SVD rank test, then the Python function's branches
bool solve_task_svd(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* p, VectorXd& u);
// u = T^-1 r by LU with partial pivoting; false when u is not finite (numpy.linalg.solve's
// LinAlgError)
bool lu_solve(const MatrixXd& T, const VectorXd& r, VectorXd& u);
// The rows of an orthonormal basis of null(G) (G: n x m of full row rank): the last m - n
// columns of the Q of G^T = Q R by Householder reflections, LAPACK's (numpy.linalg.qr's)
void null_basis_rows(const MatrixXd& G, MatrixXd& Nt);

// coopid.controller.CooperativeController with the settings of one run
class Controller {
 public:
  explicit Controller(const CoopidEngineSystem& system);
  // The settings of the next run (gains, limits, set points, the trajectory samples)
  void reset(const CoopidEngineRun& run) {
    r_ = &run;
    rank_deficient = 0;
  }
  // command() at trajectory sample `idx`: commanded and applied inputs, and the object's pose
  // error when err is given. `t` are the terms of the controller's model at (q, v), factored
  // in `dyn` (its model's Dynamics).
  void command(int idx, const VectorXd& q, const VectorXd& v, const Terms& t, Dynamics& dyn, VectorXd& u_cmd,
               VectorXd& u, VectorXd* err);
  // coopid.poses.pose_error(desired, actual)
  VectorXd pose_error(const double* desired, const VectorXd& actual) const;
  // Terms.wrench_map: f = W lam (the wrenches on the object, world axes)
  MatrixXd wrench_map(const Terms& t) const;
  // [v'; lam] = A u + b, the affine map of the last command (the forward dynamics of its terms'
  // KKT matrix without Baumgarte correction, for any input u)
  void affine(const VectorXd& u, VectorXd& vdot, VectorXd& lam) const;
  int rank_deficient = 0;  // calls solved by damped least squares

 private:
  void internal_rows(const MatrixXd& G, MatrixXd& L) const;
  VectorXd internal_setpoint(const Terms& t) const;
  const CoopidEngineSystem& s_;
  const CoopidEngineRun* r_ = nullptr;
  const int nv_, nu_, nc_, d_, ng_, ps_;
  RowMatrixXd rhs_, sol_;  // the affine map's right-hand sides [S^T, -h; 0, -drift] and solution
  MatrixXd Nt_, W_, NW_, T_, P_;  // the task rows and their parts
  VectorXd a_, rt_, pq_;
};

// The pose vector (x, y, gamma) or (xyz, quaternion x y z w) of a frame from its rotation and
// translation (coopid.system.System.pose_vector)
void pose_vector(bool spatial, const Eigen::Matrix3d& R, const Eigen::Vector3d& p, VectorXd& out);
// coopid.poses.pose_error(desired, actual) of pose vectors
VectorXd pose_error(bool spatial, const double* desired, const VectorXd& actual);

}  // namespace coopid
