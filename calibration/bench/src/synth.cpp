#include "demcal/calib/synth.hpp"

#include <algorithm>
#include <cmath>
#include <random>
#include <sstream>

#include "demcal/calib/mechanisms.hpp"
#include "demcal/dem/types.hpp"

namespace demcal::calib {

std::string DriftEffect(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return "restitution_drift";
    case BenchTest::kInclinedPlane: return "friction_drift";
    case BenchTest::kLaunchRamp:
    default: return "rolling_friction_drift";
  }
}

const std::vector<std::string>& HiddenEffectNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n{"none"};
    for (const Mechanism& m : MechanismCatalog()) n.push_back(m.id);
    n.push_back("restitution_drift");
    n.push_back("friction_drift");
    n.push_back("rolling_friction_drift");
    return n;
  }();
  return names;
}

bool ParseHiddenEffect(const std::string& text, BenchTest test, std::vector<std::string>* ids, std::string* error) {
  ids->clear();
  for (const std::string& id : SplitMechanismList(text)) {
    const Mechanism* m = FindMechanism(id);
    const bool ok = (id == DriftEffect(test)) || (m != nullptr && m->Applies(test));
    if (!ok || std::find(ids->begin(), ids->end(), id) != ids->end()) {
      std::string list = "none";
      for (const Mechanism* k : MechanismsFor(test)) list += ", " + k->id;
      list += ", " + DriftEffect(test);
      if (error)
        *error = "hidden_effect = \"" + text + "\": '" + id + "' is not a hidden effect of the " +
                 std::string(ToString(test)) + " test (valid: " + list + ", or two joined by '+')";
      return false;
    }
    ids->push_back(id);
  }
  if (ids->size() > 2) {
    if (error) *error = "hidden_effect = \"" + text + "\": at most two effects";
    return false;
  }
  return true;
}

namespace {
// Effect parameters of the hidden effects (defaults x effect_size, overridden by effect_parameters).
std::map<std::string, double> EffectParameters(const SynthOptions& o, const std::vector<std::string>& ids) {
  std::map<std::string, double> p;
  for (const std::string& id : ids) {
    if (id == DriftEffect(o.test)) {
      p[id] = kDefaultRestitutionDrift * o.effect_size;
    } else if (id == "air_drag") {
      p["air_drag_multiplier"] = o.effect_size;
    } else {
      for (const MechanismParameter& mp : FindMechanism(id)->parameters) p[mp.name] = mp.synth_default * o.effect_size;
    }
  }
  for (const auto& [k, v] : o.effect_parameters)
    if (p.count(k)) p[k] = v;
  return p;
}
}  // namespace

bool SynthOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (trials < 1) {
    os << "trials = " << trials << ": must be >= 1";
  } else if (pairs.empty()) {
    os << "pairs: at least one pair";
  } else if (!(noise_rel >= 0 && noise_rel < 0.5)) {
    os << "noise_rel = " << noise_rel << ": must be in [0, 0.5)";
  } else if (std::vector<std::string> ids; !ParseHiddenEffect(hidden_effect, test, &ids, error)) {
    return false;
  } else if (!(effect_size >= 0)) {
    os << "effect_size = " << effect_size << ": must be >= 0";
  } else if (bounce_train && test != BenchTest::kFreeFall) {
    os << "bounce_train: only for the free_fall test";
  } else if (ramp_heights != RampHeights::kUniform && test != BenchTest::kLaunchRamp) {
    os << "ramp_heights: only for the launch_ramp test";
  } else if (bounce_train && bounces < 2) {
    os << "bounces = " << bounces << ": must be >= 2";
  } else if (bounce_train && !(first_interval_min_s > 0 && first_interval_max_s >= first_interval_min_s)) {
    os << "first_interval_min_s = " << first_interval_min_s << ", first_interval_max_s = " << first_interval_max_s
       << ": need 0 < min <= max";
  } else if (!virtual_options.IsValid(error)) {
    return false;
  } else {
    return true;
  }
  if (error) *error = os.str();
  return false;
}

Dataset SynthesizeDesign(const SynthOptions& o, const DatasetConditions& cond) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("synth options: " + err);
  std::mt19937_64 rng(o.design_seed >= 0 ? static_cast<unsigned long>(o.design_seed) : o.seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  auto uni = [&](double a, double b) { return a + (b - a) * u(rng); };
  Dataset d;
  d.test = o.test;
  d.conditions = cond;
  d.has_trial = true;
  d.has_measured = false;
  int trial = 1;
  for (Pair pair : o.pairs) {
    for (int k = 0; k < o.trials; ++k, ++trial) {
      switch (o.test) {
        case BenchTest::kFreeFall: {
          if (o.bounce_train) {
            d.bounce_train = true;
            const double t1 = uni(o.first_interval_min_s, o.first_interval_max_s);
            for (int b = 2; b <= o.bounces; ++b) {
              FreeFallRow r;
              r.pair = pair;
              r.bounce = b;
              r.first_bounce = 1;
              r.first_interval_s = t1;
              r.trial = trial;
              d.free_fall.push_back(r);
            }
            break;
          }
          FreeFallRow r;
          r.pair = pair;
          r.drop_height_m = uni(0.05, 1.0);
          r.trial = trial;
          d.free_fall.push_back(r);
          break;
        }
        case BenchTest::kInclinedPlane: {
          InclinedPlaneRow r;
          r.pair = pair;
          r.body_spheres = 4;
          r.added_mass_kg = uni(0.0, 0.020);
          r.tilt_rate_deg_per_s = uni(0.5, 5.0);
          r.trial = trial;
          d.inclined_plane.push_back(r);
          break;
        }
        case BenchTest::kLaunchRamp: {
          LaunchRampRow r;
          r.pair = pair;
          r.ramp_angle_deg = uni(10.0, 40.0);
          const double length = cond.ramp_length_m > 0 ? cond.ramp_length_m : 0.10;
          const double top = std::min(0.060, 0.9 * length * std::sin(r.ramp_angle_deg * dem::kPi / 180.0));
          r.release_height_m = o.ramp_heights == SynthOptions::RampHeights::kEnds
                                   ? (u(rng) < 0.5 ? 0.005 : std::max(top, 0.006))
                                   : uni(0.005, std::max(top, 0.006));
          r.trial = trial;
          d.launch_ramp.push_back(r);
          break;
        }
      }
    }
  }
  return d;
}

namespace {

// The observable of every row simulated at the truth (with the hidden
// mechanisms applied), the measured coefficient drifting with trial order
// when `drift` is not 0 (parallel over rows).
std::vector<double> SimulateTruth(const Dataset& d, const ParameterSet& sim_set, const VirtualTestOptions& sim_options,
                                  double drift) {
  const std::size_t n = d.RowCount();
  std::vector<double> value(n, 0.0);
  std::vector<std::string> errors(n);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < n; ++i) {
    try {
      ParameterSet row_set = sim_set;
      if (drift != 0.0) {
        // Trial order (trials are numbered in row order, 1..last).
        const int last = d.free_fall.empty() ? 1 : d.free_fall.back().trial.value_or(1);
        const double pos = d.bounce_train ? (last > 1 ? double(d.free_fall[i].trial.value_or(1) - 1) / (last - 1) : 0.5)
                                          : (n > 1 ? double(i) / double(n - 1) : 0.5);
        const double f = 1.0 + drift * (pos - 0.5);
        // The drifting coefficient is the one the test measures (restitution
        // capped at 1; static or rolling friction).
        for (Pair pr : {Pair::kPp, Pair::kPw}) {
          double& c = CoefficientOf(row_set, pr, d.test);
          c = d.test == BenchTest::kFreeFall ? std::min(1.0, c * f) : c * f;
        }
      }
      value[i] = SimulateRow(d, i, row_set, sim_options);
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!errors[i].empty()) throw dem::SimulationError("synth: row " + std::to_string(i + 1) + ": " + errors[i]);
  return value;
}

// The measured column: each value with multiplicative Gaussian noise, from
// its own stream so that a fixed design_seed keeps the covariates (bounce
// trains: the first interval measured once per trial, each interval's
// predecessor the measured one).
void AddMeasuredWithNoise(const SynthOptions& o, const std::vector<double>& value, Dataset& d) {
  const std::size_t n = d.RowCount();
  std::mt19937_64 rng(o.seed * 0x9E3779B97F4A7C15ull + 12345);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::map<int, double> first_noisy;  // bounce train: the measured first interval of each trial
  for (std::size_t i = 0; i < n; ++i) {
    if (d.bounce_train && !first_noisy.count(d.free_fall[i].trial.value_or(0)))
      first_noisy[d.free_fall[i].trial.value_or(0)] = d.free_fall[i].first_interval_s * (1.0 + o.noise_rel * normal(rng));
    double v = value[i] * (1.0 + o.noise_rel * normal(rng));
    switch (d.test) {
      case BenchTest::kFreeFall:
        if (d.bounce_train) {
          d.free_fall[i].interval_s = std::max(v, 1e-6);
          break;
        }
        d.free_fall[i].rebound_height_m = std::clamp(v, 1e-6, d.free_fall[i].drop_height_m);
        break;
      case BenchTest::kInclinedPlane: d.inclined_plane[i].slide_angle_deg = std::clamp(v, 1e-3, 89.9); break;
      case BenchTest::kLaunchRamp: d.launch_ramp[i].rolling_distance_m = std::max(v, 1e-6); break;
    }
  }
  if (d.bounce_train) {
    for (std::size_t i = 0; i < n; ++i) {
      FreeFallRow& r = d.free_fall[i];
      r.first_interval_s = first_noisy.at(r.trial.value_or(0));
      r.previous_interval_s = (i > 0 && r.bounce > r.first_bounce + 1) ? d.free_fall[i - 1].interval_s : r.first_interval_s;
    }
  }
  d.has_measured = true;
}

// The file's comment lines: what made it, the truth, the options and the hidden effect.
std::vector<std::string> SynthComments(const ParameterSet& truth, const SynthOptions& o, const Dataset& d,
                                       const std::map<std::string, double>& effect, double drift,
                                       const std::vector<std::string>& ids, const std::string& command_line) {
  std::ostringstream truth_line, opts;
  truth_line << " truth (parameter set '" << truth.name << "'):";
  for (Pair pair : o.pairs) {
    const PairCoefficients& c = pair == Pair::kPp ? truth.pp : truth.pw;
    truth_line << " " << ToString(pair) << ".restitution=" << c.restitution << " " << ToString(pair)
               << ".static_friction=" << c.static_friction << " " << ToString(pair)
               << ".rolling_friction=" << c.rolling_friction;
  }
  opts << " contact model " << truth.contact.normal_model << "+" << truth.contact.rolling_model
       << ", stiffness " << (truth.contact.normal_stiffness_n_m > 0 ? std::to_string(truth.contact.normal_stiffness_n_m) + " N/m"
                                                                     : "from young_modulus_pa = " + std::to_string(truth.contact.young_modulus_pa))
       << "; air " << (o.virtual_options.air ? "on" : "off") << "; noise_rel " << o.noise_rel << " (multiplicative Gaussian)"
       << "; seed " << o.seed << (o.design_seed >= 0 ? "; design_seed " + std::to_string(o.design_seed) : "")
       << "; hidden_effect " << o.hidden_effect;
  if (!effect.empty()) {
    opts << " (";
    bool first = true;
    for (const auto& [k, v] : effect) {
      opts << (first ? "" : ", ") << k << " = " << v;
      first = false;
    }
    opts << (drift != 0.0 ? "; " + std::string(FittedCoefficientName(o.test)) +
                                " x (1 + drift (i/(n-1) - 1/2)) over the trial order"
                          : std::string()) << ")";
    if (std::find(ids.begin(), ids.end(), "velocity_dependent_restitution") != ids.end())
      opts << "; normal model hertz_kuwabara_kono, restitution at " << truth.contact.kk_reference_speed_m_s << " m/s";
  }
  return {" Synthetic " + std::string(ToString(o.test)) + " data made by demcal synth (not measurements).",
          " command: " + command_line, truth_line.str(), opts.str(),
          " " + std::to_string(o.trials) + " trials per pair; observable from the DEM virtual test at the truth values" +
              (d.bounce_train ? " (bounce trains of " + std::to_string(o.bounces) +
                                    " intervals, the chain from the true first interval; noise on every interval)."
                              : ".")};
}

}  // namespace

Dataset SynthesizeDataset(const ParameterSet& truth, const SynthOptions& o, const DatasetConditions& cond,
                          const std::string& command_line) {
  Dataset d = SynthesizeDesign(o, cond);
  std::vector<std::string> ids;
  ParseHiddenEffect(o.hidden_effect, o.test, &ids, nullptr);
  const std::map<std::string, double> effect = EffectParameters(o, ids);
  std::vector<std::string> mech_ids;
  for (const auto& id : ids)
    if (id != DriftEffect(o.test)) mech_ids.push_back(id);
  ParameterSet sim_set = truth;
  VirtualTestOptions sim_options = o.virtual_options;
  ApplyMechanisms(o.test, mech_ids, effect, &sim_set, &sim_options);
  const std::string drift_id = DriftEffect(o.test);
  const double drift = effect.count(drift_id) ? effect.at(drift_id) : 0.0;
  const std::vector<double> value = SimulateTruth(d, sim_set, sim_options, drift);
  AddMeasuredWithNoise(o, value, d);
  d.comments = SynthComments(truth, o, d, effect, drift, ids, command_line);
  return d;
}

}  // namespace demcal::calib
