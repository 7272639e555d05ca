#include "demcal/calib/virtual_tests.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "demcal/calib/dem_setup.hpp"

namespace demcal::calib {
namespace {

using dem::kPi;
using dem::Vec3;

constexpr double kDegToRad = kPi / 180.0;

std::string Num(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

void CheckOptions(const VirtualTestOptions& o, BenchTest test) {
  std::string err;
  if (!o.IsValid(&err)) throw dem::SetupError("virtual test options: " + err);
  const auto& known = KnownMechanismParameters(test);
  for (const auto& [name, value] : o.mechanisms) {
    if (std::find(known.begin(), known.end(), name) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw dem::SetupError("mechanism parameter '" + name + "' is not known to the " + std::string(ToString(test)) +
                            " test (known: " + (list.empty() ? "none in the baseline" : list) + ")");
    }
  }
}

struct Particle {
  double diameter_m, density_kg_m3;
};
Particle BenchParticle(const ParameterSet& set, const DatasetConditions& c) {
  return {c.particle_diameter_m > 0 ? c.particle_diameter_m : set.particle.diameter_m,
          c.particle_density_kg_m3 > 0 ? c.particle_density_kg_m3 : set.particle.density_kg_m3};
}

DemSceneOptions SceneOptions(const Particle& p, const DatasetConditions& c, const VirtualTestOptions& o, double dt) {
  DemSceneOptions s;
  s.time_step_s = dt;
  s.particle_diameter_m = p.diameter_m;
  s.particle_density_kg_m3 = p.density_kg_m3;
  s.gravity_m_s2 = Vec3(0, 0, -o.gravity_m_s2);
  if (o.air) {
    s.air.enabled = true;
    if (c.air_density_kg_m3 > 0) s.air.density_kg_m3 = c.air_density_kg_m3;
    if (c.air_dynamic_viscosity_pa_s > 0) s.air.viscosity_pa_s = c.air_dynamic_viscosity_pa_s;
    s.air.drag_multiplier = o.air_drag_multiplier;
  }
  return s;
}

double TimeStep(const ParameterSet& set, Pair pair, const Particle& p, const VirtualTestOptions& o,
                double default_steps, double impact_speed_m_s) {
  if (o.time_step_s > 0) return o.time_step_s;
  const double steps = o.steps_per_contact > 0 ? o.steps_per_contact : default_steps;
  // Undamped collision time (restitution set to 1): the time step must not
  // depend on the coefficient being fitted, or the step-quantised contact
  // entry/exit (the linear dashpot force jumps in and out) makes the
  // observable jump as the coefficient moves.
  ParameterSet undamped = set;
  undamped.pp.restitution = 1.0;
  undamped.pw.restitution = 1.0;
  const double tc = SphereOnPlateCollisionTime_s(undamped, pair, p.diameter_m, p.density_kg_m3,
                                                 std::max(impact_speed_m_s, 0.1));
  return tc / steps;
}

// A plate through the origin that holds the angle hold_angle for t <= hold_time,
// then tilts about the y axis at rate_rad_s. Normal n(a) = (sin a, 0, cos a):
// down-slope is +x.
class HeldTiltPlate : public dem::Wall {
 public:
  HeldTiltPlate(int material, double hold_angle_rad, double hold_time_s, double rate_rad_s)
      : Wall(material, "tilting_plate"), a0_(hold_angle_rad), t0_(hold_time_s), rate_(rate_rad_s) {
    Update(0.0);
  }
  int Contacts(const Vec3& x, double radius_m, dem::WallContact* out) const override {
    const double d = x.dot(n_);
    if (d >= radius_m || d < -radius_m) return 0;
    dem::WallContact& w = out[0];
    w.n = -n_;
    w.overlap_m = radius_m - d;
    w.point_m = x - d * n_;
    w.wall_velocity_m_s = AngularVelocity_rad_s().cross(w.point_m);
    w.facet = 0;
    return 1;
  }
  void Update(double t) override {
    moving_ = t > t0_;
    angle_ = a0_ + (moving_ ? rate_ * (t - t0_) : 0.0);
    n_ = Vec3(std::sin(angle_), 0.0, std::cos(angle_));
  }
  Vec3 AngularVelocity_rad_s() const override { return moving_ ? Vec3(0, rate_, 0) : Vec3::Zero(); }
  double angle_rad() const { return angle_; }
  // Position expressed in the plate's frame.
  Vec3 ToPlateFrame(const Vec3& x) const { return Eigen::AngleAxisd(-angle_, Vec3::UnitY()) * x; }

 private:
  double a0_, t0_, rate_;
  double angle_ = 0;
  bool moving_ = false;
  Vec3 n_ = Vec3::UnitZ();
};

// The inclined plane's body: body_spheres spheres on a square grid (cols =
// ceil(sqrt n)), touching, lying flat on the plate at hold_angle, made
// heavier by added_mass_kg (inertia scaled with the mass); returns its clump.
int AddInclinedPlaneBody(dem::DemSystem& sys, const DemScene& sc, const Particle& part, int body_spheres,
                         double added_mass_kg, double hold_angle) {
  // Body: spheres on a square grid (cols = ceil(sqrt n)), touching, lying flat.
  const double r = 0.5 * part.diameter_m;
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(body_spheres)) - 1e-9));
  std::vector<Vec3> centres;
  std::vector<double> radii;
  for (int k = 0; k < body_spheres; ++k) {
    centres.emplace_back(2.0 * r * (k % cols), 2.0 * r * (k / cols), 0.0);
    radii.push_back(r);
  }
  const dem::Quat tilt(Eigen::AngleAxisd(hold_angle, Vec3::UnitY()));
  // Centre-of-mass position: resting on the plate (zero overlap; it settles).
  Vec3 com_body = Vec3::Zero();
  for (const auto& c : centres) com_body += c;
  com_body /= body_spheres;
  const int id = sys.AddClump(centres, radii, part.density_kg_m3, sc.particle_material, tilt * Vec3(0, 0, r), tilt);
  if (added_mass_kg > 0) {
    dem::Clump& c = sys.clumps()[id];
    const double m_old = c.mass_kg, m_new = m_old + added_mass_kg;
    c.inertia_body_kg_m2 *= m_new / m_old;
    c.mass_kg = m_new;
    auto& p = sys.particles();
    for (int i : c.members) {
      p.mass_kg[i] += added_mass_kg / body_spheres;
      p.contact_mass_kg[i] = m_new;
    }
  }
  return id;
}

double InclinedPlaneOnce(const ParameterSet& set, Pair pair, int body_spheres, double added_mass_kg,
                         double rate_deg_s, const DatasetConditions& cond, const VirtualTestOptions& o,
                         bool from_horizontal) {
  const Particle part = BenchParticle(set, cond);
  const double dt = TimeStep(set, pair, part, o, 20.0, 0.1);
  DemSceneOptions scene_options = SceneOptions(part, cond, o, dt);
  scene_options.contact_level_mechanisms = o.contact_level_load_friction;
  DemScene sc = MakeDemScene(set, scene_options);
  dem::DemSystem& sys = *sc.system;
  const PairCoefficients& pc = pair == Pair::kPp ? set.pp : set.pw;
  const double onset_guess_rad = std::atan(pc.static_friction);
  const double margin = o.pretilt_margin_deg * kDegToRad;
  const double hold_angle =
      (from_horizontal || o.pretilt_margin_deg >= 90.0) ? 0.0 : std::max(0.0, onset_guess_rad - margin);
  const double hold_time = o.settle_time_s;
  auto plate_owner = std::make_unique<HeldTiltPlate>(sc.PlateMaterial(pair), hold_angle, hold_time,
                                                     rate_deg_s * kDegToRad);
  HeldTiltPlate* plate = plate_owner.get();
  sys.AddWall(std::move(plate_owner));
  const int id = AddInclinedPlaneBody(sys, sc, part, body_spheres, added_mass_kg, hold_angle);
  sys.Setup();
  const dem::Clump& body = sys.clumps()[id];
  const double max_angle = o.max_tilt_angle_deg * kDegToRad;
  Vec3 ref = plate->ToPlateFrame(body.position_m);
  auto moved = [&] {
    Vec3 d = plate->ToPlateFrame(body.position_m) - ref;
    d.z() = 0.0;
    return d.norm();
  };
  // Settling on the held plate.
  while (sys.time_s() < hold_time) {
    sys.Step();
    if (moved() > o.slide_threshold_m) {
      if (hold_angle == 0.0) return 0.0;  // slides on a horizontal plate: cannot happen with gravity only
      return InclinedPlaneOnce(set, pair, body_spheres, added_mass_kg, rate_deg_s, cond, o, true);
    }
  }
  ref = plate->ToPlateFrame(body.position_m);
  double prev_angle = plate->angle_rad(), prev_moved = 0.0;
  while (true) {
    sys.Step();
    const double a = plate->angle_rad();
    const double m = moved();
    if (m >= o.slide_threshold_m) {
      const double f = (o.slide_threshold_m - prev_moved) / std::max(m - prev_moved, 1e-300);
      return (prev_angle + std::clamp(f, 0.0, 1.0) * (a - prev_angle)) / kDegToRad;
    }
    if (a > max_angle)
      throw VirtualTestError("inclined plane: no slide onset up to " + Num(o.max_tilt_angle_deg) +
                             " deg (static_friction = " + Num(pc.static_friction) + ")");
    if (!std::isfinite(body.position_m.squaredNorm()))
      throw VirtualTestError("inclined plane: body position became non-finite");
    prev_angle = a;
    prev_moved = m;
  }
}

}  // namespace

bool VirtualTestOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& field, double v, const std::string& rule) {
    if (error) *error = field + " = " + Num(v) + ": " + rule;
    return false;
  };
  if (!(time_step_s >= 0)) return fail("time_step_s", time_step_s, "must be >= 0 (0: automatic)");
  if (!(steps_per_contact >= 0)) return fail("steps_per_contact", steps_per_contact, "must be >= 0 (0: default)");
  if (steps_per_contact > 0 && steps_per_contact < 10)
    return fail("steps_per_contact", steps_per_contact, "must be >= 10");
  if (!(air_drag_multiplier >= 0)) return fail("air_drag_multiplier", air_drag_multiplier, "must be >= 0");
  if (!(gravity_m_s2 > 0)) return fail("gravity_m_s2", gravity_m_s2, "must be > 0");
  if (!(max_extra_time_s > 0)) return fail("max_extra_time_s", max_extra_time_s, "must be > 0");
  if (!(slide_threshold_m > 0)) return fail("slide_threshold_m", slide_threshold_m, "must be > 0");
  if (!(max_tilt_angle_deg > 0 && max_tilt_angle_deg < 90))
    return fail("max_tilt_angle_deg", max_tilt_angle_deg, "must be in (0, 90)");
  if (!(pretilt_margin_deg > 0)) return fail("pretilt_margin_deg", pretilt_margin_deg, "must be > 0");
  if (!(settle_time_s >= 0)) return fail("settle_time_s", settle_time_s, "must be >= 0");
  if (!(rest_speed_m_s > 0)) return fail("rest_speed_m_s", rest_speed_m_s, "must be > 0");
  if (!(max_roll_time_factor >= 1)) return fail("max_roll_time_factor", max_roll_time_factor, "must be >= 1");
  return true;
}

const std::vector<std::string>& KnownMechanismParameters(BenchTest test) {
  static const std::vector<std::string> free_fall{kMechRestitutionExponent};  // others are options: air, normal model
  static const std::vector<std::string> inclined{kMechLoadFrictionExponent, kMechLoadFrictionReferenceN,
                                                 kMechTiltReactionTime};
  static const std::vector<std::string> ramp{kMechRampTransitionLoss};
  switch (test) {
    case BenchTest::kFreeFall: return free_fall;
    case BenchTest::kInclinedPlane: return inclined;
    case BenchTest::kLaunchRamp:
    default: return ramp;
  }
}

double PowerLawRestitution(double e_ref, double v, double v_ref, double alpha) {
  const double e = 1.0 - (1.0 - e_ref) * std::pow(std::max(v, 0.0) / v_ref, alpha);
  if (!(e > 0 && e <= 1))
    throw VirtualTestError("restitution power law: e(" + Num(v) + " m/s) = " + Num(e) + " with e_ref " + Num(e_ref) +
                           ", alpha " + Num(alpha) + ": must be in (0, 1]");
  return e;
}

namespace {
// The set with the pair's restitution at impact speed v when the power law is on.
ParameterSet AtImpactSpeed(const ParameterSet& set, Pair pair, double v, const VirtualTestOptions& o) {
  const auto it = o.mechanisms.find(kMechRestitutionExponent);
  if (it == o.mechanisms.end()) return set;
  ParameterSet s = set;
  double& e = pair == Pair::kPp ? s.pp.restitution : s.pw.restitution;
  e = PowerLawRestitution(e, v, s.contact.kk_reference_speed_m_s, it->second);
  return s;
}
}  // namespace

double MechanismValue(const VirtualTestOptions& o, const std::string& name, double fallback) {
  const auto it = o.mechanisms.find(name);
  return it == o.mechanisms.end() ? fallback : it->second;
}

double SimulateFreeFall(const ParameterSet& set_in, Pair pair, double drop_height_m, const DatasetConditions& cond,
                        const VirtualTestOptions& o) {
  CheckOptions(o, BenchTest::kFreeFall);
  if (!(drop_height_m > 0)) throw dem::SetupError("free fall: drop_height_m = " + Num(drop_height_m) + ": must be > 0");
  const ParameterSet set = AtImpactSpeed(set_in, pair, std::sqrt(2.0 * o.gravity_m_s2 * drop_height_m), o);
  const Particle part = BenchParticle(set, cond);
  const double g = o.gravity_m_s2;
  const double dt = TimeStep(set, pair, part, o, 50.0, std::sqrt(2.0 * g * drop_height_m));
  DemScene sc = MakeDemScene(set, SceneOptions(part, cond, o, dt));
  dem::DemSystem& sys = *sc.system;
  sys.AddWall(std::make_unique<dem::PlaneWall>(sc.PlateMaterial(pair), Vec3::Zero(), Vec3::UnitZ(), "plate"));
  const double r = sc.particle_radius_m;
  auto& p = sys.particles();
  p.AddSphere(Vec3(0, 0, r + drop_height_m), r, sc.particle_density_kg_m3, sc.particle_material);
  sys.Setup();
  const double t_max = 3.0 * std::sqrt(2.0 * drop_height_m / g) + o.max_extra_time_s;
  bool touched = false, rising = false;
  double prev_gap = drop_height_m, prev_vz = 0;
  while (sys.time_s() < t_max) {
    sys.Step();
    const double gap = p.position_m[0].z() - r;
    const double vz = p.velocity_m_s[0].z();
    if (!std::isfinite(gap)) throw VirtualTestError("free fall: position became non-finite");
    if (!touched && gap < 0) touched = true;
    if (touched && !rising && gap > 0 && vz > 0) rising = true;
    if (rising && vz <= 0) return prev_gap + prev_vz * prev_vz / (2.0 * g);  // ballistic apex from the last rising step
    prev_gap = gap;
    prev_vz = vz;
  }
  throw VirtualTestError("free fall: no rebound apex within " + Num(t_max) + " s (drop " + Num(drop_height_m) +
                         " m, restitution " + Num(pair == Pair::kPp ? set.pp.restitution : set.pw.restitution) + ")");
}

Flight SimulateFlight(double z0, double v0, double dia, double rho_p, const DatasetConditions& cond,
                      const VirtualTestOptions& o) {
  const double g = o.gravity_m_s2;
  if (!(v0 > 0) || !(z0 >= 0)) throw VirtualTestError("flight: needs z0 >= 0 and an upward speed > 0 (got " + Num(v0) + ")");
  if (!o.air) {  // ballistic: z0 + v0 t - g t^2 / 2 = 0
    const double vi = std::sqrt(v0 * v0 + 2 * g * z0);
    return {(v0 + vi) / g, vi};
  }
  // Same forces as dem_core's AmbientAir (system.cpp): drag
  // multiplier x 1/2 rho_a C_d(Re) A |v| v on the standard curve, buoyancy rho_a V g.
  dem::AmbientAir air;
  if (cond.air_density_kg_m3 > 0) air.density_kg_m3 = cond.air_density_kg_m3;
  if (cond.air_dynamic_viscosity_pa_s > 0) air.viscosity_pa_s = cond.air_dynamic_viscosity_pa_s;
  const double area = kPi * dia * dia / 4, volume = kPi * dia * dia * dia / 6, mass = rho_p * volume;
  const double g_eff = g * (1 - air.density_kg_m3 / rho_p);
  auto acc = [&](double v) {
    const double speed = std::abs(v);
    if (speed == 0) return -g_eff;
    const double re = air.density_kg_m3 * speed * dia / air.viscosity_pa_s;
    return -g_eff - o.air_drag_multiplier * 0.5 * air.density_kg_m3 * dem::StandardSphereDragCoefficient(re) * area *
                        speed * v / mass;
  };
  const double t_est = (v0 + std::sqrt(v0 * v0 + 2 * g * z0)) / g;
  const double h = std::min(1e-4, t_est / 2000);
  double t = 0, z = z0, v = v0;
  for (long step = 0; step < 100000000; ++step) {
    const double k1z = v, k1v = acc(v);
    const double k2z = v + 0.5 * h * k1v, k2v = acc(v + 0.5 * h * k1v);
    const double k3z = v + 0.5 * h * k2v, k3v = acc(v + 0.5 * h * k2v);
    const double k4z = v + h * k3v, k4v = acc(v + h * k3v);
    const double zn = z + h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z);
    const double vn = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (zn <= 0 && vn < 0) {  // crossing inside the step: cubic Hermite root by bisection
      double a = 0, b = h;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (a + b), s = m / h;
        const double h00 = 2 * s * s * s - 3 * s * s + 1, h10 = s * s * s - 2 * s * s + s, h01 = -2 * s * s * s + 3 * s * s,
                     h11 = s * s * s - s * s;
        const double zm = h00 * z + h10 * h * v + h01 * zn + h11 * h * vn;
        (zm > 0 ? a : b) = m;
      }
      const double f = 0.5 * (a + b) / h;
      return {t + f * h, -(v + f * (vn - v))};
    }
    t += h;
    z = zn;
    v = vn;
    if (t > 100 * t_est + 10) break;
  }
  throw VirtualTestError("flight: the sphere did not come back to the plate");
}

std::vector<double> SimulateBounceTrain(const ParameterSet& set, Pair pair, double first_interval_s, int n_intervals,
                                        const DatasetConditions& cond, const VirtualTestOptions& o) {
  CheckOptions(o, BenchTest::kFreeFall);
  if (!(first_interval_s > 0))
    throw dem::SetupError("bounce train: first interval = " + Num(first_interval_s) + " s: must be > 0");
  if (n_intervals < 1) throw dem::SetupError("bounce train: n_intervals must be >= 1");
  const Particle part = BenchParticle(set, cond);
  const double g = o.gravity_m_s2;
  // Launch speed whose flight from the plate lasts `t` (secant; exact without air).
  auto launch_speed = [&](double t) {
    double u = 0.5 * g * t;
    if (!o.air) return u;
    double u0 = u, f0 = SimulateFlight(0, u0, part.diameter_m, part.density_kg_m3, cond, o).time_s - t;
    double u1 = u * 1.01, f1 = SimulateFlight(0, u1, part.diameter_m, part.density_kg_m3, cond, o).time_s - t;
    for (int it = 0; it < 30 && std::abs(f1) > 1e-12 && f1 != f0; ++it) {
      const double u2 = std::max(u1 - f1 * (u1 - u0) / (f1 - f0), 0.5 * u1);
      u0 = u1;
      f0 = f1;
      u1 = u2;
      f1 = SimulateFlight(0, u1, part.diameter_m, part.density_kg_m3, cond, o).time_s - t;
    }
    return u1;
  };
  // One impact at speed w: DEM from a small gap; returns contact duration and
  // the state after separation (gap, upward speed) at the step after it.
  struct Impact {
    double contact_s, gap_m, vz_m_s;
  };
  auto impact = [&](double w) {
    const double dt = TimeStep(set, pair, part, o, 50.0, w);
    DemScene sc = MakeDemScene(AtImpactSpeed(set, pair, w, o), SceneOptions(part, cond, o, dt));
    dem::DemSystem& sys = *sc.system;
    sys.AddWall(std::make_unique<dem::PlaneWall>(sc.PlateMaterial(pair), Vec3::Zero(), Vec3::UnitZ(), "plate"));
    const double r = sc.particle_radius_m;
    const double gap0 = 2.0 * w * dt;
    auto& p = sys.particles();
    p.AddSphere(Vec3(0, 0, r + gap0), r, sc.particle_density_kg_m3, sc.particle_material);
    p.velocity_m_s[0] = Vec3(0, 0, -w);
    sys.Setup();
    double prev_gap = gap0, t_start = -1;
    const double t_max = 1000 * dt + 0.1;
    while (sys.time_s() < t_max) {
      const double t_prev = sys.time_s();
      sys.Step();
      const double gap = p.position_m[0].z() - r, vz = p.velocity_m_s[0].z();
      if (!std::isfinite(gap)) throw VirtualTestError("bounce train: position became non-finite");
      if (t_start < 0 && gap < 0) t_start = t_prev + (sys.time_s() - t_prev) * prev_gap / (prev_gap - gap);
      if (t_start >= 0 && gap > 0 && vz > 0) return Impact{sys.time_s() - t_start, gap, vz};
      prev_gap = gap;
    }
    throw VirtualTestError("bounce train: no separation within " + Num(t_max) + " s after an impact at " + Num(w) +
                           " m/s (restitution " + Num(pair == Pair::kPp ? set.pp.restitution : set.pw.restitution) + ")");
  };
  std::vector<double> out{first_interval_s};
  if (n_intervals == 1) return out;
  // First flight: T_1 = c_1 + F(u_1); c_1 (unseen) taken as the next impact's contact time.
  double u = launch_speed(first_interval_s);
  Flight f = SimulateFlight(0, u, part.diameter_m, part.density_kg_m3, cond, o);
  Impact im = impact(f.impact_speed_m_s);
  u = launch_speed(first_interval_s - im.contact_s);
  f = SimulateFlight(0, u, part.diameter_m, part.density_kg_m3, cond, o);
  for (int k = 1; k < n_intervals; ++k) {
    im = impact(f.impact_speed_m_s);
    const Flight next = SimulateFlight(im.gap_m, im.vz_m_s, part.diameter_m, part.density_kg_m3, cond, o);
    out.push_back(im.contact_s + next.time_s);
    f = next;
  }
  return out;
}

double SimulateInclinedPlane(const ParameterSet& set, Pair pair, int body_spheres, double added_mass_kg,
                             double tilt_rate_deg_per_s, const DatasetConditions& cond, const VirtualTestOptions& o) {
  CheckOptions(o, BenchTest::kInclinedPlane);
  if (body_spheres < 3)
    throw dem::SetupError("inclined plane: body_spheres = " + std::to_string(body_spheres) +
                          ": the test body needs >= 3 spheres to rest without rolling");
  if (!(added_mass_kg >= 0)) throw dem::SetupError("inclined plane: added_mass_kg = " + Num(added_mass_kg) + ": must be >= 0");
  if (!(tilt_rate_deg_per_s > 0))
    throw dem::SetupError("inclined plane: tilt_rate_deg_per_s = " + Num(tilt_rate_deg_per_s) + ": must be > 0");
  // load_dependent_friction: mu_s(F_n) = mu_0 (F_n / F_ref)^(-n) with F_n the
  // body's whole weight on the plate (Bowden & Tabor: elastic asperity
  // contact gives n = 1/3). The coefficient of the set is mu_0, the value at
  // F_ref (default 0.1 N, the weight of about 10 g: the middle of a
  // laboratory's added-mass range, where mu_0 is best determined).
  const double n_exp = MechanismValue(o, kMechLoadFrictionExponent, 0.0);
  const double lag_s = MechanismValue(o, kMechTiltReactionTime, 0.0);
  if (!std::isfinite(lag_s)) throw dem::SetupError("inclined plane: " + std::string(kMechTiltReactionTime) + " = " + Num(lag_s) + ": must be finite");
  ParameterSet eff = set;
  if (n_exp != 0.0 && o.contact_level_load_friction) {
    // Per contact in dem_core (InclinedPlaneOnce passes the flag to the scene).
    eff.mechanisms[kMechLoadFrictionExponent] = n_exp;
    eff.mechanisms[kMechLoadFrictionReferenceN] = MechanismValue(o, kMechLoadFrictionReferenceN, 0.0);
  } else if (n_exp != 0.0) {
    const Particle part = BenchParticle(set, cond);
    const double sphere_kg = part.density_kg_m3 * kPi / 6.0 * std::pow(part.diameter_m, 3);
    const double bare_n = body_spheres * sphere_kg * o.gravity_m_s2;
    double f_ref = MechanismValue(o, kMechLoadFrictionReferenceN, 0.0);
    if (f_ref <= 0) f_ref = kDefaultLoadFrictionReferenceN;
    const double load_n = bare_n + added_mass_kg * o.gravity_m_s2;
    PairCoefficients& pc = pair == Pair::kPp ? eff.pp : eff.pw;
    pc.static_friction *= std::pow(load_n / f_ref, -n_exp);
  }
  const double onset_deg = InclinedPlaneOnce(eff, pair, body_spheres, added_mass_kg, tilt_rate_deg_per_s, cond, o, false);
  // tilt_rate_lag: the operator (or trigger) records the angle a reaction
  // time after the onset, while the plate keeps tilting.
  return onset_deg + tilt_rate_deg_per_s * lag_s;
}

double SimulateLaunchRamp(const ParameterSet& set, Pair pair, double ramp_angle_deg, double release_height_m,
                          const DatasetConditions& cond, const VirtualTestOptions& o) {
  CheckOptions(o, BenchTest::kLaunchRamp);
  if (!(release_height_m > 0))
    throw dem::SetupError("launch ramp: release_height_m = " + Num(release_height_m) + ": must be > 0");
  const Particle part = BenchParticle(set, cond);
  const double g = o.gravity_m_s2;
  const double v0 = std::sqrt(10.0 / 7.0 * g * release_height_m);
  const double dt = TimeStep(set, pair, part, o, 20.0, v0 * std::sin(ramp_angle_deg * kDegToRad));
  DemScene sc = MakeDemScene(set, SceneOptions(part, cond, o, dt));
  dem::DemSystem& sys = *sc.system;
  const double psi_deg =
      (cond.v_groove_half_angle_deg > 0 && cond.v_groove_half_angle_deg < 90) ? cond.v_groove_half_angle_deg : 90.0;
  auto ramp_owner = std::make_unique<dem::LaunchRampWall>(sc.PlateMaterial(pair), ramp_angle_deg, psi_deg);
  const dem::LaunchRampWall* ramp = ramp_owner.get();
  sys.AddWall(std::move(ramp_owner));
  const double r = sc.particle_radius_m;
  const double lift = psi_deg < 90.0 ? r / std::cos((90.0 - psi_deg) * kDegToRad) : r;  // rest centre height
  auto& p = sys.particles();
  p.AddSphere(ramp->RestingPositionOnIncline(release_height_m + lift, r), r, sc.particle_density_kg_m3,
              sc.particle_material);
  sys.Setup();
  const PairCoefficients& pc = pair == Pair::kPp ? set.pp : set.pw;
  const double mu_r = std::max(pc.rolling_friction, 1e-3);
  const double t_ramp = 2.0 * release_height_m / std::sin(ramp_angle_deg * kDegToRad) / v0;
  const double t_plate = 2.0 * (release_height_m / mu_r) / v0;
  const double t_max = std::min(o.max_roll_time_factor * (t_ramp + t_plate) + 2.0, 600.0);
  // ramp_transition_loss: the joint loses the kinetic-energy fraction
  // k (1 - cos(ramp angle)) beyond what the simulated kink loses (a real
  // joint is a gap, a step or a rounded edge): on the first crossing of x = 0
  // the velocity and spin are scaled by sqrt(1 - loss).
  const double k_loss = MechanismValue(o, kMechRampTransitionLoss, 0.0);
  const double loss = k_loss * (1.0 - std::cos(ramp_angle_deg * kDegToRad));
  if (!(loss >= 0 && loss < 1))
    throw dem::SetupError("launch ramp: " + std::string(kMechRampTransitionLoss) + " = " + Num(k_loss) +
                          ": the joint loss k (1 - cos angle) must be in [0, 1)");
  bool on_plate = false;
  while (sys.time_s() < t_max) {
    sys.Step();
    const Vec3& x = p.position_m[0];
    if (!std::isfinite(x.squaredNorm())) throw VirtualTestError("launch ramp: position became non-finite");
    if (x.x() > 0 && !on_plate && loss > 0) {
      const double f = std::sqrt(1.0 - loss);
      p.velocity_m_s[0] *= f;
      p.angular_velocity_rad_s[0] *= f;
    }
    if (x.x() > 0) on_plate = true;
    if (on_plate && x.x() > 0 && p.velocity_m_s[0].norm() < o.rest_speed_m_s) return x.x();
    if (x.z() < -4.0 * r) throw VirtualTestError("launch ramp: sphere fell through the plate");
  }
  throw VirtualTestError("launch ramp: sphere not at rest within " + Num(t_max) + " s (rolling_friction " +
                         Num(pc.rolling_friction) + ", release " + Num(release_height_m) + " m)");
}

double& CoefficientOf(ParameterSet& set, Pair pair, BenchTest test) {
  PairCoefficients& c = pair == Pair::kPp ? set.pp : set.pw;
  switch (test) {
    case BenchTest::kFreeFall: return c.restitution;
    case BenchTest::kInclinedPlane: return c.static_friction;
    case BenchTest::kLaunchRamp:
    default: return c.rolling_friction;
  }
}
double CoefficientOf(const ParameterSet& set, Pair pair, BenchTest test) {
  return CoefficientOf(const_cast<ParameterSet&>(set), pair, test);
}

Pair RowPair(const Dataset& d, std::size_t i) {
  switch (d.test) {
    case BenchTest::kFreeFall: return d.free_fall.at(i).pair;
    case BenchTest::kInclinedPlane: return d.inclined_plane.at(i).pair;
    case BenchTest::kLaunchRamp:
    default: return d.launch_ramp.at(i).pair;
  }
}

std::size_t RowSourceLine(const Dataset& d, std::size_t i) {
  switch (d.test) {
    case BenchTest::kFreeFall: return d.free_fall.at(i).source_line;
    case BenchTest::kInclinedPlane: return d.inclined_plane.at(i).source_line;
    case BenchTest::kLaunchRamp:
    default: return d.launch_ramp.at(i).source_line;
  }
}

double RowMeasured(const Dataset& d, std::size_t i) {
  switch (d.test) {
    case BenchTest::kFreeFall: {
      const auto& r = d.free_fall.at(i);
      return r.IsBounce() ? r.interval_s : r.rebound_height_m;
    }
    case BenchTest::kInclinedPlane: return d.inclined_plane.at(i).slide_angle_deg;
    case BenchTest::kLaunchRamp:
    default: return d.launch_ramp.at(i).rolling_distance_m;
  }
}

double SimulateRow(const Dataset& d, std::size_t i, const ParameterSet& set, const VirtualTestOptions& o) {
  switch (d.test) {
    case BenchTest::kFreeFall: {
      const auto& r = d.free_fall.at(i);
      if (r.IsBounce())
        return SimulateBounceTrain(set, r.pair, r.first_interval_s, r.bounce - r.first_bounce + 1, d.conditions, o)
            .back();
      return SimulateFreeFall(set, r.pair, r.drop_height_m, d.conditions, o);
    }
    case BenchTest::kInclinedPlane: {
      const auto& r = d.inclined_plane.at(i);
      return SimulateInclinedPlane(set, r.pair, r.body_spheres, r.added_mass_kg, r.tilt_rate_deg_per_s, d.conditions,
                                   o);
    }
    case BenchTest::kLaunchRamp:
    default: {
      const auto& r = d.launch_ramp.at(i);
      return SimulateLaunchRamp(set, r.pair, r.ramp_angle_deg, r.release_height_m, d.conditions, o);
    }
  }
}

double ClosedFormRowEstimate(const Dataset& d, std::size_t i) {
  switch (d.test) {
    case BenchTest::kFreeFall: {
      const auto& r = d.free_fall.at(i);
      if (r.IsBounce()) return std::pow(r.interval_s / r.first_interval_s, 1.0 / (r.bounce - r.first_bounce));
      return std::sqrt(r.rebound_height_m / r.drop_height_m);
    }
    case BenchTest::kInclinedPlane: return std::tan(d.inclined_plane.at(i).slide_angle_deg * kDegToRad);
    case BenchTest::kLaunchRamp:
    default: {
      const auto& r = d.launch_ramp.at(i);
      return r.release_height_m / r.rolling_distance_m;
    }
  }
}

double ClosedFormRowPrediction(const Dataset& d, std::size_t i, double c) {
  switch (d.test) {
    case BenchTest::kFreeFall: {
      const auto& r = d.free_fall.at(i);
      if (r.IsBounce()) return r.first_interval_s * std::pow(c, r.bounce - r.first_bounce);
      return c * c * r.drop_height_m;
    }
    case BenchTest::kInclinedPlane: return std::atan(c) / kDegToRad;
    case BenchTest::kLaunchRamp:
    default: return d.launch_ramp.at(i).release_height_m / c;
  }
}

}  // namespace demcal::calib
