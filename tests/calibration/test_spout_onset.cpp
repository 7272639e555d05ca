// Issue 6, must-show 5: a reduced CFD-DEM spouted bed that must NOT spout at
// a low inlet velocity and MUST spout at a high one. The test runs the whole
// coupled chain (fill, cut-cell gas, drag both ways, void fraction, the
// solid-fraction criterion), so it fails if the coupling breaks in either
// direction:
//  - no drag on the particles: no channel at 18 m/s;
//  - no particles seen by the gas (eps = 1) or a wrong drag magnitude: the
//    fixed-bed pressure drop at 6 m/s leaves the band around Ergun;
//  - drag far too large: the bed spouts (or the channel opens) at 6 m/s.
//
// Reduced case (about 1-2 min on one core): the 200 g load as 4,106 parcels
// of 1.5 d (coarse-grain drag scaling, cfd_core CouplingOptions), the
// reference geometry with the cone truncated at 9 cm and a 7 cm column
// (the 6 cm bed and its fountain fit; the gas grid is a quarter of the
// full one), the independent-points protocol: 0.3 s per velocity from the
// static bed, the last 0.1 s averaged.
//
// Velocities: the quick runs put U_ms of this load at 12 m/s (breakthrough
// on the rising branch 12.5 m/s, docs/validation.md); 6 m/s is half of it,
// 18 m/s one and a half times.
//
// Independent reference for the fixed bed at 6 m/s: Ergun's equation (Ergun
// 1952, Chem. Eng. Prog. 48, 89; dp/L = 150 mu (1-eps)^2 U/(eps^3 d^2) +
// 1.75 rho (1-eps) U^2/(eps^3 d)) integrated over the frustum of the settled
// bed with one-dimensional flow, U(z) = Q / A(z), the fill's voidage and the
// original particle diameter (a coarse-grained parcel carries the drag of
// l^3 original particles). Tolerance 30 %: the one-dimensional estimate
// ignores the radial spreading of the jet that enters through the cone
// bottom, the looser wall layer of a poured bed (the fill's voidage is a
// mean) and the +3.7 % bias of the closed cut faces (docs/cfd.md). Measured
// when the test was written: -16 %.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <numbers>
#include <string>

#include "demcal/calib/grid_convergence_run.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "reduced_vessel.hpp"

namespace {
using namespace demcal::calib;
using demcal::calib::testing::FillReducedBed;
using demcal::calib::testing::MakeReducedBed;
using demcal::calib::testing::ReducedBed;

double ErgunFrustum_pa(double q_m3_s, double r0_m, double tan_gamma, double h_m, double eps, double d_m,
                       double mu_pa_s, double rho_kg_m3) {
  const double a = 150.0 * mu_pa_s * (1 - eps) * (1 - eps) / (eps * eps * eps * d_m * d_m);
  const double b = 1.75 * rho_kg_m3 * (1 - eps) / (eps * eps * eps * d_m);
  const int n = 4000;
  double dp = 0;
  for (int i = 0; i < n; ++i) {
    const double z = (i + 0.5) * h_m / n;
    const double rz = r0_m + z * tan_gamma;
    const double u = q_m3_s / (std::numbers::pi * rz * rz);
    dp += (a * u + b * u * u) * h_m / n;
  }
  return dp;
}

TEST(SpoutOnset, ReducedBedDoesNotSpoutAtHalfAndSpoutsAtOneAndAHalfTimesUms) {
  ReducedBed rb = MakeReducedBed(std::string(DEMCAL_BINARY_DIR) + "/test_spout_onset");
  auto& [set, geo, o] = rb;
  const std::string dir = o.out_dir;
  o.protocol = SpoutProtocol::kPoints;
  o.velocities_m_s = {6.0, 18.0};
  o.point_time_s = 0.3;
  o.average_time_s = 0.1;
  o.checkpoint_every_s = 0;

  const FillResult bed = FillReducedBed(rb);
  ASSERT_TRUE(bed.settled);
  // The truncated vessel holds the bed: its surface is below the cone cut.
  ASSERT_LT(bed.bed_height_m, 0.08);

  const SpoutResult r = RunSpout(set, geo, o);
  ASSERT_EQ(r.curve.size(), 2u);
  const SpoutCurvePoint& low = r.curve[0];
  const SpoutCurvePoint& high = r.curve[1];
  ASSERT_DOUBLE_EQ(low.u_m_s, 6.0);
  ASSERT_DOUBLE_EQ(high.u_m_s, 18.0);

  // 6 m/s: a fixed bed. No channel, a dense plug on the axis, a steady drop
  // close to Ergun's.
  EXPECT_FALSE(low.channel);
  EXPECT_GT(low.axis_solid_fraction_max, 0.5);
  const double q = 6.0 * std::numbers::pi / 4 * std::pow(2 * geo.venturi_inlet_radius_m, 2);
  const double ergun = ErgunFrustum_pa(q, geo.cone_bottom_radius_m, std::tan(geo.cone_half_angle_deg * std::numbers::pi / 180),
                                       bed.bed_height_m, bed.bed_voidage, set.particle.diameter_m, o.gas_viscosity_pa_s,
                                       o.gas_density_kg_m3);
  EXPECT_NEAR(low.dp_pa / ergun, 1.0, 0.30) << "dp " << low.dp_pa << " Pa, 1-D Ergun over the frustum " << ergun << " Pa";
  EXPECT_LT(low.dp_sd_pa, 0.05 * low.dp_pa);

  // 18 m/s: spouting. An open low-solid channel from the inlet to the
  // freeboard, the axis emptied, the drop below the weight per bottom area.
  EXPECT_TRUE(high.channel);
  EXPECT_LT(high.axis_solid_fraction_max, 0.25);
  EXPECT_GT(high.dp_pa, 0.0);
  EXPECT_LT(high.dp_pa, r.bed_weight_per_area_pa);
  std::filesystem::remove_all(dir);
}

// `demcal gci --bed` (issue 13 point 2, the frozen bed): on each of three
// grids the inlet pressure with the static bed held fixed in the gas, less
// the single-phase inlet pressure on the same grid, is the bed's frictional
// drop; at 6 m/s it must match the 1-D Ergun frustum drop of the fill within
// the 30 % of the onset test above (same bed, same reasons). It fails when the
// bed is not seen (difference near 0) or its drag is wrong. Grids 3 d, 2.6 d
// and 2.3 d (no closing of the 16 mm throat on these), 0.06 s from rest with
// the last 0.03 s averaged: the gas through a packed bed settles within a few
// hundredths of a second (measured here: drift below 1 % of the response).
// The second response (the spout run's dp, screen to outlet) must show the
// same bed drop.
TEST(SpoutOnset, FrozenBedGciResponseExceedsTheSinglePhaseOneByTheErgunDropOnEveryGrid) {
  ReducedBed rb = MakeReducedBed(std::string(DEMCAL_BINARY_DIR) + "/test_gci_frozen_bed");
  auto& [set, geo, o] = rb;
  const FillResult bed = FillReducedBed(rb);
  ASSERT_TRUE(bed.settled);
  VesselGciOptions g;
  const double d = set.particle.diameter_m;
  g.cell_sizes_m = {3.0 * d, 2.6 * d, 2.3 * d};
  g.inlet_velocity_m_s = 6.0;
  g.simulated_time_s = 0.06;
  g.average_time_s = 0.03;
  const VesselGciResult single = RunVesselGci(geo, g);
  g.bed_checkpoint = o.bed_checkpoint;
  g.bed_set = set;
  g.bed_particles = static_cast<int>(std::lround(ReferenceParticleCount(200) / std::pow(o.coarse_grain_ratio, 3)));
  g.bed_coarse_grain_ratio = o.coarse_grain_ratio;
  const VesselGciResult frozen = RunVesselGci(geo, g);
  ASSERT_EQ(single.runs.size(), 3u);
  ASSERT_EQ(frozen.runs.size(), 3u);
  const double q = 6.0 * std::numbers::pi / 4 * std::pow(2 * geo.venturi_inlet_radius_m, 2);
  const double ergun = ErgunFrustum_pa(q, geo.cone_bottom_radius_m, std::tan(geo.cone_half_angle_deg * std::numbers::pi / 180),
                                       bed.bed_height_m, bed.bed_voidage, d, g.gas_viscosity_pa_s, g.gas_density_kg_m3);
  for (int i = 0; i < 3; ++i) {
    const double bed_drop = frozen.runs[i].inlet_pressure_pa - single.runs[i].inlet_pressure_pa;
    std::printf("dx %.2f mm: single %.1f Pa, frozen %.1f Pa (drift %.1f), bed %.1f Pa, Ergun %.1f Pa (%+.1f %%)\n",
                1e3 * frozen.runs[i].cell_size_m, single.runs[i].inlet_pressure_pa, frozen.runs[i].inlet_pressure_pa,
                frozen.runs[i].drift_pa, bed_drop, ergun, 100 * (bed_drop / ergun - 1));
    EXPECT_NEAR(bed_drop / ergun, 1.0, 0.30) << "grid " << frozen.runs[i].cell_size_m;
    // The second response reads the bed's drop directly (screen to outlet).
    std::printf("  section drop: frozen %.1f Pa, single phase %.1f Pa\n", frozen.runs[i].section_drop_pa,
                single.runs[i].section_drop_pa);
    EXPECT_NEAR((frozen.runs[i].section_drop_pa - single.runs[i].section_drop_pa) / ergun, 1.0, 0.30);
    EXPECT_LT(std::abs(frozen.runs[i].drift_pa), 0.02 * frozen.runs[i].inlet_pressure_pa) << "not settled";
  }
  EXPECT_EQ(ToJson(frozen)["options"]["bed_particles"], g.bed_particles);
  std::filesystem::remove_all(o.out_dir);
}

}  // namespace
