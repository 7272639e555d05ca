// Bounce-train drop tests (design.md 6a): the CSV form, the chain virtual
// test against the analytic flight of a sphere, fitting an analytic bounce
// train back, robust losses and the outlier report on constructed slips, and
// the shipped real golf-ball file (experiments_data/real/bounce_golf).
//
// Tolerances are stated next to each assertion. The analytic reference is
// the ballistic flight of a sphere that leaves the plate at u_n: T_n = 2 u_n
// / g, u_n = e u_(n-1), so T_n = T_1 e^(n-1) (contact time and the gravity
// shift during contact neglected: they are O(t_c / T) ~ 1e-3 here).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <random>
#include <sstream>

#include "bench_fixtures.hpp"
#include "demcal/calib/fit.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {
namespace {

using test::Measured;

constexpr double kG = 9.81;

// A golf-like ball (sidecar of the shipped data) on the pw plate.
DatasetConditions GolfConditions() {
  DatasetConditions c = test::Conditions();
  c.particle_diameter_m = 0.04267;
  c.particle_density_kg_m3 = 1129.1;
  return c;
}

// measured.toml with a stiff linear contact (1e7 N/m: t_c = pi sqrt(m / k)
// = 0.21 ms for the 45.9 g ball, 0.04 % of an interval), so that the
// analytic train (contact time neglected) is the model's own limit.
ParameterSet StiffSet() {
  ParameterSet s = Measured();
  s.contact.normal_stiffness_n_m = 1e7;
  return s;
}

std::string ErrorOf(const std::string& csv) {
  try {
    ParseDatasetCsv(BenchTest::kFreeFall, csv, "bounces.csv");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

// Analytic bounce trains: T_n = T_1 e^(n-1), multiplicative noise, one CSV.
std::string AnalyticTrainCsv(double e, int trials, int bounces, double noise_rel, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::uniform_real_distribution<double> first(0.4, 0.8);
  std::ostringstream os;
  os.precision(12);
  os << "pair,bounce,interval_s,trial\n";
  for (int t = 1; t <= trials; ++t) {
    const double t1 = first(rng);
    for (int n = 1; n <= bounces; ++n)
      os << "pw," << n << "," << t1 * std::pow(e, n - 1) * (1 + noise_rel * normal(rng)) << "," << t << "\n";
  }
  return os.str();
}

TEST(BounceTrainCsv, ReadsTrialsAndKeepsTheFirstIntervalAsInitialState) {
  const Dataset d = ParseDatasetCsv(BenchTest::kFreeFall,
                                    "# golf\npair,bounce,interval_s,trial,nominal_drop_height_m\n"
                                    "pw,1,0.70,1,0.8\npw,2,0.63,1,0.8\npw,3,0.56,1,0.8\n"
                                    "pw,2,0.55,2,0.6\npw,1,0.61,2,0.6\n",
                                    "b.csv");
  EXPECT_TRUE(d.bounce_train);
  EXPECT_TRUE(d.has_measured);
  EXPECT_EQ(d.Measured(), "interval_s");
  EXPECT_EQ(d.Unit(), "s");
  ASSERT_EQ(d.free_fall.size(), 3u);  // the later bounces only
  EXPECT_EQ(d.free_fall[0].bounce, 2);
  EXPECT_DOUBLE_EQ(d.free_fall[0].first_interval_s, 0.70);
  EXPECT_EQ(d.free_fall[0].source_line, 4u);
  EXPECT_DOUBLE_EQ(d.free_fall[1].previous_interval_s, 0.63);
  EXPECT_DOUBLE_EQ(d.free_fall[2].first_interval_s, 0.61);  // trial 2's first row comes after its second
  EXPECT_EQ(d.free_fall[2].first_source_line, 7u);
  EXPECT_DOUBLE_EQ(d.free_fall[2].nominal_drop_height_m, 0.6);
  // Round trip through the writer.
  const Dataset back = ParseDatasetCsv(BenchTest::kFreeFall, ToCsv(d), "b2.csv");
  ASSERT_EQ(back.free_fall.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back.free_fall[i].bounce, d.free_fall[i].bounce);
    EXPECT_DOUBLE_EQ(back.free_fall[i].interval_s, d.free_fall[i].interval_s);
    EXPECT_DOUBLE_EQ(back.free_fall[i].first_interval_s, d.free_fall[i].first_interval_s);
  }
}

TEST(BounceTrainCsv, LaterIntervalsMayBeAbsentForVirtualPredictions) {
  const Dataset d =
      ParseDatasetCsv(BenchTest::kFreeFall, "pair,bounce,interval_s,trial\npw,1,0.7,1\npw,2,,1\npw,3,,1\n", "b.csv");
  EXPECT_FALSE(d.has_measured);
  EXPECT_EQ(d.free_fall.size(), 2u);
}

TEST(BounceTrainCsv, BadFilesNameFileLineAndColumn) {
  // A wrong header lists both accepted forms.
  const std::string wrong = ErrorOf("pair,bounce,interval_ms,trial\npw,1,0.7,1\n");
  EXPECT_NE(wrong.find("bounces.csv:1: column 'interval_ms'"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("pair,drop_height_m,rebound_height_m"), std::string::npos) << wrong;
  EXPECT_NE(wrong.find("pair,bounce,interval_s,trial"), std::string::npos) << wrong;
  const std::string no_trial = ErrorOf("pair,bounce,interval_s\npw,1,0.7\n");
  EXPECT_NE(no_trial.find("column 'trial'"), std::string::npos) << no_trial;
  EXPECT_NE(ErrorOf("pair,bounce,interval_s,trial\npw,1,,1\npw,2,0.6,1\n").find("bounces.csv:2: column 'interval_s'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("pair,bounce,interval_s,trial\npw,1,0.7,1\npp,2,0.6,1\n").find("bounces.csv:3: column 'pair'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("pair,bounce,interval_s,trial\npw,1,0.7,1\npw,1,0.6,1\n").find("bounces.csv:3: column 'bounce'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("pair,bounce,interval_s,trial\npw,1,0.7,1\npw,2,-0.6,1\n").find("bounces.csv:3: column 'interval_s'"),
            std::string::npos);
  EXPECT_NE(ErrorOf("pair,bounce,interval_s,trial\npw,1,0.7,1\n").find("column 'trial'"), std::string::npos);
  const std::string mixed = ErrorOf("pair,bounce,interval_s,trial\npw,1,0.7,1\npw,2,0.6,1\npw,3,,1\n");
  EXPECT_NE(mixed.find("bounces.csv:4: column 'interval_s'"), std::string::npos) << mixed;
}

TEST(BounceTrainFlight, BuoyancyOnlyFlightIsTheBallisticTimeWithReducedGravity) {
  // Air on with the drag switched off: T = 2 v / (g (1 - rho_a / rho_p)), exact.
  const DatasetConditions c = GolfConditions();
  VirtualTestOptions o;
  o.air = true;
  o.air_drag_multiplier = 0.0;
  const double v = 3.0, g_eff = kG * (1 - c.air_density_kg_m3 / c.particle_density_kg_m3);
  const Flight f = SimulateFlight(0, v, c.particle_diameter_m, c.particle_density_kg_m3, c, o);
  EXPECT_NEAR(f.time_s, 2 * v / g_eff, 1e-9);  // RK4 of a constant acceleration and a cubic root: round-off only
  EXPECT_NEAR(f.impact_speed_m_s, v, 1e-9);
  // With drag the flight is shorter and the sphere lands slower.
  o.air_drag_multiplier = 1.0;
  const Flight d = SimulateFlight(0, v, c.particle_diameter_m, c.particle_density_kg_m3, c, o);
  EXPECT_LT(d.time_s, f.time_s);
  EXPECT_LT(d.impact_speed_m_s, v);
  // Drag on a 42.7 mm, 1129 kg/m3 sphere at <= 3 m/s: C_d ~ 0.45, drag / weight <= 1.4 %;
  // the flight time falls by about a third of that.
  EXPECT_GT(d.time_s, 0.99 * f.time_s);
}

TEST(BounceTrainVirtual, ChainOfALinearContactFollowsTheAnalyticGeometricTrain) {
  ParameterSet set = StiffSet();
  set.pw.restitution = 0.85;
  const DatasetConditions c = GolfConditions();
  const double t1 = 0.7;
  const std::vector<double> t = SimulateBounceTrain(set, Pair::kPw, t1, 6, c, {});
  ASSERT_EQ(t.size(), 6u);
  for (int n = 1; n < 6; ++n) {
    // Linear spring-dashpot: e exact per impact; the contact time and the
    // gravity during contact shift each interval by < 0.1 %; tolerance 0.2 %.
    EXPECT_NEAR(t[n], t1 * std::pow(0.85, n), 0.002 * t[n]) << "interval " << n + 1;
  }
}

TEST(BounceTrainFit, RecoversRestitutionOfAnAnalyticTrainFromTheClosedFormStart) {
  Dataset d = ParseDatasetCsv(BenchTest::kFreeFall, AnalyticTrainCsv(0.88, 6, 6, 0.003, 7), "analytic.csv");
  d.conditions = GolfConditions();
  FitOptions o;
  o.solver.threads = 2;
  const auto t0 = std::chrono::steady_clock::now();
  const FitResult r = FitDataset(d, StiffSet(), o);
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_EQ(r.coefficients.size(), 1u);
  // 30 predicted intervals, 0.3 % noise: std of e about 1e-4; the neglected
  // contact time (stiff set) biases e by < 1e-4. Tolerance 0.003.
  EXPECT_NEAR(r.coefficients[0].value, 0.88, 0.003) << r.termination;
  EXPECT_TRUE(r.outliers.empty()) << r.outliers.size() << " rows flagged in clean data";
  std::printf("  analytic train fit: e = %.5f +- %.2g, %ld simulations, %.1f s\n", r.coefficients[0].value,
              r.coefficients[0].std_error, r.evaluations, s);
}

TEST(BounceTrainFit, FlagsAConstructedSlipWithItsLineAndHuberIsNotPulledByIt) {
  std::string csv = AnalyticTrainCsv(0.88, 6, 6, 0.003, 11);
  // Slip: trial 3, bounce 4 (file line 1 + 2*6 + 4 = 17) copies bounce 3's interval.
  std::vector<std::string> lines;
  std::stringstream ss(csv);
  for (std::string l; std::getline(ss, l);) lines.push_back(l);
  ASSERT_EQ(lines[16].rfind("pw,4,", 0), 0u);
  const std::string b3 = lines[15].substr(5, lines[15].rfind(',') - 5);
  lines[16] = "pw,4," + b3 + ",3";
  std::string slipped;
  for (const auto& l : lines) slipped += l + "\n";
  Dataset d = ParseDatasetCsv(BenchTest::kFreeFall, slipped, "slip.csv");
  d.conditions = GolfConditions();
  FitOptions o;
  o.solver.threads = 2;
  const FitResult ls = FitDataset(d, StiffSet(), o);
  ASSERT_FALSE(ls.outliers.empty());
  EXPECT_EQ(ls.outliers.front().source_line, 17u);  // the slip is the largest
  EXPECT_EQ(ls.outliers.size(), 1u);                 // and the only one (chain from the first interval)
  EXPECT_LT(ls.outliers.front().standardized, -3.5);  // residual = predicted - measured: the slip is too long
  o.solver.loss = Loss::kHuber;
  const FitResult hu = FitDataset(d, StiffSet(), o);
  ASSERT_FALSE(hu.outliers.empty());
  EXPECT_EQ(hu.outliers.front().source_line, 17u);
  // The slip (+13 % on one of 30 rows) pulls least squares by about
  // 0.13 / 3 / 30 x e ~ 1e-3; Huber stays within 0.001 of the truth.
  EXPECT_NEAR(hu.coefficients[0].value, 0.88, 0.001);
  EXPECT_LT(std::abs(hu.coefficients[0].value - 0.88), std::abs(ls.coefficients[0].value - 0.88));
  std::printf("  slip: least squares e = %.5f, Huber e = %.5f (a = %.3g)\n", ls.coefficients[0].value,
              hu.coefficients[0].value, hu.loss_scale);
  // Cauchy (redescending: the slip's weight falls as 1 / (1 + (r/a)^2)) is
  // pulled no more than Huber and flags the same row.
  o.solver.loss = Loss::kCauchy;
  const FitResult ca = FitDataset(d, StiffSet(), o);
  ASSERT_FALSE(ca.outliers.empty());
  EXPECT_EQ(ca.outliers.front().source_line, 17u);
  EXPECT_NEAR(ca.coefficients[0].value, 0.88, 0.001);
  EXPECT_LT(std::abs(ca.coefficients[0].value - 0.88), std::abs(ls.coefficients[0].value - 0.88));
}

// The shipped measured golf-ball file: the README's slip (trial 1, bounce 4,
// line 5) is flagged, and removing it moves the fitted restitution by less
// than its standard error.
TEST(BounceTrainGolf, TheTranscriptionSlipIsFlaggedAndDoesNotPullTheFit) {
  const std::string path = std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/real/bounce_golf";
  const Dataset d = LoadDataset(BenchTest::kFreeFall, path);
  ASSERT_TRUE(d.bounce_train);
  ASSERT_EQ(d.free_fall.size(), 140u);
  FitOptions o;
  o.solver.threads = 2;
  const auto t0 = std::chrono::steady_clock::now();
  const FitResult all = FitDataset(d, Measured(), o);
  bool line5 = false;
  for (const auto& ol : all.outliers) line5 = line5 || ol.source_line == 5;
  EXPECT_TRUE(line5) << all.outliers.size() << " outliers";
  Dataset cut = d;
  cut.free_fall.clear();
  for (const auto& r : d.free_fall)
    if (r.source_line != 5) cut.free_fall.push_back(r);
  const FitResult without = FitDataset(cut, Measured(), o);
  const double e = all.coefficients[0].value, std_e = all.coefficients[0].std_error;
  EXPECT_LT(std::abs(without.coefficients[0].value - e), std_e);
  // Interval ratios of the file give e about 0.89-0.90 (its README).
  EXPECT_GT(e, 0.87);
  EXPECT_LT(e, 0.92);
  std::printf("  golf: e = %.5f +- %.2g (%zu outliers, first line %zu); without line 5 e = %.5f (change %+.2g); %.1f s\n",
              e, std_e, all.outliers.size(), all.outliers.empty() ? 0 : all.outliers.front().source_line,
              without.coefficients[0].value, without.coefficients[0].value - e,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
}

}  // namespace
}  // namespace demcal::calib
