// Issue 12: one tiny coupled bed held well above and well below its
// transition must be classified spouting and not spouting by the fountain and
// the channel criteria (the whole chain of RunSpoutHold: developed-spouting
// start state, step of the inlet velocity, settle, blocks, stationarity,
// classification, series file).
//
// The reduced bed of test_spout_onset.cpp (200 g as 4,106 parcels of 1.5 d,
// the reference vessel cut at a 9 cm cone with a 7 cm column), whose quick
// U_ms is about 12 m/s (docs/validation.md): developed spouting at 18 m/s
// for 0.15 s, then holds at 18 m/s (1.5 x) and 6 m/s (0.5 x). To keep the
// test to a few minutes the hold is SHORTENED: blocks of 0.02 s (not the
// 0.1 s pulsation period the study assumes), 10 of them, after 0.25 s of
// settling (the fountain's particles fall back from a few cm in about
// 0.1 s; the collapsed bed's surface takes longer to come to rest). The pressure criterion is printed, not asserted: its reference is
// the spouting drop at 18 m/s, and a collapsed loose bed need not exceed it
// by 10 % (docs/validation.md: it finds no collapse in the quick runs).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spout_holds.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "reduced_vessel.hpp"

namespace {
using namespace demcal::calib;
using demcal::calib::testing::FillReducedBed;
using demcal::calib::testing::MakeReducedBed;
using demcal::calib::testing::ReducedBed;

TEST(SpoutHoldsBed, TinyBedSpoutsWellAboveAndNotWellBelowItsTransition) {
  ReducedBed b = MakeReducedBed(std::string(DEMCAL_BINARY_DIR) + "/test_spout_holds_bed");
  auto& [set, geo, o] = b;
  const std::string dir = o.out_dir;
  o.log_every_s = 1.0;
  const FillResult bed = FillReducedBed(b);
  ASSERT_TRUE(bed.settled);

  SpoutStartOptions so;
  so.u_develop_m_s = 18.0;
  so.develop_time_s = 0.15;
  so.reference_average_s = 0.06;
  so.n_start_states = 1;
  const SpoutStart start = PrepareSpoutStart(set, geo, o, so);
  ASSERT_EQ(start.checkpoints.size(), 1u);
  // The static surface is the fill's (same bed, same definition).
  EXPECT_NEAR(start.static_surface_z_m - geo.bed_bottom_z_m, bed.bed_height_m, 1e-9);
  EXPECT_GT(start.dp_reference_pa, 0.0);

  SpoutHoldOptions ho;
  ho.period_s = 0.02;
  ho.settle_s = 0.25;
  ho.window_blocks = 10;
  // After the step down to 6 m/s the collapsing bed's surface can still be
  // falling when a 0.15 s settle ends (session 10: a realisation with the
  // particles sorted gave an undecided fountain after 3 extensions, 5.5 mm
  // against the 1 cm threshold, its halves on both sides; with 10
  // extensions it was decided at the last): 0.25 s of settling, and
  // extensions until the window is decided, as in a study.
  ho.max_extension_blocks = 10;
  for (const double u : {18.0, 6.0}) {
    HoldPlanItem it;
    it.index = u > 10 ? 0 : 1;
    it.u_m_s = u;
    const HoldRecord r = RunSpoutHold(set, geo, o, start, ho, it);
    std::printf("U = %.1f m/s: fountain %s (%.4f m, %.2e kg above), channel %s (%.3f), pressure %s (%.1f Pa, "
                "reference %.1f Pa), %d extension blocks, %.0f s wall\n",
                u, HoldClassName(r.criteria[0].cls), r.fountain_height_m, r.fountain_mass_kg,
                HoldClassName(r.criteria[1].cls), r.channel_solid_fraction, HoldClassName(r.criteria[2].cls),
                r.dp_mean_pa, start.dp_reference_pa, r.extension_blocks, r.wall_s);
    const HoldClass want = u > 10 ? HoldClass::kSpouting : HoldClass::kNotSpouting;
    EXPECT_EQ(r.criteria[0].cls, want) << "fountain at " << u << " m/s";
    EXPECT_EQ(r.criteria[1].cls, want) << "channel at " << u << " m/s";
    EXPECT_GE(r.blocks.size(), 10u);
    // Settle and blocks are whole fluid steps (1.2e-4 s): 0.25 s and 0.02004 s here.
    EXPECT_NEAR(r.settle_s, ho.settle_s, 0.5 * 8 * 1.5e-5);
    EXPECT_NEAR(r.block_s, ho.period_s, 0.5 * 8 * 1.5e-5);
    EXPECT_NEAR(r.duration_s, r.settle_s + r.blocks.size() * r.block_s, 1e-9);
    EXPECT_EQ(static_cast<int>(r.blocks.size()), ho.window_blocks + r.extension_blocks);
    // The evidence: a series file with one row per 4 fluid steps.
    std::ifstream s(dir + "/" + r.series_csv);
    int rows = -1;
    for (std::string line; std::getline(s, line);) ++rows;
    EXPECT_GT(rows, static_cast<int>(0.9 * r.duration_s / (8 * 1.5e-5) / 4)) << r.series_csv;
  }
  std::filesystem::remove_all(dir);
}

// A hold interrupted after its checkpoints continues from the last one and
// gives the bits of the uninterrupted hold: blocks, classification and the
// series file (issue 12: full-scale holds run 10-20 min; the session, the
// machine or a user can stop one). The same reduced bed with a SHORT hold
// (0.05 s settle, 4 blocks of 0.02 s, no extension), run three ways: whole;
// stopped by the test hook after its 3rd checkpoint (every period); rerun.
TEST(SpoutHoldsBed, AnInterruptedHoldContinuesFromItsCheckpointBitForBit) {
  ReducedBed b = MakeReducedBed(std::string(DEMCAL_BINARY_DIR) + "/test_spout_holds_resume");
  auto& [set, geo, o] = b;
  const std::string dir = o.out_dir;
  o.log_every_s = 1.0;
  ASSERT_TRUE(FillReducedBed(b).settled);
  SpoutStartOptions so;
  so.u_develop_m_s = 18.0;
  so.develop_time_s = 0.05;
  so.reference_average_s = 0.02;
  so.n_start_states = 1;
  const SpoutStart start = PrepareSpoutStart(set, geo, o, so);

  SpoutHoldOptions ho;
  ho.period_s = 0.02;
  ho.settle_s = 0.05;
  ho.window_blocks = 4;
  ho.max_extension_blocks = 0;
  ho.checkpoint_every_periods = 1;
  HoldPlanItem it;
  it.u_m_s = 15.0;
  auto series = [&](const HoldRecord& r) {
    std::ifstream s(dir + "/" + r.series_csv);
    return std::string(std::istreambuf_iterator<char>(s), {});
  };
  it.index = 0;
  const HoldRecord whole = RunSpoutHold(set, geo, o, start, ho, it);
  const std::string whole_series = series(whole);
  EXPECT_FALSE(std::filesystem::exists(dir + "/holds/hold_0000_ckpt.state.json")) << "removed when done";

  it.index = 1;
  SpoutHoldOptions stop = ho;
  stop.stop_after_checkpoints = 3;  // at 0.06 s of 0.13: in the window (the settle is 2.5 periods)
  EXPECT_THROW(RunSpoutHold(set, geo, o, start, stop, it), HoldInterrupted);
  ASSERT_TRUE(std::filesystem::exists(dir + "/holds/hold_0001_ckpt.state.json"));
  const HoldRecord resumed = RunSpoutHold(set, geo, o, start, ho, it);
  EXPECT_FALSE(std::filesystem::exists(dir + "/holds/hold_0001_ckpt.state.json"));

  ASSERT_EQ(resumed.blocks.size(), whole.blocks.size());
  for (std::size_t b = 0; b < whole.blocks.size(); ++b) {
    EXPECT_EQ(resumed.blocks[b].t_end_s, whole.blocks[b].t_end_s) << "block " << b;
    EXPECT_EQ(resumed.blocks[b].dp_pa, whole.blocks[b].dp_pa) << "block " << b;
    EXPECT_EQ(resumed.blocks[b].fountain_height_m, whole.blocks[b].fountain_height_m) << "block " << b;
    EXPECT_EQ(resumed.blocks[b].fountain_mass_kg, whole.blocks[b].fountain_mass_kg) << "block " << b;
    EXPECT_EQ(resumed.blocks[b].channel_solid_fraction, whole.blocks[b].channel_solid_fraction) << "block " << b;
  }
  for (std::size_t c = 0; c < 3; ++c) EXPECT_EQ(resumed.criteria[c].cls, whole.criteria[c].cls) << "criterion " << c;
  EXPECT_EQ(resumed.duration_s, whole.duration_s);
  EXPECT_EQ(series(resumed), whole_series);

  // A checkpoint of another design is not used: removed, the hold starts over.
  it.index = 2;
  EXPECT_THROW(RunSpoutHold(set, geo, o, start, stop, it), HoldInterrupted);
  SpoutHoldOptions other = ho;
  other.window_blocks = 5;
  const HoldRecord fresh = RunSpoutHold(set, geo, o, start, other, it);
  EXPECT_EQ(fresh.blocks.size(), 5u);
  EXPECT_EQ(fresh.blocks[0].dp_pa, whole.blocks[0].dp_pa) << "the same start, the same first block";
  std::filesystem::remove_all(dir);
}

}  // namespace
