// The progress line of long runs (dem/progress.hpp, issue 15): the numbers
// it shows are computed from done / total / elapsed by hand here.
#include <gtest/gtest.h>

#include "demcal/dem/progress.hpp"

using demcal::dem::FormatProgressLine;

TEST(Progress, LineShowsPercentRateAndTimeLeft) {
  // 25 of 100 in 5 s: 5 per second, 75 left -> 15 s.
  EXPECT_EQ(FormatProgressLine("fit launch_ramp", 25, 100, "DEM runs", 5.0),
            "fit launch_ramp: 25 % (25 of 100 DEM runs, 5 /s, 15 s left)");
  // 0.3 of 1.5 s simulated in 60 s: 0.005 per second, 1.2 left -> 240 s = 4 min 00 s.
  EXPECT_EQ(FormatProgressLine("spout", 0.3, 1.5, "s simulated", 60.0),
            "spout: 20 % (0.3 of 1.5 s simulated, 0.005 /s, 4 min 00 s left)");
  // 1 h 30 min left: 10 of 100 in 600 s.
  EXPECT_EQ(FormatProgressLine("bootstrap", 10, 100, "refits", 600.0),
            "bootstrap: 10 % (10 of 100 refits, 0.017 /s, 1 h 30 min left)");
}

TEST(Progress, UnknownTotalShowsCountAndRate) {
  EXPECT_EQ(FormatProgressLine("fit free_fall", 120, 0, "DEM runs", 4.0), "fit free_fall: 120 DEM runs (30 /s, 4 s)");
}

TEST(Progress, NothingDoneYetHasNoTimeLeft) {
  EXPECT_EQ(FormatProgressLine("fill", 0, 2, "s simulated", 1.0), "fill: 0 % (0 of 2 s simulated, 0 /s, time left unknown)");
}

TEST(Progress, OffUnlessTheApplicationTurnsItOn) {
  EXPECT_FALSE(demcal::dem::ProgressEnabled());  // libraries and tests stay quiet
  demcal::dem::Progress p("quiet", 10, "units");
  for (int i = 0; i < 10; ++i) p.Add();
  p.Finish();
  p.Finish();  // idempotent
}
