// Diagnosis over 10 seeds per hidden effect (issue 4's acceptance tests).
// The truth of each hidden effect is simulated with the full DEM virtual test
// (demcal synth's SynthesizeDataset, noise 0) on a fixed laboratory design
// (pw pair, design seed 2025); each seed adds its own 2 % multiplicative
// Gaussian noise. The diagnosis, which is not told the effect, runs on a
// DiagnosisSurrogate built from DEM runs once per test (cached in the
// process). Results are appended to DEMCAL_BINARY_DIR/diagnosis_confusion.csv
// for scripts/diagnosis_confusion.sh.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <random>

#include "bench_fixtures.hpp"
#include "demcal/calib/diagnosis.hpp"
#include "demcal/calib/synth.hpp"

namespace demcal::calib {
namespace {

using test::Conditions;
using test::kSets;
using test::Measured;

constexpr double kNoise = 0.02;
constexpr int kSeeds = 10;

int Rows(BenchTest t) { return t == BenchTest::free_fall ? 36 : 80; }

// Truth: measured.toml; free fall with pw restitution 0.90 at 1 m/s (a hard
// polymer), so that Kuwabara-Kono's fall of e over 1-4.4 m/s is about 3-4x
// the 2 % noise at the top drop height.
ParameterSet Truth(BenchTest t) {
  ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  if (t == BenchTest::free_fall) s.pw.restitution = 0.90;
  return s;
}

struct TestBench {
  Dataset design;
  ParameterSet truth;
  std::unique_ptr<DiagnosisSurrogate> surrogate;
  double seconds = 0;
};

TestBench& Bench(BenchTest t) {
  static std::map<BenchTest, std::unique_ptr<TestBench>> cache;
  auto& b = cache[t];
  if (!b) {
    b = std::make_unique<TestBench>();
    SynthOptions so;
    so.test = t;
    so.trials = Rows(t);
    so.pairs = {Pair::pw};
    so.design_seed = 2025;
    b->truth = Truth(t);
    b->design = SynthesizeDesign(so, Conditions());
    DiagnosisSurrogateOptions o;
    b->surrogate = std::make_unique<DiagnosisSurrogate>(b->design, b->truth, o);
    std::printf("[diagnosis] %s surrogate: %d DEM runs, %.1f s\n", std::string(ToString(t)).c_str(),
                b->surrogate->simulations(), b->surrogate->build_time_s());
  }
  return *b;
}

// Noiseless truth of a hidden effect from the full DEM.
std::vector<double> TruthValues(BenchTest t, const std::string& effect) {
  TestBench& b = Bench(t);
  SynthOptions so;
  so.test = t;
  so.trials = Rows(t);
  so.pairs = {Pair::pw};
  so.design_seed = 2025;
  so.noise_rel = 0;
  so.hidden_effect = effect;
  const auto t0 = std::chrono::steady_clock::now();
  Dataset d = SynthesizeDataset(b.truth, so, Conditions(), "test");
  std::vector<double> v;
  for (std::size_t i = 0; i < d.RowCount(); ++i) v.push_back(RowMeasured(d, i));
  // Effect at the top of the range against the no-effect truth, in noise units.
  const ExtendedPredictor base = b.surrogate->Predictor();
  double top = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const double b0 = base(b.design, i, b.truth, {}, {});
    top = std::max(top, std::abs(v[i] / b0 - 1));
  }
  std::printf("[diagnosis] %s truth '%s': %.1f s of DEM; largest effect %.1f %% = %.1f x the noise\n",
              std::string(ToString(t)).c_str(), effect.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 100 * top, top / kNoise);
  return v;
}

Dataset Noisy(const Dataset& design, const std::vector<double>& truth, unsigned seed) {
  Dataset d = design;
  std::mt19937_64 rng(seed * 7919 + 17);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (std::size_t i = 0; i < truth.size(); ++i) {
    const double v = truth[i] * (1.0 + kNoise * normal(rng));
    if (d.test == BenchTest::free_fall) d.free_fall[i].rebound_height_m = std::min(v, d.free_fall[i].drop_height_m);
    if (d.test == BenchTest::inclined_plane) d.inclined_plane[i].slide_angle_deg = v;
    if (d.test == BenchTest::launch_ramp) d.launch_ramp[i].rolling_distance_m = v;
  }
  d.has_measured = true;
  d.csv_path = "synthetic";
  return d;
}

double Tolerance(BenchTest t, double truth) {
  switch (t) {
    case BenchTest::free_fall: return 0.005;
    case BenchTest::inclined_plane: return 0.01;
    default: return 0.03 * truth;
  }
}

struct Tally {
  int correct = 0, heldout_better = 0, within_tolerance = 0;  // the last two among the correct seeds
  std::map<std::string, int> named;
};

// The fits start where `demcal diagnose` starts them (apps/cmd_diagnose.cpp):
// at the closed-form estimate corrected by the baseline's known bias (free
// fall none, inclined plane / 1.026, launch ramp / 1.35), not at the truth.
ParameterSet CliStart(BenchTest t, const Dataset& d, const ParameterSet& truth) {
  ParameterSet s = truth;
  const double cf = ClosedFormEstimates(d).at(Pair::pw);
  CoefficientOf(s, Pair::pw, t) = t == BenchTest::free_fall ? cf : t == BenchTest::inclined_plane ? cf / 1.026 : cf / 1.35;
  return s;
}

// Runs 10 seeds; `accept(cause, diagnosis)` says whether a seed is correct.
Tally RunSeeds(BenchTest t, const std::string& effect,
               const std::function<bool(const Diagnosis&)>& accept, bool check_extension) {
  TestBench& b = Bench(t);
  const std::vector<double> truth =
      effect == "none" ? [&] {
        std::vector<double> v;
        const ExtendedPredictor base = b.surrogate->Predictor();  // the table's centre node = the DEM at the truth
        for (std::size_t i = 0; i < b.design.RowCount(); ++i) v.push_back(base(b.design, i, b.truth, {}, {}));
        return v;
      }()
                       : TruthValues(t, effect);
  Tally tally;
  const auto t0 = std::chrono::steady_clock::now();
  std::ofstream csv(std::string(DEMCAL_BINARY_DIR) + "/diagnosis_confusion.csv", std::ios::app);
  const double c_truth = CoefficientOf(b.truth, Pair::pw, t);
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Dataset d = Noisy(b.design, truth, seed);
    const Diagnosis dg = Diagnose(d, CliStart(t, d, b.truth), b.surrogate->Predictor());
    tally.named[dg.cause]++;
    const bool ok = accept(dg);
    tally.correct += ok;
    if (dg.extended && ok) {
      tally.heldout_better += dg.extended->heldout_relative_rmse < dg.baseline.heldout_relative_rmse;
      tally.within_tolerance += std::abs(dg.extended->coefficient.at(Pair::pw) - c_truth) <= Tolerance(t, c_truth);
    }
    csv << ToString(t) << "," << effect << "," << seed << "," << dg.cause << ","
        << (dg.ambiguous_with.empty() ? "" : dg.ambiguous_with.front()) << "," << dg.baseline.coefficient.at(Pair::pw)
        << "," << (dg.extended ? dg.extended->coefficient.at(Pair::pw) : NAN) << ","
        << (dg.extended ? dg.extended->heldout_relative_rmse / dg.baseline.heldout_relative_rmse : NAN) << ","
        << (dg.extended ? dg.extended->bic - dg.baseline.bic : NAN) << "\n";
    if (seed <= 2 || !ok) {
      std::printf("[diagnosis] %s '%s' seed %d: cause %s (baseline %s = %.4f, relRMSE %.4f; structured %d)", 
                  std::string(ToString(t)).c_str(), effect.c_str(), seed, dg.cause.c_str(),
                  std::string(FittedCoefficientName(t)).c_str(), dg.baseline.coefficient.at(Pair::pw),
                  dg.baseline.relative_rmse, int(dg.baseline.structure.structured));
      for (const auto& c : dg.candidates)
        std::printf(" | %s dBIC %.1f ho %.3g%s", c.mechanism.c_str(), c.delta_bic, c.heldout_rmse,
                    c.removes_structure ? "" : " (struct)");
      if (dg.extended) std::printf(" | ext %s = %.4f", std::string(FittedCoefficientName(t)).c_str(), dg.extended->coefficient.at(Pair::pw));
      std::printf("\n");
    }
  }
  std::printf("[diagnosis] %s '%s': correct %d/%d; named:", std::string(ToString(t)).c_str(), effect.c_str(),
              tally.correct, kSeeds);
  for (const auto& [k, v] : tally.named) std::printf(" %s=%d", k.c_str(), v);
  std::printf("; held-out better %d, coefficient within tolerance %d (%.1f s)\n", tally.heldout_better,
              tally.within_tolerance, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  if (check_extension) {
    EXPECT_EQ(tally.heldout_better, tally.correct) << effect;
    EXPECT_EQ(tally.within_tolerance, tally.correct) << effect;
  }
  return tally;
}

bool Has(const std::vector<std::string>& v, const std::string& id) {
  return std::find(v.begin(), v.end(), id) != v.end();
}

auto Names(const std::string& id) {
  return [id](const Diagnosis& d) { return d.cause == id; };
}
auto NamesNone() {
  return [](const Diagnosis& d) { return d.cause == "none"; };
}

void ExpectMechanism(BenchTest t, const std::string& id) {
  const Tally r = RunSeeds(t, id, Names(id), true);
  EXPECT_GE(r.correct, 9) << id;
}

// One test per bench test: ctest runs each TEST in its own process, and the
// DEM surrogate of a bench test (40-100 s to build) is cached per process,
// so every scenario of one bench test shares one build. Each scenario's
// assertion names it.
TEST(DiagnosisSlow, FreeFallNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  EXPECT_GE(RunSeeds(BenchTest::free_fall, "none", NamesNone(), false).correct, 9) << "free fall, no effect";
  ExpectMechanism(BenchTest::free_fall, "air_drag");
  ExpectMechanism(BenchTest::free_fall, "velocity_dependent_restitution");
  // Two mechanisms at once: both names, and the coefficient within 0.005
  // (stated rate: >= 8 of 10 each; measured 9 and 9 on 2026-12-15).
  const Tally both = RunSeeds(BenchTest::free_fall, "air_drag+velocity_dependent_restitution", [](const Diagnosis& d) {
    return d.causes.size() == 2 && Has(d.causes, "air_drag") && Has(d.causes, "velocity_dependent_restitution");
  }, false);
  EXPECT_GE(both.correct, 8) << "free fall, two mechanisms at once";
  EXPECT_GE(both.within_tolerance, 8) << "free fall, two mechanisms: coefficient within tolerance";
  const Tally drift = RunSeeds(BenchTest::free_fall, "restitution_drift", [](const Diagnosis& d) {
    return d.cause == "unexplained" || (d.causes.empty() && !d.findings.empty());
  }, false);
  EXPECT_GE(drift.correct, 9) << "free fall, restitution drifting with trial order (outside the catalog)";
}

TEST(DiagnosisSlow, InclinedPlaneNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  EXPECT_GE(RunSeeds(BenchTest::inclined_plane, "none", NamesNone(), false).correct, 9) << "inclined plane, no effect";
  ExpectMechanism(BenchTest::inclined_plane, "load_dependent_friction");
  ExpectMechanism(BenchTest::inclined_plane, "tilt_rate_lag");
  // Outside the catalog: static friction drifting with trial order must come
  // out without a catalog cause (stated rate >= 9 of 10; the power sweep
  // measured 10/10 `unexplained` at 1, 2, 3 and 5 x noise).
  const Tally drift = RunSeeds(BenchTest::inclined_plane, "friction_drift", [](const Diagnosis& d) {
    return d.causes.empty();
  }, false);
  EXPECT_GE(drift.correct, 9) << "inclined plane, friction drifting with trial order (outside the catalog)";
}

TEST(DiagnosisSlow, LaunchRampNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  EXPECT_GE(RunSeeds(BenchTest::launch_ramp, "none", NamesNone(), false).correct, 9) << "launch ramp, no effect";
  ExpectMechanism(BenchTest::launch_ramp, "air_drag");
  ExpectMechanism(BenchTest::launch_ramp, "viscous_rolling_resistance");
  ExpectMechanism(BenchTest::launch_ramp, "ramp_transition_loss");
}

// Effect-size sweep for the power table of docs/diagnosis.md. Not part of
// the suite (DISABLED_: about 10 min on the shared 2-core machine); run with
//   test_calibration --gtest_also_run_disabled_tests --gtest_filter='*PowerSweep*'
// For each mechanism with a size, the parameter is scaled so that the
// effect at the top of the range (against the no-effect truth, as in
// TruthValues) is k = 1, 2, 3, 5 x the 2 % noise (linear scaling from the
// default's measured size; the measured k is printed), 10 seeds each;
// detection = the mechanism is among the named causes. Rows are printed as
// "POWER,test,mechanism,k_nominal,k_measured,detected,seeds,named causes" and appended to
// DEMCAL_BINARY_DIR/diagnosis_power.csv.
struct SweepItem {
  BenchTest test;
  std::string mechanism, parameter;
  double default_value;
};

std::pair<std::vector<double>, double> TruthWith(BenchTest t, const std::string& effect, const std::string& param,
                                                 double value) {
  TestBench& b = Bench(t);
  SynthOptions so;
  so.test = t;
  so.trials = Rows(t);
  so.pairs = {Pair::pw};
  so.design_seed = 2025;
  so.noise_rel = 0;
  so.hidden_effect = effect;
  so.effect_parameters[param] = value;
  Dataset d = SynthesizeDataset(b.truth, so, Conditions(), "power sweep");
  std::vector<double> v;
  const ExtendedPredictor base = b.surrogate->Predictor();
  double top = 0;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    v.push_back(RowMeasured(d, i));
    top = std::max(top, std::abs(v.back() / base(b.design, i, b.truth, {}, {}) - 1));
  }
  return {v, top / kNoise};
}

TEST(DiagnosisSlow, DISABLED_PowerSweep) {
  const std::vector<SweepItem> items{
      // air_drag has no free size (the air's own properties): not swept.
      {BenchTest::free_fall, "restitution_power_law", kMechRestitutionExponent, 0.4},
      // outside the catalog: detection = no catalog cause named (unexplained or a finding only)
      {BenchTest::free_fall, "restitution_drift", "restitution_drift", kDefaultRestitutionDrift},
      {BenchTest::inclined_plane, "load_dependent_friction", kMechLoadFrictionExponent, 0.03},
      {BenchTest::inclined_plane, "tilt_rate_lag", kMechTiltReactionTime, 0.25},
      {BenchTest::inclined_plane, "friction_drift", "friction_drift", kDefaultRestitutionDrift},
      {BenchTest::launch_ramp, "viscous_rolling_resistance", "viscous_rolling_coefficient", 0.003},
      {BenchTest::launch_ramp, "ramp_transition_loss", kMechRampTransitionLoss, 0.25},
      {BenchTest::launch_ramp, "rolling_friction_drift", "rolling_friction_drift", kDefaultRestitutionDrift},
  };
  std::ofstream csv(std::string(DEMCAL_BINARY_DIR) + "/diagnosis_power.csv", std::ios::app);
  const char* only = std::getenv("DEMCAL_POWER_TEST");  // e.g. "free_fall,launch_ramp": sweep those tests only
  for (const SweepItem& it : items) {
    if (only && *only && std::string(only).find(ToString(it.test)) == std::string::npos) continue;
    const char* mech = std::getenv("DEMCAL_POWER_MECH");  // substring of the mechanism IDs to sweep
    if (mech && *mech && it.mechanism.find(mech) == std::string::npos) continue;
    const double k_default = TruthWith(it.test, it.mechanism, it.parameter, it.default_value).second;
    for (double k : {1.0, 2.0, 3.0, 5.0}) {
      const auto [truth, k_measured] = TruthWith(it.test, it.mechanism, it.parameter, it.default_value * k / k_default);
      TestBench& b = Bench(it.test);
      int detected = 0;
      std::map<std::string, int> named;
      for (int seed = 1; seed <= kSeeds; ++seed) {
        const Dataset d = Noisy(b.design, truth, seed);
        const Diagnosis dg = Diagnose(d, CliStart(it.test, d, b.truth), b.surrogate->Predictor());
        detected += it.mechanism == DriftEffect(it.test)
                        ? dg.causes.empty()
                        : std::find(dg.causes.begin(), dg.causes.end(), it.mechanism) != dg.causes.end();
        named[dg.cause]++;
      }
      std::string tally;
      for (const auto& [c, n] : named) tally += (tally.empty() ? "" : " ") + c + "=" + std::to_string(n);
      std::printf("POWER,%s,%s,%.0f,%.2f,%d,%d,%s\n", std::string(ToString(it.test)).c_str(), it.mechanism.c_str(), k,
                  k_measured, detected, kSeeds, tally.c_str());
      std::fflush(stdout);
      csv << ToString(it.test) << "," << it.mechanism << "," << k << "," << k_measured << "," << detected << ","
          << kSeeds << "\n";
    }
  }
}

}  // namespace
}  // namespace demcal::calib
