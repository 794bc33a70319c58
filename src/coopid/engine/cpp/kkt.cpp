// The blocked skyline Schur-complement KKT solve of kkt.hpp.
#include "kkt.hpp"

#include <algorithm>
#include <cmath>

namespace coopid {

namespace {

// out[t] = init[t] - sum_k coef[k cs] src[k ss + t] (ADD: + sum_k), t < W, k from k0 to k1 - 1 in
// order: W running sums in registers (an Eigen vector of fixed size, added in packets), so the
// rows k follow each other without waiting on memory
template <int W, bool ADD>
inline void rows_w(double* out, const double* init, const double* coef, long cs, const double* src, long ss, int k0,
                   int k1) {
  using V = Eigen::Matrix<double, W, 1>;
  V acc = Eigen::Map<const V>(init);
  for (int k = k0; k < k1; ++k) {
    if (ADD) acc.noalias() += coef[k * cs] * Eigen::Map<const V>(src + k * ss);
    else acc.noalias() -= coef[k * cs] * Eigen::Map<const V>(src + k * ss);
  }
  Eigen::Map<V> res(out);
  res = acc;
}

// rows_w over any width w, in pieces of at most 16 columns
template <bool ADD = false>
inline __attribute__((always_inline)) void rows(int w, double* out, const double* init, const double* coef, long cs,
                                                const double* src, long ss, int k0, int k1) {
  if (k0 >= k1) {
    if (out != init)
      for (int t = 0; t < w; ++t) out[t] = init[t];
    return;
  }
  for (; w > 16; w -= 16, out += 16, init += 16, src += 16) rows_w<16, ADD>(out, init, coef, cs, src, ss, k0, k1);
  switch (w) {
    case 1: rows_w<1, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 2: rows_w<2, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 3: rows_w<3, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 4: rows_w<4, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 5: rows_w<5, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 6: rows_w<6, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 7: rows_w<7, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 8: rows_w<8, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 9: rows_w<9, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 10: rows_w<10, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 11: rows_w<11, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 12: rows_w<12, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 13: rows_w<13, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 14: rows_w<14, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 15: rows_w<15, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    case 16: rows_w<16, ADD>(out, init, coef, cs, src, ss, k0, k1); break;
    default: break;
  }
}

// index k appended to the runs from `begin` on: it extends the last run when it follows it
void add_run(std::vector<Kkt::Run>& runs, int begin, int k) {
  if (static_cast<int>(runs.size()) > begin && runs.back().k1 == k)
    ++runs.back().k1;
  else
    runs.push_back({k, k + 1});
}

}  // namespace

Kkt::Kkt(const KktStructure& st)
    : nv_(st.nv), nc_(st.nc), first_(st.first), block_end_(st.nv), ylo_(st.nv, 0), yhi_(st.nv, 0),
      U_(static_cast<size_t>(st.nv) * st.nv, 0.0),
      Y_(static_cast<size_t>(st.nv) * st.nc, 0.0), invd_(st.nv), schur_(static_cast<size_t>(st.nc) * st.nc),
      invs_(st.nc), zeros_(st.nc, 0.0), z_(st.nv), w_(st.nv) {
  const int nv = nv_, nc = nc_;
  for (int e = nv; e > 0;) {  // blocks: runs of columns with the same first row
    int s = e - 1;
    while (s > 0 && first_[s - 1] == first_[e - 1] && first_[e - 1] <= s - 1) --s;
    for (int j = s; j < e; ++j) block_end_[j] = e;
    e = s;
  }
  std::vector<char> ynz(static_cast<size_t>(nc) * nv, 0);  // where Y = U^-T Jc^T may be nonzero
  for (int c = 0; c < nc; ++c) {
    std::vector<char> jc(nv, 0);
    for (const int j : st.jc_cols[c]) jc[j] = 1;
    for (int i = 0; i < nv; ++i) {
      bool nz = jc[i] != 0;
      for (int k = first_[i]; k < i && !nz; ++k) nz = ynz[c * nv + k] != 0;
      ynz[c * nv + i] = nz;
    }
  }
  for (int i = 0; i < nv; ++i) {  // row i of Y: the range of its nonzero columns
    int lo = nc, hi = 0;
    for (int c = 0; c < nc; ++c)
      if (ynz[c * nv + i]) {
        lo = std::min(lo, c);
        hi = c + 1;
      }
    ylo_[i] = hi > 0 ? lo : 0;
    yhi_[i] = hi;
  }
  urun_off_.assign(1, 0);  // per row i of U, its nonzero columns k > i
  for (int i = 0; i < nv; ++i) {
    for (int k = i + 1; k < nv; ++k)
      if (first_[k] <= i) add_run(urun_, urun_off_.back(), k);
    urun_off_.push_back(static_cast<int>(urun_.size()));
  }
  crun_off_.assign(1, 0);  // per column c of Y, its nonzero rows
  for (int c = 0; c < nc; ++c) {
    for (int i = 0; i < nv; ++i)
      if (ylo_[i] <= c && c < yhi_[i]) add_run(crun_, crun_off_.back(), i);
    crun_off_.push_back(static_cast<int>(crun_.size()));
  }
}

bool Kkt::factor(const MatrixXd& M, const MatrixXd& Jc) {
  const int nv = nv_, nc = nc_;
  // M and Jc are not checked for NaN or infinity entry by entry: such a value reaches a pivot of U
  // or of R (S's diagonal is the sum of the squares of Y's column, and Y holds every entry of Jc
  // that may be nonzero), whose test refuses it
  double* U = U_.data();
  for (int s = 0; s < nv;) {  // M = U^T U, a block of columns [s, e) at a time, row by row
    const int e = block_end_[s], f = first_[s];
    for (int i = f; i < e; ++i) {
      const int j0 = std::max(i, s), w = e - j0;
      // row i of U over the block's columns from j0, in place: M(i, j) reversed (upper entries), minus
      // the rows above it, then scaled by its pivot
      double* row = U + static_cast<long>(i) * nv + j0;
      const double* mi = M.data() + static_cast<long>(nv - 1 - i) * nv + (nv - 1 - j0);
      for (int t = 0; t < w; ++t) row[t] = mi[-t];
      const int lo = i < s ? std::max(first_[i], f) : f;
      rows(w, row, row, U + i, nv, U + j0, nv, lo, i);  // coefficients: column i of U
      if (i >= s) {  // a row of the block's own triangle: its pivot
        const double d = row[0];
        if (!(d > 0) || !std::isfinite(d)) return false;
        const double root = std::sqrt(d);
        row[0] = root;
        invd_[i] = 1.0 / root;
        for (int t = 1; t < w; ++t) row[t] *= invd_[i];
      } else {
        for (int t = 0; t < w; ++t) row[t] *= invd_[i];
      }
    }
    s = e;
  }
  double* Y = Y_.data();
  for (int i = 0; i < nv; ++i) {  // the rows of Y = U^-T Jc^T
    const int c0 = ylo_[i], c1 = yhi_[i];
    if (c0 == c1) continue;
    // Jc(c, i) reversed (contiguous in c) minus the rows of Y above, over the whole range: a row k
    // reaching fewer columns adds exact zeros in the others
    double* yi = Y + static_cast<long>(i) * nc;
    rows(c1 - c0, yi + c0, Jc.data() + static_cast<long>(nv - 1 - i) * nc + c0, U + i, nv, Y + c0, nc, first_[i], i);
    const double id = invd_[i];
    for (int c = c0; c < c1; ++c) yi[c] *= id;
  }
  // S = Y^T Y, its upper triangle (row-major): row c, over Y's rows where column c may be nonzero,
  // summed with the sign turned (0 - y y' - ..., exactly the negated sum)
  double* S = schur_.data();
  for (int c = 0; c < nc; ++c) {
    double* sc = S + static_cast<long>(c) * nc + c;
    const double* init = zeros_.data();
    for (int t = crun_off_[c]; t < crun_off_[c + 1]; ++t, init = sc)
      rows(nc - c, sc, init, Y + c, nc, Y + c, nc, crun_[t].k0, crun_[t].k1);
    if (init != sc)
      for (int d = 0; d < nc - c; ++d) sc[d] = 0.0;
    for (int d = 0; d < nc - c; ++d) sc[d] = -sc[d];
  }
  for (int i = 0; i < nc; ++i) {  // S = R^T R in place, row by row
    double* si = S + static_cast<long>(i) * nc;
    rows(nc - i, si + i, si + i, S + i, nc, S + i, nc, 0, i);
    const double d = si[i];
    if (!(d > 0) || !std::isfinite(d)) return false;
    const double root = std::sqrt(d);
    si[i] = root;
    invs_[i] = 1.0 / root;
    for (int j = i + 1; j < nc; ++j) si[j] *= invs_[i];
  }
  return true;
}

void Kkt::solve(const double* f, const double* g, double* a, double* l) {
  const int nv = nv_, nc = nc_;
  const double *U = U_.data(), *Y = Y_.data(), *S = schur_.data();
  double* z = z_.data();
  for (int i = 0; i < nv; ++i) z[i] = f ? f[nv - 1 - i] : 0.0;
  for (int i = 0; i < nv; ++i) {  // z = U^-T f: z_i, then its terms taken from the entries of z it reaches
    z[i] *= invd_[i];
    const double* ui = U + static_cast<long>(i) * nv;
    for (int t = urun_off_[i]; t < urun_off_[i + 1]; ++t) {
      const int k0 = urun_[t].k0, w = urun_[t].k1 - k0;
      rows(w, z + k0, z + k0, z + i, 0, ui + k0, 0, 0, 1);
    }
  }
  for (int c = 0; c < nc; ++c) l[c] = 0.0;  // l = g - Y^T z: the sum over Y's rows with the sign turned
  rows(nc, l, l, z, 1, Y, nc, 0, nv);
  for (int c = 0; c < nc; ++c) l[c] = (g ? g[c] : 0.0) + l[c];
  for (int i = 0; i < nc; ++i) {  // R^T x = l in place: x_i, then its terms taken from the entries after it
    l[i] *= invs_[i];
    rows(nc - 1 - i, l + i + 1, l + i + 1, l + i, 0, S + static_cast<long>(i) * nc + i + 1, 0, 0, 1);
  }
  for (int i = nc - 1; i >= 0; --i) {  // R l = x
    double s = l[i];
    const double* si = S + static_cast<long>(i) * nc;
    for (int k = i + 1; k < nc; ++k) s -= si[k] * l[k];
    l[i] = s * invs_[i];
  }
  double* w = w_.data();
  for (int i = nv - 1; i >= 0; --i) {  // w = z + Y l, a = U^-1 w
    const double* yi = Y + static_cast<long>(i) * nc;
    double s = z[i];
    for (int c = ylo_[i]; c < yhi_[i]; ++c) s += yi[c] * l[c];
    const double* ui = U + static_cast<long>(i) * nv;
    for (int t = urun_off_[i]; t < urun_off_[i + 1]; ++t)
      for (int j = urun_[t].k0; j < urun_[t].k1; ++j) s -= ui[j] * w[j];
    w[i] = s * invd_[i];
  }
  for (int i = 0; i < nv; ++i) a[nv - 1 - i] = w[i];
}

void Kkt::solve(const RowMatrixXd& B, RowMatrixXd& out) {
  const int nv = nv_, nc = nc_, m = static_cast<int>(B.cols());
  const double *U = U_.data(), *Y = Y_.data(), *S = schur_.data(), *Bm = B.data();
  zm_.resize(static_cast<size_t>(nv) * m);  // row-major nv x m, reversed order
  out.resize(nv + nc, m);
  // L is solved in place in out's last nc rows; A = U^-1 (...) is written into out's first nv rows
  // in the natural order, row i of the reversed order at nv - 1 - i (read back with stride -m)
  double *Z = zm_.data(), *L = out.data() + static_cast<long>(nv) * m, *A = out.data() + static_cast<long>(nv - 1) * m;
  for (int i = 0; i < nv; ++i) {  // Z = U^-T F
    double* zi = Z + static_cast<long>(i) * m;
    rows(m, zi, Bm + static_cast<long>(nv - 1 - i) * m, U + i, nv, Z, m, first_[i], i);
    const double id = invd_[i];
    for (int j = 0; j < m; ++j) zi[j] *= id;
  }
  for (int c = 0; c < nc; ++c) {  // L = G - Y^T Z: the sum with the sign turned, then added to G
    double* lc = L + static_cast<long>(c) * m;
    for (int j = 0; j < m; ++j) lc[j] = 0.0;
    for (int t = crun_off_[c]; t < crun_off_[c + 1]; ++t) rows(m, lc, lc, Y + c, nc, Z, m, crun_[t].k0, crun_[t].k1);
    const double* gc = Bm + static_cast<long>(nv + c) * m;
    for (int j = 0; j < m; ++j) lc[j] = gc[j] + lc[j];
  }
  for (int i = 0; i < nc; ++i) {  // R^T X = L, R L = X
    double* li = L + static_cast<long>(i) * m;
    rows(m, li, li, S + i, nc, L, m, 0, i);
    for (int j = 0; j < m; ++j) li[j] *= invs_[i];
  }
  for (int i = nc - 1; i >= 0; --i) {
    double* li = L + static_cast<long>(i) * m;
    rows(m, li, li, S + static_cast<long>(i) * nc, 1, L, m, i + 1, nc);
    for (int j = 0; j < m; ++j) li[j] *= invs_[i];
  }
  for (int i = nv - 1; i >= 0; --i) {  // A = U^-1 (Z + Y L)
    double* ai = A - static_cast<long>(i) * m;
    const double* yi = Y + static_cast<long>(i) * nc;
    rows<true>(m, ai, Z + static_cast<long>(i) * m, yi, 1, L, m, ylo_[i], yhi_[i]);
    const double* ui = U + static_cast<long>(i) * nv;
    for (int t = urun_off_[i]; t < urun_off_[i + 1]; ++t) rows(m, ai, ai, ui, 1, A, -m, urun_[t].k0, urun_[t].k1);
    const double id = invd_[i];
    for (int j = 0; j < m; ++j) ai[j] *= id;
  }
}

}  // namespace coopid
