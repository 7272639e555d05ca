// Synthetic bench datasets (`demcal synth`): covariates drawn over realistic
// ranges, the observable from the DEM virtual test at the truth values of a
// parameter set, multiplied by (1 + noise_rel x N(0, 1)). The header comments
// record the command line, the truth values, the seeds and the noise.
//
// Covariate ranges (uniform): free fall drop height 0.05-1.0 m; inclined
// plane 4-sphere body, added mass 0-20 g, tilt rate 0.5-5 deg/s; launch ramp
// angle 10-40 deg, release height 5-60 mm but at most 90 % of the ramp's
// vertical rise (ramp length x sin(angle)).
#pragma once
#include <map>
#include <string>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {

// Hidden effects the synthetic "truth" may contain that the baseline model
// lacks: "none", every mechanism ID of the catalog (mechanisms.hpp; the truth
// is simulated with the mechanism applied), "restitution_drift" (outside the
// catalog: the free-fall restitution drifts linearly with trial order, from
// e (1 - s/2) at the first trial to e (1 + s/2) at the last, s = 0.06 x
// effect_size), and two joined by '+' (e.g.
// "air_drag+velocity_dependent_restitution").
const std::vector<std::string>& HiddenEffectNames();
// The out-of-catalog drift of each test (the measured coefficient drifts
// linearly with trial order, like restitution_drift): restitution_drift,
// friction_drift (inclined plane, static friction), rolling_friction_drift
// (launch ramp, rolling friction).
std::string DriftEffect(BenchTest test);
// Parses and checks hidden_effect for a test; false with a message naming the
// value and the valid names.
bool ParseHiddenEffect(const std::string& text, BenchTest test, std::vector<std::string>* ids, std::string* error);
inline constexpr double kDefaultRestitutionDrift = 0.06;

struct SynthOptions {
  BenchTest test = BenchTest::kFreeFall;
  int trials = 50;                          // per pair
  std::vector<Pair> pairs{Pair::kPp, Pair::kPw};
  unsigned long seed = 1;                   // noise (and design unless design_seed is set)
  long design_seed = -1;                    // >= 0: covariates from this seed instead
  double noise_rel = 0.03;                  // relative standard deviation of the observable noise
  std::string hidden_effect = "none";
  // Scales the default size of each hidden effect's parameters (the
  // catalog's synth_default, about 3x a 2 % noise at the top of the
  // laboratory range; air_drag: the drag multiplier). Mechanisms without a
  // free parameter (velocity_dependent_restitution) have the size the
  // physics gives and ignore it.
  double effect_size = 1.0;
  // Explicit values (mechanism parameter name -> value; also
  // "air_drag_multiplier", "restitution_drift") override the defaults.
  std::map<std::string, double> effect_parameters;
  VirtualTestOptions virtual_options;
  // Free fall in the bounce-train form (docs/calibration.md): per trial a first
  // interval drawn uniformly in [first_interval_min_s, first_interval_max_s]
  // (the initial state), then bounces 2..bounces predicted by the chain; the
  // noise (noise_rel x interval) is on every interval, the first included.
  bool bounce_train = false;
  int bounces = 8;
  double first_interval_min_s = 0.35, first_interval_max_s = 0.80;
  // Launch ramp release heights (angles uniform in 10-40 deg either way):
  // kUniform, uniform in [5 mm, top]; kEnds, each run at 5 mm or at the top
  // (probability 1/2 each), top = min(60 mm, 0.9 x ramp length x sin angle).
  // kEnds spreads the launch speeds sqrt(10/7 g h) as widely as the ramp
  // allows (the standard deviation of sqrt(h) about 1.8x the uniform
  // design's), which a speed-dependent loss (viscous rolling resistance,
  // model B) needs to be told from a higher constant rolling friction
  // (docs/diagnosis.md). Both draw one number per run, so a design seed gives
  // the same angles in both.
  enum class RampHeights { kUniform, kEnds };
  RampHeights ramp_heights = RampHeights::kUniform;
  bool IsValid(std::string* error) const;   // names the field, value and rule
};

// Rows with covariates only (no measurement).
Dataset SynthesizeDesign(const SynthOptions& options, const DatasetConditions& conditions);
// Design, DEM predictions at `truth`, noise; comments record command_line and truth.
Dataset SynthesizeDataset(const ParameterSet& truth, const SynthOptions& options,
                          const DatasetConditions& conditions, const std::string& command_line);

}  // namespace demcal::calib
