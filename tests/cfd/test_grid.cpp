// Grid and cut-cell geometry of an axisymmetric vessel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <stdexcept>

#include "demcal/cfd/grid.hpp"

namespace {

using demcal::cfd::Axis;
using demcal::cfd::Grid;
using demcal::cfd::RevolutionProfile;
constexpr double kPi = std::numbers::pi;

TEST(DiscGeometry, DiscRectangleAreaMatchesKnownCases) {
  const double r = 1.0;
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(r, -2, 2, -2, 2), kPi, 1e-13);
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(r, 0, 2, 0, 2), kPi / 4, 1e-13);
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(r, -0.5, 0.5, -0.5, 0.5), 1.0, 1e-13);
  // Half-disc strip y in [0, 2]: pi/2.
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(r, -3, 3, 0, 2), kPi / 2, 1e-13);
  // Circular segment beyond x = 0.5: r^2 acos(0.5) - 0.5 sqrt(r^2 - 0.25).
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(r, 0.5, 2, -2, 2), std::acos(0.5) - 0.5 * std::sqrt(0.75), 1e-13);
  EXPECT_EQ(demcal::cfd::DiscRectangleArea(r, 1.5, 2, -2, 2), 0.0);
  // Rectangle edge tangent to the circle (y0 = -r): regression for a cell of
  // an odd grid over a pipe of 11 cells diameter.
  double num = 0.0;
  const int n = 200000;
  for (int p = 0; p < n; ++p) num += demcal::cfd::DiscChordOverlap(5.5, -0.5 + (p + 0.5) / n, -5.5, -4.5) / n;
  EXPECT_NEAR(demcal::cfd::DiscRectangleArea(5.5, -0.5, 0.5, -5.5, -4.5), num, 1e-8);
}

// Open area of the bottom and top z-faces equals pi r^2 for spouted-bed inlet
// radii at the spouted bed's resolution.
TEST(GridGeometry, InletAndOutletOpenAreaMatchesCircle) {
  for (auto [r, dx] : {std::pair{0.015, 0.003}, std::pair{0.0127, 0.003}, std::pair{0.1, 0.003},
                       std::pair{0.1, 0.01}, std::pair{0.0165, 0.003}}) {
    const Grid g = Grid::Covering(RevolutionProfile::Cylinder(r, 0.0, 4 * dx), dx);
    const double exact = kPi * r * r;
    SCOPED_TRACE("r = " + std::to_string(r) + " dx = " + std::to_string(dx));
    EXPECT_NEAR(g.OpenAreaZFaces_m2(0), exact, 0.01 * exact);
    EXPECT_NEAR(g.OpenAreaZFaces_m2(g.nz()), exact, 0.01 * exact);
    // The exact disc-square area makes this far better than 1 %.
    EXPECT_NEAR(g.OpenAreaZFaces_m2(0), exact, 1e-8 * exact);
  }
}

TEST(GridGeometry, ConeOpenVolumeMatchesFrustum) {
  // Conical spouted-bed-like section: r from 15 mm at z = 0 to 100 mm at
  // z = 150 mm, then a column of 100 mm radius up to 200 mm.
  const RevolutionProfile cone({{0.0, 0.015}, {0.15, 0.10}, {0.20, 0.10}});
  const Grid g = Grid::Covering(cone, 0.005);
  const double h = 0.15, r1 = 0.015, r2 = 0.10;
  const double exact = kPi * h / 3 * (r1 * r1 + r1 * r2 + r2 * r2) + kPi * r2 * r2 * 0.05;
  std::printf("[ measured ] cone+column open volume relative error = %.3e (dx = 5 mm)\n",
              (g.OpenVolume_m3() - exact) / exact);
  EXPECT_NEAR(g.OpenVolume_m3(), exact, 0.01 * exact);
  EXPECT_NEAR(g.OpenVolume_m3(), exact, 1e-5 * exact) << "quadrature error larger than expected";
  // z-face apertures at every layer match the local circle.
  for (int k = 0; k <= g.nz(); ++k) {
    const double z = g.origin().z() + k * g.dx();
    const double r = cone.RadiusAt(z);
    EXPECT_NEAR(g.OpenAreaZFaces_m2(k), kPi * r * r, 1e-8 * kPi * r * r);
  }
}

TEST(GridGeometry, SideFaceAperturesAreConsistentWithCellFractions) {
  // For a cylinder, a full cell has all apertures 1, an outside cell all 0,
  // and the side apertures of a cut cell lie in [0, 1].
  const Grid g = Grid::Covering(RevolutionProfile::Cylinder(0.05, 0.0, 0.02), 0.01);
  int full = 0, cut = 0;
  for (int j = 0; j < g.ny(); ++j)
    for (int i = 0; i < g.nx(); ++i) {
      const double k = g.cell_open_fraction(i, j, 0);
      if (k == 1.0) {
        ++full;
        EXPECT_NEAR(g.face_open_fraction(Axis::kX, i, j, 0), 1.0, 1e-12);
        EXPECT_NEAR(g.face_open_fraction(Axis::kY, i, j + 1, 0), 1.0, 1e-12);
      } else if (k > 0.0) {
        ++cut;
      }
      // Constant radius: cell open fraction equals the z-face aperture.
      EXPECT_NEAR(k, g.face_open_fraction(Axis::kZ, i, j, 0), 1e-12);
    }
  EXPECT_GT(full, 0);
  EXPECT_GT(cut, 0);
  // Side face aperture of the x-face at x = 0 column equals chord overlap.
  const int i0 = g.nx() / 2;  // face at x = 0
  double side = 0.0;
  for (int j = 0; j < g.ny(); ++j) side += g.face_open_fraction(Axis::kX, i0, j, 0) * g.dx() * g.dx();
  EXPECT_NEAR(side, 2 * 0.05 * g.dx(), 1e-12);
}

TEST(VesselProfile, ReadsCsvAndRejectsBadInput) {
  const auto path = std::filesystem::temp_directory_path() / "demcal_cfd_profile_test.csv";
  {
    std::ofstream f(path);
    f << "# test vessel\nz_m,r_m\n0.0,0.01\n0.1,0.05\n";
  }
  const auto p = RevolutionProfile::FromCsv(path.string());
  EXPECT_NEAR(p.RadiusAt(0.05), 0.03, 1e-15);
  EXPECT_NEAR(p.RadiusAt(-1.0), 0.01, 1e-15);
  {
    std::ofstream f(path);
    f << "z_m,r_m\n0.0,0.01\n0.1,abc\n";
  }
  try {
    (void)RevolutionProfile::FromCsv(path.string());
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":3:"), std::string::npos) << e.what();
  }
  std::filesystem::remove(path);
  EXPECT_THROW(RevolutionProfile({{0.0, 0.1}, {0.0, 0.2}}), std::invalid_argument);
  EXPECT_THROW(RevolutionProfile({{0.0, -0.1}, {1.0, 0.2}}), std::invalid_argument);
}

}  // namespace
