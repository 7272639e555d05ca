// Packed beds: pour, voidage, Ergun, the fixed-bed run. See packed_bed.hpp.
#include "demcal/cfd/packed_bed.hpp"
#include "demcal/dem/types.hpp"
#include "format_number.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "demcal/cfd/field_io.hpp"
#include "demcal/cfd/options.hpp"

namespace demcal::cfd {
namespace {

using dem::kPi;

using internal::fmt;

using Clock = std::chrono::steady_clock;

}  // namespace

bool PackingOptions::IsValid(std::string* error) const {
  auto bad = [error](const std::string& field, double v, const std::string& rule) {
    if (error) *error = "packing options: " + field + " = " + fmt(v) + "; " + rule;
    return false;
  };
  if (!(particle_diameter_m > 0.0)) return bad("particle_diameter_m", particle_diameter_m, "must be > 0");
  if (!(column_diameter_m >= 4.0 * particle_diameter_m))
    return bad("column_diameter_m", column_diameter_m, "must be >= 4 particle diameters");
  if (particle_count < 1) return bad("particle_count", particle_count, "must be >= 1");
  if (!(particle_density_kg_m3 > 0.0)) return bad("particle_density_kg_m3", particle_density_kg_m3, "must be > 0");
  if (!(young_modulus_pa > 0.0)) return bad("young_modulus_pa", young_modulus_pa, "must be > 0");
  if (!(restitution > 0.0 && restitution <= 1.0)) return bad("restitution", restitution, "must be in (0, 1]");
  if (!(friction >= 0.0)) return bad("friction", friction, "must be >= 0");
  if (!(time_step_s > 0.0)) return bad("time_step_s", time_step_s, "must be > 0");
  if (!(max_settle_time_s > 0.0)) return bad("max_settle_time_s", max_settle_time_s, "must be > 0");
  if (!(rest_speed_m_s > 0.0)) return bad("rest_speed_m_s", rest_speed_m_s, "must be > 0");
  if (error) error->clear();
  return true;
}

std::unique_ptr<dem::DemSystem> PackCylinderBed(const RevolutionProfile& vessel, const PackingOptions& o,
                                                PackingReport* report) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  dem::DemConfig cfg;
  cfg.time_step_s = o.time_step_s;
  cfg.law.normal = dem::NormalModel::kLinear;
  cfg.law.rolling = dem::RollingModel::kA;
  auto sys = std::make_unique<dem::DemSystem>(cfg);
  const int mp = sys->materials().Add({"particle", o.particle_density_kg_m3, o.young_modulus_pa, ReferenceSpheres::poisson_ratio});
  const int mw = sys->materials().Add({"wall", 1190.0, o.young_modulus_pa, ReferenceSpheres::poisson_ratio});
  dem::PairCoefficients c;
  c.restitution = o.restitution;
  c.static_friction = o.friction;
  c.rolling_friction = 0.0;
  sys->materials().SetPair(mp, mp, c);
  sys->materials().SetPair(mp, mw, c);
  sys->AddWall(MakeRevolutionWall(mw, vessel, "column"));
  sys->AddWall(std::make_unique<dem::PlaneWall>(mw, dem::Vec3(0, 0, o.floor_height_m), dem::Vec3::UnitZ(), "floor"));

  // Square lattice (pitch 1.3 d, jitter +-0.14 d: no crystalline order survives) inside the column, layer by layer from the
  // floor up, with a seeded jitter so the packing is random.
  const double r = 0.5 * o.particle_diameter_m, pitch = 1.3 * o.particle_diameter_m;
  const double r_max = 0.5 * o.column_diameter_m - r - 0.05 * o.particle_diameter_m;
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> jitter(-0.14 * o.particle_diameter_m, 0.14 * o.particle_diameter_m);
  const int n = static_cast<int>(r_max / pitch);
  int placed = 0;
  for (int layer = 0; placed < o.particle_count; ++layer) {
    const double z = o.floor_height_m + r + 0.1 * o.particle_diameter_m + layer * pitch;
    const double shift = (layer % 2) ? 0.5 * pitch : 0.0;
    for (int i = -n - 1; i <= n && placed < o.particle_count; ++i)
      for (int j = -n - 1; j <= n && placed < o.particle_count; ++j) {
        const double x = i * pitch + shift, y = j * pitch + shift;
        if (x * x + y * y > r_max * r_max) continue;
        sys->particles().AddSphere(dem::Vec3(x + jitter(rng), y + jitter(rng), z + jitter(rng)), r,
                                   o.particle_density_kg_m3, mp, dem::Vec3(0, 0, -o.initial_fall_speed_m_s));
        ++placed;
      }
    if (layer > 100000) throw std::invalid_argument("packing: column too narrow for the lattice");
  }
  sys->Setup();
  // Fall time of the lattice top plus settling; check for rest every 0.01 s.
  const long check = std::max(1L, static_cast<long>(0.01 / o.time_step_s));
  double vmax = 0.0;
  while (sys->time_s() < o.max_settle_time_s) {
    sys->Run(check);
    vmax = sys->MaxSpeed_m_s();
    if (vmax < o.rest_speed_m_s && sys->time_s() > 0.05) break;
  }
  if (report) {
    report->settle_time_s = sys->time_s();
    report->max_speed_m_s = vmax;
    double top = o.floor_height_m;
    const auto& p = sys->particles();
    for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
    report->bed_top_m = top;
  }
  return sys;
}

double SolidVolumeInSlab_m3(const dem::ParticleArrays& p, double z0, double z1) {
  double v = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const double r = p.radius_m[i], zc = p.position_m[i].z();
    const double a = std::max(z0, zc - r) - zc, b = std::min(z1, zc + r) - zc;
    if (b <= a) continue;
    v += kPi * (r * r * (b - a) - (b * b * b - a * a * a) / 3.0);
  }
  return v;
}

BedVoidage MeasureBedVoidage(const dem::ParticleArrays& p, double radius, double floor) {
  BedVoidage out;
  double top = floor, d = 0.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
    d = std::max(d, 2.0 * p.radius_m[i]);
    out.solid_volume_m3 += dem::SphereVolume_m3(p.radius_m[i]);
  }
  out.slab_low_m = floor + 2.0 * d;
  out.slab_high_m = top - 2.0 * d;
  if (!(out.slab_high_m > out.slab_low_m + d))
    throw std::invalid_argument("bed voidage: bed of height " + fmt(top - floor) +
                                " m is too shallow for a core slab (needs > 5 particle diameters)");
  const double area = kPi * radius * radius;
  const double vs = SolidVolumeInSlab_m3(p, out.slab_low_m, out.slab_high_m);
  out.voidage = 1.0 - vs / (area * (out.slab_high_m - out.slab_low_m));
  out.bed_height_m = out.solid_volume_m3 / (area * (1.0 - out.voidage));
  for (double z0 = floor; z0 < top - 1e-12 * d; z0 += d) {
    const double z1 = std::min(z0 + d, top);
    out.axial.push_back({z0, z1, 1.0 - SolidVolumeInSlab_m3(p, z0, z1) / (area * (z1 - z0))});
  }
  return out;
}

double AxialProfileErgun_pa(const std::vector<AxialSlab>& slabs, double d, double column_d, double rho, double mu,
                            double u, bool wall_corrected) {
  double dp = 0.0;
  for (const AxialSlab& s : slabs) {
    if (!(s.voidage > 0.0 && s.voidage < 1.0)) continue;  // an empty slab (no solid) resists nothing here
    double g = ErgunPressureGradient_pa_m(s.voidage, d, rho, mu, u);
    if (wall_corrected) g *= EisfeldSchnitzleinWallFactor(s.voidage, d, column_d, rho, mu, u);
    dp += g * (s.z_high_m - s.z_low_m);
  }
  return dp;
}

std::vector<double> CellSolidVolume_m3(const Grid& g, const dem::ParticleArrays& p) {
  // 12-point Gauss-Legendre nodes and weights on [-1, 1].
  static constexpr double kX[6] = {0.1252334085114689, 0.3678314989981802, 0.5873179542866175,
                                   0.7699026741943047, 0.9041172563704749, 0.9815606342467192};
  static constexpr double kW[6] = {0.2491470458134028, 0.2334925365383548, 0.2031674267230659,
                                   0.1600783285433462, 0.1069393259953184, 0.0471753363865118};
  const double h = g.dx();
  const Eigen::Vector3d o = g.origin();
  std::vector<double> out(g.cell_count(), 0.0);
  std::vector<std::pair<std::size_t, double>> part;
  for (std::size_t n = 0; n < p.size(); ++n) {
    const double r = p.radius_m[n];
    const Eigen::Vector3d c(p.position_m[n].x(), p.position_m[n].y(), p.position_m[n].z());
    int lo[3], hi[3];
    const int nn[3] = {g.nx(), g.ny(), g.nz()};
    for (int a = 0; a < 3; ++a) {
      lo[a] = static_cast<int>(std::floor((c[a] - r - o[a]) / h));
      hi[a] = static_cast<int>(std::floor((c[a] + r - o[a]) / h));
      if (lo[a] < 0 || hi[a] >= nn[a])
        throw std::invalid_argument("cell solid volume: particle " + std::to_string(n) + " reaches outside the grid");
    }
    part.clear();
    double sum = 0.0;
    for (int k = lo[2]; k <= hi[2]; ++k) {
      const double za = std::max(o.z() + k * h, c.z() - r), zb = std::min(o.z() + (k + 1) * h, c.z() + r);
      if (zb <= za) continue;
      for (int j = lo[1]; j <= hi[1]; ++j)
        for (int i = lo[0]; i <= hi[0]; ++i) {
          const double x0 = o.x() + i * h, y0 = o.y() + j * h;
          double v = 0.0;
          constexpr int kSub = 4;
          const double hs = (zb - za) / kSub;
          for (int s = 0; s < kSub; ++s) {
            const double zm = za + (s + 0.5) * hs, half = 0.5 * hs;
            for (int q = 0; q < 6; ++q)
              for (int sg = -1; sg <= 1; sg += 2) {
                const double z = zm + sg * kX[q] * half, dz = z - c.z();
                const double rho = std::sqrt(std::max(0.0, r * r - dz * dz));
                v += kW[q] * half * DiscRectangleArea(rho, x0 - c.x(), x0 + h - c.x(), y0 - c.y(), y0 + h - c.y());
              }
          }
          if (v > 0.0) {
            part.emplace_back(g.cell(i, j, k), v);
            sum += v;
          }
        }
    }
    if (!(sum > 0.0)) continue;
    const double scale = dem::SphereVolume_m3(r) / sum;
    for (const auto& [cell, v] : part) out[cell] += v * scale;
  }
  return out;
}

double ErgunPressureGradient_pa_m(double eps, double d, double rho, double mu, double u) {
  return 150.0 * mu * (1 - eps) * (1 - eps) * u / (eps * eps * eps * d * d) +
         1.75 * rho * (1 - eps) * u * u / (eps * eps * eps * d);
}

namespace {
// Eisfeld & Schnitzlein (2001) Psi-form with explicit wall terms (see packed_bed.hpp).
double EisfeldSchnitzleinGradient(double eps, double d, double rho, double mu, double u, double a_w, double b_w) {
  constexpr double kK1 = 154.0;  // spheres
  const double re = rho * u * d / mu;
  const double psi = kK1 * a_w * a_w * (1 - eps) / re + a_w / b_w;
  return psi * rho * u * u * (1 - eps) / (eps * eps * eps * d);
}
constexpr double kEsK1Small = 1.15, kEsK2 = 0.87;  // spheres: B_w = [k1 (d/D)^2 + k2]^2
}  // namespace

double EisfeldSchnitzleinPressureGradient_pa_m(double eps, double d, double column_d, double rho, double mu, double u) {
  const double a_w = 1.0 + 2.0 / (3.0 * (column_d / d) * (1.0 - eps));
  const double b_w = std::pow(kEsK1Small * (d / column_d) * (d / column_d) + kEsK2, 2);
  return EisfeldSchnitzleinGradient(eps, d, rho, mu, u, a_w, b_w);
}

double EisfeldSchnitzleinWallFactor(double eps, double d, double column_d, double rho, double mu, double u) {
  return EisfeldSchnitzleinPressureGradient_pa_m(eps, d, column_d, rho, mu, u) /
         EisfeldSchnitzleinGradient(eps, d, rho, mu, u, 1.0, kEsK2 * kEsK2);
}

Grid CylinderBedGrid(double diameter, double floor, double top, double dx) {
  if (!(dx > 0.0) || !(top > floor) || !(diameter > 0.0))
    throw std::invalid_argument("bed grid: cell size " + fmt(dx) + " m, floor " + fmt(floor) + " m, top " + fmt(top) +
                                " m, diameter " + fmt(diameter) + " m: need dx > 0, top > floor, diameter > 0");
  GridSpec spec;
  spec.cell_size_m = dx;
  spec.nx = spec.ny = static_cast<int>(std::ceil(diameter / dx)) + 2;
  spec.nz = 2 + static_cast<int>(std::ceil((top - floor) / dx));
  spec.origin_m = Eigen::Vector3d(-0.5 * spec.nx * dx, -0.5 * spec.ny * dx, floor - 2.0 * dx);
  return Grid(spec, RevolutionProfile::Cylinder(0.5 * diameter, spec.origin_m.z(), spec.origin_m.z() + spec.nz * dx));
}

bool FixedBedOptions::IsValid(std::string* error) const {
  auto bad = [error](const std::string& field, double v, const std::string& rule) {
    if (error) *error = field + " = " + fmt(v) + ": " + rule;
    return false;
  };
  if (!(particle_diameter_m > 0.0) || !std::isfinite(particle_diameter_m))
    return bad("particle_diameter_m", particle_diameter_m, "must be > 0");
  if (!(column_diameter_m >= 4.0 * particle_diameter_m) || !std::isfinite(column_diameter_m))
    return bad("column_diameter_m", column_diameter_m, "must be >= 4 particle diameters (" + fmt(4 * particle_diameter_m) + " m)");
  if (!(bed_height_m >= 6.0 * particle_diameter_m) || !std::isfinite(bed_height_m))
    return bad("bed_height_m", bed_height_m, "must be >= 6 particle diameters (" + fmt(6 * particle_diameter_m) + " m)");
  if (!(superficial_velocity_m_s > 0.0) || !std::isfinite(superficial_velocity_m_s))
    return bad("superficial_velocity_m_s", superficial_velocity_m_s, "must be > 0");
  if (!(particle_density_kg_m3 > 0.0)) return bad("particle_density_kg_m3", particle_density_kg_m3, "must be > 0");
  if (!(gas_density_kg_m3 > 0.0)) return bad("gas_density_kg_m3", gas_density_kg_m3, "must be > 0");
  if (!(gas_viscosity_pa_s > 0.0)) return bad("gas_viscosity_pa_s", gas_viscosity_pa_s, "must be > 0");
  if (mapping == MappingMethod::kKernel) {
    if (cell_size_m != 0.0 && !(cell_size_m >= 0.5 * particle_diameter_m * (1 - 1e-12)))
      return bad("cell_size_m", cell_size_m, "must be >= half a particle diameter (" + fmt(0.5 * particle_diameter_m) +
                                                 " m) with the kernel mapping, or 0 for 3 diameters");
    if (!(kernel_length_m >= 0.0) || !std::isfinite(kernel_length_m))
      return bad("kernel_length_m", kernel_length_m, "must be finite and >= 0 (0: 2 particle diameters)");
  } else if (cell_size_m != 0.0 && !(cell_size_m >= 3.0 * particle_diameter_m * (1 - 1e-12))) {
    return bad("cell_size_m", cell_size_m, "must be >= 3 particle diameters (" + fmt(3 * particle_diameter_m) +
                                               " m) for the void-fraction mapping, or 0 for exactly 3");
  }
  if (!CheckOption(kCutFaces, "cut_faces", cut_faces, "", ":", false, error)) return false;
  if (!CheckOption(kFaceDrag, "face_drag", face_drag, "", ":", false, error)) return false;
  if (!CheckOption(kDragEvaluation, "drag_evaluation", drag_evaluation, "", ":", false, error)) return false;
  // The coupling checks these too (CouplingOptions::IsValid), but only after
  // the pour; here a bad value costs nothing.
  auto bad_name = [error](const std::string& field, const std::string& v, const std::string& rule) {
    if (error) *error = field + " = \"" + v + "\": " + rule;
    return false;
  };
  if (particle_voidage != "interpolated" && particle_voidage != "centred")
    return bad_name("particle_voidage", particle_voidage, "must be interpolated or centred");
  if (!(particle_voidage_length_m >= 0.0) || !std::isfinite(particle_voidage_length_m))
    return bad("particle_voidage_length_m", particle_voidage_length_m,
               "must be finite and >= 0 (0: 2 particle diameters)");
  if (wall_drag_at != "cell" && wall_drag_at != "particle")
    return bad_name("wall_drag_at", wall_drag_at, "must be cell or particle");
  if (particle_voidage_volume != "point" && particle_voidage_volume != "sphere" && particle_voidage_volume != "voronoi")
    return bad_name("particle_voidage_volume", particle_voidage_volume, "must be point, sphere or voronoi");
  if (particle_voidage_volume == "sphere" && particle_voidage != "centred")
    return bad_name("particle_voidage_volume", particle_voidage_volume,
                    "spreads the centred voidage's neighbour volumes: needs particle_voidage centred");
  if (particle_voidage_volume == "voronoi" && particle_voidage != "centred")
    return bad_name("particle_voidage_volume", particle_voidage_volume,
                    "the Laguerre cells replace the centred voidage's kernel mass: needs particle_voidage centred");
  if (particle_voidage_volume == "voronoi" && particle_voidage_top_cut)
    return bad_name("particle_voidage_volume", particle_voidage_volume,
                    "the cells end at the packing's top: needs particle_voidage_top_cut off");
  if (wall_drag_voidage != "particle" && wall_drag_voidage != "slab")
    return bad_name("wall_drag_voidage", wall_drag_voidage, "must be particle or slab");
  if (wall_drag_voidage == "slab" && !(wall_drag && wall_drag_at == "particle" && drag_evaluation == "resistance"))
    return bad_name("wall_drag_voidage", wall_drag_voidage,
                    "is the wall term's at the particles: needs wall_drag particle and drag_evaluation resistance");
  if (!(particle_voidage_axial_length_m >= 0.0) || !std::isfinite(particle_voidage_axial_length_m))
    return bad("particle_voidage_axial_length_m", particle_voidage_axial_length_m,
               "must be finite and >= 0 (0: the kernel's half-width)");
  if (particle_voidage_axial_length_m > 0.0 && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_axial_length_m", particle_voidage_axial_length_m,
               "is the Laguerre estimate's axial half-width: needs particle_voidage_volume voronoi");
  if (!(particle_voidage_ends_m >= 0.0) || !std::isfinite(particle_voidage_ends_m))
    return bad("particle_voidage_ends_m", particle_voidage_ends_m, "must be finite and >= 0 (0: off)");
  if (particle_voidage_ends_m > 0.0 && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_ends_m", particle_voidage_ends_m,
               "keeps the Laguerre estimate's end layers apart: needs particle_voidage_volume voronoi");
  if (particle_voidage_cell_top != "centre" && particle_voidage_cell_top != "own")
    return bad_name("particle_voidage_cell_top", particle_voidage_cell_top, "must be centre or own");
  if (particle_voidage_cell_top != "centre" && particle_voidage_volume != "voronoi")
    return bad_name("particle_voidage_cell_top", particle_voidage_cell_top,
                    "bounds the Laguerre cells' top: needs particle_voidage_volume voronoi");
  if (particle_voidage_length_m > 0.0 && particle_voidage != "centred" && !(wall_drag && wall_drag_at == "particle"))
    return bad("particle_voidage_length_m", particle_voidage_length_m,
               "is the particle kernel's half-width: needs particle_voidage centred or the wall drag at the particles");
  if (kernel_reflect_side_wall && mapping != MappingMethod::kKernel)
    return bad_name("kernel_reflect_side_wall", "true", "the side-wall image is the kernel mapping's: needs mapping kernel");
  if (!(min_fluid_fraction > 0.0 && min_fluid_fraction < 1.0))
    return bad("min_fluid_fraction", min_fluid_fraction, "must be in (0, 1)");
  if (!(steady_tolerance > 0.0)) return bad("steady_tolerance", steady_tolerance, "must be > 0");
  if (max_gas_steps < 1) return bad("max_gas_steps", max_gas_steps, "must be >= 1");
  try {
    (void)MakeDragLaw(drag_law);
  } catch (const std::invalid_argument& e) {
    if (error) *error = std::string("drag_law: ") + e.what();
    return false;
  }
  if (!CheckOption(kTurbulenceModels, "turbulence_model", turbulence_model, "", ":", false, error)) return false;
  if (error) error->clear();
  return true;
}

// The options checked at every requested velocity (before the pour, so a bad
// input costs nothing); o.superficial_velocity_m_s is left at the last one.
static void ValidateAtEachVelocity(FixedBedOptions& o, const std::vector<double>& velocities) {
  if (velocities.empty()) throw std::invalid_argument("fixed bed: no superficial velocity given");
  std::string err;
  for (double u : velocities) {
    o.superficial_velocity_m_s = u;
    if (!o.IsValid(&err)) throw std::invalid_argument(err);
  }
}

FixedBedResult RunFixedBed(const FixedBedOptions& o) { return RunFixedBed(o, {o.superficial_velocity_m_s}).front(); }

std::vector<FixedBedResult> RunFixedBed(const FixedBedOptions& options, const std::vector<double>& velocities) {
  FixedBedOptions o = options;
  ValidateAtEachVelocity(o, velocities);
  PackedFixedBed bed = PackFixedBed(o);
  return SolveFixedBed(bed, o, velocities);
}

PackedFixedBed PackFixedBed(const FixedBedOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  const double d = o.particle_diameter_m, radius = 0.5 * o.column_diameter_m;
  const double area = std::numbers::pi * radius * radius;
  const double vp = std::numbers::pi * d * d * d / 6.0;
  PackedFixedBed bed;
  bed.column_diameter_m = o.column_diameter_m;
  bed.particle_diameter_m = d;
  // Pour onto a floor at z = 0 (a DEM wall only: the gas passes it).
  const double floor = 0.0;
  PackingOptions po;
  po.column_diameter_m = o.column_diameter_m;
  po.floor_height_m = floor;
  po.particle_count = std::max(1, static_cast<int>(std::lround((1.0 - 0.40) * area * o.bed_height_m / vp)));
  po.particle_diameter_m = d;
  po.particle_density_kg_m3 = o.particle_density_kg_m3;
  po.seed = o.seed;
  const auto t0 = Clock::now();
  // The DEM wall is the gas vessel's cylinder (same radius, made by
  // MakeRevolutionWall), long enough for the pour lattice.
  bed.system = PackCylinderBed(RevolutionProfile::Cylinder(radius, floor, 1.0), po, &bed.packing);
  bed.pack_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  for (auto& f : bed.system->particles().frozen) f = 1;
  for (auto& v : bed.system->particles().velocity_m_s) v.setZero();
  bed.voidage = MeasureBedVoidage(bed.system->particles(), radius, floor);
  return bed;
}

namespace {
// Gas grid of the fixed bed: cubic cells of dx (default 3 d), the floor on a
// cell face, 2 layers of plenum below it (the inlet is the grid bottom) and
// 3 above the highest particle. Kernel mapping: the smoothed bed reaches L
// above its top; the grid and the upper section move up by whole layers
// (`extra`) to stay clear of it.
struct FixedBedLayout {
  double dx;
  int n_bed;  // cell layers the bed spans
  bool kernel;
  double kernel_l;
  int extra;
};

constexpr double kFixedBedFloor_m = 0.0;  // the pour's floor (a DEM wall only: the gas passes it)

FixedBedLayout MakeFixedBedLayout(const FixedBedOptions& o, const BedVoidage& bv) {
  const double d = o.particle_diameter_m;
  FixedBedLayout l;
  l.dx = o.cell_size_m > 0.0 ? o.cell_size_m : 3.0 * d;
  l.n_bed = static_cast<int>(std::ceil(bv.bed_height_m / l.dx));
  l.kernel = o.mapping == MappingMethod::kKernel;
  l.kernel_l = l.kernel ? (o.kernel_length_m > 0.0 ? o.kernel_length_m : 2.0 * d) : 0.0;
  l.extra = l.kernel ? static_cast<int>(std::ceil(l.kernel_l / l.dx)) : 0;
  return l;
}

FlowSolver MakeFixedBedSolver(const PackedFixedBed& bed, const FixedBedOptions& o, const FixedBedLayout& l,
                              double inlet_velocity_m_s, FixedBedResult& res) {
  const double area = std::numbers::pi * 0.25 * o.column_diameter_m * o.column_diameter_m;
  Grid grid = CylinderBedGrid(o.column_diameter_m, kFixedBedFloor_m, bed.packing.bed_top_m + (3.0 + l.extra) * l.dx,
                              l.dx);
  SolverOptions so;
  so.density_kg_m3 = o.gas_density_kg_m3;
  so.viscosity_pa_s = o.gas_viscosity_pa_s;
  so.inlet_velocity_m_s = inlet_velocity_m_s;
  so.cfl = 0.5;
  so.turbulence_model = o.turbulence_model;
  so.cut_faces = o.cut_faces;
  so.face_drag = o.face_drag;
  FlowSolver solver(std::move(grid), so);
  const int k_mid = 2 + std::max(0, l.n_bed / 2);  // a z-face layer inside the bed
  res.open_area_fraction = solver.OpenFlowAreaZ_m2(std::min(k_mid, solver.grid().nz())) / area;
  return solver;
}

// Sections: the middle of the plenum's upper layer and one layer above the
// bed's top (drag of the divided mapping stays within the bed's layers).
CouplingOptions FixedBedCouplingOptions(const FixedBedOptions& o, const FixedBedLayout& l, FixedBedResult& res) {
  CouplingOptions co;
  co.drag_law = o.drag_law;
  co.drag_evaluation = o.drag_evaluation;
  co.wall_drag = o.wall_drag;
  co.particle_voidage = o.particle_voidage;
  co.particle_voidage_length_m = o.particle_voidage_length_m;
  co.particle_voidage_floor_m = kFixedBedFloor_m;
  co.particle_voidage_top_cut = o.particle_voidage_top_cut;
  co.particle_voidage_volume = o.particle_voidage_volume;
  co.wall_drag_at = o.wall_drag_at;
  co.wall_drag_voidage = o.wall_drag_voidage;
  co.particle_voidage_axial_length_m = o.particle_voidage_axial_length_m;
  co.particle_voidage_ends_m = o.particle_voidage_ends_m;
  co.particle_voidage_cell_top = o.particle_voidage_cell_top;
  co.mapping.method = o.mapping;
  co.mapping.min_fluid_fraction = o.min_fluid_fraction;
  co.mapping.kernel_reflect_side_wall = o.kernel_reflect_side_wall;
  if (l.kernel) {
    co.mapping.kernel_length_m = l.kernel_l;
    co.mapping.kernel_reflect_below_m = kFixedBedFloor_m;
  }
  res.section_low_m = kFixedBedFloor_m - 0.5 * l.dx;
  res.section_high_m = kFixedBedFloor_m + (l.n_bed + 1.5 + l.extra) * l.dx;
  co.drop_low_m = res.section_low_m;
  co.drop_high_m = res.section_high_m;
  return co;
}

// The steady gas flow through the frozen bed at inlet velocity u, and its
// pressure drop against the correlations.
FixedBedResult SolveAtVelocity(CfdDemCoupling& coupling, const FixedBedOptions& o, const BedVoidage& bv,
                               const FixedBedResult& common, double u) {
  const double d = o.particle_diameter_m;
  FixedBedResult r = common;
  coupling.solver().set_inlet_velocity(u);
  const auto t0 = Clock::now();
  const SteadyReport st = coupling.SolveGasWithParticlesFixed(o.steady_tolerance, o.max_gas_steps);
  r.gas_time_s = std::chrono::duration<double>(Clock::now() - t0).count();
  r.converged = st.converged;
  r.gas_steps = st.steps;
  r.clamped_cells = coupling.map().clamped_cells();
  r.mapped_solid_volume_relative_error =
      std::abs(coupling.map().MappedSolidVolume_m3() - coupling.map().particle_volume_m3()) /
      coupling.map().particle_volume_m3();
  r.pressure_drop_pa = coupling.FrictionalPressureDrop(r.section_low_m, r.section_high_m);
  r.ergun_pa =
      ErgunPressureGradient_pa_m(bv.voidage, d, o.gas_density_kg_m3, o.gas_viscosity_pa_s, u) * bv.bed_height_m;
  r.wall_factor =
      EisfeldSchnitzleinWallFactor(bv.voidage, d, o.column_diameter_m, o.gas_density_kg_m3, o.gas_viscosity_pa_s, u);
  r.ergun_wall_corrected_pa = r.ergun_pa * r.wall_factor;
  r.eisfeld_schnitzlein_pa = EisfeldSchnitzleinPressureGradient_pa_m(bv.voidage, d, o.column_diameter_m,
                                                                     o.gas_density_kg_m3, o.gas_viscosity_pa_s, u) *
                             bv.bed_height_m;
  r.ergun_axial_pa =
      AxialProfileErgun_pa(bv.axial, d, o.column_diameter_m, o.gas_density_kg_m3, o.gas_viscosity_pa_s, u, false);
  r.ergun_axial_wall_corrected_pa =
      AxialProfileErgun_pa(bv.axial, d, o.column_diameter_m, o.gas_density_kg_m3, o.gas_viscosity_pa_s, u, true);
  r.particle_reynolds_number = o.gas_density_kg_m3 * u * d / o.gas_viscosity_pa_s;
  return r;
}
}  // namespace

std::vector<FixedBedResult> SolveFixedBed(PackedFixedBed& bed, const FixedBedOptions& options,
                                          const std::vector<double>& velocities) {
  FixedBedOptions o = options;
  ValidateAtEachVelocity(o, velocities);
  if (!bed.system || bed.column_diameter_m != o.column_diameter_m || bed.particle_diameter_m != o.particle_diameter_m)
    throw std::invalid_argument("fixed bed: the packing's column or particle diameter differs from the options'");
  FixedBedResult res;
  res.drag_law = o.drag_law;
  res.pack_time_s = bed.pack_time_s;
  dem::DemSystem* sys = bed.system.get();
  res.particle_count = static_cast<int>(sys->particles().size());
  const BedVoidage& bv = bed.voidage;
  res.bed_voidage = bv.voidage;
  res.axial_voidage = bv.axial;
  res.bed_height_m = bv.bed_height_m;
  const FixedBedLayout layout = MakeFixedBedLayout(o, bv);
  res.cell_size_m = layout.dx;
  res.cells_across = static_cast<int>(o.column_diameter_m / layout.dx);
  res.kernel_length_m = layout.kernel_l;
  // The coupling's rule (CouplingOptions::particle_voidage_length_m; 0: 2 x
  // the largest diameter, here the one diameter).
  if (o.particle_voidage == "centred" || (o.wall_drag && o.wall_drag_at == "particle"))
    res.particle_voidage_length_m =
        o.particle_voidage_length_m > 0.0 ? o.particle_voidage_length_m : 2.0 * o.particle_diameter_m;
  FlowSolver solver = MakeFixedBedSolver(bed, o, layout, velocities.front(), res);
  const CouplingOptions co = FixedBedCouplingOptions(o, layout, res);
  CfdDemCoupling coupling(std::move(solver), *sys, co);
  res.turbulence_model = std::string(coupling.turbulence_model());
  std::unique_ptr<FieldWriter> writer;
  if (!o.fields_prefix.empty()) writer = std::make_unique<FieldWriter>(o.fields_prefix);
  std::vector<FixedBedResult> out;
  for (double u : velocities) {
    FixedBedResult r = SolveAtVelocity(coupling, o, bv, res, u);
    if (writer) writer->Write(coupling.solver());
    out.push_back(r);
  }
  return out;
}

}  // namespace demcal::cfd
