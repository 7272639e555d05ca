// Whole-solver checks: laminar Hagen-Poiseuille pipe flow at Re = 100 on the
// spouted bed's resolution class (11 cells across the diameter, cut-cell
// wall), and a fixed porous bed against Ergun's equation.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <vector>

#include "demcal/cfd/drag.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/solver.hpp"

namespace {

using demcal::cfd::Axis;
using demcal::cfd::FlowSolver;
using demcal::cfd::Grid;
using demcal::cfd::GridSpec;
using demcal::cfd::RevolutionProfile;
using demcal::cfd::SolverOptions;
constexpr double kPi = std::numbers::pi;

// Air-like fluid.
constexpr double kRho = 1.2;
constexpr double kMu = 1.8e-5;

// Grid of n x n cells across (n odd: a cell centre sits on the axis) over a
// cylinder of diameter `diameter`, `nz` cells long.
Grid pipe_grid(double diameter, int n_across, double dx, int nz) {
  GridSpec s;
  s.nx = s.ny = n_across;
  s.nz = nz;
  s.cell_size_m = dx;
  s.origin_m = Eigen::Vector3d(-0.5 * n_across * dx, -0.5 * n_across * dx, 0.0);
  return Grid(s, RevolutionProfile::Cylinder(0.5 * diameter, 0.0, nz * dx));
}

TEST(PipeFlow, LaminarPoiseuilleAtRe100MatchesHagenPoiseuille) {
  const auto t0 = std::chrono::steady_clock::now();
  const double dx = 3e-3;
  const double diameter = 11 * dx;  // 11 cells across the diameter
  const double re = 100.0;
  const double u_mean = re * kMu / (kRho * diameter);
  const int nz = 12 * 11;  // 12 diameters: entrance length ~ 0.06 Re D = 6 D
  SolverOptions opt;
  opt.density_kg_m3 = kRho;
  opt.viscosity_pa_s = kMu;
  opt.gravity_m_s2 = Eigen::Vector3d::Zero();
  opt.inlet_velocity_m_s = u_mean;
  opt.cfl = 0.8;
  FlowSolver solver(pipe_grid(diameter, 13, dx, nz), opt);
  const auto steady = solver.RunToSteadyState(1e-7, 20000);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(steady.converged) << "steps " << steady.steps;

  // Flow rate: the inlet delivers U pi R^2 (exact open area of the bottom).
  const double q_exact = u_mean * kPi * diameter * diameter / 4;
  const double q_mid = solver.VolumeFlowRate(nz / 2);
  EXPECT_NEAR(q_mid, q_exact, 1e-6 * q_exact);

  // Developed region: centreline at 9 D; pressure gradient between 6 D and 10 D.
  const double w_centre = solver.VelocityAt(Eigen::Vector3d(0, 0, 9 * diameter)).z();
  const double dpdz = solver.PressureDrop(6 * diameter, 10 * diameter) / (4 * diameter);
  const double dpdz_exact = 32 * kMu * u_mean / (diameter * diameter);
  const double err_w = w_centre / (2 * u_mean) - 1;
  const double err_p = dpdz / dpdz_exact - 1;
  std::printf("[ measured ] pipe Re=100, D = 11 dx: centreline w/(2U) - 1 = %+.4f, dp/dz / (32 mu U/D^2) - 1 = %+.4f\n",
              err_w, err_p);
  std::printf("[ measured ] %d steps, %.2f s simulated, wall %.1f s, last CG iterations %d, max rel. divergence %.2e\n",
              steady.steps, steady.time_s, secs, steady.last.pressure_iterations,
              steady.last.max_relative_divergence);
  EXPECT_NEAR(err_w, 0.0, 0.02);
  EXPECT_NEAR(err_p, 0.0, 0.02);
  // Projection leaves the velocity divergence-free to the CG tolerance.
  EXPECT_LT(steady.last.max_relative_divergence, 1e-7);
  EXPECT_LT(steady.last.pressure_residual, 1e-9);
}

}  // namespace

namespace {

// Fixed porous bed: eps = 0.4 and the Ergun drag coefficient at the
// superficial velocity in a section of a cylinder; no particles needed.
TEST(PorousBed, PressureDropMatchesErgun) {
  const double dx = 3e-3;
  const double diameter = 11 * dx;
  const int nz = 40;
  const int k_bed0 = 10, k_bed1 = 30;  // bed occupies cell layers [10, 30)
  const double eps = 0.4, d_p = 2.93e-3, u_sup = 0.5;
  SolverOptions opt;
  opt.density_kg_m3 = kRho;
  opt.viscosity_pa_s = kMu;
  opt.gravity_m_s2 = Eigen::Vector3d::Zero();
  opt.inlet_velocity_m_s = u_sup;
  opt.cfl = 0.8;
  FlowSolver solver(pipe_grid(diameter, 13, dx, nz), opt);
  const Grid& g = solver.grid();
  std::vector<double> eps_field(g.cell_count(), 1.0), beta(g.cell_count(), 0.0);
  demcal::cfd::DragInput in;
  in.fluid_fraction = eps;
  in.diameter_m = d_p;
  in.fluid_density_kg_m3 = kRho;
  in.fluid_viscosity_pa_s = kMu;
  in.slip_speed_m_s = u_sup / eps;  // interstitial slip
  const double beta_bed = demcal::cfd::MakeDragLaw("ergun")->CoefficientPerVolume(in);
  for (int k = k_bed0; k < k_bed1; ++k)
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i) {
        eps_field[g.cell(i, j, k)] = eps;
        beta[g.cell(i, j, k)] = beta_bed;
      }
  solver.set_fluid_fraction(eps_field);
  solver.set_particle_drag(beta, std::vector<Eigen::Vector3d>(g.cell_count(), Eigen::Vector3d::Zero()));
  const auto steady = solver.RunToSteadyState(1e-8, 20000);
  ASSERT_TRUE(steady.converged) << "steps " << steady.steps;

  // Ergun (1952): dp/L = 150 mu (1-eps)^2 U/(eps^3 d^2) + 1.75 rho (1-eps) U^2/(eps^3 d).
  const double ergun = 150 * kMu * std::pow(1 - eps, 2) * u_sup / (std::pow(eps, 3) * d_p * d_p) +
                       1.75 * kRho * (1 - eps) * u_sup * u_sup / (std::pow(eps, 3) * d_p);
  // Sections inside the bed, away from its entry and exit.
  const double z0 = (k_bed0 + 3) * dx, z1 = (k_bed1 - 3) * dx;
  const double dpdz = solver.PressureDrop(z0, z1) / (z1 - z0);
  // Whole bed, sections one cell outside it.
  const double dp_bed = solver.PressureDrop((k_bed0 - 1) * dx, (k_bed1 + 1) * dx);
  const double err_grad = dpdz / ergun - 1;
  const double err_bed = dp_bed / (ergun * (k_bed1 - k_bed0) * dx) - 1;
  std::printf("[ measured ] porous bed eps=0.4: in-bed dp/dz / Ergun - 1 = %+.4f; whole-bed dp / (Ergun L) - 1 = %+.4f"
              " (%d steps)\n",
              err_grad, err_bed, steady.steps);
  EXPECT_NEAR(err_grad, 0.0, 0.05);
  EXPECT_NEAR(err_bed, 0.0, 0.05);
  // Continuity with eps: the superficial flow is the inlet flow everywhere.
  const double q = u_sup * g.OpenAreaZFaces_m2(0);
  EXPECT_NEAR(solver.VolumeFlowRate(20), q, 1e-8 * q);
  EXPECT_LT(steady.last.max_relative_divergence, 1e-8);
}

TEST(FlowSolverOptions, InvalidOptionsNameTheField) {
  SolverOptions opt;
  std::string err;
  EXPECT_FALSE(opt.IsValid(&err));
  EXPECT_NE(err.find("density_kg_m3 = 0"), std::string::npos) << err;
  opt.density_kg_m3 = 1.2;
  opt.viscosity_pa_s = 1.8e-5;
  opt.cfl = 1.5;
  EXPECT_FALSE(opt.IsValid(&err));
  EXPECT_NE(err.find("cfl = 1.5"), std::string::npos) << err;
  opt.cfl = 0.5;
  EXPECT_TRUE(opt.IsValid(&err));
  FlowSolver solver(pipe_grid(0.03, 13, 3e-3, 4), opt);
  EXPECT_THROW(solver.set_fluid_fraction(std::vector<double>(3, 1.0)), std::invalid_argument);
  std::vector<double> bad(solver.grid().cell_count(), 1.0);
  bad[5] = 0.0;
  EXPECT_THROW(solver.set_fluid_fraction(bad), std::invalid_argument);
  EXPECT_THROW((void)solver.Step(0.0), std::invalid_argument);
}

}  // namespace

namespace {
// report_divergence = false skips the measurement only: 50 steps of the
// pipe give the same pressures and velocities bit for bit, the report's two
// divergence fields NaN instead of measured.
TEST(PipeFlow, DivergenceReportOffChangesNothingButTheReport) {
  const double dx = 3e-3, diameter = 11 * dx;
  SolverOptions opt;
  opt.density_kg_m3 = kRho;
  opt.viscosity_pa_s = kMu;
  opt.gravity_m_s2 = Eigen::Vector3d::Zero();
  opt.inlet_velocity_m_s = 100.0 * kMu / (kRho * diameter);
  FlowSolver with(pipe_grid(diameter, 13, dx, 40), opt);
  opt.report_divergence = false;
  FlowSolver without(pipe_grid(diameter, 13, dx, 40), opt);
  const double dt = with.StableTimeStep();
  demcal::cfd::StepReport a, b;
  for (int s = 0; s < 50; ++s) {
    a = with.Step(dt);
    b = without.Step(dt);
  }
  EXPECT_LT(a.max_relative_divergence, 1e-6);
  EXPECT_TRUE(std::isnan(b.max_relative_divergence));
  EXPECT_TRUE(std::isnan(b.max_divergence_per_s));
  EXPECT_EQ(a.max_velocity_change_m_s, b.max_velocity_change_m_s);
  const auto sa = with.State(), sb = without.State();
  EXPECT_EQ(sa.pressure_pa, sb.pressure_pa);
  for (int d = 0; d < 3; ++d) EXPECT_EQ(sa.velocity_m_s[d], sb.velocity_m_s[d]);
}
}  // namespace
