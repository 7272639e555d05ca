// The gas side both spouted-bed drivers (the CFD-DEM run and the vessel GCI)
// set up the same way: the vessel's grid and the solver options that come
// from their option structs under the same field names.
#pragma once
#include <utility>
#include <vector>

#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/solver.hpp"

namespace demcal::calib {

// Cells of side dx covering the vessel's (z, r) profile, revolved about z.
inline cfd::Grid VesselGrid(const SpoutedBedGeometry& g, double dx) {
  std::vector<std::pair<double, double>> zr;
  for (std::size_t i = 0; i < g.z_m.size(); ++i) zr.emplace_back(g.z_m[i], g.r_m[i]);
  return cfd::Grid::Covering(cfd::RevolutionProfile(zr), dx, 1);
}

// The gas properties, pressure solve and turbulence model of a driver's
// options (SpoutRunOptions, VesselGciOptions); the rest of SolverOptions is
// the caller's.
template <class DriverOptions>
cfd::SolverOptions GasSolverOptions(const DriverOptions& o) {
  cfd::SolverOptions so;
  so.density_kg_m3 = o.gas_density_kg_m3;
  so.viscosity_pa_s = o.gas_viscosity_pa_s;
  so.pressure_tolerance = o.pressure_tolerance;
  so.pressure_solver = o.pressure_solver;
  so.turbulence_model = o.turbulence_model;
  so.report_divergence = false;  // nothing in the spout or GCI runs reads it; tests/cfd check the projection
  return so;
}

// Issue 13 point 1's packed-bed path (docs/cfd.md "Packed-bed drag"): open
// cut faces with series face drag in the gas; a kernel void-fraction mapping
// and a particle-centred voidage of half-width 2 d (independent of the cell),
// reflected at the bed floor and the side wall; the drag summed as the
// particles' resistances; the wall's surface drag at the particles. No free
// parameter: the 2 d is the one the fixed-bed study fixed. Used by the frozen-
// bed GCI and by the spout run (SpoutRunOptions::packed_bed_path), so that
// both run the same path: its gas part and its coupling part.
inline void ApplyPackedBedPathGas(cfd::SolverOptions* so) {
  so->cut_faces = "open";
  so->face_drag = "series";
}
// d: the simulated particle (parcel) diameter.
inline void ApplyPackedBedPathCoupling(const SpoutedBedGeometry& geo, double d, cfd::CouplingOptions* co) {
  co->mapping.method = cfd::MappingMethod::kKernel;
  co->mapping.kernel_length_m = 2.0 * d;
  co->mapping.kernel_reflect_below_m = geo.bed_bottom_z_m;
  co->mapping.kernel_reflect_side_wall = true;
  co->drag_evaluation = "resistance";
  co->wall_drag = true;
  co->wall_drag_at = "particle";
  co->particle_voidage = "centred";
  co->particle_voidage_length_m = 2.0 * d;
  co->particle_voidage_floor_m = geo.bed_bottom_z_m;
}

}  // namespace demcal::calib
