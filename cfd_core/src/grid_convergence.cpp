// Celik et al. (2008) grid convergence index; see grid_convergence.hpp.
#include "demcal/cfd/grid_convergence.hpp"
#include "format_number.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

namespace demcal::cfd {

GciResult CelikGci(double h1, double h2, double h3, double phi1, double phi2, double phi3) {
  using internal::fmt;
  if (!(h1 > 0 && h2 > h1 && h3 > h2) || !std::isfinite(h3))
    throw std::invalid_argument("gci: cell sizes " + fmt(h1) + ", " + fmt(h2) + ", " + fmt(h3) +
                                " m; need 0 < h1 (fine) < h2 < h3 (coarse)");
  if (!std::isfinite(phi1) || !std::isfinite(phi2) || !std::isfinite(phi3))
    throw std::invalid_argument("gci: responses " + fmt(phi1) + ", " + fmt(phi2) + ", " + fmt(phi3) + "; must be finite");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  GciResult g;
  g.h1 = h1, g.h2 = h2, g.h3 = h3;
  g.phi1 = phi1, g.phi2 = phi2, g.phi3 = phi3;
  g.r21 = h2 / h1;
  g.r32 = h3 / h2;
  g.eps21 = phi2 - phi1;
  g.eps32 = phi3 - phi2;
  g.observed_order = g.extrapolated = g.gci_fine = g.gci_coarse = g.asymptotic_ratio = nan;
  g.approximate_relative_error = phi1 != 0 ? std::abs((phi1 - phi2) / phi1) : nan;
  if (g.eps21 == 0.0 && g.eps32 == 0.0) {
    g.convergence = "exact";
    g.convergence_ratio = nan;
    g.extrapolated = phi1;
    g.extrapolated_relative_error = g.gci_fine = g.gci_coarse = 0.0;
    return g;
  }
  if (g.eps32 == 0.0 || g.eps21 == 0.0) {
    // Celik: the ratio is undefined; no order can be observed.
    g.convergence = g.eps32 == 0.0 ? "divergent" : "monotonic";
    g.convergence_ratio = g.eps32 == 0.0 ? std::numeric_limits<double>::infinity() : 0.0;
    return g;
  }
  g.convergence_ratio = g.eps21 / g.eps32;
  g.convergence = g.convergence_ratio < 0 ? "oscillatory" : g.convergence_ratio < 1 ? "monotonic" : "divergent";
  const double s = g.eps32 / g.eps21 > 0 ? 1.0 : -1.0;  // Eq. 3c
  const double lr = std::log(std::abs(g.eps32 / g.eps21));
  const double ln_r21 = std::log(g.r21);
  // Eq. 3a/3b by fixed-point iteration from q = 0.
  double p = std::abs(lr) / ln_r21;
  for (int it = 1; it <= 500; ++it) {
    const double a = std::pow(g.r21, p) - s, b = std::pow(g.r32, p) - s;
    const double q = (a > 0 && b > 0) ? std::log(a / b) : 0.0;
    const double pn = std::abs(lr + q) / ln_r21;
    g.order_iterations = it;
    if (!std::isfinite(pn)) break;
    const bool done = std::abs(pn - p) <= 1e-12 * std::max(1.0, std::abs(pn));
    p = pn;
    if (done) {
      g.order_converged = true;
      break;
    }
  }
  g.observed_order = p;
  const double r21p = std::pow(g.r21, p), r32p = std::pow(g.r32, p);
  g.extrapolated = (r21p * phi1 - phi2) / (r21p - 1.0);  // Eq. 4
  g.extrapolated_relative_error = g.extrapolated != 0 ? std::abs((g.extrapolated - phi1) / g.extrapolated) : nan;
  g.gci_fine = 1.25 * g.approximate_relative_error / (r21p - 1.0);  // Eq. 5c
  const double e32 = phi2 != 0 ? std::abs((phi2 - phi3) / phi2) : nan;
  g.gci_coarse = 1.25 * e32 / (r32p - 1.0);
  // Roache's check with absolute errors (exactly 1 for phi = phi0 + C h^p).
  g.asymptotic_ratio = (std::abs(g.eps32) / (r32p - 1.0)) / (r21p * std::abs(g.eps21) / (r21p - 1.0));
  return g;
}

}  // namespace demcal::cfd
