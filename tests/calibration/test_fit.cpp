// Fitting: noiseless synthetic data give back the truth (Ceres and NLopt),
// noisy data give 95 % intervals that cover the truth (surrogate built from
// DEM runs), failed simulations do not end a fit.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include "bench_fixtures.hpp"
#include "demcal/calib/fit.hpp"
#include "demcal/calib/synth.hpp"

namespace demcal::calib {
namespace {

using test::Conditions;
using test::kSets;
using test::Measured;


// A base set whose fitted coefficients are off, so the fit has to move them.
ParameterSet Perturbed(const ParameterSet& truth, BenchTest test) {
  ParameterSet s = truth;
  for (Pair p : {Pair::kPp, Pair::kPw}) CoefficientOf(s, p, test) *= 0.8;
  return s;
}

double Tolerance(BenchTest test, double truth) {
  switch (test) {
    case BenchTest::kFreeFall: return 0.005;
    case BenchTest::kInclinedPlane: return 0.01;
    default: return 0.03 * truth;
  }
}

TEST(StudentT, QuantilesMatchTables) {
  EXPECT_NEAR(StudentTQuantile(0.975, 48), 2.0106, 2e-4);
  EXPECT_NEAR(StudentTQuantile(0.975, 10), 2.2281, 2e-3);
  EXPECT_NEAR(StudentTQuantile(0.975, 1000), 1.9623, 2e-4);
}

TEST(LeastSquares, FailedPointsAreSkippedNotFatal) {
  // y = a x on 10 rows; the model fails for a > 2.5 (outside the truth 2).
  LeastSquaresProblem p;
  p.parameters = {{"a", 3.0, 0.5, 5.0}};
  for (int i = 1; i <= 10; ++i) {
    p.measured.push_back(2.0 * i);
    p.row_parameters.push_back({0});
  }
  p.predict = [](std::size_t i, const std::vector<double>& x) {
    if (x[0] > 2.9 && i == 3) throw VirtualTestError("fails here");
    return x[0] * (i + 1.0);
  };
  for (Optimizer opt : {Optimizer::kCeres, Optimizer::kBobyqa, Optimizer::kGlobal}) {
    LeastSquaresOptions o;
    o.optimizer = opt;
    const auto r = SolveLeastSquares(p, o);
    EXPECT_NEAR(r.x[0], 2.0, 1e-6) << ToString(opt);
    EXPECT_GT(r.failed_evaluations, 0) << ToString(opt);
  }
}

// Noiseless synthetic data (4 trials per pair, 3 on the ramp: each fit runs every trial's
// DEM simulation tens of times), both pairs fitted jointly.
void ExpectRecovery(BenchTest test, Optimizer opt) {
  const ParameterSet truth = Measured();
  SynthOptions so;
  so.test = test;
  so.trials = test == BenchTest::kLaunchRamp ? 3 : 4;
  so.seed = 11;
  so.noise_rel = 0.0;
  const Dataset d = SynthesizeDataset(truth, so, Conditions(), "test");
  FitOptions fo;
  fo.solver.optimizer = opt;
  const auto t0 = std::chrono::steady_clock::now();
  const FitResult r = FitDataset(d, Perturbed(truth, test), fo);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  for (Pair pair : {Pair::kPp, Pair::kPw}) {
    const FittedCoefficient* c = r.Find(pair);
    ASSERT_NE(c, nullptr);
    const double t = CoefficientOf(truth, pair, test);
    EXPECT_NEAR(c->value, t, Tolerance(test, t)) << ToString(test) << " " << ToString(opt) << " " << ToString(pair);
    std::printf("[recovery] %s %s %s: truth %.5g fitted %.6g closed-form %.5g (%.2f %%)\n",
                std::string(ToString(test)).c_str(), std::string(ToString(opt)).c_str(),
                std::string(ToString(pair)).c_str(), t, c->value, c->closed_form, 100 * c->relative_difference);
  }
  std::printf("[recovery] %s %s: %ld simulations, %.1f s, %s\n", std::string(ToString(test)).c_str(),
              std::string(ToString(opt)).c_str(), r.evaluations, secs, r.termination.c_str());
}

TEST(FitRecovery, RecoversRestitutionFromNoiselessDropsWithCeres) { ExpectRecovery(BenchTest::kFreeFall, Optimizer::kCeres); }
TEST(FitRecovery, RecoversRestitutionFromNoiselessDropsWithNlopt) { ExpectRecovery(BenchTest::kFreeFall, Optimizer::kBobyqa); }
TEST(FitRecovery, RecoversStaticFrictionFromNoiselessSlidesWithCeres) {
  ExpectRecovery(BenchTest::kInclinedPlane, Optimizer::kCeres);
}
TEST(FitRecovery, RecoversStaticFrictionFromNoiselessSlidesWithNlopt) {
  ExpectRecovery(BenchTest::kInclinedPlane, Optimizer::kBobyqa);
}
TEST(FitRecovery, RecoversRollingFrictionFromNoiselessRollsWithCeres) {
  ExpectRecovery(BenchTest::kLaunchRamp, Optimizer::kCeres);
}
TEST(FitRecovery, RecoversRollingFrictionFromNoiselessRollsWithNlopt) {
  ExpectRecovery(BenchTest::kLaunchRamp, Optimizer::kBobyqa);
}

// SLOW (tens of seconds): 20 seeds of noisy data (3 %, 50 trials per pair),
// fixed design. The DEM simulation of each trial is tabulated once at 5
// coefficient values (+-6 % around the truth) and interpolated by a cubic
// spline: a smooth surrogate built from DEM runs, so the 20 Ceres fits cost
// nothing. Count how often the 95 % interval holds the truth.
void ExpectCoverage(BenchTest test, Pair pair) {
  const ParameterSet truth = Measured();
  SynthOptions so;
  so.test = test;
  so.trials = 50;
  so.pairs = {pair};
  so.design_seed = 2024;
  so.noise_rel = 0.0;
  const auto t0 = std::chrono::steady_clock::now();
  Dataset design = SynthesizeDesign(so, Conditions());
  const RowPredictor surrogate =
      MakeTabulatedSurrogate(design, truth, 5, 0.06, {{pair, CoefficientOf(truth, pair, test)}});
  const double t_table = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  // Exact values at the truth from the surrogate's own table points (the centre).
  std::vector<double> exact(design.RowCount());
  for (std::size_t i = 0; i < exact.size(); ++i) exact[i] = surrogate(design, i, truth);
  int covered = 0;
  const double t_truth = CoefficientOf(truth, pair, test);
  for (unsigned seed = 1; seed <= 20; ++seed) {
    Dataset d = design;
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> normal(0.0, 1.0);
    for (std::size_t i = 0; i < exact.size(); ++i) {
      const double v = exact[i] * (1.0 + 0.03 * normal(rng));
      if (test == BenchTest::kFreeFall) d.free_fall[i].rebound_height_m = v;
      if (test == BenchTest::kInclinedPlane) d.inclined_plane[i].slide_angle_deg = v;
      if (test == BenchTest::kLaunchRamp) d.launch_ramp[i].rolling_distance_m = v;
    }
    d.has_measured = true;
    FitOptions fo;
    fo.start[pair] = 1.03 * t_truth;  // inside the surrogate's table
    const FitResult r = FitDataset(d, truth, fo, surrogate);
    const FittedCoefficient* c = r.Find(pair);
    ASSERT_NE(c, nullptr);
    if (c->ci_low <= t_truth && t_truth <= c->ci_high) ++covered;
    if (seed <= 3)
      std::printf("[coverage] %s %s seed %u: %.5g +- %.2g, 95 %% [%.5g, %.5g]\n", std::string(ToString(test)).c_str(),
                  std::string(ToString(pair)).c_str(), seed, c->value, c->std_error, c->ci_low, c->ci_high);
  }
  const double t_all = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[coverage] %s %s: truth %.5g inside the 95 %% interval in %d of 20 seeds (table %.1f s, total %.1f s)\n",
              std::string(ToString(test)).c_str(), std::string(ToString(pair)).c_str(), t_truth, covered, t_table, t_all);
  EXPECT_GE(covered, 17);
}

TEST(FitCoverageSlow, RestitutionIntervalCoversTruthPp) { ExpectCoverage(BenchTest::kFreeFall, Pair::kPp); }
TEST(FitCoverageSlow, RestitutionIntervalCoversTruthPw) { ExpectCoverage(BenchTest::kFreeFall, Pair::kPw); }
TEST(FitCoverageSlow, StaticFrictionIntervalCoversTruthPw) { ExpectCoverage(BenchTest::kInclinedPlane, Pair::kPw); }
TEST(FitCoverageSlow, RollingFrictionIntervalCoversTruthPw) { ExpectCoverage(BenchTest::kLaunchRamp, Pair::kPw); }

}  // namespace
}  // namespace demcal::calib
