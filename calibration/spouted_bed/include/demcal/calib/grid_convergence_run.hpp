// `demcal gci`: grid convergence of the spouted-bed vessel's gas flow on
// three grids (Celik et al. 2008, J. Fluids Eng. 130, 078001; the arithmetic
// is cfd::CelikGci). The reference paper chose its mesh the same way: three
// meshes, single-phase air at 18 m/s, the inlet pressure as the response.
//
// Each grid: the vessel profile of the geometry file on cubic cells of
// cell_size_m (cfd::Grid::covering, one margin cell), single-phase gas at
// the given superficial inlet velocity from rest, stepped at the solver's
// stable time step (held fixed unless the limit moves by more than 1.5x) for
// simulated_time_s; the response is the time mean over the last
// average_time_s of the inlet pressure: the section-average pressure at
// probe_height_above_inlet_m above the Venturi entrance, relative to the
// outlet, less the gas's own hydrostatic head (Pa). Its standard error is
// from 10 block means of the window; `drift_pa` is the mean of the window's
// second half minus its first half (a response still developing shows it).
// The representative cell size h of Celik's Eq. 1 is taken as the cell edge
// (cubic cells; cut cells ignored).
//
// Grid pick: the coarsest grid whose response lies within pick_tolerance of
// the extrapolated value (|phi_i - phi_ext| / |phi_ext|), provided the
// convergence is monotonic; otherwise the finest grid, with the reason.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/cfd/grid_convergence.hpp"

namespace demcal::calib {

struct VesselGciOptions {
  // Three cell sizes (any order) [m]; default 3 d = 8.79 mm (the spouted-bed
  // grid) and two refinements by 1.3 (Celik's minimum ratio).
  std::vector<double> cell_sizes_m = {8.79e-3, 8.79e-3 / 1.3, 8.79e-3 / 1.69};
  double inlet_velocity_m_s = 18.0;
  double simulated_time_s = 0.1;
  double average_time_s = 0.05;
  double probe_height_above_inlet_m = 0.01;
  double gas_density_kg_m3 = 1.205;      // air, 20 C (the reference case's)
  double gas_viscosity_pa_s = 1.81e-5;
  std::string pressure_solver = "amg_cg";
  std::string turbulence_model = "laminar";
  std::string cut_faces = "closed";  // cfd::SolverOptions::cut_faces: closed (default) | open (FAVOR-style; docs/cfd.md)
  double pressure_tolerance = 1e-6;
  double pick_tolerance = 0.05;
  // The frozen bed (the second case of issue 13 point 2: "single phase, then
  // the frozen 400 g bed"). When bed_checkpoint is set, the static bed of
  // that checkpoint (`demcal fill` or a spout run's bed_checkpoint.h5:
  // bed_particles particles of bed_set) sits fixed in the gas on every grid:
  // mapped once with `mapping`, its drag (`drag_law`) re-evaluated from the
  // slip at every step (cfd::CfdDemCoupling::StepGasWithParticlesFixed), the
  // particles never moved. The response is the same inlet pressure, now the
  // Venturi's and the bed's drop together. The spouted-bed run's choices
  // (closed cut faces, trilinear mapping, Gidaspow, the mapping ignoring the
  // particles above the gas outlet) are the defaults, so that the grid is
  // judged with the model it is picked for.
  std::string bed_checkpoint;
  std::optional<ParameterSet> bed_set;
  int bed_particles = 0;
  double bed_coarse_grain_ratio = 1.0;  // parcels of this many diameters (the quick and test beds; drag scaled as in spout)
  std::string drag_law = "gidaspow";
  std::string mapping = "trilinear";
  // The packed-bed path of issue 13 point 1 (docs/cfd.md "Session 10"; the
  // fixed-bed command's footer) instead of the run's defaults: open cut
  // faces, series face drag, the kernel mapping of half-width 2 d with the
  // screen's and the side wall's images, the particle-centred voidage of
  // half-width 2 d above the screen in the resistance sum, the wall drag at
  // the particles. Every length in particle diameters, none in cells.
  bool packed_bed_path = false;
  std::function<void(const std::string&)> log;  // progress lines (optional)
  // Called after each grid with the runs so far (partial JSON output).
  std::function<void(const nlohmann::json&)> on_grid_done;
};

struct VesselGridRun {
  double cell_size_m = 0;
  int nx = 0, ny = 0, nz = 0;
  long open_cells = 0;
  long steps = 0;
  double time_step_s = 0;      // last
  double inlet_pressure_pa = 0;  // time mean over the window
  double standard_error_pa = 0;  // from 10 block means
  double drift_pa = 0;           // second half mean - first half mean
  double wall_time_s = 0;
  // Open z-face area over the exact circle pi r(z)^2 at the z-face layer of
  // the narrowest section (the Venturi throat), and that layer's radius.
  double throat_open_fraction = 0;
  double throat_radius_m = 0;
  // The second response: the spout run's dp (frictional drop from the bed's
  // pressure section, the screen, to the top cell layer): through the frozen
  // bed, the bed's drop without the Venturi's; single phase, the empty
  // vessel's. Time mean, block standard error, drift as above.
  double section_drop_pa = 0, section_drop_standard_error_pa = 0, section_drop_drift_pa = 0;
};

struct VesselGciResult {
  VesselGciOptions options;
  std::vector<VesselGridRun> runs;  // fine (index 0) to coarse
  cfd::GciResult gci;
  double picked_cell_size_m = 0;
  std::string pick_reason;
  cfd::GciResult gci_section_drop;  // the same on section_drop_pa
  double picked_cell_size_section_drop_m = 0;
  std::string pick_reason_section_drop;
};

// Throws InputError on bad options (three distinct positive cell sizes,
// times with 0 < average < simulated, velocity > 0, known solver names; with
// a bed: a parameter set, a particle count > 0, a readable checkpoint of that
// many particles, known drag law and mapping).
VesselGciResult RunVesselGci(const SpoutedBedGeometry& geometry, const VesselGciOptions& options);

nlohmann::json ToJson(const cfd::GciResult& g);
nlohmann::json ToJson(const VesselGciResult& r);

}  // namespace demcal::calib
