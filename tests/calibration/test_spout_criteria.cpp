// The minimum-spouting criteria of the spouted-bed runner (issue 6) on
// constructed curves and planes whose answer is known by construction.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <string>

#include "demcal/calib/input_error.hpp"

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

// Solid-fraction criterion on the falling branch of the quick k-epsilon
// 400 g run (2026-12-13): open 18.5, 17.5; closed 16.5; open 15.5; closed
// 14.5 down to 8.5. A single closed bin with an open one below is a
// fluctuation of the pulsating spout: U_ms = (15.5 + 14.5) / 2 = 15.0 m/s
// with the default two-bin rule, (17.5 + 16.5) / 2 = 17.0 m/s by the first
// closed bin (kept as u_ms_solid_fraction_first_closed_m_s). A closed run
// that reaches the end of the branch is a collapse however short (it is
// never seen to reopen): with a single closed bin at 11.5, open down to
// 9.5 and closed at 8.5 (the last bin), U_ms = 9.0 m/s.
TEST(SpoutCriteria, ChannelCollapseMustPersistForTwoBins) {
  std::vector<SpoutCurvePoint> c;
  const bool open[] = {true, true, false, true, false, false, false, false, false, false, false};
  for (int i = 0; i < 11; ++i) c.push_back(Bin("falling", 18.5 - i, 300, open[i]));
  const SpoutCriteria r = ApplySpoutCriteria(c, 0.10);
  EXPECT_NEAR(r.u_ms_solid_fraction_m_s, 15.0, 1e-12);
  EXPECT_NEAR(r.u_ms_solid_fraction_first_closed_m_s, 17.0, 1e-12);
  const SpoutCriteria r1 = ApplySpoutCriteria(c, 0.10, 1);
  EXPECT_NEAR(r1.u_ms_solid_fraction_m_s, 17.0, 1e-12);
  const SpoutCriteria r3 = ApplySpoutCriteria(c, 0.10, 3);
  EXPECT_NEAR(r3.u_ms_solid_fraction_m_s, 15.0, 1e-12);

  std::vector<SpoutCurvePoint> e;
  const bool open2[] = {true, true, true, true, true, true, true, false, true, true, false};
  for (int i = 0; i < 11; ++i) e.push_back(Bin("falling", 18.5 - i, 300, open2[i]));
  EXPECT_NEAR(ApplySpoutCriteria(e, 0.10).u_ms_solid_fraction_m_s, 9.0, 1e-12);
  EXPECT_NEAR(ApplySpoutCriteria(e, 0.10).u_ms_solid_fraction_first_closed_m_s, 12.0, 1e-12);  // closed at 11.5
  // Closed at the top bin: never spouting on this branch, no U_ms.
  e[0].channel = false;
  EXPECT_TRUE(std::isnan(ApplySpoutCriteria(e, 0.10).u_ms_solid_fraction_m_s));
}

// curve.csv round trip for --reanalyse, and its errors (file, line, column).
TEST(SpoutCriteria, ReadsCurveCsvAndRejectsBadRows) {
  const std::string dir = std::string(DEMCAL_BINARY_DIR) + "/test_spout_curve_csv";
  std::filesystem::create_directories(dir);
  {
    std::ofstream f(dir + "/curve.csv");
    f << "# comment\nbranch,u_m_s,dp_pa,dp_sd_pa,samples,channel,axis_solid_fraction_max\n"
         "rising,8.5,500,3,100,0,0.59\nfalling,18.5,250,40,100,1,0.15\n";
  }
  const auto c = ReadSpoutCurveCsv(dir + "/curve.csv");
  ASSERT_EQ(c.size(), 2u);
  EXPECT_EQ(c[1].branch, "falling");
  EXPECT_TRUE(c[1].channel);
  EXPECT_DOUBLE_EQ(c[1].axis_solid_fraction_max, 0.15);
  {
    std::ofstream f(dir + "/bad.csv");
    f << "branch,u_m_s,dp_pa,dp_sd_pa,samples,channel,axis_solid_fraction_max\nfalling,18.5,abc,40,100,1,0.15\n";
  }
  try {
    ReadSpoutCurveCsv(dir + "/bad.csv");
    FAIL() << "no error";
  } catch (const demcal::InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("bad.csv"), std::string::npos) << m;
    EXPECT_NE(m.find("dp_pa"), std::string::npos) << m;
    EXPECT_NE(m.find("abc"), std::string::npos) << m;
    EXPECT_EQ(e.line, 2u);
  }
  EXPECT_THROW(ReadSpoutCurveCsv(dir + "/none.csv"), demcal::InputError);
  std::filesystem::remove_all(dir);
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

// The notes are human text: velocities to 0.01 m/s, pressures to 1 Pa, no
// long floats such as "8.499600000007788" (the bin centres of a ramp carry
// round-off; the full values stay in the JSON numbers).
TEST(SpoutCriteria, NotesRoundVelocitiesAndPressures) {
  const std::regex long_float(R"([0-9]+\.[0-9]{3,})");
  // Spouts down to the lowest bin: no rise of dp, channel open to the end.
  std::vector<SpoutCurvePoint> c;
  for (int i = 0; i < 11; ++i) c.push_back(Bin("falling", 18.4996 - i + 1e-12 * i, 287.123456789, true));
  c.back().u_m_s = 8.499600000007788;
  const SpoutCriteria r = ApplySpoutCriteria(c, 0.10);
  EXPECT_TRUE(std::isnan(r.u_ms_pressure_m_s));
  EXPECT_NE(r.notes.find("down to 8.50 m/s"), std::string::npos) << r.notes;
  EXPECT_NE(r.notes.find("lowest bin 8.50 m/s"), std::string::npos) << r.notes;
  EXPECT_FALSE(std::regex_search(r.notes, long_float)) << r.notes;
  // A collapse at the fifth bin: stable level, crossing interval and channel.
  for (std::size_t i = 5; i < c.size(); ++i) {
    c[i].dp_pa = 412.987654321;
    c[i].channel = false;
  }
  const SpoutCriteria r2 = ApplySpoutCriteria(c, 0.10);
  EXPECT_TRUE(std::isfinite(r2.u_ms_pressure_m_s));
  EXPECT_NE(r2.notes.find("stable level 287 Pa"), std::string::npos) << r2.notes;
  EXPECT_NE(r2.notes.find("between 14.50 and 13.50 m/s"), std::string::npos) << r2.notes;
  EXPECT_NE(r2.notes.find("channel open at 14.50 m/s, closed from 13.50 m/s"), std::string::npos) << r2.notes;
  EXPECT_FALSE(std::regex_search(r2.notes, long_float)) << r2.notes;
  // Full precision stays in the numbers.
  EXPECT_NEAR(r2.dp_stable_pa, 287.123456789, 1e-9);
  // A threshold of 0.3 (100 * 0.3 = 30.000000000000004) reads "30 %".
  const SpoutCriteria r3 = ApplySpoutCriteria(c, 0.3);
  EXPECT_NE(r3.notes.find("more than 30 % between"), std::string::npos) << r3.notes;
  EXPECT_FALSE(std::regex_search(r3.notes, long_float)) << r3.notes;
}
