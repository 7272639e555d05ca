// The reduced spouted-bed vessel of the coupled tests (test_spout_onset.cpp,
// test_spout_holds_bed.cpp): the reference vessel with its cone cut at
// cone_top_z_m and a column of the cone's top radius up to top_z_m (z above
// the screen).
#pragma once

#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

namespace demcal::calib::testing {

inline SpoutedBedGeometry Truncated(SpoutedBedGeometry g, double cone_top_z_m, double top_z_m) {
  const double r_top = g.RadiusAt_m(cone_top_z_m);
  std::vector<double> z, r;
  for (std::size_t i = 0; i < g.z_m.size() && g.z_m[i] < cone_top_z_m - 1e-9; ++i) {
    z.push_back(g.z_m[i]);
    r.push_back(g.r_m[i]);
  }
  z.insert(z.end(), {cone_top_z_m, top_z_m});
  r.insert(r.end(), {r_top, r_top});
  g.z_m = z;
  g.r_m = r;
  g.cone_top_z_m = cone_top_z_m;
  g.top_z_m = top_z_m;
  g.column_radius_m = r_top;
  g.name += "_truncated_for_test";
  return g;
}

// The reduced 200 g bed of those tests: the vessel above cut at a 9 cm cone
// with a 7 cm column, the measured set, 4,106 parcels of 1.5 d (the
// reference count / 1.5^3), cells of 3 d, 8 DEM steps per fluid step, no
// fields, output into `dir` (emptied). FillReducedBed pours and settles it
// (dir/bed.h5) and points o.bed_checkpoint at it.
struct ReducedBed {
  ParameterSet set;
  SpoutedBedGeometry geo;
  SpoutRunOptions o;
};

inline ReducedBed MakeReducedBed(const std::string& dir) {
  const std::string root = DEMCAL_SOURCE_DIR;
  ReducedBed b{LoadParameterSet(root + "/experiments_data/parameter_sets/measured.toml"),
               Truncated(LoadSpoutedBedGeometry(root + "/experiments_data/spouted_bed/geometry.toml"), 0.09, 0.16),
               SpoutRunOptions{}};
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  b.o.load_g = 200;
  b.o.coarse_grain_ratio = 1.5;
  b.o.cell_size_m = 3.0 * b.set.particle.diameter_m;
  b.o.coupling_interval = 8;
  b.o.write_fields = false;
  b.o.out_dir = dir;
  return b;
}

inline FillResult FillReducedBed(ReducedBed& b) {
  FillOptions f;
  f.time_step_s = 1e-5 * b.o.coarse_grain_ratio;
  f.particle_diameter_m = b.set.particle.diameter_m * b.o.coarse_grain_ratio;
  f.checkpoint_path = b.o.out_dir + "/bed.h5";
  const int n = static_cast<int>(std::lround(ReferenceParticleCount(200) / std::pow(b.o.coarse_grain_ratio, 3)));
  const FillResult bed = FillSpoutedBed(b.set, b.geo, n, f);
  b.o.bed_checkpoint = f.checkpoint_path;
  return bed;
}

}  // namespace demcal::calib::testing
