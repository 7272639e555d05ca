// Diagnosis over 10 seeds per hidden effect (issue 4's acceptance tests,
// made harder by issue 14).
// Designs: each bench test has a pool of 2x the rows of one laboratory
// design (pw pair, design seed 2025); every seed draws its own design, the
// test's row count drawn at random without replacement from the pool (its
// own seed), so that no rate rests on one design. Launch ramp since session
// 10: the pool's angles are the uniform design's (10-40 deg) and each run is
// released at 5 mm or at the top of the 0.1 m ramp (RampHeights::kEnds,
// probability 1/2 each), the widest spread of launch speeds the ramp allows
// (their standard deviation 1.7x the uniform 5 mm - top design's): viscous
// rolling resistance is told from a higher rolling friction only by how d/h
// changes with the speed. The truth of each hidden
// effect is simulated on the whole pool with the full DEM virtual test
// (demcal synth's SynthesizeDataset, noise 0); each seed adds its own 2 %
// multiplicative Gaussian noise to its rows. The diagnosis, which is not
// told the effect, starts exactly where `demcal diagnose` starts: each seed
// builds its own DiagnosisSurrogate from DEM runs on its own drawn rows,
// centred (tables and the fits' start) by CentreAtClosedFormEstimate, the
// function the CLI calls (the closed-form estimate of the seed's data
// corrected by the baseline's known bias, the CLI's nodes); since session 8
// (issue 14), before that the surrogate was built once on the pool, centred at
// the truth. Like the CLI, it checks a named cause with the full DEM on the
// held-out rows (DiagnoseOptions::dem_verifier) before naming it, on the
// drop and the incline; not on the launch ramp, where the CLI does not either
// by default (DemCheckByDefault, docs/diagnosis.md). Results are appended to
// DEMCAL_BINARY_DIR/diagnosis_confusion.csv for scripts/diagnosis_confusion.sh.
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
//
// Measured with each seed's own surrogate centred as the CLI centres it
// (session 8, 2026-12-15, one run per test; beside each stated rate):
//   free fall:      none 10 (>= 9); air drag 10 (>= 9); KK 9 (>= 9; 1
//                   unexplained); air drag + KK both names 8 (>= 8; 1
//                   restitution_power_law, 1 air drag alone), restitution
//                   within 0.005 in 8 (>= 8); restitution drift no cause 10
//                   (>= 9). 29 named seeds DEM-checked, none rejected.
//   inclined plane: none 9 (>= 9; 1 unexplained); load friction 10 (>= 8);
//                   tilt lag 10 (>= 9); load friction + tilt lag both names
//                   10 (>= 7), mu_s, n, tau within tolerance 10 (>= 7);
//                   friction drift no cause 10 (>= 9). 30 named seeds
//                   DEM-checked, none rejected.
//   Session 12 (2026-12-24, after the PoolOptions fix cd6e87f), free fall
//   and inclined plane rerun: the same counts (docs/diagnosis.md).
//   The effect-size sweep (DISABLED_PowerSweep below) was re-run for every
//   row with this method in sessions 11-12 (docs/diagnosis.md "Power").
//   launch ramp:    session 10, the ends design above (one run per
//                   scenario, each with DEMCAL_DIAG_ONLY=<scenario>):
//                   viscous rolling 10 (>= 9; held-out better
//                   and mu_r within 3 % in all 10); none 10 (>= 9); joint loss 9
//                   (>= 8; 1 unexplained, delta BIC -9.8);
//                   rolling-friction drift no cause 9 (>= 9; 1 named
//                   viscous rolling); air drag 10 (>= 9); near-clean
//                   drift no cause 10 (>= 8).
//                   Before, on the uniform design (sessions 8-9, one run
//                   per scenario): none 9 (>= 9); air drag 10 (>= 9);
//                   viscous rolling 8 (>= 9: below the stated rate; 1 none,
//                   1 unexplained: the baseline's higher mu_r took up most
//                   of the effect, held-out error 0.0265 against 0.0272 and
//                   0.0345 against 0.0314 in those seeds); joint loss 10
//                   (>= 8); rolling-friction drift no cause 10 (>= 9, all
//                   unexplained); near-clean drift no cause 9 (>= 8).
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
#include <sstream>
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

int Rows(BenchTest t) { return t == BenchTest::kFreeFall ? 36 : 80; }
int PoolRows(BenchTest t) { return 2 * Rows(t); }

// Truth: measured.toml; free fall with pw restitution 0.90 at 1 m/s (a hard
// polymer), so that Kuwabara-Kono's fall of e over 1-4.4 m/s is about 3-4x
// the 2 % noise at the top drop height.
ParameterSet Truth(BenchTest t) {
  ParameterSet s = LoadParameterSet(kSets + "measured.toml");
  if (t == BenchTest::kFreeFall) s.pw.restitution = 0.90;
  return s;
}

struct TestBench {
  Dataset pool;
  ParameterSet truth;
};

SynthOptions PoolOptions(BenchTest t) {
  SynthOptions so;
  so.test = t;
  so.trials = PoolRows(t);
  so.pairs = {Pair::kPw};
  so.design_seed = 2025;
  so.noise_rel = 0;
  // Inclined plane: load-dependent friction acts in each of the body's four
  // contacts in dem_core (the onset decided by the DEM from the contacts'
  // own loads), not through the diagnosis's body-level law.
  so.virtual_options.contact_level_load_friction = t == BenchTest::kInclinedPlane;
  // Launch ramp (session 10): each run released at 5 mm or at the top of the
  // ramp (SynthOptions::RampHeights::kEnds), the widest spread of launch
  // speeds the 0.1 m ramp allows; see the head comment.
  // Only there: SynthesizeDataset refuses the option for the other tests
  // (session 11: set for every test since session 10, it stopped the drop
  // and incline seed tests and power rows at their first synth call).
  if (t == BenchTest::kLaunchRamp) so.ramp_heights = SynthOptions::RampHeights::kEnds;
  return so;
}

TestBench& Bench(BenchTest t) {
  static std::map<BenchTest, std::unique_ptr<TestBench>> cache;
  auto& b = cache[t];
  if (!b) {
    b = std::make_unique<TestBench>();
    b->truth = Truth(t);
    b->pool = SynthesizeDesign(PoolOptions(t), Conditions());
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
  for (std::size_t i = 0; i < d.RowCount(); ++i) v.push_back(RowMeasured(d, i));
  const std::vector<double> none = effect == "none" ? v : TruthWith(t, "none").first;  // the DEM at the truth
  double top = 0;
  for (std::size_t i = 0; i < v.size(); ++i) top = std::max(top, std::abs(v[i] / none[i] - 1));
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
    if (d.test == BenchTest::kFreeFall) {
      d.free_fall.push_back(pool.free_fall[i]);
      d.free_fall.back().rebound_height_m = std::min(v, pool.free_fall[i].drop_height_m);
    }
    if (d.test == BenchTest::kInclinedPlane) {
      d.inclined_plane.push_back(pool.inclined_plane[i]);
      d.inclined_plane.back().slide_angle_deg = v;
    }
    if (d.test == BenchTest::kLaunchRamp) {
      d.launch_ramp.push_back(pool.launch_ramp[i]);
      d.launch_ramp.back().rolling_distance_m = v;
    }
  }
  d.has_measured = true;
  d.csv_path = "synthetic";
  return d;
}

// Surrogate DEM runs and build time of a scenario's seeds.
struct SurrogateCost {
  int dem_runs = 0;
  double seconds = 0;
};

// One seed's diagnosis as `demcal diagnose` makes it (apps/cmd_diagnose.cpp):
// a drawn design; the surrogate built on the seed's own rows and centred,
// like the fits' start, by CentreAtClosedFormEstimate (the CLI's code: the
// closed-form estimate of these data corrected by the baseline's known bias,
// the CLI's nodes), not at the truth; the full-DEM check of a named cause
// where DemCheckByDefault.
Diagnosis DiagnoseSeed(BenchTest t, const std::vector<double>& truth, unsigned seed, SurrogateCost* cost = nullptr) {
  TestBench& b = Bench(t);
  const std::vector<std::size_t> idx = DrawDesign(t, seed);
  const Dataset d = Noisy(b.pool, idx, truth, seed);
  ParameterSet base = b.truth;  // the CLI's --params (its pw coefficient is replaced by the centre)
  DiagnosisSurrogateOptions so;
  CentreAtClosedFormEstimate(d, &base, &so);
  const DiagnosisSurrogate sur(d, base, so);
  if (cost) cost->dem_runs += sur.simulations(), cost->seconds += sur.build_time_s();
  DiagnoseOptions o;
  if (DemCheckByDefault(t)) o.dem_verifier = DemExtendedPredictor(so.virtual_options);
  return Diagnose(d, base, sur.Predictor(), o);
}

double Tolerance(BenchTest t, double truth) {
  switch (t) {
    case BenchTest::kFreeFall: return 0.005;
    case BenchTest::kInclinedPlane: return 0.01;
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
  if (truth.empty()) truth = TruthValues(t, effect);
  Tally tally;
  SurrogateCost cost;
  const auto t0 = std::chrono::steady_clock::now();
  std::ofstream csv(std::string(DEMCAL_BINARY_DIR) + "/diagnosis_confusion.csv", std::ios::app);
  const double c_truth = CoefficientOf(b.truth, Pair::kPw, t);
  for (int seed = 1; seed <= kSeeds; ++seed) {
    const Diagnosis dg = DiagnoseSeed(t, truth, seed, &cost);
    tally.named[dg.cause]++;
    const bool ok = accept(dg);
    tally.correct += ok;
    if (dg.dem_verification) tally.dem_checked++, tally.dem_rejected += !dg.dem_verification->confirmed;
    if (dg.extended && ok) {
      tally.heldout_better += dg.extended->heldout_relative_rmse < dg.baseline.heldout_relative_rmse;
      tally.within_tolerance += std::abs(dg.extended->coefficient.at(Pair::kPw) - c_truth) <= Tolerance(t, c_truth);
    }
    csv << ToString(t) << "," << effect << "," << seed << "," << dg.cause << ","
        << (dg.ambiguous_with.empty() ? "" : dg.ambiguous_with.front()) << "," << dg.baseline.coefficient.at(Pair::kPw)
        << "," << (dg.extended ? dg.extended->coefficient.at(Pair::kPw) : NAN) << ","
        << (dg.extended ? dg.extended->heldout_relative_rmse / dg.baseline.heldout_relative_rmse : NAN) << ","
        << (dg.extended ? dg.extended->bic - dg.baseline.bic : NAN) << "\n";
    if (seed <= 2 || !ok) {
      std::printf("[diagnosis] %s '%s' seed %d: cause %s (baseline %s = %.4f, relRMSE %.4f; structured %d)",
                  std::string(ToString(t)).c_str(), effect.c_str(), seed, dg.cause.c_str(),
                  std::string(FittedCoefficientName(t)).c_str(), dg.baseline.coefficient.at(Pair::kPw),
                  dg.baseline.relative_rmse, int(dg.baseline.structure.structured));
      for (const auto& c : dg.candidates)
        std::printf(" | %s dBIC %.1f ho %.3g%s", c.mechanism.c_str(), c.delta_bic, c.heldout_rmse,
                    c.removes_structure ? "" : " (struct)");
      if (dg.extended) std::printf(" | ext %s = %.4f", std::string(FittedCoefficientName(t)).c_str(), dg.extended->coefficient.at(Pair::kPw));
      if (dg.dem_verification)
        std::printf(" | DEM check %s: gain %.3g of surrogate %.3g (%s)", dg.dem_verification->mechanism.c_str(),
                    dg.dem_verification->dem_gain, dg.dem_verification->surrogate_gain,
                    dg.dem_verification->confirmed ? "confirmed" : "rejected");
      std::printf("\n");
    } else {
      std::printf("[diagnosis] %s '%s' seed %d: cause %s (correct)\n", std::string(ToString(t)).c_str(),
                  effect.c_str(), seed, dg.cause.c_str());
    }
    std::fflush(stdout);  // a seed's result is seen when it is made (a scenario takes 10+ minutes)
    csv.flush();
  }
  std::printf("[diagnosis] %s '%s': correct %d/%d; named:", std::string(ToString(t)).c_str(), effect.c_str(),
              tally.correct, kSeeds);
  for (const auto& [k, v] : tally.named) std::printf(" %s=%d", k.c_str(), v);
  std::printf("; held-out better %d, coefficient within tolerance %d; DEM checks %d (rejected %d); surrogates %d DEM "
              "runs, %.1f s (%.1f s)\n",
              tally.heldout_better, tally.within_tolerance, tally.dem_checked, tally.dem_rejected, cost.dem_runs,
              cost.seconds, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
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

// DEMCAL_DIAG_ONLY=a,b (developer knob, like DEMCAL_POWER_TEST): run only
// the scenarios whose name contains one of the comma-separated items (e.g.
// "near_clean", or "none,drift"); the others are skipped, reported as
// skipped and not asserted. Unset: every scenario (the suite).
bool ScenarioWanted(BenchTest t, const std::string& name) {
  const char* only = std::getenv("DEMCAL_DIAG_ONLY");
  if (!only || !*only) return true;
  std::stringstream ss(only);
  std::string item;
  while (std::getline(ss, item, ','))
    if (!item.empty() && name.find(item) != std::string::npos) return true;
  std::printf("[diagnosis] %s '%s': skipped (DEMCAL_DIAG_ONLY=%s)\n", std::string(ToString(t)).c_str(), name.c_str(), only);
  return false;
}

// One test per bench test: ctest runs each TEST in its own process, and the
// pool's DEM truths are cached per process (a seed's surrogate is its own). Each scenario's assertion
// names it. Rates: the file's head comment (stated before the runs).
TEST(DiagnosisSlow, FreeFallNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  const BenchTest ff = BenchTest::kFreeFall;
  if (ScenarioWanted(ff, "none")) {
    EXPECT_GE(RunSeeds(ff, "none", NamesNone(), false).correct, 9) << "free fall, no effect";
  }
  if (ScenarioWanted(ff, "air_drag")) ExpectMechanism(ff, "air_drag");
  if (ScenarioWanted(ff, "velocity_dependent_restitution")) ExpectMechanism(ff, "velocity_dependent_restitution");
  // Two mechanisms at once: both names, and the coefficient within 0.005
  // (neither mechanism has a free parameter: the restitution is the one
  // coefficient there is).
  if (ScenarioWanted(ff, "air_drag+velocity_dependent_restitution")) {
    const Tally both = RunSeeds(ff, "air_drag+velocity_dependent_restitution", [](const Diagnosis& d) {
      return d.causes.size() == 2 && Has(d.causes, "air_drag") && Has(d.causes, "velocity_dependent_restitution");
    }, false);
    EXPECT_GE(both.correct, 8) << "free fall, two mechanisms at once";
    EXPECT_GE(both.within_tolerance, 8) << "free fall, two mechanisms: coefficient within tolerance";
  }
  if (ScenarioWanted(ff, "restitution_drift")) {
    const Tally drift = RunSeeds(ff, "restitution_drift", [](const Diagnosis& d) {
      return d.cause == "unexplained" || (d.causes.empty() && !d.findings.empty());
    }, false);
    EXPECT_GE(drift.correct, 9) << "free fall, restitution drifting with trial order (outside the catalog)";
  }
}

TEST(DiagnosisSlow, InclinedPlaneNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  const BenchTest ip = BenchTest::kInclinedPlane;
  if (ScenarioWanted(ip, "none")) {
    EXPECT_GE(RunSeeds(ip, "none", NamesNone(), false).correct, 9) << "inclined plane, no effect";
  }
  // Made per contact in dem_core (PoolOptions): the body-level law the
  // diagnosis fits is only an approximation of it.
  if (ScenarioWanted(ip, "load_dependent_friction")) ExpectMechanism(ip, "load_dependent_friction", 8);
  if (ScenarioWanted(ip, "tilt_rate_lag")) ExpectMechanism(ip, "tilt_rate_lag");
  // Two mechanisms at once: both names, mu_s within 0.01, and both
  // mechanism parameters within 3 of their standard errors of the truth
  // (n = 0.03, tau = 0.25 s, the synth defaults).
  if (ScenarioWanted(ip, "load_dependent_friction+tilt_rate_lag")) {
    int both_values = 0;
    const Tally both = RunSeeds(ip, "load_dependent_friction+tilt_rate_lag", [&](const Diagnosis& d) {
      const bool names = d.causes.size() == 2 && Has(d.causes, "load_dependent_friction") && Has(d.causes, "tilt_rate_lag");
      if (names) {
        const ModelFit& f = *d.extended;
        const double n = f.parameters.at(kMechLoadFrictionExponent), sn = f.parameter_std.at(kMechLoadFrictionExponent);
        const double tau = f.parameters.at(kMechTiltReactionTime), st = f.parameter_std.at(kMechTiltReactionTime);
        const bool ok = std::abs(f.coefficient.at(Pair::kPw) - Truth(ip).pw.static_friction) <= 0.01 &&
                        std::abs(n - 0.03) <= 3 * sn && std::abs(tau - 0.25) <= 3 * st;
        std::printf("[diagnosis] load+lag: mu_s %.4f, n %.4f +- %.4f, tau %.4f +- %.4f s%s\n", f.coefficient.at(Pair::kPw),
                    n, sn, tau, st, ok ? "" : " (outside)");
        both_values += ok;
      }
      return names;
    }, false);
    EXPECT_GE(both.correct, 7) << "inclined plane, two mechanisms at once: both names";
    EXPECT_GE(both_values, 7) << "inclined plane, two mechanisms: mu_s, n and tau within tolerance";
  }
  // Outside the catalog: static friction drifting with trial order must come
  // out without a catalog cause.
  if (ScenarioWanted(ip, "friction_drift")) {
    const Tally drift = RunSeeds(ip, "friction_drift", NoCatalogCause(), false);
    EXPECT_GE(drift.correct, 9) << "inclined plane, friction drifting with trial order (outside the catalog)";
  }
}

TEST(DiagnosisSlow, LaunchRampNamesEachHiddenEffectAndNothingWhereThereIsNone) {
  const BenchTest lr = BenchTest::kLaunchRamp;
  if (ScenarioWanted(lr, "none")) {
    EXPECT_GE(RunSeeds(lr, "none", NamesNone(), false).correct, 9) << "launch ramp, no effect";
  }
  if (ScenarioWanted(lr, "air_drag")) ExpectMechanism(lr, "air_drag");
  if (ScenarioWanted(lr, "viscous_rolling_resistance")) ExpectMechanism(lr, "viscous_rolling_resistance");
  if (ScenarioWanted(lr, "ramp_transition_loss")) ExpectMechanism(lr, "ramp_transition_loss", 8);
  // Outside the catalog: rolling friction drifting with trial order (the
  // speed-independent loss model B does not have), at its default size.
  if (ScenarioWanted(lr, "rolling_friction_drift")) {
    const Tally drift = RunSeeds(lr, "rolling_friction_drift", NoCatalogCause(), false);
    EXPECT_GE(drift.correct, 9) << "launch ramp, rolling friction drifting with trial order (outside the catalog)";
  }
  // Near-clean full-DEM data: the drift scaled to 1x the noise at its
  // largest. The truth comes from the DEM, the diagnosis runs on the
  // surrogate, and their difference between table nodes (up to ~9 % on a
  // few rows) once got viscous rolling named 7 of 10 (power table,
  // 2026-12-15, the surrogate centred at the truth). It must come out
  // without a named cause (the DEM check is off on the ramp by default, as
  // in the CLI: DemCheckByDefault).
  if (ScenarioWanted(lr, "near_clean")) {
    const double k_default = TruthWith(lr, "rolling_friction_drift").second;
    const std::vector<double> near_clean =
        TruthWith(lr, "rolling_friction_drift",
                  {{"rolling_friction_drift", kDefaultRestitutionDrift / k_default}})
            .first;
    const Tally clean =
        RunSeeds(lr, "rolling_friction_drift@1x (near_clean)", NoCatalogCause(), false, near_clean);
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
// DEMCAL_BINARY_DIR/diagnosis_power.csv. Rows: DEMCAL_POWER_TEST, DEMCAL_POWER_MECH;
// effect sizes: DEMCAL_POWER_K (comma list of 1, 2, 3, 5).
struct SweepItem {
  BenchTest test;
  std::string mechanism, parameter;
  double default_value;
};

TEST(DiagnosisSlow, DISABLED_PowerSweep) {
  const std::vector<SweepItem> items{
      // air_drag has no free size (the air's own properties): not swept.
      {BenchTest::kFreeFall, "restitution_power_law", kMechRestitutionExponent, 0.4},
      // outside the catalog: detection = no catalog cause named (unexplained or a finding only)
      {BenchTest::kFreeFall, "restitution_drift", "restitution_drift", kDefaultRestitutionDrift},
      {BenchTest::kInclinedPlane, "load_dependent_friction", kMechLoadFrictionExponent, 0.03},
      {BenchTest::kInclinedPlane, "tilt_rate_lag", kMechTiltReactionTime, 0.25},
      {BenchTest::kInclinedPlane, "friction_drift", "friction_drift", kDefaultRestitutionDrift},
      {BenchTest::kLaunchRamp, "viscous_rolling_resistance", "viscous_rolling_coefficient", 0.003},
      {BenchTest::kLaunchRamp, "ramp_transition_loss", kMechRampTransitionLoss, 0.25},
      {BenchTest::kLaunchRamp, "rolling_friction_drift", "rolling_friction_drift", kDefaultRestitutionDrift},
  };
  std::ofstream csv(std::string(DEMCAL_BINARY_DIR) + "/diagnosis_power.csv", std::ios::app);
  const char* only = std::getenv("DEMCAL_POWER_TEST");  // e.g. "free_fall,launch_ramp": sweep those tests only
  for (const SweepItem& it : items) {
    if (only && *only && std::string(only).find(ToString(it.test)) == std::string::npos) continue;
    const char* mech = std::getenv("DEMCAL_POWER_MECH");  // substring of the mechanism IDs to sweep
    if (mech && *mech && it.mechanism.find(mech) == std::string::npos) continue;
    const double k_default = TruthWith(it.test, it.mechanism, {{it.parameter, it.default_value}}).second;
    for (double k : {1.0, 2.0, 3.0, 5.0}) {
      // DEMCAL_POWER_K, e.g. "3,5": those effect sizes only (a row split over processes)
      const char* ks = std::getenv("DEMCAL_POWER_K");
      if (ks && *ks && ("," + std::string(ks) + ",").find("," + std::to_string(static_cast<int>(k)) + ",") == std::string::npos)
        continue;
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
