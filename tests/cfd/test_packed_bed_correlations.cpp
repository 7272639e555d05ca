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

// Ergun over an axial profile (layers in series): a uniform profile gives
// Ergun's gradient times the height; two layers give the sum of their own
// drops (the series resistance, computed here from Ergun's formula by hand:
// 150 mu (1-e)^2 U / (e^3 d^2) + 1.75 rho (1-e) U^2 / (e^3 d)); the wall
// factor multiplies each layer at its own voidage; a slab without solid
// adds nothing.
TEST(PackedBedCorrelations, AxialProfileErgunAddsTheLayersInSeries) {
  const double u = UAt(50), col = 20 * kD;
  auto ergun = [&](double e) {
    return 150 * kMu * (1 - e) * (1 - e) * u / (e * e * e * kD * kD) + 1.75 * kRho * (1 - e) * u * u / (e * e * e * kD);
  };
  std::vector<AxialSlab> uniform;
  for (int k = 0; k < 7; ++k) uniform.push_back({k * kD, (k + 1) * kD, 0.40});
  uniform.push_back({7 * kD, 7.4 * kD, 0.40});
  EXPECT_NEAR(AxialProfileErgun_pa(uniform, kD, col, kRho, kMu, u, false), ergun(0.40) * 7.4 * kD,
              1e-12 * ergun(0.40));
  const std::vector<AxialSlab> layered = {{0, 2 * kD, 0.50}, {2 * kD, 6 * kD, 0.38}, {6 * kD, 7 * kD, 1.0}};
  const double want = ergun(0.50) * 2 * kD + ergun(0.38) * 4 * kD;
  EXPECT_NEAR(AxialProfileErgun_pa(layered, kD, col, kRho, kMu, u, false), want, 1e-10 * want);
  const double want_wall = ergun(0.50) * 2 * kD * EisfeldSchnitzleinWallFactor(0.50, kD, col, kRho, kMu, u) +
                           ergun(0.38) * 4 * kD * EisfeldSchnitzleinWallFactor(0.38, kD, col, kRho, kMu, u);
  EXPECT_NEAR(AxialProfileErgun_pa(layered, kD, col, kRho, kMu, u, true), want_wall, 1e-10 * want_wall);
  // The looser end layers lower the drop below a bed of the same solid at the core voidage.
  const double same_solid_height = (2 * kD * 0.50 + 4 * kD * 0.62) / 0.62;
  EXPECT_LT(want, ergun(0.38) * same_solid_height);
}

// The axial profile of MeasureBedVoidage on a bed whose answer is known: a
// simple cubic lattice of spheres touching the floor, 8 layers; a slab of one
// diameter from the floor holds exactly one layer, so its voidage is
// 1 - N_layer (pi d^3 / 6) / (pi R^2 d); the slabs hold all the solid.
TEST(PackedBedCorrelations, AxialVoidageProfileOfALatticeBedIsExact) {
  demcal::dem::ParticleArrays p;
  const double radius = 5.3 * kD, floor = 0.01;
  int per_layer = 0;
  for (int k = 0; k < 8; ++k)
    for (int i = -5; i <= 5; ++i)
      for (int j = -5; j <= 5; ++j) {
        const double x = i * kD, y = j * kD;
        if (std::hypot(x, y) > radius - 0.5 * kD) continue;
        p.AddSphere(Eigen::Vector3d(x, y, floor + (k + 0.5) * kD), 0.5 * kD, 1000.0, 0);
        if (k == 0) ++per_layer;
      }
  const BedVoidage bv = MeasureBedVoidage(p, radius, floor);
  ASSERT_EQ(bv.axial.size(), 8u);
  const double area = M_PI * radius * radius;
  const double want = 1.0 - per_layer * (M_PI * kD * kD * kD / 6.0) / (area * kD);
  double solid = 0;
  for (const AxialSlab& s : bv.axial) {
    EXPECT_NEAR(s.voidage, want, 1e-9);
    EXPECT_NEAR(s.z_high_m - s.z_low_m, kD, 1e-12);
    solid += (1 - s.voidage) * area * (s.z_high_m - s.z_low_m);
  }
  EXPECT_NEAR(solid, bv.solid_volume_m3, 1e-9 * bv.solid_volume_m3);
}
