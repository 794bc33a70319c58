// Compiled closed loop of coopid.simulate with a CooperativeController (coopid/engine).
//
// The Python modules are the specification, one function here per function there:
//
//   constraint_terms / full_terms   coopid.dynamics.constraint_terms / compute_terms
//   factor / kkt_solve / forward    coopid.dynamics.kkt_solve / forward_dynamics (the KKT
//                                   system by its Schur complement, LU when singular)
//   controller                      coopid.controller.CooperativeController.command/_task
//   solve_task                      coopid.controller.solve_task
//   integrate / dexp_inv            coopid.lie (exact SE(2) with series near zero; Pinocchio's
//                                   own maps for free-flyer and other joints)
//   project                         coopid.simulator.project
//   run                             coopid.simulator.simulate (the loop, its checks, its
//                                   recording: the arrays of SimulationResult)
//
// The same Pinocchio quantities (M, h and the bias accelerations of computeAllTerms, from crba
// and nonLinearEffects; frame Jacobians and accelerations in LOCAL and
// LOCAL_WORLD_ALIGNED axes, log6, computeCentroidalMomentum, computeKineticEnergy, rnea with
// external forces), the same formulas and the same order of operations; the linear algebra is
// Pinocchio's sparse Cholesky of M and Eigen's factorisations (Cholesky, LU with partial
// pivoting, column-pivoted QR, SVD, complete orthogonal decomposition) rather than LAPACK's,
// so the two paths agree to rounding level, not bit for bit. Any
// number of arms and joints, planar (d = 3 rows per grasp) and spatial (d = 6) systems and
// every base mode share one code path: sizes are run-time.
#include <pinocchio/algorithm/centroidal.hpp>
#include <pinocchio/algorithm/cholesky.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/energy.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/spatial.hpp>

#include "../native/model_shims.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <exception>
#include <limits>
#include <vector>

extern "C" {

// The system: index sets and frames (coopid/engine/plan.py builds it from a coopid System).
struct CoopidEngineSystem {
  int nq, nv, nu, ng, na, d, spatial, flying;
  const int* axes;        // d spatial-vector components kept (0..5, linear first)
  const int* ee_frame;    // ng end-effector frames
  const int* obj_frame;   // ng object grasp frames
  int object_frame, base_frame;
  const double* S;        // nu x nv actuation map, row-major
  int n_arm;              // arm joints (the posture task's)
  const int* arm_q;
  const int* arm_v;
  const int* arm_root;    // na first joint of each arm
  int n_vector;           // 1-DoF joints: q[iq] += theta[iv]
  const int* vector_qv;   // n_vector x (iq, iv)
  int n_planar;           // planar joints: coopid's SE(2) exponential
  const int* planar_qv;   // n_planar x (iq, iv)
  int n_other;            // other joints (free-flyer, ...): Pinocchio's integrate / dIntegrate
  const int* other;       // n_other x (iq, nq, iv, nv)
};

// One run: the controller's settings, the integrator's and the trajectory samples.
struct CoopidEngineRun {
  int n_steps;
  int hold;               // steps between controller samples; 0: continuous (every stage)
  int record;             // 1: every SimulationResult array; 0: only the errors (fitness)
  int station_keeping;    // errors also hold the base pose error (record == 0)
  double dt, projection_tolerance, divergence_residual, max_state, bg_kp, bg_kd;
  const double* q0;
  const double* v0;
  const double* kp;       // d
  const double* kd;       // d
  const double* base_kp;  // d
  const double* base_kd;  // d
  const double* limit;    // nu
  const double* base_hold;  // pose vector (3 or 7) the flying base holds
  int squeeze_mode;       // 1: scalar squeeze between two grasps, 0: internal_object
  double squeeze;
  const double* internal_object;  // nc, object axes
  int split;              // 0 minimum-norm, 1 equal shares
  int posture;            // posture task of redundant arms
  double kp_posture, kd_posture;
  const double* posture_q;  // n_arm
  int traj_stride;        // samples per step: 1 (t_k), or 3 (t_k, t_k + dt/2, t_k + dt)
  const double* traj_pose;  // (n_steps * stride + 1) x pose size
  const double* traj_vel;   // ... x d
  const double* traj_acc;   // ... x d
};

// What a run returns (arrays of n_steps + 1 rows, the first `rows` filled).
struct CoopidEngineOut {
  double *q, *v, *object_pose, *object_velocity, *base_pose, *base_velocity, *joint_torque,
      *commanded_torque, *grasp_wrench, *motion_wrench, *internal_wrench, *base_wrench,
      *constraint_residual, *velocity_residual, *momentum, *kinetic_energy;
  double* errors;         // (n_steps + 1) x n_vars absolute errors (record == 0), or null
  int rows;               // samples filled
  int status;             // 0 ok, 1 grasp residual after projection, 2 non-finite controller
                          // output, 3 state diverged in a step
  int fail_step;          // sample at which it stopped
  int projections;
  int rank_deficient;     // controller calls solved by damped least squares
  double residual;        // status 1: the residual
};
}

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Mat6X = Eigen::Matrix<double, 6, Eigen::Dynamic>;
using pinocchio::SE3;
using pinocchio::Motion;
using pinocchio::Force;

constexpr double RANK_TOLERANCE = 1e-10;  // coopid.controller.RANK_TOLERANCE
constexpr double DAMPING = 1e-6;          // coopid.controller.solve_task's default
// min |R_ii| / |R_00| of a column-pivoted QR of an m-column matrix above which
// sigma_min / sigma_max > RANK_TOLERANCE: sigma_min >= 3 |R_mm| / sqrt(4^m + 6m - 1) >= |R_mm| 2^-m
// (Faddeev, Kublanovskaya and Faddeeva) and sigma_max <= sqrt(m) |R_00|.
double qr_rank_margin(Eigen::Index m) { return RANK_TOLERANCE * std::ldexp(1.0, static_cast<int>(m)) * std::sqrt(double(m)); }
constexpr double SINC_SERIES_BELOW = 1e-3;  // coopid.lie
constexpr double DEXP_SERIES_BELOW = 0.2;

double max_abs(const VectorXd& x) {  // NaN-propagating max |x_i| (numpy's max of abs)
  double m = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::fabs(x[i]);
    if (std::isnan(a)) return a;
    m = std::max(m, a);
  }
  return m;
}

// Python's float x % y for y > 0
double pymod(double x, double y) {
  double r = std::fmod(x, y);
  if (r != 0.0) {
    if (r < 0) r += y;
  } else {
    r = std::copysign(0.0, y);
  }
  return r;
}

double wrap_angle(double a) { return pymod(a + M_PI, 2 * M_PI) - M_PI; }

// --- coopid.lie -------------------------------------------------------------------------
double sinc(double h) {
  if (std::fabs(h) < SINC_SERIES_BELOW) {
    const double h2 = h * h;
    return 1.0 - h2 / 6.0 * (1.0 - h2 / 20.0 * (1.0 - h2 / 42.0));
  }
  return std::sin(h) / h;
}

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

struct Problem {
  const pinocchio::Model* model;
  CoopidEngineSystem s;
  CoopidEngineRun r;
  int nc, ps;  // constraint rows, pose size
};

struct Terms {
  // constraint part
  MatrixXd M, Jc;
  VectorXd h, drift, vrel, perr;
  // task part
  std::vector<Eigen::Matrix3d> rot;
  std::vector<Eigen::Vector3d> gpt;
  MatrixXd G, Jo, Jb;
  VectorXd opose, ovel, oacc, bpose, bvel, bacc;
  Eigen::Matrix3d Ro;
};

struct Worker {
  const Problem& p;
  const pinocchio::Model& model;
  pinocchio::Data data;
  int nv, nu, nc, d, ng;
  Mat6X Je, Jg, Jf;
  MatrixXd K, rhs, St;  // rhs: the controller's [S^T, -h; 0, -drift], its S^T block set once
  VectorXd fb;  // forward's right-hand side
  Eigen::PartialPivLU<MatrixXd> lu;
  Eigen::LLT<MatrixXd> llt_S;
  MatrixXd Z, Zd, sol, kw, kg, kx;
  VectorXd fx;
  bool use_lu = false;
  VectorXd qtmp;
  MatrixXd Jdi;
  VectorXd q0, v0, kth[4], kv[4], theta, qi, vi, ui, uc, lami;  // the RKMK4 stages
  int rank_deficient = 0;
  // The frames whose placements the step reads (welds, object, base): updated alone, not all
  // of the model's frames (63 for the Panda pair; 7 of them are read)
  std::vector<pinocchio::FrameIndex> step_frames;
  // The base's task terms are read by a flying base's controller, station keeping and the
  // recording only
  bool base_task = true;

  explicit Worker(const Problem& prob)
      : p(prob), model(*prob.model), data(*prob.model), nv(prob.s.nv), nu(prob.s.nu), nc(prob.nc),
        d(prob.s.d), ng(prob.s.ng) {
    Je.resize(6, nv);
    Jg.resize(6, nv);
    Jf.resize(6, nv);
    K.setZero(nv + nc, nv + nc);
    qtmp.resize(prob.s.nq);
    Jdi.setZero(nv, nv);
    rhs.setZero(nv + nc, nu + 1);
    rhs.topLeftCorner(nv, nu) =
        Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(prob.s.S, nu, nv).transpose();
    St = rhs.topLeftCorner(nv, nu);
    fb.resize(nv + nc);
    auto add = [this](int f) {
      const auto fi = static_cast<pinocchio::FrameIndex>(f);
      if (std::find(step_frames.begin(), step_frames.end(), fi) == step_frames.end()) step_frames.push_back(fi);
    };
    for (int k = 0; k < ng; ++k) {
      add(prob.s.ee_frame[k]);
      add(prob.s.obj_frame[k]);
    }
    add(prob.s.object_frame);
    add(prob.s.base_frame);
    base_task = prob.r.record || prob.s.flying || prob.r.station_keeping;
  }

  // ---- coopid.lie.integrate / dexp_inv ------------------------------------------------
  void integrate(const VectorXd& q, const VectorXd& theta, VectorXd& out) {
    out = q;
    const auto& s = p.s;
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
      pinocchio::integrate(model, q, theta, qtmp);
      for (int j = 0; j < s.n_other; ++j) {
        const int iq = s.other[4 * j], nq = s.other[4 * j + 1];
        out.segment(iq, nq) = qtmp.segment(iq, nq);
      }
    }
  }

  void dexp_inv(const VectorXd& q, const VectorXd& theta, const VectorXd& v, VectorXd& out) {
    out = v;
    const auto& s = p.s;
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
    if (s.n_other) {
      pinocchio::dIntegrate(model, q, theta, Jdi, pinocchio::ARG1);
      for (int j = 0; j < s.n_other; ++j) {
        const int iv = s.other[4 * j + 2], n = s.other[4 * j + 3];
        out.segment(iv, n) = Jdi.block(iv, iv, n, n).partialPivLu().solve(v.segment(iv, n));
      }
    }
  }

  // ---- coopid.dynamics -----------------------------------------------------------------
  // pose_errors: also the grasp pose errors perr (log6), which a held Runge-Kutta stage needs
  // only for Baumgarte correction
  void constraint_terms(const VectorXd& q, const VectorXd& v, Terms& t, bool pose_errors = true) {
    // What computeAllTerms gives the Python function, from the two algorithms that compute it:
    // crba (M, the joint placements and the world-frame joint Jacobians) and nonLinearEffects
    // (h, the joint velocities and a_gf, the bias accelerations with gravity). The bias
    // accelerations at zero joint acceleration that the frame accelerations read are
    // a_i = a_gf_i - oMi^-1 (-g), gravity being a pure linear acceleration of the world frame.
    pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);  // WORLD: also oMi and J
    pinocchio::nonLinearEffects(model, data, q, v);
    const Motion minus_g = -model.gravity;
    data.a[0].setZero();
    for (pinocchio::JointIndex i = 1; i < static_cast<pinocchio::JointIndex>(model.njoints); ++i)
      data.a[i] = data.a_gf[i] - data.oMi[i].actInv(minus_g);
    for (const auto f : step_frames) pinocchio::updateFramePlacement(model, data, f);
    t.M = data.M;
    t.M.triangularView<Eigen::StrictlyLower>() = t.M.transpose();  // crba fills the upper part
    t.h = data.nle;
    t.Jc.resize(nc, nv);
    t.drift.resize(nc);
    t.vrel.resize(nc);
    t.perr.resize(nc);
    for (int k = 0; k < ng; ++k) {
      const auto fe = static_cast<pinocchio::FrameIndex>(p.s.ee_frame[k]);
      const auto fg = static_cast<pinocchio::FrameIndex>(p.s.obj_frame[k]);
      const SE3 gMe = data.oMf[fg].actInv(data.oMf[fe]);
      const Mat6 X = gMe.inverse().toActionMatrix();
      Je.setZero();
      Jg.setZero();
      pinocchio::getFrameJacobian(model, data, fe, pinocchio::LOCAL, Je);
      pinocchio::getFrameJacobian(model, data, fg, pinocchio::LOCAL, Jg);
      const Vec6 ve = Je * v, vg = Jg * v;
      const Vec6 Xvg = X * vg;
      const Vec6 rel = ve - Xvg;
      const Vec6 ae = pinocchio::getFrameAcceleration(model, data, fe, pinocchio::LOCAL).toVector();
      const Vec6 ag = pinocchio::getFrameAcceleration(model, data, fg, pinocchio::LOCAL).toVector();
      const Vec6 dr = ae - X * ag + Motion(rel).cross(Motion(Xvg)).toVector();
      const Vec6 lg = pose_errors ? pinocchio::log6(gMe).toVector() : Vec6::Zero();
      Jf.noalias() = Je - X * Jg;
      for (int i = 0; i < d; ++i) {
        const int a = p.s.axes[i], row = d * k + i;
        t.Jc.row(row) = Jf.row(a);
        t.drift[row] = dr[a];
        t.vrel[row] = rel[a];
        t.perr[row] = lg[a];
      }
    }
  }

  void pose_vector(const SE3& M, VectorXd& out) const {
    if (!p.s.spatial) {
      out.resize(3);
      const auto& R = M.rotation();
      out << M.translation()[0], M.translation()[1], std::atan2(R(1, 0), R(0, 0));
      return;
    }
    out.resize(7);
    out.head<3>() = M.translation();
    const Eigen::Quaterniond qt(M.rotation());
    out.tail<4>() = qt.coeffs();  // x, y, z, w (pinocchio.SE3ToXYZQUAT)
  }

  void task_frame(int fid, const VectorXd& v, VectorXd& pose, VectorXd& vel, MatrixXd& J,
                  VectorXd& acc) {
    const auto f = static_cast<pinocchio::FrameIndex>(fid);
    Jf.setZero();
    pinocchio::getFrameJacobian(model, data, f, pinocchio::LOCAL_WORLD_ALIGNED, Jf);
    const Vec6 a =
        pinocchio::getFrameClassicalAcceleration(model, data, f, pinocchio::LOCAL_WORLD_ALIGNED).toVector();
    J.resize(d, nv);
    acc.resize(d);
    for (int i = 0; i < d; ++i) {
      J.row(i) = Jf.row(p.s.axes[i]);
      acc[i] = a[p.s.axes[i]];
    }
    vel = J * v;
    pose_vector(data.oMf[f], pose);
  }

  void full_terms(const VectorXd& q, const VectorXd& v, Terms& t) {
    constraint_terms(q, v, t);
    t.rot.resize(ng);
    t.gpt.resize(ng);
    t.G.setZero(d, nc);
    const SE3& oMo = data.oMf[p.s.object_frame];
    for (int k = 0; k < ng; ++k) {
      const SE3& oMe = data.oMf[p.s.ee_frame[k]];
      const SE3& oMg = data.oMf[p.s.obj_frame[k]];
      t.rot[k] = oMe.rotation();
      t.gpt[k] = oMg.translation();
      const Eigen::Vector3d r = oMg.translation() - oMo.translation();
      if (d == 3) {
        t.G.block(0, 3 * k, 3, 3) << 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, -r[1], r[0], 1.0;
      } else {
        t.G.block(0, 6 * k, 6, 6).setIdentity();
        t.G.block(3, 6 * k, 3, 3) = pinocchio::skew(r);
      }
    }
    t.Ro = oMo.rotation();
    task_frame(p.s.object_frame, v, t.opose, t.ovel, t.Jo, t.oacc);
    if (base_task) task_frame(p.s.base_frame, v, t.bpose, t.bvel, t.Jb, t.bacc);
  }

  // The KKT matrix [[M, -Jc^T], [Jc, 0]] of coopid.dynamics.kkt_matrix, factored by its Schur
  // complement: M = U D U^T by Pinocchio's sparse Cholesky along the kinematic tree
  // (cholesky::decompose; U unit upper triangular, dense solves), Z = U^-1 Jc^T, and Jc M^-1 Jc^T = Z^T D^-1 Z by a dense Cholesky.
  // An M or a Schur complement that is not positive definite (a singular system) falls back
  // to LU with partial pivoting of the whole matrix, numpy.linalg.solve's method.
  // Called right after constraint_terms / full_terms of `t`, whose crba left M in data.M.
  void factor(const Terms& t) {
    pinocchio::cholesky::decompose(model, data);
    if ((data.D.array() > 0).all() && data.Dinv.allFinite()) {
      Z = data.U.triangularView<Eigen::UnitUpper>().solve(t.Jc.transpose());
      Zd.noalias() = data.Dinv.asDiagonal() * Z;
      llt_S.compute(Z.transpose() * Zd);
      if (llt_S.info() == Eigen::Success) {
        use_lu = false;
        return;
      }
    }
    use_lu = true;
    K.topLeftCorner(nv, nv) = t.M;
    K.topRightCorner(nv, nc) = -t.Jc.transpose();
    K.bottomLeftCorner(nc, nv) = t.Jc;
    K.bottomRightCorner(nc, nc).setZero();
    lu.compute(K);
  }

  // [x; lam] with [[M, -Jc^T], [Jc, 0]] [x; lam] = B for the matrix factored last (coopid.dynamics.kkt_solve):
  // lam = S^-1 (g - Z^T D^-1 U^-1 f), x = U^-T D^-1 (U^-1 f + Z lam)
  template <class MB, class MO>
  void kkt_solve(const MB& B, MO& out) {
    if (use_lu) {
      out = lu.solve(B);
      return;
    }
    out.resize(nv + nc, B.cols());
    kw = data.U.triangularView<Eigen::UnitUpper>().solve(B.topRows(nv));
    kg.noalias() = B.bottomRows(nc);
    kx.noalias() = data.Dinv.asDiagonal() * kw;
    kg.noalias() -= Z.transpose() * kx;
    out.bottomRows(nc) = llt_S.solve(kg);
    kw.noalias() += Z * out.bottomRows(nc);
    kx.noalias() = data.Dinv.asDiagonal() * kw;
    out.topRows(nv) = data.U.transpose().triangularView<Eigen::UnitLower>().solve(kx);
  }

  // coopid.dynamics.forward_dynamics, on the factored KKT matrix
  void forward(const Terms& t, const VectorXd& u, VectorXd& vdot, VectorXd& lam) {
    fb.head(nv).noalias() = St * u;
    fb.head(nv) -= t.h;
    fb.tail(nc) = -t.drift;
    if (p.r.bg_kp != 0.0 || p.r.bg_kd != 0.0) fb.tail(nc) -= p.r.bg_kd * t.vrel + p.r.bg_kp * t.perr;
    kkt_solve(fb, fx);
    vdot = fx.head(nv);
    lam = fx.tail(nc);
  }

  // coopid.poses.pose_error
  VectorXd pose_error(const double* desired, const VectorXd& actual) const {
    if (!p.s.spatial) {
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

  // coopid.grasp.internal_rows
  MatrixXd internal_rows(const MatrixXd& G) const {
    const int m = nc - d;
    if (p.r.split == 0) {  // an orthonormal basis of null(G): the last columns of the Q of G^T = Q R
      const Eigen::HouseholderQR<MatrixXd> qr(G.transpose());
      const MatrixXd Q = qr.householderQ();
      return Q.rightCols(m).transpose();
    }
    MatrixXd L = MatrixXd::Zero(m, nc);
    for (int k = 0; k < ng - 1; ++k) {
      L.block(d * k, d * k, d, d) = G.block(0, d * k, d, d);
      L.block(d * k, nc - d, d, d) = -G.block(0, nc - d, d, d);
    }
    return L;
  }

  // Terms.wrench_map: f = W lam (f the wrenches on the object, world axes)
  MatrixXd wrench_map(const Terms& t) const {
    MatrixXd W = MatrixXd::Zero(nc, nc);
    for (int k = 0; k < ng; ++k) {
      if (d == 3) {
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
  VectorXd internal_setpoint(const Terms& t) const {
    VectorXd f = VectorXd::Zero(nc);
    if (p.r.squeeze_mode) {
      if (p.r.squeeze == 0.0) return f;
      const int m = p.s.spatial ? 3 : 2;
      Eigen::Vector3d dp = t.gpt[1] - t.gpt[0];
      if (!p.s.spatial) dp[2] = 0.0;
      const Eigen::Vector3d u = dp / dp.head(m).norm();
      for (int i = 0; i < m; ++i) {
        f[i] = p.r.squeeze * u[i];
        f[d + i] = -p.r.squeeze * u[i];
      }
      return f;
    }
    const double* fo = p.r.internal_object;
    if (!p.s.spatial) {  // the object's angle from its pose vector, as the controller does
      const double c = std::cos(t.opose[2]), s = std::sin(t.opose[2]);
      for (int k = 0; k < ng; ++k) {
        const double fx = fo[3 * k], fy = fo[3 * k + 1];
        f[3 * k] = fx * c - fy * s;
        f[3 * k + 1] = fx * s + fy * c;
        f[3 * k + 2] = fo[3 * k + 2];
      }
      return f;
    }
    for (int b = 0; b < 2 * ng; ++b)
      f.segment<3>(3 * b) = t.Ro * Eigen::Map<const Eigen::Vector3d>(fo + 3 * b);
    return f;
  }

  static VectorXd min_norm_lstsq(const MatrixXd& A, const VectorXd& b) {
    if (A.cols() == 0) return VectorXd::Zero(0);
    return A.completeOrthogonalDecomposition().solve(b);
  }

  // coopid.controller.solve_task; returns whether T was rank-deficient
  bool solve_task(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* pp, VectorXd& u) {
    const Eigen::Index m = T.rows(), n = T.cols();
    if (m == n && P == nullptr) {
      u = T.partialPivLu().solve(r);
      if (u.allFinite()) return false;
    }
    if (m < n && m > 0) {
      // Fast path for a T of clearly full row rank: with the column-pivoted QR T^T Pi = Q R,
      // min_i |R_ii| > qr_rank_margin(m) |R_00| proves that the SVD's rank test would pass; then u_0 = Q_1 R_1^-T Pi^T r is the minimum-norm solution and Q_2 an
      // orthonormal basis of null(T), which give the same u as the SVD's. Otherwise the SVD
      // decides, as in the Python function.
      const Eigen::ColPivHouseholderQR<MatrixXd> qr(T.transpose());
      const MatrixXd& QR = qr.matrixQR();
      double rmin = std::numeric_limits<double>::infinity();
      for (Eigen::Index i = 0; i < m; ++i) rmin = std::min(rmin, std::fabs(QR(i, i)));
      if (rmin > qr_rank_margin(m) * std::fabs(QR(0, 0))) {
        const MatrixXd Q = qr.householderQ();
        const VectorXd rp = qr.colsPermutation().transpose() * r;
        const VectorXd y = QR.topLeftCorner(m, m).triangularView<Eigen::Upper>().transpose().solve(rp);
        const VectorXd u0 = Q.leftCols(m) * y;
        if (P == nullptr) {
          u = u0;
          return false;
        }
        const MatrixXd Zn = Q.rightCols(n - m);
        u = u0 + Zn * min_norm_lstsq(*P * Zn, *pp - *P * u0);
        return false;
      }
    }
    Eigen::JacobiSVD<MatrixXd> svd(T, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const VectorXd& sv = svd.singularValues();
    const Eigen::Index k = sv.size();
    const double top = k ? std::max(sv[0], 1e-300) : 1e-300;
    Eigen::Index rank = 0;
    for (Eigen::Index i = 0; i < k; ++i) rank += sv[i] > RANK_TOLERANCE * top;
    const MatrixXd& U = svd.matrixU();
    const MatrixXd& V = svd.matrixV();
    if (rank < std::min(m, n) || m > n) {
      if (m > n && rank == n) {
        u = min_norm_lstsq(T, r);
        return false;
      }
      const double lam2 = (DAMPING * sv[0]) * (DAMPING * sv[0]);
      const VectorXd w = (U.leftCols(k).transpose() * r).cwiseProduct(
          sv.cwiseQuotient((sv.cwiseProduct(sv).array() + lam2).matrix()));
      u = V.leftCols(k) * w;
      return true;
    }
    if (P == nullptr) {
      u = min_norm_lstsq(T, r);
      return false;
    }
    const VectorXd u0 = V.leftCols(rank) * ((U.leftCols(rank).transpose() * r).cwiseQuotient(sv.head(rank)));
    const MatrixXd Zn = V.rightCols(n - rank);
    if (Zn.cols() == 0) {
      u = u0;
      return false;
    }
    const VectorXd z = min_norm_lstsq(*P * Zn, *pp - *P * u0);
    u = u0 + Zn * z;
    return false;
  }

  // CooperativeController.command at time-sample index `idx`: (commanded, applied, error)
  void controller(int idx, const VectorXd& q, const VectorXd& v, const Terms& t, VectorXd& u_cmd,
                  VectorXd& u, VectorXd* err_out) {
    const auto& s = p.s;
    const auto& r = p.r;
    const double* pose_d = r.traj_pose + static_cast<long>(idx) * p.ps;
    const double* vel_d = r.traj_vel + static_cast<long>(idx) * d;
    const double* acc_d = r.traj_acc + static_cast<long>(idx) * d;
    const VectorXd e = pose_error(pose_d, t.opose);
    VectorXd a(d);
    for (int i = 0; i < d; ++i) a[i] = acc_d[i] + r.kd[i] * (vel_d[i] - t.ovel[i]) + r.kp[i] * e[i];
    if (err_out) *err_out = e;

    rhs.col(nu).head(nv) = -t.h;
    rhs.col(nu).tail(nc) = -t.drift;
    kkt_solve(rhs, sol);
    const auto Av = sol.topLeftCorner(nv, nu);
    const auto Al = sol.bottomLeftCorner(nc, nu);
    const auto bv = sol.col(nu).head(nv);
    const auto bl = sol.col(nu).tail(nc);

    const MatrixXd Nt = internal_rows(t.G);
    const MatrixXd NW = Nt * wrench_map(t);
    const int rows = nc + (s.flying ? d : 0);
    MatrixXd T(rows, nu);
    VectorXd rt(rows);
    T.topRows(d) = t.Jo * Av;
    rt.head(d) = a - t.oacc - t.Jo * bv;
    T.middleRows(d, nc - d) = NW * Al;
    rt.segment(d, nc - d) = Nt * internal_setpoint(t) - NW * bl;
    if (s.flying) {
      const VectorXd eb = pose_error(r.base_hold, t.bpose);
      VectorXd ab(d);
      for (int i = 0; i < d; ++i) ab[i] = r.base_kp[i] * eb[i] - r.base_kd[i] * t.bvel[i];
      T.bottomRows(d) = t.Jb * Av;
      rt.tail(d) = ab - t.bacc - t.Jb * bv;
    }
    const bool secondary = r.posture && rows < nu;
    if (!secondary && rows == nu) {
      u_cmd = T.partialPivLu().solve(rt);
      if (!u_cmd.allFinite()) rank_deficient += solve_task(T, rt, nullptr, nullptr, u_cmd);
    } else if (!secondary && !r.posture) {
      u_cmd = min_norm_lstsq(T, rt);
    } else if (!secondary) {
      rank_deficient += solve_task(T, rt, nullptr, nullptr, u_cmd);
    } else {
      MatrixXd P(s.n_arm, nu);
      VectorXd pq(s.n_arm);
      for (int i = 0; i < s.n_arm; ++i) {
        const int iq = s.arm_q[i], iv = s.arm_v[i];
        P.row(i) = Av.row(iv);
        pq[i] = r.kp_posture * (r.posture_q[i] - q[iq]) - r.kd_posture * v[iv] - bv[iv];
      }
      rank_deficient += solve_task(T, rt, &P, &pq, u_cmd);
    }
    u.resize(nu);
    for (int i = 0; i < nu; ++i) u[i] = std::min(std::max(u_cmd[i], -r.limit[i]), r.limit[i]);
  }

  // coopid.simulator.project
  void project(VectorXd& q, VectorXd& v, Terms& t) {
    const double tol = p.r.projection_tolerance;
    const VectorXd zero = VectorXd::Zero(nv);
    bool current = true;  // t's q-only terms (M, Jc, perr) are at q: full_terms(q, v) on entry
    for (int it = 0; it < 20; ++it) {
      if (!current) constraint_terms(q, zero, t);
      current = true;
      if (max_abs(t.perr) <= 0.01 * tol) break;
      const VectorXd dq = -min_norm_lstsq(t.Jc, t.perr);
      const VectorXd q_old = q;
      integrate(q_old, dq, q);
      current = false;
    }
    if (!current) constraint_terms(q, zero, t);
    const MatrixXd MinvJt = t.M.partialPivLu().solve(t.Jc.transpose());
    v = v - MinvJt * (t.Jc * MinvJt).partialPivLu().solve(t.Jc * v);
  }

  // coopid.grasp.base_wrenches
  void base_wrenches(const VectorXd& q, const VectorXd& v, const VectorXd& vdot, const VectorXd& lam,
                     double* out) {
    const auto& s = p.s;
    // data holds oMi (crba) and oMf of the step frames at q (constraint_terms)
    std::vector<Force> fext(static_cast<size_t>(model.njoints), Force::Zero());
    for (int k = 0; k < ng; ++k) {
      Vec6 l6 = Vec6::Zero();
      for (int i = 0; i < d; ++i) l6[s.axes[i]] = lam[d * k + i];
      const auto& fe = model.frames[s.ee_frame[k]];
      const auto& fg = model.frames[s.obj_frame[k]];
      fext[fe.parentJoint] += fe.placement.act(Force(l6));
      const SE3 jMe = data.oMi[fg.parentJoint].actInv(data.oMf[s.ee_frame[k]]);
      fext[fg.parentJoint] += jMe.act(Force(-l6));
    }
    pinocchio::rnea(model, data, q, v, vdot, fext);
    const SE3& oMb = data.oMf[s.base_frame];
    for (int a = 0; a < s.na; ++a) {
      const int jid = s.arm_root[a];
      const Vec6 f = oMb.actInv(data.oMi[jid]).act(Force(-data.f[jid])).toVector();
      for (int i = 0; i < d; ++i) out[d * a + i] = f[s.axes[i]];
    }
  }

  void record(int k, const VectorXd& q, const VectorXd& v, const Terms& t, const VectorXd& u,
              const VectorXd& u_cmd, const VectorXd& vdot, const VectorXd& lam, CoopidEngineOut& o) {
    const auto& s = p.s;
    const int ps = p.ps;
    Eigen::Map<VectorXd>(o.q + static_cast<long>(k) * s.nq, s.nq) = q;
    Eigen::Map<VectorXd>(o.v + static_cast<long>(k) * nv, nv) = v;
    Eigen::Map<VectorXd>(o.object_pose + static_cast<long>(k) * ps, ps) = t.opose;
    Eigen::Map<VectorXd>(o.object_velocity + static_cast<long>(k) * d, d) = t.ovel;
    Eigen::Map<VectorXd>(o.base_pose + static_cast<long>(k) * ps, ps) = t.bpose;
    Eigen::Map<VectorXd>(o.base_velocity + static_cast<long>(k) * d, d) = t.bvel;
    Eigen::Map<VectorXd>(o.joint_torque + static_cast<long>(k) * nu, nu) = u;
    Eigen::Map<VectorXd>(o.commanded_torque + static_cast<long>(k) * nu, nu) = u_cmd;
    const VectorXd f = wrench_map(t) * lam;  // Terms.wrench_on_object
    const MatrixXd GGt = t.G * t.G.transpose();  // split_wrench, minimum norm: G^+ G f
    const VectorXd fm = t.G.transpose() * GGt.ldlt().solve(t.G * f);
    Eigen::Map<VectorXd>(o.grasp_wrench + static_cast<long>(k) * nc, nc) = f;
    Eigen::Map<VectorXd>(o.motion_wrench + static_cast<long>(k) * nc, nc) = fm;
    Eigen::Map<VectorXd>(o.internal_wrench + static_cast<long>(k) * nc, nc) = f - fm;
    base_wrenches(q, v, vdot, lam, o.base_wrench + static_cast<long>(k) * s.na * d);
    o.constraint_residual[k] = max_abs(t.perr);
    o.velocity_residual[k] = max_abs(t.vrel);
    const Force& hg = pinocchio::computeCentroidalMomentum(model, data);  // data.v, liMi: rnea's at (q, v)
    const Eigen::Vector3d c = data.com[0];
    const Eigen::Vector3d lin = hg.linear(), ang = hg.angular();
    double* mom = o.momentum + static_cast<long>(k) * d;
    if (s.spatial) {
      const Eigen::Vector3d L = ang + c.cross(lin);
      for (int i = 0; i < 3; ++i) {
        mom[i] = lin[i];
        mom[3 + i] = L[i];
      }
    } else {
      mom[0] = lin[0];
      mom[1] = lin[1];
      mom[2] = ang[2] + c[0] * lin[1] - c[1] * lin[0];
    }
    o.kinetic_energy[k] = pinocchio::computeKineticEnergy(model, data);
  }

  // coopid.simulator.simulate's loop
  void run(CoopidEngineOut& o) {
    const auto& s = p.s;
    const auto& r = p.r;
    const int n = r.n_steps + 1, stride = r.traj_stride, ps = p.ps;
    const double dt = r.dt, tol = r.projection_tolerance;
    VectorXd q = Eigen::Map<const VectorXd>(r.q0, s.nq);
    VectorXd v = Eigen::Map<const VectorXd>(r.v0, nv);
    VectorXd u = VectorXd::Zero(nu), u_cmd = VectorXd::Zero(nu), vdot, lam, e;
    Terms t, ti;
    const int n_vars = r.station_keeping ? 2 * d : d;
    o.status = 0;
    o.fail_step = -1;
    o.residual = 0.0;
    o.projections = 0;
    o.rows = n;
    int k = 0;
    for (k = 0; k < n; ++k) {
      full_terms(q, v, t);
      if (std::max(max_abs(t.perr), max_abs(t.vrel)) > tol) {
        project(q, v, t);
        full_terms(q, v, t);
        ++o.projections;
        const double residual = max_abs(t.perr);
        if (!(residual <= r.divergence_residual)) {
          o.status = 1;
          o.residual = residual;
          break;
        }
      }
      factor(t);
      const bool sample = r.hold == 0 || k % r.hold == 0;
      if (sample) {
        controller(k * stride, q, v, t, u_cmd, u, r.record ? nullptr : &e);
        if (!u.allFinite()) {
          o.status = 2;
          break;
        }
      }
      if (!r.record) {  // the fitness errors: the controller's error at every sample
        if (!sample) e = pose_error(r.traj_pose + static_cast<long>(k) * stride * ps, t.opose);
        double* row = o.errors + static_cast<long>(k) * n_vars;
        for (int i = 0; i < d; ++i) row[i] = std::fabs(e[i]);
        if (r.station_keeping) {
          const VectorXd eb = pose_error(r.base_hold, t.bpose);
          for (int i = 0; i < d; ++i) row[d + i] = std::fabs(eb[i]);
        }
      }
      forward(t, u, vdot, lam);
      if (r.record) record(k, q, v, t, u, u_cmd, vdot, lam, o);
      if (k == n - 1) break;
      // coopid.simulator.rkmk4_step
      q0 = q;
      v0 = v;
      kth[0] = v0;
      kv[0] = vdot;
      const double cs[3] = {0.5, 0.5, 1.0};
      for (int st = 0; st < 3; ++st) {
        const double c = cs[st];
        theta = (c * dt) * kth[st];
        integrate(q0, theta, qi);
        vi = v0 + (c * dt) * kv[st];
        if (r.hold != 0) {
          constraint_terms(qi, vi, ti, r.bg_kp != 0.0 || r.bg_kd != 0.0);
          factor(ti);
          forward(ti, u, kv[st + 1], lami);
        } else {
          full_terms(qi, vi, ti);
          factor(ti);
          controller(k * stride + (st == 2 ? 2 : 1), qi, vi, ti, uc, ui, nullptr);
          forward(ti, ui, kv[st + 1], lami);
        }
        dexp_inv(q0, theta, vi, kth[st + 1]);
      }
      const double w[4] = {dt / 6.0, dt / 3.0, dt / 3.0, dt / 6.0};
      theta = w[0] * kth[0];
      vi = w[0] * kv[0];
      for (int i = 1; i < 4; ++i) {
        theta += w[i] * kth[i];
        vi += w[i] * kv[i];
      }
      integrate(q0, theta, q);
      v = v0 + vi;
      if (!(q.allFinite() && v.allFinite()) || v.cwiseAbs().maxCoeff() > r.max_state) {
        o.status = 3;
        ++k;
        break;
      }
    }
    if (o.status != 0) {
      o.rows = k;
      o.fail_step = o.status == 3 ? k - 1 : k;
    }
    o.rank_deficient = rank_deficient;
  }
};

}  // namespace

COOPID_MODEL_SHIMS(coopid_engine_model)

extern "C" {

// One closed-loop run. Thread-safe: every call has its own pinocchio::Data (the model is only
// read), so Python threads may run several at once (ctypes releases the GIL).
int coopid_engine_run(const void* model, const CoopidEngineSystem* sys, const CoopidEngineRun* run,
                      CoopidEngineOut* out, char* err, int errlen) {
  try {
    Problem p{static_cast<const pinocchio::Model*>(model), *sys, *run, sys->d * sys->ng, sys->spatial ? 7 : 3};
    if (p.model->nq != sys->nq || p.model->nv != sys->nv) {
      coopid_native::copy_error(err, errlen, "the system's sizes do not match the model");
      return 1;
    }
    Worker w(p);
    w.run(*out);
    return 0;
  } catch (const std::exception& e) {
    coopid_native::copy_error(err, errlen, e.what());
    return 1;
  }
}

}  // extern "C"
