// Minimum fluidization (issue 5, test 5): a bed of reference ABS spheres
// (d = 2.93 mm, rho_p = 1053 kg/m3) in a 30 mm cylinder, poured with the DEM
// core and then free, air blown through at stepped superficial velocities
// (0.4, 0.6, 0.8 x the Ergun-balance velocity held 0.1 s each, the last
// 0.05 s averaged; 1.3 and 1.5 x held 1.0 s each, the last 0.8 s averaged).
// Required (issue 5): the pressure drop levels off at the bed's net weight per
// area W/A = N m_p g (1 - rho/rho_p) / A within 5 %, and the onset velocity
// (where the fixed-bed branch, fitted as a U + b U^2, meets the plateau) lies
// within 15 % of the velocity at which Ergun's (1952) drop at the bed's
// measured voidage equals W/A. Both reference values are independent of the
// CFD-DEM run: W/A from the particle count, Ergun from the poured voidage.
//
// What carries the weight (measured, printed with [ measured ]): the vertical
// force balance of the bed, fluid force on the particles (drag + -V_p grad p,
// buoyancy included) + contact forces of floor, column wall and lid, against
// the gross weight; the momentum change over the window closes it.
//
// Choices, and why (docs/cfd.md section 7, "Minimum fluidization"):
// - Mapping `divided`, not the default `trilinear`: the cells are 3 d and the
//   distributor (DEM floor plane) lies on a cell face. Trilinear weights put
//   up to 1/3 of each bottom particle's volume into the empty plenum layer,
//   so the bottom particles see an eps raised towards 1 and a slip and
//   pressure gradient averaged with the plenum's; measured at 1.3 U_Ergun
//   the floor then carries 13 % of the weight and the plateau is 0.90 / 0.83
//   W/A. The divided mapping keeps the solid above the floor (floor: 6 %).
// - Particle-particle and particle-wall friction 0.5, as poured (no friction
//   switched off): the column wall carries 4.5 % of the weight in the fixed
//   bed at 0.4 U_Ergun but 0 to -1.5 % (downward) when fluidized, so wall
//   friction (Janssen-like support) is not what was missing.
// - 0.8 s averages: the bed slugs in this 10-diameter column; with 0.3 s the
//   rate of change of the bed's momentum was still 7.6 % of W at 1.5 U_Ergun.
// - Sections: the middle of the upper plenum layer (below every cell that
//   holds solid) and the top layer's middle, half a cell below the DEM lid;
//   the gas's own hydrostatic head is removed (FrictionalPressureDrop). The
//   lowest plenum layer gives the same drop to 2e-4 W/A.
// Two discretisation errors of the gas grid (3.4 cells across) remain and
// partly cancel; measured figures in docs/cfd.md:
// - the floor carries 3-6 % of W when fluidized: the bottom cell's particles
//   get ~0.86-0.92 of their weight, because the cell-centred gas velocity
//   there averages the face at the distributor (face eps the mean of plenum
//   and bed, so a low interstitial velocity) with the face above;
// - the measured drop is the fluid force on the particles over the area of
//   the z faces that carry velocity (cut faces with centre outside the
//   vessel are closed), 0.965 pi R^2 here: dp x A_open / W equals the fluid
//   force / W to 0.5 % at every point, so dp / (W/A) is 3.7 % above it.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/packed_bed.hpp"

namespace {

using namespace demcal::cfd;
namespace dem = demcal::dem;

// Vertical contact force of each wall on the particles [N] at the current
// state: every wall contact re-evaluated with the system's contact law from
// the positions, velocities and stored tangential springs (a vanishing dt, so
// the springs are not advanced a second time). dem_core keeps no wall-force
// accumulator.
std::vector<double> WallForcesZ(dem::DemSystem& sys) {
  const auto& p = sys.particles();
  const int nw = sys.num_walls();
  std::vector<int> off(nw + 1, 0);
  for (int w = 0; w < nw; ++w) off[w + 1] = off[w] + sys.wall(w).NumFacets();
  const int nf = off[nw];
  const auto& hist = sys.wall_history();
  std::vector<double> fz(nw, 0.0);
  dem::WallContact wc[dem::kMaxWallContacts];
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double ri = p.radius_m[i];
    for (int w = 0; w < nw; ++w) {
      const dem::Wall& wall = sys.wall(w);
      const int nc = wall.Contacts(p.position_m[i], ri, wc);
      for (int c = 0; c < nc; ++c) {
        dem::ContactHistory h = hist[i * nf + off[w] + wc[c].facet];
        dem::ContactKinematics kin;
        kin.n = wc[c].n;
        kin.overlap_m = wc[c].overlap_m;
        kin.arm_i_m = ri - kin.overlap_m;
        kin.arm_j_m = 0.0;
        kin.r_eff_m = ri;
        kin.m_eff_kg = p.contact_mass_kg[i];
        kin.inertia_roll_kg_m2 = p.inertia_kg_m2[i] + p.mass_kg[i] * kin.arm_i_m * kin.arm_i_m;
        const dem::Vec3& wi = p.angular_velocity_rad_s[i];
        kin.v_rel_m_s = p.velocity_m_s[i] + wi.cross(kin.arm_i_m * kin.n) - wc[c].wall_velocity_m_s;
        kin.omega_rel_rad_s = wi - wall.AngularVelocity_rad_s();
        const auto res = sys.law().Compute(sys.law().Pair(p.material[i], wall.material()), kin, h, 1e-12);
        fz[w] += res.force_on_i_n.z();
      }
    }
  }
  return fz;
}

TEST(MinimumFluidization, PressureDropLevelsOffAtBedWeightNearErgunBalanceVelocity) {
  const auto t0 = std::chrono::steady_clock::now();
  const double d = ReferenceSpheres::diameter_m, rho_p = ReferenceSpheres::density_kg_m3;
  const double rho = ReferenceAir::density_kg_m3, mu = ReferenceAir::viscosity_pa_s, g = 9.81;
  const double diameter = 0.030, radius = 0.5 * diameter, dx = 3 * d;
  PackingOptions po;
  po.column_diameter_m = diameter;
  po.particle_count = 1200;
  PackingReport pr;
  auto sys = PackCylinderBed(RevolutionProfile::Cylinder(radius, 0.0, 1.0), po, &pr);
  const BedVoidage bv = MeasureBedVoidage(sys->particles(), radius, 0.0);
  // Walls: 0 column, 1 floor (PackCylinderBed), 2 lid. Freeboard: the gas grid
  // reaches 4 bed heights; the DEM lid at its top keeps slugs inside.
  const double z_top = 4.0 * bv.bed_height_m;
  sys->AddWall(std::make_unique<dem::PlaneWall>(1, dem::Vec3(0, 0, z_top), dem::Vec3(0, 0, -1), "lid"));
  sys->Setup();
  ASSERT_EQ(sys->num_walls(), 3);
  const double area = std::numbers::pi * radius * radius;
  const std::size_t np = sys->particles().size();
  const double mp = sys->particles().mass_kg[0];
  const double w_gross = np * mp * g;
  const double w_over_a = w_gross * (1 - rho / rho_p) / area;
  // Ergun (1952) balance: 150 mu (1-e)^2 U/(e^3 d^2) + 1.75 rho (1-e) U^2/(e^3 d) = (W/A) / H.
  const double e = bv.voidage;
  const double qa = 1.75 * rho * (1 - e) / (e * e * e * d), qb = 150 * mu * (1 - e) * (1 - e) / (e * e * e * d * d);
  const double target = w_over_a / bv.bed_height_m;
  const double u_ergun = (-qb + std::sqrt(qb * qb + 4 * qa * target)) / (2 * qa);

  SolverOptions so;
  so.density_kg_m3 = rho;
  so.viscosity_pa_s = mu;
  Grid grid = CylinderBedGrid(diameter, 0.0, z_top, dx);
  const double z_low = -0.5 * dx, z_high = grid.origin().z() + (grid.nz() - 0.5) * dx;
  // Open area of the z faces that carry velocity in a bed layer (aperture > 0,
  // centre inside the vessel), over pi R^2: the area the gas's vertical
  // momentum passes.
  double a_faces = 0.0;
  for (int j = 0; j < grid.ny(); ++j)
    for (int i = 0; i < grid.nx(); ++i) {
      const Eigen::Vector3d fc = grid.FaceCentre(Axis::kZ, i, j, 3);
      if (fc.x() * fc.x() + fc.y() * fc.y() < radius * radius)
        a_faces += grid.face_open_fraction(Axis::kZ, i, j, 3) * dx * dx;
    }
  FlowSolver solver(std::move(grid), so);
  CouplingOptions co;
  co.drag_law = "gidaspow";
  co.coupling_interval = 10;
  co.mapping.method = MappingMethod::kDivided;
  co.drop_low_m = z_low;
  co.drop_high_m = z_high;
  CfdDemCoupling coupling(std::move(solver), *sys, co);

  const std::vector<double> factors = {0.4, 0.6, 0.8, 1.3, 1.5};
  std::vector<double> u, dp;
  double worst_closure = 0.0;
  for (double f : factors) {
    const double hold = f < 1 ? 0.1 : 1.0, average = f < 1 ? 0.05 : 0.8;
    const int steps = static_cast<int>(std::lround(hold / coupling.fluid_time_step_s()));
    const int n_avg = static_cast<int>(std::lround(average / coupling.fluid_time_step_s()));
    coupling.solver().set_inlet_velocity(f * u_ergun);
    coupling.Run(steps - n_avg);
    auto momentum_z = [&] {
      double m = 0;
      for (std::size_t i = 0; i < np; ++i) m += sys->particles().mass_kg[i] * sys->particles().velocity_m_s[i].z();
      return m;
    };
    const double p_start = momentum_z(), t_start = sys->time_s();
    constexpr int kBlocks = 4;  // block means for the standard error of the average
    std::vector<double> block(kBlocks, 0.0);
    double sum = 0, f_fluid = 0, f_col = 0, f_floor = 0, f_lid = 0;
    for (int s = 0; s < n_avg; ++s) {
      coupling.Step();
      const double v = coupling.FrictionalPressureDrop(z_low, z_high);
      sum += v;
      block[std::min(kBlocks - 1, s * kBlocks / n_avg)] += v;
      for (std::size_t i = 0; i < np; ++i) f_fluid += sys->particles().external_force_n[i].z();
      const std::vector<double> fw = WallForcesZ(*sys);
      f_col += fw[0];
      f_floor += fw[1];
      f_lid += fw[2];
    }
    const double dpdt = (momentum_z() - p_start) / (sys->time_s() - t_start);
    u.push_back(f * u_ergun);
    dp.push_back(sum / n_avg);
    double mean_b = 0, var_b = 0;
    for (double& b : block) b /= n_avg / static_cast<double>(kBlocks), mean_b += b / kBlocks;
    for (double b : block) var_b += (b - mean_b) * (b - mean_b) / (kBlocks - 1);
    f_fluid /= n_avg * w_gross;
    f_col /= n_avg * w_gross;
    f_floor /= n_avg * w_gross;
    f_lid /= n_avg * w_gross;
    // Newton: fluid + walls - W = d(momentum)/dt, averaged over the window.
    const double closure = f_fluid + f_col + f_floor + f_lid - 1.0 - dpdt / w_gross;
    worst_closure = std::max(worst_closure, std::abs(closure));
    double z_max = 0;
    for (const auto& x : sys->particles().position_m) z_max = std::max(z_max, x.z());
    std::printf("[ measured ] U = %.4f m/s (%.2f U_Ergun): dp = %.2f Pa = %.4f W/A (+-%.4f, block s.e.); highest particle %.1f mm\n",
                u.back(), f, dp.back(), dp.back() / w_over_a, std::sqrt(var_b / kBlocks) / w_over_a, 1e3 * z_max);
    std::printf("[ measured ]   per weight: fluid force %.4f, floor %.4f, column wall %.4f, lid %.4f, dP/dt %+.4f;"
                " dp x open z-face area / W %.4f\n",
                f_fluid, f_floor, f_col, f_lid, dpdt / w_gross, dp.back() * a_faces / w_gross);
  }
  const double plateau = 0.5 * (dp[dp.size() - 1] + dp[dp.size() - 2]);
  // Fixed-bed branch: points below 0.85 of the plateau, least squares a U + b U^2.
  Eigen::MatrixXd a(0, 2);
  Eigen::VectorXd y(0);
  for (std::size_t k = 0; k < u.size(); ++k)
    if (dp[k] < 0.85 * plateau) {
      a.conservativeResize(a.rows() + 1, 2);
      y.conservativeResize(y.size() + 1);
      a.row(a.rows() - 1) << u[k], u[k] * u[k];
      y[y.size() - 1] = dp[k];
    }
  ASSERT_GE(a.rows(), 2) << "fewer than two fixed-bed points";
  const Eigen::Vector2d ab = a.colPivHouseholderQr().solve(y);
  const double u_onset = (-ab[0] + std::sqrt(ab[0] * ab[0] + 4 * ab[1] * plateau)) / (2 * ab[1]);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ measured ] %zu particles, voidage %.4f, H %.4f m; W/A = %.2f Pa, plateau %.2f Pa (%+.4f);"
              " onset %.4f m/s, Ergun balance %.4f m/s (%+.4f); open z-face area / pi R^2 %.4f; %.1f s\n",
              np, e, bv.bed_height_m, w_over_a, plateau, plateau / w_over_a - 1, u_onset, u_ergun, u_onset / u_ergun - 1,
              a_faces / area, secs);
  std::printf("[ measured ] force balance closure (fluid + walls - W - dP/dt) / W: worst %.4f\n", worst_closure);
  EXPECT_NEAR(plateau / w_over_a - 1, 0.0, 0.05);
  EXPECT_NEAR(u_onset / u_ergun - 1, 0.0, 0.15);
  // The force balance the figures above rest on closes (Newton's second law;
  // the wall forces are re-evaluated once per fluid step, so 2 % of W).
  EXPECT_LT(worst_closure, 0.02);
}

}  // namespace
