#include "demcal/calib/spouted_bed_fill.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>

#include "demcal/dem/durable_file.hpp"
#include "demcal/dem/io.hpp"
#include "demcal/dem/progress.hpp"

namespace demcal::calib {
namespace {
using dem::kPi;

// Volume of a sphere (centre zc, radius R) below the plane z = x.
double SphereBelow(double zc, double R, double x) {
  const double u = std::clamp(x - (zc - R), 0.0, 2 * R);
  return kPi * u * u * (3 * R - u) / 3.0;
}
}  // namespace

DemScene MakeSpoutedBedScene(const ParameterSet& set, const SpoutedBedGeometry& g, int n, const FillOptions& o) {
  if (n <= 0) throw std::invalid_argument("MakeSpoutedBedScene: n_particles must be > 0");
  DemSceneOptions so;
  so.time_step_s = o.time_step_s;
  so.particle_diameter_m = o.particle_diameter_m;
  so.particle_density_kg_m3 = o.particle_density_kg_m3;
  so.skin_m = o.skin_m;
  so.gravity_m_s2 = dem::Vec3(0, 0, -kSpoutedBedGravity_m_s2);
  DemScene s = MakeDemScene(set, so);
  s.system->AddWall(MakeVesselWall(g, s.wall_material));
  s.system->AddWall(MakeRetentionScreen(g, s.wall_material));
  const double r = s.particle_radius_m, d = 2 * r, p = o.lattice_pitch_factor * d;
  if (p - d <= 2 * std::sqrt(3.0) * o.jitter_fraction * d)
    throw std::invalid_argument("MakeSpoutedBedScene: lattice pitch too small for the jitter (initial overlaps)");
  std::mt19937 rng(o.seed);
  std::uniform_real_distribution<double> jit(-o.jitter_fraction * d, o.jitter_fraction * d);
  int placed = 0;
  for (int layer = 0; placed < n; ++layer) {
    const double z = g.bed_bottom_z_m + r + 0.25 * d + layer * p;
    const double rmax = std::min(g.RadiusAt_m(z - r), g.RadiusAt_m(z + r)) - r - 0.25 * d;
    if (layer > 100000) throw std::runtime_error("MakeSpoutedBedScene: the vessel cannot hold the particles");
    if (rmax <= 0) continue;
    const int m = static_cast<int>(rmax / p);
    std::vector<dem::Vec3> sites;
    for (int i = -m; i <= m; ++i)
      for (int j = -m; j <= m; ++j) {
        const double x = i * p, y = j * p;
        if (x * x + y * y <= rmax * rmax) sites.emplace_back(x, y, z);
      }
    if (placed + static_cast<int>(sites.size()) > n) std::shuffle(sites.begin(), sites.end(), rng);
    for (const dem::Vec3& site : sites) {
      if (placed >= n) break;
      s.system->particles().AddSphere(site + dem::Vec3(jit(rng), jit(rng), jit(rng)), r, s.particle_density_kg_m3,
                                      s.particle_material);
      ++placed;
    }
  }
  s.system->Setup();
  return s;
}

namespace {

// Solid fraction of the bed in layers of dz above the screen (sphere volumes
// cut exactly at the layer planes), raw and smoothed over three layers.
struct LayerProfile {
  double dz = 0, top = 0;      // layer height; highest particle top above the screen
  std::vector<double> phi, sm;  // raw, 3-layer running mean
};

LayerProfile SolidFractionLayers(const dem::ParticleArrays& P, const SpoutedBedGeometry& g, double d) {
  const double z0 = g.bed_bottom_z_m;
  LayerProfile L;
  for (std::size_t i = 0; i < P.size(); ++i) L.top = std::max(L.top, P.position_m[i].z() + P.radius_m[i] - z0);
  const double dz = d / 4;
  L.dz = dz;
  const int nb = static_cast<int>(std::ceil((L.top + d) / dz)) + 1;
  std::vector<double> vs(nb, 0.0);
  L.phi.assign(nb, 0.0);
  for (std::size_t i = 0; i < P.size(); ++i) {
    const double zc = P.position_m[i].z() - z0, R = P.radius_m[i];
    const int b0 = std::max(0, static_cast<int>(std::floor((zc - R) / dz)));
    const int b1 = std::min(nb - 1, static_cast<int>(std::floor((zc + R) / dz)));
    for (int b = b0; b <= b1; ++b) vs[b] += SphereBelow(zc, R, (b + 1) * dz) - SphereBelow(zc, R, b * dz);
  }
  for (int b = 0; b < nb; ++b) {
    const double vv = g.VolumeAboveScreen_m3((b + 1) * dz) - g.VolumeAboveScreen_m3(b * dz);
    L.phi[b] = vs[b] / vv;
  }
  L.sm.resize(nb);
  for (int b = 0; b < nb; ++b) {
    double s = 0;
    int c = 0;
    for (int k = std::max(0, b - 1); k <= std::min(nb - 1, b + 1); ++k) s += L.phi[k], ++c;
    L.sm[b] = s / c;
  }
  return L;
}

// Bed height: where the smoothed profile falls below half the bulk solid
// fraction (the mean of the raw layers from 2 d to 3 d below the surface,
// iterated 3 times from a first guess of half the top). Sets *bulk.
double BedHeightFromLayers(const LayerProfile& L, double d, double* bulk) {
  const int nb = static_cast<int>(L.phi.size());
  const double dz = L.dz, top = L.top;
  auto mean_phi = [&](double lo, double hi) {
    double s = 0;
    int c = 0;
    for (int b = 0; b < nb; ++b) {
      const double zc = (b + 0.5) * dz;
      if (zc >= lo && zc <= hi) s += L.phi[b], ++c;
    }
    return c ? s / c : 0.0;
  };
  auto crossing = [&](double half) {
    const int start = static_cast<int>(2 * d / dz);
    for (int b = std::max(start, 1); b < nb; ++b)
      if (L.sm[b] < half) {
        const double za = (b - 0.5) * dz, zb = (b + 0.5) * dz;
        const double t = (L.sm[b - 1] - half) / std::max(L.sm[b - 1] - L.sm[b], 1e-30);
        return za + std::clamp(t, 0.0, 1.0) * (zb - za);
      }
    return top;
  };
  double phib = mean_phi(2 * d, 0.5 * top), h = crossing(0.5 * phib);
  for (int it = 0; it < 3; ++it) {
    if (h - 3 * d > 3 * d) phib = mean_phi(2 * d, h - 3 * d);
    h = crossing(0.5 * phib);
  }
  *bulk = phib;
  return h;
}

// Core voidage: r < R(z) - 2 d, 2 d < z < h - 2 d (sphere volumes counted by
// centre; the region's volume by a 200-slice midpoint sum). 0 when the bed
// is too low to have a core.
double CoreVoidage(const dem::ParticleArrays& P, const SpoutedBedGeometry& g, double d, double h) {
  const double z0 = g.bed_bottom_z_m;
  const double clo = 2 * d, chi = h - 2 * d;
  if (!(chi > clo)) return 0.0;
  double vcore = 0;
  for (std::size_t i = 0; i < P.size(); ++i) {
    const dem::Vec3& x = P.position_m[i];
    const double zc = x.z() - z0;
    if (zc > clo && zc < chi && std::hypot(x.x(), x.y()) < g.RadiusAt_m(x.z()) - 2 * d)
      vcore += dem::SphereVolume_m3(P.radius_m[i]);
  }
  double vreg = 0;
  const int ns = 200;
  for (int k = 0; k < ns; ++k) {
    const double zz = clo + (k + 0.5) * (chi - clo) / ns;
    const double rr = std::max(0.0, g.RadiusAt_m(z0 + zz) - 2 * d);
    vreg += kPi * rr * rr * (chi - clo) / ns;
  }
  return vreg > 0 ? 1.0 - vcore / vreg : 0.0;
}

// Axis top: particles within one cone-bottom radius of the axis that have
// no other particle centre above them within one diameter horizontally.
double AxisTop(const dem::ParticleArrays& P, const SpoutedBedGeometry& g, double d, double h) {
  const double z0 = g.bed_bottom_z_m;
  std::vector<std::size_t> ax;
  for (std::size_t i = 0; i < P.size(); ++i)
    if (std::hypot(P.position_m[i].x(), P.position_m[i].y()) < g.cone_bottom_radius_m &&
        P.position_m[i].z() - z0 > h - 4 * d)
      ax.push_back(i);
  double st = 0;
  int ct = 0;
  for (std::size_t a : ax) {
    bool exposed = true;
    const dem::Vec3& xa = P.position_m[a];
    for (std::size_t i = 0; i < P.size() && exposed; ++i) {
      if (i == a) continue;
      const dem::Vec3& xi = P.position_m[i];
      if (xi.z() > xa.z() && std::hypot(xi.x() - xa.x(), xi.y() - xa.y()) < d) exposed = false;
    }
    if (exposed) st += xa.z() - z0 + P.radius_m[a], ++ct;
  }
  return ct ? st / ct : 0.0;
}

}  // namespace

BedMeasurement MeasureBed(const dem::DemSystem& sys, const SpoutedBedGeometry& g) {
  const auto& P = sys.particles();
  BedMeasurement m;
  if (P.size() == 0) return m;
  const double d = 2 * P.MaxRadius_m();
  const LayerProfile layers = SolidFractionLayers(P, g, d);
  const double h = BedHeightFromLayers(layers, d, &m.bulk_solid_fraction);
  m.height_m = h;
  double vsol = 0;
  for (std::size_t i = 0; i < P.size(); ++i) vsol += dem::SphereVolume_m3(P.radius_m[i]);
  m.voidage = 1.0 - vsol / g.VolumeAboveScreen_m3(h);
  m.core_voidage = CoreVoidage(P, g, d, h);
  m.axis_top_m = AxisTop(P, g, d, h);
  return m;
}

FillResult FillSpoutedBed(const ParameterSet& set, const SpoutedBedGeometry& g, int n, const FillOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  DemScene s = MakeSpoutedBedScene(set, g, n, o);
  dem::DemSystem& sys = *s.system;
  FillResult res;
  res.n_particles = n;
  res.particle_diameter_m = 2 * s.particle_radius_m;
  for (std::size_t i = 0; i < sys.particles().size(); ++i) {
    res.solid_volume_m3 += dem::SphereVolume_m3(sys.particles().radius_m[i]);
    res.solid_mass_kg += sys.particles().mass_kg[i];
    res.lattice_top_m = std::max(res.lattice_top_m, sys.particles().position_m[i].z() - g.bed_bottom_z_m);
  }
  res.predicted_height_m = g.StaticBedHeight_m(res.solid_volume_m3, g.bed_voidage);
  const double m1 = sys.particles().mass_kg[0];
  const double ke_thr = o.ke_per_particle_factor * m1 * kSpoutedBedGravity_m_s2 * res.particle_diameter_m;
  const long check_steps = std::max(1L, std::lround(o.check_interval_s / o.time_step_s));
  const long max_steps = std::lround(o.max_time_s / o.time_step_s);
  if (o.resume && !o.partial_checkpoint_path.empty() && std::filesystem::exists(o.partial_checkpoint_path)) {
    dem::ReadCheckpoint(sys, o.partial_checkpoint_path);
    res.resumed = true;
    if (o.log) {
      char buf[300];
      std::snprintf(buf, sizeof buf, "resumed from %s at t = %.4f s", o.partial_checkpoint_path.c_str(), sys.time_s());
      o.log(buf);
    }
  }
  // Progress against the longest fill allowed (it usually settles well before).
  dem::Progress progress("fill", o.max_time_s, "s simulated (at most)");
  while (sys.step_count() < max_steps) {
    sys.Run(check_steps);
    progress.Set(sys.time_s());
    res.ke_per_particle_j = sys.KineticEnergy_j() / n;
    res.max_speed_m_s = sys.MaxSpeed_m_s();
    if (o.log) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "t = %.3f s  KE/particle = %.3e J (limit %.1e)  max speed = %.4f m/s", sys.time_s(),
                    res.ke_per_particle_j, ke_thr, res.max_speed_m_s);
      o.log(buf);
    }
    if (sys.time_s() >= o.min_time_s - 1e-12 && res.ke_per_particle_j < ke_thr && res.max_speed_m_s < o.max_speed_m_s) {
      res.settled = true;
      break;
    }
    if (o.stop_on_request && dem::StopRequested()) {
      res.interrupted = true;
      break;
    }
  }
  res.settle_time_s = sys.time_s();
  res.steps = sys.step_count();
  const BedMeasurement bm = MeasureBed(sys, g);
  res.bed_height_m = bm.height_m;
  res.bed_height_axis_top_m = bm.axis_top_m;
  res.bed_voidage = bm.voidage;
  res.core_voidage = bm.core_voidage;
  res.bulk_solid_fraction = bm.bulk_solid_fraction;
  if (res.interrupted) {
    if (!o.partial_checkpoint_path.empty()) dem::WriteCheckpoint(sys, o.partial_checkpoint_path);
    res.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return res;
  }
  if (!o.checkpoint_path.empty()) dem::WriteCheckpoint(sys, o.checkpoint_path);
  if (!o.snapshot_prefix.empty()) {
    dem::SnapshotWriter w(o.snapshot_prefix, ParameterSetAttributes(set));
    w.Write(sys);
  }
  res.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  res.ms_per_step = res.steps ? 1e3 * res.wall_time_s / res.steps : 0;
  return res;
}

std::string FillResultJson(const FillResult& r) {
  char buf[1400];
  std::snprintf(buf, sizeof buf,
                "{\"n_particles\": %d, \"particle_diameter_m\": %.6g, \"solid_volume_m3\": %.6g, \"solid_mass_kg\": %.6g, "
                "\"bed_height_m\": %.5f, \"bed_height_axis_top_m\": %.5f, \"bed_voidage\": %.4f, \"core_voidage\": %.4f, "
                "\"bulk_solid_fraction\": %.4f, \"predicted_height_m\": %.5f, \"settled\": %s, \"settle_time_s\": %.3f, "
                "\"steps\": %ld, \"ke_per_particle_j\": %.3e, \"max_speed_m_s\": %.4f, \"wall_time_s\": %.1f, "
                "\"ms_per_step\": %.3f, \"lattice_top_m\": %.4f}",
                r.n_particles, r.particle_diameter_m, r.solid_volume_m3, r.solid_mass_kg, r.bed_height_m,
                r.bed_height_axis_top_m, r.bed_voidage, r.core_voidage, r.bulk_solid_fraction, r.predicted_height_m,
                r.settled ? "true" : "false", r.settle_time_s, r.steps, r.ke_per_particle_j, r.max_speed_m_s,
                r.wall_time_s, r.ms_per_step, r.lattice_top_m);
  return buf;
}

}  // namespace demcal::calib
