// The closed-chain KKT solve of coopid.dynamics.kkt_solve, by its Schur complement:
//
//   [[M, -Jc^T], [Jc, 0]] [a; l] = [f; g]:   M = U^T U (Cholesky),  Y = U^-T Jc^T,
//   S = Jc M^-1 Jc^T = Y^T Y = R^T R,   l = S^-1 (g - Y^T U^-T f),   a = U^-1 (U^-T f + Y l).
//
// The arithmetic follows the kinematic tree's sparsity, found once per system (KktStructure).
// It works on the velocity entries in reversed order, children before their parents (Pinocchio's
// U D U^T of M rests on the same fact): M(i, j) is zero unless the joints of i and j are on one
// branch, and in this order the entries related to j and before it are the rest of j's subtree,
// contiguous, so U keeps M's skyline (the first structurally nonzero row of every column) with no
// fill outside it, however many branches the tree has (in the natural order a floating base would
// fill the blocks between its arms). Y is zero outside the rows reachable from Jc's nonzero
// columns. Only exact zeros are skipped, so this is the dense algorithm's arithmetic. Several
// right-hand sides (the controller's affine map, nu + 1 columns) are solved at once, their columns
// interleaved in the inner loops. The inputs and outputs are in the natural order.
#pragma once

#include <vector>

#include "engine.hpp"

namespace coopid {

// The sparsity of a system's KKT matrix
// The sparsity of a system's KKT matrix, its velocity entries in reversed order (entry nv - 1 - j)
struct KktStructure {
  int nv = 0, nc = 0;
  std::vector<int> first;                 // first[j]: the first row i <= j of column j of M that may be nonzero
  std::vector<std::vector<int>> jc_cols;  // per constraint row: the columns where Jc may be nonzero
};

class Kkt {
 public:
  explicit Kkt(const KktStructure& structure);
  // Factors M (its upper triangle is read) and Jc; false when a matrix is not finite or M or S is
  // not positive definite (the caller then solves the whole matrix by LU)
  bool factor(const MatrixXd& M, const MatrixXd& Jc);
  // [a; l] for the right-hand side [f; g] (g null: zero)
  void solve(const double* f, const double* g, double* a, double* l);
  // [a; l] for every column of B = [F; G] ((nv + nc) x m)
  void solve(const MatrixXd& B, MatrixXd& out);

 private:
  const int nv_, nc_;
  std::vector<int> first_, ystart_, rk_off_, rk_, yl_off_, yl_, sl_off_, sl_, yc_off_, yc_;
  MatrixXd U_, Y_;
  std::vector<double> invd_, schur_, invs_, z_, w_, zm_, lm_, am_, s_;
};

}  // namespace coopid
