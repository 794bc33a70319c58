// Dynamics: a system's Pinocchio data and what the step computes on it besides the terms
// (terms.cpp): the KKT solve, coopid.lie's configuration maps, and the quantities the recording
// reads (coopid.grasp.base_wrenches, coopid.dynamics.total_momentum, kinetic_energy). The linear
// algebra differs from Python's (the KKT solve by its Schur complement along the tree's sparsity,
// kkt.hpp, and Eigen's dense factorisations instead of LAPACK's), so the two paths agree to
// rounding, not bit for bit.
#include "pinocchio_context.hpp"

#include <algorithm>
#include <cmath>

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
  m.St = Eigen::Map<const RowMatrixXd>(s.S, nu, nv).transpose();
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
  // in reversed order (kkt.hpp): column j is the entry nv - 1 - j
  st.first.assign(nv, 0);
  for (int j = 0; j < nv; ++j) {
    int f = j;
    for (int i = 0; i < j; ++i)
      if (on_one_branch(joint_of[nv - 1 - i], joint_of[nv - 1 - j])) {
        f = i;
        break;
      }
    st.first[j] = f;
  }
  for (int k = 0; k < ng; ++k)
    for (int i = 0; i < d; ++i) {
      std::vector<int> cols;
      for (const auto& [c, sign] : m.grasp_cols[k]) cols.push_back(nv - 1 - c);
      st.jc_cols.push_back(cols);
    }
  m.kkt = std::make_unique<Kkt>(st);
}

Dynamics::~Dynamics() = default;

const std::vector<int>& Dynamics::object_cols() const { return impl_->object_cols; }
const std::vector<int>& Dynamics::base_cols() const { return impl_->base_cols; }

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

void Dynamics::kkt_solve(const RowMatrixXd& B, RowMatrixXd& out) {
  Impl& m = *impl_;
  if (m.use_lu) out = m.lu.solve(B);
  else m.kkt->solve(B, out);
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
                       VectorXd& lam, const VectorXd* passive) {
  Impl& m = *impl_;
  if (!m.act_v.empty()) {  // S^T u - h
    m.fb.head(nv) = -t.h;
    for (int i = 0; i < nu; ++i) m.fb[m.act_v[i]] += u[i];
  } else {
    m.fb.head(nv).noalias() = m.St * u;
    m.fb.head(nv) -= t.h;
  }
  if (passive != nullptr) m.fb.head(nv) += *passive;
  m.fb.tail(nc) = -t.drift;
  if (bg_kp != 0.0 || bg_kd != 0.0) m.fb.tail(nc) -= bg_kd * t.vrel + bg_kp * t.perr;
  vdot.resize(nv);
  lam.resize(nc);
  if (m.use_lu) {
    m.fx = m.lu.solve(m.fb);
    vdot = m.fx.head(nv);
    lam = m.fx.tail(nc);
    return;
  }
  m.kkt->solve(m.fb.data(), m.fb.data() + nv, vdot.data(), lam.data());
}

void Dynamics::add_frame_wrench(int frame_id, const double* w, VectorXd& tau) {
  Impl& m = *impl_;
  const auto& frame = m.model.frames[static_cast<pinocchio::FrameIndex>(frame_id)];
  const pinocchio::SE3 oMo = m.data.oMi[frame.parentJoint] * frame.placement;
  Eigen::Vector3d f = Eigen::Vector3d::Zero(), n = Eigen::Vector3d::Zero();
  for (int i = 0; i < d; ++i) {  // the system's axes of (fx fy fz mx my mz)
    const int a = s.axes[i];
    (a < 3 ? f[a] : n[a - 3]) = w[i];
  }
  Eigen::Matrix<double, 6, 1> f0;  // the wrench at the world origin, world axes (the WORLD Jacobian's dual)
  f0.head<3>() = f;
  f0.tail<3>() = n + oMo.translation().cross(f);
  const auto& joint = m.model.joints[frame.parentJoint];
  tau.segment(joint.idx_v(), joint.nv()).noalias() +=
      m.data.J.middleCols(joint.idx_v(), joint.nv()).transpose() * f0;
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

// --- coopid.lie: q (+) theta and Jr(theta)^-1 v, exact on every joint. 1-DoF joints add, planar
// joints use coopid's closed-form SE(2) maps with their series near zero (the constants are
// coopid.lie's SINC_SERIES_BELOW and DEXP_SERIES_BELOW), and any other joint (free-flyer, ...)
// Pinocchio's own integrate and dIntegrate.
namespace {

constexpr double SINC_SERIES_BELOW = 1e-3;
constexpr double DEXP_SERIES_BELOW = 0.2;

double sinc(double h) {
  if (std::fabs(h) < SINC_SERIES_BELOW) {
    const double h2 = h * h;
    return 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0));
  }
  return std::sin(h) / h;
}

// h cot h and (h cot h - 1) / phi for h = phi / 2
void hcot_d(double phi, double& hcot, double& d) {
  const double h = 0.5 * phi;
  if (std::fabs(phi) < DEXP_SERIES_BELOW) {
    const double h2 = h * h;
    d = -h * (1.0 / 6 + h2 * (1.0 / 90 + h2 * (1.0 / 945 + h2 * (1.0 / 9450 + h2 / 93555))));
    hcot = 1.0 + phi * d;
    return;
  }
  hcot = h * std::cos(h) / std::sin(h);
  d = (hcot - 1.0) / phi;
}

}  // namespace

void Dynamics::integrate(const VectorXd& q, const VectorXd& theta, VectorXd& out) {
  Impl& m = *impl_;
  out = q;
  for (int j = 0; j < s.n_vector; ++j) out[s.vector_qv[2 * j]] += theta[s.vector_qv[2 * j + 1]];
  for (int j = 0; j < s.n_planar; ++j) {
    const int iq = s.planar_qv[2 * j], iv = s.planar_qv[2 * j + 1];
    const double x = q[iq], y = q[iq + 1], c = q[iq + 2], sn = q[iq + 3];
    const double rx = theta[iv], ry = theta[iv + 1], phi = theta[iv + 2];
    const double h = 0.5 * phi, k = sinc(h);
    const double vx = k * std::cos(h), vy = k * std::sin(h);
    const double tx = vx * rx - vy * ry, ty = vx * ry + vy * rx;
    const double cp = std::cos(phi), sp = std::sin(phi);
    out[iq] = x + c * tx - sn * ty;
    out[iq + 1] = y + sn * tx + c * ty;
    out[iq + 2] = c * cp - sn * sp;
    out[iq + 3] = sn * cp + c * sp;
  }
  if (s.n_other) {
    pinocchio::integrate(m.model, q, theta, m.qtmp);
    for (int j = 0; j < s.n_other; ++j) {
      const int iq = s.other[4 * j], n = s.other[4 * j + 1];
      out.segment(iq, n) = m.qtmp.segment(iq, n);
    }
  }
}

void Dynamics::dexp_inv(const VectorXd& q, const VectorXd& theta, const VectorXd& v, VectorXd& out) {
  Impl& m = *impl_;
  out = v;
  for (int j = 0; j < s.n_planar; ++j) {
    const int iv = s.planar_qv[2 * j + 1];
    const double rx = theta[iv], ry = theta[iv + 1], phi = theta[iv + 2];
    const double ux = v[iv], uy = v[iv + 1], uz = v[iv + 2];
    const double h = 0.5 * phi;
    double hcot, dd;
    hcot_d(phi, hcot, dd);
    out[iv] = hcot * ux - h * uy - (dd * rx - 0.5 * ry) * uz;
    out[iv + 1] = hcot * uy + h * ux - (dd * ry + 0.5 * rx) * uz;
    out[iv + 2] = uz;
  }
  bool whole = false;  // Pinocchio's dIntegrate of the whole model, computed when a joint needs it
  for (int j = 0; j < s.n_other; ++j) {
    const int nq_j = s.other[4 * j + 1], iv = s.other[4 * j + 2], n = s.other[4 * j + 3];
    if (nq_j == 7 && n == 6) {  // a free joint: its dIntegrate d/dv is Jexp6 of its step, solved by
      // the same LU with partial pivoting at a fixed size (no allocation)
      const Vec6 step = theta.segment<6>(iv);
      Mat6 J;
      pinocchio::Jexp6<pinocchio::SETTO>(pinocchio::MotionRef<const Vec6>(step), J);
      out.segment<6>(iv) = Eigen::PartialPivLU<Mat6>(J).solve(v.segment<6>(iv));
      continue;
    }
    if (!whole) pinocchio::dIntegrate(m.model, q, theta, m.Jdi, pinocchio::ARG1);
    whole = true;
    out.segment(iv, n) = m.Jdi.block(iv, iv, n, n).partialPivLu().solve(v.segment(iv, n));
  }
}

}  // namespace coopid
