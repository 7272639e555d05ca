// Fixed-bed table (docs/cfd.md, the fixed-bed table): pours one bed per (column diameter,
// bed height), then solves the gas through it on several grids, mappings and
// cut-face treatments at several superficial velocities, and prints one CSV
// row per case: the drop against Ergun at the bed's own voidage and against
// the wall-corrected Ergun (Eisfeld & Schnitzlein 2001 factor).
//
// Usage: fixed_bed_table D_m H_m "U1,U2,..." "case1;case2;..." [seed]
//   a case is mapping:cell_size_m[:kernel_length_m[:cut_faces[:face_drag[:drag_evaluation[:wall|pwall|nowall
//   [:interpolated|centred[:particle_voidage_length_m[:top|notop[:min_fluid_fraction[:sidewall]]]]]]]]]]], e.g.
//   "trilinear:0.00879;kernel:0.00586:0.00586;trilinear:0.00879:0:closed"
// Rows (stdout): D_m,D_over_d,H_target_m,H_m,voidage,particles,mapping,
//   cell_m,kernel_m,cut_faces,face_drag,drag_evaluation,wall_drag (0 none, 1 cells, 2 particles),
//   pvoid,pvoid_L_m,top_cut,open_area,U_m_s,Re_p,
//   dp_pa,ergun_pa,dev,wall_factor,dev_wall,steps,converged,clamped
// fixed_bed_table pvoid ...: the particle-centred voidage alone (below).
// Reference spheres and air (cfd_core defaults); one packing per call.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include <cmath>
#include <numbers>
#include <random>
#include <algorithm>
#include <chrono>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/drag.hpp"
#include "demcal/cfd/packed_bed.hpp"
#include "demcal/cfd/particle_voidage.hpp"

using namespace demcal::cfd;

namespace {
std::vector<std::string> Split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, sep))
    if (!item.empty()) out.push_back(item);
  return out;
}

// ---- probe mode (why the bulk is low; docs/cfd.md) ----------------------------
// fixed_bed_table probe D_m H_m U_m_s dx_m cut_faces [face_drag [seed]]
// One packing; the gas is solved four ways on the same grid, each time with
// the drag evaluated per cell (Gidaspow's beta at the cell's eps and its
// interstitial speed), so that only the voidage field differs:
//   layer  : every open cell of a layer holds the layer's exact voidage
//            (radially uniform: Ergun's 1-D bed, cut into cells)
//   exact  : every cell its exact voidage (spheres cut exactly by the cell)
//   mapped : the trilinear mapping's voidage (the default mapping)
// and then the default coupling itself (per-particle drag, SolveFixedBed).
// Prints the drop against Ergun at the bed's voidage, per layer the gradient
// over Ergun at the layer's exact voidage, and for the middle layer the
// radial profile (4 rings by cell-centre radius) of exact / mapped eps and
// superficial velocity over U.
struct ProbeSetup {
  Grid grid;
  SolverOptions so;
  int n_bed = 0;
  double low = 0, high = 0;
};

static double SolveWithCellVoidage(const ProbeSetup& ps, const std::vector<double>& eps,
                                   const std::vector<double>& solid, double d, bool superficial_speed, int* steps,
                                   std::vector<double>* layer_grad, std::vector<double>* ring_u, const std::vector<int>& ring) {
  FlowSolver s(ps.grid, ps.so);
  s.InitializeFluidFraction(eps);
  auto law = MakeDragLaw("gidaspow");
  const Grid& g = s.grid();
  std::vector<Eigen::Vector3d> vp(g.cell_count(), Eigen::Vector3d::Zero());
  double dt = s.StableTimeStep();
  int n = 0;
  for (; n < 8000; ++n) {
    auto uc = s.CellVelocity();
    if (superficial_speed) {
      // the cell's interstitial velocity from the mean of its faces' superficial velocities
      const auto& fe = s.fluid_fraction();
      for (int k = 0; k < g.nz(); ++k)
        for (int j = 0; j < g.ny(); ++j)
          for (int i = 0; i < g.nx(); ++i) {
            const std::size_t c = g.cell(i, j, k);
            auto feps = [&](Axis ax, int ii, int jj, int kk) {
              int lo[3] = {ii, jj, kk};
              lo[static_cast<int>(ax)] -= 1;
              const int n[3] = {g.nx(), g.ny(), g.nz()};
              const int idx[3] = {ii, jj, kk};
              const int a = static_cast<int>(ax);
              if (idx[a] > 0 && idx[a] < n[a]) return 0.5 * (fe[g.cell(lo[0], lo[1], lo[2])] + fe[g.cell(ii, jj, kk)]);
              return fe[c];
            };
            Eigen::Vector3d v;
            for (int a = 0; a < 3; ++a) {
              const Axis ax = static_cast<Axis>(a);
              int hi[3] = {i, j, k};
              hi[a] += 1;
              v[a] = 0.5 * (feps(ax, i, j, k) * s.velocity(ax)[g.face(ax, i, j, k)] +
                            feps(ax, hi[0], hi[1], hi[2]) * s.velocity(ax)[g.face(ax, hi[0], hi[1], hi[2])]) / fe[c];
            }
            uc[c] = v;
          }
    }
    std::vector<double> beta(g.cell_count(), 0.0);
    for (std::size_t c = 0; c < beta.size(); ++c) {
      if (!(solid[c] > 0.0) || !s.IsOpenCell(c)) continue;
      DragInput in;
      in.fluid_fraction = eps[c];
      in.diameter_m = d;
      in.fluid_density_kg_m3 = ps.so.density_kg_m3;
      in.fluid_viscosity_pa_s = ps.so.viscosity_pa_s;
      in.slip_speed_m_s = uc[c].norm();
      beta[c] = law->CoefficientPerVolume(in);
    }
    s.set_particle_drag(std::move(beta), vp);
    const double lim = s.StableTimeStep();
    if (lim < dt || lim > 1.5 * dt) dt = lim;
    const StepReport r = s.Step(dt);
    if (r.max_velocity_change_m_s <= 1e-6 * r.max_speed_m_s) break;
  }
  *steps = n + 1;
  const double dx = g.dx(), rho = ps.so.density_kg_m3, gz = ps.so.gravity_m_s2.z();
  if (layer_grad) {
    layer_grad->assign(g.nz(), 0.0);
    for (int k = 1; k + 1 < g.nz(); ++k) {
      const double zc = g.origin().z() + (k + 0.5) * dx;
      (*layer_grad)[k] = (s.SectionAveragePressure(zc - 0.5 * dx) - s.SectionAveragePressure(zc + 0.5 * dx)) / dx +
                         rho * gz;
    }
  }
  if (ring_u) {
    // superficial axial velocity per ring at the middle bed layer's lower z-face
    const int km = 2 + ps.n_bed / 2;
    std::vector<double> q(4, 0.0), a(4, 0.0);
    const auto& ap = g.face_open_fraction(Axis::kZ);
    const auto& w = s.velocity(Axis::kZ);
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i) {
        const std::size_t c = g.cell(i, j, km), cb = g.cell(i, j, km - 1), f = g.face(Axis::kZ, i, j, km);
        if (ring[c] < 0) continue;
        const double area = ap[f] * dx * dx;
        q[ring[c]] += 0.5 * (eps[c] + eps[cb]) * w[f] * area;
        a[ring[c]] += area;
      }
    ring_u->assign(4, 0.0);
    for (int b = 0; b < 4; ++b) (*ring_u)[b] = a[b] > 0 ? q[b] / a[b] : 0.0;
  }
  return s.PressureDrop(ps.low, ps.high) + rho * gz * (ps.high - ps.low);
}

static int Probe(int argc, char** argv) {
  FixedBedOptions o;
  o.column_diameter_m = std::atof(argv[2]);
  o.bed_height_m = std::atof(argv[3]);
  const double U = std::atof(argv[4]);
  o.superficial_velocity_m_s = U;
  const double dx = std::atof(argv[5]);
  o.cut_faces = argv[6];
  const std::string face_drag = argc > 7 ? argv[7] : "mean";
  if (argc > 8) o.seed = static_cast<std::uint32_t>(std::atol(argv[8]));
  o.cell_size_m = dx;
  PackedFixedBed bed = PackFixedBed(o);
  const double d = o.particle_diameter_m, R = 0.5 * o.column_diameter_m;
  const BedVoidage& bv = bed.voidage;
  const double ergun = ErgunPressureGradient_pa_m(bv.voidage, d, o.gas_density_kg_m3, o.gas_viscosity_pa_s, U);
  ProbeSetup ps{CylinderBedGrid(o.column_diameter_m, 0.0, bed.packing.bed_top_m + 3.0 * dx, dx), SolverOptions{}, 0, 0, 0};
  ps.so.density_kg_m3 = o.gas_density_kg_m3;
  ps.so.viscosity_pa_s = o.gas_viscosity_pa_s;
  ps.so.inlet_velocity_m_s = U;
  ps.so.cfl = 0.5;
  ps.so.cut_faces = o.cut_faces;
  ps.so.face_drag = face_drag;
  ps.n_bed = static_cast<int>(std::ceil(bv.bed_height_m / dx));
  ps.low = -0.5 * dx;
  ps.high = (ps.n_bed + 1.5) * dx;
  const Grid& g = ps.grid;
  const auto& P = bed.system->particles();
  const std::vector<double> vs = CellSolidVolume_m3(g, P);
  FlowSolver probe_solver(ps.grid, ps.so);
  std::vector<char> open(g.cell_count(), 0);
  for (std::size_t c = 0; c < open.size(); ++c) open[c] = probe_solver.IsOpenCell(c) ? 1 : 0;
  const auto& kap = g.cell_open_fraction();
  const double vc = g.cell_volume_m3();
  std::vector<double> e_exact(g.cell_count(), 1.0), e_layer(g.cell_count(), 1.0);
  std::vector<double> lay_eps(g.nz(), 1.0);
  std::vector<int> ring(g.cell_count(), -1);
  for (int k = 0; k < g.nz(); ++k) {
    double s = 0, v = 0;
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i) {
        const std::size_t c = g.cell(i, j, k);
        if (!open[c]) continue;
        e_exact[c] = std::clamp(1.0 - vs[c] / (kap[c] * vc), 0.05, 1.0);
        s += vs[c];
        v += kap[c] * vc;
        const Eigen::Vector3d cc = g.CellCentre(i, j, k);
        ring[c] = std::min(3, static_cast<int>(std::hypot(cc.x(), cc.y()) / R * 4));
      }
    lay_eps[k] = v > 0 ? 1.0 - s / v : 1.0;
    for (int j = 0; j < g.ny(); ++j)
      for (int i = 0; i < g.nx(); ++i)
        if (open[g.cell(i, j, k)]) e_layer[g.cell(i, j, k)] = lay_eps[k];
  }
  MappingOptions mo;
  mo.method = MappingMethod::kTrilinear;
  VoidFractionMap map(g, open, mo);
  map.Build(P);
  const std::vector<double> e_mapped = map.fluid_fraction();
  const std::vector<double>& vs_mapped = map.solid_volume_m3();
  std::printf("probe D %.4g D/d %.3g H %.4f eps %.4f U %.3g Re_p %.3g dx %.4g cut %s face_drag %s ergun_pa %.3f\n",
              o.column_diameter_m, o.column_diameter_m / d, bv.bed_height_m, bv.voidage, U,
              o.gas_density_kg_m3 * U * d / o.gas_viscosity_pa_s, dx, o.cut_faces.c_str(), face_drag.c_str(), ergun * bv.bed_height_m);
  // radial profiles of the middle layer
  const int km = 2 + ps.n_bed / 2;
  std::vector<double> rs(4, 0), rv(4, 0), rm(4, 0);
  for (int j = 0; j < g.ny(); ++j)
    for (int i = 0; i < g.nx(); ++i) {
      const std::size_t c = g.cell(i, j, km);
      if (ring[c] < 0) continue;
      rs[ring[c]] += vs[c];
      rm[ring[c]] += vs_mapped[c];
      rv[ring[c]] += kap[c] * vc;
    }
  std::printf("middle layer k %d rings (cell centre r/R <0.25,<0.5,<0.75,<=1): exact eps", km);
  for (int b = 0; b < 4; ++b) std::printf(" %.3f", rv[b] > 0 ? 1 - rs[b] / rv[b] : 1.0);
  std::printf(" | mapped eps");
  for (int b = 0; b < 4; ++b) std::printf(" %.3f", rv[b] > 0 ? 1 - rm[b] / rv[b] : 1.0);
  std::printf("\n");
  const std::pair<const char*, const std::vector<double>*> fields[3] = {
      {"layer", &e_layer}, {"exact", &e_exact}, {"mapped", &e_mapped}};
  for (const auto& [name, e] : fields)
   for (int sup = 0; sup < 2; ++sup) {
    int steps = 0;
    std::vector<double> lg, ru;
    const std::vector<double>& solid = (e == &e_mapped) ? vs_mapped : vs;
    const double dp = SolveWithCellVoidage(ps, *e, solid, d, sup == 1, &steps, &lg, &ru, ring);
    std::printf("%-7s %s dp %.3f dev %+.2f %% steps %d | ring U_s/U", name, sup ? "sup " : "cell", dp, 100 * (dp / (ergun * bv.bed_height_m) - 1),
                steps);
    for (int b = 0; b < 4; ++b) std::printf(" %.3f", ru[b] / U);
    std::printf(" | layer grad/Ergun(exact layer eps):");
    for (int k = 2; k < 2 + ps.n_bed; ++k)
      std::printf(" %.3f", lg[k] / ErgunPressureGradient_pa_m(lay_eps[k], d, o.gas_density_kg_m3, o.gas_viscosity_pa_s, U));
    std::printf("\n");
  }
  std::printf("layer exact eps:");
  for (int k = 2; k < 2 + ps.n_bed; ++k) std::printf(" %.3f", lay_eps[k]);
  std::printf("\n");
  FixedBedOptions oc = o;
  oc.mapping = MappingMethod::kTrilinear;
  oc.face_drag = face_drag;
  for (const char* ev : {"particle", "resistance"}) {
    oc.drag_evaluation = ev;
    const FixedBedResult r = SolveFixedBed(bed, oc, {U}).front();
    std::printf("coupled %s dp %.3f dev %+.2f %% (sections %.4f..%.4f)\n", ev, r.pressure_drop_pa,
                100 * (r.pressure_drop_pa / r.ergun_pa - 1), r.section_low_m, r.section_high_m);
  }
  return 0;
}

// ---- pvoid mode (the particle-centred voidage alone; docs/cfd.md "Session 10") ----
// fixed_bed_table pvoid D_m H_m U_m_s "L1:shepard1,L2:shepard2,..." [seed]
// One packing; for each estimator (kernel half-width L [m], Shepard passes)
// the particle-centred eps_p of every particle (floor at z = 0, the column
// wall) and the 1-D drop a solver that sums the particles' resistances
// beta_p(eps_p, U/eps_p)/eps_p^2 would give (Gidaspow), over Ergun at the
// bed's voidage x the equivalent height (= N x the same resistance at the
// bed's voidage). Printed: that ratio - 1 for all particles, for the core
// slab's particles, and for the bottom / top 3 d; the core particles' mean
// and standard deviation of eps_p.
static int ParticleVoidageDiagnostic(int argc, char** argv) {
  FixedBedOptions o;
  o.column_diameter_m = std::atof(argv[2]);
  o.bed_height_m = std::atof(argv[3]);
  const double U = std::atof(argv[4]);
  o.superficial_velocity_m_s = U;
  if (argc > 6) o.seed = static_cast<std::uint32_t>(std::atol(argv[6]));
  PackedFixedBed bed = PackFixedBed(o);
  const auto& p = bed.system->particles();
  const BedVoidage& bv = bed.voidage;
  const double d = o.particle_diameter_m, R = 0.5 * o.column_diameter_m;
  auto law = MakeDragLaw("gidaspow");
  auto resistance = [&](double e) {
    DragInput in;
    in.fluid_fraction = e;
    in.diameter_m = d;
    in.fluid_density_kg_m3 = o.gas_density_kg_m3;
    in.fluid_viscosity_pa_s = o.gas_viscosity_pa_s;
    in.slip_speed_m_s = U / e;
    return law->CoefficientPerParticle(in) / (e * e);
  };
  const double r_ref = resistance(bv.voidage);
  double top = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
  std::printf("# D %.4g m (D/d %.3g) H_eq %.4f m voidage %.4f particles %zu seed %u U %.4g Re_p %.3g\n",
              o.column_diameter_m, o.column_diameter_m / d, bv.bed_height_m, bv.voidage, p.size(), o.seed, U,
              o.gas_density_kg_m3 * U * d / o.gas_viscosity_pa_s);
  std::printf("# slab voidage (d/2 slabs, whole cross-section) from the floor:");
  for (double z = 0; z < top; z += 0.5 * d)
    std::printf(" %.3f", 1 - SolidVolumeInSlab_m3(p, z, z + 0.5 * d) / (std::numbers::pi * R * R * 0.5 * d));
  std::printf("\n# top of highest particle %.5f m, H_eq %.5f m\n", top, bv.bed_height_m);
  std::printf("L_m,L_over_d,shepard,top_cut,dev_all,dev_core,dev_bottom3d,dev_top3d,eps_core_mean,eps_core_std,n_core\n");
  const RevolutionProfile vessel = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  for (const auto& c : Split(argv[5], ',')) {
    const auto f = Split(c, ':');
    ParticleVoidageOptions po;
    po.kernel_length_m = std::atof(f.at(0).c_str());
    po.floor_m = 0.0;
    if (f.size() > 1) po.shepard_steps = std::atoi(f[1].c_str());
    if (f.size() > 2) po.cut_at_packing_top = f[2] == "top";
    const std::vector<double> eps = ParticleCentredVoidage(p, vessel, po);
    double all = 0, core = 0, bot = 0, tp = 0, se = 0, se2 = 0;
    int nc = 0, nb = 0, nt = 0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double z = p.position_m[i].z(), r = resistance(eps[i]);
      all += r;
      if (z > bv.slab_low_m && z < bv.slab_high_m) {
        core += r;
        se += eps[i];
        se2 += eps[i] * eps[i];
        ++nc;
      }
      if (z < 3 * d) bot += r, ++nb;
      if (z > top - 3 * d) tp += r, ++nt;
    }
    const double m = se / std::max(nc, 1);
    std::printf("%.5g,%.3g,%d,%d,%+.4f,%+.4f,%+.4f,%+.4f,%.4f,%.4f,%d\n", po.kernel_length_m, po.kernel_length_m / d,
                po.shepard_steps, po.cut_at_packing_top ? 1 : 0, all / (p.size() * r_ref) - 1, core / (nc * r_ref) - 1, bot / (nb * r_ref) - 1,
                tp / (nt * r_ref) - 1, m, std::sqrt(std::max(0.0, se2 / std::max(nc, 1) - m * m)), nc);
    std::fflush(stdout);
  }
  return 0;
}

// ---- parts mode (the narrow columns; docs/cfd.md "Session 15") ----
// fixed_bed_table parts D_m H_m "U1,U2" "L1,L2" [seed]
// One packing; for each particle-kernel half-width L the 1-D drop a solver
// summing the particles' resistances would give on the packed-bed path
// (centred voidage, wall drag at the particles), split into its bulk part
// (Gidaspow at eps_p) and its wall part (the Carman / Mehta & Hawley term
// at a_w,p), each over its counterpart in Ergun x Eisfeld & Schnitzlein
// over the axial profile (bulk: plain Ergun over the profile; wall: the
// E&S factor's excess over it); the same wall part with Carman's
// cross-section mean a_w = 4/D at every particle (no localisation); the
// wall surface the particles count, sum V_p a_w,p / (1 - eps_p), over the
// column's wall area over the bed; and, by distance s from the wall in
// bins of d/2, the particles' mean eps_p, a_w,p d and the exact voidage of
// the annulus (Monte Carlo, the slab [floor + 2 d, top - 2 d]).
static int PartsDiagnostic(int argc, char** argv) {
  FixedBedOptions o;
  o.column_diameter_m = std::atof(argv[2]);
  o.bed_height_m = std::atof(argv[3]);
  std::vector<double> us;
  for (const auto& u : Split(argv[4], ',')) us.push_back(std::atof(u.c_str()));
  o.superficial_velocity_m_s = us.front();
  if (argc > 6) o.seed = static_cast<std::uint32_t>(std::atol(argv[6]));
  PackedFixedBed bed = PackFixedBed(o);
  const auto& p = bed.system->particles();
  const BedVoidage& bv = bed.voidage;
  const double d = o.particle_diameter_m, R = 0.5 * o.column_diameter_m, D = o.column_diameter_m;
  const double area = std::numbers::pi * R * R, rho = o.gas_density_kg_m3, mu = o.gas_viscosity_pa_s;
  const double vp = std::numbers::pi * d * d * d / 6.0;
  auto law = MakeDragLaw("gidaspow");
  const RevolutionProfile vessel = RevolutionProfile::Cylinder(R, -1.0, 1.0);
  double top = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
  double h_axial = 0.0;
  for (const auto& s : bv.axial) h_axial = std::max(h_axial, s.z_high_m);
  std::printf("# D %.4g m (D/d %.3g) H_eq %.4f m voidage %.4f particles %zu seed %u top %.4f\n", D, D / d,
              bv.bed_height_m, bv.voidage, p.size(), o.seed, top);
  // Exact annulus voidage in the core slab (Monte Carlo, uniform in the slab).
  const int nbin = static_cast<int>(std::ceil(R / (0.5 * d)));
  std::vector<double> in_bin(nbin, 0.0), solid_bin(nbin, 0.0);
  {
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double z0 = bv.slab_low_m, z1 = bv.slab_high_m;
    // cell list of bin d over the particles in [z0 - d, z1 + d]
    const int nc = static_cast<int>(std::ceil(D / d)) + 2, nz = static_cast<int>(std::ceil((z1 - z0) / d)) + 3;
    std::vector<std::vector<int>> cells(static_cast<std::size_t>(nc * nc * nz));
    auto cell_of = [&](double x, double y, double z, int& a, int& b, int& c) {
      a = static_cast<int>(std::floor((x + R) / d)) + 1;
      b = static_cast<int>(std::floor((y + R) / d)) + 1;
      c = static_cast<int>(std::floor((z - z0) / d)) + 1;
    };
    for (std::size_t i = 0; i < p.size(); ++i) {
      int a, b, c;
      cell_of(p.position_m[i].x(), p.position_m[i].y(), p.position_m[i].z(), a, b, c);
      if (c < 0 || c >= nz) continue;
      cells[static_cast<std::size_t>((c * nc + b) * nc + a)].push_back(static_cast<int>(i));
    }
    for (int n = 0; n < 400000; ++n) {
      const double rr = R * std::sqrt(uni(rng)), th = 2 * std::numbers::pi * uni(rng), z = z0 + (z1 - z0) * uni(rng);
      const double x = rr * std::cos(th), y = rr * std::sin(th);
      const int bin = std::min(nbin - 1, static_cast<int>((R - rr) / (0.5 * d)));
      in_bin[bin] += 1;
      int a, b, c;
      cell_of(x, y, z, a, b, c);
      bool solid = false;
      for (int k = c - 1; k <= c + 1 && !solid; ++k)
        for (int j = b - 1; j <= b + 1 && !solid; ++j)
          for (int i = a - 1; i <= a + 1 && !solid; ++i) {
            if (i < 0 || j < 0 || k < 0 || i >= nc || j >= nc || k >= nz) continue;
            for (int q : cells[static_cast<std::size_t>((k * nc + j) * nc + i)]) {
              const auto& c3 = p.position_m[q];
              const double dx = x - c3.x(), dy = y - c3.y(), dz = z - c3.z();
              if (dx * dx + dy * dy + dz * dz < p.radius_m[q] * p.radius_m[q]) {
                solid = true;
                break;
              }
            }
          }
      if (solid) solid_bin[bin] += 1;
    }
  }
  for (const auto& lstr : Split(argv[5], ',')) {
    const double L = std::atof(lstr.c_str());
    ParticleVoidageOptions po;
    po.kernel_length_m = L;
    po.floor_m = 0.0;
    std::vector<double> eps = ParticleCentredVoidage(p, vessel, po);
    // Variants (argv[7]): "ball" = each neighbour's volume spread over its
    // sphere by the ball mean of the kernel to second order, K + r^2/10 Lap K;
    // "quad" = the same by brute force (400 points in each sphere).
    // Suffixes (docs/cfd.md "Session 16 (continued)"): "+slab" evaluates the
    // wall term at the cross-section slab voidage (CouplingOptions::
    // wall_drag_voidage slab); "+axialX" (voronoi) sets the estimate's axial
    // half-width to X particle diameters (ParticleVoidageOptions::axial_length_m).
    std::string variant = argc > 7 ? argv[7] : "point";
    bool wall_slab = false;
    double end_slab_m = 0.0;
    {
      std::vector<std::string> parts_v = Split(variant, '+');
      variant = parts_v.front();
      for (std::size_t k = 1; k < parts_v.size(); ++k) {
        if (parts_v[k] == "slab") wall_slab = true;
        else if (parts_v[k].rfind("axial", 0) == 0) po.axial_length_m = std::atof(parts_v[k].c_str() + 5) * d;
        else if (parts_v[k].rfind("endslab", 0) == 0) end_slab_m = std::atof(parts_v[k].c_str() + 7) * d;
        else if (parts_v[k].rfind("ends", 0) == 0) po.ends_apart_m = std::atof(parts_v[k].c_str() + 4) * d;
        else if (parts_v[k].rfind("top=", 0) == 0) po.laguerre_top = parts_v[k].substr(4);  // Session 17
        else throw std::invalid_argument("unknown variant suffix " + parts_v[k]);
      }
    }
    const std::vector<double> eps_slab = CrossSectionSlabVoidage(p, vessel, 0.0);
    // "voronoi" / "voronoi-plain" (docs/cfd.md "Session 16"): the Laguerre
    // estimate, balanced or the plain ratio, cells from the floor to the
    // plane through the highest centre (the option's default); prints its
    // cost and the cells' sum against the domain's volume.
    if (variant == "voronoi" || variant == "voronoi-plain") {
      po.laguerre_volume = true;
      po.laguerre_balanced = variant == "voronoi";
      const auto t0 = std::chrono::steady_clock::now();
      const LaguerreDomain dom = LaguerreVesselDomain(p, vessel, 0.0, std::nan(""));
      const std::vector<double> cells = LaguerreCellVolumes_m3(p, dom);
      const auto t1 = std::chrono::steady_clock::now();
      int iterations = 0;
      const std::vector<double> phi = LaguerreKernelSolidFraction(p, cells, L, po.laguerre_balanced, &iterations);
      const auto t2 = std::chrono::steady_clock::now();
      eps = ParticleCentredVoidage(p, vessel, po);
      const auto t3 = std::chrono::steady_clock::now();
      double wsum = 0.0;
      for (double w : cells) wsum += w;
      auto ms = [](auto a, auto b) { return 1e3 * std::chrono::duration<double>(b - a).count(); };
      std::printf("# %s: %zu cells, sum W / (pi R^2 (z_top - floor)) - 1 = %.2e; tessellation %.1f ms, kernel estimate %.1f ms"
                  " (%d Sinkhorn-Knopp iterations), ParticleCentredVoidage %.1f ms (one thread unless OMP)\n",
                  variant.c_str(), cells.size(), wsum / (area * dom.hi.z()) - 1.0, ms(t0, t1), ms(t1, t2), iterations,
                  ms(t2, t3));
      if (po.laguerre_top == "own") {
        // Session 17: the tessellation to the highest top, the surface cells
        // cut at their own tops: how many, and the void cut off.
        LaguerreDomain own = LaguerreVesselDomain(p, vessel, 0.0, top);
        own.surface_top_m.resize(p.size());
        for (std::size_t i = 0; i < p.size(); ++i) own.surface_top_m[i] = p.position_m[i].z() + p.radius_m[i];
        LaguerreCellReport rep;
        double osum = 0.0;
        for (double w : LaguerreCellVolumes_m3(p, own, &rep)) osum += w;
        int ns = 0;
        for (char c : rep.surface) ns += c;
        std::printf("# top own: %d surface cells; cut %.4f of pi R^2 (top - floor), cells + cut - 1 = %.2e;"
                    " cells to the highest centre %.4f of it\n",
                    ns, rep.cut_m3 / (area * top), (osum + rep.cut_m3) / (area * top) - 1.0, wsum / (area * top));
      }
    }
    if (variant == "ball" || variant == "quad") {
      std::vector<Eigen::Vector3d> pts;
      {
        std::mt19937_64 rng(11);
        std::uniform_real_distribution<double> uni(-1.0, 1.0);
        while (pts.size() < 400) {
          Eigen::Vector3d v(uni(rng), uni(rng), uni(rng));
          if (v.squaredNorm() < 1.0) pts.push_back(v);
        }
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        for (auto& v : pts) m += v;
        m /= pts.size();
        for (auto& v : pts) v -= m;  // centred sample
      }
      auto k1 = [&](double s) { const double u = s / L; if (!(std::abs(u) < 1)) return 0.0; const double a = 1 - u * u; return 15.0 / (16.0 * L) * a * a; };
      for (std::size_t i = 0; i < p.size(); ++i) {
        double sum = 0.0;
        const auto& xi = p.position_m[i];
        for (std::size_t q = 0; q < p.size(); ++q) {
          const auto& xq = p.position_m[q];
          const double r = p.radius_m[q], vq = std::numbers::pi * 4.0 / 3.0 * r * r * r;
          if (std::abs(xq.x() - xi.x()) > L + r || std::abs(xq.y() - xi.y()) > L + r || std::abs(xq.z() - xi.z()) > L + r) continue;
          if (variant == "quad") {
            double m = 0.0;
            for (const auto& v : pts) m += k1(xq.x() + r * v.x() - xi.x()) * k1(xq.y() + r * v.y() - xi.y()) * k1(xq.z() + r * v.z() - xi.z());
            sum += vq * m / pts.size();
          } else {
            const double s3[3] = {xq.x() - xi.x(), xq.y() - xi.y(), xq.z() - xi.z()};
            double a2[3], u2[3];
            bool in = true;
            for (int ax = 0; ax < 3; ++ax) {
              const double u = s3[ax] / L;
              u2[ax] = u * u;
              const double a = 1 - u * u;
              if (!(a > 0)) in = false;
              a2[ax] = a * a;
            }
            if (!in) continue;
            const double c = 15.0 / (16.0 * L), c3 = c * c * c;
            double lap = 0.0;
            for (int ax = 0; ax < 3; ++ax) lap += (12 * u2[ax] - 4) * a2[(ax + 1) % 3] * a2[(ax + 2) % 3];
            sum += vq * c3 * (a2[0] * a2[1] * a2[2] + r * r / 10.0 * lap / (L * L));
          }
        }
        const double n = KernelDomainFraction(xi, L, vessel, 0.0);
        eps[i] = std::clamp(1.0 - sum / n, 0.3, 1.0);
      }
    }
    if (end_slab_m > 0.0) {
      po.ends_slab_m = end_slab_m;
      eps = ParticleCentredVoidage(p, vessel, po);
    }
    {
      double se = 0, n = 0;
      for (std::size_t i = 0; i < p.size(); ++i)
        if (p.position_m[i].z() > bv.slab_low_m && p.position_m[i].z() < bv.slab_high_m) se += eps[i], n += 1;
      std::printf("variant %s: core mean eps_p %.4f (bed %.4f)\n", variant.c_str(), se / n, bv.voidage);
    }
    std::vector<double> aw(p.size());
    for (std::size_t i = 0; i < p.size(); ++i) aw[i] = KernelWallSurface_1_m(p.position_m[i], L, vessel, 0.0);
    double wall_count = 0.0, wall_count_mean = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i) {
      wall_count += vp * aw[i] / (1.0 - eps[i]);
      wall_count_mean += vp * (4.0 / D) / (1.0 - eps[i]);
    }
    std::printf("L %.3g d: wall surface counted sum V a_w/(1-eps_p) / (pi D h_axial) %.4f; with 4/D at every particle %.4f"
                "; mean eps_p %.4f\n",
                L / d, wall_count / (std::numbers::pi * D * h_axial), wall_count_mean / (std::numbers::pi * D * h_axial),
                [&] { double s = 0; for (double e : eps) s += e; return s / eps.size(); }());
    std::printf("  U_m_s,Re_p,bulk/ergun_axial-1,wall/es_axial_excess,wall_mean4D/es_axial_excess,total/ergun_es_axial-1,"
                "total_mean4D/ergun_es_axial-1,ergun_axial_pa,ergun_es_axial_pa\n");
    for (double U : us) {
      double bulk = 0.0, wall = 0.0, wall_mean = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double e = eps[i], solid = 1.0 - e;
        DragInput in;
        in.fluid_fraction = e;
        in.diameter_m = d;
        in.fluid_density_kg_m3 = rho;
        in.fluid_viscosity_pa_s = mu;
        in.slip_speed_m_s = U / e;
        bulk += law->CoefficientPerParticle(in) / (e * e);
        auto extra = [&](double a_w) {
          // "+slab": e and M at the slab voidage, the volume share V_p / (1 - eps_p) kept.
          const double ew = wall_slab ? eps_slab[i] : e, sw = 1.0 - ew;
          const double m = 1.0 + a_w * d / (6.0 * sw);
          const double per_volume = 150.0 * mu * sw * sw * (m * m - 1.0) / (ew * d * d) +
                                    1.75 * rho * sw * (m - 1.0) * (U / ew) / d;
          return per_volume * vp / solid / (ew * ew);
        };
        wall += extra(aw[i]);
        wall_mean += extra(4.0 / D);
      }
      bulk *= U / area, wall *= U / area, wall_mean *= U / area;
      const double ea = AxialProfileErgun_pa(bv.axial, d, D, rho, mu, U, false);
      const double ew = AxialProfileErgun_pa(bv.axial, d, D, rho, mu, U, true);
      std::printf("  %.4g,%.3g,%+.4f,%.4f,%.4f,%+.4f,%+.4f,%.4f,%.4f\n", U, rho * U * d / mu, bulk / ea - 1,
                  wall / (ew - ea), wall_mean / (ew - ea), (bulk + wall) / ew - 1, (bulk + wall_mean) / ew - 1, ea, ew);
    }
    // Per axial slab of one d (MeasureBedVoidage's): the exact voidage, the
    // mean eps_p of the particles centred in it, and its share of the 1-D
    // viscous bulk sum against the reference's share (Ergun over the profile).
    {
      std::vector<double> sn(bv.axial.size(), 0), se2(bv.axial.size(), 0), sb(bv.axial.size(), 0);
      double btot = 0.0, rtot = 0.0;
      for (std::size_t i = 0; i < p.size(); ++i) {
        const double z = p.position_m[i].z();
        std::size_t k = 0;
        while (k + 1 < bv.axial.size() && z >= bv.axial[k].z_high_m) ++k;
        const double e = eps[i], b = vp * (1 - e) / (e * e * e) ;
        sn[k] += 1, se2[k] += e, sb[k] += b, btot += b;
      }
      for (const auto& sl : bv.axial)
        if (sl.voidage > 0 && sl.voidage < 1)
          rtot += (1 - sl.voidage) * (1 - sl.voidage) / std::pow(sl.voidage, 3) * (sl.z_high_m - sl.z_low_m);
      std::printf("  axial slab, exact voidage, particles, mean eps_p, bulk share (viscous), reference share\n");
      for (std::size_t k = 0; k < bv.axial.size(); ++k) {
        const auto& sl = bv.axial[k];
        const double ref = (sl.voidage > 0 && sl.voidage < 1)
                               ? (1 - sl.voidage) * (1 - sl.voidage) / std::pow(sl.voidage, 3) * (sl.z_high_m - sl.z_low_m) / rtot
                               : 0.0;
        std::printf("  %zu, %.4f, %d, %.4f, %.4f, %.4f\n", k, sl.voidage, static_cast<int>(sn[k]),
                    sn[k] > 0 ? se2[k] / sn[k] : 0.0, sb[k] / btot, ref);
      }
    }
    // radial bins (all particles of the core slab)
    std::vector<double> n(nbin, 0), se(nbin, 0), sa(nbin, 0);
    for (std::size_t i = 0; i < p.size(); ++i) {
      const double z = p.position_m[i].z();
      if (z < bv.slab_low_m || z > bv.slab_high_m) continue;
      const double r = std::hypot(p.position_m[i].x(), p.position_m[i].y());
      const int bin = std::min(nbin - 1, static_cast<int>((R - r) / (0.5 * d)));
      n[bin] += 1, se[bin] += eps[i], sa[bin] += aw[i] * d;
    }
    std::printf("  s/d bin, exact annulus voidage, particles (centres), mean eps_p, mean a_w d\n");
    for (int b = 0; b < nbin; ++b)
      std::printf("  %.1f-%.1f, %.4f, %d, %.4f, %.4f\n", 0.5 * b, 0.5 * (b + 1),
                  in_bin[b] > 0 ? 1 - solid_bin[b] / in_bin[b] : 1.0, static_cast<int>(n[b]),
                  n[b] > 0 ? se[b] / n[b] : 0.0, n[b] > 0 ? sa[b] / n[b] : 0.0);
    std::fflush(stdout);
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc >= 6 && std::string(argv[1]) == "pvoid") {
    try {
      return ParticleVoidageDiagnostic(argc, argv);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fixed_bed_table pvoid: %s\n", e.what());
      return 2;
    }
  }
  if (argc >= 6 && std::string(argv[1]) == "parts") {
    try {
      return PartsDiagnostic(argc, argv);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fixed_bed_table parts: %s\n", e.what());
      return 2;
    }
  }
  if (argc >= 7 && std::string(argv[1]) == "probe") {
    try {
      return Probe(argc, argv);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "fixed_bed_table probe: %s\n", e.what());
      return 2;
    }
  }
  if (argc < 5) {
    std::fprintf(stderr, "usage: fixed_bed_table D_m H_m \"U1,U2\" \"mapping:dx[:L[:cut]];...\" [seed]\n");
    return 2;
  }
  try {
    FixedBedOptions o;
    o.column_diameter_m = std::atof(argv[1]);
    o.bed_height_m = std::atof(argv[2]);
    std::vector<double> us;
    for (const auto& u : Split(argv[3], ',')) us.push_back(std::atof(u.c_str()));
    o.superficial_velocity_m_s = us.front();
    if (argc > 5) o.seed = static_cast<std::uint32_t>(std::atol(argv[5]));
    PackedFixedBed bed = PackFixedBed(o);
    std::fprintf(stderr, "packed %zu spheres in D = %.4g m, voidage %.4f, height %.4f m, %.0f s\n",
                 bed.system->particles().size(), o.column_diameter_m, bed.voidage.voidage, bed.voidage.bed_height_m,
                 bed.pack_time_s);
    std::printf("D_m,D_over_d,H_target_m,H_m,voidage,particles,mapping,cell_m,kernel_m,cut_faces,face_drag,drag_evaluation,wall_drag,"
                "pvoid,pvoid_L_m,top_cut,open_area,U_m_s,Re_p,"
                "dp_pa,ergun_pa,dev,wall_factor,dev_wall,steps,converged,clamped,dev_axial_wall,gas_s\n");
    for (const auto& c : Split(argv[4], ';')) {
      const auto f = Split(c, ':');
      FixedBedOptions oc = o;
      oc.mapping = ParseMappingMethod(f.at(0));
      oc.cell_size_m = std::atof(f.at(1).c_str());
      if (f.size() > 2) oc.kernel_length_m = std::atof(f[2].c_str());
      if (f.size() > 3) oc.cut_faces = f[3];
      if (f.size() > 4) oc.face_drag = f[4];
      if (f.size() > 5) oc.drag_evaluation = f[5];
      if (f.size() > 6) oc.wall_drag = f[6] == "wall" || f[6] == "pwall";
      if (f.size() > 6 && f[6] == "pwall") oc.wall_drag_at = "particle";
      if (f.size() > 7) oc.particle_voidage = f[7];
      if (f.size() > 8) oc.particle_voidage_length_m = std::atof(f[8].c_str());
      if (f.size() > 9) oc.particle_voidage_top_cut = f[9] == "top";
      if (f.size() > 10) oc.min_fluid_fraction = std::atof(f[10].c_str());
      if (f.size() > 11) oc.kernel_reflect_side_wall = f[11] == "sidewall";
      // Session 17: fields 13 on, key=value: volume=point|sphere|voronoi,
      // wallvoid=particle|slab, ends=X (m), top=centre|own (the options of
      // `demcal fixed-bed` of the same names).
      for (std::size_t k = 12; k < f.size(); ++k) {
        const auto eq = f[k].find('=');
        if (eq == std::string::npos) throw std::invalid_argument("case field " + f[k] + ": not key=value");
        const std::string key = f[k].substr(0, eq), val = f[k].substr(eq + 1);
        if (key == "volume") oc.particle_voidage_volume = val;
        else if (key == "wallvoid") oc.wall_drag_voidage = val;
        else if (key == "ends") oc.particle_voidage_ends_m = std::atof(val.c_str());
        else if (key == "top") oc.particle_voidage_cell_top = val;
        else throw std::invalid_argument("case field " + f[k] + ": unknown key");
      }
      const std::vector<FixedBedResult> rs = SolveFixedBed(bed, oc, us);
      for (std::size_t k = 0; k < rs.size(); ++k) {
        const FixedBedResult& r = rs[k];
        std::printf("%.4g,%.3g,%.4g,%.5f,%.4f,%d,%s,%.5g,%.5g,%s,%s,%s,%d,%s,%.5g,%d,%.4f,%.4g,%.3g,%.5g,%.5g,%+.4f,%.4f,%+.4f,%d,%d,%d,%+.4f,%.1f\n",
                    o.column_diameter_m, o.column_diameter_m / o.particle_diameter_m, o.bed_height_m, r.bed_height_m,
                    r.bed_voidage, r.particle_count, f[0].c_str(), r.cell_size_m, r.kernel_length_m,
                    oc.cut_faces.c_str(), oc.face_drag.c_str(), oc.drag_evaluation.c_str(), oc.wall_drag ? (oc.wall_drag_at == "particle" ? 2 : 1) : 0, oc.particle_voidage.c_str(),
                    oc.particle_voidage_length_m, oc.particle_voidage_top_cut ? 1 : 0, r.open_area_fraction, us[k], r.particle_reynolds_number, r.pressure_drop_pa,
                    r.ergun_pa, r.pressure_drop_pa / r.ergun_pa - 1.0, r.wall_factor,
                    r.pressure_drop_pa / r.ergun_wall_corrected_pa - 1.0, r.gas_steps, r.converged ? 1 : 0,
                    r.clamped_cells, r.pressure_drop_pa / r.ergun_axial_wall_corrected_pa - 1.0, r.gas_time_s);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fixed_bed_table: %s\n", e.what());
    return 2;
  }
  return 0;
}
