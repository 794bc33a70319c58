// Dynamics: coopid.dynamics on Pinocchio's C++ API (see engine.hpp for the correspondence).
//
// The same Pinocchio quantities as the Python functions: M, h and the bias accelerations of
// computeAllTerms, here from the two algorithms that compute them (crba in the WORLD convention
// and nonLinearEffects); frame Jacobians and accelerations in LOCAL and LOCAL_WORLD_ALIGNED
// axes; log6; rnea with external forces, computeCentroidalMomentum, computeKineticEnergy. The
// linear algebra differs (the KKT solve by its Schur complement along the tree's sparsity,
// kkt.hpp, and Eigen's dense factorisations instead of LAPACK's), so the two paths agree to
// rounding, not bit for bit.
#include <pinocchio/algorithm/jacobian.hpp>

#include "pinocchio_context.hpp"

#include <algorithm>

namespace coopid {

namespace {

// The velocity columns of the joints supporting joint j (the universe excluded)
std::vector<int> support_cols(const pinocchio::Model& model, pinocchio::JointIndex j) {
  std::vector<int> cols;
  for (const auto s : model.supports[j])
    for (int i = 0; s > 0 && i < model.nvs[s]; ++i) cols.push_back(model.idx_vs[s] + i);
  return cols;
}

}  // namespace

Dynamics::Dynamics(const CoopidEngineSystem& system, bool base_task)
    : s(system), nq(system.nq), nv(system.nv), nu(system.nu), nc(system.d * system.ng), d(system.d),
      ng(system.ng), ps(system.spatial ? 7 : 3), impl_(new Impl(system, base_task)) {
  Impl& m = *impl_;
  const auto& model = m.model;
  m.K.setZero(nv + nc, nv + nc);
  m.qtmp.resize(nq);
  m.Jdi.setZero(nv, nv);
  m.St = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(s.S, nu, nv)
             .transpose();
  m.fb.resize(nv + nc);
  // the velocity entry each input drives, when S selects one per input (coopid's S always does)
  for (int i = 0; i < nu && m.act_v.size() == static_cast<size_t>(i); ++i) {
    int found = -1, ones = 0;
    for (int j = 0; j < nv; ++j)
      if (m.St(j, i) != 0.0) {
        ++ones;
        found = m.St(j, i) == 1.0 ? j : -2;
      }
    if (ones == 1 && found >= 0) m.act_v.push_back(found);
  }
  if (m.act_v.size() != static_cast<size_t>(nu)) m.act_v.clear();
  auto add = [&m](std::vector<pinocchio::FrameIndex>& frames, int f) {
    const auto fi = static_cast<pinocchio::FrameIndex>(f);
    if (std::find(frames.begin(), frames.end(), fi) == frames.end()) frames.push_back(fi);
    const auto j = m.model.frames[fi].parentJoint;
    if (j > 0 && std::find(m.accel_joints.begin(), m.accel_joints.end(), j) == m.accel_joints.end())
      m.accel_joints.push_back(j);
  };
  for (int k = 0; k < ng; ++k) {
    add(m.weld_frames, s.ee_frame[k]);
    add(m.weld_frames, s.obj_frame[k]);
    const auto e = support_cols(model, model.frames[s.ee_frame[k]].parentJoint);
    const auto g = support_cols(model, model.frames[s.obj_frame[k]].parentJoint);
    std::vector<std::pair<int, double>> cols;
    for (const int c : e)
      if (std::find(g.begin(), g.end(), c) == g.end()) cols.emplace_back(c, 1.0);
    for (const int c : g)
      if (std::find(e.begin(), e.end(), c) == e.end()) cols.emplace_back(c, -1.0);
    m.grasp_cols.push_back(cols);
  }
  add(m.task_frames, s.object_frame);
  add(m.task_frames, s.base_frame);
  m.object_cols = support_cols(model, model.frames[s.object_frame].parentJoint);
  m.base_cols = support_cols(model, model.frames[s.base_frame].parentJoint);
  KktStructure st;  // M(i, j) may be nonzero when the joints of i and j are on one branch
  st.nv = nv;
  st.nc = nc;
  std::vector<int> joint_of(nv, 0);
  for (int j = 1; j < model.njoints; ++j)
    for (int k = 0; k < model.nvs[j]; ++k) joint_of[model.idx_vs[j] + k] = j;
  auto on_one_branch = [&model](int a, int b) {
    const auto& sb = model.supports[b];
    const auto& sa = model.supports[a];
    return std::find(sb.begin(), sb.end(), static_cast<pinocchio::JointIndex>(a)) != sb.end() ||
           std::find(sa.begin(), sa.end(), static_cast<pinocchio::JointIndex>(b)) != sa.end();
  };
  st.first.assign(nv, 0);
  for (int j = 0; j < nv; ++j) {
    int f = j;
    for (int i = 0; i < j; ++i)
      if (on_one_branch(joint_of[i], joint_of[j])) {
        f = i;
        break;
      }
    st.first[j] = f;
  }
  for (int k = 0; k < ng; ++k)
    for (int i = 0; i < d; ++i) {
      std::vector<int> cols;
      for (const auto& [c, sign] : m.grasp_cols[k]) cols.push_back(c);
      st.jc_cols.push_back(cols);
    }
  m.kkt = std::make_unique<Kkt>(st);
}

Dynamics::~Dynamics() = default;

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
    for (int i = 0; i < d; ++i) {
      const int a = dyn.s.axes[i];
      out[i] = sign * (a < 3 ? R.col(a).dot(lin) : R.col(a - 3).dot(w));
    }
  }
}

}  // namespace

void Dynamics::grasp_errors(const VectorXd& q, Terms& t) {
  Impl& m = *impl_;
  pinocchio::computeJointJacobians(m.model, m.data, cref(q));  // oMi and J^0, as crba WORLD leaves them
  for (const auto f : m.weld_frames) pinocchio::updateFramePlacement(m.model, m.data, f);
  t.Jc.setZero(nc, nv);
  t.perr.resize(nc);
  for (int k = 0; k < ng; ++k) {
    const pinocchio::SE3& oMe = m.data.oMf[s.ee_frame[k]];
    weld_rows(*this, m, k, oMe, t.Jc);
    const Vec6 lg = pinocchio::log6(m.data.oMf[s.obj_frame[k]].actInv(oMe)).toVector();
    for (int i = 0; i < d; ++i) t.perr[d * k + i] = lg[s.axes[i]];
  }
}

void Dynamics::mass_matrix(const VectorXd& q, Terms& t) {
  pinocchio::crba(impl_->model, impl_->data, cref(q), pinocchio::Convention::WORLD);
  fill_mass(t);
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
    weld_rows(*this, m, k, oMe, t.Jc);
    const pinocchio::Motion ve = pinocchio::getFrameVelocity(model, data, fe, pinocchio::LOCAL);
    const pinocchio::Motion Xvg = eMg.act(pinocchio::getFrameVelocity(model, data, fg, pinocchio::LOCAL));
    const pinocchio::Motion rel = ve - Xvg;  // Jc v, all six components
    const pinocchio::Motion ae = pinocchio::getFrameAcceleration(model, data, fe, pinocchio::LOCAL);
    const pinocchio::Motion ag = pinocchio::getFrameAcceleration(model, data, fg, pinocchio::LOCAL);
    const Vec6 dr = (ae - eMg.act(ag) + rel.cross(Xvg)).toVector();
    const Vec6 rv = rel.toVector();
    const Vec6 lg = pose_errors ? pinocchio::log6(gMe).toVector() : Vec6::Zero();
    for (int i = 0; i < d; ++i) {
      const int a = s.axes[i], row = d * k + i;
      t.drift[row] = dr[a];
      t.vrel[row] = rv[a];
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

// The KKT matrix [[M, -Jc^T], [Jc, 0]] of coopid.dynamics.kkt_matrix, factored by its Schur
// complement along the tree's sparsity (kkt.hpp). An M or a Schur complement that is not
// positive definite falls back to LU with partial pivoting of the whole matrix,
// numpy.linalg.solve's method, which reports an exactly singular matrix (a zero pivot) as numpy
// raises LinAlgError. Called right after constraint_terms / full_terms of `t`, whose crba left M
// in data.M.
bool Dynamics::factor(Terms& t) {
  Impl& m = *impl_;
  m.use_lu = !m.kkt->factor(m.data.M, t.Jc);  // crba left M's upper triangle in data.M
  if (!m.use_lu) return true;
  fill_mass(t);
  m.K.topLeftCorner(nv, nv) = t.M;
  m.K.topRightCorner(nv, nc) = -t.Jc.transpose();
  m.K.bottomLeftCorner(nc, nv) = t.Jc;
  m.K.bottomRightCorner(nc, nc).setZero();
  m.lu.compute(m.K);
  return (m.lu.matrixLU().diagonal().array() != 0.0).all();
}

void Dynamics::kkt_solve(const MatrixXd& B, MatrixXd& out) {
  Impl& m = *impl_;
  if (m.use_lu) out = m.lu.solve(B);
  else m.kkt->solve(B, out);
}

void Dynamics::kkt_solve(const VectorXd& b, VectorXd& out) {
  Impl& m = *impl_;
  if (m.use_lu) {
    out = m.lu.solve(b);
    return;
  }
  out.resize(nv + nc);
  m.kkt->solve(b.data(), b.data() + nv, out.data(), out.data() + nv);
}

// v - M^-1 Jc^T (Jc M^-1 Jc^T)^-1 Jc v on the factored terms: [a; l] of the right-hand side
// [0; Jc v] has a = M^-1 Jc^T S^-1 Jc v
void Dynamics::project_velocity(const Terms& t, VectorXd& v) {
  Impl& m = *impl_;
  if (m.use_lu) {  // the Python function's solves
    const Eigen::PartialPivLU<MatrixXd> luM(t.M);
    const MatrixXd MinvJt = luM.solve(t.Jc.transpose());
    v -= MinvJt * (t.Jc * MinvJt).partialPivLu().solve(t.Jc * v);
    return;
  }
  m.g1.noalias() = t.Jc * v;
  m.a1.resize(nv);
  m.l1.resize(nc);
  m.kkt->solve(nullptr, m.g1.data(), m.a1.data(), m.l1.data());
  v -= m.a1;
}

void Dynamics::forward(const Terms& t, const VectorXd& u, double bg_kp, double bg_kd, VectorXd& vdot,
                       VectorXd& lam) {
  Impl& m = *impl_;
  if (!m.act_v.empty()) {  // S^T u - h
    m.fb.head(nv) = -t.h;
    for (int i = 0; i < nu; ++i) m.fb[m.act_v[i]] += u[i];
  } else {
    m.fb.head(nv).noalias() = m.St * u;
    m.fb.head(nv) -= t.h;
  }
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
