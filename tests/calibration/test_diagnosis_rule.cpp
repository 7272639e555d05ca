// The amended verdict rule (design.md 6a) and the physical ranges of the
// mechanism parameters, on analytic models (fast: no DEM). The predictor is a
// stated closed form, so the expected verdicts follow from the rule in
// docs/diagnosis.md, not from the code's own outputs:
//   inclined plane, baseline:  theta = atan(mu_s) + rate x 0.12 s (the lag the
//     baseline's own 0.5 mm onset criterion adds), tilt_rate_lag adds rate x tau;
//   free fall, baseline: h = e^2 H; restitution_power_law: e(v) = 1 - (1 - e)(v/1)^alpha.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "bench_fixtures.hpp"
#include "demcal/calib/diagnosis.hpp"

namespace demcal::calib {
namespace {

constexpr double kBaselineLag_s = 0.12;

ExtendedPredictor AnalyticPredictor() {
  return [](const Dataset& d, std::size_t i, const ParameterSet& s, const std::vector<std::string>& mechs,
            const std::map<std::string, double>& p) {
    auto has = [&](const char* id) { return std::find(mechs.begin(), mechs.end(), id) != mechs.end(); };
    if (d.test == BenchTest::kInclinedPlane) {
      const auto& r = d.inclined_plane[i];
      double mu = s.pw.static_friction;
      if (has("load_dependent_friction")) mu *= std::pow(1.0 + 50 * r.added_mass_kg, -p.at(kMechLoadFrictionExponent));
      double theta = std::atan(mu) * 180 / M_PI + r.tilt_rate_deg_per_s * kBaselineLag_s;
      if (has("tilt_rate_lag")) theta += r.tilt_rate_deg_per_s * p.at(kMechTiltReactionTime);
      return theta;
    }
    const auto& r = d.free_fall[i];
    double e = s.pw.restitution;
    if (has("restitution_power_law"))
      e = PowerLawRestitution(e, std::sqrt(2 * 9.81 * r.drop_height_m), 1.0, p.at(kMechRestitutionExponent));
    if (has("velocity_dependent_restitution")) e = 1 - (1 - e) * std::pow(std::sqrt(2 * 9.81 * r.drop_height_m), 0.2);
    if (has("air_drag")) e *= 1 - 0.002 * r.drop_height_m;  // a small stand-in; never the truth here
    return e * e * r.drop_height_m;
  };
}

Dataset QuasiStaticSlides(unsigned seed) {
  Dataset d;
  d.test = BenchTest::kInclinedPlane;
  d.has_measured = true;
  d.csv_path = "quasi_static";
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < 40; ++k) {
    InclinedPlaneRow r;
    r.pair = Pair::kPw;
    r.added_mass_kg = 0.020 * ((k * 7) % 40) / 39.0;
    r.tilt_rate_deg_per_s = 0.5 + 4.5 * (k % 10) / 9.0;
    // Quasi-static truth: the angle is atan(mu_s) whatever the rate (no lag at all).
    r.slide_angle_deg = std::atan(0.35) * 180 / M_PI * (1 + 0.01 * noise(rng));
    r.source_line = k + 2;
    d.inclined_plane.push_back(r);
  }
  return d;
}

TEST(DiagnosisRule, ReactionTimeBelowZeroIsAFindingAboutTheBaselineNotACause) {
  const Dataset d = QuasiStaticSlides(3);
  ParameterSet base = test::Measured();
  base.pw.static_friction = 0.35;
  DiagnoseOptions o;
  const Diagnosis dg = Diagnose(d, base, AnalyticPredictor(), o);
  // The best fit of tau would be -0.12 s: inside [0, 2] s it is pinned at 0.
  const Candidate* lag = nullptr;
  for (const auto& c : dg.candidates)
    if (c.mechanism == "tilt_rate_lag") lag = &c;
  ASSERT_NE(lag, nullptr);
  EXPECT_GE(lag->fit.parameters.at(kMechTiltReactionTime), 0.0);
  EXPECT_LT(lag->fit.parameters.at(kMechTiltReactionTime), 2e-3);
  EXPECT_FALSE(lag->fit.pinned.empty());
  EXPECT_NE(dg.cause, "tilt_rate_lag");
  bool pinned_finding = false;
  for (const auto& f : dg.finding_details)
    pinned_finding = pinned_finding || (f.kind == "pinned_at_bound" && f.mechanism == "tilt_rate_lag");
  EXPECT_TRUE(pinned_finding);
  // Load-dependent friction has no load effect to find here: never the cause.
  EXPECT_NE(dg.cause, "load_dependent_friction");
  EXPECT_EQ(dg.cause, "unexplained") << dg.reason;
}

// Free fall whose truth is the free-shape law with alpha = 0.35 (outside
// Kuwabara-Kono's 1/5): the rule names restitution_power_law, reports alpha
// with an interval that contains 0.35 and excludes 0.2.
TEST(DiagnosisRule, FreeExponentRestitutionIsNamedWithItsIntervalAgainstOneFifth) {
  Dataset d;
  d.test = BenchTest::kFreeFall;
  d.has_measured = true;
  d.csv_path = "power_law";
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < 60; ++k) {
    FreeFallRow r;
    r.pair = Pair::kPw;
    r.drop_height_m = 0.05 + 0.95 * ((k * 7) % 60) / 59.0;
    const double e = 1 - 0.1 * std::pow(std::sqrt(2 * 9.81 * r.drop_height_m), 0.35);
    r.rebound_height_m = e * e * r.drop_height_m * (1 + 0.005 * noise(rng));
    d.free_fall.push_back(r);
  }
  ParameterSet base = test::Measured();
  base.pw.restitution = 0.85;
  const Diagnosis dg = Diagnose(d, base, AnalyticPredictor(), {});
  ASSERT_EQ(dg.cause, "restitution_power_law") << dg.reason;
  const double alpha = dg.extended->parameters.at(kMechRestitutionExponent);
  const double sd = dg.extended->parameter_std.at(kMechRestitutionExponent);
  EXPECT_NEAR(alpha, 0.35, 3 * sd + 1e-3);
  EXPECT_GT(alpha - 2.1 * sd, 0.2);  // 1/5 outside the 95 % interval
  EXPECT_NEAR(dg.extended->coefficient.at(Pair::kPw), 0.9, 0.003);
}

// A cause that removes most of the held-out error is named even though
// structure remains (design.md 6a): truth = Kuwabara-Kono's shape
// 1 - e = 0.1 v^(1/5) (a 7.6 % fall of e^2 over the drops) times a 1.5 %
// wiggle in the drop height that no mechanism has (a stand-in for real
// physics that is not exactly the catalog's shape), 0.3 % noise. KK removes
// most of the baseline's held-out error (expected ratio about 0.5 <= 0.707)
// and the wiggle is reported as remaining structure.
TEST(DiagnosisRule, ACauseThatRemovesMostHeldOutErrorIsNamedAndTheRestIsAFinding) {
  Dataset d;
  d.test = BenchTest::kFreeFall;
  d.has_measured = true;
  d.csv_path = "kk_plus_wiggle";
  std::mt19937_64 rng(9);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < 80; ++k) {
    FreeFallRow r;
    r.pair = Pair::kPw;
    r.drop_height_m = 0.05 + 0.95 * ((k * 7) % 80) / 79.0;
    const double v = std::sqrt(2 * 9.81 * r.drop_height_m);
    const double e = 1 - 0.1 * std::pow(v, 0.2);
    r.rebound_height_m = e * e * r.drop_height_m * (1 + 0.015 * std::sin(2 * M_PI * r.drop_height_m / 0.3)) *
                         (1 + 0.003 * noise(rng));
    d.free_fall.push_back(r);
  }
  ParameterSet base = test::Measured();
  base.pw.restitution = 0.85;
  const Diagnosis dg = Diagnose(d, base, AnalyticPredictor(), {});
  ASSERT_TRUE(dg.extended.has_value()) << dg.cause << ": " << dg.reason;
  EXPECT_EQ(dg.cause, "velocity_dependent_restitution") << dg.reason;
  EXPECT_LE(dg.extended->heldout_relative_rmse / dg.baseline.heldout_relative_rmse, 0.707);
  EXPECT_TRUE(dg.extended->structure.structured) << "the wiggle must still show";
  bool remaining = false;
  for (const auto& f : dg.finding_details) remaining = remaining || f.kind == "remaining_structure";
  EXPECT_TRUE(remaining);
  EXPECT_NEAR(dg.extended->coefficient.at(Pair::kPw), 0.9, 0.003);
}

// Air drag named on data whose sidecar lacked the air: the diagnosis says
// the defaults were used. Truth = the analytic air stand-in of
// AnalyticPredictor (e x (1 - 0.002 H)), 0.01 % noise.
TEST(DiagnosisRule, AirDragWithDefaultedAirSaysSo) {
  Dataset d;
  d.test = BenchTest::kFreeFall;
  d.has_measured = true;
  d.csv_path = "air_defaulted";
  d.defaulted = {"air.density_kg_m3 = 1.159 (reference case 'air.density', assumed)"};
  std::mt19937_64 rng(2);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < 60; ++k) {
    FreeFallRow r;
    r.pair = Pair::kPw;
    r.drop_height_m = 0.05 + 0.95 * ((k * 7) % 60) / 59.0;
    const double e = 0.9 * (1 - 0.002 * r.drop_height_m);
    r.rebound_height_m = e * e * r.drop_height_m * (1 + 1e-4 * noise(rng));
    d.free_fall.push_back(r);
  }
  ParameterSet base = test::Measured();
  base.pw.restitution = 0.88;
  const Diagnosis dg = Diagnose(d, base, AnalyticPredictor(), {});
  ASSERT_EQ(dg.cause, "air_drag") << dg.reason;
  bool said = false;
  for (const auto& f : dg.finding_details) said = said || (f.kind == "defaults" && f.text.find("air.density") != std::string::npos);
  EXPECT_TRUE(said);
}


// The full-model check of a named cause (DiagnoseOptions::dem_verifier). A
// stand-in "surrogate" whose baseline lag is 0.05 s too short (0.07 s
// instead of the 0.12 s that the stand-in "DEM" = AnalyticPredictor has)
// shows a tilt-rate trend that tilt_rate_lag (tau = 0.05 s) removes. The
// data are the DEM's baseline (no lag beyond 0.12 s) with 0.5 % noise: the
// gain is the surrogate's. Re-simulated with the DEM both fitted models are
// off: the baseline's angle is high by tau x mean rate (its mu_s absorbed
// the missing lag on average), the extension's by tau x rate, so the DEM
// gain of row i is about tau^2 (mean_rate^2 - rate_i^2), which sums to <= 0
// over rows at both ends of the rate range (the rows the surrogate's gain
// selects) up to the noise: far below the half of the surrogate's gain the
// rule asks for. No cause may be named and a surrogate_structure finding
// must say why.
// Control: the same data with a true extra lag of 0.05 s and the surrogate
// equal to the DEM: the DEM confirms the whole gain and tilt_rate_lag is
// named with tau within 0.01 s of 0.05 s.
Dataset SlidesWithLag(double extra_lag_s, unsigned seed) {
  Dataset d;
  d.test = BenchTest::kInclinedPlane;
  d.has_measured = true;
  d.csv_path = "lag";
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0, 1);
  for (int k = 0; k < 40; ++k) {
    InclinedPlaneRow r;
    r.pair = Pair::kPw;
    r.added_mass_kg = 0.020 * ((k * 7) % 40) / 39.0;
    r.tilt_rate_deg_per_s = 0.5 + 4.5 * (k % 10) / 9.0;
    r.slide_angle_deg = (std::atan(0.35) * 180 / M_PI + r.tilt_rate_deg_per_s * (kBaselineLag_s + extra_lag_s)) *
                        (1 + 0.005 * noise(rng));
    r.source_line = k + 2;
    d.inclined_plane.push_back(r);
  }
  return d;
}

TEST(DiagnosisRule, AGainTheFullModelDoesNotConfirmIsSurrogateStructureNotACause) {
  const ExtendedPredictor dem = AnalyticPredictor();
  const ExtendedPredictor surrogate = [dem](const Dataset& d, std::size_t i, const ParameterSet& s,
                                            const std::vector<std::string>& m, const std::map<std::string, double>& p) {
    return dem(d, i, s, m, p) - d.inclined_plane[i].tilt_rate_deg_per_s * 0.05;
  };
  ParameterSet base = test::Measured();
  base.pw.static_friction = 0.35;
  const Dataset d = SlidesWithLag(0.0, 11);
  DiagnoseOptions o;
  // Without the check the surrogate's gap is named as a cause.
  const Diagnosis unchecked = Diagnose(d, base, surrogate, o);
  ASSERT_EQ(unchecked.cause, "tilt_rate_lag") << unchecked.reason;
  o.dem_verifier = dem;
  o.dem_verify_rows = 12;
  const Diagnosis dg = Diagnose(d, base, surrogate, o);
  EXPECT_TRUE(dg.causes.empty()) << dg.cause << ": " << dg.reason;
  EXPECT_FALSE(dg.extended.has_value());
  ASSERT_TRUE(dg.dem_verification.has_value());
  EXPECT_FALSE(dg.dem_verification->confirmed);
  EXPECT_EQ(dg.dem_verification->rows.size(), 12u);
  EXPECT_EQ(dg.dem_verification->dem_runs, 24);
  EXPECT_GT(dg.dem_verification->surrogate_gain, 0.0);
  EXPECT_LT(dg.dem_verification->dem_gain, 0.5 * dg.dem_verification->surrogate_gain) << dg.reason;
  bool finding = false;
  for (const auto& f : dg.finding_details) finding = finding || (f.kind == "surrogate_structure" && f.mechanism == "tilt_rate_lag");
  EXPECT_TRUE(finding);
  EXPECT_NE(DiagnosisToJson(dg, d).find("\"dem_verification\""), std::string::npos);

  // Control: a real lag, surrogate = DEM.
  const Dataset real = SlidesWithLag(0.05, 11);
  const Diagnosis ok = Diagnose(real, base, dem, o);
  ASSERT_EQ(ok.cause, "tilt_rate_lag") << ok.reason;
  ASSERT_TRUE(ok.dem_verification.has_value());
  EXPECT_TRUE(ok.dem_verification->confirmed);
  EXPECT_NEAR(ok.dem_verification->dem_gain, ok.dem_verification->surrogate_gain,
              1e-9 * ok.dem_verification->surrogate_gain);
  EXPECT_NEAR(ok.extended->parameters.at(kMechTiltReactionTime), 0.05, 0.01);
}

}  // namespace
}  // namespace demcal::calib
