// Compiled kernel of coopid.tuning.rollout.BatchRollout.run.
//
// It computes, individual by individual, the step the NumPy batch computes (rollout_numpy.py
// is the specification): two Pinocchio calls per Runge-Kutta stage (crba in the WORLD
// convention for M, the joint placements and the world-frame joint Jacobians, and
// nonLinearEffects for h and the bias accelerations, as coopid.engine), the closed-chain KKT solves, the
// controller's task rows, projection of grasp drift, divergence checks and the RKMK4 step on
// SE(2) x R^k. It uses plain, well-conditioned arithmetic of its own (std::complex, Cholesky
// by Schur complement, Eigen's PartialPivLU), not NumPy's formulas, so both agree to rounding
// level (about 1e-13 relative on the fitness), not bit for bit. A singular or non-finite solve
// ends only that individual's rollout (a status per individual, turned into the reason text
// by native/__init__.py).
// Pinocchio 4 headers (in Pinocchio 3: multibody/model.hpp, multibody/data.hpp and
// serialization/model.hpp)
#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/serialization.hpp>

#include "../../native/model_shims.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <complex>
#include <exception>
#include <limits>
#include <string>
#include <thread>
#include <vector>

namespace {

using Eigen::MatrixXd;
using Eigen::VectorXd;
using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

using Cx = std::complex<double>;

// (e^{i phi} - 1) / (i phi) = (sin phi + i (1 - cos phi)) / phi, with its series near zero
inline Cx expm1_over(double phi, double c, double s) {
  if (std::fabs(phi) < 1e-6) return {1.0 - phi * phi / 6, phi * 0.5};
  return {s / phi, (1.0 - c) / phi};
}

// solve A X = B in place by LU with partial pivoting; false when the solution is not finite
// (A singular, which leaves an infinite or NaN entry, or NaN / inf in A or B)
template <class MA, class MB>
inline bool lu_solve(Eigen::PartialPivLU<Eigen::MatrixXd>& lu, const MA& A, MB& B) {
  if (!A.allFinite()) return false;
  lu.compute(A);
  B = lu.solve(B);
  return B.allFinite();
}

// x + 2 pi k in [-pi, pi]
inline double wrap(double x) { return std::remainder(x, 2 * M_PI); }

// max |x_i|, +inf when an entry is not finite (so NaN fails every tolerance check)
inline double max_abs(const double* x, int n) {
  double m = 0.0;
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(x[i])) return std::numeric_limits<double>::infinity();
    m = std::max(m, std::fabs(x[i]));
  }
  return m;
}

struct RootFrame {
  const double* mask;
  int qidx[4];  // -1: on the world
  Cx jr, jp, fr, fp;
  void pose(const VectorXd& q, Cx& z, Cx& p) const {
    if (qidx[0] < 0) {
      z = jr * fr;
      p = jp + jr * fp;
      return;
    }
    const Cx zq{q[qidx[2]], q[qidx[3]]}, pq{q[qidx[0]], q[qidx[1]]};
    const Cx zj = jr * zq;
    const Cx pj = jp + jr * pq;
    z = zj * fr;
    p = pj + zj * fp;
  }
};

struct Problem {
  const pinocchio::Model* model;
  int nq, nv, nc, nu, ng, n_steps, flying, sk;
  std::vector<int> planar_q, planar_v, scalar_q, scalar_v;
  const double* D;  // ng x nv
  std::vector<RootFrame> rf;  // 0: object, 1: base, 2..: grasp frames
  std::vector<int> ee_joint;
  std::vector<Cx> ee_fr, ee_fp;
  const double* limit;
  RowMat Sx;  // nv x nu
  const double* traj;  // n_steps x 9
  double proj_tol, div_res, max_state, dt, internal_force;
  const double* q0;
  const double* v0;
  const double* base_pose;
  int shift = 0;  // 1: eq. 14 sums the errors after each step (t_1 .. t_N), 0: at the start
  int split = 0;  // internal rows: 0 minimum-norm (null space of G), 1 equal shares
  double* errors = nullptr;  // P x (n_steps + 1) x n_vars absolute errors, or none
  int n_vars = 3;
};

constexpr int dyn(int x) { return x > 0 ? x : Eigen::Dynamic; }

// Sizes: compile-time for the paper's systems (nv, nc, nu), run-time otherwise.
template <int NV, int NC, int NU>
struct Dims {
  static constexpr int nv = NV, nc = NC, nu = NU, n = NV + NC;
  explicit Dims(const Problem&) {}
};
template <>
struct Dims<0, 0, 0> {
  int nv, nc, nu, n;
  explicit Dims(const Problem& p) : nv(p.nv), nc(p.nc), nu(p.nu), n(p.nv + p.nc) {}
};

// all entries finite (x * 0 is NaN for inf and NaN)
inline bool all_finite(const double* x, int n) {
  double s = 0;
  for (int i = 0; i < n; ++i) s += x[i] * 0.0;
  return s == 0;
}

template <int NV_, int NC_, int NU_>
struct Worker : Dims<NV_, NC_, NU_> {
  using Base = Dims<NV_, NC_, NU_>;
  using Base::nv;
  using Base::nc;
  using Base::nu;
  using Base::n;
  static constexpr int DV = dyn(NV_), DC = dyn(NC_), DU = dyn(NU_), DU1 = NU_ > 0 ? NU_ + 1 : Eigen::Dynamic;
  using MatVV = Eigen::Matrix<double, DV, DV>;
  using Mat6V = Eigen::Matrix<double, 6, DV>;
  using Mat3V = Eigen::Matrix<double, 3, DV>;
  using MatCV = Eigen::Matrix<double, DC, DV>;
  using MatVC = Eigen::Matrix<double, DV, DC>;
  using MatCC = Eigen::Matrix<double, DC, DC>;
  using MatVU = Eigen::Matrix<double, DV, DU>;
  using MatCU = Eigen::Matrix<double, DC, DU>;
  using MatVU1 = Eigen::Matrix<double, DV, DU1>;
  using MatCU1 = Eigen::Matrix<double, DC, DU1>;
  using VecV = Eigen::Matrix<double, DV, 1>;
  using VecC = Eigen::Matrix<double, DC, 1>;
  using VecU = Eigen::Matrix<double, DU, 1>;

  const Problem& pb;
  pinocchio::Data data;
  MatVV M, U;  // U: upper Cholesky factor of M (M = U^T U)
  Mat6V J;
  // world-frame bias acceleration of every joint (zero joint accelerations, no gravity), 6 x njoints:
  // column i is sum over the support of i of dJ_j v_j, the drift of the world-frame Jacobian
  Eigen::Matrix<double, 6, Eigen::Dynamic> oa;
  std::vector<int> rf_joint;  // the joint of each root frame (0: the world)
  MatCV Jc;
  MatVC Y;   // U^{-T} Jc^T
  MatCC schur;  // Schur complement Jc M^{-1} Jc^T = Y^T Y, factored in place (row-major storage in schur_rm)
  RowMat K, rhs, MiJt, JJ;  // the general LU path (projection, fallback)
  MatVU Sx;
  VecV h, dq, invd, zv, wv;
  VecC drift, perr, vres, lam, rl, invs;
  VecU ui;
  VecV a1;
  Eigen::VectorXd tmp, vd;
  std::vector<double> schur_rm;
  std::vector<Cx> ee_rot, ee_pos;
  Eigen::PartialPivLU<Eigen::MatrixXd> luK, luM, luS, luT;  // the general path's LU factors
  double pin_time = 0;

  explicit Worker(const Problem& p)
      : Base(p), pb(p), data(*p.model), M(nv, nv), U(nv, nv), J(6, nv), oa(6, p.model->njoints), Jc(nc, nv),
        Y(nv, nc), schur(nc, nc), K(RowMat::Zero(n, n)), rhs(n, nu + 1), MiJt(nv, nc), JJ(nc, nc),
        Sx(p.Sx), h(nv), dq(nv), invd(nv), zv(nv), wv(nv), drift(nc), perr(nc), vres(nc),
        lam(nc), rl(nc), invs(nc), ui(nu), a1(nv), tmp(n), vd(nv), schur_rm(nc * nc), ee_rot(p.ng), ee_pos(p.ng),
        luK(n), luM(nv), luS(nc), luT(nu) {
    structure();
  }

  void round(const Eigen::VectorXd& q, const VecV& v, bool with_ee) {
    const pinocchio::Model& model = *pb.model;
    vd = v;
    const auto t0 = std::chrono::steady_clock::now();
    pinocchio::crba(model, data, q, pinocchio::Convention::WORLD);  // WORLD: also oMi and J
    pinocchio::nonLinearEffects(model, data, q, vd);  // h, and a_gf: bias accelerations with gravity
    pin_time += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (int j = 0; j < nv; ++j)
      for (int i = 0; i <= j; ++i) M(i, j) = M(j, i) = data.M(i, j);
    h = data.nle;
    J = data.J;
    // a_gf_i = a_i + oMi^-1 (-g) (a_gf_0 = -g): the world-frame bias acceleration is
    // oMi a_gf_i + g, gravity being a pure linear acceleration of the world frame
    oa.col(0).setZero();
    for (int i = 1; i < model.njoints; ++i)
      oa.col(i) = (data.oMi[i].act(data.a_gf[i]) + model.gravity).toVector();
    if (with_ee) {
      for (int g = 0; g < pb.ng; ++g) {
        const auto& oMi = data.oMi[pb.ee_joint[g]];
        const auto& R = oMi.rotation();
        const auto& p = oMi.translation();
        const Cx zj{R(0, 0), R(1, 0)};
        ee_rot[g] = zj * pb.ee_fr[g];
        ee_pos[g] = Cx{p[0], p[1]} + zj * pb.ee_fp[g];
      }
    }
  }

  static constexpr int AX[3] = {0, 1, 5};

  // constraint rows Jc = D J (planar rows) and their drift D dJ v = oa_ee - oa_object
  void terms() {
    const double* D = pb.D;
    for (int k = 0; k < pb.ng; ++k)
      for (int a = 0; a < 3; ++a) {
        for (int j = 0; j < nv; ++j) Jc(3 * k + a, j) = J(AX[a], j) * D[k * nv + j];
        drift[3 * k + a] = oa(AX[a], pb.ee_joint[k]) - oa(AX[a], rf_joint[2 + k]);
      }
  }

  void build_K() {
    K.topLeftCorner(nv, nv) = M;
    K.topRightCorner(nv, nc) = -Jc.transpose();
    K.bottomLeftCorner(nc, nv) = Jc;
    K.bottomRightCorner(nc, nc).setZero();
  }

  // ---- structure (computed once): branch-induced sparsity of M and of the constraint rows.
  // M(i, j) is structurally zero unless the joints of i and j are on one branch; with
  // parents before children Cholesky keeps the skyline ("first" row of every column) and
  // fills inside it only. Y = U^{-T} Jc^T is zero outside ynz. Only exact zeros are skipped,
  // in the original order of the sums, so the arithmetic is unchanged.
  static constexpr int MAXM = 64;
  std::vector<double> Zm, Lm, Am;
  std::vector<int> yr_off, yr;
  std::vector<int> first, ystart, yl_off, yl, sl_off, sl, yc_off, yc, rk_off, rk, sxstart;

  void structure() {
    const pinocchio::Model& model = *pb.model;
    std::vector<int> joint_of(nv, 0);
    for (int j = 1; j < model.njoints; ++j)
      for (int k = 0; k < model.nvs[j]; ++k) joint_of[model.idx_vs[j] + k] = j;
    auto related = [&](int a, int b) {
      for (auto s : model.supports[b]) if (static_cast<int>(s) == a) return true;
      for (auto s : model.supports[a]) if (static_cast<int>(s) == b) return true;
      return false;
    };
    first.assign(nv, 0);
    for (int j = 0; j < nv; ++j) {
      int f = j;
      for (int i = 0; i < j; ++i)
        if (related(joint_of[i], joint_of[j])) { f = i; break; }
      first[j] = f;
    }
    // row lists of U: k > i with first[k] <= i
    rk_off.assign(1, 0);
    for (int i = 0; i < nv; ++i) {
      for (int k = i + 1; k < nv; ++k)
        if (first[k] <= i) rk.push_back(k);
      rk_off.push_back(static_cast<int>(rk.size()));
    }
    std::vector<char> ynz(nc * nv, 0);
    ystart.assign(nc, nv);
    for (int c = 0; c < nc; ++c) {
      const double* D = pb.D + (c / 3) * nv;
      for (int i = 0; i < nv; ++i) {
        bool nz = D[i] != 0;
        for (int k = first[i]; k < i && !nz; ++k) nz = ynz[c * nv + k] != 0;
        ynz[c * nv + i] = nz;
        if (nz && ystart[c] == nv) ystart[c] = i;
      }
    }
    yl_off.assign(1, 0);
    for (int c = 0; c < nc; ++c) {
      for (int i = 0; i < nv; ++i)
        if (ynz[c * nv + i]) yl.push_back(i);
      yl_off.push_back(static_cast<int>(yl.size()));
    }
    sl_off.assign(1, 0);
    for (int c = 0; c < nc; ++c)
      for (int d = 0; d < nc; ++d) {
        if (d >= c)
          for (int i = 0; i < nv; ++i)
            if (ynz[c * nv + i] && ynz[d * nv + i]) sl.push_back(i);
        sl_off.push_back(static_cast<int>(sl.size()));
      }
    yc_off.assign(1, 0);
    for (int i = 0; i < nv; ++i) {
      for (int c = 0; c < nc; ++c)
        if (ynz[c * nv + i]) yc.push_back(c);
      yc_off.push_back(static_cast<int>(yc.size()));
    }
    yr_off = yc_off;
    yr = yc;
    sxstart.assign(nu, nv);
    for (int u = 0; u < nu; ++u)
      for (int i = nv - 1; i >= 0; --i)
        if (Sx(i, u) != 0) sxstart[u] = i;
    // the joint of a root frame: the deepest joint of its support mask (supports are ancestors,
    // numbered before their children)
    rf_joint.assign(pb.rf.size(), 0);
    for (size_t f = 0; f < pb.rf.size(); ++f)
      for (int j = 1; j < model.njoints; ++j)
        if (model.nvs[j] > 0 && pb.rf[f].mask[model.idx_vs[j]] != 0) rf_joint[f] = j;
    U.setZero();
    Y.setZero();
    Zm.assign(nv * (nu + 1), 0.0);
    Lm.assign(nc * (nu + 1), 0.0);
    Am.assign(nv * (nu + 1), 0.0);
  }

  // KKT [[M, -Jc^T], [Jc, 0]] by the Schur complement: Cholesky of M and of Jc M^-1 Jc^T.
  // false: not applicable (non-finite, M not positive definite, singular Schur matrix); the
  // caller then takes the general LU path, which decides whether the system is solvable.
  bool factor_fast() {
    if (!all_finite(M.data(), nv * nv) || !all_finite(Jc.data(), nc * nv)) return false;
    const int* fs = first.data();
    for (int i = 0; i < nv; ++i) {
      const double* ui_ = U.data() + i * nv;  // column i of U
      const int fi = fs[i];
      double d = M(i, i);
      for (int k = fi; k < i; ++k) d -= ui_[k] * ui_[k];
      if (!(d > 0)) return false;
      const double r = std::sqrt(d);
      U(i, i) = r;
      const double id = 1.0 / r;
      invd[i] = id;
      for (int t = rk_off[i]; t < rk_off[i + 1]; ++t) {
        const int j = rk[t];
        const double* uj = U.data() + j * nv;
        double s = M(i, j);
        for (int k = std::max(fi, fs[j]); k < i; ++k) s -= ui_[k] * uj[k];
        U(i, j) = s * id;
      }
    }
    for (int i = 0; i < nv; ++i) {  // rows of Y, its columns interleaved
      const double* ui_ = U.data() + i * nv;
      const double id = invd[i];
      for (int t = yr_off[i]; t < yr_off[i + 1]; ++t) {
        const int c = yr[t];
        double* y = Y.data() + c * nv;
        double s = Jc(c, i);
        for (int k = std::max(fs[i], ystart[c]); k < i; ++k) s -= ui_[k] * y[k];
        y[i] = s * id;
      }
    }
    for (int c = 0; c < nc; ++c)
      for (int d = c; d < nc; ++d) {
        const double* yc_ = Y.data() + c * nv;
        const double* yd = Y.data() + d * nv;
        double s = 0;
        for (int t = sl_off[c * nc + d]; t < sl_off[c * nc + d + 1]; ++t) {
          const int k = sl[t];
          s += yc_[k] * yd[k];
        }
        schur_rm[c * nc + d] = s;  // upper triangle, row-major
      }
    // Cholesky of the Schur complement = R^T R in place (upper triangle of schur_rm, row-major)
    for (int i = 0; i < nc; ++i) {
      double d = schur_rm[i * nc + i];
      for (int k = 0; k < i; ++k) d -= schur_rm[k * nc + i] * schur_rm[k * nc + i];
      if (!(d > 0)) return false;
      const double r = std::sqrt(d);
      schur_rm[i * nc + i] = r;
      invs[i] = 1.0 / r;
      for (int j = i + 1; j < nc; ++j) {
        double s = schur_rm[i * nc + j];
        for (int k = 0; k < i; ++k) s -= schur_rm[k * nc + i] * schur_rm[k * nc + j];
        schur_rm[i * nc + j] = s * invs[i];
      }
    }
    return true;
  }

  // a = first nv unknowns, l = multipliers, for the right-hand side [f; g]; f[i] = 0 for
  // i < f0
  bool solve_fast(const double* f, const double* g, double* a, double* l, int f0 = 0) {
    const int* fs = first.data();
    for (int i = 0; i < f0; ++i) zv[i] = 0.0;
    for (int i = f0; i < nv; ++i) {
      const double* ui_ = U.data() + i * nv;
      double s = f[i];
      for (int k = std::max(fs[i], f0); k < i; ++k) s -= ui_[k] * zv[k];
      zv[i] = s * invd[i];
    }
    for (int c = 0; c < nc; ++c) {
      const double* y = Y.data() + c * nv;
      double s = 0;
      for (int t = yl_off[c]; t < yl_off[c + 1]; ++t) {
        const int k = yl[t];
        s += y[k] * zv[k];
      }
      l[c] = (g ? g[c] : 0.0) - s;
    }
    for (int i = 0; i < nc; ++i) {  // R^T y = l, R l = y
      double s = l[i];
      for (int k = 0; k < i; ++k) s -= schur_rm[k * nc + i] * l[k];
      l[i] = s * invs[i];
    }
    for (int i = nc - 1; i >= 0; --i) {
      double s = l[i];
      for (int k = i + 1; k < nc; ++k) s -= schur_rm[i * nc + k] * l[k];
      l[i] = s * invs[i];
    }
    for (int i = 0; i < nv; ++i) {
      double s = zv[i];
      for (int t = yc_off[i]; t < yc_off[i + 1]; ++t) {
        const int c = yc[t];
        s += Y(i, c) * l[c];
      }
      wv[i] = s;
    }
    for (int i = nv - 1; i >= 0; --i) {
      double s = wv[i];
      for (int t = rk_off[i]; t < rk_off[i + 1]; ++t) {
        const int k = rk[t];
        s -= U(i, k) * a[k];
      }
      a[i] = s * invd[i];
    }
    return all_finite(a, nv) && all_finite(l, nc);
  }

  // solve_fast for the m = nu + 1 right-hand sides of the controller at once (columns
  // interleaved in the inner loops; every column's sums keep solve_fast's order): columns
  // [Sx, -h] and [0, -drift]; results in Asol (nv x m) and Lsol (nc x m)
  template <class MA, class ML>
  bool solve_ctrl(const double* mdr, MA& Asol, ML& Lsol) {
    const int m = nu + 1;
    const int* fs = first.data();
    double* Z = Zm.data();  // row-major nv x m
    double* Lr = Lm.data();  // row-major nc x m
    double* Ar = Am.data();  // row-major nv x m
    double s[MAXM];
    for (int i = 0; i < nv; ++i) {
      for (int j = 0; j < nu; ++j) s[j] = Sx(i, j);
      s[nu] = -h[i];
      const double* ui_ = U.data() + i * nv;
      for (int k = fs[i]; k < i; ++k) {
        const double u = ui_[k];
        const double* zk = Z + k * m;
        for (int j = 0; j < m; ++j) s[j] -= u * zk[j];
      }
      const double id = invd[i];
      double* zi = Z + i * m;
      for (int j = 0; j < m; ++j) zi[j] = s[j] * id;
    }
    for (int c = 0; c < nc; ++c) {
      for (int j = 0; j < m; ++j) s[j] = 0;
      const double* y = Y.data() + c * nv;
      for (int t = yl_off[c]; t < yl_off[c + 1]; ++t) {
        const int k = yl[t];
        const double yk = y[k];
        const double* zk = Z + k * m;
        for (int j = 0; j < m; ++j) s[j] += yk * zk[j];
      }
      double* lc = Lr + c * m;
      for (int j = 0; j < nu; ++j) lc[j] = -s[j];
      lc[nu] = mdr[c] - s[nu];
    }
    for (int i = 0; i < nc; ++i) {
      double* li = Lr + i * m;
      for (int k = 0; k < i; ++k) {
        const double r = schur_rm[k * nc + i];
        const double* lk = Lr + k * m;
        for (int j = 0; j < m; ++j) li[j] -= r * lk[j];
      }
      const double is = invs[i];
      for (int j = 0; j < m; ++j) li[j] *= is;
    }
    for (int i = nc - 1; i >= 0; --i) {
      double* li = Lr + i * m;
      for (int k = i + 1; k < nc; ++k) {
        const double r = schur_rm[i * nc + k];
        const double* lk = Lr + k * m;
        for (int j = 0; j < m; ++j) li[j] -= r * lk[j];
      }
      const double is = invs[i];
      for (int j = 0; j < m; ++j) li[j] *= is;
    }
    for (int i = nv - 1; i >= 0; --i) {
      const double* zi = Z + i * m;
      for (int j = 0; j < m; ++j) s[j] = zi[j];
      for (int t = yc_off[i]; t < yc_off[i + 1]; ++t) {
        const int c = yc[t];
        const double y = Y(i, c);
        const double* lc = Lr + c * m;
        for (int j = 0; j < m; ++j) s[j] += y * lc[j];
      }
      for (int t = rk_off[i]; t < rk_off[i + 1]; ++t) {
        const int k = rk[t];
        const double u = U(i, k);
        const double* ak = Ar + k * m;
        for (int j = 0; j < m; ++j) s[j] -= u * ak[j];
      }
      const double id = invd[i];
      double* ai = Ar + i * m;
      for (int j = 0; j < m; ++j) ai[j] = s[j] * id;
    }
    if (!all_finite(Ar, nv * m) || !all_finite(Lr, nc * m)) return false;
    for (int i = 0; i < nv; ++i)
      for (int j = 0; j < m; ++j) Asol(i, j) = Ar[i * m + j];
    for (int c = 0; c < nc; ++c)
      for (int j = 0; j < m; ++j) Lsol(c, j) = Lr[c * m + j];
    return true;
  }

  void grasp_error(const Eigen::VectorXd& q, VecC& err) {
    for (int g = 0; g < pb.ng; ++g) {
      Cx zg, pg;
      pb.rf[2 + g].pose(q, zg, pg);
      const double dth = std::arg(ee_rot[g] * std::conj(zg));
      const Cx dl = ee_pos[g] - pg - Cx{0.0, dth} * pg;
      err[3 * g] = dl.real();
      err[3 * g + 1] = dl.imag();
      err[3 * g + 2] = dth;
    }
  }

  // task Jacobian (3 x nv), velocity and drift of a frame's point and angle
  void point_task(const VecV& v, int f, Cx p, Mat3V& Tt, double* vel, double* drf) {
    const double* mask = pb.rf[f].mask;
    const double px = p.real(), py = p.imag();
    double a0[3] = {0, 0, 0};
    for (int j = 0; j < nv; ++j) {
      const double m = mask[j];
      const double jx = J(0, j) * m, jy = J(1, j) * m, jw = J(5, j) * m;
      Tt(0, j) = jx - py * jw;
      Tt(1, j) = jy + px * jw;
      Tt(2, j) = jw;
    }
    for (int a = 0; a < 3; ++a) {
      double s = 0;
      for (int j = 0; j < nv; ++j) s += Tt(a, j) * v[j];
      vel[a] = s;
      a0[a] = oa(AX[a], rf_joint[f]);
    }
    const double w = vel[2];
    drf[0] = a0[0] - a0[2] * py - w * vel[1];
    drf[1] = a0[1] + a0[2] * px + w * vel[0];
    drf[2] = a0[2];
  }

  template <class TH>
  void integrate(const Eigen::VectorXd& q, const TH& th, Eigen::VectorXd& out) const {
    out = q;
    for (size_t k = 0; k < pb.scalar_q.size(); ++k) out[pb.scalar_q[k]] += th[pb.scalar_v[k]];
    for (size_t k = 0; k < pb.planar_q.size(); ++k) {
      const int iq = pb.planar_q[k], iv = pb.planar_v[k];
      Cx z{q[iq + 2], q[iq + 3]}, p{q[iq], q[iq + 1]};
      const Cx rho{th[iv], th[iv + 1]};
      const double phi = th[iv + 2];
      const double cp = std::cos(phi), sp = std::sin(phi);
      p += z * rho * expm1_over(phi, cp, sp);
      z *= Cx{cp, sp};
      out[iq] = p.real();
      out[iq + 1] = p.imag();
      out[iq + 2] = z.real();
      out[iq + 3] = z.imag();
    }
  }

  void dexp_inv(const VecV& th, const VecV& v, VecV& out) const {
    out = v;
    for (size_t k = 0; k < pb.planar_v.size(); ++k) {
      const int iv = pb.planar_v[k];
      const Cx rho{th[iv], th[iv + 1]};
      const double phi = th[iv + 2];
      const double cp = std::cos(phi), sp = std::sin(phi);
      const Cx w = std::conj(expm1_over(phi, cp, sp));
      const Cx c = std::fabs(phi) < 1e-6 ? rho * Cx{phi / 6, 0.5 - phi * phi / 24}
                                         : rho * Cx{phi - sp, 1 - cp} / (phi * phi);
      const Cx drho = (Cx{v[iv], v[iv + 1]} - c * v[iv + 2]) / w;
      out[iv] = drho.real();
      out[iv + 1] = drho.imag();
    }
  }

  // returns: 0 ok, 1 diverged (fail_step), 2 singular or non-finite dynamics in the step from
  // fail_step, 3 singular or non-finite solve at the start of step fail_step (projection,
  // controller)
  int run(const double* kp, const double* kd, const double* bkp, const double* bkd,
          double& fitness, int& fail_step, int& projections, double* err_out) {
    const Problem& P = pb;
    Eigen::VectorXd q = Eigen::Map<const Eigen::VectorXd>(P.q0, P.nq);
    VecV v = Eigen::Map<const VecV>(P.v0, nv);
    Eigen::VectorXd qi(P.nq), qn(P.nq);
    VecV vi(nv), theta(nv), fr(nv);
    VecV kth[4] = {VecV(nv), VecV(nv), VecV(nv), VecV(nv)};
    VecV kv[4] = {VecV(nv), VecV(nv), VecV(nv), VecV(nv)};
    Mat3V To(3, nv), Tb(3, nv);
    MatCC W(nc, nc);
    Eigen::MatrixXd N(nc, nc - 3), NtW(nc - 3, nc);
    MatVU1 Asol(nv, nu + 1);
    MatCU1 Lsol(nc, nu + 1);
    const int nrows = 3 + (nc - 3) + (P.flying ? 3 : 0);
    RowMat Tm(nrows, nu);
    Eigen::VectorXd rr(nrows);
    VecV bv(nv);
    VecC bl(nc), fset(nc), mdrift(nc);
    std::vector<Cx> gp(P.ng), rk(P.ng);
    Eigen::Matrix<double, 3, Eigen::Dynamic> G(3, nc);
    fitness = 0;
    projections = 0;
    fail_step = -1;
    const double cs[3] = {0.5, 0.5, 1.0};
    // the errors after the last step (or a recorded run) need one more sample, read like the others
    const int n_samples = P.n_steps + ((P.shift || err_out) ? 1 : 0);
    for (int step = 0; step < n_samples; ++step) {
      const double* ref = P.traj + 9 * step;  // pose, velocity, acceleration
      round(q, v, true);
      terms();
      grasp_error(q, perr);
      vres.noalias() = Jc * v;
      const double mres = std::max(max_abs(perr.data(), nc), max_abs(vres.data(), nc));
      double res = 0;
      if (mres > P.proj_tol) {
        for (int i = 0; i < nc; ++i)
          for (int j = 0; j < nc; ++j) {
            double s = 0;
            for (int k = 0; k < nv; ++k) s += Jc(i, k) * Jc(j, k);
            JJ(i, j) = s;
          }
        lam = perr;
        if (!lu_solve(luS, JJ, lam)) { fail_step = step; return 3; }
        for (int k = 0; k < nv; ++k) {
          double s = 0;
          for (int c = 0; c < nc; ++c) s += Jc(c, k) * lam[c];
          dq[k] = -s;
        }
        MiJt = Jc.transpose();
        if (!lu_solve(luM, M, MiJt)) { fail_step = step; return 3; }
        for (int i = 0; i < nc; ++i)
          for (int j = 0; j < nc; ++j) {
            double s = 0;
            for (int k = 0; k < nv; ++k) s += Jc(i, k) * MiJt(k, j);
            JJ(i, j) = s;
          }
        for (int c = 0; c < nc; ++c) {
          double s = 0;
          for (int k = 0; k < nv; ++k) s += Jc(c, k) * v[k];
          lam[c] = s;
        }
        if (!lu_solve(luS, JJ, lam)) { fail_step = step; return 3; }
        integrate(q, dq, qn);
        q = qn;
        for (int k = 0; k < nv; ++k) {
          double s = 0;
          for (int c = 0; c < nc; ++c) s += MiJt(k, c) * lam[c];
          v[k] -= s;
        }
        round(q, v, true);
        terms();
        grasp_error(q, perr);
        res = max_abs(perr.data(), nc);
        ++projections;
      }
      // ---- controller ----
      Cx zo, po;
      P.rf[0].pose(q, zo, po);
      double vo[3], ao[3];
      point_task(v, 0, po, To, vo, ao);
      const double e[3] = {ref[0] - po.real(), ref[1] - po.imag(), wrap(ref[2] - std::arg(zo))};
      double a[3];
      for (int k = 0; k < 3; ++k) a[k] = ref[6 + k] + kd[k] * (ref[3 + k] - vo[k]) + kp[k] * e[k];
      // KKT solve for [Sx, -h; 0, -drift]
      bool fast = factor_fast();
      if (fast) {
        for (int c = 0; c < nc; ++c) mdrift[c] = -drift[c];
        if (nu + 1 <= MAXM) {
          fast = solve_ctrl(mdrift.data(), Asol, Lsol);
        } else {
          for (int u = 0; u < nu && fast; ++u)
            fast = solve_fast(Sx.data() + u * nv, nullptr, Asol.data() + u * nv, Lsol.data() + u * nc, sxstart[u]);
          if (fast) {
            for (int j = 0; j < nv; ++j) fr[j] = -h[j];
            fast = solve_fast(fr.data(), mdrift.data(), Asol.data() + nu * nv, Lsol.data() + nu * nc);
          }
        }
      }
      if (!fast) {
        build_K();
        rhs.setZero();
        rhs.topLeftCorner(nv, nu) = P.Sx;
        rhs.col(nu).head(nv) = -h;
        rhs.col(nu).tail(nc) = -drift;
        if (!lu_solve(luK, K, rhs)) { fail_step = step; return 3; }
        Asol = rhs.topRows(nv);
        Lsol = rhs.bottomRows(nc);
      }
      const auto Av = Asol.leftCols(nu);
      bv = Asol.col(nu);
      bl = Lsol.col(nu);
      const auto Al = Lsol.leftCols(nu);
      for (int g = 0; g < P.ng; ++g) {
        Cx z;
        P.rf[2 + g].pose(q, z, gp[g]);
      }
      // W: wrench map; N: null-space basis of the grasp map
      W.setZero();
      for (int k = 0; k < P.ng; ++k) {
        const int o = 3 * k;
        W(o, o) = W(o + 1, o + 1) = W(o + 2, o + 2) = -1.0;
        W(o + 2, o) = -gp[k].imag();
        W(o + 2, o + 1) = gp[k].real();
      }
      {
        G.setZero();
        for (int k = 0; k < P.ng; ++k) {
          rk[k] = gp[k] - po;
          G(0, 3 * k) = G(1, 3 * k + 1) = G(2, 3 * k + 2) = 1.0;
          G(2, 3 * k) = -rk[k].imag();
          G(2, 3 * k + 1) = rk[k].real();
        }
        Eigen::Matrix3d inv = Eigen::Matrix3d::Zero();
        inv(0, 0) = inv(1, 1) = inv(2, 2) = 1.0;
        inv(2, 0) = rk[P.ng - 1].imag();
        inv(2, 1) = -rk[P.ng - 1].real();
        N.setZero();
        if (P.split == 0) {
          N.topRows(nc - 3).setIdentity();
          for (int i = 0; i < 3; ++i)
            for (int j = 0; j < nc - 3; ++j) {
              double s = 0;
              for (int l = 0; l < 3; ++l) s += inv(i, l) * G(l, j);
              N(nc - 3 + i, j) = -s;
            }
        } else {  // equal shares: column block k is G_k^T on grasp k, -G_n^T on the last
          const int o = nc - 3;
          for (int k = 0; k < P.ng - 1; ++k)
            for (int i = 0; i < 3; ++i)
              for (int j = 0; j < 3; ++j) {
                N(3 * k + i, 3 * k + j) = G(j, 3 * k + i);
                N(o + i, 3 * k + j) = -G(j, o + i);
              }
        }
      }
      for (int mm = 0; mm < nc - 3; ++mm)
        for (int d = 0; d < nc; ++d) {
          double s = 0;
          for (int c = 0; c < nc; ++c) s += N(c, mm) * W(c, d);
          NtW(mm, d) = s;
        }
      fset.setZero();
      if (P.internal_force != 0) {
        const Cx dd = (gp[1] - gp[0]) / std::abs(gp[1] - gp[0]);
        fset[0] = P.internal_force * dd.real();
        fset[1] = P.internal_force * dd.imag();
        fset[3] = -fset[0];
        fset[4] = -fset[1];
      }
      for (int i = 0; i < 3; ++i) {
        for (int u = 0; u < nu; ++u) {
          double s = 0;
          for (int j = 0; j < nv; ++j) s += To(i, j) * Av(j, u);
          Tm(i, u) = s;
        }
        double s = 0;
        for (int j = 0; j < nv; ++j) s += To(i, j) * bv[j];
        rr[i] = a[i] - ao[i] - s;
      }
      for (int i = 0; i < nc - 3; ++i) {
        for (int u = 0; u < nu; ++u) {
          double s = 0;
          for (int j = 0; j < nc; ++j) s += NtW(i, j) * Al(j, u);
          Tm(3 + i, u) = s;
        }
        double s = 0;
        for (int c = 0; c < nc; ++c) s += N(c, i) * fset[c];
        double s2 = 0;
        for (int j = 0; j < nc; ++j) s2 += NtW(i, j) * bl[j];
        rr[3 + i] = s - s2;
      }
      double eb[3] = {0, 0, 0};
      if (P.flying || P.sk) {
        Cx zb, pbp;
        P.rf[1].pose(q, zb, pbp);
        double vb[3], ab[3];
        point_task(v, 1, pbp, Tb, vb, ab);
        eb[0] = P.base_pose[0] - pbp.real();
        eb[1] = P.base_pose[1] - pbp.imag();
        eb[2] = wrap(P.base_pose[2] - std::arg(zb));
        if (P.flying) {
          for (int i = 0; i < 3; ++i) {
            for (int u = 0; u < nu; ++u) {
              double s = 0;
              for (int j = 0; j < nv; ++j) s += Tb(i, j) * Av(j, u);
              Tm(nc + i, u) = s;
            }
            double s = 0;
            for (int j = 0; j < nv; ++j) s += Tb(i, j) * bv[j];
            rr[nc + i] = bkp[i] * eb[i] - bkd[i] * vb[i] - ab[i] - s;
          }
        }
      }
      if (nrows == nu) {
        ui = rr;
        if (!lu_solve(luT, Tm, ui)) { fail_step = step; return 3; }
      } else {
        Eigen::MatrixXd Tmd = Tm;
        Eigen::JacobiSVD<Eigen::MatrixXd> svd(Tmd, Eigen::ComputeThinU | Eigen::ComputeThinV);
        svd.setThreshold(std::numeric_limits<double>::epsilon() * std::max(Tm.rows(), Tm.cols()));
        ui = svd.solve(rr);
      }
      for (int u = 0; u < nu; ++u) ui[u] = std::clamp(ui[u], -P.limit[u], P.limit[u]);  // NaN stays NaN
      double esum = 0;
      for (int k = 0; k < 3; ++k) esum += std::fabs(e[k]);
      if (P.sk)
        for (int k = 0; k < 3; ++k) esum += std::fabs(eb[k]);
      if (step >= P.shift && step < P.n_steps + P.shift) fitness += esum;
      if (err_out) {
        double* row = err_out + static_cast<long>(step) * P.n_vars;
        for (int k = 0; k < 3; ++k) row[k] = std::fabs(e[k]);
        if (P.sk)
          for (int k = 0; k < 3; ++k) row[3 + k] = std::fabs(eb[k]);
      }
      for (int j = 0; j < nv; ++j) {
        double s = 0;
        for (int u = 0; u < nu; ++u) s += Av(j, u) * ui[u];
        a1[j] = s + bv[j];
      }
      // ---- divergence checks ----
      const bool finite = all_finite(ui.data(), nu);
      if (!finite || !(res <= P.div_res) || !(max_abs(v.data(), nv) <= P.max_state)) {
        fail_step = step;
        return 1;
      }
      if (step == P.n_steps) break;  // the extra sample: nothing to integrate
      // ---- RKMK4 step with the held input ----
      kth[0] = v;
      kv[0] = a1;
      for (int s = 0; s < 3; ++s) {
        const double cdt = cs[s] * P.dt;
        theta = cdt * kth[s];
        integrate(q, theta, qi);
        vi = v + cdt * kv[s];
        round(qi, vi, false);
        terms();
        for (int j = 0; j < nv; ++j) {  // u @ Sx.T - h
          double su = 0;
          for (int u = 0; u < nu; ++u) su += Sx(j, u) * ui[u];
          fr[j] = su - h[j];
        }
        for (int c = 0; c < nc; ++c) mdrift[c] = -drift[c];
        if (!(factor_fast() && solve_fast(fr.data(), mdrift.data(), kv[s + 1].data(), lam.data()))) {
          build_K();
          tmp.head(nv) = fr;
          tmp.tail(nc) = mdrift;
          if (!lu_solve(luK, K, tmp)) { fail_step = step; return 2; }
          kv[s + 1] = tmp.head(nv);
        }
        dexp_inv(theta, vi, kth[s + 1]);
      }
      const double c6 = P.dt / 6;
      theta = c6 * (kth[0] + 2 * kth[1] + 2 * kth[2] + kth[3]);
      integrate(q, theta, qn);
      q = qn;
      v += c6 * (kv[0] + 2 * kv[1] + 2 * kv[2] + kv[3]);
      if (!all_finite(q.data(), P.nq) || !all_finite(v.data(), nv)) { fail_step = step; return 2; }
    }
    return 0;
  }
};

template <int NV_, int NC_, int NU_>
constexpr int Worker<NV_, NC_, NU_>::AX[3];

template <int NV_, int NC_, int NU_>
void run_all(const Problem& pb, int P, int n_threads, const double* kp, const double* kd,
             const double* bkp, const double* bkd, double* fitness, int* status, int* fail_step,
             int* projections, double* pin_time) {
  std::vector<std::string> errors(n_threads);
  std::atomic<int> next{0};
  auto work = [&](int tid) {
    try {
      Worker<NV_, NC_, NU_> w(pb);
      for (int i = next++; i < P; i = next++) {
        w.pin_time = 0;
        double* err = pb.errors ? pb.errors + static_cast<long>(i) * (pb.n_steps + 1) * pb.n_vars : nullptr;
        status[i] = w.run(kp + 3 * i, kd + 3 * i, bkp + 3 * i, bkd + 3 * i, fitness[i],
                          fail_step[i], projections[i], err);
        pin_time[i] = w.pin_time;
      }
    } catch (const std::exception& e) {
      errors[tid] = e.what();
    }
  };
  {
    std::vector<std::thread> threads;
    for (int t = 1; t < n_threads; ++t) threads.emplace_back(work, t);
    work(0);
    for (auto& t : threads) t.join();
  }
  for (const auto& e : errors)
    if (!e.empty()) throw std::runtime_error(e);
}

}  // namespace

COOPID_MODEL_SHIMS(coopid_model)

extern "C" {

// dims: nq, nv, nc, nu, ng, n_steps, flying, station_keeping, n_planar, n_scalar,
//       error_sample (0 start, 1 after), wrench_split (0 min-norm, 1 equal)
// scal: projection_tolerance, divergence_residual, max_state, dt, internal_force
// traj: n_steps + 1 samples; errors: P x (n_steps + 1) x (3 or 6), or null (not recorded)
int coopid_rollout(const void* model, int P, int n_threads, const int* dims, const int* planar,
                   const int* scalar, const double* D, const double* rf_mask, const int* rf_qidx,
                   const double* rf_c, const int* ee_joint, const double* ee_c, const double* limit,
                   const double* Sx, const double* traj, const double* scal, const double* q0,
                   const double* v0, const double* base_pose, const double* kp, const double* kd,
                   const double* bkp, const double* bkd, double* fitness, int* status,
                   int* fail_step, int* projections, double* pin_time, double* errors, char* err,
                   int errlen) {
  try {
    Problem pb;
    pb.model = static_cast<const pinocchio::Model*>(model);
    pb.nq = dims[0];
    pb.nv = dims[1];
    pb.nc = dims[2];
    pb.nu = dims[3];
    pb.ng = dims[4];
    pb.n_steps = dims[5];
    pb.flying = dims[6];
    pb.sk = dims[7];
    if (pb.nq != pb.model->nq || pb.nv != pb.model->nv) throw std::runtime_error("model size mismatch");
    for (int k = 0; k < dims[8]; ++k) {
      pb.planar_q.push_back(planar[2 * k]);
      pb.planar_v.push_back(planar[2 * k + 1]);
    }
    for (int k = 0; k < dims[9]; ++k) {
      pb.scalar_q.push_back(scalar[2 * k]);
      pb.scalar_v.push_back(scalar[2 * k + 1]);
    }
    pb.D = D;
    for (int f = 0; f < 2 + pb.ng; ++f) {
      RootFrame r;
      r.mask = rf_mask + f * pb.nv;
      for (int k = 0; k < 4; ++k) r.qidx[k] = rf_qidx[4 * f + k];
      const double* c = rf_c + 8 * f;
      r.jr = {c[0], c[1]};
      r.jp = {c[2], c[3]};
      r.fr = {c[4], c[5]};
      r.fp = {c[6], c[7]};
      pb.rf.push_back(r);
    }
    for (int g = 0; g < pb.ng; ++g) {
      pb.ee_joint.push_back(ee_joint[g]);
      pb.ee_fr.push_back({ee_c[4 * g], ee_c[4 * g + 1]});
      pb.ee_fp.push_back({ee_c[4 * g + 2], ee_c[4 * g + 3]});
    }
    pb.limit = limit;
    pb.Sx = Eigen::Map<const RowMat>(Sx, pb.nv, pb.nu);
    pb.traj = traj;
    pb.proj_tol = scal[0];
    pb.div_res = scal[1];
    pb.max_state = scal[2];
    pb.dt = scal[3];
    pb.internal_force = scal[4];
    pb.q0 = q0;
    pb.v0 = v0;
    pb.base_pose = base_pose;
    pb.shift = dims[10];
    pb.split = dims[11];
    pb.errors = errors;
    pb.n_vars = pb.sk ? 6 : 3;

    if (n_threads < 1) n_threads = 1;
    if (n_threads > P) n_threads = P > 0 ? P : 1;
    if (pb.nv == 9 && pb.nc == 6 && pb.nu == 6)
      run_all<9, 6, 6>(pb, P, n_threads, kp, kd, bkp, bkd, fitness, status, fail_step, projections, pin_time);
    else if (pb.nv == 12 && pb.nc == 6 && pb.nu == 6)
      run_all<12, 6, 6>(pb, P, n_threads, kp, kd, bkp, bkd, fitness, status, fail_step, projections, pin_time);
    else if (pb.nv == 12 && pb.nc == 6 && pb.nu == 9)
      run_all<12, 6, 9>(pb, P, n_threads, kp, kd, bkp, bkd, fitness, status, fail_step, projections, pin_time);
    else
      run_all<0, 0, 0>(pb, P, n_threads, kp, kd, bkp, bkd, fitness, status, fail_step, projections, pin_time);
    return 0;
  } catch (const std::exception& e) {
    coopid_native::copy_error(err, errlen, e.what());
    return 1;
  }
}

}  // extern "C"
