// The minimum-spouting criteria of the spouted-bed runner (issue 6) on
// constructed curves and planes whose answer is known by construction.
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/calib/spouted_bed_run.hpp"

namespace {
using namespace demcal::calib;

SpoutCurvePoint Bin(const char* branch, double u, double dp, bool channel) {
  SpoutCurvePoint p;
  p.branch = branch;
  p.u_m_s = u;
  p.dp_pa = dp;
  p.samples = 100;
  p.channel = channel;
  return p;
}

// Falling branch: stable spouting at 1000 Pa from 19 down to 13 m/s, the spout
// collapses between 13 and 12 m/s (dp 1400 Pa below). With a 10 % threshold
// the crossing of 1100 Pa lies a quarter of the way from 13 to 12 m/s:
// 13 - 0.25 = 12.75 m/s. The channel is open down to 13 m/s, closed at 12:
// solid-fraction U_ms = 12.5 m/s. The rising branch peaks at 2600 Pa.
TEST(SpoutCriteria, FindsTheCollapseOnTheFallingBranchAndThePeakOnTheRisingBranch) {
  std::vector<SpoutCurvePoint> c;
  for (double u = 8; u <= 19; u += 1) c.push_back(Bin("rising", u, u < 16 ? 150 * u : (u == 16 ? 2600 : 1000), u > 16));
  for (double u = 19; u >= 13; u -= 1) c.push_back(Bin("falling", u, 1000, true));
  for (double u = 12; u >= 8; u -= 1) c.push_back(Bin("falling", u, 1400, false));
  const SpoutCriteria r = ApplySpoutCriteria(c, 0.10);
  EXPECT_NEAR(r.dp_peak_pa, 2600, 1e-9);
  EXPECT_NEAR(r.dp_stable_pa, 1000, 1e-9);
  EXPECT_NEAR(r.u_ms_pressure_m_s, 12.75, 1e-9);
  EXPECT_NEAR(r.u_ms_solid_fraction_m_s, 12.5, 1e-9);
}

// A single falling bin above the threshold (a fluctuation of the spout, as
// in the quick 400 g run: 299 Pa against a 288 Pa threshold at 14.5 m/s,
// 247 Pa in the bin below) is not a collapse.
TEST(SpoutCriteria, IgnoresASingleBinFluctuation) {
  std::vector<SpoutCurvePoint> c;
  const double dp[] = {234, 294, 253, 268, 299, 247, 339, 263, 307, 246, 275};
  for (int i = 0; i < 11; ++i) c.push_back(Bin("falling", 18.5 - i, dp[i], true));
  const SpoutCriteria r = ApplySpoutCriteria(c, 0.10);
  EXPECT_TRUE(std::isnan(r.u_ms_pressure_m_s)) << r.u_ms_pressure_m_s;
  c[7].dp_pa = 340;  // now 12.5 and 11.5 m/s both lie above: a collapse at 12.5
  const SpoutCriteria r2 = ApplySpoutCriteria(c, 0.10);
  EXPECT_GT(r2.u_ms_pressure_m_s, 12.5);
  EXPECT_LT(r2.u_ms_pressure_m_s, 13.5);
}

// A bed that spouts down to the lowest velocity: no jump, no U_ms (NaN), and
// the notes say so; fewer than three falling bins: nothing at all.
TEST(SpoutCriteria, ReportsNothingWhenThereIsNoCollapse) {
  std::vector<SpoutCurvePoint> c;
  for (double u = 19; u >= 8; u -= 1) c.push_back(Bin("falling", u, 1000 + 5 * (19 - u), true));
  const SpoutCriteria r = ApplySpoutCriteria(c, 0.10);
  EXPECT_TRUE(std::isnan(r.u_ms_pressure_m_s));
  EXPECT_TRUE(std::isnan(r.u_ms_solid_fraction_m_s));
  EXPECT_TRUE(std::isnan(r.dp_peak_pa));
  EXPECT_NE(r.notes.find("no rise"), std::string::npos) << r.notes;
  const SpoutCriteria few = ApplySpoutCriteria({Bin("falling", 19, 1000, true), Bin("falling", 18, 1000, true)}, 0.1);
  EXPECT_TRUE(std::isnan(few.dp_stable_pa));
}

// Channel: a 9 x 12 plane of dense bed (0.58) with a low column (0.1) at
// i = 4 from the top row down to k_bed0 = 1 is open; a dense plug (0.5) in
// that column at k = 3 closes it; a low path that turns sideways around the
// plug is open again (4-connected); cells marked outside never count.
TEST(SpoutCriteria, OpenChannelFollowsAConnectedLowSolidPath) {
  const int nx = 9, nz = 12;
  std::vector<double> phi(nx * nz, 0.58);
  std::vector<char> inside(nx * nz, 1);
  for (int k = 1; k < nz; ++k) phi[k * nx + 4] = 0.1;
  EXPECT_TRUE(OpenSpoutChannel(phi, nx, nz, 1, inside, 0.25));
  phi[3 * nx + 4] = 0.5;
  EXPECT_FALSE(OpenSpoutChannel(phi, nx, nz, 1, inside, 0.25));
  phi[4 * nx + 5] = phi[3 * nx + 5] = phi[2 * nx + 5] = 0.1;  // detour through column 5
  EXPECT_TRUE(OpenSpoutChannel(phi, nx, nz, 1, inside, 0.25));
  inside[3 * nx + 5] = 0;
  EXPECT_FALSE(OpenSpoutChannel(phi, nx, nz, 1, inside, 0.25));
  EXPECT_THROW(OpenSpoutChannel(std::vector<double>(5), nx, nz, 1, inside, 0.25), std::invalid_argument);
}

TEST(SpoutCriteria, QuickOptionsAreAReducedRunAndBadOptionsAreRefused) {
  const SpoutRunOptions q = QuickSpoutOptions(300);
  EXPECT_GT(q.coarse_grain_ratio, 1.0);
  EXPECT_EQ(q.load_g, 300);
  EXPECT_EQ(ReferenceParticleCount(400), 29399);
  EXPECT_EQ(ReferenceParticleCount(300), 20743);
  EXPECT_EQ(ReferenceParticleCount(200), 13857);
  EXPECT_THROW(ReferenceParticleCount(250), std::exception);
}

}  // namespace
