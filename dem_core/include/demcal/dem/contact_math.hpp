// Formulas shared by the contact law, its set-up, the energy diagnostics and
// the gas side: one copy each.
#pragma once
#include <cmath>

namespace demcal::dem {

// Hertz contact of two elastic spheres: F = k_H delta^{3/2} with
// k_H = 4/3 Y* sqrt(R*), Y* = 1 / ((1 - nu_i^2)/Y_i + (1 - nu_j^2)/Y_j)
// (Hertz 1882; Johnson, Contact Mechanics (1985), Eq. 4.22). Units N/m^1.5.
inline double HertzStiffness_n_m15(double y_eff_pa, double r_eff_m) { return 4.0 / 3.0 * y_eff_pa * std::sqrt(r_eff_m); }

// Elastic energy stored in a Hertz contact at overlap delta:
// integral of k_H d^{3/2} dd = 2/5 k_H delta^{5/2}.
inline double HertzElasticEnergy_j(double k_h_n_m15, double overlap_m) { return 0.4 * k_h_n_m15 * std::pow(overlap_m, 2.5); }

// Standard drag curve of a single sphere: Schiller & Naumann (1933), VDI Z.
// 77:318, C_d = 24/Re (1 + 0.15 Re^0.687) for Re < 1000; Newton regime
// C_d = 0.44 above (Clift, Grace & Weber, Bubbles, Drops and Particles
// (1978), Table 5.2). The DEM's ambient air and the gas-particle drag laws
// (cfd_core/src/drag.cpp) both take it from here.
inline constexpr double kNewtonRegimeReynolds = 1000.0;
inline constexpr double kNewtonDragCoefficient = 0.44;
// C_d Re (finite at Re = 0).
inline double StandardDragCoefficientTimesRe(double re) {
  if (re < kNewtonRegimeReynolds) return 24.0 * (1.0 + 0.15 * std::pow(re, 0.687));
  return kNewtonDragCoefficient * re;
}
// C_d (0 for Re <= 0: no relative motion, no drag).
inline double StandardSphereDragCoefficient(double re) {
  if (re <= 0.0) return 0.0;
  if (re < kNewtonRegimeReynolds) return 24.0 / re * (1.0 + 0.15 * std::pow(re, 0.687));
  return kNewtonDragCoefficient;
}

}  // namespace demcal::dem
