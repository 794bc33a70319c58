// The rank-revealing fallbacks of coopid.controller.solve_task and numpy's lstsq: the SVD rank test
// with damped least squares for a rank-deficient task, and the minimum-norm least-squares
// solution by complete orthogonal decomposition (Eigen's, equal to LAPACK's to rounding). Apart
// from linalg.cpp, whose paths every step takes, so that the two compile in parallel.
#include <Eigen/Dense>

#include <algorithm>

#include "engine.hpp"

namespace coopid {

VectorXd min_norm_lstsq(const MatrixXd& A, const VectorXd& b) {
  if (A.cols() == 0) return VectorXd::Zero(0);
  return A.completeOrthogonalDecomposition().solve(b);
}

bool solve_task_svd(const MatrixXd& T, const VectorXd& r, const MatrixXd* P, const VectorXd* pp, VectorXd& u) {
  const Eigen::Index m = T.rows(), n = T.cols();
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
