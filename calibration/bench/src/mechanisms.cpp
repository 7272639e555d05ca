#include "demcal/calib/mechanisms.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::calib {

bool Mechanism::Applies(BenchTest test) const { return std::find(tests.begin(), tests.end(), test) != tests.end(); }

double Mechanism::Value(const MechanismParameter& p, const std::map<std::string, double>& params) const {
  const auto it = params.find(p.name);
  return it == params.end() ? p.start : it->second;
}

std::string_view ToString(MechanismId id) {
  switch (id) {
    case MechanismId::kAirDrag: return "air_drag";
    case MechanismId::kVelocityDependentRestitution: return "velocity_dependent_restitution";
    case MechanismId::kRestitutionPowerLaw: return "restitution_power_law";
    case MechanismId::kLoadDependentFriction: return "load_dependent_friction";
    case MechanismId::kTiltRateLag: return "tilt_rate_lag";
    case MechanismId::kViscousRollingResistance: return "viscous_rolling_resistance";
    case MechanismId::kRampTransitionLoss: return "ramp_transition_loss";
  }
  return "air_drag";
}

std::optional<MechanismId> TryParseMechanismId(std::string_view text) {
  for (const Mechanism& m : MechanismCatalog())
    if (m.id == text) return m.kind;
  return std::nullopt;
}

namespace {

// ---- apply hooks: how each mechanism extends the simulated model ----

// Air on (the dataset's density and viscosity); the hidden multiplier of
// demcal synth scales the drag (1 when absent).
void ApplyAirDrag(const Mechanism&, const std::map<std::string, double>& params, ParameterSet*,
                  VirtualTestOptions* o) {
  o->air = true;
  const auto it = params.find("air_drag_multiplier");
  o->air_drag_multiplier = it == params.end() ? 1.0 : it->second;
}

// The set's normal model becomes viscoelastic Hertz (Kuwabara-Kono).
void ApplyKuwabaraKono(const Mechanism&, const std::map<std::string, double>&, ParameterSet* set,
                       VirtualTestOptions*) {
  set->contact.normal_model = "hertz_kuwabara_kono";
}

// Rolling model B with the fitted viscous coefficient (never negative).
void ApplyViscousRolling(const Mechanism& m, const std::map<std::string, double>& params, ParameterSet* set,
                         VirtualTestOptions*) {
  set->contact.rolling_model = std::string("B");  // (a char* assignment here trips GCC 12 -Wrestrict)
  set->contact.viscous_rolling_coefficient = std::max(0.0, m.Value(m.parameters[0], params));
}

// The virtual test reads the parameters from VirtualTestOptions::mechanisms.
void ApplyAsTestOptions(const Mechanism& m, const std::map<std::string, double>& params, ParameterSet*,
                        VirtualTestOptions* o) {
  for (const MechanismParameter& p : m.parameters) o->mechanisms[p.name] = m.Value(p, params);
}

// ---- surrogate hooks: the diagnosis surrogate's closed-form corrections ----
// (DiagnosisSurrogate; docs/diagnosis.md "Cost: surrogates built from DEM
// runs"). Each applies the mechanism on top of the baseline's DEM table of a
// row as the virtual test applies it.

constexpr double kDeg = dem::kPi / 180.0;

double Param(const std::map<std::string, double>& p, const std::string& name, double fallback) {
  const auto it = p.find(name);
  return it == p.end() ? fallback : it->second;
}

double BodyWeight_n(const ParameterSet& set, const DatasetConditions& cond, const InclinedPlaneRow& r, double g) {
  const double dia = cond.particle_diameter_m > 0 ? cond.particle_diameter_m : set.particle.diameter_m;
  const double rho = cond.particle_density_kg_m3 > 0 ? cond.particle_density_kg_m3 : set.particle.density_kg_m3;
  return (r.body_spheres * rho * dem::kPi / 6.0 * dia * dia * dia + r.added_mass_kg) * g;
}

// Flat roll from speed v0 with deceleration 5/7 g (mu_r + mu_v v): distance
// (rolling model A+B: Ai et al., Powder Technol. 206 (2011) 269).
double FlatRollDistance(double v0, double mu_r, double mu_v, double g) {
  const double x = mu_v * v0 / mu_r;
  if (std::abs(x) < 1e-4) return 7.0 / (5.0 * g) * (v0 * v0 / (2 * mu_r) - mu_v * v0 * v0 * v0 / (3 * mu_r * mu_r));
  return 7.0 / (5.0 * g) * (v0 / mu_v - mu_r / (mu_v * mu_v) * std::log1p(x));
}

// d_AB / d_A of a flat roll whose model-A distance is d.
double ViscousRatio(double d, double mu_r, double mu_v, double g) {
  const double v0 = std::sqrt(std::max(d, 0.0) * 10.0 * g * mu_r / 7.0);
  return d > 0 ? FlatRollDistance(v0, mu_r, mu_v, g) / d : 1.0;
}

// The table at mu_0 (F_n / F_ref)^(-n), F_n the body's weight.
double LoadFrictionCoefficient(const SurrogateRow& r, const std::map<std::string, double>& params, double c) {
  const double n = Param(params, kMechLoadFrictionExponent, 0.0);
  double f_ref = Param(params, kMechLoadFrictionReferenceN, 0.0);
  if (f_ref <= 0) f_ref = kDefaultLoadFrictionReferenceN;
  return c * std::pow(BodyWeight_n(r.base, r.design.conditions, r.design.inclined_plane[r.row], r.gravity_m_s2) / f_ref,
                      -n);
}

// The free-shape law replaces e at each impact by e(v): a drop has one
// impact at sqrt(2 g H); a bounce chain is, to the ballistic order, the
// constant-e chain at the geometric mean of its impacts' e(v_k).
double PowerLawCoefficient(const SurrogateRow& r, const std::map<std::string, double>& params, double c) {
  const double alpha = Param(params, kMechRestitutionExponent, 0.0);
  const double v_ref = r.base.contact.kk_reference_speed_m_s;
  const double g = r.gravity_m_s2;
  const auto& row = r.design.free_fall[r.row];
  if (!row.IsBounce()) return PowerLawRestitution(c, std::sqrt(2 * g * row.drop_height_m), v_ref, alpha);
  double v = 0.5 * g * row.first_interval_s, log_sum = 0;
  const int k = row.bounce - row.first_bounce;
  for (int j = 0; j < k; ++j) {
    const double e = PowerLawRestitution(c, v, v_ref, alpha);
    log_sum += std::log(e);
    v *= e;
  }
  return std::exp(log_sum / k);
}

// Recorded = onset + rate x tau.
double TiltLagObservable(const SurrogateRow& r, const std::map<std::string, double>& params, double, double obs) {
  return obs + r.design.inclined_plane[r.row].tilt_rate_deg_per_s * Param(params, kMechTiltReactionTime, 0.0);
}

// The joint removes the kinetic-energy fraction k (1 - cos angle): the plate
// roll's distance scales with the energy left, times the row's DEM
// effectiveness beta (calibration).
double JointLoss(double k, const SurrogateRow& r) {
  return k * (1 - std::cos(r.design.launch_ramp[r.row].ramp_angle_deg * kDeg));
}
double JointLossObservable(const SurrogateRow& r, const std::map<std::string, double>& params, double, double obs) {
  const double loss = JointLoss(Param(params, kMechRampTransitionLoss, 0.0), r);
  if (!(loss < 1)) throw VirtualTestError("surrogate: joint loss >= 1");
  return obs * (1 - r.calibration * loss);
}
std::optional<double> JointLossCalibration(const SurrogateRow& r, double k, double, double d0, double dem_obs) {
  const double loss = JointLoss(k, r);
  if (std::isfinite(dem_obs) && loss > 0) return (1 - dem_obs / d0) / loss;
  return std::nullopt;
}

// Model B's viscous torque shortens the plate roll by the flat-roll ratio,
// times the row's DEM factor gamma (calibration).
double ViscousRollingObservable(const SurrogateRow& r, const std::map<std::string, double>& params, double c,
                                double obs) {
  const double mu_v = Param(params, "viscous_rolling_coefficient", 0.0);
  return obs * (1 - r.calibration * (1 - ViscousRatio(obs, c, mu_v, r.gravity_m_s2)));
}
std::optional<double> ViscousRollingCalibration(const SurrogateRow& r, double mu_v, double centre, double d0,
                                                double dem_obs) {
  const double ra = ViscousRatio(d0, centre, mu_v, r.gravity_m_s2);
  if (std::isfinite(dem_obs) && ra < 1) return (1 - dem_obs / d0) / (1 - ra);
  return std::nullopt;
}

// Over 80 lines on purpose: it is the catalog's table (one row per
// mechanism, data rather than logic); adding a mechanism adds a row here.
// The rows name only the fields they set (designated initializers); the
// others keep their defaults by design, which -Wextra's
// missing-field-initializers would report for every row.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
std::vector<Mechanism> BuildCatalog() {
  std::vector<Mechanism> catalog{
      {.kind = MechanismId::kAirDrag,
       .tests = {BenchTest::kFreeFall, BenchTest::kLaunchRamp},
       .physics = "Drag (standard drag curve of a sphere, Reynolds number from the dataset's air density and viscosity) and "
       "buoyancy on the moving sphere: on the fall and on the rise in the drop test, along the ramp and the whole "
       "roll in the launch-ramp test. A 2.93 mm ABS sphere has a terminal speed near 9 m/s.",
       .reference = "Clift, Grace & Weber, Bubbles, Drops and Particles (1978), standard drag curve; Schiller & Naumann (1933).",
       .parameters = {},
       .apply = ApplyAirDrag,
       .dem_variant = true,
      },
      {.kind = MechanismId::kVelocityDependentRestitution,
       .tests = {BenchTest::kFreeFall},
       .physics = "Viscoelastic Hertz contact (Kuwabara-Kono): the dissipative force 3/2 A k_H delta^1/2 v_n makes "
       "1 - e grow as v^(1/5) with impact speed; the fitted restitution is the value at the reference impact speed "
       "(contact.kk_reference_speed_m_s), the law's shape is fixed by the physics (no extra parameter).",
       .reference = "Kuwabara & Kono, Jpn. J. Appl. Phys. 26 (1987) 1230; Brilliantov et al., Phys. Rev. E 53 (1996) 5382; "
       "Schwager & Poeschel, Phys. Rev. E 57 (1998) 650.",
       .parameters = {},
       .apply = ApplyKuwabaraKono,
       .dem_variant = true,
       .tell_apart = {{MechanismId::kAirDrag,
                       "drop in a vacuum chamber, or drop a denser sphere of the same surface (e.g. a steel-cored ABS sphere of "
                       "the same diameter): drag scales with 1/(rho_p d) and vanishes in vacuum, Kuwabara-Kono restitution does not; "
                       "or film the impact speed (drag lowers it before the impact, restitution only after)"}},
      },
      {.kind = MechanismId::kRestitutionPowerLaw,
       .tests = {BenchTest::kFreeFall},
       .physics = "Restitution falling with impact speed with a free exponent: 1 - e(v) = (1 - e_ref) (v / v_ref)^alpha, "
       "e_ref the fitted restitution at v_ref = contact.kk_reference_speed_m_s, v each impact's speed; every impact "
       "of the virtual test is simulated with e(v) (impact-speed dependent damping; in later DEM runs the pair's "
       "damping is set per contact from its impact speed). alpha = 1/5 is the viscoelastic Kuwabara-Kono shape; "
       "elastic-plastic impacts above the yield speed give e ~ v^(-1/4) (a steeper 1 - e); alpha = 0 is constant e. "
       "Physical range: 0 <= alpha <= 1, and 0 < e(v) <= 1 at every impact of the data (else a failed point).",
       .reference = "Kuwabara & Kono, Jpn. J. Appl. Phys. 26 (1987) 1230; Brilliantov, Spahn, Hertzsch & Poeschel, Phys. Rev. E 53 "
       "(1996) 5382, Eq. 27; Schwager & Poeschel, Phys. Rev. E 57 (1998) 650 (two-term series); Thornton & Ning, "
       "Powder Technol. 99 (1998) 154 (elastic-plastic, v^(-1/4)).",
       .parameters = {{kMechRestitutionExponent, "1", 0.2, 0.0, 1.0, 0.4,
         "alpha of 1 - e = (1 - e_ref)(v / v_ref)^alpha; physical range [0, 1]"}},
       .apply = ApplyAsTestOptions,
       .dem_variant = false,
       .surrogate = {.coefficient = PowerLawCoefficient},
       .tell_apart = {{MechanismId::kVelocityDependentRestitution,
                       "drops over a wider range of impact speeds (a factor >= 4, e.g. 0.05 to 1 m drops, or long bounce trains "
                       "down to slow impacts): the free exponent is then pinned down and either contains 1/5 (Kuwabara-Kono) or not"},
                      {MechanismId::kAirDrag,
                       "drop in a vacuum chamber, or drop a denser sphere of the same surface: drag vanishes or scales with "
                       "1/(rho_p d), a speed-dependent restitution does not"}},
      },
      {.kind = MechanismId::kLoadDependentFriction,
       .tests = {BenchTest::kInclinedPlane},
       .physics = "Static friction of polymers falls with normal load: mu_s(F_n) = mu_0 (F_n / F_ref)^(-n), F_n the weight of "
       "the body with its added mass, F_ref = 0.1 N; elastic asperity contact gives n = 1/3 in the limit of "
       "few asperities, rough multi-asperity surfaces smaller n. The fitted static_friction is mu_0 at F_ref.",
       .reference = "Bowden & Tabor, The Friction and Lubrication of Solids (1950); Archard, Proc. R. Soc. A 243 (1957) 190; "
       "Myshkin et al., Tribol. Int. 38 (2005) 910 (polymer friction).",
       .parameters = {{kMechLoadFrictionExponent, "1", 0.01, 0.0, 1.0 / 3.0, 0.03,
         "exponent n of mu_s ~ F_n^(-n); physical range [0, 1/3]: 0 = Amontons (many plastic asperities), "
         "1/3 = one elastic Hertz asperity (Bowden & Tabor)"}},
       .apply = ApplyAsTestOptions,
       .dem_variant = false,
       .surrogate = {.coefficient = LoadFrictionCoefficient},
       .pinned_next_step = "the load trend lies outside contact mechanics' range 0 <= n <= 1/3: check the added masses and the "
                           "body's contact (rocking on three spheres?)",
      },
      {.kind = MechanismId::kTiltRateLag,
       .tests = {BenchTest::kInclinedPlane},
       .physics = "The angle is recorded a reaction time tau after the onset of sliding (operator or trigger), while the plate "
       "keeps tilting: recorded = onset + rate x tau. Grows linearly with the tilt rate.",
       .reference = "Human simple reaction time 0.2-0.3 s: Welford, Reaction Times (1980); ASTM G115 guidance on slow tilting.",
       .parameters = {{kMechTiltReactionTime, "s", 0.05, 0.0, 2.0, 0.25,
         "reaction time tau; physical range [0, 2] s (a reaction time is never negative)"}},
       .apply = ApplyAsTestOptions,
       .dem_variant = false,
       .surrogate = {.observable = TiltLagObservable},
       .pinned_next_step =
           "the slide angles sit below the baseline's prediction at high tilt rates: the baseline's own onset "
           "criterion (slide_threshold_m, 0.5 mm of slip) lags more than the lab's; set it to how the lab detects "
           "motion (demcal fit/diagnose --slide-threshold-m) and refit",
       .tell_apart = {{MechanismId::kLoadDependentFriction,
                       "one tilt rate with added masses 0-20 g, and one added mass with tilt rates 0.5-5 deg/s (or record the onset "
                       "on video): load-dependent friction moves the angle with the mass only, the reaction lag with the rate only"}},
      },
      {.kind = MechanismId::kViscousRollingResistance,
       .tests = {BenchTest::kLaunchRamp},
       .physics = "Rolling model B's viscous torque mu_v |F_n| R_r (R_r omega_r) in addition to model A's constant torque "
       "(dem_core RollingModel::kAB; ParameterSet contact.rolling_model = B): resistance grows with rolling speed, "
       "so long (fast) rolls shorten more than short ones.",
       .reference = "Ai, Chen, Rotter & Ooi, Powder Technol. 206 (2011) 269, model B; Zhou et al., Physica A 269 (1999) 536.",
       .parameters = {{"viscous_rolling_coefficient", "s/m", 5e-4, 0.0, 0.1, 0.003, "mu_v of model B"}},
       .apply = ApplyViscousRolling,
       .dem_variant = false,
       // After the joint loss (order 0): it shortens the roll that starts from the speed the joint leaves.
       .surrogate = {.observable = ViscousRollingObservable,
                     .order = 1,
                     .calibration_parameter = "viscous_rolling_coefficient",
                     .calibration_value = 0.004,  // mu_v (s/m) of the per-row calibration run
                     .calibrate = ViscousRollingCalibration},
       .tell_apart = {{MechanismId::kAirDrag,
                       "launch-ramp runs in vacuum or with a denser sphere of the same surface and diameter: air drag falls with "
                       "the density (and vanishes in vacuum), viscous rolling resistance does not"}},
      },
      {.kind = MechanismId::kRampTransitionLoss,
       .tests = {BenchTest::kLaunchRamp},
       .physics = "Energy lost at the ramp-to-plate joint beyond what the simulated kink loses (a gap, a step or a rounded "
       "edge of the real joint): the fraction k (1 - cos theta) of the kinetic energy is removed when the sphere "
       "first crosses x = 0; grows with the ramp angle theta (the change of direction).",
       .reference = "ASTM G194-08 (launch ramp); the loss of a rolling sphere meeting a step grows with the turning angle, "
       "cf. Cross, Am. J. Phys. 83 (2015) 238.",
       .parameters = {{kMechRampTransitionLoss, "1", 0.05, 0.0, 3.0, 0.25, "joint loss factor k"}},
       .apply = ApplyAsTestOptions,
       .dem_variant = false,
       .surrogate = {.observable = JointLossObservable,
                     .order = 0,
                     .calibration_parameter = kMechRampTransitionLoss,
                     .calibration_value = 0.5,  // k of the per-row calibration run
                     .calibrate = JointLossCalibration},
       .tell_apart = {{MechanismId::kAirDrag,
                       "rolling at two release heights with different ramp angles: the joint loss grows with the ramp angle at equal "
                       "release height, air drag only with the speed (release height)"},
                      {MechanismId::kViscousRollingResistance,
                       "release from equal heights on ramps of 10 and 40 deg: the joint loss grows with the angle, viscous rolling "
                       "resistance only with the speed"}},
      },
  };
  for (Mechanism& m : catalog) m.id = std::string(ToString(m.kind));  // the rows leave id empty
  return catalog;
}
#pragma GCC diagnostic pop

}  // namespace

const std::vector<Mechanism>& MechanismCatalog() {
  static const std::vector<Mechanism> catalog = BuildCatalog();
  return catalog;
}

std::vector<const Mechanism*> MechanismsFor(BenchTest test) {
  std::vector<const Mechanism*> out;
  for (const Mechanism& m : MechanismCatalog())
    if (m.Applies(test)) out.push_back(&m);
  return out;
}

const Mechanism* FindMechanism(const std::string& id) {
  for (const Mechanism& m : MechanismCatalog())
    if (m.id == id) return &m;
  return nullptr;
}

const Mechanism& RequireMechanism(const std::string& id, BenchTest test) {
  const Mechanism* m = FindMechanism(id);
  if (m == nullptr || !m->Applies(test)) {
    std::string list;
    for (const Mechanism* k : MechanismsFor(test)) list += (list.empty() ? "" : ", ") + k->id;
    throw InputError::Key("", 0, "mechanism", "\"" + id + "\"",
                          "not a mechanism of the " + std::string(ToString(test)) + " test (valid: " + list + ")");
  }
  return *m;
}

std::string TellApartExperiment(const std::string& a, const std::string& b) {
  const Mechanism* ma = FindMechanism(a);
  const Mechanism* mb = FindMechanism(b);
  if (ma == nullptr || mb == nullptr) return "";
  for (const auto& [x, y] : {std::pair{ma, mb}, std::pair{mb, ma}})
    for (const auto& [other, text] : x->tell_apart)
      if (other == y->kind) return text;
  return "";
}

void ApplyMechanisms(BenchTest test, const std::vector<std::string>& ids, const std::map<std::string, double>& params,
                     ParameterSet* set, VirtualTestOptions* o) {
  for (const std::string& id : ids) {
    const Mechanism& m = RequireMechanism(id, test);
    m.apply(m, params, set, o);
    for (const MechanismParameter& p : m.parameters) set->mechanisms[p.name] = m.Value(p, params);
  }
}

std::vector<std::string> SplitMechanismList(const std::string& text) {
  std::vector<std::string> out;
  if (text.empty() || text == "none" || text == "baseline") return out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, '+'))
    if (!item.empty()) out.push_back(item);
  return out;
}

std::string JoinMechanismList(const std::vector<std::string>& ids) {
  if (ids.empty()) return "baseline";
  std::string s;
  for (const auto& id : ids) s += (s.empty() ? "" : "+") + id;
  return s;
}

}  // namespace demcal::calib
