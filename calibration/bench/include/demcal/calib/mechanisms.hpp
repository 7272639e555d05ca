// The mechanism catalog of the discrepancy diagnosis (design.md section 6
// for the IDs). Each mechanism is a real extension of the DEM
// bench-test simulation or of the test set-up (never a curve fit on the
// residuals): applying it changes the ParameterSet's contact law or the
// VirtualTestOptions the virtual test runs with, so a mechanism found here
// is usable in every later simulation that reads the same set (for example
// velocity_dependent_restitution = normal_model hertz_kuwabara_kono in the
// spouted bed). docs/diagnosis.md gives the physics and references.
//
//   free_fall      air_drag                        air on (dataset's density, viscosity), no free parameter
//                  velocity_dependent_restitution  normal model hertz_kuwabara_kono; the fitted restitution
//                                                  holds at contact.kk_reference_speed_m_s; no free parameter
//   inclined_plane load_dependent_friction         mu_s = mu_0 (F_n / F_ref)^(-n); free: load_friction_exponent
//                  tilt_rate_lag                   recorded = onset + rate x tau; free: tilt_reaction_time_s
//   launch_ramp    air_drag                        as in free fall
//                  viscous_rolling_resistance      rolling model B (A + viscous); free: viscous_rolling_coefficient (s/m)
//                  ramp_transition_loss            joint loses k (1 - cos angle) of the kinetic energy;
//                                                  free: ramp_transition_loss_k
//
// Adding a mechanism: one enumerator in MechanismId (and its name in
// ToString) and one catalog row in mechanisms.cpp, which carries everything
// else: its `apply` hook (how it extends the simulated model), its
// `surrogate` hooks (the diagnosis surrogate's closed-form correction and
// per-row DEM calibration, when it has free parameters), the next step of a
// fit pinned at a bound, and the experiments that tell it apart from earlier
// rows. The physics goes into virtual_tests.cpp when it is not a
// contact-law option (docs/code_map.md).
#pragma once
#include <cstddef>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {

struct MechanismParameter {
  std::string name;      // key in the fitted parameters and in ParameterSet::mechanisms
  std::string unit;
  double start = 0;      // starting value of a fit
  double lower = 0, upper = 0;
  double synth_default = 0;  // default hidden-effect size of demcal synth (about 3x a 2 % noise at the top of the range)
  std::string meaning;
};

// The mechanisms, in catalog order.
enum class MechanismId {
  kAirDrag,
  kVelocityDependentRestitution,
  kRestitutionPowerLaw,
  kLoadDependentFriction,
  kTiltRateLag,
  kViscousRollingResistance,
  kRampTransitionLoss,
};
std::string_view ToString(MechanismId id);                         // "air_drag", ...
std::optional<MechanismId> TryParseMechanismId(std::string_view text);  // nullopt when unknown

struct Mechanism;
// Extends the simulated model with the mechanism: changes `set` and/or
// `options` for the parameter values `params` (missing: the start values).
using MechanismApply = void (*)(const Mechanism& mechanism, const std::map<std::string, double>& params,
                                ParameterSet* set, VirtualTestOptions* options);

// One row of a diagnosis surrogate as a surrogate hook sees it
// (DiagnosisSurrogate, calibration/diagnosis).
struct SurrogateRow {
  const Dataset& design;
  std::size_t row;
  const ParameterSet& base;  // the surrogate's base set
  double gravity_m_s2;
  double calibration;  // this mechanism's per-row DEM calibration factor (1: none, or its run failed)
};
// How the diagnosis surrogate applies a mechanism that is not a DEM variant:
// on top of the baseline's DEM table of the row, as the virtual test applies
// it (docs/diagnosis.md, "Cost: surrogates built from DEM runs"). Parameters
// missing from `params` count as 0 (the mechanism off).
struct SurrogateHooks {
  // The table is read at coefficient(row, params, c) instead of the trial
  // coefficient c (a mechanism that changes the effective coefficient).
  double (*coefficient)(const SurrogateRow& row, const std::map<std::string, double>& params, double c) = nullptr;
  // The table's observable `obs` at coefficient c becomes observable(...);
  // the hooks of a model run in increasing `order` (then catalog order).
  double (*observable)(const SurrogateRow& row, const std::map<std::string, double>& params, double c,
                       double obs) = nullptr;
  int order = 0;
  // Per-row DEM calibration (none when `calibrate` is null): one DEM run per
  // row at the table's centre with the mechanism's parameter
  // `calibration_parameter` at `calibration_value`; `calibrate` turns the
  // baseline's and that run's observable into the row's factor
  // (SurrogateRow::calibration; nullopt: keep 1).
  const char* calibration_parameter = nullptr;
  double calibration_value = 0;
  std::optional<double> (*calibrate)(const SurrogateRow& row, double calibration_value, double centre,
                                     double baseline_obs, double dem_obs) = nullptr;
};

struct Mechanism {
  MechanismId kind;
  std::vector<BenchTest> tests;
  std::string physics;     // one paragraph
  std::string reference;   // literature
  std::vector<MechanismParameter> parameters;  // free parameters (empty: none beyond the physics)
  MechanismApply apply = nullptr;
  // No free parameter: the diagnosis surrogate tabulates the DEM with the
  // mechanism switched on (a variant of the baseline) instead of correcting it.
  bool dem_variant = false;
  SurrogateHooks surrogate;  // with free parameters: the surrogate's correction
  // Next step of a `pinned_at_bound` finding (empty: the diagnosis's generic text).
  std::string pinned_next_step;
  // Experiments that tell this mechanism apart from an earlier catalog row
  // (the diagnosis's `next_experiment` of an ambiguous pair).
  std::vector<std::pair<MechanismId, std::string>> tell_apart;
  std::string id;  // ToString(kind), filled by the catalog
  bool Applies(BenchTest test) const;
  // The value of parameter `p` in `params`, else its start value.
  double Value(const MechanismParameter& p, const std::map<std::string, double>& params) const;
};

// All mechanisms, in catalog order.
const std::vector<Mechanism>& MechanismCatalog();
// Those that apply to a test, in catalog order.
std::vector<const Mechanism*> MechanismsFor(BenchTest test);
// nullptr when unknown.
const Mechanism* FindMechanism(const std::string& id);
// Throws InputError (key 'mechanism') naming the valid IDs for the test.
const Mechanism& RequireMechanism(const std::string& id, BenchTest test);
// The experiment that tells mechanisms `a` and `b` apart (either row's
// `tell_apart`); empty when neither row has one.
std::string TellApartExperiment(const std::string& a, const std::string& b);

// Values of the free parameters of `ids` in `params` (missing: start values).
// Extends `set` and `options` with the mechanisms: the result simulates the
// extended model. Unknown IDs or a mechanism that does not apply to `test`
// throw InputError.
void ApplyMechanisms(BenchTest test, const std::vector<std::string>& ids, const std::map<std::string, double>& params,
                     ParameterSet* set, VirtualTestOptions* options);

// "a+b" -> {"a", "b"}; "none" or "" -> {}.
std::vector<std::string> SplitMechanismList(const std::string& text);
std::string JoinMechanismList(const std::vector<std::string>& ids);  // {} -> "baseline"

}  // namespace demcal::calib
