// The dense solves of coopid.controller.solve_task and numpy's solve, and the null-space basis of
// the grasp map: the paths a step takes every time (LU with partial pivoting, Cholesky, the
// column-pivoted QR that proves a task's rank, Householder reflections); the rank-deficient
// fallbacks are in svd.cpp. Equal to LAPACK's to rounding.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "engine.hpp"

namespace coopid {

namespace {

// min |R_ii| / |R_00| of a column-pivoted QR of an m-column matrix above which
// sigma_min / sigma_max > RANK_TOLERANCE: sigma_min >= 3 |R_mm| / sqrt(4^m + 6m - 1) >= |R_mm| 2^-m
// (Faddeev, Kublanovskaya and Faddeeva) and sigma_max <= sqrt(m) |R_00|.
double qr_rank_margin(Eigen::Index m) {
  return RANK_TOLERANCE * std::ldexp(1.0, static_cast<int>(m)) * std::sqrt(double(m));
}

// The Householder QR A Pi = Q R of an n x m matrix (n >= m), in place (LAPACK's reflectors
// H_j = I - tau_j v_j v_j^T, v_j[j] = 1, v_j's other entries below R's diagonal): with column
// pivoting, each step's pivot the remaining column of largest norm over the remaining rows
// (computed again each step, not downdated); without it, Pi = I (numpy.linalg.qr's). Buffers of
// its own, reused from call to call: a step allocates nothing.
struct HouseholderQR {
  std::vector<double> a, tau;  // a: column-major n x m
  std::vector<int> perm;       // A Pi's column j is A's column perm[j]
  int n = 0, m = 0;

  // of T^T, for an m x n T
  void compute_transposed(const MatrixXd& T, bool pivot) {
    m = static_cast<int>(T.rows());
    n = static_cast<int>(T.cols());
    a.resize(static_cast<size_t>(n) * m);
    tau.assign(m, 0.0);
    perm.resize(m);
    double* A = a.data();
    for (int j = 0; j < m; ++j) {
      perm[j] = j;
      for (int i = 0; i < n; ++i) A[static_cast<size_t>(j) * n + i] = T(j, i);
    }
    for (int j = 0; j < m; ++j) {
      int p = j;
      double best = -1.0;
      for (int c = j; pivot && c < m; ++c) {
        const double* col = A + static_cast<size_t>(c) * n;
        double s = 0.0;
        for (int i = j; i < n; ++i) s += col[i] * col[i];
        if (s > best) {
          best = s;
          p = c;
        }
      }
      double* v = A + static_cast<size_t>(j) * n;
      if (p != j) {
        std::swap_ranges(v, v + n, A + static_cast<size_t>(p) * n);
        std::swap(perm[j], perm[p]);
      }
      const double alpha = v[j];
      double tail = 0.0;
      for (int i = j + 1; i < n; ++i) tail += v[i] * v[i];
      if (tail == 0.0) continue;  // nothing to reflect: tau_j = 0
      const double norm = std::sqrt(alpha * alpha + tail);
      const double beta = alpha >= 0 ? -norm : norm;
      const double t = (beta - alpha) / beta;
      tau[j] = t;
      const double scale = 1.0 / (alpha - beta);
      for (int i = j + 1; i < n; ++i) v[i] *= scale;
      v[j] = beta;
      for (int c = j + 1; c < m; ++c) {  // H_j applied to the remaining columns
        double* col = A + static_cast<size_t>(c) * n;
        double s = col[j];
        for (int i = j + 1; i < n; ++i) s += v[i] * col[i];
        s *= t;
        col[j] -= s;
        for (int i = j + 1; i < n; ++i) col[i] -= s * v[i];
      }
    }
  }
  double R(int i, int j) const { return a[static_cast<size_t>(j) * n + i]; }
  // x = Q x, x of n entries: H_0 H_1 ... H_{m-1} x, from the last reflector
  void apply_q(double* x) const {
    const double* A = a.data();
    for (int j = m - 1; j >= 0; --j) {
      const double t = tau[j];
      if (t == 0.0) continue;
      const double* v = A + static_cast<size_t>(j) * n;
      double s = x[j];
      for (int i = j + 1; i < n; ++i) s += v[i] * x[i];
      s *= t;
      x[j] -= s;
      for (int i = j + 1; i < n; ++i) x[i] -= s * v[i];
    }
  }
};

}  // namespace

double max_abs(const VectorXd& x) {
  double m = 0.0;
  for (Eigen::Index i = 0; i < x.size(); ++i) {
    const double a = std::fabs(x[i]);
    if (std::isnan(a)) return a;
    m = std::max(m, a);
  }
  return m;
}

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


VectorXd min_norm_full_rank(const MatrixXd& A, const VectorXd& b) {
  const Eigen::Index m = A.rows(), n = A.cols();
  if (m > 0 && m <= n) {
    MatrixXd L(m, m);  // A A^T = L L^T, by columns of its lower triangle
    bool spd = true;
    for (Eigen::Index j = 0; j < m && spd; ++j) {
      for (Eigen::Index i = j; i < m; ++i) {
        double s = A.row(i).dot(A.row(j));
        for (Eigen::Index k = 0; k < j; ++k) s -= L(i, k) * L(j, k);
        if (i == j) {
          spd = s > 0 && std::isfinite(s);
          L(j, j) = std::sqrt(s);
        } else {
          L(i, j) = s / L(j, j);
        }
      }
    }
    if (spd) {
      VectorXd y = b;
      for (Eigen::Index i = 0; i < m; ++i) {
        for (Eigen::Index k = 0; k < i; ++k) y[i] -= L(i, k) * y[k];
        y[i] /= L(i, i);
      }
      for (Eigen::Index i = m - 1; i >= 0; --i) {
        for (Eigen::Index k = i + 1; k < m; ++k) y[i] -= L(k, i) * y[k];
        y[i] /= L(i, i);
      }
      VectorXd x = A.transpose() * y;
      if (x.allFinite()) return x;
    }
  }
  return min_norm_lstsq(A, b);
}

VectorXd least_squares(const MatrixXd& A, const VectorXd& b) {
  const Eigen::Index m = A.rows(), n = A.cols();
  if (n > 0 && m >= n) {  // full column rank: (A^T A) x = A^T b by Cholesky
    MatrixXd AtA(n, n);
    for (Eigen::Index j = 0; j < n; ++j)
      for (Eigen::Index i = j; i < n; ++i) AtA(i, j) = A.col(i).dot(A.col(j));
    const Eigen::LLT<MatrixXd> llt(AtA);
    if (llt.info() == Eigen::Success) {
      VectorXd x = llt.solve(A.transpose() * b);
      if (x.allFinite()) return x;
    }
  }
  return min_norm_lstsq(A, b);
}

bool lu_solve(const MatrixXd& T, const VectorXd& r, VectorXd& u) {
  const Eigen::Index n = T.rows();
  if (n != T.cols() || n > 16) {
    u = T.partialPivLu().solve(r);
    return u.allFinite();
  }
  // LU with partial pivoting (LAPACK's getrf, row by row), then the two triangular solves
  double a[16 * 16];
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < n; ++j) a[i * n + j] = T(i, j);
  u = r;
  for (Eigen::Index k = 0; k < n; ++k) {
    Eigen::Index p = k;
    for (Eigen::Index i = k + 1; i < n; ++i)
      if (std::fabs(a[i * n + k]) > std::fabs(a[p * n + k])) p = i;
    if (p != k) {
      for (Eigen::Index j = 0; j < n; ++j) std::swap(a[k * n + j], a[p * n + j]);
      std::swap(u[k], u[p]);
    }
    const double pivot = a[k * n + k];
    for (Eigen::Index i = k + 1; i < n; ++i) {
      const double l = a[i * n + k] / pivot;
      a[i * n + k] = l;
      for (Eigen::Index j = k + 1; j < n; ++j) a[i * n + j] -= l * a[k * n + j];
      u[i] -= l * u[k];
    }
  }
  for (Eigen::Index i = n - 1; i >= 0; --i) {
    double s = u[i];
    for (Eigen::Index j = i + 1; j < n; ++j) s -= a[i * n + j] * u[j];
    u[i] = s / a[i * n + i];
  }
  return u.allFinite();
}

void null_basis_rows(const MatrixXd& G, MatrixXd& Nt) {
  // The Householder QR of G^T (m x n), then Q e_k for k >= n
  thread_local HouseholderQR buffers;
  HouseholderQR& qr = buffers;
  qr.compute_transposed(G, false);
  const Eigen::Index n = G.rows(), m = G.cols();
  thread_local VectorXd x_buffer;
  VectorXd& x = x_buffer;
  Nt.resize(m - n, m);
  for (Eigen::Index k = n; k < m; ++k) {
    x.setZero(m);
    x[k] = 1.0;
    qr.apply_q(x.data());
    Nt.row(k - n) = x.transpose();
  }
}

bool solve_task(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* pp, VectorXd& u) {
  const Eigen::Index m = T.rows(), n = T.cols();
  if (m == n && P == nullptr && lu_solve(T, r, u)) return false;
  if (m < n && m > 0) {
    // Fast path for a T of clearly full row rank: with the column-pivoted QR T^T Pi = Q R,
    // min_i |R_ii| > qr_rank_margin(m) |R_00| proves that the SVD's rank test would pass; then
    // u_0 = Q_1 R_1^-T Pi^T r is the minimum-norm solution and Q_2 an orthonormal basis of
    // null(T), which give the same u as the SVD's. Otherwise the SVD decides, as in Python.
    thread_local HouseholderQR buffers;
    HouseholderQR& qr = buffers;
    qr.compute_transposed(T, true);
    double rmin = std::numeric_limits<double>::infinity();
    for (int i = 0; i < m; ++i) rmin = std::min(rmin, std::fabs(qr.R(i, i)));
    if (rmin > qr_rank_margin(m) * std::fabs(qr.R(0, 0))) {
      // Q applied to vectors, never formed: u_0 = Q [y; 0] with R^T y = Pi^T r, null(T) = Q [0; I]
      u.setZero(n);
      for (int i = 0; i < m; ++i) {
        double s = r[qr.perm[i]];
        for (int k = 0; k < i; ++k) s -= qr.R(k, i) * u[k];
        u[i] = s / qr.R(i, i);
      }
      qr.apply_q(u.data());
      if (P == nullptr) return false;
      thread_local MatrixXd null_basis;
      MatrixXd& Zn = null_basis;
      Zn.setZero(n, n - m);
      for (Eigen::Index k = 0; k < n - m; ++k) {
        Zn(m + k, k) = 1.0;
        qr.apply_q(Zn.col(k).data());
      }
      const VectorXd z = least_squares(*P * Zn, *pp - *P * u);
      u.noalias() += Zn * z;
      return false;
    }
  }
  return solve_task_svd(T, r, P, pp, u);
}

}  // namespace coopid
