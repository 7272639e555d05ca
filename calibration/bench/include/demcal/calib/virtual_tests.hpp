// Virtual bench tests: full DEM simulations of the three bench tests of the
// reference paper's method, built from a ParameterSet (contact model,
// stiffness and pair coefficients of the target simulation) and the
// dataset's conditions (bench particle, air, ramp geometry). Each call builds
// a fresh DemSystem (nothing is cached). pp: the sphere meets a plate of the
// particle material (the ABS plate); pw: a plate of the wall material
// (acrylic). See docs/calibration.md for the set-ups and their assumptions.
//
// Failures (no rebound, no slide before the maximum angle, no rest before the
// maximum time, invalid coefficients at a trial point) throw
// VirtualTestError (a dem::SimulationError); a fitter turns it into a
// skipped/infinite residual.
#pragma once
#include <map>
#include <string>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::calib {

struct VirtualTestError : dem::SimulationError {
  using dem::SimulationError::SimulationError;
};

struct VirtualTestOptions {
  // Time step (s). 0: the collision time of the tested contact (sphere or
  // test body on the plate, linear law exact, Hertz laws at 2 m/s) divided by
  // steps_per_contact.
  double time_step_s = 0;
  // Steps per contact for the default time step. 0: the test's default
  // (free fall 50; inclined plane and launch ramp 20, where contacts are
  // quasi-static rolling/sticking). dem_core's own check (>= 10 steps per
  // particle-particle collision, <= 30 % of the Rayleigh time) still applies.
  double steps_per_contact = 0;
  // Ambient air (drag on the standard curve, buoyancy) from the dataset's air
  // density and viscosity. Off: the baseline bench-test model.
  bool air = false;
  double air_drag_multiplier = 1.0;
  double gravity_m_s2 = 9.81;
  // Free fall: gives up after this many seconds of simulated time beyond
  // three free-fall times.
  double max_extra_time_s = 1.0;
  // Inclined plane: onset when the body has moved this far relative to the
  // plate; plate angle at that moment (interpolated between steps).
  double slide_threshold_m = 0.5e-3;
  double max_tilt_angle_deg = 80.0;
  // Inclined plane speed-up: the body settles (settle_time_s) on the plate
  // held at max(0, atan(mu_s) - pretilt_margin_deg), then the plate tilts at
  // the given rate. If the body moves during settling, the test is rerun
  // from horizontal. A margin >= 90 deg always starts from horizontal.
  double pretilt_margin_deg = 3.0;
  double settle_time_s = 0.1;
  // Launch ramp: rest when the sphere is on the plate (x > 0) and its speed
  // is below rest_speed_m_s; gives up after max_roll_time_factor x the
  // constant-deceleration roll-time estimate + 2 s.
  double rest_speed_m_s = 1e-3;
  double max_roll_time_factor = 4.0;
  // Inclined plane: apply load_dependent_friction in every contact of the
  // body (dem_core's Coulomb limit mu_0 (|F_n| / F_ref,c)^(-n), F_ref,c =
  // F_ref / 4; DemSceneOptions::contact_level_mechanisms) instead of setting
  // the body's mu_s from its whole weight. The DEM then decides the onset
  // from the four contacts' own loads (unequal on a tilted plate). Used to
  // make test truths by a route other than the diagnosis's own model.
  bool contact_level_load_friction = false;
  // Hook for the mechanism catalog (mechanisms.hpp): parameter name -> value, read
  // by the test it belongs to (KnownMechanismParameters). Unknown names are
  // rejected by IsValid, so a typo never runs silently as the baseline.
  std::map<std::string, double> mechanisms;

  // False with a message naming the field, its value and the rule.
  bool IsValid(std::string* error) const;
};

// Mechanism parameters each test understands (VirtualTestOptions::mechanisms
// keys; absent = the baseline). See docs/diagnosis.md for the physics.
//   inclined_plane:
//     load_friction_exponent    n: mu_s(F_n) = mu_0 (F_n / F_ref)^(-n), F_n the
//                               body's weight (body + added mass); the set's
//                               static_friction is mu_0 (load_dependent_friction)
//     load_friction_reference_n F_ref (N); <= 0 or absent: 0.1 N (about 10 g)
//     tilt_reaction_time_s      tau: recorded angle = onset + rate x tau (tilt_rate_lag)
//   launch_ramp:
//     ramp_transition_loss_k    k: the joint removes the kinetic-energy
//                               fraction k (1 - cos angle) when the sphere
//                               first crosses x = 0 (ramp_transition_loss)
//   free_fall: none (air_drag is `air`; velocity_dependent_restitution is the
//   set's normal_model = hertz_kuwabara_kono).
inline constexpr const char* kMechLoadFrictionExponent = "load_friction_exponent";
inline constexpr const char* kMechLoadFrictionReferenceN = "load_friction_reference_n";
inline constexpr const char* kMechTiltReactionTime = "tilt_reaction_time_s";
inline constexpr const char* kMechRampTransitionLoss = "ramp_transition_loss_k";
//   free_fall:
//     restitution_exponent      alpha of the free-shape law (restitution_power_law):
//                               1 - e(v) = (1 - e_ref) (v / v_ref)^alpha, e_ref the
//                               set's restitution, v_ref = contact.kk_reference_speed_m_s,
//                               v the impact speed of each impact (drop: sqrt(2 g H));
//                               each impact is simulated with e(v). e(v) outside (0, 1]
//                               is a failed point (VirtualTestError).
inline constexpr const char* kMechRestitutionExponent = "restitution_exponent";
// The free-shape law: e at impact speed v (m/s). Throws VirtualTestError when
// e(v) is not in (0, 1]. alpha = 1/5 is the viscoelastic (Kuwabara-Kono)
// shape at low speed: Kuwabara & Kono, Jpn. J. Appl. Phys. 26 (1987) 1230;
// Brilliantov et al., Phys. Rev. E 53 (1996) 5382, Eq. 27 (first term).
double PowerLawRestitution(double e_ref, double v_m_s, double v_ref_m_s, double alpha);
inline constexpr double kDefaultLoadFrictionReferenceN = 0.1;
const std::vector<std::string>& KnownMechanismParameters(BenchTest test);
// Value of a mechanism parameter in the options, or `fallback`.
double MechanismValue(const VirtualTestOptions& options, const std::string& name, double fallback);

// Free fall: sphere released from rest with its bottom at drop_height_m above
// a horizontal plate; returns the first rebound's apex height of the sphere's
// bottom above the plate (m).
double SimulateFreeFall(const ParameterSet& set, Pair pair, double drop_height_m, const DatasetConditions& conditions,
                        const VirtualTestOptions& options = {});

// Bounce train (docs/calibration.md "Bounce trains"): the
// sphere leaves the plate upwards with the speed u_1 whose flight lasts the
// trial's first interval (minus the contact duration of the next impact, the
// first impact's own contact being unseen), with the same air physics as the
// run (options.air: drag on the standard curve and buoyancy, integrated by
// RK4; without air the flight is ballistic, 2 u / g). Each later impact is a
// DEM simulation of the sphere meeting the plate at the arriving speed (the
// set's contact law and stiffness, gravity); the next flight starts from the
// sphere's state after separation. Interval n = (contact start n to
// separation) + flight n. Returns n_intervals intervals (s): element 0 is
// first_interval_s, element k the predicted interval k after it.
std::vector<double> SimulateBounceTrain(const ParameterSet& set, Pair pair, double first_interval_s, int n_intervals,
                                        const DatasetConditions& conditions, const VirtualTestOptions& options = {});

// Flight of the sphere from height z0_m >= 0 (bottom above the plate) with
// upward speed v0_m_s > 0 until it meets the plate: time (s) and impact
// speed (m/s, > 0). Air as in the virtual tests when options.air.
struct Flight {
  double time_s = 0, impact_speed_m_s = 0;
};
Flight SimulateFlight(double z0_m, double v0_m_s, double particle_diameter_m, double particle_density_kg_m3,
                      const DatasetConditions& conditions, const VirtualTestOptions& options);

// Inclined plane: a test body of body_spheres spheres glued flat on a square
// grid (4: a 2x2 square, the assumed "four glued spheres") with
// added_mass_kg spread evenly over the spheres (centre of mass unchanged,
// inertia scaled with the mass), resting on a plate that tilts from
// horizontal about a horizontal axis at tilt_rate_deg_per_s. Returns the
// plate angle (deg) at slide onset.
double SimulateInclinedPlane(const ParameterSet& set, Pair pair, int body_spheres, double added_mass_kg,
                             double tilt_rate_deg_per_s, const DatasetConditions& conditions,
                             const VirtualTestOptions& options = {});

// ASTM G194 launch ramp: sphere released at rest on a ramp of ramp_angle_deg
// (flat, or V-groove of the dataset's half angle; ramp and plate of the
// pair's material) with its centre release_height_m above its rest height on
// the horizontal plate; returns the distance (m) from the joint (x = 0) to
// the rest position of its contact point on the plate.
double SimulateLaunchRamp(const ParameterSet& set, Pair pair, double ramp_angle_deg, double release_height_m,
                          const DatasetConditions& conditions, const VirtualTestOptions& options = {});

// The row's prediction (rebound height m, slide angle deg, rolling distance m;
// bounce train: interval s, the chain from its trial's first interval).
double SimulateRow(const Dataset& dataset, std::size_t row, const ParameterSet& set,
                   const VirtualTestOptions& options = {});
Pair RowPair(const Dataset& dataset, std::size_t row);
// The coefficient a test measures in a set (its name: FittedCoefficientName, dataset.hpp).
double& CoefficientOf(ParameterSet& set, Pair pair, BenchTest test);
double CoefficientOf(const ParameterSet& set, Pair pair, BenchTest test);
double RowMeasured(const Dataset& dataset, std::size_t row);  // NaN when absent
std::size_t RowSourceLine(const Dataset& dataset, std::size_t row);  // line in the CSV (0: built in code)

// Closed-form estimates of one row (no simulation): e = sqrt(h/H),
// mu_s = tan(theta), mu_r = h/d; bounce train e = (T_n / T_1)^(1/(n-1))
// (ballistic flights, T proportional to the launch speed).
double ClosedFormRowEstimate(const Dataset& dataset, std::size_t row);
// The closed-form model's value of a row at coefficient c: e^2 H, atan(mu_s)
// (deg), h / mu_r, bounce train T_1 e^(n-1). Used as the fixed residual scale.
double ClosedFormRowPrediction(const Dataset& dataset, std::size_t row, double coefficient);

}  // namespace demcal::calib
