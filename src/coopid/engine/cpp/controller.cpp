// coopid.controller.CooperativeController.command and the coopid.grasp functions it calls, on
// the terms of the controller's own model.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>

#include "engine.hpp"

namespace coopid {

namespace {

// T's rows [r0, r0 + J.rows()) = J A, J nonzero only in the columns `cols` (a task frame's
// Jacobian: the joints supporting the frame, in order): one product of the blocks when they are
// consecutive (a free or planar joint, a chain), else each entry summed over them
template <typename Derived>
void rows_on(const MatrixXd& J, const Eigen::MatrixBase<Derived>& A, const std::vector<int>& cols, MatrixXd& T,
             int r0) {
  const Eigen::Index rows = J.rows(), n = A.cols(), k = static_cast<Eigen::Index>(cols.size());
  if (k > 0 && cols.back() - cols.front() + 1 == k) {
    T.middleRows(r0, rows).noalias() = J.middleCols(cols.front(), k).lazyProduct(A.middleRows(cols.front(), k));
    return;
  }
  for (Eigen::Index j = 0; j < n; ++j)
    for (Eigen::Index i = 0; i < rows; ++i) {
      double s = 0.0;
      for (const int c : cols) s += J(i, c) * A(c, j);
      T(r0 + i, j) = s;
    }
}

}  // namespace

Controller::Controller(const CoopidEngineSystem& system)
    : s_(system), nv_(system.nv), nu_(system.nu), nc_(system.d * system.ng), d_(system.d),
      ng_(system.ng), ps_(system.spatial ? 7 : 3) {
  rhs_.setZero(nv_ + nc_, nu_ + 1);
  rhs_.topLeftCorner(nv_, nu_) = Eigen::Map<const RowMatrixXd>(s_.S, nu_, nv_).transpose();
}

VectorXd Controller::pose_error(const double* desired, const VectorXd& actual) const {
  return coopid::pose_error(s_.spatial != 0, desired, actual);
}

// coopid.grasp.internal_rows, into L
void Controller::internal_rows(const MatrixXd& G, MatrixXd& L) const {
  const int m = nc_ - d_;
  if (r_->split == 0) {  // an orthonormal basis of null(G): the last columns of the Q of G^T = Q R
    null_basis_rows(G, L);
    return;
  }
  L.setZero(m, nc_);
  for (int k = 0; k < ng_ - 1; ++k) {
    L.block(d_ * k, d_ * k, d_, d_) = G.block(0, d_ * k, d_, d_);
    L.block(d_ * k, nc_ - d_, d_, d_) = -G.block(0, nc_ - d_, d_, d_);
  }
}

MatrixXd Controller::wrench_map(const Terms& t) const {
  MatrixXd W = MatrixXd::Zero(nc_, nc_);
  for (int k = 0; k < ng_; ++k) {
    if (d_ == 3) {
      W.block(3 * k, 3 * k, 2, 2) = -t.rot[k].topLeftCorner<2, 2>();
      W(3 * k + 2, 3 * k + 2) = -1.0;
    } else {
      W.block(6 * k, 6 * k, 3, 3) = -t.rot[k];
      W.block(6 * k + 3, 6 * k + 3, 3, 3) = -t.rot[k];
    }
  }
  return W;
}

// CooperativeController.internal_setpoint (world-aligned)
VectorXd Controller::internal_setpoint(const Terms& t) const {
  VectorXd f = VectorXd::Zero(nc_);
  if (r_->squeeze_mode) {
    if (r_->squeeze == 0.0) return f;
    const int m = s_.spatial ? 3 : 2;
    Eigen::Vector3d dp = t.gpt[1] - t.gpt[0];
    if (!s_.spatial) dp[2] = 0.0;
    const Eigen::Vector3d u = dp / dp.head(m).norm();
    for (int i = 0; i < m; ++i) {
      f[i] = r_->squeeze * u[i];
      f[d_ + i] = -r_->squeeze * u[i];
    }
    return f;
  }
  const double* fo = r_->internal_object;
  if (!s_.spatial) {  // the object's angle from its pose vector, as the controller does
    const double c = std::cos(t.opose[2]), s = std::sin(t.opose[2]);
    for (int k = 0; k < ng_; ++k) {
      const double fx = fo[3 * k], fy = fo[3 * k + 1];
      f[3 * k] = fx * c - fy * s;
      f[3 * k + 1] = fx * s + fy * c;
      f[3 * k + 2] = fo[3 * k + 2];
    }
    return f;
  }
  for (int b = 0; b < 2 * ng_; ++b) f.segment<3>(3 * b) = t.Ro * Eigen::Map<const Eigen::Vector3d>(fo + 3 * b);
  return f;
}

void Controller::affine(const VectorXd& u, VectorXd& vdot, VectorXd& lam) const {
  vdot = sol_.col(nu_).head(nv_);
  vdot.noalias() += sol_.topLeftCorner(nv_, nu_) * u;
  lam = sol_.col(nu_).tail(nc_);
  lam.noalias() += sol_.bottomLeftCorner(nc_, nu_) * u;
}

void Controller::command(int idx, const VectorXd& q, const VectorXd& v, const Terms& t, Dynamics& dyn,
                         VectorXd& u_cmd, VectorXd& u, VectorXd* err_out) {
  const auto& s = s_;
  const auto& r = *r_;
  const int nv = nv_, nu = nu_, nc = nc_, d = d_;
  const double* pose_d = r.traj_pose + static_cast<long>(idx) * ps_;
  const double* vel_d = r.traj_vel + static_cast<long>(idx) * d;
  const double* acc_d = r.traj_acc + static_cast<long>(idx) * d;
  const VectorXd e = pose_error(pose_d, t.opose);
  a_.resize(d);
  for (int i = 0; i < d; ++i) a_[i] = acc_d[i] + r.kd[i] * (vel_d[i] - t.ovel[i]) + r.kp[i] * e[i];
  if (err_out) *err_out = e;

  rhs_.col(nu).head(nv) = -t.h;
  rhs_.col(nu).tail(nc) = -t.drift;
  dyn.kkt_solve(rhs_, sol_);  // [v'; lam] = A u + b
  const auto Av = sol_.topLeftCorner(nv, nu);
  const auto Al = sol_.bottomLeftCorner(nc, nu);
  const auto bv = sol_.col(nu).head(nv);
  const auto bl = sol_.col(nu).tail(nc);

  internal_rows(t.G, Nt_);
  W_ = wrench_map(t);
  NW_.noalias() = Nt_.lazyProduct(W_);
  const int rows = nc + (s.flying ? d : 0);
  T_.resize(rows, nu);
  rt_.resize(rows);
  rows_on(t.Jo, Av, dyn.object_cols(), T_, 0);
  rt_.head(d) = a_ - t.oacc;
  rt_.head(d).noalias() -= t.Jo * bv;
  T_.middleRows(d, nc - d).noalias() = NW_.lazyProduct(Al);
  rt_.segment(d, nc - d).noalias() = Nt_ * internal_setpoint(t);
  rt_.segment(d, nc - d).noalias() -= NW_ * bl;
  if (s.flying) {
    const VectorXd eb = pose_error(r.base_hold, t.bpose);
    VectorXd ab(d);
    for (int i = 0; i < d; ++i) ab[i] = r.base_kp[i] * eb[i] - r.base_kd[i] * t.bvel[i];
    rows_on(t.Jb, Av, dyn.base_cols(), T_, rows - d);
    rt_.tail(d) = ab - t.bacc;
    rt_.tail(d).noalias() -= t.Jb * bv;
  }
  const bool secondary = r.posture && rows < nu;
  if (!secondary && rows == nu) {
    if (!lu_solve(T_, rt_, u_cmd)) rank_deficient += solve_task(T_, rt_, nullptr, nullptr, u_cmd);
  } else if (!secondary && !r.posture) {
    u_cmd = min_norm_lstsq(T_, rt_);
  } else if (!secondary) {
    rank_deficient += solve_task(T_, rt_, nullptr, nullptr, u_cmd);
  } else {
    P_.resize(s.n_arm, nu);
    pq_.resize(s.n_arm);
    for (int i = 0; i < s.n_arm; ++i) {
      const int iq = s.arm_q[i], iv = s.arm_v[i];
      P_.row(i) = Av.row(iv);
      pq_[i] = r.kp_posture * (r.posture_q[i] - q[iq]) - r.kd_posture * v[iv] - bv[iv];
    }
    rank_deficient += solve_task(T_, rt_, &P_, &pq_, u_cmd);
  }
  u.resize(nu);
  for (int i = 0; i < nu; ++i) u[i] = std::min(std::max(u_cmd[i], -r.limit[i]), r.limit[i]);
}

}  // namespace coopid
