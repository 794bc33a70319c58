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
// columns.
//
// Every entry is a sum over the rows before it. Computed as scalar dot products (566 loops a
// factorisation of the Panda pair's, most a few terms long), their loop control and the branches
// that end them cost more than their arithmetic, most of all inside a rollout, where other code
// runs between two factorisations and the branch predictor forgets their lengths. So the work is
// arranged in row operations of fixed width, their running sums in registers (Eigen vectors of at
// most 16 entries, the width a template argument): consecutive columns with the same first row (a
// tree branch: an arm's joints, a free joint's six entries) form a block, and U is computed one row
// of a block at a time; a row of Y, over the constraint columns it can reach (a contiguous range:
// an arm's own weld, or every weld below a base); a row of S over the rows of Y where its column
// may be nonzero; and the right-hand sides' columns together. Each sum still runs over the same
// rows in the same order as the dense algorithm's, so the results are the dot products' to the last
// bit; only exact zeros are skipped (or added). The inputs and outputs are in the natural order
// (the multi-column solve's row-major).
#pragma once

#include <vector>

#include "engine.hpp"

namespace coopid {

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
  // [a; l] for every column of B = [F; G] ((nv + nc) x m, row-major in and out)
  void solve(const RowMatrixXd& B, RowMatrixXd& out);

  struct Run {  // consecutive indices [k0, k1)
    int k0, k1;
  };

 private:
  const int nv_, nc_;
  std::vector<int> first_, block_end_;  // block_end_[j]: the end of the block of column j
  std::vector<int> ylo_, yhi_;          // row i of Y may be nonzero in the columns [ylo_[i], yhi_[i])
  std::vector<int> urun_off_, crun_off_;  // per row of U, per column of Y: its runs
  std::vector<Run> urun_, crun_;
  std::vector<double> U_, Y_;  // U and Y (nv x nc) row-major
  std::vector<double> invd_, schur_, invs_, zeros_, z_, w_, zm_;
};

}  // namespace coopid
