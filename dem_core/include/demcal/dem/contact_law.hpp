// Contact laws: normal + tangential + rolling sub-models, each chosen by
// name, each declaring the coefficients it needs. The sub-models are one file
// each in contact/ (normal_*.hpp, rolling_*.hpp), listed once in
// contact/registry.hpp; this file holds what they share: the tangential
// (Cundall-Strack) force, the set-up of the pair constants, and
// ComputeContact(), which evaluates a contact given its kinematics. It is
// used for particle-particle and particle-wall contacts alike (walls supply
// the pw coefficients and an infinite mass), so both obey the same physics.
// Sign conventions: contact/types.hpp.
#pragma once
#include <string>
#include <type_traits>
#include <vector>

#include "demcal/dem/contact/registry.hpp"
#include "demcal/dem/contact/types.hpp"
#include "demcal/dem/contact_math.hpp"
#include "demcal/dem/materials.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::dem {

NormalModel ParseNormalModel(const std::string& name);    // throws SetupError listing valid names
RollingModel ParseRollingModel(const std::string& name);  // throws SetupError listing valid names
std::string Name(NormalModel m);
std::string Name(RollingModel m);

std::vector<CoefficientSpec> RequiredCoefficients(NormalModel m);
std::vector<CoefficientSpec> RequiredCoefficients(RollingModel m);

class ContactLaw {
 public:
  ContactLaw() = default;
  explicit ContactLaw(ContactLawConfig cfg) : cfg_(cfg) {}

  // Derives pair constants for all material pairs that have coefficients and
  // checks that each sub-model finds what it needs. reference_radius_m per
  // material (the size of that material's particles) calibrates the
  // Kuwabara-Kono dissipative time. Throws SetupError naming the pair, the
  // model and the missing or invalid value.
  void Setup(const MaterialTable& materials, const std::vector<double>& reference_radius_m);

  const ContactLawConfig& config() const { return cfg_; }
  const PairConstants& Pair(int a, int b) const { return pairs_[a * n_materials_ + b]; }
  bool ready() const { return n_materials_ > 0; }
  // True when some pair has a restitution exponent, i.e. contacts may carry
  // the damping fixed at their first step (ContactHistory::impact_beta).
  bool any_impact_restitution() const { return any_impact_restitution_; }

  // Normal stiffness at this overlap (N/m, dF/d delta) for time-step checks
  // and for the tangential spring.
  double NormalStiffness_n_m(const PairConstants& p, double r_eff_m, double overlap_m) const;
  // Elastic energy of the normal spring at this overlap (J).
  double NormalElasticEnergy_j(const PairConstants& p, double r_eff_m, double overlap_m) const;
  // Collision time (s) of a head-on collision at the given impact speed.
  double CollisionTime_s(const PairConstants& p, double r_eff_m, double m_eff_kg, double impact_speed_m_s) const;

  ContactResult Compute(const PairConstants& p, const ContactKinematics& k, ContactHistory& h, double dt_s) const;

 private:
  // Setup()'s stages for one material pair.
  void CheckPairCoefficients(const PairCoefficients& c, const std::string& pair_name) const;
  PairConstants MakePairConstants(const MaterialTable& materials, std::size_t a, std::size_t b, double ra, double rb,
                                  const std::string& pair_name) const;
  void SetLoadAndSpeedDependence(const PairCoefficients& c, const std::string& pair_name, PairConstants& p) const;
  ContactLawConfig cfg_;
  std::size_t n_materials_ = 0;
  std::vector<PairConstants> pairs_;
  bool any_impact_restitution_ = false;
};

}  // namespace demcal::dem

// ---- hot path, inline ----
namespace demcal::dem {

inline double ContactLaw::NormalStiffness_n_m(const PairConstants& p, double r_eff_m, double overlap_m) const {
  return DispatchNormal(cfg_.normal, [&]<class N>() { return N::Stiffness_n_m(p, r_eff_m, overlap_m); });
}
inline double ContactLaw::NormalElasticEnergy_j(const PairConstants& p, double r_eff_m, double overlap_m) const {
  return DispatchNormal(cfg_.normal, [&]<class N>() { return N::ElasticEnergy_j(p, r_eff_m, overlap_m); });
}

// The contact law specialised at compile time on its normal and rolling
// sub-models (one dispatch per force pass, not per contact: the hot loops in
// system.cpp call this directly; ContactLaw::Compute dispatches once).
template <NormalModel kNormal, RollingModel kRolling>
[[gnu::always_inline]] inline ContactResult ComputeContact(const ContactLawConfig& cfg, const PairConstants& p,
                                                           const ContactKinematics& k, ContactHistory& h, double dt_s) {
  using Normal = NormalModelOf<kNormal>;
  using Rolling = RollingModelOf<kRolling>;
  static_assert(!std::is_void_v<Normal> && !std::is_void_v<Rolling>, "contact model not in contact/registry.hpp");
  const Vec3& n = k.n;
  const double v_n = k.v_rel_m_s.dot(n);
  const Vec3 v_t = k.v_rel_m_s - v_n * n;

  const NormalForce nf = Normal::Force(p, k, h, v_n);
  const double f_n = nf.f_n_n, k_tan = nf.k_tan_n_m, gamma_n = nf.gamma_n_n_s_m;
  const double f_pos = std::max(f_n, 0.0);

  // Tangential: Cundall & Strack, Geotechnique 29 (1979) 47. The stored
  // spring is turned into the current tangent plane (magnitude kept), grown
  // by v_t dt, and truncated at the Coulomb limit mu_s |F_n| (Luding, Granular
  // Matter 10 (2008) 235, Eq. 21).
  Vec3& xi = h.tangential_spring_m;
  const double xi2 = xi.squaredNorm();
  if (xi2 > 0.0) {
    xi -= xi.dot(n) * n;
    const double new2 = xi.squaredNorm();
    if (new2 > 0.0) xi *= std::sqrt(xi2 / new2);
  }
  xi += v_t * dt_s;
  const double k_t = cfg.tangential_stiffness_ratio * k_tan;
  const double gamma_t = cfg.tangential_damping_ratio * gamma_n;
  Vec3 f_t = -k_t * xi - gamma_t * v_t;
  const double f_t_mag2 = f_t.squaredNorm();
  // Coulomb limit mu_s |F_n|, or with load-dependent friction
  // mu_s (|F_n|/F_ref)^(-n) |F_n| = mu_s F_ref^n |F_n|^(1-n).
  const double f_t_max = p.load_n > 0.0 ? p.load_scale * std::pow(f_pos, 1.0 - p.load_n) : p.mu_s * f_pos;
  bool sliding = false;
  if (f_t_mag2 > f_t_max * f_t_max) {  // compare squares: no sqrt while sticking
    sliding = true;
    const double f_t_mag = std::sqrt(f_t_mag2);
    f_t *= (f_t_mag > 0.0 ? f_t_max / f_t_mag : 0.0);
    xi = (k_t > 0.0) ? Vec3(-(1.0 / k_t) * (f_t + gamma_t * v_t)) : Vec3::Zero();
  }

  ContactResult r;
  r.force_on_i_n = -f_n * n + f_t;
  const Vec3 n_x_ft = n.cross(f_t);
  r.torque_on_i_n_m = k.arm_i_m * n_x_ft;
  r.torque_on_j_n_m = k.arm_j_m * n_x_ft;
  r.normal_force_n = f_n;
  r.sliding = sliding;

  if constexpr (kRolling == RollingModel::kNone) return r;
  RollingInput in;
  in.w_r = k.omega_rel_rad_s - k.omega_rel_rad_s.dot(n) * n;
  in.w_mag = in.w_r.norm();
  in.lever_m = k.r_eff_m;  // rolling radius R_r = R*
  in.f_pos_n = f_pos;
  in.k_tan_n_m = k_tan;
  Vec3 m_roll = Vec3::Zero();
  Rolling::Torque(cfg, p, k, h, dt_s, in, m_roll);
  r.torque_on_i_n_m += m_roll;
  r.torque_on_j_n_m -= m_roll;
  return r;
}

// Calls f.template operator()<N, R>() for the configured sub-models: the one
// runtime dispatch of a force pass (contact/registry.hpp).
template <class F>
inline decltype(auto) DispatchContactModels(NormalModel n, RollingModel r, F&& f) {
  return DispatchNormal(n, [&]<class N>() -> decltype(auto) {
    return DispatchRolling(r, [&]<class R>() -> decltype(auto) { return f.template operator()<N::kId, R::kId>(); });
  });
}

inline ContactResult ContactLaw::Compute(const PairConstants& p, const ContactKinematics& k, ContactHistory& h,
                                         double dt_s) const {
  return DispatchContactModels(cfg_.normal, cfg_.rolling, [&]<NormalModel N, RollingModel R>() {
    return ComputeContact<N, R>(cfg_, p, k, h, dt_s);
  });
}

}  // namespace demcal::dem
