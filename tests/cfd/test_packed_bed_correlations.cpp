// Packed-bed correlations against independently computed figures.
// Eisfeld & Schnitzlein (2001) against the figures of a public
// Ergun/Eisfeld comparison page (eps = 0.40, sphere constants): +46.0 % over
// Ergun on f_v at D/d = 5 and Re/(1-eps) = 10, -11.2 % at Re/(1-eps) = 1000;
// the infinite-bed form +2.7 % (viscous limit) and -24.5 % (inertial limit)
// from Ergun. f_v ratios equal pressure-gradient ratios at equal eps, U.
#include <gtest/gtest.h>

#include <cmath>

#include "demcal/cfd/packed_bed.hpp"

namespace {
using namespace demcal::cfd;

constexpr double kD = 2.93e-3, kRho = 1.205, kMu = 1.81e-5, kEps = 0.40;
double UAt(double re_over_one_minus_eps) { return re_over_one_minus_eps * (1 - kEps) * kMu / (kRho * kD); }

TEST(PackedBedCorrelations, EisfeldSchnitzleinAgainstPublishedComparisons) {
  for (auto [x, want] : {std::pair{10.0, 1.460}, std::pair{1000.0, 0.888}}) {
    const double u = UAt(x);
    const double ratio = EisfeldSchnitzleinPressureGradient_pa_m(kEps, kD, 5 * kD, kRho, kMu, u) /
                         ErgunPressureGradient_pa_m(kEps, kD, kRho, kMu, u);
    EXPECT_NEAR(ratio, want, 0.0015) << "Re/(1-eps) = " << x;
  }
  // Infinite bed: viscous and inertial limits against Ergun's 150 and 1.75.
  const double big = 1e9 * kD;
  const double lo = UAt(1e-6), hi = UAt(1e7);
  EXPECT_NEAR(EisfeldSchnitzleinPressureGradient_pa_m(kEps, kD, big, kRho, kMu, lo) /
                  ErgunPressureGradient_pa_m(kEps, kD, kRho, kMu, lo), 154.0 / 150.0, 1e-6);
  EXPECT_NEAR(EisfeldSchnitzleinPressureGradient_pa_m(kEps, kD, big, kRho, kMu, hi) /
                  ErgunPressureGradient_pa_m(kEps, kD, kRho, kMu, hi), 1.0 / (0.87 * 0.87) / 1.75, 1e-4);
}

TEST(PackedBedCorrelations, WallFactorVanishesForWideBedsAndGrowsForNarrowOnes) {
  const double u = UAt(50);
  EXPECT_NEAR(EisfeldSchnitzleinWallFactor(kEps, kD, 1e9 * kD, kRho, kMu, u), 1.0, 1e-8);  // A_w^2 - 1 = 2.2e-9 at D/d = 1e9
  double prev = 1.0;
  for (double ratio : {40.0, 20.0, 10.0, 8.0}) {
    const double f = EisfeldSchnitzleinWallFactor(kEps, kD, ratio * kD, kRho, kMu, u);
    EXPECT_GT(f, prev) << "D/d = " << ratio;
    prev = f;
  }
  // Viscous limit: exactly A_w^2 = (1 + 2/(3 (D/d)(1-eps)))^2.
  const double aw = 1 + 2.0 / (3 * 20 * (1 - kEps));
  EXPECT_NEAR(EisfeldSchnitzleinWallFactor(kEps, kD, 20 * kD, kRho, kMu, UAt(1e-7)), aw * aw, 1e-6);
}

}  // namespace
