// Void-fraction mapping (issue 5, test 6): the solid volume mapped onto the
// gas grid equals the particles' volume to 1e-10 relative, for both kernels,
// in a cylinder with cut cells, including particles touching the wall; and a
// uniform lattice maps to its own solid fraction in the interior.
// Issue 13: the kernel mapping (a smoothing kernel of its own length,
// independent of the cell) conserves the solid volume on cells larger and
// smaller than a particle, with and without a reflection plane; on nested
// grids its coarse cells hold exactly the solid of their fine sub-cells (to
// 1e-12), and its cell values converge to the continuous smoothed field
// computed here from the kernel's formula.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

#include "demcal/cfd/coupling.hpp"

namespace {

using namespace demcal::cfd;
namespace dem = demcal::dem;

std::vector<char> all_open_inside(const Grid& g) {
  std::vector<char> open(g.cell_count());
  for (std::size_t c = 0; c < open.size(); ++c) open[c] = g.cell_open_fraction()[c] >= 1e-3;
  return open;
}

dem::ParticleArrays random_particles_in_cylinder(double radius, double height, int n, unsigned seed) {
  dem::ParticleArrays p;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), uz(0.0, 1.0), ur(0.5e-3, 2.0e-3);
  while (static_cast<int>(p.size()) < n) {
    const double r = ur(rng);
    const double x = u(rng) * (radius - r), y = u(rng) * (radius - r);
    if (x * x + y * y > (radius - r) * (radius - r)) continue;  // touching the wall at most
    p.AddSphere(dem::Vec3(x, y, r + uz(rng) * (height - 2 * r)), r, 1000.0, 0);
  }
  return p;
}

TEST(VoidFractionMapping, ConservesSolidVolumeToRoundOffForAllThreeMappings) {
  const double radius = 0.015, height = 0.06, dx = 9e-3;
  const Grid g = Grid::Covering(RevolutionProfile::Cylinder(radius, 0.0, height), dx, 1);
  const dem::ParticleArrays p = random_particles_in_cylinder(radius, height, 3000, 7);
  for (MappingMethod m : {MappingMethod::kDivided, MappingMethod::kTrilinear, MappingMethod::kGaussian}) {
    MappingOptions o;
    o.method = m;
    VoidFractionMap map(g, all_open_inside(g), o);
    map.Build(p);
    const double rel = std::abs(map.MappedSolidVolume_m3() - map.particle_volume_m3()) / map.particle_volume_m3();
    std::printf("[ measured ] %s mapping: |mapped - particle volume| / particle volume = %.2e, clamped cells %d\n",
                std::string(ToString(m)).c_str(), rel, map.clamped_cells());
    EXPECT_LT(rel, 1e-10);
    // Weights of every particle sum to 1 and touch only open cells.
    for (std::size_t i = 0; i < p.size(); ++i) {
      double s = 0;
      for (int k = 0; k < map.stencil_size(i); ++k) {
        s += map.stencil_weights(i)[k];
        ASSERT_GE(g.cell_open_fraction()[map.stencil_cells(i)[k]], 1e-3);
      }
      ASSERT_NEAR(s, 1.0, 1e-14);
    }
  }
}

TEST(VoidFractionMapping, UniformLatticeGivesItsSolidFractionInInteriorCells) {
  // Box-like domain: a wide cylinder, lattice in its core; cells of 3 d.
  const double d = 3e-3, dx = 9e-3, pitch = 4.5e-3;  // dx / pitch whole: no aliasing
  const Grid g = Grid::Covering(RevolutionProfile::Cylinder(0.1, 0.0, 0.09), dx, 1);
  dem::ParticleArrays p;
  for (double x = -0.05 + 0.5 * pitch; x < 0.05; x += pitch)
    for (double y = -0.05 + 0.5 * pitch; y < 0.05; y += pitch)
      for (double z = 0.5 * pitch; z < 0.09; z += pitch) p.AddSphere(dem::Vec3(x, y, z), 0.5 * d, 1000.0, 0);
  MappingOptions mo;
  mo.method = MappingMethod::kTrilinear;
  VoidFractionMap map(g, all_open_inside(g), mo);
  map.Build(p);
  const double solid = (std::acos(-1.0) * d * d * d / 6) / (pitch * pitch * pitch);
  // A cell well inside the lattice: the cloud-in-cell hats sum to exactly 1
  // over a lattice whose pitch divides the cell size.
  const int i = g.nx() / 2, j = g.ny() / 2, k = g.nz() / 2;
  const double eps = map.fluid_fraction()[g.cell(i, j, k)];
  std::printf("[ measured ] lattice solid fraction %.4f, mapped eps %.4f at the centre cell\n", solid, eps);
  EXPECT_NEAR(1.0 - eps, solid, 1e-9 * solid);
}

TEST(VoidFractionMapping, KernelConservesSolidVolumeOnCoarseAndFineCells) {
  const double radius = 0.015, height = 0.06;
  const dem::ParticleArrays p = random_particles_in_cylinder(radius, height, 3000, 11);
  struct Case {
    double dx, length, reflect;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  // cells of 9 mm (> 2 d) and 1.5 mm (< d of the larger spheres); kernel
  // half-widths 4 mm (0 = default 2 d_max = 8 mm) ; reflection at the floor.
  for (const Case c : {Case{9e-3, 0.0, nan}, Case{1.5e-3, 4e-3, nan}, Case{1.5e-3, 4e-3, 0.0}, Case{3e-3, 6e-3, 0.0}}) {
    const Grid g = Grid::Covering(RevolutionProfile::Cylinder(radius, 0.0, height), c.dx, 1);
    MappingOptions o;
    o.method = MappingMethod::kKernel;
    o.kernel_length_m = c.length;
    o.kernel_reflect_below_m = c.reflect;
    VoidFractionMap map(g, all_open_inside(g), o);
    map.Build(p);
    const double rel = std::abs(map.MappedSolidVolume_m3() - map.particle_volume_m3()) / map.particle_volume_m3();
    std::printf("[ measured ] kernel mapping, dx %.1f mm, L %.1f mm, reflect %s: relative volume error %.2e, "
                "stencil capacity %d, clamped cells %d\n",
                c.dx * 1e3, map.kernel_length_m() * 1e3, std::isnan(c.reflect) ? "no" : "at z = 0", rel,
                map.stencil_capacity(), map.clamped_cells());
    EXPECT_LT(rel, 1e-10);
    if (c.length == 0.0) {  // default: 2 x the largest diameter
      double rmax = 0.0;
      for (double r : p.radius_m) rmax = std::max(rmax, r);
      EXPECT_NEAR(map.kernel_length_m(), 4.0 * rmax, 1e-15);
    }
    for (std::size_t i = 0; i < p.size(); ++i) {
      double s = 0;
      for (int k = 0; k < map.stencil_size(i); ++k) {
        s += map.stencil_weights(i)[k];
        ASSERT_GE(g.cell_open_fraction()[map.stencil_cells(i)[k]], 1e-3);
        const std::size_t cell = map.stencil_cells(i)[k];
        const int kz = static_cast<int>(cell / (static_cast<std::size_t>(g.nx()) * g.ny()));
        if (!std::isnan(c.reflect)) ASSERT_GE(g.origin().z() + (kz + 1) * g.dx(), c.reflect + 1e-12);
      }
      ASSERT_NEAR(s, 1.0, 1e-13);
    }
  }
}

// The side-wall image of the kernel mapping (MappingOptions::
// kernel_reflect_side_wall; issue 13): still conservative to round-off with
// weights summing to 1 and no cell twice in a stencil; and, as the image at
// a plane does, it keeps a field that is uniform up to the wall uniform in
// the cut cells (to O(L / R) for a curved wall), where the renormalisation
// (a wall particle's missing kernel mass spread over all its cells) does
// not. Point-like spheres (r 0.1 mm) on a 1 mm lattice filling r < R, cells
// of 3 mm, L = 4 mm; compared: the kappa-weighted mean solid fraction of
// the cut cells over that of the full cells, between z = L and H - L.
TEST(VoidFractionMapping, KernelSideWallImageConservesAndKeepsAUniformFieldUniformAtTheWall) {
  const double radius = 0.015, height = 0.02, a = 1e-3, L = 4e-3;
  dem::ParticleArrays p;
  for (double z = 0.5 * a; z < height; z += a)
    for (double y = -radius + 0.5 * a; y < radius; y += a)
      for (double x = -radius + 0.5 * a; x < radius; x += a)
        if (x * x + y * y < radius * radius) p.AddSphere(dem::Vec3(x, y, z), 1e-4, 1000.0, 0);
  const Grid g = Grid::Covering(RevolutionProfile::Cylinder(radius, 0.0, height), 3e-3, 1);
  double ratio[2] = {0.0, 0.0};
  for (const bool image : {false, true}) {
    MappingOptions o;
    o.method = MappingMethod::kKernel;
    o.kernel_length_m = L;
    o.kernel_reflect_below_m = 0.0;
    o.kernel_reflect_side_wall = image;
    VoidFractionMap map(g, all_open_inside(g), o);
    map.Build(p);
    const double rel = std::abs(map.MappedSolidVolume_m3() - map.particle_volume_m3()) / map.particle_volume_m3();
    EXPECT_LT(rel, 1e-10);
    for (std::size_t i = 0; i < p.size(); ++i) {
      double s = 0;
      for (int k = 0; k < map.stencil_size(i); ++k) {
        s += map.stencil_weights(i)[k];
        for (int m = 0; m < k; ++m) ASSERT_NE(map.stencil_cells(i)[m], map.stencil_cells(i)[k]);
      }
      ASSERT_NEAR(s, 1.0, 1e-13);
    }
    double cut = 0.0, cut_v = 0.0, full = 0.0, full_v = 0.0;
    for (int k = 0; k < g.nz(); ++k) {
      const double zc = g.origin().z() + (k + 0.5) * g.dx();
      if (zc < L || zc > height - L) continue;
      for (int j = 0; j < g.ny(); ++j)
        for (int i = 0; i < g.nx(); ++i) {
          const std::size_t c = g.cell(i, j, k);
          const double kap = g.cell_open_fraction()[c];
          if (kap < 1e-3) continue;
          if (kap < 1.0 - 1e-9) {
            cut += map.solid_volume_m3()[c];
            cut_v += kap * g.cell_volume_m3();
          } else {
            full += map.solid_volume_m3()[c];
            full_v += g.cell_volume_m3();
          }
        }
    }
    ratio[image ? 1 : 0] = (cut / cut_v) / (full / full_v);
  }
  std::printf("[ measured ] uniform field: cut cells' solid fraction over the full cells': renormalised %.4f, "
              "side-wall image %.4f\n", ratio[0], ratio[1]);
  EXPECT_NEAR(ratio[1], 1.0, 0.05);
  EXPECT_GT(std::abs(ratio[0] - 1.0), std::abs(ratio[1] - 1.0));
}

// The continuous field the kernel mapping samples: solid fraction
// sum_p V_p prod_d K(x_d - x_p,d), K(s) = 15/(16 L) (1 - (s/L)^2)^2.
double SmoothedSolidFraction(const dem::ParticleArrays& p, const Eigen::Vector3d& x, double L) {
  double phi = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    double k = 1.0;
    for (int d = 0; d < 3; ++d) {
      const double s = (x[d] - p.position_m[i][d]) / L;
      k *= std::abs(s) < 1.0 ? 15.0 / (16.0 * L) * (1 - s * s) * (1 - s * s) : 0.0;
    }
    phi += dem::SphereVolume_m3(p.radius_m[i]) * k;
  }
  return phi;
}

TEST(VoidFractionMapping, KernelFieldIsGridIndependentOnNestedGrids) {
  // Spheres of d = 2.93 mm at the reference bed's solid fraction (about
  // 0.6) in a 30 mm cube well inside a wide cylinder (no cut cell within the
  // kernel's reach), kernel half-width L = 6 mm (about 2 d), cells of 6, 3 and
  // 2 mm (2 mm: smaller than a particle); all grids share the origin.
  const double d = 2.93e-3, L = 6e-3;
  dem::ParticleArrays p;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.015, 0.015);
  const int n = static_cast<int>(0.55 * 0.03 * 0.03 * 0.03 / (std::acos(-1.0) * d * d * d / 6));
  for (int i = 0; i < n; ++i) p.AddSphere(dem::Vec3(u(rng), u(rng), 0.03 + u(rng)), 0.5 * d, 1000.0, 0);
  const RevolutionProfile vessel = RevolutionProfile::Cylinder(0.2, -0.012, 0.072);
  auto grid = [&](double dx) {
    GridSpec s;
    s.cell_size_m = dx;
    s.nx = s.ny = static_cast<int>(std::lround(0.072 / dx));
    s.nz = static_cast<int>(std::lround(0.084 / dx));
    s.origin_m = Eigen::Vector3d(-0.036, -0.036, -0.012);
    return Grid(s, vessel);
  };
  MappingOptions o;
  o.method = MappingMethod::kKernel;
  o.kernel_length_m = L;
  const Grid g6 = grid(6e-3), g3 = grid(3e-3), g2 = grid(2e-3);
  VoidFractionMap m6(g6, all_open_inside(g6), o), m3(g3, all_open_inside(g3), o), m2(g2, all_open_inside(g2), o);
  m6.Build(p);
  m3.Build(p);
  m2.Build(p);
  // 1. A coarse cell holds exactly the solid of its fine sub-cells (the
  // field is the same; only its sampling changes).
  double worst_nested = 0.0, solid_scale = 0.0;
  for (int k = 0; k < g6.nz(); ++k)
    for (int j = 0; j < g6.ny(); ++j)
      for (int i = 0; i < g6.nx(); ++i) {
        const double coarse = m6.solid_volume_m3()[g6.cell(i, j, k)];
        double s3 = 0.0, s2 = 0.0;
        for (int c = 0; c < 8; ++c) s3 += m3.solid_volume_m3()[g3.cell(2 * i + (c & 1), 2 * j + ((c >> 1) & 1), 2 * k + (c >> 2))];
        for (int c = 0; c < 27; ++c) s2 += m2.solid_volume_m3()[g2.cell(3 * i + c % 3, 3 * j + (c / 3) % 3, 3 * k + c / 9)];
        worst_nested = std::max({worst_nested, std::abs(s3 - coarse), std::abs(s2 - coarse)});
        solid_scale = std::max(solid_scale, coarse);
      }
  std::printf("[ measured ] nested grids 6/3/2 mm: max |solid(coarse cell) - sum of its sub-cells| = %.2e of the "
              "largest cell solid volume\n", worst_nested / solid_scale);
  EXPECT_LT(worst_nested, 1e-12 * solid_scale);
  // 2. Cell values approach the continuous field at the cell centre at
  // second order (cell average - point value = h^2/24 laplacian + O(h^4)).
  auto max_error = [&](const Grid& g, const VoidFractionMap& m) {
    double e = 0.0;
    for (int k = 0; k < g.nz(); ++k)
      for (int j = 0; j < g.ny(); ++j)
        for (int i = 0; i < g.nx(); ++i) {
          const Eigen::Vector3d c = g.CellCentre(i, j, k);
          if ((c - Eigen::Vector3d(0, 0, 0.03)).cwiseAbs().maxCoeff() > 0.012) continue;  // the bed's core
          const double cell_solid = m.solid_volume_m3()[g.cell(i, j, k)] / g.cell_volume_m3();
          e = std::max(e, std::abs(cell_solid - SmoothedSolidFraction(p, c, L)));
        }
    return e;
  };
  const double e6 = max_error(g6, m6), e3 = max_error(g3, m3), e2 = max_error(g2, m2);
  std::printf("[ measured ] kernel L = 6 mm: max |cell solid fraction - field at the centre| %.4f / %.4f / %.4f at "
              "6 / 3 / 2 mm (ratios %.2f, %.2f; second order: 4, 2.25)\n",
              e6, e3, e2, e6 / e3, e3 / e2);
  // Measured 0.078 / 0.050 / 0.025 (h/L = 1, 1/2, 1/3: not yet asymptotic;
  // the last ratio, 1.96, is near second order's 2.25). Required: the error
  // falls with every refinement and is below 0.03 at cells of 0.68 d.
  EXPECT_LT(e2, 0.03);
  EXPECT_GT(e6 / e3, 1.3);
  EXPECT_GT(e3 / e2, 1.6);
  // The cell-based mappings are not grid independent: trilinear's centre
  // cell moves with the cell (printed for comparison, not asserted).
  MappingOptions t;
  t.method = MappingMethod::kTrilinear;
  VoidFractionMap t6(g6, all_open_inside(g6), t);
  t6.Build(p);
  std::printf("[ measured ] for comparison, trilinear on 6 mm cells: max |cell solid fraction - kernel field| %.4f\n",
              max_error(g6, t6));
}

TEST(VoidFractionMapping, RejectsParticleOutsideTheGrid) {
  const Grid g = Grid::Covering(RevolutionProfile::Cylinder(0.015, 0.0, 0.03), 9e-3, 1);
  dem::ParticleArrays p;
  p.AddSphere(dem::Vec3(0, 0, 0.5), 1e-3, 1000.0, 0);
  VoidFractionMap map(g, all_open_inside(g), MappingOptions{});
  try {
    map.Build(p);
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("outside the gas grid"), std::string::npos) << e.what();
  }
}

TEST(CouplingOptions, IntervalMustBeAPositiveInteger) {
  CouplingOptions o;
  o.coupling_interval = 0;
  std::string err;
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("coupling_interval = 0"), std::string::npos) << err;
  o.coupling_interval = 5;
  o.drag_law = "stokes";
  EXPECT_FALSE(o.IsValid(&err));
  EXPECT_NE(err.find("gidaspow"), std::string::npos) << err;
  EXPECT_THROW(ParseMappingMethod("nearest"), std::invalid_argument);
  EXPECT_EQ(ParseMappingMethod("divided"), MappingMethod::kDivided);
  EXPECT_EQ(ParseMappingMethod("kernel"), MappingMethod::kKernel);
  MappingOptions m;
  m.kernel_length_m = -1e-3;
  EXPECT_FALSE(m.IsValid(&err));
  EXPECT_NE(err.find("kernel_length_m"), std::string::npos) << err;
}

}  // namespace
