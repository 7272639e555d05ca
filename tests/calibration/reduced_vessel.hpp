// The reduced spouted-bed vessel of the coupled tests (test_spout_onset.cpp,
// test_spout_holds_bed.cpp): the reference vessel with its cone cut at
// cone_top_z_m and a column of the cone's top radius up to top_z_m (z above
// the screen).
#pragma once

#include <vector>

#include "demcal/calib/spouted_bed_geometry.hpp"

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

}  // namespace demcal::calib::testing
