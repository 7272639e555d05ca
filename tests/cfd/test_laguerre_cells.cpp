// Issue 13 point 1, docs/cfd.md "Session 16": radical-Voronoi (Laguerre)
// cells of a packing (laguerre_cells.hpp, voro++) and the voidage estimator
// on them (ParticleVoidageOptions::laguerre_volume):
//  - a face's share of a cell's volume inside the cylinder is exact, also for
//    a nearly vertical face;
//  - tiling: the cells of a random polydisperse packing in a cylinder sum to
//    the cylinder's volume to 1e-9 (each cell clipped by the cylinder
//    exactly), and every sphere lies in its own cell (W >= V);
//  - a simple cubic lattice in a box whose walls sit half a pitch from the
//    outer centres: every cell is pitch^3 and the estimator gives the
//    lattice's solid fraction to 1e-12;
//  - a wall gap: a column of R = 4 d filled with rings of spheres, the
//    wall ring looser than the core (as a packed bed's wall layer); the
//    particles' estimates, weighted by their volumes, should account for
//    the domain's volume (the harmonic mean of phi_p over the solid equals
//    the exact solid fraction of the column); the particle-centred point
//    estimate does not (the half-diameter gap between the wall and the wall
//    ring's centres holds no centre: it is denser), the Laguerre estimate
//    does to a stated tolerance.
//  - docs/cfd.md "Session 16 (continued)": the cross-section slab voidage of
//    the ring column is each layer's exact voidage; the wall term at it
//    (wall_drag_voidage "slab") with Carman's a_w = 4/D summed over the
//    column's particles, each weighted by its Laguerre volume share, is the
//    Mehta & Hawley / Eisfeld & Schnitzlein viscous wall excess of the column
//    at its voidage (Ergun x (A_w^2 - 1)) to 1e-9, and at the particles' own
//    voidage it is not; the end layers kept apart (ends_apart_m) make the
//    balance hold in each end layer on its own.
//  - docs/cfd.md "Session 17": the surface cells cut at their own sphere's
//    top (LaguerreDomain::surface_top_m; laguerre_top "own"): on a lattice
//    the cut is the known slab above the top layer's tops, the other cells
//    untouched; on a random packing the cut cells plus the cut volume tile
//    the reference's cylinder (floor to the highest sphere top) exactly,
//    every sphere stays in its cell, and the balanced estimate's claimed
//    volumes add up to the cut cells.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <stdexcept>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/laguerre_cells.hpp"
#include "demcal/cfd/particle_voidage.hpp"
#include "demcal/dem/particles.hpp"

namespace {

using namespace demcal;
using namespace demcal::cfd;
constexpr double kPi = std::numbers::pi;

// FaceDiscIntegral: int z n_z dA over a planar face's part inside the
// cylinder, against closed forms.
TEST(LaguerreCells, FaceDiscIntegralIsExact) {
  auto face = [](double x0, double y0, double x1, double y1, double z0, double gx) {  // z = z0 + gx x, CCW from above
    std::vector<Eigen::Vector3d> f;
    for (auto [x, y] : {std::pair{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}}) f.emplace_back(x, y, z0 + gx * x);
    return f;
  };
  const double R = 1.5, h = 0.7;
  // A horizontal face holding the disc: h pi R^2 (facing down: the negative).
  EXPECT_NEAR(FaceDiscIntegral(face(-2, -2, 2, 2, h, 0), R), h * kPi * R * R, 1e-14);
  std::vector<Eigen::Vector3d> down = face(-2, -2, 2, 2, h, 0);
  std::reverse(down.begin(), down.end());
  EXPECT_NEAR(FaceDiscIntegral(down, R), -h * kPi * R * R, 1e-14);
  // Inside the disc: h x its area; outside: 0.
  EXPECT_NEAR(FaceDiscIntegral(face(0.1, 0.2, 0.5, 0.4, h, 0), R), h * 0.08, 1e-15);
  EXPECT_EQ(FaceDiscIntegral(face(2, 2, 3, 3, h, 0), R), 0.0);
  // The quadrant [0, 2]^2 on the tilted plane z = h + 0.5 x: int (h + x / 2)
  // over the quarter disc = h pi R^2 / 4 + R^3 / 6 (n_z dA is the projected dA).
  EXPECT_NEAR(FaceDiscIntegral(face(0, 0, 2, 2, h, 0.5), R), h * kPi * R * R / 4 + R * R * R / 6, 1e-14);
  // A strip |x| < a crossing the disc: h x 2 (a sqrt(R^2 - a^2) + R^2 asin(a / R)).
  const double a = 0.3;
  EXPECT_NEAR(FaceDiscIntegral(face(-a, -3, a, 3, h, 0), R),
              h * 2 * (a * std::sqrt(R * R - a * a) + R * R * std::asin(a / R)), 1e-14);
  // A nearly vertical face (the plane x = 1 + 1e-9 z, z from 0 to 1, y from
  // -2 to 2): its projection is a sliver of width 1e-9 across the circle at
  // x = 1, so the integral is n_z x int z dA = about -1e-9 x 1/2 x chord
  // 2 sqrt(R^2 - 1), to its own relative precision (no 1 / n_z growth).
  std::vector<Eigen::Vector3d> v{{1.0, -2.0, 0.0}, {1.0, 2.0, 0.0}, {1.0 + 1e-9, 2.0, 1.0}, {1.0 + 1e-9, -2.0, 1.0}};
  const double chord = 2 * std::sqrt(R * R - 1.0);
  EXPECT_NEAR(FaceDiscIntegral(v, R) / (-1e-9 * 0.5 * chord), 1.0, 1e-6);
}

// Random sequential addition of polydisperse spheres (d in [0.8, 1.2] d0)
// in a cylinder of radius R above a floor at 0 and below H: no overlaps,
// every sphere inside.
dem::ParticleArrays RandomPacking(double d0, double R, double H, int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  dem::ParticleArrays p;
  for (int tries = 0; tries < 400000 && static_cast<int>(p.size()) < n; ++tries) {
    const double r = 0.5 * d0 * (0.8 + 0.4 * u(rng));
    const double rho = (R - r) * std::sqrt(u(rng)), th = 2 * kPi * u(rng);
    const dem::Vec3 x(rho * std::cos(th), rho * std::sin(th), r + (H - 2 * r) * u(rng));
    bool ok = true;
    for (std::size_t j = 0; j < p.size() && ok; ++j)
      ok = (p.position_m[j] - x).norm() >= r + p.radius_m[j];
    if (ok) p.AddSphere(x, r, 1000.0, 0);
  }
  return p;
}

TEST(LaguerreCells, CellsOfARandomPackingTileTheCylinder) {
  const double d0 = 0.003, R = 4 * d0, H = 6 * d0;
  const dem::ParticleArrays p = RandomPacking(d0, R, H, 150, 2026);
  ASSERT_EQ(p.size(), 150u);
  LaguerreDomain dom;
  dom.lo = Eigen::Vector3d(-R, -R, 0.0);
  dom.hi = Eigen::Vector3d(R, R, H);
  dom.cylinder_radius_m = R;
  const std::vector<double> w = LaguerreCellVolumes_m3(p, dom);
  double sum = 0.0;
  int clipped = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    sum += w[i];
    EXPECT_GE(w[i], dem::SphereVolume_m3(p.radius_m[i]) * (1 - 1e-12)) << "sphere " << i << " outside its cell";
    if (std::hypot(p.position_m[i].x(), p.position_m[i].y()) > R - 1.5 * d0) ++clipped;
  }
  const double cylinder = kPi * R * R * H;
  EXPECT_NEAR(sum / cylinder, 1.0, 1e-9);
  EXPECT_GT(clipped, 30);  // many cells reach the curved wall
  std::printf("tiling: %zu cells, sum / (pi R^2 H) - 1 = %.2e\n", p.size(), sum / cylinder - 1.0);
  // The box alone (no cylinder): the box's volume.
  dom.cylinder_radius_m = 0.0;
  double box = 0.0;
  for (double v : LaguerreCellVolumes_m3(p, dom)) box += v;
  EXPECT_NEAR(box / (4 * R * R * H), 1.0, 1e-9);
  // A centre outside the domain is refused.
  dom.hi.z() = 0.5 * H;
  EXPECT_THROW(LaguerreCellVolumes_m3(p, dom), std::invalid_argument);
}

TEST(LaguerreCells, SimpleCubicLatticeCellsArePitchCubedAndTheEstimateIsTheLattices) {
  const double a = 0.003, d = 0.9 * a;  // spheres not touching: solid fraction (pi / 6) 0.9^3
  const int n = 6;
  dem::ParticleArrays p;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) p.AddSphere(dem::Vec3(i * a, j * a, k * a), 0.5 * d, 1000.0, 0);
  LaguerreDomain dom;  // walls half a pitch from the outer centres
  dom.lo = Eigen::Vector3d::Constant(-0.5 * a);
  dom.hi = Eigen::Vector3d::Constant((n - 0.5) * a);
  const std::vector<double> w = LaguerreCellVolumes_m3(p, dom);
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(w[i] / (a * a * a), 1.0, 1e-12) << "cell " << i;
  const double lattice = kPi / 6.0 * d * d * d / (a * a * a);
  for (double L : {1.0 * a, 2.0 * a, 2.7 * a}) {
    const std::vector<double> phi = LaguerreKernelSolidFraction(p, w, L);
    for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(phi[i], lattice, 1e-12) << "sphere " << i << " L " << L;
  }
  EXPECT_THROW(LaguerreKernelSolidFraction(p, std::vector<double>(3, 1.0), a), std::invalid_argument);
}

// Layers of rings in a column of radius R = 4 d (D/d 8) on a floor at 0:
// ring j at radius R - d/2 - j d with n_j spheres; the wall ring holds
// n_wall spheres (fewer than fit: a looser wall layer), the inner rings as
// many as fit; the layers touch (centres d apart) and alternate by half a
// spacing. The column is bounded by the floor and the top of the last layer.
dem::ParticleArrays RingColumn(double d, double R, int layers, int n_wall) {
  dem::ParticleArrays p;
  for (int k = 0; k < layers; ++k)
    for (int j = 0; R - 0.5 * d - j * d > 0.0; ++j) {
      const double rho = R - 0.5 * d - j * d;
      const int fit = rho < 0.5 * d ? 1 : static_cast<int>(std::floor(kPi / std::asin(std::min(1.0, 0.5 * d / rho))));
      const int m = j == 0 ? std::min(n_wall, fit) : fit;
      for (int i = 0; i < m; ++i) {
        const double th = 2 * kPi * (i + 0.5 * (k % 2)) / m;
        p.AddSphere(dem::Vec3(rho * std::cos(th), rho * std::sin(th), (k + 0.5) * d), 0.5 * d, 1000.0, 0);
      }
    }
  return p;
}

TEST(LaguerreCells, WallGapIsCountedByTheLaguerreEstimate) {
  const double d = 0.003, R = 4 * d, L = 2 * d;
  const int layers = 8;
  const dem::ParticleArrays p = RingColumn(d, R, layers, 17);
  const double H = layers * d;
  const RevolutionProfile cyl = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  ParticleVoidageOptions o;
  o.kernel_length_m = L;
  o.floor_m = 0.0;
  o.min_fluid_fraction = 0.01;
  const std::vector<double> point = ParticleCentredVoidage(p, cyl, o);
  o.spread_volume = true;
  const std::vector<double> sphere = ParticleCentredVoidage(p, cyl, o);
  o.spread_volume = false;
  o.laguerre_volume = true;
  o.top_m = H;  // the column's top: the last layer's top (a closed column, its volume known)
  const std::vector<double> voronoi = ParticleCentredVoidage(p, cyl, o);
  o.laguerre_balanced = false;
  const std::vector<double> plain = ParticleCentredVoidage(p, cyl, o);
  // The exact solid fraction of the column (every sphere inside it; checked
  // by brute force, a midpoint rule of the spheres' indicator over the
  // column), and of its core, layers 2 .. layers - 3 (each layer fills the
  // slab [k d, (k + 1) d] and no other).
  double vs = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) vs += dem::SphereVolume_m3(p.radius_m[i]);
  const double exact = vs / (kPi * R * R * H);
  {
    const int n = 120;
    long in = 0, solid = 0;
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b) {
        const double x = -R + (a + 0.5) * 2 * R / n, y = -R + (b + 0.5) * 2 * R / n;
        if (x * x + y * y >= R * R) continue;
        for (int c = 0; c < n; ++c) {
          const dem::Vec3 y3(x, y, (c + 0.5) * H / n);
          ++in;
          for (std::size_t q = 0; q < p.size(); ++q)
            if ((p.position_m[q] - y3).squaredNorm() < p.radius_m[q] * p.radius_m[q]) {
              ++solid;
              break;
            }
        }
      }
    EXPECT_NEAR(static_cast<double>(solid) / in, exact, 3e-3);
  }
  auto core = [&](std::size_t i) { return p.position_m[i].z() > 2 * d && p.position_m[i].z() < (layers - 2) * d; };
  double v_core = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (core(i)) v_core += dem::SphereVolume_m3(p.radius_m[i]);
  const double exact_core = v_core / (kPi * R * R * (layers - 4) * d);
  EXPECT_NEAR(exact_core, exact, 1e-12);  // the layers are alike
  // The core particles' harmonic mean of phi_p over the solid, sum V / sum
  // (V / phi_p): the volume the particles claim, against the core's.
  auto harmonic = [&](const std::vector<double>& eps) {
    double s = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (core(i)) s += dem::SphereVolume_m3(p.radius_m[i]) / (1.0 - eps[i]);
    return v_core / s;
  };
  std::printf("ring column, %zu spheres, core solid fraction %.5f; core particles' harmonic phi: point %.5f, sphere %.5f,"
              " Laguerre plain %.5f, balanced %.5f\n",
              p.size(), exact_core, harmonic(point), harmonic(sphere), harmonic(plain), harmonic(voronoi));
  // Measured: 0.43750; point 0.44980, sphere 0.44102, plain 0.44288, balanced 0.437496.
  EXPECT_GT(harmonic(point), exact_core + 0.008);  // denser: the gap is sampled by no centre
  EXPECT_NEAR(harmonic(voronoi), exact_core, 2e-5);  // exact over the whole column; the core: 4e-6
  EXPECT_NEAR(harmonic(plain), exact_core, 8e-3);
  EXPECT_GT(std::abs(harmonic(plain) - exact_core), 1e-3);  // the balance is what closes it
}

TEST(LaguerreCells, LaguerreOptionsAreChecked) {
  ParticleVoidageOptions o;
  o.kernel_length_m = 0.006;
  o.laguerre_volume = true;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));  // no floor
  EXPECT_NE(err.find("floor_m"), std::string::npos);
  o.floor_m = 0.0;
  EXPECT_TRUE(o.IsValid(&err));
  o.spread_volume = true;
  EXPECT_FALSE(o.IsValid(&err));
  o.spread_volume = false;
  o.shepard_steps = 1;
  EXPECT_FALSE(o.IsValid(&err));
  // A vessel whose radius changes over the packing is refused.
  dem::ParticleArrays p;
  p.AddSphere(dem::Vec3(0, 0, 0.002), 0.0015, 1000.0, 0);
  const RevolutionProfile cone({{-1.0, 0.01}, {1.0, 0.02}});
  EXPECT_THROW(LaguerreVesselDomain(p, cone, 0.0, std::nan("")), std::invalid_argument);
  // The default top: the plane through the highest centre (nudged up by 1e-9 d).
  p.AddSphere(dem::Vec3(0.003, 0, 0.0052), 0.0015, 1000.0, 0);
  const LaguerreDomain dom = LaguerreVesselDomain(p, RevolutionProfile::Cylinder(0.01, -1.0, 1.0), 0.0, std::nan(""));
  EXPECT_NEAR(dom.hi.z(), 0.0052, 1e-11);
  EXPECT_GT(dom.hi.z(), 0.0052);
  EXPECT_DOUBLE_EQ(dom.cylinder_radius_m, 0.01);
  EXPECT_DOUBLE_EQ(dom.lo.z(), 0.0);
}

TEST(LaguerreCells, SlabVoidageAndWallTermOfARingColumn) {
  const double d = 0.003, R = 4 * d, L = 2 * d;
  const int layers = 6;
  const dem::ParticleArrays p = RingColumn(d, R, layers, 17);
  const double H = layers * d;
  const RevolutionProfile cyl = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  // Each layer fills the slab [k d, (k + 1) d] and no other, and a particle's
  // slab |z - z_p| <= d/2 is its layer's: every particle gets the column's
  // voidage, the floor and top layers included (the slab is clipped at the
  // floor 0 and the highest top H, both on a layer's boundary).
  double vs = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) vs += dem::SphereVolume_m3(p.radius_m[i]);
  const double eps = 1.0 - vs / (kPi * R * R * H);
  const std::vector<double> slab = CrossSectionSlabVoidage(p, cyl, 0.0);
  ASSERT_EQ(slab.size(), p.size());
  for (std::size_t i = 0; i < p.size(); ++i) EXPECT_NEAR(slab[i], eps, 1e-12) << "sphere " << i;
  // The Laguerre estimate's eps_p (the wall ring loose: 17 of 21 spheres).
  ParticleVoidageOptions o;
  o.kernel_length_m = L;
  o.floor_m = 0.0;
  o.min_fluid_fraction = 0.01;
  o.laguerre_volume = true;
  o.top_m = H;
  const std::vector<double> eps_p = ParticleCentredVoidage(p, cyl, o);
  // Viscous wall term, slip 0, Carman's a_w = 4/D at every particle:
  // sum_p CarmanWallResistance / e^2 x U / A against Ergun's viscous gradient
  // x (A_w^2 - 1) x H, A_w = 1 + 2 / (3 (D/d)(1 - eps)) (Eisfeld &
  // Schnitzlein 2001, eq. for A_w; Mehta & Hawley 1969's M).
  const double mu = 1.8e-5, rho = 1.2, U = 0.01, D = 2 * R, A = kPi * R * R;
  const double aw = 1.0 + 2.0 / (3.0 * (D / d) * (1.0 - eps));
  const double excess = 150.0 * mu * (1 - eps) * (1 - eps) / (eps * eps * eps * d * d) * U * (aw * aw - 1.0) * H;
  double at_slab = 0.0, at_particle = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double v = dem::SphereVolume_m3(p.radius_m[i]);
    at_slab += CarmanWallResistance(slab[i], eps_p[i], 4.0 / D, d, v, mu, rho, 0.0) / (slab[i] * slab[i]) * U / A;
    at_particle += CarmanWallResistance(eps_p[i], eps_p[i], 4.0 / D, d, v, mu, rho, 0.0) / (eps_p[i] * eps_p[i]) * U / A;
  }
  std::printf("ring column: wall excess %.6g Pa; the term at the slab voidage %.6g, at eps_p %.6g (ratio %.4f, %.4f)\n",
              excess, at_slab, at_particle, at_slab / excess, at_particle / excess);
  EXPECT_NEAR(at_slab / excess, 1.0, 1e-9);  // the volume shares sum to the column (the balance)
  // Measured 1.0065 at eps_p (a_w uniform here; with the local a_w,p the wall
  // ring weighs more): required off by more than 4e-3, so the test fails if
  // the slab voidage is not what the term sees.
  EXPECT_GT(std::abs(at_particle / excess - 1.0), 4e-3);
  // Inertial part, slip = U / e: Ergun's 1.75 term x (M - 1).
  const double m_in = 1.75 * rho * (1 - eps) / (eps * eps * eps * d) * U * U * (aw - 1.0) * H;
  double in_slab = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double v = dem::SphereVolume_m3(p.radius_m[i]);
    in_slab += (CarmanWallResistance(slab[i], eps_p[i], 4.0 / D, d, v, 0.0, rho, U / slab[i])) / (slab[i] * slab[i]) *
               U / A;
  }
  EXPECT_NEAR(in_slab / m_in, 1.0, 1e-9);
  // A particle below the floor has no slab.
  dem::ParticleArrays below = p;
  below.AddSphere(dem::Vec3(0, 0, -0.01), 0.5 * d, 1000.0, 0);
  EXPECT_THROW(CrossSectionSlabVoidage(below, cyl, 0.0), std::invalid_argument);
}

TEST(LaguerreCells, EndLayersApartBalanceEachLayerOnItsOwn) {
  const double d = 0.003, R = 4 * d, L = 2 * d;
  const int layers = 6;
  // The floor layer loose (13 wall spheres), the rest as before (17).
  dem::ParticleArrays p;
  {
    const dem::ParticleArrays loose = RingColumn(d, R, 1, 13), dense = RingColumn(d, R, layers, 17);
    for (std::size_t i = 0; i < loose.size(); ++i) p.AddSphere(loose.position_m[i], loose.radius_m[i], 1000.0, 0);
    for (std::size_t i = 0; i < dense.size(); ++i)
      if (dense.position_m[i].z() > d) p.AddSphere(dense.position_m[i], dense.radius_m[i], 1000.0, 0);
  }
  const RevolutionProfile cyl = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  ParticleVoidageOptions o;
  o.kernel_length_m = L;
  o.floor_m = 0.0;
  o.min_fluid_fraction = 0.01;
  o.laguerre_volume = true;
  o.top_m = layers * d;
  const std::vector<double> cells = LaguerreCellVolumes_m3(p, LaguerreVesselDomain(p, cyl, o.floor_m, o.top_m));
  auto claimed = [&](const std::vector<double>& eps, double z0, double z1, double* w) {
    double c = 0.0;
    *w = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
      if (p.position_m[i].z() > z0 && p.position_m[i].z() < z1) {
        c += dem::SphereVolume_m3(p.radius_m[i]) / (1.0 - eps[i]);
        *w += cells[i];
      }
    return c;
  };
  double w0 = 0.0, w5 = 0.0;
  const std::vector<double> mixed = ParticleCentredVoidage(p, cyl, o);
  const double mixed0 = claimed(mixed, 0.0, d, &w0);
  o.ends_apart_m = d;
  const std::vector<double> apart = ParticleCentredVoidage(p, cyl, o);
  const double apart0 = claimed(apart, 0.0, d, &w0), apart5 = claimed(apart, 5 * d, 6 * d, &w5);
  std::printf("floor layer: cells %.6g m3, claimed with the kernel across it %.6g, kept apart %.6g; top layer %.6g / %.6g\n",
              w0, mixed0, apart0, w5, apart5);
  EXPECT_NEAR(apart0 / w0, 1.0, 1e-9);
  EXPECT_NEAR(apart5 / w5, 1.0, 1e-9);
  EXPECT_GT(std::abs(mixed0 / w0 - 1.0), 1e-3);  // the kernel across the floor layer mixes it with the next
  // The whole column's identity holds either way.
  double wall = 0.0;
  EXPECT_NEAR(claimed(apart, -1.0, 1.0, &wall) / wall, 1.0, 1e-9);
  // Options: only with laguerre_volume; not negative.
  std::string err;
  o.laguerre_volume = false;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("ends_apart_m"), std::string::npos);
  o.laguerre_volume = true;
  o.ends_apart_m = -d;
  EXPECT_FALSE(o.IsValid(&err));
  o.ends_apart_m = 0.0;
  o.axial_length_m = d;
  o.laguerre_volume = false;
  EXPECT_FALSE(o.IsValid(&err));
  // The coupling's options.
  CouplingOptions co;
  co.wall_drag_voidage = "mean";
  EXPECT_FALSE(co.IsValid(&err));
  co.wall_drag_voidage = "slab";
  EXPECT_FALSE(co.IsValid(&err));  // no wall drag at the particles
  co.wall_drag = true;
  co.wall_drag_at = "particle";
  co.drag_evaluation = "resistance";
  EXPECT_TRUE(co.IsValid(&err)) << err;
  co.particle_voidage_ends_m = d;
  EXPECT_FALSE(co.IsValid(&err));  // needs voronoi
}

// Session 17: a simple cubic lattice (pitch a, spheres 0.9 a) in a box whose
// walls sit a/2 from the outer centres, but whose top plane is a above the
// top layer's centres (a/2 of empty box over the lattice's own). Every cell
// of the top layer reaches the top plane (a surface cell) and, cut at its own
// sphere's top z + 0.45 a, keeps a^2 (a/2 + 0.45 a); the cut is a^2 (a -
// 0.45 a) per top cell; every other cell stays a^3. Closed forms, not the
// code's output.
TEST(LaguerreCells, SurfaceCellsCutAtTheirOwnTopOnALattice) {
  const double a = 0.003, r = 0.45 * a;
  const int n = 4;
  dem::ParticleArrays p;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) p.AddSphere(dem::Vec3(i * a, j * a, k * a), r, 1000.0, 0);
  LaguerreDomain dom;
  dom.lo = Eigen::Vector3d::Constant(-0.5 * a);
  dom.hi = Eigen::Vector3d(n - 0.5, n - 0.5, n) * a;
  LaguerreCellReport plain;
  const std::vector<double> w0 = LaguerreCellVolumes_m3(p, dom, &plain);
  dom.surface_top_m.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) dom.surface_top_m[i] = p.position_m[i].z() + p.radius_m[i];
  LaguerreCellReport rep;
  const std::vector<double> w = LaguerreCellVolumes_m3(p, dom, &rep);
  int surface = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const bool top = p.position_m[i].z() > (n - 1.5) * a;
    EXPECT_EQ(rep.surface[i], top ? 1 : 0) << i;
    EXPECT_EQ(plain.surface[i], rep.surface[i]) << i;
    surface += rep.surface[i];
    EXPECT_NEAR(w0[i] / (a * a * a), top ? 1.5 : 1.0, 1e-12) << i;
    EXPECT_NEAR(w[i] / (a * a * a), top ? 0.95 : 1.0, 1e-12) << i;
  }
  EXPECT_EQ(surface, n * n);
  EXPECT_NEAR(rep.cut_m3 / (n * n * a * a * 0.55 * a), 1.0, 1e-12);
  EXPECT_EQ(plain.cut_m3, 0.0);
  // A surface top not above its centre, or of the wrong size, is refused.
  dom.surface_top_m[n * n * n - 1] = p.position_m[n * n * n - 1].z();
  EXPECT_THROW(LaguerreCellVolumes_m3(p, dom), std::invalid_argument);
  dom.surface_top_m.resize(3);
  EXPECT_THROW(LaguerreCellVolumes_m3(p, dom), std::invalid_argument);
}

// Session 17: laguerre_top "own" on a random packing in a cylinder. The
// tessellation reaches the highest sphere top (the axial reference's bed
// top, MeasureBedVoidage); the surface cells are cut at their own tops. The
// cut cells plus the cut volume are the cylinder from the floor to that top
// (the reference's volume) to 1e-12, every sphere lies in its cut cell (the
// cuts remove void only), the balanced estimate's claimed volumes add up to
// the cut cells to 1e-9 (with the option ignored they would be another
// tessellation's), and the surface cells' particles are denser than on the
// same tessellation uncut.
TEST(LaguerreCells, OwnTopTilesTheReferenceVolumeLessTheExitVoid) {
  const double d0 = 0.003, R = 4 * d0, H = 6 * d0;
  const dem::ParticleArrays p = RandomPacking(d0, R, H, 150, 2026);
  ASSERT_EQ(p.size(), 150u);
  double top = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
  const RevolutionProfile cyl = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  LaguerreDomain dom = LaguerreVesselDomain(p, cyl, 0.0, top);
  dom.surface_top_m.resize(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) dom.surface_top_m[i] = p.position_m[i].z() + p.radius_m[i];
  LaguerreCellReport rep;
  const std::vector<double> w = LaguerreCellVolumes_m3(p, dom, &rep);
  double sum = 0.0;
  int surface = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    sum += w[i];
    surface += rep.surface[i];
    EXPECT_GE(w[i], dem::SphereVolume_m3(p.radius_m[i]) * (1 - 1e-12)) << "sphere " << i << " outside its cut cell";
  }
  const double reference = kPi * R * R * top;
  std::printf("own top: %d surface cells of %zu, cut %.4g of the reference volume, cells + cut - 1 = %.2e\n", surface,
              p.size(), rep.cut_m3 / reference, (sum + rep.cut_m3) / reference - 1.0);
  EXPECT_NEAR((sum + rep.cut_m3) / reference, 1.0, 1e-12);
  EXPECT_GT(surface, 10);
  EXPECT_GT(rep.cut_m3, 1e-3 * reference);
  // The estimate: its claimed volumes are the cut cells'.
  ParticleVoidageOptions o;
  o.kernel_length_m = 2 * d0;
  o.floor_m = 0.0;
  o.min_fluid_fraction = 0.01;
  o.laguerre_volume = true;
  o.laguerre_top = "own";
  const std::vector<double> own = ParticleCentredVoidage(p, cyl, o);
  double claimed = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) claimed += dem::SphereVolume_m3(p.radius_m[i]) / (1.0 - own[i]);
  EXPECT_NEAR(claimed / sum, 1.0, 1e-9);
  // Against the same tessellation uncut (the plane at the highest top,
  // Session 16's first top): the surface particles denser.
  o.laguerre_top = "centre";
  o.top_m = top;
  const std::vector<double> uncut = ParticleCentredVoidage(p, cyl, o);
  double e_own = 0.0, e_uncut = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (rep.surface[i]) e_own += own[i], e_uncut += uncut[i];
  std::printf("surface particles' mean eps_p: own %.4f, uncut to the highest top %.4f\n", e_own / surface,
              e_uncut / surface);
  EXPECT_LT(e_own / surface, e_uncut / surface - 0.01);
  o.top_m = std::nan("");
  // Options: a known value, only with laguerre_volume, not with a top plane.
  std::string err;
  o.laguerre_top = "highest";
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("laguerre_top"), std::string::npos);
  o.laguerre_top = "own";
  o.top_m = top;
  EXPECT_FALSE(o.IsValid(&err));
  o.top_m = std::nan("");
  o.laguerre_volume = false;
  EXPECT_FALSE(o.IsValid(&err));
  CouplingOptions co;
  co.particle_voidage_cell_top = "own";
  EXPECT_FALSE(co.IsValid(&err));  // needs voronoi
  co.particle_voidage_cell_top = "top";
  EXPECT_FALSE(co.IsValid(&err));
}

}  // namespace
