// coopid.lie: q (+) theta and Jr(theta)^-1 v, exact on every joint. 1-DoF joints add, planar
// joints use coopid's closed-form SE(2) maps with their series near zero (the constants are
// coopid.lie's SINC_SERIES_BELOW and DEXP_SERIES_BELOW), and any other joint (free-flyer, ...)
// Pinocchio's own integrate and dIntegrate.
#include "pinocchio_context.hpp"

#include <cmath>

namespace coopid {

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
  if (s.n_other) {
    pinocchio::dIntegrate(m.model, q, theta, m.Jdi, pinocchio::ARG1);
    for (int j = 0; j < s.n_other; ++j) {
      const int iv = s.other[4 * j + 2], n = s.other[4 * j + 3];
      out.segment(iv, n) = m.Jdi.block(iv, iv, n, n).partialPivLu().solve(v.segment(iv, n));
    }
  }
}

}  // namespace coopid
