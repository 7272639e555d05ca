#include "demcal/dem/contact_law.hpp"

#include <algorithm>
#include <map>
#include <mutex>
#include <sstream>

namespace demcal::dem {

NormalModel ParseNormalModel(const std::string& name) {
  NormalModel id{};
  if (registry_detail::ParseInto(NormalModels{}, name, &id)) return id;
  throw SetupError("normal contact model '" + name + "' unknown; valid: " + NormalModelNames());
}

RollingModel ParseRollingModel(const std::string& name) {
  RollingModel id{};
  if (registry_detail::ParseInto(RollingModels{}, name, &id)) return id;
  throw SetupError("rolling resistance model '" + name + "' unknown; valid: " + RollingModelNames() +
                   " (Ai et al. 2011)");
}

std::string Name(NormalModel m) {
  return DispatchNormal(m, []<class N>() { return std::string(N::kName); });
}
std::string Name(RollingModel m) {
  return DispatchRolling(m, []<class R>() { return std::string(R::kName); });
}

std::vector<CoefficientSpec> RequiredCoefficients(NormalModel m) {
  return DispatchNormal(m, []<class N>() { return N::Required(); });
}
std::vector<CoefficientSpec> RequiredCoefficients(RollingModel m) {
  return DispatchRolling(m, []<class R>() { return R::Required(); });
}

namespace {

// Integrates a dimensionless head-on collision s'' = f(s, s') from s = 0,
// s' = 1 until the bodies separate (s back to 0, or the clipped force back to
// zero while receding) and returns the rebound speed ratio. RK4, fixed step.
template <class Accel>
double DimensionlessRestitution(Accel accel, double ds) {
  double s = 0.0, v = 1.0;
  const int max_steps = 2000000;
  for (int it = 0; it < max_steps; ++it) {
    auto f = [&](double s_, double v_) { return accel(std::max(s_, 0.0), v_); };
    const double k1s = v, k1v = f(s, v);
    const double k2s = v + 0.5 * ds * k1v, k2v = f(s + 0.5 * ds * k1s, v + 0.5 * ds * k1v);
    const double k3s = v + 0.5 * ds * k2v, k3v = f(s + 0.5 * ds * k2s, v + 0.5 * ds * k2v);
    const double k4s = v + ds * k3v, k4v = f(s + ds * k3s, v + ds * k3v);
    const double s_new = s + ds / 6.0 * (k1s + 2 * k2s + 2 * k3s + k4s);
    const double v_new = v + ds / 6.0 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (v_new < 0.0 && (s_new <= 0.0 || accel(std::max(s_new, 0.0), v_new) >= 0.0)) return -v_new;
    s = s_new;
    v = v_new;
  }
  throw SimulationError("dimensionless collision did not end");
}

double Bisect(double (*fn)(double), double e_target, double lo, double hi) {
  // fn decreases with its argument.
  if (!(e_target > 0.0 && e_target <= 1.0))
    throw SetupError("restitution = " + std::to_string(e_target) + ": must be in (0, 1]");
  if (e_target >= 1.0) return 0.0;
  while (fn(hi) > e_target) hi *= 2.0;
  for (int i = 0; i < 60; ++i) {
    const double mid = 0.5 * (lo + hi);
    (fn(mid) > e_target ? lo : hi) = mid;
    if (hi - lo < 1e-12 * hi) break;
  }
  return 0.5 * (lo + hi);
}

template <class F>
double Cached(std::map<double, double>& cache, std::mutex& mu, double key, F make) {
  {
    std::lock_guard<std::mutex> lock(mu);
    auto it = cache.find(key);
    if (it != cache.end()) return it->second;
  }
  const double v = make();
  std::lock_guard<std::mutex> lock(mu);
  cache[key] = v;
  return v;
}

}  // namespace

double TsujiRestitution(double alpha) {
  return DimensionlessRestitution(
      [alpha](double s, double v) {
        const double sd = std::sqrt(s);
        return -std::max(0.0, s * sd + alpha * std::sqrt(sd) * v);
      },
      2e-4);
}

double KuwabaraKonoRestitution(double a) {
  return DimensionlessRestitution(
      [a](double s, double v) {
        const double sd = std::sqrt(s);
        return -std::max(0.0, s * sd + a * sd * v);
      },
      2e-4);
}

double TsujiAlphaForRestitution(double e) {
  static std::map<double, double> cache;
  static std::mutex mu;
  return Cached(cache, mu, e, [e] { return Bisect(&TsujiRestitution, e, 0.0, 1.0); });
}

double KuwabaraKonoParameterForRestitution(double e) {
  static std::map<double, double> cache;
  static std::mutex mu;
  return Cached(cache, mu, e, [e] { return Bisect(&KuwabaraKonoRestitution, e, 0.0, 0.5); });
}

double HookeStiffnessFromYoung_n_m(double y_eff_pa, double r_eff_m, double m_eff_kg, double v_char_m_s) {
  const double sr = std::sqrt(r_eff_m);
  return 16.0 / 15.0 * sr * y_eff_pa * std::pow(15.0 * m_eff_kg * v_char_m_s * v_char_m_s / (16.0 * sr * y_eff_pa), 0.2);
}

void ContactLaw::Setup(const MaterialTable& materials, const std::vector<double>& reference_radius_m) {
  const std::size_t n = materials.size();
  if (reference_radius_m.size() != n)
    throw SetupError("contact law setup: one reference radius per material needed");
  std::vector<PairConstants> pairs(n * n);
  for (std::size_t a = 0; a < n; ++a) {
    for (std::size_t b = a; b < n; ++b) {
      const PairCoefficients& c = materials.Pair(a, b);
      const std::string pair_name = materials[a].name + "-" + materials[b].name;
      const double ra = reference_radius_m[a], rb = reference_radius_m[b];
      if (ra <= 0.0 && rb <= 0.0) continue;  // wall-wall: never in contact
      CheckPairCoefficients(c, pair_name);
      const PairConstants p = MakePairConstants(materials, a, b, ra, rb, pair_name);
      pairs[a * n + b] = p;
      pairs[b * n + a] = p;
    }
  }
  pairs_ = std::move(pairs);
  n_materials_ = n;
  any_impact_restitution_ = std::any_of(pairs_.begin(), pairs_.end(),
                                        [](const PairConstants& pc) { return pc.restitution_exponent != 0.0; });
}

void ContactLaw::CheckPairCoefficients(const PairCoefficients& c, const std::string& pair_name) const {
  if (!c.set) {
    throw SetupError("pair " + pair_name + ": no contact coefficients given (the " + Name(cfg_.normal) +
                     " law needs restitution and static_friction)");
  }
  if (!(c.restitution > 0.0 && c.restitution <= 1.0)) {
    std::ostringstream os;
    os << "pair " << pair_name << ": restitution = " << c.restitution << ": must be in (0, 1]";
    throw SetupError(os.str());
  }
  if (!(c.static_friction >= 0.0)) throw SetupError("pair " + pair_name + ": static_friction must be >= 0");
  if (!(c.rolling_friction >= 0.0)) throw SetupError("pair " + pair_name + ": rolling_friction must be >= 0");
  DispatchRolling(cfg_.rolling, [&]<class R>() { R::Validate(c, pair_name); });
}

// The constants of material pair (a, b) with reference radii ra, rb (a
// wall's is 0: infinite radius and mass).
PairConstants ContactLaw::MakePairConstants(const MaterialTable& materials, std::size_t a, std::size_t b, double ra,
                                            double rb, const std::string& pair_name) const {
  const PairCoefficients& c = materials.Pair(a, b);
  auto mass_of = [&](std::size_t m, double r) { return materials[m].density_kg_m3 * SphereVolume_m3(r); };
  double r_eff, m_eff;
  if (ra > 0.0 && rb > 0.0) {
    r_eff = ra * rb / (ra + rb);
    const double ma = mass_of(a, ra), mb = mass_of(b, rb);
    m_eff = ma * mb / (ma + mb);
  } else {
    const std::size_t pm = ra > 0.0 ? a : b;
    r_eff = std::max(ra, rb);
    m_eff = mass_of(pm, r_eff);
  }
  PairConstants p;
  p.restitution = c.restitution;
  p.ref_r_eff_m = r_eff;
  p.ref_m_eff_kg = m_eff;
  p.mu_s = c.static_friction;
  p.mu_r = c.rolling_friction;
  p.mu_v_s_m = c.viscous_rolling_s_m;
  SetLoadAndSpeedDependence(c, pair_name, p);
  const double ya = materials[a].young_modulus_pa, yb = materials[b].young_modulus_pa;
  if (ya > 0.0 && yb > 0.0) {
    const double na = materials[a].poisson_ratio, nb = materials[b].poisson_ratio;
    p.y_eff_pa = 1.0 / ((1.0 - na * na) / ya + (1.0 - nb * nb) / yb);
  }
  const double ln_e = std::log(c.restitution);
  p.beta = -ln_e / std::sqrt(kPi * kPi + ln_e * ln_e);
  // The normal law's own constants (K, alpha(e), A): contact/normal_*.hpp.
  const PairSetupInput in{pair_name, c, r_eff, m_eff};
  DispatchNormal(cfg_.normal, [&]<class N>() { N::Setup(in, cfg_, p); });
  return p;
}

// The load-dependent friction (mu = scale F^-n) and the impact-speed
// dependent restitution, where the pair's coefficients ask for them.
void ContactLaw::SetLoadAndSpeedDependence(const PairCoefficients& c, const std::string& pair_name,
                                           PairConstants& p) const {
  if (c.load_friction_exponent != 0.0) {
    if (!(c.load_friction_exponent > 0.0 && c.load_friction_exponent < 1.0) || !(c.load_friction_reference_n > 0.0)) {
      std::ostringstream os;
      os << "pair " << pair_name << ": load_friction_exponent = " << c.load_friction_exponent
         << " needs 0 < n < 1 and load_friction_reference_n > 0 (got " << c.load_friction_reference_n << ")";
      throw SetupError(os.str());
    }
    p.load_n = c.load_friction_exponent;
    p.load_scale = c.static_friction * std::pow(c.load_friction_reference_n, p.load_n);
  }
  if (c.restitution_exponent != 0.0) {
    if (!(c.restitution_exponent > 0.0 && c.restitution_exponent <= 1.0) ||
        !(c.restitution_reference_speed_m_s > 0.0) ||
        !DispatchNormal(cfg_.normal, []<class N>() { return N::kImpactSpeedRestitution; })) {
      std::ostringstream os;
      os << "pair " << pair_name << ": restitution_exponent = " << c.restitution_exponent
         << " needs 0 < alpha <= 1, restitution_reference_speed_m_s > 0 (got " << c.restitution_reference_speed_m_s
         << ") and the linear normal law (impact-speed dependent damping)";
      throw SetupError(os.str());
    }
    p.restitution_exponent = c.restitution_exponent;
    p.restitution_reference_speed_m_s = c.restitution_reference_speed_m_s;
  }
}

double ContactLaw::CollisionTime_s(const PairConstants& p, double r_eff_m, double m_eff_kg,
                                   double impact_speed_m_s) const {
  return DispatchNormal(cfg_.normal,
                        [&]<class N>() { return N::CollisionTime_s(p, r_eff_m, m_eff_kg, impact_speed_m_s); });
}

}  // namespace demcal::dem
