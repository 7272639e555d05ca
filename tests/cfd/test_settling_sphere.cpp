// Single sphere settling in a quiescent liquid (issue 5, test 4): a reference
// ABS sphere (d = 2.93 mm, rho = 1053 kg/m3) released at rest in water-like
// fluid (rho = 1000 kg/m3, mu = 1e-3 Pa s), DEM gravity on, two-way coupling
// with the Gidaspow law (Wen-Yu at eps > 0.8), buoyancy from -V_p grad p,
// reaches the terminal speed of the drag law's own balance
//   (rho_p V_p) g - (-V_p dp/dz) = beta_p(eps, w) w,   dp/dz = -rho g
// within 3 %. A liquid keeps the particle-to-cell fluid mass ratio small, so
// the sphere's own push on the gas of its cell (it is in a cell of 5 d)
// stays small; the fluid velocity at the particle is reported.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/packed_bed.hpp"

namespace {

using namespace demcal::cfd;
namespace dem = demcal::dem;

constexpr double kRhoF = 1000.0, kMu = 1e-3, kG = 9.81;

struct Settled {
  double w_sim = 0, w_before = 0, w_law = 0, w_std = 0, eps = 0, u_f = 0;
  long steps = 0;
};

// One sphere (or a coarse-grained parcel of diameter cg d holding cg^3
// reference spheres) released at rest; w_law is the drag law's terminal speed
// of the ORIGINAL sphere (diameter d) at the parcel's eps.
Settled SettleOne(double cg) {
  const double d = ReferenceSpheres::diameter_m, rho_p = ReferenceSpheres::density_kg_m3;
  const double dx = 5 * d;
  GridSpec spec;
  spec.nx = spec.ny = 7;
  spec.nz = 20;
  spec.cell_size_m = dx;
  spec.origin_m = Eigen::Vector3d(-3.5 * dx, -3.5 * dx, 0.0);
  Grid grid(spec, RevolutionProfile::Cylinder(3.0 * dx, 0.0, spec.nz * dx));
  SolverOptions so;
  so.density_kg_m3 = kRhoF;
  so.viscosity_pa_s = kMu;
  so.gravity_m_s2 = Eigen::Vector3d(0, 0, -kG);
  FlowSolver solver(std::move(grid), so);

  dem::DemConfig cfg;
  cfg.time_step_s = 2e-5;
  cfg.gravity_m_s2 = dem::Vec3(0, 0, -kG);
  dem::DemSystem sys(cfg);
  const int m = sys.materials().Add({"abs", rho_p, ReferenceSpheres::young_modulus_pa, ReferenceSpheres::poisson_ratio});
  dem::PairCoefficients c;
  c.restitution = 0.5;
  c.static_friction = 0.3;
  sys.materials().SetPair(m, m, c);
  // Off the cell centres so the stencil is a true 8-cell one.
  sys.particles().AddSphere(dem::Vec3(0.3 * dx, 0.2 * dx, 17.3 * dx), 0.5 * d * cg, rho_p, m);
  sys.Setup();

  CouplingOptions co;
  co.drag_law = "gidaspow";
  co.coupling_interval = 10;
  co.coarse_grain_ratio = cg;
  CfdDemCoupling coupling(std::move(solver), sys, co);
  const double t_end = std::getenv("T_END") ? std::atof(std::getenv("T_END")) : 1.0;
  std::vector<double> vz;
  while (sys.time_s() < t_end - 1e-12) {
    coupling.Step();
    vz.push_back(sys.particles().velocity_m_s[0].z());
  }
  const double w_sim = -vz.back();
  // Still accelerating? The speed over the last 0.1 s changes by < 0.2 %.
  const double w_before = -vz[vz.size() - 1 - static_cast<std::size_t>(0.1 / coupling.fluid_time_step_s())];

  // The law's own balance at the particle's eps.
  const double eps = coupling.map().Interpolate(0, coupling.map().fluid_fraction());
  const double vp = std::acos(-1.0) * d * d * d / 6;
  const double net_weight = (rho_p - kRhoF) * vp * kG;
  DragInput in;
  in.fluid_fraction = eps;
  in.diameter_m = d;
  in.fluid_density_kg_m3 = kRhoF;
  in.fluid_viscosity_pa_s = kMu;
  double lo = 0.0, hi = 1.0;
  for (int it = 0; it < 200; ++it) {
    in.slip_speed_m_s = 0.5 * (lo + hi);
    (coupling.drag_law().CoefficientPerParticle(in) * in.slip_speed_m_s > net_weight ? hi : lo) = in.slip_speed_m_s;
  }
  const double w_law = 0.5 * (lo + hi);
  const double w_std = TerminalSpeed_m_s(d, rho_p, kRhoF, kMu, kG);
  Settled r;
  r.w_sim = w_sim;
  r.w_before = w_before;
  r.w_law = w_law;
  r.w_std = w_std;
  r.eps = eps;
  r.u_f = coupling.fluid_velocity_at_particles_m_s()[0].z();
  r.steps = coupling.coupling_steps();
  return r;
}

TEST(SettlingSphere, ReachesTheTerminalSpeedOfItsDragLawWithinThreePercent) {
  const auto t0 = std::chrono::steady_clock::now();
  const Settled s = SettleOne(1.0);
  const double err = s.w_sim / s.w_law - 1;
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ measured ] settling sphere: w = %.5f m/s, drag-law terminal %.5f m/s (eps %.5f), w/w_law - 1 = %+.4f;"
              " standard curve %.5f m/s; fluid w at particle %+.2e m/s; change over last 0.1 s %.2e; %ld fluid steps,"
              " %.1f s\n",
              s.w_sim, s.w_law, s.eps, err, s.w_std, s.u_f, (s.w_sim - s.w_before) / s.w_sim, s.steps, secs);
  EXPECT_NEAR(err, 0.0, 0.03);
  EXPECT_LT(std::abs(s.w_sim - s.w_before) / s.w_sim, 0.002);
}

// Coarse graining (CouplingOptions::coarse_grain_ratio): a parcel of 2 d
// holding 8 reference spheres feels 8 x the drag of one sphere at the same
// slip, and 8 x its weight, so it settles at the terminal speed of ONE
// original sphere (the invariance the coarse-grain model is built on), not
// at the faster speed of a real 2 d sphere. Tolerance 3 %, as test 4.
TEST(SettlingSphere, CoarseGrainedParcelSettlesAtTheOriginalSpheresTerminalSpeed) {
  const Settled s = SettleOne(2.0);
  const double w_big = TerminalSpeed_m_s(2 * ReferenceSpheres::diameter_m, ReferenceSpheres::density_kg_m3, kRhoF,
                                          kMu, kG);
  const double err = s.w_sim / s.w_law - 1;
  std::printf("[ measured ] coarse-grained parcel (l = 2): w = %.5f m/s, original sphere's drag-law terminal %.5f m/s"
              " (err %+.4f); a real 2d sphere: %.5f m/s\n",
              s.w_sim, s.w_law, err, w_big);
  EXPECT_NEAR(err, 0.0, 0.03);
  EXPECT_LT(s.w_sim, 0.8 * w_big);  // clearly not the big sphere's speed
}

TEST(Coupling, RefusesAmbientAirInTheDemSystem) {
  GridSpec spec;
  spec.nx = spec.ny = 3;
  spec.nz = 3;
  spec.cell_size_m = 0.01;
  spec.origin_m = Eigen::Vector3d(-0.015, -0.015, 0.0);
  SolverOptions so;
  so.density_kg_m3 = 1.2;
  so.viscosity_pa_s = 1.8e-5;
  FlowSolver solver(Grid(spec, RevolutionProfile::Cylinder(0.015, 0.0, 0.03)), so);
  dem::DemConfig cfg;
  cfg.time_step_s = 1e-5;
  cfg.air.enabled = true;
  dem::DemSystem sys(cfg);
  try {
    CfdDemCoupling c(std::move(solver), sys, CouplingOptions{});
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("AmbientAir"), std::string::npos) << e.what();
  }
}

}  // namespace
