// Fixed-bed diagnostic (docs/cfd.md, packed-bed drag): pours a bed (or reads a cached packing),
// solves the gas at one velocity and prints, per cell layer, the mapped and
// the exact slab voidage and the pressure gradient against Ergun's at the
// layer's own voidage; the radial voidage of the core slab (Monte Carlo,
// 400,000 points, 20 rings); and, for the middle layer, each cell's open
// fraction / mapped eps / axial face velocity (m/s; 0 = a closed cut face).
// Usage: fixed_bed_probe D_m H_m U_m_s [dx_m] [mapping] [bed_cache.csv]
// (the cache holds particle centres, one "x,y,z" line each).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <numbers>
#include <sstream>
#include <string>
#include <random>
#include <algorithm>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/packed_bed.hpp"

using namespace demcal;
using namespace demcal::cfd;

int main(int argc, char** argv) {
  const double D = std::atof(argv[1]), H = std::atof(argv[2]), U = std::atof(argv[3]);
  const double dx = argc > 4 ? std::atof(argv[4]) : 3 * 2.93e-3;
  const std::string mapping = argc > 5 ? argv[5] : "trilinear";
  if (argc < 4) {
    std::fprintf(stderr, "usage: fixed_bed_probe D_m H_m U_m_s [dx_m] [mapping] [bed_cache.csv]\n");
    return 2;
  }
  const std::string bedfile = argc > 6 ? argv[6] : "";
  const double d = 2.93e-3, R = 0.5 * D, area = std::numbers::pi * R * R, vp = std::numbers::pi * d * d * d / 6;
  std::unique_ptr<dem::DemSystem> sys;
  std::ifstream in;
  if (!bedfile.empty()) in.open(bedfile);
  if (in) {
    dem::DemConfig cfg;
    cfg.time_step_s = 2.5e-5;
    sys = std::make_unique<dem::DemSystem>(cfg);
    const int mp = sys->materials().Add({"particle", 1053.0, 5e6, 0.35});
    dem::PairCoefficients c;
    c.restitution = 0.3; c.static_friction = 0.5; c.rolling_friction = 0.0;
    sys->materials().SetPair(mp, mp, c);
    double x, y, z;
    char comma;
    while (in >> x >> comma >> y >> comma >> z) sys->particles().AddSphere(dem::Vec3(x, y, z), 0.5 * d, 1053.0, mp);
    sys->Setup();
  } else {
    PackingOptions po;
    po.column_diameter_m = D;
    po.particle_count = static_cast<int>(std::lround(0.6 * area * H / vp));
    sys = PackCylinderBed(RevolutionProfile::Cylinder(R, 0.0, 1.0), po);
    std::ofstream out(bedfile.empty() ? "/dev/null" : bedfile);
    out.precision(17);
    for (auto& p : sys->particles().position_m) out << p.x() << "," << p.y() << "," << p.z() << "\n";
  }
  auto& P = sys->particles();
  for (auto& f : P.frozen) f = 1;
  for (auto& v : P.velocity_m_s) v.setZero();
  double top = 0;
  for (auto& p : P.position_m) top = std::max(top, p.z() + 0.5 * d);
  const BedVoidage bv = MeasureBedVoidage(P, R, 0.0);
  std::printf("N %zu voidage %.4f H %.4f top %.4f\n", P.size(), bv.voidage, bv.bed_height_m, top);
  // radial voidage profile of the core slab (exact ring volumes by sampling)
  {
    const int nr = 20;
    std::vector<double> solid(nr, 0), vol(nr, 0);
    const int ns = 400000;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> ux(-R, R), uz(bv.slab_low_m, bv.slab_high_m);
    // cell list
    const double h = d;
    const int nxy = static_cast<int>(std::ceil(2 * R / h)) + 2, nzz = static_cast<int>(std::ceil(top / h)) + 2;
    std::vector<std::vector<int>> bins(static_cast<std::size_t>(nxy) * nxy * nzz);
    auto bin = [&](double x, double y, double z) {
      int i = static_cast<int>((x + R) / h) + 1, j = static_cast<int>((y + R) / h) + 1, k = static_cast<int>(z / h) + 1;
      i = std::clamp(i, 0, nxy - 1); j = std::clamp(j, 0, nxy - 1); k = std::clamp(k, 0, nzz - 1);
      return (static_cast<std::size_t>(k) * nxy + j) * nxy + i;
    };
    for (std::size_t p = 0; p < P.size(); ++p) bins[bin(P.position_m[p].x(), P.position_m[p].y(), P.position_m[p].z())].push_back(p);
    for (int s = 0; s < ns; ++s) {
      const double x = ux(rng), y = ux(rng), z = uz(rng);
      const double r = std::hypot(x, y);
      if (r >= R) continue;
      const int ir = std::min(nr - 1, static_cast<int>(r / R * nr));
      vol[ir] += 1;
      int i0 = static_cast<int>((x + R) / h) + 1, j0 = static_cast<int>((y + R) / h) + 1, k0 = static_cast<int>(z / h) + 1;
      bool in_s = false;
      for (int k = k0 - 1; k <= k0 + 1 && !in_s; ++k)
        for (int j = j0 - 1; j <= j0 + 1 && !in_s; ++j)
          for (int i = i0 - 1; i <= i0 + 1 && !in_s; ++i) {
            if (i < 0 || j < 0 || k < 0 || i >= nxy || j >= nxy || k >= nzz) continue;
            for (int q : bins[(static_cast<std::size_t>(k) * nxy + j) * nxy + i])
              if ((P.position_m[q] - dem::Vec3(x, y, z)).squaredNorm() < 0.25 * d * d) { in_s = true; break; }
          }
      if (in_s) solid[ir] += 1;
    }
    std::printf("ring voidage (r/R upper edge: eps):");
    for (int i = 0; i < nr; ++i) std::printf(" %.2f:%.3f", (i + 1.0) / nr, 1 - solid[i] / vol[i]);
    std::printf("\n");
  }
  Grid grid = CylinderBedGrid(D, 0.0, top + 3 * dx, dx);
  SolverOptions so;
  so.density_kg_m3 = 1.205;
  so.viscosity_pa_s = 1.81e-5;
  so.inlet_velocity_m_s = U;
  FlowSolver solver(std::move(grid), so);
  CouplingOptions co;
  co.mapping.method = ParseMappingMethod(mapping);
  CfdDemCoupling cpl(std::move(solver), *sys, co);
  const SteadyReport st = cpl.SolveGasWithParticlesFixed(1e-6, 5000);
  const Grid& g = cpl.solver().grid();
  const int n_bed = static_cast<int>(std::ceil(bv.bed_height_m / dx));
  const double dp = cpl.FrictionalPressureDrop(-0.5 * dx, (n_bed + 1.5) * dx);
  const double erg = ErgunPressureGradient_pa_m(bv.voidage, d, 1.205, 1.81e-5, U) * bv.bed_height_m;
  std::printf("steps %d conv %d clamped %d dp %.3f ergun %.3f dev %+.2f %%\n", st.steps, st.converged,
              cpl.map().clamped_cells(), dp, erg, 100 * (dp / erg - 1));
  // per layer
  const auto& eps = cpl.map().fluid_fraction();
  const auto& solid = cpl.map().solid_volume_m3();
  const auto& kap = g.cell_open_fraction();
  for (int k = 0; k < g.nz(); ++k) {
    const double z0 = g.origin().z() + k * dx, z1 = z0 + dx;
    double vs = 0, vo = 0, ew = 0;
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i) {
        const std::size_t c = g.cell(i, j, k);
        if (!cpl.solver().IsOpenCell(c)) continue;
        vs += solid[c];
        vo += kap[c] * g.cell_volume_m3();
        ew += kap[c] * eps[c];
      }
    const double slab = SolidVolumeInSlab_m3(P, z0, z1);
    const double zc = 0.5 * (z0 + z1);
    const double grad = (cpl.solver().SectionAveragePressure(zc - 0.5 * dx) - cpl.solver().SectionAveragePressure(zc + 0.5 * dx)) / dx - 1.205 * 9.81;
    const double e_true = 1 - slab / (area * dx);
    std::printf("k %2d z %.4f mapped_eps %.4f true_eps %.4f grad %.1f ergun(true) %.1f ratio %.3f\n", k, zc,
                1 - vs / vo, e_true, grad, ErgunPressureGradient_pa_m(e_true, d, 1.205, 1.81e-5, U),
                grad / ErgunPressureGradient_pa_m(e_true, d, 1.205, 1.81e-5, U));
  }
  // radial distribution of mapped eps and w in a middle layer
  const int km = 2 + n_bed / 2;
  std::printf("middle layer k=%d: i j r/R kappa eps w_face\n", km);
  for (int j = 0; j < g.ny(); ++j) {
    for (int i = 0; i < g.nx(); ++i) {
      const std::size_t c = g.cell(i, j, km);
      if (!cpl.solver().IsOpenCell(c)) { std::printf("   ----------    "); continue; }
      const double w = cpl.solver().velocity(Axis::kZ)[g.face(Axis::kZ, i, j, km)];
      std::printf(" %.2f/%.3f/%5.2f", kap[c], eps[c], w);
    }
    std::printf("\n");
  }
  return 0;
}
