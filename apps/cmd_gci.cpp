// demcal gci: grid convergence (Celik et al. 2008) of the spouted-bed
// vessel's single-phase gas flow: three grids, inlet pressure as the
// response; prints the table, writes JSON (--json to stdout, --out FILE).
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "command.hpp"
#include "model_help.hpp"
#include "demcal/calib/grid_convergence_run.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "demcal/dem/durable_file.hpp"

namespace demcal::app {

void RegisterGci(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    std::string geometry, out;
    std::string params = calib::DefaultMeasuredParameterSetPath();
    int load_g = 400;
    calib::VesselGciOptions o;
    bool quiet = false;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "gci", "grid convergence index (Celik et al. 2008) of the spouted-bed vessel, single-phase gas or through the"
             " frozen static bed (--bed), inlet pressure");
  sub->add_option("--geometry", a->geometry, "vessel geometry (default experiments_data/spouted_bed/geometry.toml)");
  sub->add_option("--cell-sizes-m", a->o.cell_sizes_m, "three cell sizes (m; default 8.79e-3, /1.3, /1.69)")
      ->expected(3);
  sub->add_option("--inlet-velocity-m-s", a->o.inlet_velocity_m_s, "superficial inlet velocity (default 18)");
  sub->add_option("--simulated-time-s", a->o.simulated_time_s, "simulated time per grid from rest (default 0.1)");
  sub->add_option("--average-time-s", a->o.average_time_s, "averaging window at the end (default 0.05)");
  sub->add_option("--probe-height-m", a->o.probe_height_above_inlet_m,
                  "inlet pressure section, height above the Venturi entrance (default 0.01)");
  sub->add_option("--pressure-solver", a->o.pressure_solver, OptionChoices(cfd::kPressureSolvers, a->o.pressure_solver));
  sub->add_option("--turbulence", a->o.turbulence_model, OptionChoices(cfd::kTurbulenceModels, a->o.turbulence_model));
  sub->add_option("--cut-faces", a->o.cut_faces,
                  "cut faces of the gas grid: " + OptionChoices(cfd::kCutFaces, a->o.cut_faces) +
                      " (open: FAVOR-style area fractions; docs/cfd.md)");
  sub->add_option("--pick-tolerance", a->o.pick_tolerance,
                  "pick the coarsest grid within this fraction of the extrapolated value (default 0.05)");
  sub->add_option("--bed", a->o.bed_checkpoint,
                  "frozen bed: a static bed's checkpoint (demcal fill, or a spout run's bed_checkpoint.h5) held fixed"
                  " in the gas on every grid (default: single-phase gas)");
  sub->add_option("--params", a->params, "frozen bed: the parameter set it was filled with (TOML)")->capture_default_str();
  sub->add_option("--load-g", a->load_g, "frozen bed: its load, 400, 300 or 200 g (the particle count)")
      ->capture_default_str();
  sub->add_option("--drag-law", a->o.drag_law, "frozen bed: drag law: " + DragLawChoices(a->o.drag_law));
  sub->add_option("--mapping", a->o.mapping,
                  "frozen bed: void-fraction mapping: " + OptionChoices(cfd::kMappingMethods, a->o.mapping));
  sub->add_flag("--packed-bed-path", a->o.packed_bed_path,
               "frozen bed: the packed-bed path of issue 13 (open cut faces, series face drag, kernel mapping and"
               " particle-centred voidage of half-width 2 d, wall drag at the particles; docs/cfd.md) instead of"
               " the spout run's defaults");
  sub->add_option("--out", a->out, "write the JSON result to this file (also after each grid, partial)");
  sub->add_flag("--quiet", a->quiet, "no progress lines");
  sub->callback([&runner, &common, a] {
    runner = [&common, a] {
      const calib::SpoutedBedGeometry geo =
          calib::LoadSpoutedBedGeometry(a->geometry.empty() ? calib::DefaultSpoutedBedGeometryPath() : a->geometry);
      calib::VesselGciOptions o = a->o;
      if (!o.bed_checkpoint.empty()) {
        o.bed_set = calib::LoadParameterSet(a->params);
        o.bed_particles = calib::ReferenceParticleCount(a->load_g);
      }
      if (!a->quiet) o.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
      auto write = [&a](const nlohmann::json& j) {
        if (a->out.empty()) return;
        try {
          dem::WriteFileAtomically(a->out, j.dump(2) + "\n");  // temporary name, fsync, rename
        } catch (const std::runtime_error&) {
          throw InputError::File(a->out, 0, "cannot write the output file");
        }
      };
      o.on_grid_done = [&write](const nlohmann::json& partial) { write(partial); };
      const calib::VesselGciResult r = calib::RunVesselGci(geo, o);
      const auto& g = r.gci;
      const std::string gas_case =
          o.bed_checkpoint.empty() ? "single-phase gas"
                                   : "gas through the frozen " + std::to_string(a->load_g) + " g bed " + o.bed_checkpoint +
                                         " (" + o.drag_law + ", " +
                                         (o.packed_bed_path ? std::string("the packed-bed path") : o.mapping + " mapping") +
                                         ")";
      std::fprintf(stderr, "demcal gci: %s, %s at %.4g m/s, %s, response: inlet pressure %.3g m above the"
                           " Venturi entrance (time mean of the last %.3g s of %.3g s), cut faces %s\n",
                   geo.name.c_str(), gas_case.c_str(), o.inlet_velocity_m_s, o.turbulence_model.c_str(),
                   o.probe_height_above_inlet_m, o.average_time_s, o.simulated_time_s,
                   o.packed_bed_path ? "open (the packed-bed path)" : o.cut_faces.c_str());
      std::fprintf(stderr, "  %-10s %-14s %-10s %-14s %-10s %-10s %s\n", "dx (mm)", "cells", "steps", "p_in (Pa)",
                   "s.e. (Pa)", "drift (Pa)", "throat open");
      for (const auto& run : r.runs)
        std::fprintf(stderr, "  %-10.3f %4dx%3dx%-5d %-10ld %-14.2f %-10.2f %-10.2f %.3f\n", run.cell_size_m * 1e3,
                     run.nx, run.ny, run.nz, run.steps, run.inlet_pressure_pa, run.standard_error_pa, run.drift_pa,
                     run.throat_open_fraction);
      std::fprintf(stderr,
                   "  r21 %.3f, r32 %.3f, convergence %s (R = eps21/eps32 = %.3g), observed order p = %.3g,\n"
                   "  extrapolated %.2f Pa, e_a21 %.2f %%, e_ext21 %.2f %%, GCI_fine21 %.2f %%, GCI32 %.2f %%,"
                   " asymptotic ratio %.3f\n  grid picked: %.3f mm (%s)\n",
                   g.r21, g.r32, g.convergence.c_str(), g.convergence_ratio, g.observed_order, g.extrapolated,
                   100 * g.approximate_relative_error, 100 * g.extrapolated_relative_error, 100 * g.gci_fine,
                   100 * g.gci_coarse, g.asymptotic_ratio, r.picked_cell_size_m * 1e3, r.pick_reason.c_str());
      const auto& d = r.gci_section_drop;
      std::fprintf(stderr, "  second response, the spout run's dp (screen to top cell layer, frictional): %s\n",
                   o.bed_checkpoint.empty() ? "the empty vessel's" : "the frozen bed's, without the Venturi");
      for (const auto& run : r.runs)
        std::fprintf(stderr, "  %-10.3f dp %-10.2f s.e. %-8.2f drift %.2f Pa\n", run.cell_size_m * 1e3,
                     run.section_drop_pa, run.section_drop_standard_error_pa, run.section_drop_drift_pa);
      std::fprintf(stderr,
                   "  convergence %s (R = %.3g), p = %.3g, extrapolated %.2f Pa, GCI_fine21 %.2f %%, asymptotic"
                   " ratio %.3f\n  grid picked by dp: %.3f mm (%s)\n",
                   d.convergence.c_str(), d.convergence_ratio, d.observed_order, d.extrapolated, 100 * d.gci_fine,
                   d.asymptotic_ratio, r.picked_cell_size_section_drop_m * 1e3, r.pick_reason_section_drop.c_str());
      const nlohmann::json j = calib::ToJson(r);
      write(j);
      EmitJson(common, j);
      return 0;
    };
  });
}

}  // namespace demcal::app
