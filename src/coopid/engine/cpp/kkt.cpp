// The skyline Schur-complement KKT solve of kkt.hpp.
#include "kkt.hpp"

#include <algorithm>
#include <cmath>

namespace coopid {

namespace {

bool all_finite(const double* x, long n) {
  for (long i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

}  // namespace

Kkt::Kkt(const KktStructure& st)
    : nv_(st.nv), nc_(st.nc), first_(st.first), U_(MatrixXd::Zero(st.nv, st.nv)), Y_(MatrixXd::Zero(st.nv, st.nc)),
      invd_(st.nv), schur_(static_cast<size_t>(st.nc) * st.nc), invs_(st.nc), z_(st.nv), w_(st.nv) {
  const int nv = nv_, nc = nc_;
  rk_off_.assign(1, 0);  // the rows of U: k > i with first[k] <= i
  for (int i = 0; i < nv; ++i) {
    for (int k = i + 1; k < nv; ++k)
      if (first_[k] <= i) rk_.push_back(k);
    rk_off_.push_back(static_cast<int>(rk_.size()));
  }
  std::vector<char> ynz(static_cast<size_t>(nc) * nv, 0);  // where Y = U^-T Jc^T may be nonzero
  ystart_.assign(nc, nv);
  for (int c = 0; c < nc; ++c) {
    std::vector<char> jc(nv, 0);
    for (const int j : st.jc_cols[c]) jc[j] = 1;
    for (int i = 0; i < nv; ++i) {
      bool nz = jc[i] != 0;
      for (int k = first_[i]; k < i && !nz; ++k) nz = ynz[c * nv + k] != 0;
      ynz[c * nv + i] = nz;
      if (nz && ystart_[c] == nv) ystart_[c] = i;
    }
  }
  yl_off_.assign(1, 0);  // per column of Y, its nonzero rows
  for (int c = 0; c < nc; ++c) {
    for (int i = 0; i < nv; ++i)
      if (ynz[c * nv + i]) yl_.push_back(i);
    yl_off_.push_back(static_cast<int>(yl_.size()));
  }
  sl_off_.assign(1, 0);  // per pair of columns of Y, the rows where both are nonzero
  for (int c = 0; c < nc; ++c)
    for (int d = 0; d < nc; ++d) {
      if (d >= c)
        for (int i = 0; i < nv; ++i)
          if (ynz[c * nv + i] && ynz[d * nv + i]) sl_.push_back(i);
      sl_off_.push_back(static_cast<int>(sl_.size()));
    }
  yc_off_.assign(1, 0);  // per row of Y, its nonzero columns
  for (int i = 0; i < nv; ++i) {
    for (int c = 0; c < nc; ++c)
      if (ynz[c * nv + i]) yc_.push_back(c);
    yc_off_.push_back(static_cast<int>(yc_.size()));
  }
}

bool Kkt::factor(const MatrixXd& M, const MatrixXd& Jc) {
  const int nv = nv_, nc = nc_;
  if (!all_finite(Jc.data(), Jc.size())) return false;
  const int* fs = first_.data();
  for (int i = 0; i < nv; ++i) {  // M = U^T U along the skyline
    const double* ui = U_.data() + static_cast<long>(i) * nv;  // column i of U
    const int fi = fs[i];
    const int I = nv - 1 - i;  // the entries in reversed order (see kkt.hpp)
    double d = M(I, I);
    for (int k = fi; k < i; ++k) d -= ui[k] * ui[k];
    if (!(d > 0) || !std::isfinite(d)) return false;
    const double r = std::sqrt(d);
    U_(i, i) = r;
    const double id = 1.0 / r;
    invd_[i] = id;
    for (int t = rk_off_[i]; t < rk_off_[i + 1]; ++t) {
      const int j = rk_[t];
      const double* uj = U_.data() + static_cast<long>(j) * nv;
      double s = M(nv - 1 - j, I);  // M(i, j) reversed: an upper entry of M
      for (int k = std::max(fi, fs[j]); k < i; ++k) s -= ui[k] * uj[k];
      U_(i, j) = s * id;
    }
  }
  for (int i = 0; i < nv; ++i) {  // the rows of Y = U^-T Jc^T, its columns interleaved
    const double* ui = U_.data() + static_cast<long>(i) * nv;
    const double id = invd_[i];
    for (int t = yc_off_[i]; t < yc_off_[i + 1]; ++t) {
      const int c = yc_[t];
      double* y = Y_.data() + static_cast<long>(c) * nv;
      double s = Jc(c, nv - 1 - i);
      for (int k = std::max(fs[i], ystart_[c]); k < i; ++k) s -= ui[k] * y[k];
      y[i] = s * id;
    }
  }
  for (int c = 0; c < nc; ++c)  // S = Y^T Y, its upper triangle (row-major)
    for (int d = c; d < nc; ++d) {
      const double* yc = Y_.data() + static_cast<long>(c) * nv;
      const double* yd = Y_.data() + static_cast<long>(d) * nv;
      double s = 0;
      for (int t = sl_off_[c * nc + d]; t < sl_off_[c * nc + d + 1]; ++t) s += yc[sl_[t]] * yd[sl_[t]];
      schur_[c * nc + d] = s;
    }
  for (int i = 0; i < nc; ++i) {  // S = R^T R in place
    double d = schur_[i * nc + i];
    for (int k = 0; k < i; ++k) d -= schur_[k * nc + i] * schur_[k * nc + i];
    if (!(d > 0) || !std::isfinite(d)) return false;
    const double r = std::sqrt(d);
    schur_[i * nc + i] = r;
    invs_[i] = 1.0 / r;
    for (int j = i + 1; j < nc; ++j) {
      double s = schur_[i * nc + j];
      for (int k = 0; k < i; ++k) s -= schur_[k * nc + i] * schur_[k * nc + j];
      schur_[i * nc + j] = s * invs_[i];
    }
  }
  return true;
}

void Kkt::solve(const double* f, const double* g, double* a, double* l) {
  const int nv = nv_, nc = nc_;
  const int* fs = first_.data();
  double* z = z_.data();
  for (int i = 0; i < nv; ++i) {  // z = U^-T f
    const double* ui = U_.data() + static_cast<long>(i) * nv;
    double s = f ? f[nv - 1 - i] : 0.0;
    for (int k = fs[i]; k < i; ++k) s -= ui[k] * z[k];
    z[i] = s * invd_[i];
  }
  for (int c = 0; c < nc; ++c) {  // l = g - Y^T z
    const double* y = Y_.data() + static_cast<long>(c) * nv;
    double s = 0;
    for (int t = yl_off_[c]; t < yl_off_[c + 1]; ++t) s += y[yl_[t]] * z[yl_[t]];
    l[c] = (g ? g[c] : 0.0) - s;
  }
  for (int i = 0; i < nc; ++i) {  // R^T x = l, R l = x
    double s = l[i];
    for (int k = 0; k < i; ++k) s -= schur_[k * nc + i] * l[k];
    l[i] = s * invs_[i];
  }
  for (int i = nc - 1; i >= 0; --i) {
    double s = l[i];
    for (int k = i + 1; k < nc; ++k) s -= schur_[i * nc + k] * l[k];
    l[i] = s * invs_[i];
  }
  double* w = w_.data();
  for (int i = 0; i < nv; ++i) {  // w = z + Y l
    double s = z[i];
    for (int t = yc_off_[i]; t < yc_off_[i + 1]; ++t) s += Y_(i, yc_[t]) * l[yc_[t]];
    w[i] = s;
  }
  for (int i = nv - 1; i >= 0; --i) {  // a = U^-1 w
    double s = w[i];
    for (int t = rk_off_[i]; t < rk_off_[i + 1]; ++t) s -= U_(i, rk_[t]) * w[rk_[t]];
    w[i] = s * invd_[i];  // w's entries below i are done with: a, reversed, in place
  }
  for (int i = 0; i < nv; ++i) a[nv - 1 - i] = w[i];
}

void Kkt::solve(const MatrixXd& B, MatrixXd& out) {
  const int nv = nv_, nc = nc_, m = static_cast<int>(B.cols());
  const int* fs = first_.data();
  zm_.resize(static_cast<size_t>(nv) * m);  // row-major nv x m
  lm_.resize(static_cast<size_t>(nc) * m);  // row-major nc x m
  am_.resize(static_cast<size_t>(nv) * m);
  s_.resize(m);
  double *Z = zm_.data(), *L = lm_.data(), *A = am_.data(), *s = s_.data();
  for (int i = 0; i < nv; ++i) {
    for (int j = 0; j < m; ++j) s[j] = B(nv - 1 - i, j);
    const double* ui = U_.data() + static_cast<long>(i) * nv;
    for (int k = fs[i]; k < i; ++k) {
      const double u = ui[k];
      const double* zk = Z + static_cast<long>(k) * m;
      for (int j = 0; j < m; ++j) s[j] -= u * zk[j];
    }
    double* zi = Z + static_cast<long>(i) * m;
    for (int j = 0; j < m; ++j) zi[j] = s[j] * invd_[i];
  }
  for (int c = 0; c < nc; ++c) {
    for (int j = 0; j < m; ++j) s[j] = 0;
    const double* y = Y_.data() + static_cast<long>(c) * nv;
    for (int t = yl_off_[c]; t < yl_off_[c + 1]; ++t) {
      const int k = yl_[t];
      const double* zk = Z + static_cast<long>(k) * m;
      for (int j = 0; j < m; ++j) s[j] += y[k] * zk[j];
    }
    double* lc = L + static_cast<long>(c) * m;
    for (int j = 0; j < m; ++j) lc[j] = B(nv + c, j) - s[j];
  }
  for (int i = 0; i < nc; ++i) {
    double* li = L + static_cast<long>(i) * m;
    for (int k = 0; k < i; ++k) {
      const double r = schur_[k * nc + i];
      const double* lk = L + static_cast<long>(k) * m;
      for (int j = 0; j < m; ++j) li[j] -= r * lk[j];
    }
    for (int j = 0; j < m; ++j) li[j] *= invs_[i];
  }
  for (int i = nc - 1; i >= 0; --i) {
    double* li = L + static_cast<long>(i) * m;
    for (int k = i + 1; k < nc; ++k) {
      const double r = schur_[i * nc + k];
      const double* lk = L + static_cast<long>(k) * m;
      for (int j = 0; j < m; ++j) li[j] -= r * lk[j];
    }
    for (int j = 0; j < m; ++j) li[j] *= invs_[i];
  }
  for (int i = nv - 1; i >= 0; --i) {
    const double* zi = Z + static_cast<long>(i) * m;
    for (int j = 0; j < m; ++j) s[j] = zi[j];
    for (int t = yc_off_[i]; t < yc_off_[i + 1]; ++t) {
      const double y = Y_(i, yc_[t]);
      const double* lc = L + static_cast<long>(yc_[t]) * m;
      for (int j = 0; j < m; ++j) s[j] += y * lc[j];
    }
    for (int t = rk_off_[i]; t < rk_off_[i + 1]; ++t) {
      const double u = U_(i, rk_[t]);
      const double* ak = A + static_cast<long>(rk_[t]) * m;
      for (int j = 0; j < m; ++j) s[j] -= u * ak[j];
    }
    double* ai = A + static_cast<long>(i) * m;
    for (int j = 0; j < m; ++j) ai[j] = s[j] * invd_[i];
  }
  out.resize(nv + nc, m);
  for (int i = 0; i < nv; ++i)
    for (int j = 0; j < m; ++j) out(nv - 1 - i, j) = A[static_cast<long>(i) * m + j];
  for (int c = 0; c < nc; ++c)
    for (int j = 0; j < m; ++j) out(nv + c, j) = L[static_cast<long>(c) * m + j];
}

}  // namespace coopid
