// Issue 12: the pieces of the U_ms holds estimator on constructed inputs with
// known answers: the stationarity check, the classification of a hold from
// its block series, the channel bottleneck, the logistic fit and its
// profile-likelihood interval (coverage over 50 seeded replays of the whole
// sequential design on a constructed classifier), the design, and the resume
// of a killed study.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <set>

#include "demcal/calib/spout_holds.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

namespace {
using namespace demcal::calib;

// ---- stationarity
TEST(SpoutHoldsStationarity, ConstantAndIidSeriesPassAStepOrTrendFails) {
  EXPECT_TRUE(StationarityCheck(std::vector<double>(10, 3.0)).stationary);   // zero spread, equal means
  EXPECT_FALSE(StationarityCheck({1, 2, 3}).stationary);                     // too short: 1 block per half
  // A step of 1 between halves of a series with sd 0.1: 1 / sqrt(2 * 0.1^2 / 5) = 15.8 SE apart.
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 0.1);
  std::vector<double> step, trend;
  for (int i = 0; i < 10; ++i) step.push_back((i < 5 ? 5.0 : 6.0) + noise(rng));
  for (int i = 0; i < 10; ++i) trend.push_back(5.0 + 0.2 * i + noise(rng));  // halves 1.0 apart
  EXPECT_FALSE(StationarityCheck(step).stationary);
  EXPECT_FALSE(StationarityCheck(trend).stationary);
  // Independent normal blocks: the check is a two-sample z test at z = 2 with
  // sample SEs of 5 blocks each; its false-alarm rate is about 10 % (the t
  // distribution with 8 dof puts 8 % beyond 2, and the SEs are estimated). Over
  // 2000 seeded series: between 4 % and 16 %.
  int fails = 0;
  for (int s = 0; s < 2000; ++s) {
    std::vector<double> v;
    for (int i = 0; i < 10; ++i) v.push_back(5.0 + noise(rng));
    fails += !StationarityCheck(v).stationary;
  }
  EXPECT_GT(fails, 80);
  EXPECT_LT(fails, 320);
  // Odd count: the middle block is left out.
  const Stationarity odd = StationarityCheck({1, 1, 100, 1, 1});
  EXPECT_TRUE(odd.stationary);
  EXPECT_DOUBLE_EQ(odd.mean_first, 1.0);
  EXPECT_EQ(odd.blocks_per_half, 2);
}

// ---- hold classification
std::vector<HoldBlock> Blocks(int n, double dp, double h, double c, double dp_slope = 0, double wiggle = 0) {
  std::vector<HoldBlock> b;
  for (int i = 0; i < n; ++i) {
    const double w = wiggle * ((i % 2) ? 1 : -1);
    b.push_back({0.1 * (i + 1), dp + dp_slope * i + w * dp, h * (1 + w), 0.0, c + 0.01 * w});
  }
  return b;
}

TEST(SpoutHoldsClassify, SpoutingFixedBedAndDriftingHolds) {
  HoldThresholds t;
  t.dp_reference_pa = 300;
  // Spouting: a 3 cm fountain, open channel (0.12), dp at the reference level.
  auto r = ClassifyHold(Blocks(10, 305, 0.03, 0.12, 0, 0.1), 10, 0.12, t);
  EXPECT_EQ(r[0].cls, HoldClass::kSpouting);
  EXPECT_EQ(r[1].cls, HoldClass::kSpouting);
  EXPECT_EQ(r[2].cls, HoldClass::kSpouting);
  EXPECT_NEAR(r[0].value, 0.03, 1e-12);
  EXPECT_NEAR(r[2].threshold, 330, 1e-9);
  // Fixed bed: no fountain, the averaged plane closed (0.55), dp 20 % above the reference.
  r = ClassifyHold(Blocks(10, 360, 0.0, 0.55, 0, 0.01), 10, 0.55, t);
  EXPECT_EQ(r[0].cls, HoldClass::kNotSpouting);
  EXPECT_EQ(r[1].cls, HoldClass::kNotSpouting);
  EXPECT_EQ(r[2].cls, HoldClass::kNotSpouting);
  // Drifting pressure (still relaxing): undecided for the pressure only.
  r = ClassifyHold(Blocks(10, 300, 0.03, 0.12, 8.0, 0.01), 10, 0.12, t);
  EXPECT_EQ(r[2].cls, HoldClass::kUndecided);
  EXPECT_FALSE(r[2].stationarity.stationary);
  EXPECT_EQ(r[0].cls, HoldClass::kSpouting);
  // Drifting but far from its threshold (a fixed bed still creeping: dp
  // 400 -> 436 Pa against 330 Pa): not stationary, and decided.
  r = ClassifyHold(Blocks(10, 400, 0.0, 0.55, 4.0, 0.001), 10, 0.555, t);
  EXPECT_FALSE(r[2].stationarity.stationary);
  EXPECT_EQ(r[2].cls, HoldClass::kNotSpouting);
  // The window is the last blocks: 5 drifting blocks followed by 10 steady ones are decided.
  auto b = Blocks(5, 200, 0.0, 0.6, 30.0, 0.0);
  for (const auto& x : Blocks(10, 360, 0.0, 0.55, 0, 0.01)) b.push_back(x);
  r = ClassifyHold(b, 10, 0.55, t);
  EXPECT_EQ(r[2].cls, HoldClass::kNotSpouting);
  EXPECT_THROW(ClassifyHold(b, 16, 0.55, t), std::invalid_argument);
  // No reference drop: the pressure criterion cannot decide.
  t.dp_reference_pa = kHoldNaN;
  EXPECT_EQ(ClassifyHold(Blocks(10, 305, 0.03, 0.12, 0, 0.1), 10, 0.12, t)[2].cls, HoldClass::kUndecided);
}

TEST(SpoutHoldsClassify, RecordRoundTripKeepsTheEvidence) {
  HoldThresholds t;
  t.dp_reference_pa = 300;
  HoldRecord r;
  r.index = 7;
  r.u_m_s = 12.5;
  r.start_state = 1;
  r.duration_s = 1.3;
  r.window_blocks = 10;
  r.blocks = Blocks(10, 305, 0.03, 0.12, 0, 0.1);
  r.criteria = ClassifyHold(r.blocks, 10, 0.12, t);
  const HoldRecord q = HoldRecordFromJson(HoldRecordJson(r), "mem");
  EXPECT_EQ(q.index, 7);
  EXPECT_EQ(q.blocks.size(), 10u);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(q.criteria[c].cls, r.criteria[c].cls);
  // Classified again from the stored blocks: the same answer.
  const auto again = ClassifyHold(q.blocks, q.window_blocks, 0.12, t);
  for (int c = 0; c < 3; ++c) EXPECT_EQ(again[c].cls, r.criteria[c].cls);
  EXPECT_THROW(HoldRecordFromJson("{\"index\": 1}", "bad.json"), std::exception);
}

// ---- channel bottleneck
TEST(SpoutHoldsChannel, BottleneckIsTheLargestValueOnTheMostOpenPath) {
  // 3 x 4 plane, k_bed0 = 0; the most open path from the top row down: column 1
  // with 0.1, 0.3, 0.1, 0.1 -> 0.3; column 0 all 0.5; column 2 has a 0.9.
  const int nx = 3, nz = 4;
  std::vector<double> phi = {0.5, 0.1, 0.2,   // k = 0
                             0.5, 0.1, 0.9,   // k = 1
                             0.5, 0.3, 0.2,   // k = 2
                             0.5, 0.1, 0.2};  // k = 3 (top)
  std::vector<char> inside(phi.size(), 1);
  EXPECT_DOUBLE_EQ(ChannelBottleneck(phi, nx, nz, 0, inside), 0.3);
  inside[1 * nx + 1] = 0;  // block column 1 at k = 1: go around via column 0 (0.5) or 2 (0.9)
  EXPECT_DOUBLE_EQ(ChannelBottleneck(phi, nx, nz, 0, inside), 0.5);
  // Random planes: OpenSpoutChannel(threshold) == (bottleneck < threshold).
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 0.6);
  for (int trial = 0; trial < 200; ++trial) {
    std::vector<double> p(8 * 12);
    for (double& v : p) v = u(rng);
    std::vector<char> in(p.size(), 1);
    for (std::size_t i = 0; i < in.size(); i += 7) in[i] = 0;
    const double b = ChannelBottleneck(p, 8, 12, 1, in);
    for (double th : {0.1, 0.2, 0.25, 0.3, 0.4})
      EXPECT_EQ(OpenSpoutChannel(p, 8, 12, 1, in, th), b < th) << trial << " " << th;
  }
}

// ---- the fit
TEST(SpoutHoldsFit, NotBracketedSeparatedAndLargeSample) {
  TransitionFit f = FitTransition({10, 12, 14}, {1, 1, 1});
  EXPECT_FALSE(f.bracketed);
  EXPECT_NE(f.reason.find("not bracketed"), std::string::npos);
  EXPECT_TRUE(std::isnan(f.u_ms_m_s));
  // Separated, symmetric data: the estimate is the centre of the gap (by
  // symmetry), the interval holds the gap; plain ML puts the width at its
  // lower bound (the MLE of s is 0), Firth's penalty keeps it finite.
  for (bool firth : {false, true}) {
    TransitionFitOptions o;
    o.firth = firth;
    f = FitTransition({10, 11, 12, 13, 14, 15}, {0, 0, 0, 1, 1, 1}, o);
    ASSERT_TRUE(f.bracketed);
    EXPECT_NEAR(f.u_ms_m_s, 12.5, 0.01) << firth;
    EXPECT_LE(f.ci_low_m_s, 12.0) << firth;
    EXPECT_GE(f.ci_high_m_s, 13.0) << firth;
    EXPECT_EQ(f.width_at_lower_bound, !firth);
  }
  // 800 holds drawn from P = logistic((U - 12) / 0.4), U uniform on [10, 14]:
  // U_ms within 0.1 of 12, width 2 ln 9 0.4 = 1.758 within 15 %, and the
  // interval covers 12.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> uu(10, 14), p01(0, 1);
  std::vector<double> u;
  std::vector<int> y;
  for (int i = 0; i < 800; ++i) {
    u.push_back(uu(rng));
    y.push_back(p01(rng) < 1 / (1 + std::exp(-(u.back() - 12) / 0.4)));
  }
  f = FitTransition(u, y);
  ASSERT_TRUE(f.bracketed);
  EXPECT_NEAR(f.u_ms_m_s, 12.0, 0.1);
  {
    TransitionFitOptions o;
    o.firth = false;
    const TransitionFit g = FitTransition(u, y, o);  // with 800 holds the penalty hardly matters
    EXPECT_NEAR(g.u_ms_m_s, f.u_ms_m_s, 0.02);
  }
  EXPECT_NEAR(f.transition_width_m_s, 2 * std::log(9.0) * 0.4, 0.15 * 1.758);
  EXPECT_LT(f.ci_low_m_s, 12.0);
  EXPECT_GT(f.ci_high_m_s, 12.0);
  EXPECT_LT(f.ci_high_m_s - f.ci_low_m_s, 0.3);
  EXPECT_FALSE(f.width_at_lower_bound);
}

// ---- the design
TEST(SpoutHoldsDesign, BracketThenBisectThenReplicates) {
  HoldDesign d;
  d.max_holds = 30;
  std::vector<HoldRecord> done;
  auto rec = [](int i, double u, bool spout) {
    HoldRecord r;
    r.index = i;
    r.u_m_s = u;
    for (auto& c : r.criteria) c.cls = spout ? HoldClass::kSpouting : HoldClass::kNotSpouting;
    return r;
  };
  auto p = PlanNextHolds(done, d, 2);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_DOUBLE_EQ(p[0].u_m_s, 19.0);
  EXPECT_DOUBLE_EQ(p[1].u_m_s, 8.0);
  done = {rec(0, 19, true), rec(1, 8, false)};
  p = PlanNextHolds(done, d, 1);
  ASSERT_EQ(p.size(), 1u);
  EXPECT_DOUBLE_EQ(p[0].u_m_s, 13.5);
  EXPECT_EQ(p[0].phase, "bisect");
  EXPECT_EQ(p[0].index, 2);
  // Everything spouts at 8: widen down by 3 m/s.
  done = {rec(0, 19, true), rec(1, 8, true)};
  p = PlanNextHolds(done, d, 1);
  EXPECT_DOUBLE_EQ(p[0].u_m_s, 5.0);
  EXPECT_EQ(p[0].phase, "widen");
  // Gap at the resolution: replicates around the fit.
  done = {rec(0, 19, true), rec(1, 8, false), rec(2, 12.0, false), rec(3, 12.4, true)};
  p = PlanNextHolds(done, d, 3);
  ASSERT_EQ(p.size(), 3u);
  for (const auto& it : p) {
    EXPECT_EQ(it.phase, "replicate");
    EXPECT_GT(it.u_m_s, 10.5);
    EXPECT_LT(it.u_m_s, 14.0);
  }
  std::set<int> states;
  for (const auto& it : p) states.insert(it.start_state);
  EXPECT_EQ(states.size(), 3u);  // three start states in turn
  // max_holds reached: nothing more.
  d.max_holds = 4;
  EXPECT_TRUE(PlanNextHolds(done, d, 2).empty());
}

// A criterion whose holds call low velocities spouting and a high one not
// (the 200 g quick study's pressure criterion, session 14) fits the widest
// logistic; its replicates used to land on the design's edges (3 and 19 m/s).
// Now they go to the criteria with a real transition only.
TEST(SpoutHoldsDesign, ACriterionWithoutARealTransitionGetsNoReplicates) {
  HoldDesign d;
  d.max_holds = 30;
  d.u_max_m_s = 19.0;
  auto rec = [](int i, double u, bool fountain_and_channel, bool pressure) {
    HoldRecord r;
    r.index = i;
    r.u_m_s = u;
    r.criteria[0].cls = r.criteria[1].cls = fountain_and_channel ? HoldClass::kSpouting : HoldClass::kNotSpouting;
    r.criteria[2].cls = pressure ? HoldClass::kSpouting : HoldClass::kNotSpouting;
    return r;
  };
  // fountain and channel: not spouting at 8.0, spouting from 8.41 up; pressure inverted (spouting at 8, not at 15.33)
  const std::vector<HoldRecord> done = {rec(0, 19, true, true),    rec(1, 8, false, true),    rec(2, 11.67, true, true),
                                        rec(3, 15.33, true, false), rec(4, 9.22, true, true),  rec(5, 10.45, true, true),
                                        rec(6, 8.41, true, true),   rec(7, 8.81, true, true)};
  const auto p = PlanNextHolds(done, d, 6);
  ASSERT_EQ(p.size(), 6u);
  for (const auto& it : p) {
    EXPECT_EQ(it.phase, "replicate");
    EXPECT_GT(it.u_m_s, 6.0) << "hold " << it.index;
    EXPECT_LT(it.u_m_s, 11.0) << "hold " << it.index;
  }
}

// The Courant cap (the study used to die with "fluid step exceeds the
// convective limit" when the design widened past it): Courant 0.7 at 19 m/s
// allows 19 * 0.8 / 0.7 = 21.71 m/s; no cap without a measured Courant
// number; never below the velocity the start ran at. A design capped there
// does not widen past it.
TEST(SpoutHoldsDesign, CourantCapBoundsTheWidening) {
  EXPECT_NEAR(HoldUMaxFromCourant(0.7, 19.0), 19.0 * 0.8 / 0.7, 1e-12);
  EXPECT_TRUE(std::isinf(HoldUMaxFromCourant(std::nan(""), 19.0)));
  EXPECT_TRUE(std::isinf(HoldUMaxFromCourant(0.0, 19.0)));
  EXPECT_DOUBLE_EQ(HoldUMaxFromCourant(0.95, 19.0), 19.0);
  HoldDesign d;
  d.max_holds = 30;
  d.u_max_m_s = 21.5;
  std::vector<HoldRecord> done;
  for (int i = 0; i < 2; ++i) {
    HoldRecord r;
    r.index = i;
    r.u_m_s = i == 0 ? 19.0 : 8.0;
    for (auto& c : r.criteria) c.cls = HoldClass::kNotSpouting;
    done.push_back(r);
  }
  auto p = PlanNextHolds(done, d, 2);
  ASSERT_FALSE(p.empty());
  for (const auto& it : p) EXPECT_LE(it.u_m_s, 21.5);
  HoldRecord r = done[0];
  r.index = 2;
  r.u_m_s = 21.5;
  done.push_back(r);
  EXPECT_TRUE(PlanNextHolds(done, d, 2).empty());  // at the cap and still not spouting: the design stops
  // Applied to a design from a start: 19 * 0.8 / 0.6 = 25.33 -> 25.0 (a multiple of 0.5 below it).
  SpoutStart st;
  st.u_develop_m_s = 19.0;
  st.courant_max = 0.6;
  HoldDesign e;
  e.u_max_m_s = 30.0;
  EXPECT_TRUE(CapHoldDesignAtCourantLimit(st, &e));
  EXPECT_DOUBLE_EQ(e.u_max_m_s, 25.0);
  EXPECT_DOUBLE_EQ(e.u_high_m_s, 19.0);
  EXPECT_FALSE(CapHoldDesignAtCourantLimit(st, &e));  // already below the cap
}

// ---- coverage of the whole estimator on a constructed classifier
TEST(SpoutHoldsFit, IntervalCoversTheTruthInAtLeast90PercentOf50Replays) {
  // True transition: P = logistic((U - 12.3) / 0.3) (10-90 % width 1.3 m/s),
  // each criterion drawn independently, so one replay gives three intervals.
  // The design of the CLI default (bracket 8-19 m/s, bisection to 0.5 m/s,
  // replicates) with 24 holds in rounds of 2.
  const double u50 = 12.3, s = 0.3;
  int covered = 0, total = 0;
  double half_sum = 0;
  for (int seed = 1; seed <= 50; ++seed) {
    const HoldEvaluator eval = SyntheticHoldEvaluator(u50, s, static_cast<unsigned long long>(seed));
    HoldDesign d;
    d.max_holds = 24;
    std::vector<HoldRecord> done;
    for (;;) {
      const auto plan = PlanNextHolds(done, d, 2);
      if (plan.empty()) break;
      for (const auto& it : plan) done.push_back(eval(it));
    }
    ASSERT_EQ(done.size(), 24u);
    for (int c = 0; c < 3; ++c) {
      std::vector<double> u;
      std::vector<int> y;
      DecidedHolds(done, c, &u, &y);
      const TransitionFit f = FitTransition(u, y, d.fit);
      ++total;
      if (f.bracketed && f.ci_low_m_s <= u50 && u50 <= f.ci_high_m_s) ++covered;
      if (f.bracketed) half_sum += 0.5 * (f.ci_high_m_s - f.ci_low_m_s);
    }
  }
  std::printf("coverage %d of %d, mean half-width %.3f m/s\n", covered, total, half_sum / total);
  EXPECT_GE(covered, static_cast<int>(std::ceil(0.9 * total)));
}

// ---- the study loop: a killed study resumes without redoing finished holds
TEST(SpoutHoldsStudy, ResumesWithoutRecomputingFinishedHolds) {
  const std::string dir = std::string(DEMCAL_BINARY_DIR) + "/test_spout_holds_study";
  std::filesystem::remove_all(dir);
  HoldDesign d;
  d.max_holds = 10;
  const HoldEvaluator base = SyntheticHoldEvaluator(12.3, 0.3, 5);
  std::vector<int> computed;
  const HoldEvaluator eval = [&](const HoldPlanItem& it) {
    computed.push_back(it.index);
    return base(it);
  };
  HoldStudyOptions o;
  o.out_dir = dir;
  o.batch = 2;
  o.stop_after_rounds = 2;
  HoldStudyReport r = RunHoldStudy(d, eval, StudyComm{}, o);
  EXPECT_FALSE(r.complete);
  EXPECT_EQ(r.n_computed, 4);
  EXPECT_EQ(ReadHoldRecords(dir).size(), 4u);
  // Only hold_<digits>.json are records: a running hold's checkpoint state
  // (here a record's very text under that name) is not read as one.
  std::filesystem::copy_file(dir + "/holds/hold_0000.json", dir + "/holds/hold_0005_ckpt.state.json");
  EXPECT_EQ(ReadHoldRecords(dir).size(), 4u);
  std::filesystem::remove(dir + "/holds/hold_0005_ckpt.state.json");
  // A torn temporary file (a kill during a write) is ignored.
  std::ofstream(dir + "/holds/hold_0099.json.tmp") << "{\"ind";
  computed.clear();
  o.stop_after_rounds = 0;
  r = RunHoldStudy(d, eval, StudyComm{}, o);
  EXPECT_TRUE(r.complete);
  EXPECT_EQ(r.n_done_before, 4);
  EXPECT_EQ(r.n_computed, 6);
  ASSERT_EQ(r.records.size(), 10u);
  for (int i : computed) EXPECT_GE(i, 4);
  // The same records as an uninterrupted study (the design depends on the records only).
  const std::string dir2 = dir + "_straight";
  std::filesystem::remove_all(dir2);
  o.out_dir = dir2;
  const HoldStudyReport r2 = RunHoldStudy(d, base, StudyComm{}, o);
  ASSERT_EQ(r2.records.size(), 10u);
  for (int i = 0; i < 10; ++i) EXPECT_DOUBLE_EQ(r2.records[i].u_m_s, r.records[i].u_m_s) << i;
  std::filesystem::remove_all(dir);
  std::filesystem::remove_all(dir2);
}

}  // namespace
