// Dynamics' closed-chain terms: coopid.dynamics.constraint_terms and compute_terms on Pinocchio's
// C++ API, with the pieces of them the projection reads alone (see engine.hpp).
//
// The same Pinocchio quantities as the Python functions: M, h and the bias accelerations of
// computeAllTerms, here from the two algorithms that compute them (crba in the WORLD convention
// and nonLinearEffects); the weld rows and the task Jacobians from the world-frame joint Jacobian
// crba leaves (what Pinocchio's getFrameJacobian reads), frame velocities and accelerations in
// LOCAL and LOCAL_WORLD_ALIGNED axes, log6 and log3.
#include "pinocchio_context.hpp"

#include <cmath>

namespace coopid {

namespace {

// Grasp k's rows of Jc = J_e - X J_g, with the LOCAL frame Jacobians J_e = Ad(eMo) J^0_e,
// J_g = Ad(gMo) J^0_g of the world-frame joint Jacobian J^0 (Pinocchio's getFrameJacobian):
// X J_g = Ad(eMo) J^0_g, so Jc = Ad(eMo) (J^0_e - J^0_g), whose columns are those of the joints
// supporting one frame and not the other. Jc's other entries are left as they are (zero).
void weld_rows(const Dynamics& dyn, const Dynamics::Impl& m, int k, const pinocchio::SE3& oMe, MatrixXd& Jc) {
  const int d = dyn.d;
  const Eigen::Matrix3d& R = oMe.rotation();
  const Eigen::Vector3d& p = oMe.translation();
  const bool planar = d == 3 && dyn.s.axes[0] == 0 && dyn.s.axes[1] == 1 && dyn.s.axes[2] == 5;
  const bool full = d == 6 && dyn.s.axes[0] == 0 && dyn.s.axes[1] == 1 && dyn.s.axes[2] == 2 && dyn.s.axes[3] == 3 &&
                    dyn.s.axes[4] == 4 && dyn.s.axes[5] == 5;
  const Eigen::Matrix3d Rt = R.transpose();
  for (const auto& [c, sign] : m.grasp_cols[k]) {
    // oMe.actInv of the column (v_0, w): (R^T (v_0 - p x w), R^T w), its d kept components
    const double* col = m.data.J.data() + 6 * static_cast<long>(c);
    const Eigen::Vector3d w(col[3], col[4], col[5]);
    const Eigen::Vector3d lin = Eigen::Vector3d(col[0], col[1], col[2]) - p.cross(w);
    double* out = &Jc(d * k, c);  // the d rows of this column, contiguous (column-major)
    if (planar) {  // (vx, vy, wz)
      out[0] = sign * R.col(0).dot(lin);
      out[1] = sign * R.col(1).dot(lin);
      out[2] = sign * R.col(2).dot(w);
      continue;
    }
    if (full) {  // all six components, in order: R^T lin and R^T w
      Eigen::Map<Eigen::Vector3d> top(out), bottom(out + 3);
      top.noalias() = sign * (Rt * lin);
      bottom.noalias() = sign * (Rt * w);
      continue;
    }
    for (int i = 0; i < d; ++i) {
      const int a = dyn.s.axes[i];
      out[i] = sign * (a < 3 ? R.col(a).dot(lin) : R.col(a - 3).dot(w));
    }
  }
}

}  // namespace

void Dynamics::grasp_errors(const VectorXd& q, Terms& t) {
  Impl& m = *impl_;
  pinocchio::crba(m.model, m.data, cref(q), pinocchio::Convention::WORLD);  // WORLD: also oMi and J
  for (const auto f : m.weld_frames) pinocchio::updateFramePlacement(m.model, m.data, f);
  if (t.Jc.rows() != nc || t.Jc.cols() != nv) t.Jc.setZero(nc, nv);  // weld_rows fills the same entries each time
  t.perr.resize(nc);
  for (int k = 0; k < ng; ++k) {
    const pinocchio::SE3& oMe = m.data.oMf[s.ee_frame[k]];
    weld_rows(*this, m, k, oMe, t.Jc);
    const Vec6 lg = pinocchio::log6(m.data.oMf[s.obj_frame[k]].actInv(oMe)).toVector();
    for (int i = 0; i < d; ++i) t.perr[d * k + i] = lg[s.axes[i]];
  }
}

void Dynamics::fill_mass(Terms& t) {
  t.M = impl_->data.M;
  t.M.triangularView<Eigen::StrictlyLower>() = t.M.transpose();  // crba fills the upper part
}

void Dynamics::constraint_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool pose_errors, bool same_q) {
  Impl& m = *impl_;
  const auto& model = m.model;
  auto& data = m.data;
  // What computeAllTerms gives the Python function, from the two algorithms that compute it:
  // crba (M, the joint placements and the world-frame joint Jacobians) and nonLinearEffects
  // (h, the joint velocities and a_gf, the bias accelerations with gravity). The bias
  // accelerations at zero joint acceleration that the frame accelerations read are
  // a_i = a_gf_i - oMi^-1 (-g), gravity being a pure linear acceleration of the world frame.
  if (!same_q) pinocchio::crba(model, data, cref(q), pinocchio::Convention::WORLD);  // WORLD: also oMi and J
  pinocchio::nonLinearEffects(model, data, cref(q), cref(v));
  // (only for the joints whose frames the step reads; M stays in data.M until fill_mass)
  const pinocchio::Motion minus_g = -model.gravity;
  data.a[0].setZero();
  for (const auto i : m.accel_joints) data.a[i] = data.a_gf[i] - data.oMi[i].actInv(minus_g);
  // same_q: the projection left the welds' placements, Jc and perr at q (Dynamics::grasp_errors)
  if (!same_q)
    for (const auto f : m.weld_frames) pinocchio::updateFramePlacement(model, data, f);
  t.h = data.nle;
  if (t.Jc.rows() != nc || t.Jc.cols() != nv) t.Jc.setZero(nc, nv);  // weld_rows fills the same entries each time
  t.drift.resize(nc);
  t.vrel.resize(nc);
  t.perr.resize(nc);
  for (int k = 0; k < ng; ++k) {
    const auto fe = static_cast<pinocchio::FrameIndex>(s.ee_frame[k]);
    const auto fg = static_cast<pinocchio::FrameIndex>(s.obj_frame[k]);
    const pinocchio::SE3& oMe = data.oMf[fe];
    const pinocchio::SE3 gMe = data.oMf[fg].actInv(oMe);
    const pinocchio::SE3 eMg = gMe.inverse();  // X = Ad(eMg): motion in g's frame -> e's frame
    if (!same_q) weld_rows(*this, m, k, oMe, t.Jc);
    const pinocchio::Motion ve = pinocchio::getFrameVelocity(model, data, fe, pinocchio::LOCAL);
    const pinocchio::Motion Xvg = eMg.act(pinocchio::getFrameVelocity(model, data, fg, pinocchio::LOCAL));
    const pinocchio::Motion rel = ve - Xvg;  // Jc v, all six components
    const pinocchio::Motion ae = pinocchio::getFrameAcceleration(model, data, fe, pinocchio::LOCAL);
    const pinocchio::Motion ag = pinocchio::getFrameAcceleration(model, data, fg, pinocchio::LOCAL);
    const Vec6 dr = (ae - eMg.act(ag) + rel.cross(Xvg)).toVector();
    const Vec6 rv = rel.toVector();
    const Vec6 lg = pose_errors && !same_q ? pinocchio::log6(gMe).toVector() : Vec6::Zero();
    for (int i = 0; i < d; ++i) {
      const int a = s.axes[i], row = d * k + i;
      t.drift[row] = dr[a];
      t.vrel[row] = rv[a];
      if (!same_q) t.perr[row] = lg[a];
    }
  }
}

void pose_vector(bool spatial, const Eigen::Matrix3d& R, const Eigen::Vector3d& p, VectorXd& out) {
  if (!spatial) {
    out.resize(3);
    out << p[0], p[1], std::atan2(R(1, 0), R(0, 0));
    return;
  }
  out.resize(7);
  out.head<3>() = p;
  const Eigen::Quaterniond qt(R);
  out.tail<4>() = qt.coeffs();  // x, y, z, w (pinocchio.SE3ToXYZQUAT)
}

namespace {

// compute_terms' task(fid): the pose, twist, Jacobian and classical acceleration of a frame
// in LOCAL_WORLD_ALIGNED axes, its system.axes rows. The Jacobian's columns are those of the
// world-frame joint Jacobian of the joints supporting the frame, moved to the frame's origin p:
// (v_0 - p x w, w).
void task_frame(Dynamics& dyn, Dynamics::Impl& m, int fid, const std::vector<int>& cols, const VectorXd& v,
                VectorXd& pose, VectorXd& vel, MatrixXd& J, VectorXd& acc) {
  const auto f = static_cast<pinocchio::FrameIndex>(fid);
  const pinocchio::SE3& oMf = m.data.oMf[f];
  const Eigen::Vector3d& p = oMf.translation();
  J.setZero(dyn.d, dyn.nv);
  for (const int c : cols) {
    Vec6 col = m.data.J.col(c);
    col.head<3>() -= p.cross(col.tail<3>());
    for (int i = 0; i < dyn.d; ++i) J(i, c) = col[dyn.s.axes[i]];
  }
  const Vec6 a =
      pinocchio::getFrameClassicalAcceleration(m.model, m.data, f, pinocchio::LOCAL_WORLD_ALIGNED).toVector();
  acc.resize(dyn.d);
  for (int i = 0; i < dyn.d; ++i) acc[i] = a[dyn.s.axes[i]];
  vel.noalias() = J * v;
  pose_vector(dyn.s.spatial, oMf.rotation(), oMf.translation(), pose);
}

}  // namespace

void Dynamics::full_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool same_q) {
  Impl& m = *impl_;
  constraint_terms(q, v, t, true, same_q);
  auto& data = m.data;
  for (const auto f : m.task_frames) pinocchio::updateFramePlacement(m.model, data, f);
  t.rot.resize(ng);
  t.gpt.resize(ng);
  t.G.setZero(d, nc);
  const pinocchio::SE3& oMo = data.oMf[s.object_frame];
  for (int k = 0; k < ng; ++k) {
    const pinocchio::SE3& oMe = data.oMf[s.ee_frame[k]];
    const pinocchio::SE3& oMg = data.oMf[s.obj_frame[k]];
    t.rot[k] = oMe.rotation();
    t.gpt[k] = oMg.translation();
    const Eigen::Vector3d r = oMg.translation() - oMo.translation();
    if (d == 3) {
      t.G.block(0, 3 * k, 3, 3) << 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -r[1], r[0], 1.0;
    } else {  // f_o = f, tau_o = tau + r x f
      t.G.block(0, 6 * k, 6, 6).setIdentity();
      t.G.block(3, 6 * k, 3, 3) = pinocchio::skew(r);
    }
  }
  t.Ro = oMo.rotation();
  task_frame(*this, m, s.object_frame, m.object_cols, v, t.opose, t.ovel, t.Jo, t.oacc);
  if (m.base_task) task_frame(*this, m, s.base_frame, m.base_cols, v, t.bpose, t.bvel, t.Jb, t.bacc);
}


// --- coopid.poses.pose_error(desired, actual): (x, y, gamma) with gamma wrapped, or
// (p_d - p, log3(R_d R^T)) from the quaternions
VectorXd pose_error(bool spatial, const double* desired, const VectorXd& actual) {
  if (!spatial) {
    VectorXd e(3);
    for (int i = 0; i < 3; ++i) e[i] = desired[i] - actual[i];
    e[2] = wrap_angle(e[2]);
    return e;
  }
  VectorXd e(6);
  Eigen::Quaterniond qd(desired[6], desired[3], desired[4], desired[5]);
  Eigen::Quaterniond qa(actual[6], actual[3], actual[4], actual[5]);
  qd.normalize();
  qa.normalize();
  for (int i = 0; i < 3; ++i) e[i] = desired[i] - actual[i];
  const Eigen::Matrix3d E = qd.toRotationMatrix() * qa.toRotationMatrix().transpose();
  e.tail<3>() = pinocchio::log3(E);
  return e;
}

}  // namespace coopid
