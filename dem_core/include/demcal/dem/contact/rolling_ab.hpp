// Rolling model A plus model B torques, applied in that order (the
// `viscous_rolling_resistance` mechanism; ParameterSet contact.rolling_model
// = "B" maps here, calibration/bench/src/dem_setup.cpp).
#pragma once
#include <array>
#include <string_view>
#include <vector>

#include "demcal/dem/contact/rolling_a.hpp"
#include "demcal/dem/contact/rolling_b.hpp"

namespace demcal::dem {

struct RollingAB {
  static constexpr RollingModel kId = RollingModel::kAB;
  static constexpr std::string_view kName = "A+B";
  static constexpr std::array<std::string_view, 1> kAliases{"AB"};
  static constexpr std::string_view kReference = "Ai et al. 2011, Eqs. 5 and 7";
  static std::vector<CoefficientSpec> Required() {
    return {{"rolling_friction", "-", ">= 0"}, {"viscous_rolling_s_m", "s/m", ">= 0"}};
  }
  static void Validate(const PairCoefficients& c, const std::string& pair) { rolling::NoExtraValidation(c, pair); }
  [[gnu::always_inline]] static void Torque(const ContactLawConfig& cfg, const PairConstants& p,
                                            const ContactKinematics& k, ContactHistory& h, double dt_s,
                                            const RollingInput& in, Vec3& m_roll) {
    RollingA::Torque(cfg, p, k, h, dt_s, in, m_roll);
    RollingB::Torque(cfg, p, k, h, dt_s, in, m_roll);
  }
};

}  // namespace demcal::dem
