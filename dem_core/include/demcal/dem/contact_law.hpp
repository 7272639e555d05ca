// Contact laws: normal + tangential + rolling sub-models, each chosen by
// name, each declaring the coefficients it needs. One function,
// ComputeContact(), evaluates a contact given its kinematics; it is used for
// particle-particle and particle-wall contacts alike (walls supply the pw
// coefficients and an infinite mass), so both obey the same physics.
//
// Sign conventions: n is the unit vector from body i's centre towards body j
// (or towards the wall); overlap delta > 0; v_rel is the velocity of i's
// contact point minus j's; v_n = v_rel . n > 0 while approaching.
#pragma once
#include <string>
#include <vector>

#include "demcal/dem/contact_math.hpp"
#include "demcal/dem/impact_restitution.hpp"
#include "demcal/dem/materials.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::dem {

enum class NormalModel {
  // F_n = K delta + eta v_n, eta = 2 beta sqrt(m* K), beta = -ln e / sqrt(pi^2 + ln^2 e).
  // Linear spring-dashpot of the reference paper, Eqs. 20-27 (damping from e
  // and the collision time t_c = pi / sqrt(K/m* - (eta/2m*)^2), which makes the
  // coefficient of restitution exactly e; no tensile-force clipping, so the
  // identity holds). Same convention as LIGGGHTS `hooke`.
  kLinear,
  // F_n = k_H delta^{3/2} + alpha(e) sqrt(m* k_H) delta^{1/4} v_n, k_H = 4/3 Y* sqrt(R*).
  // Tsuji, Tanaka & Ishida, Powder Technol. 71 (1992) 239, Eq. 12; e does not
  // depend on impact speed. alpha(e) is found by solving the dimensionless
  // collision numerically (Tsuji's Fig. 3 is a fit of the same relation).
  // Tensile force clipped to zero.
  kHertzTsuji,
  // F_n = k_H (delta^{3/2} + 3/2 A delta^{1/2} v_n): viscoelastic Hertz,
  // Kuwabara & Kono, Jpn. J. Appl. Phys. 26 (1987) 1230; Brilliantov et al.,
  // Phys. Rev. E 53 (1996) 5382, Eq. 19. e falls with impact speed,
  // 1 - e ~ C A (k_H/m*)^{2/5} v^{1/5} (Schwager & Poeschel, PRE 57 (1998) 650).
  // The dissipative time A (s) is set so that `restitution` holds at the
  // reference impact speed. Tensile force clipped to zero.
  kHertzKuwabaraKono,
};

// Rolling resistance, named as in Ai, Chen, Rotter & Ooi, Powder Technol. 206
// (2011) 269. Rolling velocity omega_r = (omega_i - omega_j) minus its
// component along n; rolling radius (lever arm) R_r = R* = R_i R_j/(R_i+R_j)
// (wall: R_i); normal force |F_n| = max(F_n, 0), the full normal force
// including its damping part (as in LIGGGHTS `cdt`).
enum class RollingModel {
  kNone,
  // Model A, constant directional torque (Ai Eq. 5):
  // M = -mu_r R_r |F_n| omega_r/|omega_r|; clipped so that it cannot reverse
  // omega_r within one step. A rolling sphere decelerates at 5/7 mu_r g.
  kA,
  // Model B, viscous (Ai Eq. 7 with the Zhou et al. 1999 form):
  // M = -mu_v |F_n| R_r (R_r omega_r), mu_v in s/m; torque proportional to the
  // rolling speed R_r |omega_r|.
  kB,
  // Model C, elastic-plastic spring-dashpot (EPSD, Ai Eqs. 13-19): spring
  // torque M_k += -k_r omega_r dt, k_r = 2.25 k_n mu_r^2 R_r^2 (Ai Eq. 15),
  // |M_k| <= mu_r R_r |F_n|; viscous part -C_r omega_r with C_r = 2 eta_r
  // sqrt(I_r k_r), eta_r = 0.3, only while the spring is below its limit.
  kC,
  // Model A plus model B torques (the `viscous_rolling_resistance` mechanism).
  kAB,
};

NormalModel ParseNormalModel(const std::string& name);    // throws SetupError listing valid names
RollingModel ParseRollingModel(const std::string& name);  // throws SetupError listing valid names
std::string Name(NormalModel m);
std::string Name(RollingModel m);

// What a sub-model needs from the pair coefficients and materials.
struct CoefficientSpec {
  std::string name;
  std::string unit;
  std::string rule;
};
std::vector<CoefficientSpec> RequiredCoefficients(NormalModel m);
std::vector<CoefficientSpec> RequiredCoefficients(RollingModel m);

struct ContactLawConfig {
  NormalModel normal = NormalModel::kLinear;
  RollingModel rolling = RollingModel::kA;
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_t / k_n
  double tangential_damping_ratio = 1.0;         // gamma_t / gamma_n
  double epsd_damping_ratio = 0.3;               // eta_r of model C (Ai et al. 2011)
  double characteristic_velocity_m_s = 2.0;      // K from Young's modulus (LIGGGHTS hooke)
  double kk_reference_speed_m_s = 1.0;           // Kuwabara-Kono: e holds at this impact speed
};

// Per-pair constants derived once at setup (no runtime model lookups in the
// hot loop beyond one switch).
struct PairConstants {
  double mu_s = 0, mu_r = 0, mu_v_s_m = 0;
  double k_linear_n_m = 0;     // linear: K
  double beta = 0;             // linear: -ln e / sqrt(pi^2 + ln^2 e)
  double y_eff_pa = 0;         // Hertz: Y* = 1 / ((1-nu_i^2)/Y_i + (1-nu_j^2)/Y_j)
  double tsuji_alpha = 0;      // Hertz-Tsuji damping constant alpha(e)
  double kk_dissipative_time_s = 0;  // Kuwabara-Kono A
  double restitution = 1;
  double load_n = 0;        // load-dependent friction exponent n (0: Coulomb with constant mu_s)
  double load_scale = 0;    // mu_s F_ref^n, so that the limit is load_scale |F_n|^(1-n)
  double ref_r_eff_m = 0;   // reference geometry of the pair (time-step checks)
  double ref_m_eff_kg = 0;
  double restitution_exponent = 0, restitution_reference_speed_m_s = 1;  // impact_restitution.hpp (linear law)
};

struct ContactHistory {
  Vec3 tangential_spring_m = Vec3::Zero();  // Cundall-Strack elastic tangential displacement
  Vec3 rolling_torque_n_m = Vec3::Zero();   // model C spring torque
  double impact_beta = -1;                  // impact_restitution.hpp: this contact's beta (< 0: not yet set)
};

struct ContactKinematics {
  Vec3 n;                 // unit, i -> j
  double overlap_m;       // > 0
  double r_eff_m;         // R*
  double m_eff_kg;        // m*
  double arm_i_m, arm_j_m;  // centre-to-contact-point distances
  double inertia_roll_kg_m2;  // I_r for rolling clipping and model C damping
  Vec3 v_rel_m_s;         // contact-point velocity of i minus j
  Vec3 omega_rel_rad_s;   // omega_i - omega_j
};

struct ContactResult {
  Vec3 force_on_i_n;
  Vec3 torque_on_i_n_m;
  Vec3 torque_on_j_n_m;
  double normal_force_n;   // signed F_n (positive repulsive)
  bool sliding;
};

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

  // Normal stiffness at this overlap (N/m, dF/d delta) for time-step checks
  // and for the tangential spring.
  double NormalStiffness_n_m(const PairConstants& p, double r_eff_m, double overlap_m) const;
  // Collision time (s) of a head-on collision at the given impact speed.
  double CollisionTime_s(const PairConstants& p, double r_eff_m, double m_eff_kg, double impact_speed_m_s) const;

  ContactResult Compute(const PairConstants& p, const ContactKinematics& k, ContactHistory& h, double dt_s) const;

 private:
  ContactLawConfig cfg_;
  std::size_t n_materials_ = 0;
  std::vector<PairConstants> pairs_;
};

// Dimensionless head-on collision solvers used to set damping constants.
// Tsuji: s'' = -s^{3/2} - alpha s^{1/4} s', returns e(alpha).
double TsujiRestitution(double alpha);
double TsujiAlphaForRestitution(double e);
// Kuwabara-Kono: s'' = -(s^{3/2} + a s^{1/2} s'), a = 3/2 A / T, returns e(a).
double KuwabaraKonoRestitution(double a);
double KuwabaraKonoParameterForRestitution(double e);
// Linear K following LIGGGHTS `hooke` (Hertz stiffness at the characteristic
// velocity): K = 16/15 sqrt(R*) Y* (15 m* v_c^2 / (16 sqrt(R*) Y*))^{1/5}.
double HookeStiffnessFromYoung_n_m(double y_eff_pa, double r_eff_m, double m_eff_kg, double v_char_m_s);

}  // namespace demcal::dem

// ---- hot path, inline ----
namespace demcal::dem {

inline double ContactLaw::NormalStiffness_n_m(const PairConstants& p, double r_eff_m, double overlap_m) const {
  if (cfg_.normal == NormalModel::kLinear) return p.k_linear_n_m;
  const double k_h = HertzStiffness_n_m15(p.y_eff_pa, r_eff_m);
  return 1.5 * k_h * std::sqrt(std::max(overlap_m, 0.0));
}

// The contact law specialised at compile time on its normal and rolling
// sub-models (one dispatch per force pass, not per contact: the hot loops in
// system.cpp call this directly; ContactLaw::Compute dispatches once).
template <NormalModel kNormal, RollingModel kRolling>
[[gnu::always_inline]] inline ContactResult ComputeContact(const ContactLawConfig& cfg, const PairConstants& p,
                                                           const ContactKinematics& k, ContactHistory& h, double dt_s) {
  const Vec3& n = k.n;
  const double v_n = k.v_rel_m_s.dot(n);
  const Vec3 v_t = k.v_rel_m_s - v_n * n;
  const double delta = k.overlap_m;

  double f_n, k_tan, gamma_n;
  if constexpr (kNormal == NormalModel::kLinear) {
    const double k_n = p.k_linear_n_m;
    // Impact-speed dependent restitution (impact_restitution.hpp) when the
    // pair has a restitution exponent; else the constant beta of e.
    const double beta = p.restitution_exponent != 0.0
                            ? ImpactSpeedBeta(p.restitution, p.restitution_exponent, p.restitution_reference_speed_m_s,
                                              std::abs(v_n), &h.impact_beta)
                            : p.beta;
    gamma_n = 2.0 * beta * std::sqrt(k.m_eff_kg * k_n);  // paper Eqs. 24-27
    f_n = k_n * delta + gamma_n * v_n;                     // paper Eq. 20 (no clipping)
    k_tan = k_n;
  } else if constexpr (kNormal == NormalModel::kHertzTsuji) {
    const double k_h = HertzStiffness_n_m15(p.y_eff_pa, k.r_eff_m);
    const double sd = std::sqrt(delta);
    gamma_n = p.tsuji_alpha * std::sqrt(k.m_eff_kg * k_h) * std::sqrt(sd);  // Tsuji 1992 Eq. 12
    f_n = std::max(0.0, k_h * delta * sd + gamma_n * v_n);
    k_tan = 1.5 * k_h * sd;
  } else {
    const double k_h = HertzStiffness_n_m15(p.y_eff_pa, k.r_eff_m);
    const double sd = std::sqrt(delta);
    gamma_n = 1.5 * p.kk_dissipative_time_s * k_h * sd;  // Brilliantov 1996 Eq. 19
    f_n = std::max(0.0, k_h * delta * sd + gamma_n * v_n);
    k_tan = 1.5 * k_h * sd;
  }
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
  const Vec3 w_r = k.omega_rel_rad_s - k.omega_rel_rad_s.dot(n) * n;
  const double w_mag = w_r.norm();
  const double lever = k.r_eff_m;
  Vec3 m_roll = Vec3::Zero();
  // A torque of magnitude m along -w_r/|w_r|, clipped to the largest one
  // that stops the relative rolling within one step without reversing it,
  // m_stop = I_r |w_r| / dt (compared as m dt < I_r |w_r|: no division
  // unless the clip acts).
  [[maybe_unused]] auto resist = [&](double m) {
    const double iw = k.inertia_roll_kg_m2 * w_mag;
    const double m_a = m * dt_s < iw ? m : iw / dt_s;
    m_roll -= (m_a / w_mag) * w_r;
  };
  if constexpr (kRolling == RollingModel::kA || kRolling == RollingModel::kAB) {
    if (w_mag > 0.0) resist(p.mu_r * lever * f_pos);
  }
  if constexpr (kRolling == RollingModel::kB || kRolling == RollingModel::kAB) {
    if (w_mag > 0.0) resist(p.mu_v_s_m * f_pos * lever * lever * w_mag);
  }
  if constexpr (kRolling == RollingModel::kC) {
    Vec3& m_k = h.rolling_torque_n_m;
    const double mk2 = m_k.squaredNorm();
    if (mk2 > 0.0) {
      m_k -= m_k.dot(n) * n;
      const double new2 = m_k.squaredNorm();
      if (new2 > 0.0) m_k *= std::sqrt(mk2 / new2);
    }
    const double k_r = 2.25 * k_tan * p.mu_r * p.mu_r * lever * lever;  // Ai Eq. 15
    m_k -= k_r * dt_s * w_r;
    const double m_max = p.mu_r * lever * f_pos;
    const double m_k_mag = m_k.norm();
    if (m_k_mag > m_max) {
      m_k *= (m_k_mag > 0.0 ? m_max / m_k_mag : 0.0);
      m_roll = m_k;  // fully mobilised: no damping (Ai Eq. 19, f = 0)
    } else {
      const double c_r = 2.0 * cfg.epsd_damping_ratio * std::sqrt(k.inertia_roll_kg_m2 * k_r);
      m_roll = m_k - c_r * w_r;
    }
  }
  r.torque_on_i_n_m += m_roll;
  r.torque_on_j_n_m -= m_roll;
  return r;
}


// Calls f.template operator()<N, R>() for the configured sub-models: the one
// runtime dispatch of a force pass.
template <class F>
inline decltype(auto) DispatchContactModels(NormalModel n, RollingModel r, F&& f) {
  auto with_rolling = [&]<NormalModel N>() -> decltype(auto) {
    switch (r) {
      case RollingModel::kNone: return f.template operator()<N, RollingModel::kNone>();
      case RollingModel::kA: return f.template operator()<N, RollingModel::kA>();
      case RollingModel::kB: return f.template operator()<N, RollingModel::kB>();
      case RollingModel::kC: return f.template operator()<N, RollingModel::kC>();
      case RollingModel::kAB: break;
    }
    return f.template operator()<N, RollingModel::kAB>();
  };
  switch (n) {
    case NormalModel::kLinear: return with_rolling.template operator()<NormalModel::kLinear>();
    case NormalModel::kHertzTsuji: return with_rolling.template operator()<NormalModel::kHertzTsuji>();
    case NormalModel::kHertzKuwabaraKono: break;
  }
  return with_rolling.template operator()<NormalModel::kHertzKuwabaraKono>();
}

inline ContactResult ContactLaw::Compute(const PairConstants& p, const ContactKinematics& k, ContactHistory& h,
                                         double dt_s) const {
  return DispatchContactModels(cfg_.normal, cfg_.rolling, [&]<NormalModel N, RollingModel R>() {
    return ComputeContact<N, R>(cfg_, p, k, h, dt_s);
  });
}

}  // namespace demcal::dem
