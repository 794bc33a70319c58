// The dense solves of coopid.controller.solve_task and numpy's lstsq / solve, on Eigen's
// factorisations (LU with partial pivoting, column-pivoted QR, complete orthogonal
// decomposition, SVD) rather than LAPACK's: equal to rounding.
#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine.hpp"

namespace coopid {

namespace {

// min |R_ii| / |R_00| of a column-pivoted QR of an m-column matrix above which
// sigma_min / sigma_max > RANK_TOLERANCE: sigma_min >= 3 |R_mm| / sqrt(4^m + 6m - 1) >= |R_mm| 2^-m
// (Faddeev, Kublanovskaya and Faddeeva) and sigma_max <= sqrt(m) |R_00|.
double qr_rank_margin(Eigen::Index m) {
  return RANK_TOLERANCE * std::ldexp(1.0, static_cast<int>(m)) * std::sqrt(double(m));
}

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

VectorXd min_norm_lstsq(const MatrixXd& A, const VectorXd& b) {
  if (A.cols() == 0) return VectorXd::Zero(0);
  return A.completeOrthogonalDecomposition().solve(b);
}

bool lu_solve(const MatrixXd& T, const VectorXd& r, VectorXd& u) {
  u = T.partialPivLu().solve(r);
  return u.allFinite();
}

bool solve_task(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* pp, VectorXd& u) {
  const Eigen::Index m = T.rows(), n = T.cols();
  if (m == n && P == nullptr && lu_solve(T, r, u)) return false;
  if (m < n && m > 0) {
    // Fast path for a T of clearly full row rank: with the column-pivoted QR T^T Pi = Q R,
    // min_i |R_ii| > qr_rank_margin(m) |R_00| proves that the SVD's rank test would pass; then
    // u_0 = Q_1 R_1^-T Pi^T r is the minimum-norm solution and Q_2 an orthonormal basis of
    // null(T), which give the same u as the SVD's. Otherwise the SVD decides, as in Python.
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
    const VectorXd w = (U.leftCols(k).transpose() * r)
                           .cwiseProduct(sv.cwiseQuotient((sv.cwiseProduct(sv).array() + lam2).matrix()));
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

}  // namespace coopid
