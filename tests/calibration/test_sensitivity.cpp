// Sensitivity engine: Morris and OAT statistics on closed-form functions with
// known effects, the deterministic point list and its ids, point files,
// resume, a two-"rank" split (threads with a barrier) and NaN outputs.
#include <gtest/gtest.h>

#include <atomic>
#include <barrier>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/sensitivity.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

StudyDesign ThreeFactorDesign() {
  StudyDesign d;
  d.factors = {{"a", 1.0, 0.5, 1.5}, {"b", 0.2, 0.1, 0.4}, {"c", 3.0, 2.0, 5.0}};
  d.trajectories = 12;
  d.levels = 4;
  d.seed = 7;
  d.context = "test";
  d.output_names = {"y"};
  return d;
}

// Evaluates every point of the plan in memory (no files).
std::vector<std::optional<PointRecord>> EvaluateAll(const StudyPlan& plan, const Evaluator& f) {
  std::vector<std::optional<PointRecord>> out;
  for (const auto& p : plan.points) {
    PointRecord r;
    r.id = p.id;
    r.x = p.x;
    r.outputs = f(p.x);
    out.push_back(r);
  }
  return out;
}

fs::path FreshDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("demcal_sens_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(Sensitivity, MorrisOfLinearFunctionIsCoefficientTimesRange) {
  StudyDesign d = ThreeFactorDesign();
  d.oat = false;
  const std::vector<double> a{2.0, -3.0, 0.5};
  const StudyPlan plan = PlanStudy(d);
  // r trajectories of k + 1 points; a point that two trajectories share (a
  // small grid: 4^3 nodes) is one point, evaluated once.
  ASSERT_EQ(plan.morris_points.size(), static_cast<std::size_t>(d.trajectories));
  for (const auto& t : plan.morris_points) EXPECT_EQ(t.size(), 4u);
  EXPECT_LE(plan.points.size(), static_cast<std::size_t>(d.trajectories * 4));
  const auto res = AnalyseStudy(d, plan, EvaluateAll(plan, [&](const Factors& x) {
    return Outputs{{"y", a[0] * x.values[0] + a[1] * x.values[1] + a[2] * x.values[2] + 4.0}};
  }));
  ASSERT_TRUE(res.has_morris);
  EXPECT_DOUBLE_EQ(res.morris_delta, 2.0 / 3.0);
  for (std::size_t i = 0; i < 3; ++i) {
    const double expected = a[i] * (d.factors[i].high - d.factors[i].low);
    EXPECT_NEAR(res.morris[i].mu.at("y"), expected, 1e-12) << i;
    EXPECT_NEAR(res.morris[i].mu_star.at("y"), std::abs(expected), 1e-12) << i;
    EXPECT_NEAR(res.morris[i].sigma.at("y"), 0.0, 1e-12) << i;
    EXPECT_EQ(res.morris[i].n_effects.at("y"), d.trajectories);
  }
}

TEST(Sensitivity, MorrisSigmaIsNonzeroOnlyForInteractingFactors) {
  StudyDesign d = ThreeFactorDesign();
  d.oat = false;
  d.output_names = {"y"};
  const StudyPlan plan = PlanStudy(d);
  // y = a + 10 a b + c: a and b interact, c does not.
  const auto res = AnalyseStudy(d, plan, EvaluateAll(plan, [](const Factors& x) {
    return Outputs{{"y", x.values[0] + 10.0 * x.values[0] * x.values[1] + x.values[2]}};
  }));
  EXPECT_GT(res.morris[0].sigma.at("y"), 0.05);
  EXPECT_GT(res.morris[1].sigma.at("y"), 0.05);
  EXPECT_NEAR(res.morris[2].sigma.at("y"), 0.0, 1e-12);
  EXPECT_NEAR(res.morris[2].mu_star.at("y"), 3.0, 1e-12);
  // The mean effect of a over the grid: (1 + 10 E[b]) (high - low) with
  // b on the sampled levels; between the extremes of b.
  EXPECT_GT(res.morris[0].mu.at("y"), 1.0 * (1 + 10 * 0.1));
  EXPECT_LT(res.morris[0].mu.at("y"), 1.0 * (1 + 10 * 0.4));
}

TEST(Sensitivity, OatDerivativeIsExactForQuadraticEvenOnUnequalSpacing) {
  StudyDesign d = ThreeFactorDesign();
  d.morris = false;
  d.factors[1] = {"b", 0.2, 0.15, 0.4};   // unequal spacing around the base
  const StudyPlan plan = PlanStudy(d);
  EXPECT_EQ(plan.points.size(), 7u);       // base + 2 per factor
  // y = 3 a^2 + a b - 2 b^2 + c^2 + 1; dy/da = 6a + b, dy/db = a - 4b, dy/dc = 2c.
  auto f = [](const Factors& x) {
    const double a = x.values[0], b = x.values[1], c = x.values[2];
    return Outputs{{"y", 3 * a * a + a * b - 2 * b * b + c * c + 1}};
  };
  const auto res = AnalyseStudy(d, plan, EvaluateAll(plan, f));
  const double a = 1.0, b = 0.2, c = 3.0;
  const double y0 = 3 * a * a + a * b - 2 * b * b + c * c + 1;
  EXPECT_NEAR(res.oat[0].derivative.at("y"), 6 * a + b, 1e-12);
  EXPECT_NEAR(res.oat[1].derivative.at("y"), a - 4 * b, 1e-12);
  EXPECT_NEAR(res.oat[2].derivative.at("y"), 2 * c, 1e-12);
  EXPECT_NEAR(res.oat[2].normalised.at("y"), 2 * c * c / y0, 1e-12);
  EXPECT_NEAR(res.oat_base.at("y"), y0, 1e-12);
  EXPECT_FALSE(res.oat[0].one_sided);
}

TEST(Sensitivity, OatIsOneSidedWhenTheBaseSitsAtAnEndOfTheRange) {
  StudyDesign d = ThreeFactorDesign();
  d.morris = false;
  d.factors[0] = {"a", 1.0, 0.9, 1.0};   // e.g. restitution 1 clipped
  const StudyPlan plan = PlanStudy(d);
  EXPECT_EQ(plan.points.size(), 6u);      // the high point of a is the base point
  const auto res = AnalyseStudy(d, plan, EvaluateAll(plan, [](const Factors& x) {
    return Outputs{{"y", 5 * x.values[0]}};
  }));
  EXPECT_TRUE(res.oat[0].one_sided);
  EXPECT_NEAR(res.oat[0].derivative.at("y"), 5.0, 1e-12);
}

TEST(Sensitivity, DragLawsAreComparedAtTheBasePoint) {
  StudyDesign d = ThreeFactorDesign();
  d.morris = false;
  d.drag_laws = {"gidaspow", "wen_yu", "beetstra"};
  d.output_names = AnalyticOutputNames();
  const StudyPlan plan = PlanStudy(d);
  ASSERT_EQ(plan.oat_drag.size(), 3u);
  const auto res = AnalyseStudy(d, plan, EvaluateAll(plan, MakeAnalyticEvaluator(d.factors, d.drag_laws)));
  ASSERT_EQ(res.drag_laws.size(), 2u);
  EXPECT_EQ(res.drag_laws[0].drag_law, "wen_yu");
  EXPECT_NEAR(res.drag_laws[0].difference.at("linear"), 0.5, 1e-12);
  EXPECT_NEAR(res.drag_laws[1].difference.at("linear"), 1.0, 1e-12);
  EXPECT_NEAR(res.drag_laws[1].difference.at("quadratic"), 0.0, 1e-12);
  // Morris alone still plans the drag-law points (the law is not a Morris factor).
  d.oat = false;
  d.morris = true;
  EXPECT_EQ(PlanStudy(d).oat_drag.size(), 3u);
}

TEST(Sensitivity, PointListAndIdsAreDeterministic) {
  const StudyDesign d = ThreeFactorDesign();
  const StudyPlan p1 = PlanStudy(d), p2 = PlanStudy(d);
  ASSERT_EQ(p1.points.size(), p2.points.size());
  std::set<std::string> ids;
  for (std::size_t i = 0; i < p1.points.size(); ++i) {
    EXPECT_EQ(p1.points[i].id, p2.points[i].id);
    EXPECT_EQ(p1.points[i].x.values, p2.points[i].x.values);
    EXPECT_EQ(p1.points[i].id.size(), 16u);
    ids.insert(p1.points[i].id);
  }
  EXPECT_EQ(ids.size(), p1.points.size());   // distinct points, distinct ids
  // A golden id: changes only if the id definition changes (which would make
  // old point files unusable for resume).
  Factors x{{"a", "b"}, {0.5, 0.25}, "gidaspow"};
  EXPECT_EQ(PointId("ctx", x), "8e78e9f1ed072c18");
  Factors y = x;
  y.values[1] = std::nextafter(0.25, 1.0);
  EXPECT_NE(PointId("ctx", y), PointId("ctx", x));
  EXPECT_NE(PointId("ctx2", x), PointId("ctx", x));
  y = x;
  y.drag_law = "wen_yu";
  EXPECT_NE(PointId("ctx", y), PointId("ctx", x));
  // Another seed, other trajectories.
  StudyDesign d3 = d;
  d3.seed = 8;
  const StudyPlan p3 = PlanStudy(d3);
  EXPECT_NE(p3.points.back().id, p1.points.back().id);
}

TEST(Sensitivity, PointRecordRoundTripsWithNaN) {
  PointRecord r;
  r.id = "0123456789abcdef";
  r.x = Factors{{"a", "b"}, {0.1, 1.0 / 3.0}, "wen_yu"};
  r.outputs = {{"u", 1.25}, {"v", kNaN}};
  r.rank = 1;
  const PointRecord back = ParsePointRecord(PointRecordJson(r));
  EXPECT_EQ(back.x.values, r.x.values);   // exact
  EXPECT_EQ(back.x.drag_law, "wen_yu");
  EXPECT_EQ(back.outputs.at("u"), 1.25);
  EXPECT_TRUE(std::isnan(back.outputs.at("v")));
  EXPECT_EQ(back.rank, 1);
  EXPECT_THROW(ParsePointRecord("{\"id\": "), std::exception);
}

TEST(Sensitivity, ResumeSkipsPointsWhoseFilesExist) {
  const fs::path dir = FreshDir("resume");
  StudyDesign d = ThreeFactorDesign();
  d.output_names = AnalyticOutputNames();
  const StudyPlan plan = PlanStudy(d);
  const int n = static_cast<int>(plan.points.size());
  std::atomic<int> calls{0};
  const Evaluator analytic = MakeAnalyticEvaluator(d.factors, d.drag_laws);
  Evaluator counted = [&](const Factors& x) {
    ++calls;
    return analytic(x);
  };
  std::vector<std::string> log;
  EvaluateOptions o;
  o.out_dir = dir.string();
  o.stop_after = 5;
  o.log = [&](const std::string& s) { log.push_back(s); };
  const EvaluateReport r1 = EvaluateStudyPoints(plan, counted, StudyComm{}, o);
  EXPECT_EQ(r1.n_computed, 5);
  EXPECT_TRUE(r1.stopped_early);
  EXPECT_EQ(calls.load(), 5);
  const auto first = ReadPointRecords(plan, o.out_dir);
  const auto mtime0 = fs::last_write_time(dir / "points" / (plan.points[0].id + ".json"));
  EXPECT_TRUE(AnalyseStudy(d, plan, first).n_missing == n - 5);

  // A stray temporary file (a killed write) is ignored and cleaned up.
  std::ofstream(dir / "points" / ("." + plan.points[6].id + ".json.tmp.999")) << "{ half";
  o.stop_after = 0;
  log.clear();
  const EvaluateReport r2 = EvaluateStudyPoints(plan, counted, StudyComm{}, o);
  EXPECT_EQ(r2.n_done_before, 5);
  EXPECT_EQ(r2.n_computed, n - 5);
  EXPECT_EQ(calls.load(), n);   // no point computed twice
  ASSERT_FALSE(log.empty());
  EXPECT_EQ(log[0], "resuming: 5 of " + std::to_string(n) + " points already done");
  EXPECT_EQ(fs::last_write_time(dir / "points" / (plan.points[0].id + ".json")), mtime0);
  EXPECT_FALSE(fs::exists(dir / "points" / ("." + plan.points[6].id + ".json.tmp.999")));

  // A third run computes nothing; the results equal an uninterrupted run's.
  const EvaluateReport r3 = EvaluateStudyPoints(plan, counted, StudyComm{}, o);
  EXPECT_EQ(r3.n_done_before, n);
  EXPECT_EQ(r3.n_computed, 0);
  const auto resumed = AnalyseStudy(d, plan, ReadPointRecords(plan, o.out_dir));
  const auto direct = AnalyseStudy(d, plan, EvaluateAll(plan, analytic));
  EXPECT_EQ(resumed.n_missing, 0);
  EXPECT_EQ(SensitivityResultsJson(resumed), SensitivityResultsJson(direct));
  fs::remove_all(dir);
}

TEST(Sensitivity, TwoRanksSplitThePointsAndComputeEachOnce) {
  const fs::path dir = FreshDir("ranks");
  StudyDesign d = ThreeFactorDesign();
  d.output_names = AnalyticOutputNames();
  const StudyPlan plan = PlanStudy(d);
  const Evaluator analytic = MakeAnalyticEvaluator(d.factors, d.drag_laws);
  std::mutex m;
  std::multiset<std::string> computed;
  Evaluator recording = [&](const Factors& x) {
    {
      std::lock_guard<std::mutex> lock(m);
      computed.insert(PointId(d.context, x));
    }
    return analytic(x);
  };
  // Pre-finish 3 points so the split is over the pending ones.
  EvaluateOptions o;
  o.out_dir = dir.string();
  o.stop_after = 3;
  EvaluateStudyPoints(plan, analytic, StudyComm{}, o);
  o.stop_after = 0;
  std::barrier sync(2);
  EvaluateReport rep[2];
  std::vector<std::thread> threads;
  for (int rank = 0; rank < 2; ++rank)
    threads.emplace_back([&, rank] {
      StudyComm c{rank, 2, [&] { sync.arrive_and_wait(); }};
      rep[rank] = EvaluateStudyPoints(plan, recording, c, o);
    });
  for (auto& t : threads) t.join();
  const int pending = static_cast<int>(plan.points.size()) - 3;
  EXPECT_EQ(rep[0].n_done_before, 3);
  EXPECT_EQ(rep[1].n_done_before, 3);
  EXPECT_EQ(rep[0].n_computed + rep[1].n_computed, pending);
  EXPECT_LE(std::abs(rep[0].n_computed - rep[1].n_computed), 1);
  EXPECT_EQ(static_cast<int>(computed.size()), pending);
  EXPECT_EQ(std::set<std::string>(computed.begin(), computed.end()).size(), computed.size());
  const auto res = AnalyseStudy(d, plan, ReadPointRecords(plan, o.out_dir));
  EXPECT_EQ(res.n_missing, 0);
  EXPECT_EQ(SensitivityResultsJson(res), SensitivityResultsJson(AnalyseStudy(d, plan, EvaluateAll(plan, analytic))));
  fs::remove_all(dir);
}

TEST(Sensitivity, NaNAndFailedPointsAreReportedNotFatal) {
  const fs::path dir = FreshDir("nan");
  StudyDesign d = ThreeFactorDesign();
  d.output_names = {"y", "z"};
  const StudyPlan plan = PlanStudy(d);
  // y undefined for a > 1.2; the evaluator throws for c > 4.5; z missing.
  Evaluator f = [](const Factors& x) {
    if (x.values[2] > 4.5) throw std::runtime_error("simulated failure");
    return Outputs{{"y", x.values[0] > 1.2 ? kNaN : 2 * x.values[0] + x.values[2]}};
  };
  EvaluateOptions o;
  o.out_dir = dir.string();
  StudyRun run;
  ASSERT_NO_THROW(run = RunSensitivityStudy(d, f, StudyComm{}, o));
  ASSERT_TRUE(run.results.has_value());
  const SensitivityResults& r = *run.results;
  EXPECT_GT(r.n_failed, 0);
  EXPECT_EQ(run.report.n_failed, r.n_failed);
  for (const auto& m : r.morris) {
    EXPECT_LT(m.n_effects.at("y"), d.trajectories);
    EXPECT_EQ(m.n_effects.at("z"), 0);
    EXPECT_TRUE(std::isnan(m.mu_star.at("z")));
  }
  // Where effects are finite they are still exact (y linear: 2 (1.5 - 0.5) for a).
  if (r.morris[0].n_effects.at("y") > 0) {
    EXPECT_NEAR(r.morris[0].mu.at("y"), 2.0, 1e-12);
  }
  EXPECT_NEAR(r.morris[2].mu.at("y"), 3.0, 1e-12);
  const auto j = nlohmann::json::parse(SensitivityResultsJson(r));
  EXPECT_TRUE(j["morris"]["factors"][0]["mu"]["z"].is_null());
  EXPECT_FALSE(j["failed_points"].empty());
  EXPECT_TRUE(fs::exists(dir / "sensitivity.json"));
  EXPECT_TRUE(fs::exists(dir / "sensitivity_morris.csv"));
  EXPECT_TRUE(fs::exists(dir / "points.csv"));
  // Failed points are not rerun unless asked.
  std::atomic<int> calls{0};
  Evaluator counted = [&](const Factors& x) {
    ++calls;
    return f(x);
  };
  EvaluateStudyPoints(plan, counted, StudyComm{}, o);
  EXPECT_EQ(calls.load(), 0);
  o.retry_failed = true;
  EvaluateStudyPoints(plan, counted, StudyComm{}, o);
  EXPECT_EQ(calls.load(), r.n_failed);
  fs::remove_all(dir);
}

TEST(Sensitivity, BadDesignsThrowInputError) {
  StudyDesign d = ThreeFactorDesign();
  d.levels = 5;
  EXPECT_THROW(PlanStudy(d), InputError);
  d = ThreeFactorDesign();
  d.trajectories = 0;
  EXPECT_THROW(PlanStudy(d), InputError);
  d = ThreeFactorDesign();
  d.factors[0].low = 2.0;
  EXPECT_THROW(PlanStudy(d), InputError);
  d = ThreeFactorDesign();
  d.oat = d.morris = false;
  EXPECT_THROW(PlanStudy(d), InputError);
}

TEST(Sensitivity, CoefficientRangesComeFromStdOrTenPercentAndAreClipped) {
  ParameterSet s;
  s.name = "t";
  s.provenance = "assumed: test";
  s.particle = {2.93e-3, 1053.0};
  s.pp = {0.98, 0.4, 0.02};
  s.pw = {0.7, 0.3, 0.01};
  auto f = DefaultCoefficientFactors(s);
  ASSERT_EQ(f.size(), 6u);
  EXPECT_EQ(f[0].name, "pp.restitution");
  EXPECT_DOUBLE_EQ(f[0].high, 1.0);                // 0.98 + 0.098 clipped
  EXPECT_NEAR(f[0].low, 0.98 - 0.098, 1e-15);
  EXPECT_NEAR(f[4].low, 0.27, 1e-15);
  Uncertainty u;
  u.present = true;
  u.pp_std = {0.03, 0.5, 0.004};
  u.pw_std = {0.05, 0.06, 0.003};
  s.uncertainty = u;
  f = DefaultCoefficientFactors(s);
  EXPECT_NEAR(f[1].low, 0.0, 0.0);                 // 0.4 - 0.5 clipped at 0
  EXPECT_NEAR(f[1].high, 0.9, 1e-15);
  EXPECT_NEAR(f[5].low, 0.007, 1e-15);
  s.uncertainty.reset();
  s.pw.rolling_friction = 0;
  EXPECT_THROW(DefaultCoefficientFactors(s), InputError);
  // Applying values gives a validated set.
  s.pw.rolling_friction = 0.01;
  Factors x{{"pp.restitution", "pw.static_friction"}, {0.9, 0.33}, ""};
  const ParameterSet t = ApplyCoefficientFactors(s, x);
  EXPECT_EQ(t.pp.restitution, 0.9);
  EXPECT_EQ(t.pw.static_friction, 0.33);
  x.values[0] = 1.2;
  EXPECT_THROW(ApplyCoefficientFactors(s, x), InputError);
}

}  // namespace
}  // namespace demcal::calib
