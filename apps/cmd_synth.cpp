// demcal synth: synthetic bench data from a parameter set (truth), with noise.
#include <iostream>
#include <map>
#include <sstream>

#include "command.hpp"
#include "demcal/calib/dataset.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/synth.hpp"

namespace demcal::app {

namespace {
struct SynthArgs {
  std::string test, params, out, pair = "both", hidden = "none";
  unsigned long seed = 1;
  long design_seed = -1;
  double noise_rel = 0.03, effect_size = 1.0;
  std::vector<std::string> effect_params;
  int trials = 50, bounces = 8;
  bool air = false;
  std::string form = "drop_height";
  std::string ramp_heights = "uniform";
};

void AddSynthOptions(CLI::App* sub, SynthArgs* a) {
  sub->add_option("--test", a->test, "free_fall | inclined_plane | launch_ramp")->required();
  sub->add_option("--params", a->params, "parameter set (TOML) with the truth values")->required();
  sub->add_option("--out", a->out, "output CSV file (or folder)")->required();
  sub->add_option("--seed", a->seed, "random seed (noise and covariates)");
  sub->add_option("--design-seed", a->design_seed, "seed for the covariates only (default: --seed)");
  sub->add_option("--noise-rel", a->noise_rel, "relative standard deviation of the noise on the observable (default 0.03)");
  sub->add_option("--trials", a->trials, "trials per pair (default 50)");
  sub->add_option("--pair", a->pair, "pp | pw | both (default both)");
  sub->add_option("--hidden-effect", a->hidden,
                  "effect in the truth the baseline lacks: none | a mechanism ID of the test (air_drag, "
                  "velocity_dependent_restitution, load_dependent_friction, tilt_rate_lag, viscous_rolling_resistance, "
                  "ramp_transition_loss) | restitution_drift / friction_drift / rolling_friction_drift (the measured coefficient drifts with trial order; outside the catalog) | two joined by '+'");
  sub->add_option("--effect-size", a->effect_size,
                  "scale of the hidden effect's default parameters (1: about 3x a 2 % noise at the top of the range)");
  sub->add_option("--effect-param", a->effect_params,
                  "explicit effect parameter NAME=VALUE (e.g. tilt_reaction_time_s=0.3, air_drag_multiplier=0.5); repeatable");
  sub->add_flag("--air", a->air, "simulate the truth with ambient air drag and buoyancy");
  sub->add_option("--form", a->form,
                  "free fall only: drop_height (pair,drop_height_m,rebound_height_m) | bounce_train "
                  "(pair,bounce,interval_s,trial; first interval 0.35-0.80 s)");
  sub->add_option("--bounces", a->bounces, "intervals per trial of a bounce train (default 8)");
  sub->add_option("--ramp-heights", a->ramp_heights,
                  "launch ramp only: uniform (release heights uniform in 5 mm - top, the default) | ends (each run at "
                  "5 mm or at the top: the widest spread of launch speeds, for a speed-dependent rolling loss)");
}

// NAME=NUMBER pairs of --effect-param.
std::map<std::string, double> ParseEffectParams(const std::vector<std::string>& pairs) {
  std::map<std::string, double> out;
  for (const std::string& kv : pairs) {
    const auto eq = kv.find('=');
    double v = 0;
    try {
      if (eq == std::string::npos) throw std::invalid_argument("no '='");
      v = std::stod(kv.substr(eq + 1));
    } catch (const std::exception&) {
      throw InputError::Key("", 0, "effect-param", "\"" + kv + "\"", "must be NAME=NUMBER");
    }
    out[kv.substr(0, eq)] = v;
  }
  return out;
}

std::vector<calib::Pair> ParsePairChoice(const std::string& text) {
  if (text == "pp") return {calib::Pair::kPp};
  if (text == "pw") return {calib::Pair::kPw};
  if (text == "both") return {calib::Pair::kPp, calib::Pair::kPw};
  throw InputError::Key("", 0, "pair", "\"" + text + "\"", "must be pp, pw or both");
}

calib::SynthOptions MakeSynthOptions(const SynthArgs& a) {
  calib::SynthOptions o;
  o.test = calib::ParseBenchTest(a.test);
  o.trials = a.trials;
  o.seed = a.seed;
  o.design_seed = a.design_seed;
  o.noise_rel = a.noise_rel;
  o.hidden_effect = a.hidden;
  o.effect_size = a.effect_size;
  o.effect_parameters = ParseEffectParams(a.effect_params);
  o.virtual_options.air = a.air;
  if (a.form == "bounce_train") {
    o.bounce_train = true;
    o.bounces = a.bounces;
  } else if (a.form != "drop_height") {
    throw InputError::Key("", 0, "form", "\"" + a.form + "\"", "must be drop_height or bounce_train");
  }
  if (a.ramp_heights == "ends") {
    o.ramp_heights = calib::SynthOptions::RampHeights::kEnds;
  } else if (a.ramp_heights != "uniform") {
    throw InputError::Key("", 0, "ramp-heights", "\"" + a.ramp_heights + "\"", "must be uniform or ends");
  }
  if (a.pair != "both") o.pairs = ParsePairChoice(a.pair);
  std::string err;
  if (!o.IsValid(&err)) throw InputError::Key("", 0, "synth", "", err);
  return o;
}

// The command that made the file (written into its header comments).
std::string CommandLine(const SynthArgs& a, bool bounce_train) {
  std::ostringstream cmd;
  cmd << "demcal synth --test " << a.test << " --params " << a.params << " --out " << a.out << " --seed " << a.seed;
  if (a.design_seed >= 0) cmd << " --design-seed " << a.design_seed;
  cmd << " --noise-rel " << a.noise_rel << " --trials " << a.trials << " --pair " << a.pair << " --hidden-effect "
      << a.hidden << " --effect-size " << a.effect_size << (a.air ? " --air" : "");
  if (bounce_train) cmd << " --form bounce_train --bounces " << a.bounces;
  if (a.ramp_heights != "uniform") cmd << " --ramp-heights " << a.ramp_heights;
  for (const auto& kv : a.effect_params) cmd << " --effect-param " << kv;
  return cmd.str();
}

int RunSynth(const Common& common, const SynthArgs& a) {
  using namespace demcal::calib;
  const BenchTest test = ParseBenchTest(a.test);
  const ParameterSet truth = LoadParameterSet(a.params);
  const SynthOptions o = MakeSynthOptions(a);
  std::vector<std::string> defaulted;
  const DatasetConditions cond = DefaultConditions(test, DefaultReferenceCase(), &defaulted);
  const std::string cmd = CommandLine(a, o.bounce_train);
  Dataset d = SynthesizeDataset(truth, o, cond, cmd);
  d.comments.push_back(" conditions: reference-case defaults (no sidecar); see experiments_data/reference_case.toml");
  const std::string path = WriteDatasetCsv(d, a.out);
  std::cerr << "demcal synth: wrote " << d.RowCount() << " rows of " << ToString(test) << " to " << path << "\n";
  nlohmann::json truth_j;
  for (Pair p : o.pairs) {
    const PairCoefficients& c = p == Pair::kPp ? truth.pp : truth.pw;
    truth_j[std::string(ToString(p))] = {{"restitution", c.restitution},
                                         {"static_friction", c.static_friction},
                                         {"rolling_friction", c.rolling_friction}};
  }
  EmitJson(common, {{"test", std::string(ToString(test))},
                    {"out", path},
                    {"rows", d.RowCount()},
                    {"params", a.params},
                    {"truth", truth_j},
                    {"seed", a.seed},
                    {"noise_rel", a.noise_rel},
                    {"hidden_effect", a.hidden},
                    {"effect_size", a.effect_size},
                    {"command", cmd}});
  return 0;
}
}  // namespace

void RegisterSynth(CLI::App& app, Common& common, Runner& runner) {
  auto a = std::make_shared<SynthArgs>();
  CLI::App* sub = app.add_subcommand("synth", "write a synthetic bench dataset (DEM virtual tests at the truth values + noise)");
  AddSynthOptions(sub, a.get());
  sub->callback([&runner, &common, a] { runner = [&common, a] { return RunSynth(common, *a); }; });
}

}  // namespace demcal::app
