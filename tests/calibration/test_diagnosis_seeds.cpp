// Diagnosis over 10 seeds per hidden effect (issue 4's acceptance tests,
// made harder by issue 14).
// Designs: each bench test has a pool of 2x the rows of one laboratory
// design (pw pair, design seed 2025); every seed draws its own design, the
// test's row count drawn at random without replacement from the pool (its
// own seed), so that no rate rests on one design. The truth of each hidden
// effect is simulated on the whole pool with the full DEM virtual test
// (demcal synth's SynthesizeDataset, noise 0); each seed adds its own 2 %
// multiplicative Gaussian noise to its rows. The diagnosis, which is not
// told the effect, starts where `demcal diagnose` starts (the closed-form
// estimate) and runs on a DiagnosisSurrogate built from DEM runs once per
// test on the pool (per-row tables: a drawn design uses its rows' tables,
// which are DEM runs at those very rows, so the surrogate's accuracy is the
// same on every drawn design). Like the CLI, it checks a named cause with the
// full DEM on the held-out rows (DiagnoseOptions::dem_verifier) before
// naming it, on the drop and the incline; not on the launch ramp, where the
// CLI does not either by default (DemCheckByDefault, docs/diagnosis.md). Results are appended to DEMCAL_BINARY_DIR/diagnosis_confusion.csv
// for scripts/diagnosis_confusion.sh.
//
// Rates stated before the runs (k of 10 seeds; issue 14, "harder tests"):
//   free fall:      none >= 9; air drag >= 9; KK >= 9; air drag + KK both
//                   names >= 8 and the restitution within 0.005 >= 8;
//                   restitution drift (outside the catalog) no cause >= 9.
//   inclined plane: none >= 9; load-dependent friction (made per contact in
//                   dem_core, not by the diagnosis's body-level law) >= 8;
//                   tilt lag >= 9; load friction + tilt lag both names >= 7,
//                   mu_s within 0.01 and n and tau each within 3 of their
//                   standard errors in >= 7; friction drift no cause >= 9.
//   launch ramp:    none >= 9; air drag >= 9; viscous rolling >= 9; joint
//                   loss >= 8; rolling-friction drift (outside the catalog,
//                   default size) no cause >= 9; the near-clean drift (1x
//                   the noise, where the surrogate alone named viscous
//                   rolling 7 of 10) no cause >= 8.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <numeric>
#include <random>
#include <tuple>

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
int PoolRows(BenchTest t) { return 2 * Rows(t); }

// Truth: measured.toml; free fall with pw restitution 0.90 at 1 m/s (a hard
// polymer), so that Kuwabara-Kono's fall of e over 1-4.4 m/s is about 3-4x
// the 2 % noise at the top drop height.
ParameterSet Truth(BenchTest t) {
  ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  if (t == BenchTest::free_fall) s.pw.restitution = 0.90;
  return s;
}

struct TestBench {
  Dataset pool;
  ParameterSet truth;
  std::unique_ptr<DiagnosisSurrogate> surrogate;
};

SynthOptions PoolOptions(BenchTest t) {
  SynthOptions so;
  so.test = t;
  so.trials = PoolRows(t);
  so.pairs = {Pair::pw};
  so.design_seed = 2025;
  so.noise_rel = 0;
  // Inclined plane: load-dependent friction acts in each of the body's four
  // contacts in dem_core (the onset decided by the DEM from the contacts'
  // own loads), not through the diagnosis's body-level law.
  so.virtual_options.contact_level_load_friction = t == BenchTest::inclined_plane;
  return so;
}

TestBench& Bench(BenchTest t) {
  static std::map<BenchTest, std::unique_ptr<TestBench>> cache;
  auto& b = cache[t];
  if (!b) {
    b = std::make_unique<TestBench>();
    b->truth = Truth(t);
    b->pool = SynthesizeDesign(PoolOptions(t), Conditions());
    DiagnosisSurrogateOptions o;
    b->surrogate = std::make_unique<DiagnosisSurrogate>(b->pool, b->truth, o);
    std::printf("[diagnosis] %s surrogate on a pool of %zu rows: %d DEM runs, %.1f s\n",
                std::string(ToString(t)).c_str(), b->pool.RowCount(), b->surrogate->simulations(),
                b->surrogate->build_time_s());
    std::fflush(stdout);
  }
  return *b;
}

// A seed's design: Rows(t) pool rows drawn without replacement (in pool,
// i.e. trial, order).
std::vector<std::size_t> DrawDesign(BenchTest t, unsigned seed) {
  std::vector<std::size_t> idx(PoolRows(t));
  std::iota(idx.begin(), idx.end(), 0);
  std::mt19937_64 rng(seed * 104729 + 31);
  std::shuffle(idx.begin(), idx.end(), rng);
  idx.resize(Rows(t));
  std::sort(idx.begin(), idx.end());
  return idx;
}

// The surrogate's predictor on a drawn design: row i is pool row idx[i].
ExtendedPredictor OnDesign(const ExtendedPredictor& pool_predictor, const Dataset* pool,
                           const std::vector<std::size_t>& idx) {
  return [pool_predictor, pool, idx](const Dataset&, std::size_t i, const ParameterSet& s,
                                     const std::vector<std::string>& m, const std::map<std::string, double>& p) {
    return pool_predictor(*pool, idx[i], s, m, p);
  };
}

// Noiseless truth of a hidden effect on the pool from the full DEM, and the
// largest effect against the no-effect truth in noise units.
std::pair<std::vector<double>, double> TruthWith(BenchTest t, const std::string& effect,
                                                 const std::map<std::string, double>& params = {}) {
  // Cached per process: a truth asked twice (a default size, then scaled from it) is simulated once.
  static std::map<std::tuple<BenchTest, std::string, std::map<std::string, double>>,
                  std::pair<std::vector<double>, double>> cache;
  const auto key = std::make_tuple(t, effect, params);
  if (const auto it = cache.find(key); it != cache.end()) return it->second;
  TestBench& b = Bench(t);
  SynthOptions so = PoolOptions(t);
  so.hidden_effect = effect;
  so.effect_parameters = params;
  const auto t0 = std::chrono::steady_clock::now();
  Dataset d = SynthesizeDataset(b.truth, so, Conditions(), "test");
  std::vector<double> v;
  const ExtendedPredictor base = b.surrogate->Predictor();  // the table's centre node = the DEM at the truth
  double top = 0;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    v.push_back(RowMeasured(d, i));
    top = std::max(top, std::abs(v.back() / base(b.pool, i, b.truth, {}, {}) - 1));
  }
  std::printf("[diagnosis] %s truth '%s': %.1f s of DEM; largest effect %.1f %% = %.1f x the noise\n",
              std::string(ToString(t)).c_str(), effect.c_str(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), 100 * top, top / kNoise);
  std::fflush(stdout);
  return cache[key] = {v, top / kNoise};
}
std::vector<double> TruthValues(BenchTest t, const std::string& effect) { return TruthWith(t, effect).first; }

// A seed's dataset: its drawn rows of the pool, the truth times (1 + 2 % N(0, 1)).
Dataset Noisy(const Dataset& pool, const std::vector<std::size_t>& idx, const std::vector<double>& truth,
              unsigned seed) {
  Dataset d = pool;
  d.free_fall.clear();
  d.inclined_plane.clear();
  d.launch_ramp.clear();
  std::mt19937_64 rng(seed * 7919 + 17);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (std::size_t i : idx) {
    const double v = truth[i] * (1.0 + kNoise * normal(rng));
    if (d.test == BenchTest::free_fall) {
      d.free_fall.push_back(pool.free_fall[i]);
      d.free_fall.back().rebound_height_m = std::min(v, pool.free_fall[i].drop_height_m);
    }
    if (d.test == BenchTest::inclined_plane) {
      d.inclined_plane.push_back(pool.inclined_plane[i]);
      d.inclined_plane.back().slide_angle_deg = v;
    }
    if (d.test == BenchTest::launch_ramp) {
      d.launch_ramp.push_back(pool.launch_ramp[i]);
      d.launch_ramp.back().rolling_distance_m = v;
    }
  }
  d.has_measured = true;
  d.csv_path = "synthetic";
  return d;
}

// The fits start where `demcal diagnose` starts them (apps/cmd_diagnose.cpp):
// at the closed-form estimate corrected by the baseline's known bias (free
// fall none, inclined plane / 1.026, launch ramp / 1.35), not at the truth.
ParameterSet CliStart(BenchTest t, const Dataset& d, const ParameterSet& truth) {
  ParameterSet s = truth;
  const double cf = ClosedFormEstimates(d).at(Pair::pw);
  CoefficientOf(s, Pair::pw, t) = t == BenchTest::free_fall ? cf : t == BenchTest::inclined_plane ? cf / 1.026 : cf / 1.35;
  return s;
}

// One seed's diagnosis as demcal diagnose makes it: a drawn design, the
// surrogate, the full-DEM check of a named cause.
Diagnosis DiagnoseSeed(BenchTest t, const std::vector<double>& truth, unsigned seed, Dataset* data = nullptr) {
  TestBench& b = Bench(t);
  const std::vector<std::size_t> idx = DrawDesign(t, seed);
  const Dataset d = Noisy(b.pool, idx, truth, seed);
  DiagnoseOptions o;
  if (DemCheckByDefault(t)) o.dem_verifier = DemExtendedPredictor();
  const Diagnosis dg = Diagnose(d, CliStart(t, d, b.truth), OnDesign(b.surrogate->Predictor(), &b.pool, idx), o);
  if (data) *data = d;
  return dg;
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
  int dem_checked = 0, dem_rejected = 0;                      // full-DEM checks of a named cause
  std::map<std::string, int> named;
};

// Runs 10 seeds; `accept(diagnosis)` says whether a seed is correct.
// `truth` empty: the effect's truth from the full DEM on the pool.
Tally RunSeeds(BenchTest t, const std::string& effect, const std::function<bool(const Diagnosis&)>& accept,
               bool check_extension, std::vector<double> truth = {}) {
  TestBench& b = Bench(t);
  if (truth.empty()) {
    if (effect == "none") {
      const ExtendedPredictor base = b.surrogate->Predictor();  // the table's centre node = the DEM at the truth
      for (std::size_t i = 0; i < b.pool.RowCount(); ++i) truth.push_back(base(b.pool, i, b.truth, {}, {}));
    } else {
      truth = TruthValues(t, effect);
    }
  }
  Tally tally;
  const auto t0 = std::chrono::steady_clock::now();
  std::ofstream csv(std::string(DEMCAL_BINARY_DIR) + "/diagnosis_confusion.csv", std::ios::app);
  const double c_truth = CoefficientOf(b.truth, Pair::pw, t);
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Diagnosis dg = DiagnoseSeed(t, truth, seed);
    tally.named[dg.cause]++;
    const bool ok = accept(dg);
    tally.correct += ok;
    if (dg.dem_verification) tally.dem_checked++, tally.dem_rejected += !dg.dem_verification->confirmed;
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
      if (dg.dem_verification)
        std::printf(" | DEM check %s: gain %.3g of surrogate %.3g (%s)", dg.dem_verification->mechanism.c_str(),
                    dg.dem_verification->dem_gain, dg.dem_verification->surrogate_gain,
                    dg.dem_verification->confirmed ? "confirmed" : "rejected");
      std::printf("\n");
    }
  }
  std::printf("[diagnosis] %s '%s': correct %d/%d; named:", std::string(ToString(t)).c_str(), effect.c_str(),
              tally.correct, kSeeds);
  for (const auto& [k, v] : tally.named) std::printf(" %s=%d", k.c_str(), v);
  std::printf("; held-out better %d, coefficient within tolerance %d; DEM checks %d (rejected %d) (%.1f s)\n",
              tally.heldout_better, tally.within_tolerance, tally.dem_checked, tally.dem_rejected,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  std::fflush(stdout);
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
auto NoCatalogCause() {
  return [](const Diagnosis& d) { return d.causes.empty(); };
}

void ExpectMechanism(BenchTest t, const std::string& id, int at_least = 9) {
  const Tally r = RunSeeds(t, id, Names(id), true);
  EXPECT_GE(r.correct, at_least) << id;
}

// One test per bench test: ctest runs each TEST in its own process, and the
// DEM surrogate of a bench test's pool is cached per process, so every
// scenario of one bench test shares one build. Each scenario's assertion
// names it. Rates: the file's head comment (stated before the runs).
TEST(DiagnosisSlow, FreeFallNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  EXPECT_GE(RunSeeds(BenchTest::free_fall, "none", NamesNone(), false).correct, 9) << "free fall, no effect";
  ExpectMechanism(BenchTest::free_fall, "air_drag");
  ExpectMechanism(BenchTest::free_fall, "velocity_dependent_restitution");
  // Two mechanisms at once: both names, and the coefficient within 0.005
  // (neither mechanism has a free parameter: the restitution is the one
  // coefficient there is).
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
  // Made per contact in dem_core (PoolOptions): the body-level law the
  // diagnosis fits is only an approximation of it.
  ExpectMechanism(BenchTest::inclined_plane, "load_dependent_friction", 8);
  ExpectMechanism(BenchTest::inclined_plane, "tilt_rate_lag");
  // Two mechanisms at once: both names, mu_s within 0.01, and both
  // mechanism parameters within 3 of their standard errors of the truth
  // (n = 0.03, tau = 0.25 s, the synth defaults).
  int both_values = 0;
  const Tally both = RunSeeds(BenchTest::inclined_plane, "load_dependent_friction+tilt_rate_lag", [&](const Diagnosis& d) {
    const bool names = d.causes.size() == 2 && Has(d.causes, "load_dependent_friction") && Has(d.causes, "tilt_rate_lag");
    if (names) {
      const ModelFit& f = *d.extended;
      const double n = f.parameters.at(kMechLoadFrictionExponent), sn = f.parameter_std.at(kMechLoadFrictionExponent);
      const double tau = f.parameters.at(kMechTiltReactionTime), st = f.parameter_std.at(kMechTiltReactionTime);
      const bool ok = std::abs(f.coefficient.at(Pair::pw) - Truth(BenchTest::inclined_plane).pw.static_friction) <= 0.01 &&
                      std::abs(n - 0.03) <= 3 * sn && std::abs(tau - 0.25) <= 3 * st;
      std::printf("[diagnosis] load+lag: mu_s %.4f, n %.4f +- %.4f, tau %.4f +- %.4f s%s\n", f.coefficient.at(Pair::pw), n,
                  sn, tau, st, ok ? "" : " (outside)");
      both_values += ok;
    }
    return names;
  }, false);
  EXPECT_GE(both.correct, 7) << "inclined plane, two mechanisms at once: both names";
  EXPECT_GE(both_values, 7) << "inclined plane, two mechanisms: mu_s, n and tau within tolerance";
  // Outside the catalog: static friction drifting with trial order must come
  // out without a catalog cause.
  const Tally drift = RunSeeds(BenchTest::inclined_plane, "friction_drift", NoCatalogCause(), false);
  EXPECT_GE(drift.correct, 9) << "inclined plane, friction drifting with trial order (outside the catalog)";
}

// DEMCAL_DIAG_ONLY=near_clean (developer knob, like DEMCAL_POWER_TEST):
// run only the launch ramp's near-clean case; the other scenarios are then
// skipped, reported as skipped and not asserted.
bool RampScenarioWanted(const std::string& name) {
  const char* only = std::getenv("DEMCAL_DIAG_ONLY");
  const bool wanted = !only || !*only || name.find(only) != std::string::npos;
  if (!wanted) std::printf("[diagnosis] launch_ramp '%s': skipped (DEMCAL_DIAG_ONLY=%s)\n", name.c_str(), only);
  return wanted;
}

TEST(DiagnosisSlow, LaunchRampNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  if (RampScenarioWanted("none"))
    EXPECT_GE(RunSeeds(BenchTest::launch_ramp, "none", NamesNone(), false).correct, 9) << "launch ramp, no effect";
  if (RampScenarioWanted("air_drag")) ExpectMechanism(BenchTest::launch_ramp, "air_drag");
  if (RampScenarioWanted("viscous_rolling_resistance")) ExpectMechanism(BenchTest::launch_ramp, "viscous_rolling_resistance");
  if (RampScenarioWanted("ramp_transition_loss")) ExpectMechanism(BenchTest::launch_ramp, "ramp_transition_loss", 8);
  // Outside the catalog: rolling friction drifting with trial order (the
  // speed-independent loss model B does not have), at its default size.
  if (RampScenarioWanted("rolling_friction_drift")) {
    const Tally drift = RunSeeds(BenchTest::launch_ramp, "rolling_friction_drift", NoCatalogCause(), false);
    EXPECT_GE(drift.correct, 9) << "launch ramp, rolling friction drifting with trial order (outside the catalog)";
  }
  // Near-clean full-DEM data: the drift scaled to 1x the noise at its
  // largest. The truth comes from the DEM, the diagnosis runs on the
  // surrogate, and their difference between table nodes (up to ~9 % on a
  // few rows) once got viscous rolling named 7 of 10 (power table,
  // 2026-12-15). The full-DEM check must leave it without a named cause.
  if (RampScenarioWanted("near_clean")) {
    const double k_default = TruthWith(BenchTest::launch_ramp, "rolling_friction_drift").second;
    const std::vector<double> near_clean =
        TruthWith(BenchTest::launch_ramp, "rolling_friction_drift",
                  {{"rolling_friction_drift", kDefaultRestitutionDrift / k_default}})
            .first;
    const Tally clean =
        RunSeeds(BenchTest::launch_ramp, "rolling_friction_drift@1x (near_clean)", NoCatalogCause(), false, near_clean);
    EXPECT_GE(clean.correct, 8) << "launch ramp, near-clean full-DEM data (drift at 1x the noise): no named cause";
  }
}

// Effect-size sweep for the power table of docs/diagnosis.md. Not part of
// the suite (DISABLED_); run with
//   test_calibration --gtest_also_run_disabled_tests --gtest_filter='*PowerSweep*'
// For each mechanism with a size, the parameter is scaled so that the
// effect at the top of the range (against the no-effect truth) is k = 1, 2,
// 3, 5 x the 2 % noise (linear scaling from the default's measured size;
// the measured k is printed), 10 seeds each, each seed its own drawn design
// and the full-DEM check as in the acceptance tests; detection = the
// mechanism is among the named causes. Rows are printed as
// "POWER,test,mechanism,k_nominal,k_measured,detected,seeds,named causes" and appended to
// DEMCAL_BINARY_DIR/diagnosis_power.csv.
struct SweepItem {
  BenchTest test;
  std::string mechanism, parameter;
  double default_value;
};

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
    const double k_default = TruthWith(it.test, it.mechanism, {{it.parameter, it.default_value}}).second;
    for (double k : {1.0, 2.0, 3.0, 5.0}) {
      const auto [truth, k_measured] = TruthWith(it.test, it.mechanism, {{it.parameter, it.default_value * k / k_default}});
      int detected = 0;
      std::map<std::string, int> named;
      for (int seed = 1; seed <= kSeeds; ++seed) {
        const Diagnosis dg = DiagnoseSeed(it.test, truth, seed);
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
