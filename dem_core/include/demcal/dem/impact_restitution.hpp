// Impact-speed dependent damping of the linear spring-dashpot law: the
// free-shape restitution law of the diagnosis catalog
// (restitution_power_law, docs/diagnosis.md)
//   1 - e(v) = (1 - e_ref) (v / v_ref)^alpha,
// alpha = 1/5 being the viscoelastic Kuwabara-Kono shape (Kuwabara & Kono,
// Jpn. J. Appl. Phys. 26 (1987) 1230; Brilliantov et al., Phys. Rev. E 53
// (1996) 5382, Eq. 27). v is the normal approach speed at the contact's first
// step (kept in the contact's history until it separates); the damping ratio
// beta follows from e(v) as for a constant e (reference paper Eqs. 24-27:
// beta = -ln e / sqrt(pi^2 + ln^2 e)). e(v) is clipped to [1e-3, 1] (a bed's
// impacts may be faster than any bench impact the law was fitted on).
#pragma once
#include <algorithm>
#include <cmath>

namespace demcal::dem {

inline double ImpactSpeedRestitution(double e_ref, double alpha, double v_ref_m_s, double approach_speed_m_s) {
  const double e = 1.0 - (1.0 - e_ref) * std::pow(std::max(approach_speed_m_s, 0.0) / v_ref_m_s, alpha);
  return std::clamp(e, 1e-3, 1.0);
}

// Damping ratio of this contact: computed once at its first step (*cached < 0), then reused.
inline double ImpactSpeedBeta(double e_ref, double alpha, double v_ref_m_s, double approach_speed_m_s, double* cached) {
  if (*cached >= 0.0) return *cached;
  const double ln_e = std::log(ImpactSpeedRestitution(e_ref, alpha, v_ref_m_s, approach_speed_m_s));
  constexpr double kPi2 = 3.14159265358979323846 * 3.14159265358979323846;
  *cached = -ln_e / std::sqrt(kPi2 + ln_e * ln_e);
  return *cached;
}

}  // namespace demcal::dem
