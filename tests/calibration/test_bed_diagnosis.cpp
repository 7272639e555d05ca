// Issue 13 point 3: the bed-level diagnosis rule on constructed studies with
// known answers. The measured U_ms (published, 14.83 / 13.21 / 11.83 m/s at
// 400 / 300 / 200 g) comes from the reference case; every study's result.json
// is written here with chosen intervals, so each verdict follows from the rule
// by hand:
//  - a candidate whose intervals contain the measured value at every load,
//    with its checks kept, is named; the effect is candidate - baseline with
//    the quadrature interval worked out below;
//  - inside at 2 of 3 loads: excluded; checks not run: unverified; checks
//    broken: breaks_checks; a load missing: incomplete;
//  - two candidates that both explain: no single cause;
//  - a baseline already inside everywhere: nothing to explain (the diagnosis
//    must find nothing in data that has no deviation);
//  - bad manifests: InputError naming file, line, key and rule.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/calib/bed_diagnosis.hpp"
#include "demcal/calib/input_error.hpp"

namespace {
using namespace demcal::calib;
namespace fs = std::filesystem;

constexpr double kMeasured[3] = {14.83, 13.21, 11.83};  // 400, 300, 200 g (reference case, published)
constexpr int kLoads[3] = {400, 300, 200};

class BedDiagnosisTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() /
            ("demcal_bed_diag_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "_" +
             ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(root_);
    fs::create_directories(root_);
  }
  void TearDown() override { fs::remove_all(root_); }

  // A study folder with a result.json: fountain U_ms u with interval [lo, hi];
  // channel and pressure not bracketed (null, with a reason).
  std::string Study(const std::string& name, int load, double u, double lo, double hi, double cg = 1.0) {
    const fs::path dir = root_ / name;
    fs::create_directories(dir);
    std::ofstream f(dir / "result.json");
    f << "{\"protocol\": \"holds\", \"load_g\": " << load << ", \"coarse_grain_ratio\": " << cg
      << ", \"parameter_set\": \"measured.toml\", \"drag_law\": \"gidaspow\", \"turbulence_model\": \"laminar\","
      << " \"n_holds\": 12, \"complete\": true, \"simulated_time_s\": 19.2, \"hold_wall_time_s_sum\": 100,"
      << " \"u_ms_estimates\": [{\"criterion\": \"fountain\", \"u_ms_m_s\": " << u << ", \"ci95_m_s\": [" << lo << ", "
      << hi << "], \"n_holds\": 12, \"transition_width_m_s\": 1.0},"
      << " {\"criterion\": \"channel\", \"u_ms_m_s\": null, \"ci95_m_s\": null, \"n_holds\": 12, \"reason\": \"all"
      << " holds on one side\"}, {\"criterion\": \"pressure\", \"u_ms_m_s\": null, \"ci95_m_s\": null, \"n_holds\":"
      << " 12}]}\n";
    return name;
  }
  std::string StudyRow(const std::string& candidate, const std::string& scale, int load, const std::string& dir) {
    return "[[study]]\ncandidate = \"" + candidate + "\"\nscale = \"" + scale + "\"\nload_g = " +
           std::to_string(load) + "\ndir = \"" + dir + "\"\n\n";
  }
  std::string Manifest(const std::string& text) {
    const fs::path p = root_ / "manifest.toml";
    std::ofstream(p) << text;
    return p.string();
  }
  // The baseline 2 m/s low at every load with +-0.5 m/s: outside everywhere.
  std::string LowBaseline() {
    std::string t;
    for (int i = 0; i < 3; ++i) {
      const double u = kMeasured[i] - 2.0;
      t += StudyRow("baseline", "full", kLoads[i], Study("b" + std::to_string(i), kLoads[i], u, u - 0.5, u + 0.5));
    }
    return t;
  }
  // A candidate study at every load: U = measured + shift[i], +-half.
  std::string Candidate(const std::string& cand, const double shift[3], double half) {
    std::string t;
    for (int i = 0; i < 3; ++i) {
      const double u = kMeasured[i] + shift[i];
      t += StudyRow(cand, "full", kLoads[i], Study(cand + std::to_string(i), kLoads[i], u, u - half, u + half));
    }
    return t;
  }
  static const BedVerdict& Verdict(const BedDiagnosis& d, const std::string& cand, const std::string& scale = "full") {
    for (const auto& v : d.verdicts)
      if (v.candidate == cand && v.scale == scale) return v;
    throw std::runtime_error("no verdict for " + cand);
  }
  static std::string Error(const std::string& manifest) {
    try {
      (void)LoadBedDiagnosisManifest(manifest);
    } catch (const demcal::InputError& e) {
      return e.what();
    }
    return "";
  }
  fs::path root_;
};

TEST_F(BedDiagnosisTest, ACandidateInsideAtEveryLoadWithItsChecksKeptIsNamedAndItsEffectIsTheQuadratureDifference) {
  const double inside[3] = {0.2, -0.3, 0.1};
  const std::string m = Manifest(LowBaseline() + Candidate("wall_friction", inside, 0.8) +
                                 "[candidate.wall_friction]\nchecks = \"kept\"\n"
                                 "checks_evidence = \"ctest -R FixedBed and the bench fits, constructed\"\n");
  const BedDiagnosisManifest man = LoadBedDiagnosisManifest(m);
  const BedDiagnosis d = DiagnoseBed(man);
  ASSERT_EQ(d.reference_loads_g, (std::vector<int>{400, 300, 200}));
  // The baseline's deviation: -2.00 [-2.50, -1.50] at every load, outside.
  int fountain_rows = 0;
  for (const auto& v : d.deviations)
    if (v.candidate == "baseline" && v.criterion == "fountain") {
      ++fountain_rows;
      EXPECT_NEAR(v.deviation_m_s, -2.0, 1e-12);
      EXPECT_NEAR(v.deviation_low_m_s, -2.5, 1e-12);
      EXPECT_NEAR(v.deviation_high_m_s, -1.5, 1e-12);
      EXPECT_FALSE(v.measured_inside);
      // The paper's CFD-DEM (14.7 / 12.3 / 9.4 m/s, published) against the
      // baseline's [measured - 2.5, measured - 1.5]: inside only at 200 g
      // (9.4 in [9.33, 10.33]).
      const double paper = v.load_g == 400 ? 14.7 : v.load_g == 300 ? 12.3 : 9.4;
      EXPECT_NEAR(v.paper_cfd_dem_m_s, paper, 1e-12);
      EXPECT_EQ(v.paper_cfd_dem_inside, v.load_g == 200) << v.load_g;
    } else if (v.criterion != "fountain") {
      EXPECT_FALSE(v.bracketed);  // null in the study: no deviation invented
    }
  EXPECT_EQ(fountain_rows, 3);
  const BedVerdict& v = Verdict(d, "wall_friction");
  EXPECT_EQ(v.verdict, "named") << v.why;
  // Its intervals are +-0.8 m/s: wider than the 0.3 m/s target, said so.
  EXPECT_NEAR(v.max_ci95_half_width_m_s, 0.8, 1e-9);
  EXPECT_NE(v.why.find("weak evidence: its intervals are up to 0.80 m/s half-width"), std::string::npos) << v.why;
  ASSERT_EQ(v.effects.size(), 3u);
  // 400 g: effect (14.83 + 0.2) - (14.83 - 2) = 2.2; sides hypot(0.8, 0.5) = 0.9434.
  EXPECT_NEAR(v.effects[0].effect_m_s, 2.2, 1e-9);
  EXPECT_NEAR(v.effects[0].effect_low_m_s, 2.2 - std::sqrt(0.64 + 0.25), 1e-9);
  EXPECT_NEAR(v.effects[0].effect_high_m_s, 2.2 + std::sqrt(0.64 + 0.25), 1e-9);
  EXPECT_TRUE(v.effects[0].resolved);
  EXPECT_TRUE(v.effects[0].toward_measured);
  EXPECT_TRUE(v.effects[0].inside_after);
  ASSERT_EQ(d.conclusions.size(), 1u);  // only full-scale studies
  EXPECT_EQ(d.conclusions[0].cause, "wall_friction");
  EXPECT_EQ(d.conclusions[0].loads_outside, (std::vector<int>{400, 300, 200}));
  // Every other catalog candidate: not run.
  EXPECT_EQ(Verdict(d, "grid").verdict, "not_run");
  // JSON and markdown carry the same verdict.
  const nlohmann::json j = ToJson(d, man);
  EXPECT_EQ(j["conclusions"][0]["cause"], "wall_friction");
  EXPECT_NE(BedDiagnosisMarkdown(d, man).find("| wall_friction | full | named |"), std::string::npos);
}

// The gain per load (issue 13: before / after deviation with intervals):
// the baseline's deviation -2.00 [-2.50, -1.50] at every load; a candidate at
// measured + {+0.2, -0.3, -2.6} +- 0.8: after +0.20 [-0.60, +1.00], -0.30
// [-1.10, +0.50], -2.60 [-3.40, -1.80]; gain |before| - |after| = 1.8, 1.7,
// -0.6 (at 200 g the candidate overshoots the other way: further off, a
// negative gain). Rows only where both studies exist.
TEST_F(BedDiagnosisTest, GainPerLoadIsTheBeforeAndAfterDeviationWithTheirIntervals) {
  const double shift[3] = {0.2, -0.3, -2.6};
  const BedDiagnosisManifest man = LoadBedDiagnosisManifest(Manifest(LowBaseline() + Candidate("turbulence", shift, 0.8)));
  const BedDiagnosis d = DiagnoseBed(man);
  ASSERT_EQ(d.gains.size(), 3u);
  const double gain[3] = {1.8, 1.7, -0.6};
  for (int i = 0; i < 3; ++i) {
    const auto& g = d.gains[i];
    EXPECT_EQ(g.candidate, "turbulence");
    EXPECT_EQ(g.scale, "full");
    EXPECT_EQ(g.load_g, kLoads[i]);
    EXPECT_NEAR(g.before_m_s, -2.0, 1e-9);
    EXPECT_NEAR(g.before_low_m_s, -2.5, 1e-9);
    EXPECT_NEAR(g.before_high_m_s, -1.5, 1e-9);
    EXPECT_NEAR(g.after_m_s, shift[i], 1e-9);
    EXPECT_NEAR(g.after_low_m_s, shift[i] - 0.8, 1e-9);
    EXPECT_NEAR(g.after_high_m_s, shift[i] + 0.8, 1e-9);
    EXPECT_NEAR(g.gain_m_s, gain[i], 1e-9);
    EXPECT_FALSE(g.inside_before);
    EXPECT_EQ(g.inside_after, i < 2);
    EXPECT_FALSE(g.derived);
  }
  const nlohmann::json j = ToJson(d, man);
  ASSERT_EQ(j["gains"].size(), 3u);
  EXPECT_NEAR(j["gains"][2]["gain_m_s"].get<double>(), -0.6, 1e-9);
  EXPECT_EQ(j["gains"][2]["criterion"], "fountain");
  const std::string md = BedDiagnosisMarkdown(d, man);
  EXPECT_NE(md.find("| turbulence | full | 300 | -2.00 [-2.50, -1.50] | -0.30 [-1.10, +0.50] | +1.70 | no / yes |"),
            std::string::npos)
      << md;
}

TEST_F(BedDiagnosisTest, InsideAtTwoOfThreeLoadsIsExcludedAndUncheckedOrBrokenChecksAreNotNamed) {
  const double two_of_three[3] = {0.1, 0.0, -1.5};  // 200 g: 11.83 - 1.5 +- 0.5 misses
  const double inside[3] = {0.0, 0.1, -0.1};
  const std::string m =
      Manifest(LowBaseline() + Candidate("rolling_friction", two_of_three, 0.5) + Candidate("turbulence", inside, 0.5) +
               Candidate("grid", inside, 0.5) +
               "[candidate.grid]\nchecks = \"broken\"\nchecks_evidence = \"constructed: the fixed bed 9 % off\"\n");
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(m));
  EXPECT_EQ(Verdict(d, "rolling_friction").verdict, "excluded");
  EXPECT_NE(Verdict(d, "rolling_friction").why.find("1 of 3 loads run"), std::string::npos) << Verdict(d, "rolling_friction").why;
  EXPECT_EQ(Verdict(d, "turbulence").verdict, "unverified");  // checks default: not_run
  EXPECT_EQ(Verdict(d, "grid").verdict, "breaks_checks");
  EXPECT_TRUE(d.conclusions[0].cause.empty());
  // turbulence is inside everywhere but unverified: the summary says so
  // rather than "unexplained".
  EXPECT_NE(d.conclusions[0].summary.find("no cause named yet: turbulence bring(s) every load inside, unverified"),
            std::string::npos)
      << d.conclusions[0].summary;
}

// A candidate named from intervals at or below the 0.3 m/s target carries
// no "weak evidence" note; its widest half-width is reported (0.25 here).
TEST_F(BedDiagnosisTest, ANamingFromIntervalsWithinTheTargetIsNotMarkedWeak) {
  const double inside[3] = {0.1, -0.1, 0.0};
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(
      LowBaseline() + Candidate("wall_friction", inside, 0.25) +
      "[candidate.wall_friction]\nchecks = \"kept\"\nchecks_evidence = \"constructed\"\n")));
  const BedVerdict& v = Verdict(d, "wall_friction");
  EXPECT_EQ(v.verdict, "named") << v.why;
  EXPECT_NEAR(v.max_ci95_half_width_m_s, 0.25, 1e-9);
  EXPECT_EQ(v.why.find("weak evidence"), std::string::npos) << v.why;
}

TEST_F(BedDiagnosisTest, AMissingLoadIsIncompleteAndTwoExplainingCandidatesNameNoSingleCause) {
  const double inside[3] = {0.0, 0.1, -0.1};
  std::string t = LowBaseline() + Candidate("wall_friction", inside, 0.5) + Candidate("turbulence", inside, 0.5);
  // drag_high_voidage at 400 and 300 g only.
  t += StudyRow("drag_high_voidage", "full", 400, Study("dh0", 400, 14.8, 14.3, 15.3));
  t += StudyRow("drag_high_voidage", "full", 300, Study("dh1", 300, 13.2, 12.7, 13.7));
  t += "[candidate.wall_friction]\nchecks = \"kept\"\nchecks_evidence = \"constructed\"\n"
       "[candidate.turbulence]\nchecks = \"kept\"\nchecks_evidence = \"constructed\"\n";
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(t)));
  const BedVerdict& dh = Verdict(d, "drag_high_voidage");
  EXPECT_EQ(dh.verdict, "incomplete");
  EXPECT_EQ(dh.missing_loads, (std::vector<int>{200}));
  // A candidate run at one load only, outside there: excluded already (every load must be inside).
  std::string t2 = LowBaseline() + StudyRow("grid", "full", 400, Study("g0", 400, 13.0, 12.5, 13.5));
  const BedDiagnosis d2 = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(t2)));
  const BedVerdict& g = Verdict(d2, "grid");
  EXPECT_EQ(g.verdict, "excluded") << g.why;
  EXPECT_NE(g.why.find("1 of 1 loads run (not run at 300, 200 g)"), std::string::npos) << g.why;
  EXPECT_EQ(Verdict(d, "wall_friction").verdict, "named");
  EXPECT_EQ(Verdict(d, "turbulence").verdict, "named");
  EXPECT_TRUE(d.conclusions[0].cause.empty());
  EXPECT_NE(d.conclusions[0].summary.find("not separated"), std::string::npos) << d.conclusions[0].summary;
}

TEST_F(BedDiagnosisTest, ABaselineInsideItsIntervalsEverywhereLeavesNothingToExplain) {
  std::string t;
  for (int i = 0; i < 3; ++i)
    t += StudyRow("baseline", "full", kLoads[i],
                  Study("b" + std::to_string(i), kLoads[i], kMeasured[i] - 0.2, kMeasured[i] - 0.9, kMeasured[i] + 0.6));
  const double inside[3] = {0.0, 0.0, 0.0};
  t += Candidate("wall_friction", inside, 0.5) +
       "[candidate.wall_friction]\nchecks = \"kept\"\nchecks_evidence = \"constructed\"\n";
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(t)));
  EXPECT_TRUE(d.conclusions[0].loads_outside.empty());
  EXPECT_EQ(Verdict(d, "wall_friction").verdict, "excluded");
  EXPECT_NE(Verdict(d, "wall_friction").why.find("nothing to explain"), std::string::npos);
  EXPECT_TRUE(d.conclusions[0].cause.empty());
  // The effect is small and not resolved from zero: 0.2 +- hypot(0.5, 0.6 or 0.7).
  EXPECT_FALSE(Verdict(d, "wall_friction").effects[0].resolved);
}

TEST_F(BedDiagnosisTest, QuickMinusFullOffsetIsReportedPerLoadWithItsInterval) {
  std::string t = StudyRow("baseline", "full", 400, Study("f", 400, 12.4, 11.1, 13.4)) +
                  StudyRow("baseline", "quick", 400, Study("q", 400, 13.0, 12.0, 13.7, 1.5));
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(t)));
  ASSERT_EQ(d.quick_minus_full.size(), 1u);  // only the fountain is bracketed in both
  const auto& o = d.quick_minus_full[0];
  EXPECT_NEAR(o.offset_m_s, 0.6, 1e-9);
  EXPECT_NEAR(o.low_m_s, 0.6 - std::hypot(1.0, 1.0), 1e-9);   // quick's lower side 1.0, full's upper 1.0
  EXPECT_NEAR(o.high_m_s, 0.6 + std::hypot(0.7, 1.3), 1e-9);  // quick's upper 0.7, full's lower 1.3
  EXPECT_FALSE(o.resolved);
  ASSERT_EQ(d.conclusions.size(), 2u);
  EXPECT_NE(d.conclusions[0].summary.find("no baseline at 300, 200 g"), std::string::npos) << d.conclusions[0].summary;
}

TEST_F(BedDiagnosisTest, LoadTrendIsTheRelativeDeviationAtTheLightestLoadMinusTheHeaviestWithItsInterval) {
  // 400 g: 12.83 [12.33, 13.83] against 14.83: -13.486 % [-16.858, -6.743];
  // 200 g:  8.83 [ 8.33,  9.33] against 11.83: -25.359 % [-29.586, -21.133].
  std::string t = StudyRow("baseline", "quick", 400, Study("h", 400, 12.83, 12.33, 13.83, 1.5)) +
                  StudyRow("baseline", "quick", 200, Study("l", 200, 8.83, 8.33, 9.33, 1.5));
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(t)));
  ASSERT_EQ(d.load_trends.size(), 1u);
  const auto& tr = d.load_trends[0];
  EXPECT_EQ(tr.light_load_g, 200);
  EXPECT_EQ(tr.heavy_load_g, 400);
  const double dl = 100 * (8.83 / 11.83 - 1), dh = 100 * (12.83 / 14.83 - 1);
  EXPECT_NEAR(tr.trend_points, dl - dh, 1e-9);                                    // -11.87 points
  EXPECT_NEAR(tr.low_points, dl - dh - std::hypot(100 * 0.5 / 11.83, 100 * 1.0 / 14.83), 1e-9);
  EXPECT_NEAR(tr.high_points, dl - dh + std::hypot(100 * 0.5 / 11.83, 100 * 0.5 / 14.83), 1e-9);
  EXPECT_TRUE(tr.resolved);  // [-19.8, -5.6]: excludes 0
  // The paper's CFD-DEM, from the published values: (9.4 / 11.83 - 1) - (14.7 / 14.83 - 1) = -19.66 points.
  EXPECT_NEAR(d.paper_cfd_dem_trend_points, 100 * (9.4 / 11.83 - 14.7 / 14.83), 1e-9);
}

TEST_F(BedDiagnosisTest, BadManifestsNameFileLineKeyAndRule) {
  const std::string ok = Study("ok", 400, 12.4, 11.1, 13.4);
  auto err = [&](const std::string& text) { return Error(Manifest(text)); };
  std::string e = err(StudyRow("friction_of_the_moon", "full", 400, ok));
  EXPECT_NE(e.find("manifest.toml:1: key 'study.candidate' = \"friction_of_the_moon\": unknown candidate"),
            std::string::npos) << e;
  e = err(StudyRow("baseline", "medium", 400, ok));
  EXPECT_NE(e.find("key 'study.scale' = \"medium\": must be full or quick"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 250, ok));
  EXPECT_NE(e.find("key 'study.load_g' = 250: must be a load of the reference case"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 300, ok));  // the study is a 400 g one
  EXPECT_NE(e.find("key 'study.load_g' = 300: differs from the study's own load_g 400"), std::string::npos) << e;
  e = err(StudyRow("baseline", "quick", 400, ok));  // coarse-grain ratio 1
  EXPECT_NE(e.find("key 'study.scale' = \"quick\": differs from the study's coarse-grain ratio 1 (full)"),
            std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 400, "no_such_dir"));
  EXPECT_NE(e.find("has no result.json"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 400, ok) + StudyRow("baseline", "full", 400, ok));
  EXPECT_NE(e.find("a second study of baseline, full, 400 g"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 400, ok) + "[candidate.grid]\nchecks = \"kept\"\n");
  EXPECT_NE(e.find("candidate.grid.checks_evidence"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 400, ok) + "[candidate.grid]\nchecks = \"maybe\"\n");
  EXPECT_NE(e.find("key 'candidate.grid.checks' = \"maybe\": must be kept, broken or not_run"), std::string::npos) << e;
  e = err(StudyRow("baseline", "full", 400, ok) + "[candidate.new_thing]\nchecks = \"not_run\"\n");
  EXPECT_NE(e.find("candidate.new_thing.mechanism"), std::string::npos) << e;
  e = err("primary_criterion = \"colour\"\n" + StudyRow("baseline", "full", 400, ok));
  EXPECT_NE(e.find("manifest.toml:1: key 'primary_criterion' = \"colour\""), std::string::npos) << e;
  e = err("primary_criterion = \"fountain\"\n");
  EXPECT_NE(e.find("key 'study'"), std::string::npos) << e;
  std::ofstream(root_ / "ok" / "result.json") << "{\"protocol\": \"ramp\"}";
  e = err(StudyRow("baseline", "full", 400, ok));
  EXPECT_NE(e.find("not the result of a holds study"), std::string::npos) << e;
}

TEST_F(BedDiagnosisTest, ADeclaredCandidateJoinsTheCatalog) {
  const double inside[3] = {0.0, 0.1, -0.1};
  const std::string m = Manifest(LowBaseline() + Candidate("screen_resistance", inside, 0.5) +
                                 "[candidate.screen_resistance]\nmechanism = \"the retention screen's drop\"\n"
                                 "extension = \"a screen loss coefficient\"\nchecks = \"kept\"\n"
                                 "checks_evidence = \"constructed\"\n");
  const BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(m));
  EXPECT_EQ(Verdict(d, "screen_resistance").verdict, "named");
}

// The velocity reference section: every U is referred to the Venturi inlet,
// whose diameter is assumed. 1 in Schedule 40 PVC has an inner diameter of
// 26.64 mm, Schedule 80 24.30 mm (pipe tables, the geometry files' own
// entries), so at equal flow rate the candidate's U is (26.64 / 24.30)^2 the
// shipped geometry's, and a study derived from the baseline's carries every
// U_ms, interval bound and width times that factor.
constexpr double kSchedule80Scale = (26.64 / 24.30) * (26.64 / 24.30);  // 1.2019

class BedDiagnosisRescaleTest : public BedDiagnosisTest {
 protected:
  // Baseline studies (full scale) at U = (measured + shift[i]) / f, +-half / f:
  // the rescale by f lands them at measured + shift[i], +-half.
  std::string BaselineBelowBy(const double shift[3], double half) {
    std::string t;
    for (int i = 0; i < 3; ++i) {
      const double u = (kMeasured[i] + shift[i]) / kSchedule80Scale, h = half / kSchedule80Scale;
      t += StudyRow("baseline", "full", kLoads[i], Study("b" + std::to_string(i), kLoads[i], u, u - h, u + h));
    }
    return t;
  }
  static constexpr const char* kDerive =
      "[candidate.velocity_reference_section]\nderive_from_baseline = true\nchecks = \"kept\"\n"
      "checks_evidence = \"constructed\"\n";
};

TEST_F(BedDiagnosisRescaleTest, DerivedStudiesCarryTheBaselinesEstimatesTimesTheSectionRatioAndAreNotNamedUnchecked) {
  const double zero[3] = {0.0, 0.0, 0.0};
  const BedDiagnosisManifest man = LoadBedDiagnosisManifest(Manifest(BaselineBelowBy(zero, 0.5) + kDerive));
  const BedDiagnosis d = DiagnoseBed(man);
  int derived = 0;
  for (const auto& s : man.studies)
    if (s.candidate == "velocity_reference_section") {
      ++derived;
      EXPECT_TRUE(s.derived);
      EXPECT_NEAR(s.u_scale, kSchedule80Scale, 2e-4);  // the files' radii are rounded to 10 um
      const int i = s.load_g == 400 ? 0 : s.load_g == 300 ? 1 : 2;
      const auto* e = s.Find("fountain");
      ASSERT_NE(e, nullptr);
      EXPECT_NEAR(e->u_ms_m_s, kMeasured[i], 2e-3);
      EXPECT_NEAR(e->ci_high_m_s - e->ci_low_m_s, 1.0, 2e-4);
      EXPECT_NEAR(e->transition_width_m_s, 1.0 * kSchedule80Scale, 2e-4);  // the study's width 1.0 m/s, scaled
      EXPECT_FALSE(s.Find("channel")->bracketed);  // null stays null
    }
  EXPECT_EQ(derived, 3);
  for (const auto& v : d.deviations)
    if (v.candidate == "velocity_reference_section" && v.criterion == "fountain") {
      EXPECT_TRUE(v.derived);
      EXPECT_TRUE(v.measured_inside);
    }
  const BedVerdict& v = Verdict(d, "velocity_reference_section");
  EXPECT_EQ(v.verdict, "unverified") << v.why;  // inside everywhere, but no run checks the rescale
  EXPECT_NE(v.why.find("not checked by a run"), std::string::npos) << v.why;
  // The effect of a derived study is exactly (f - 1) x the baseline's.
  ASSERT_EQ(v.effects.size(), 3u);
  for (const auto& f : v.effects) {
    const int i = f.load_g == 400 ? 0 : f.load_g == 300 ? 1 : 2;
    const double b = kMeasured[i] / kSchedule80Scale;
    EXPECT_NEAR(f.effect_m_s, (kSchedule80Scale - 1) * b, 3e-3);
    EXPECT_NEAR(f.effect_high_m_s - f.effect_low_m_s, (kSchedule80Scale - 1) / kSchedule80Scale, 1e-3);
  }
  EXPECT_NE(d.conclusions[0].summary.find("no cause named yet: velocity_reference_section"), std::string::npos)
      << d.conclusions[0].summary;
  // Without derive_from_baseline nothing is derived.
  const BedDiagnosisManifest plain = LoadBedDiagnosisManifest(Manifest(BaselineBelowBy(zero, 0.5)));
  for (const auto& s : plain.studies) EXPECT_FALSE(s.derived);
  EXPECT_EQ(Verdict(DiagnoseBed(plain), "velocity_reference_section").verdict, "not_run");
}

TEST_F(BedDiagnosisRescaleTest, ARunThatAgreesWithItsPredictionNamesItAndOneThatDisagreesLeavesItUnverified) {
  const double zero[3] = {0.0, 0.0, 0.0};
  // A run at 400 g at measured + 0.1 +- 0.6: the prediction (measured +- 0.5)
  // agrees (difference 0.1, interval about +-0.78).
  std::string agree = BaselineBelowBy(zero, 0.5) + kDerive +
                      StudyRow("velocity_reference_section", "full", 400,
                               Study("run400", 400, kMeasured[0] + 0.1, kMeasured[0] - 0.5, kMeasured[0] + 0.7));
  BedDiagnosis d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(agree)));
  ASSERT_EQ(d.rescale_checks.size(), 1u);
  EXPECT_TRUE(d.rescale_checks[0].consistent);
  EXPECT_NEAR(d.rescale_checks[0].difference_m_s, 0.1, 3e-3);
  EXPECT_EQ(Verdict(d, "velocity_reference_section").verdict, "named") << Verdict(d, "velocity_reference_section").why;
  EXPECT_NE(Verdict(d, "velocity_reference_section").why.find("an assumed dimension"), std::string::npos);
  // The prediction at 400 g 1.0 m/s low and narrow (+-0.1), the run at the
  // measured value +-0.3: inside, but 1.0 [0.68, 1.32] away from its
  // prediction, so the derived studies at the other loads do not stand.
  const double low400[3] = {-1.0, 0.0, 0.0};
  std::string disagree = BaselineBelowBy(low400, 0.1) + kDerive +
                         StudyRow("velocity_reference_section", "full", 400,
                                  Study("run400", 400, kMeasured[0], kMeasured[0] - 0.3, kMeasured[0] + 0.3));
  d = DiagnoseBed(LoadBedDiagnosisManifest(Manifest(disagree)));
  ASSERT_EQ(d.rescale_checks.size(), 1u);
  EXPECT_FALSE(d.rescale_checks[0].consistent);
  EXPECT_NEAR(d.rescale_checks[0].difference_low_m_s, 1.0 - std::hypot(0.3, 0.1), 3e-3);
  EXPECT_EQ(Verdict(d, "velocity_reference_section").verdict, "unverified");
  EXPECT_NE(Verdict(d, "velocity_reference_section").why.find("disagrees with its derived prediction"),
            std::string::npos);
}

TEST_F(BedDiagnosisRescaleTest, ARescaleGeometryThatChangesMoreThanTheInletIsRefused) {
  const double zero[3] = {0.0, 0.0, 0.0};
  const std::string throat =
      std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/spouted_bed/candidates/geometry_throat_20mm.toml";
  std::string e = Error(Manifest(BaselineBelowBy(zero, 0.5) +
                                 "[candidate.wider_throat]\nmechanism = \"m\"\nextension = \"x\"\n"
                                 "rescale_geometry = \"" + throat + "\"\n"));
  EXPECT_NE(e.find("key 'candidate.wider_throat.rescale_geometry'"), std::string::npos) << e;
  EXPECT_NE(e.find("must differ from the shipped geometry only in the Venturi inlet diameter"), std::string::npos) << e;
  e = Error(Manifest(BaselineBelowBy(zero, 0.5) + "[candidate.grid]\nderive_from_baseline = true\n"));
  EXPECT_NE(e.find("key 'candidate.grid.derive_from_baseline' = true: needs a velocity rescale"), std::string::npos) << e;
  e = Error(Manifest(BaselineBelowBy(zero, 0.5) + "[candidate.velocity_reference_section]\nderive_from_baseline = 1\n"));
  EXPECT_NE(e.find("must be true or false"), std::string::npos) << e;
}

TEST(BedDiagnosisShipped, TheShippedManifestReadsItsStudies) {
  const BedDiagnosisManifest m =
      LoadBedDiagnosisManifest(std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/spouted_bed/bed_diagnosis.toml");
  ASSERT_GE(m.studies.size(), 2u);
  for (const auto& s : m.studies) {
    EXPECT_GE(s.n_holds, 10) << s.dir;
    ASSERT_NE(s.Find("fountain"), nullptr) << s.dir;
  }
}

}  // namespace
