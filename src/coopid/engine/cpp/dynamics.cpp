// Dynamics: coopid.dynamics on Pinocchio's C++ API (see engine.hpp for the correspondence).
//
// The same Pinocchio quantities as the Python functions: M, h and the bias accelerations of
// computeAllTerms, here from the two algorithms that compute them (crba in the WORLD convention
// and nonLinearEffects); frame Jacobians and accelerations in LOCAL and LOCAL_WORLD_ALIGNED
// axes; log6; rnea with external forces, computeCentroidalMomentum, computeKineticEnergy. The
// linear algebra differs (Pinocchio's sparse Cholesky of M, Eigen's dense factorisations), so
// the two paths agree to rounding, not bit for bit.
#include "pinocchio_context.hpp"

#include <algorithm>

namespace coopid {

Dynamics::Dynamics(const CoopidEngineSystem& system, bool base_task)
    : s(system), nq(system.nq), nv(system.nv), nu(system.nu), nc(system.d * system.ng), d(system.d),
      ng(system.ng), ps(system.spatial ? 7 : 3), impl_(new Impl(system, base_task)) {
  Impl& m = *impl_;
  m.Je.resize(6, nv);
  m.Jg.resize(6, nv);
  m.Jf.resize(6, nv);
  m.K.setZero(nv + nc, nv + nc);
  m.qtmp.resize(nq);
  m.Jdi.setZero(nv, nv);
  m.St = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(s.S, nu, nv)
             .transpose();
  m.fb.resize(nv + nc);
  auto add = [&m](int f) {
    const auto fi = static_cast<pinocchio::FrameIndex>(f);
    if (std::find(m.step_frames.begin(), m.step_frames.end(), fi) == m.step_frames.end()) m.step_frames.push_back(fi);
  };
  for (int k = 0; k < ng; ++k) {
    add(s.ee_frame[k]);
    add(s.obj_frame[k]);
  }
  add(s.object_frame);
  add(s.base_frame);
}

Dynamics::~Dynamics() = default;

void Dynamics::constraint_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool pose_errors) {
  Impl& m = *impl_;
  const auto& model = m.model;
  auto& data = m.data;
  // What computeAllTerms gives the Python function, from the two algorithms that compute it:
  // crba (M, the joint placements and the world-frame joint Jacobians) and nonLinearEffects
  // (h, the joint velocities and a_gf, the bias accelerations with gravity). The bias
  // accelerations at zero joint acceleration that the frame accelerations read are
  // a_i = a_gf_i - oMi^-1 (-g), gravity being a pure linear acceleration of the world frame.
  pinocchio::crba(model, data, cref(q), pinocchio::Convention::WORLD);  // WORLD: also oMi and J
  pinocchio::nonLinearEffects(model, data, cref(q), cref(v));
  const pinocchio::Motion minus_g = -model.gravity;
  data.a[0].setZero();
  for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
    data.a[i] = data.a_gf[i] - data.oMi[i].actInv(minus_g);
  for (const auto f : m.step_frames) pinocchio::updateFramePlacement(model, data, f);
  t.M = data.M;
  t.M.triangularView<Eigen::StrictlyLower>() = t.M.transpose();  // crba fills the upper part
  t.h = data.nle;
  t.Jc.resize(nc, nv);
  t.drift.resize(nc);
  t.vrel.resize(nc);
  t.perr.resize(nc);
  for (int k = 0; k < ng; ++k) {
    const auto fe = static_cast<pinocchio::FrameIndex>(s.ee_frame[k]);
    const auto fg = static_cast<pinocchio::FrameIndex>(s.obj_frame[k]);
    const pinocchio::SE3 gMe = data.oMf[fg].actInv(data.oMf[fe]);
    const Mat6 X = gMe.inverse().toActionMatrix();
    m.Je.setZero();
    m.Jg.setZero();
    pinocchio::getFrameJacobian(model, data, fe, pinocchio::LOCAL, m.Je);
    pinocchio::getFrameJacobian(model, data, fg, pinocchio::LOCAL, m.Jg);
    const Vec6 ve = m.Je * v, vg = m.Jg * v;
    const Vec6 Xvg = X * vg;
    const Vec6 rel = ve - Xvg;
    const Vec6 ae = pinocchio::getFrameAcceleration(model, data, fe, pinocchio::LOCAL).toVector();
    const Vec6 ag = pinocchio::getFrameAcceleration(model, data, fg, pinocchio::LOCAL).toVector();
    const Vec6 dr = ae - X * ag + pinocchio::Motion(rel).cross(pinocchio::Motion(Xvg)).toVector();
    const Vec6 lg = pose_errors ? pinocchio::log6(gMe).toVector() : Vec6::Zero();
    m.Jf.noalias() = m.Je - X * m.Jg;
    for (int i = 0; i < d; ++i) {
      const int a = s.axes[i], row = d * k + i;
      t.Jc.row(row) = m.Jf.row(a);
      t.drift[row] = dr[a];
      t.vrel[row] = rel[a];
      t.perr[row] = lg[a];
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
// in LOCAL_WORLD_ALIGNED axes, its system.axes rows
void task_frame(Dynamics& dyn, Dynamics::Impl& m, int fid, const VectorXd& v, VectorXd& pose, VectorXd& vel,
                MatrixXd& J, VectorXd& acc) {
  const auto f = static_cast<pinocchio::FrameIndex>(fid);
  m.Jf.setZero();
  pinocchio::getFrameJacobian(m.model, m.data, f, pinocchio::LOCAL_WORLD_ALIGNED, m.Jf);
  const Vec6 a =
      pinocchio::getFrameClassicalAcceleration(m.model, m.data, f, pinocchio::LOCAL_WORLD_ALIGNED).toVector();
  J.resize(dyn.d, dyn.nv);
  acc.resize(dyn.d);
  for (int i = 0; i < dyn.d; ++i) {
    J.row(i) = m.Jf.row(dyn.s.axes[i]);
    acc[i] = a[dyn.s.axes[i]];
  }
  vel = J * v;
  const pinocchio::SE3& oMf = m.data.oMf[f];
  pose_vector(dyn.s.spatial, oMf.rotation(), oMf.translation(), pose);
}

}  // namespace

void Dynamics::full_terms(const VectorXd& q, const VectorXd& v, Terms& t) {
  Impl& m = *impl_;
  constraint_terms(q, v, t);
  const auto& data = m.data;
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
  task_frame(*this, m, s.object_frame, v, t.opose, t.ovel, t.Jo, t.oacc);
  if (m.base_task) task_frame(*this, m, s.base_frame, v, t.bpose, t.bvel, t.Jb, t.bacc);
}

// The KKT matrix [[M, -Jc^T], [Jc, 0]] of coopid.dynamics.kkt_matrix, factored by its Schur
// complement: M = U D U^T by Pinocchio's sparse Cholesky along the kinematic tree
// (cholesky::decompose; U unit upper triangular, dense solves), Z = U^-1 Jc^T, and
// Jc M^-1 Jc^T = Z^T D^-1 Z by a dense Cholesky. An M or a Schur complement that is not positive
// definite falls back to LU with partial pivoting of the whole matrix, numpy.linalg.solve's
// method, which reports an exactly singular matrix (a zero pivot) as numpy raises LinAlgError.
// Called right after constraint_terms / full_terms of `t`, whose crba left M in data.M.
bool Dynamics::factor(const Terms& t) {
  Impl& m = *impl_;
  pinocchio::cholesky::decompose(m.model, m.data);
  if ((m.data.D.array() > 0).all() && m.data.Dinv.allFinite()) {
    m.Z = m.data.U.triangularView<Eigen::UnitUpper>().solve(t.Jc.transpose());
    m.Zd.noalias() = m.data.Dinv.asDiagonal() * m.Z;
    m.llt_S.compute(m.Z.transpose() * m.Zd);
    if (m.llt_S.info() == Eigen::Success) {
      m.use_lu = false;
      return true;
    }
  }
  m.use_lu = true;
  m.K.topLeftCorner(nv, nv) = t.M;
  m.K.topRightCorner(nv, nc) = -t.Jc.transpose();
  m.K.bottomLeftCorner(nc, nv) = t.Jc;
  m.K.bottomRightCorner(nc, nc).setZero();
  m.lu.compute(m.K);
  return (m.lu.matrixLU().diagonal().array() != 0.0).all();
}

// lam = S^-1 (g - Z^T D^-1 U^-1 f), x = U^-T D^-1 (U^-1 f + Z lam) for B = [f; g]
void Dynamics::kkt_solve(const MatrixXd& B, MatrixXd& out) {
  Impl& m = *impl_;
  if (m.use_lu) {
    out = m.lu.solve(B);
    return;
  }
  out.resize(nv + nc, B.cols());
  m.kw = m.data.U.triangularView<Eigen::UnitUpper>().solve(B.topRows(nv));
  m.kg.noalias() = B.bottomRows(nc);
  m.kx.noalias() = m.data.Dinv.asDiagonal() * m.kw;
  m.kg.noalias() -= m.Z.transpose() * m.kx;
  out.bottomRows(nc) = m.llt_S.solve(m.kg);
  m.kw.noalias() += m.Z * out.bottomRows(nc);
  m.kx.noalias() = m.data.Dinv.asDiagonal() * m.kw;
  out.topRows(nv) = m.data.U.transpose().triangularView<Eigen::UnitLower>().solve(m.kx);
}

void Dynamics::kkt_solve(const VectorXd& b, VectorXd& out) {
  Impl& m = *impl_;
  if (m.use_lu) {
    out = m.lu.solve(b);
    return;
  }
  out.resize(nv + nc);
  m.w1 = m.data.U.triangularView<Eigen::UnitUpper>().solve(b.head(nv));
  m.g1 = b.tail(nc);
  m.x1.noalias() = m.data.Dinv.asDiagonal() * m.w1;
  m.g1.noalias() -= m.Z.transpose() * m.x1;
  out.tail(nc) = m.llt_S.solve(m.g1);
  m.w1.noalias() += m.Z * out.tail(nc);
  m.x1.noalias() = m.data.Dinv.asDiagonal() * m.w1;
  out.head(nv) = m.data.U.transpose().triangularView<Eigen::UnitLower>().solve(m.x1);
}

void Dynamics::forward(const Terms& t, const VectorXd& u, double bg_kp, double bg_kd, VectorXd& vdot,
                       VectorXd& lam) {
  Impl& m = *impl_;
  m.fb.head(nv).noalias() = m.St * u;
  m.fb.head(nv) -= t.h;
  m.fb.tail(nc) = -t.drift;
  if (bg_kp != 0.0 || bg_kd != 0.0) m.fb.tail(nc) -= bg_kd * t.vrel + bg_kp * t.perr;
  kkt_solve(m.fb, m.fx);
  vdot = m.fx.head(nv);
  lam = m.fx.tail(nc);
}

// coopid.grasp.base_wrenches
void Dynamics::base_wrenches(const VectorXd& q, const VectorXd& v, const VectorXd& vdot, const VectorXd& lam,
                             double* out) {
  Impl& m = *impl_;
  const auto& model = m.model;
  auto& data = m.data;
  // data holds oMi (crba) and oMf of the step frames at q (constraint_terms)
  std::vector<pinocchio::Force> fext(static_cast<size_t>(model.njoints), pinocchio::Force::Zero());
  for (int k = 0; k < ng; ++k) {
    Vec6 l6 = Vec6::Zero();
    for (int i = 0; i < d; ++i) l6[s.axes[i]] = lam[d * k + i];
    const auto& fe = model.frames[s.ee_frame[k]];
    const auto& fg = model.frames[s.obj_frame[k]];
    fext[fe.parentJoint] += fe.placement.act(pinocchio::Force(l6));
    const pinocchio::SE3 jMe = data.oMi[fg.parentJoint].actInv(data.oMf[s.ee_frame[k]]);
    fext[fg.parentJoint] += jMe.act(pinocchio::Force(-l6));
  }
  pinocchio::rnea(model, data, cref(q), cref(v), cref(vdot), fext);
  const pinocchio::SE3& oMb = data.oMf[s.base_frame];
  for (int a = 0; a < s.na; ++a) {
    const int jid = s.arm_root[a];
    const Vec6 f = oMb.actInv(data.oMi[jid]).act(pinocchio::Force(-data.f[jid])).toVector();
    for (int i = 0; i < d; ++i) out[d * a + i] = f[s.axes[i]];
  }
}

// coopid.dynamics.total_momentum: linear, and angular about the world origin
void Dynamics::momentum(double* out) {
  Impl& m = *impl_;
  const pinocchio::Force& hg = pinocchio::computeCentroidalMomentum(m.model, m.data);  // data.v, liMi: rnea's
  const Eigen::Vector3d c = m.data.com[0];
  const Eigen::Vector3d lin = hg.linear(), ang = hg.angular();
  if (s.spatial) {
    const Eigen::Vector3d L = ang + c.cross(lin);
    for (int i = 0; i < 3; ++i) {
      out[i] = lin[i];
      out[3 + i] = L[i];
    }
  } else {
    out[0] = lin[0];
    out[1] = lin[1];
    out[2] = ang[2] + c[0] * lin[1] - c[1] * lin[0];
  }
}

double Dynamics::kinetic_energy() { return pinocchio::computeKineticEnergy(impl_->model, impl_->data); }

}  // namespace coopid
