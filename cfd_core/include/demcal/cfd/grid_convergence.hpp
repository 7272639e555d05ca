// Grid convergence index (GCI) of a scalar response on three grids, by the
// procedure of Celik, Ghia, Roache, Freitas, Coleman & Raad (2008),
// "Procedure for estimation and reporting of uncertainty due to
// discretization in CFD applications", J. Fluids Eng. 130, 078001
// (equation numbers below are that paper's):
//   h_i: representative cell size (Eq. 1: h = [sum dV / N]^(1/3)), h1 < h2 < h3
//   r21 = h2/h1, r32 = h3/h2 (should be > 1.3, the paper's rule of thumb)
//   eps21 = phi2 - phi1, eps32 = phi3 - phi2, s = sign(eps32/eps21)      (Eq. 3c)
//   p = |ln|eps32/eps21| + q(p)| / ln r21                                (Eq. 3a)
//   q(p) = ln((r21^p - s)/(r32^p - s))                                   (Eq. 3b)
//     (solved by fixed-point iteration from q = 0; exact in one step when r21 = r32)
//   phi_ext21 = (r21^p phi1 - phi2)/(r21^p - 1)                          (Eq. 4)
//   e_a21 = |(phi1 - phi2)/phi1|,  e_ext21 = |(phi_ext21 - phi1)/phi_ext21|  (Eqs. 5a, 5b)
//   GCI_fine21 = 1.25 e_a21 / (r21^p - 1)                                (Eq. 5c)
// and the same on the coarser pair, GCI32 = 1.25 e_a32 / (r32^p - 1), and
// the asymptotic-range check GCI32 / (r21^p GCI21) ~ 1 (Roache 1998,
// Verification and Validation in Computational Science and Engineering),
// evaluated with the absolute errors |eps32|/(r32^p - 1) over
// r21^p |eps21|/(r21^p - 1) so that it is exactly 1 for phi = phi0 + C h^p.
// Convergence type from R = eps21/eps32 (Stern, Wilson, Coleman & Paterson
// 2001, J. Fluids Eng. 123, 793): 0 < R < 1 monotonic, R < 0 oscillatory
// (Celik: "negative values of eps32/eps21 are an indication of oscillatory
// convergence"), R >= 1 divergent. The order and GCI are still computed for
// the oscillatory case (Celik's s = -1) but must be read with that warning.
#pragma once

#include <string>

namespace demcal::cfd {

struct GciResult {
  double h1 = 0, h2 = 0, h3 = 0;        // fine, medium, coarse cell size [m]
  double phi1 = 0, phi2 = 0, phi3 = 0;  // the response on each grid
  double r21 = 0, r32 = 0;
  double eps21 = 0, eps32 = 0;
  double convergence_ratio = 0;         // R = eps21 / eps32
  std::string convergence;              // "monotonic" | "oscillatory" | "divergent" | "exact" (eps21 = eps32 = 0)
  double observed_order = 0;            // p (NaN if undefined)
  int order_iterations = 0;
  bool order_converged = false;
  double extrapolated = 0;              // phi_ext21
  double approximate_relative_error = 0;   // e_a21
  double extrapolated_relative_error = 0;  // e_ext21
  double gci_fine = 0;                  // GCI_fine21 (relative, 1 = 100 %)
  double gci_coarse = 0;                // GCI32 (relative to phi2)
  double asymptotic_ratio = 0;          // GCI32 / (r21^p GCI21) in absolute errors, ~1 in the asymptotic range
};

// Throws std::invalid_argument unless 0 < h1 < h2 < h3 and the values are finite.
GciResult CelikGci(double h1, double h2, double h3, double phi1, double phi2, double phi3);

}  // namespace demcal::cfd
