// demcal fixed-bed: pour reference ABS spheres into a cylinder with the DEM
// core, freeze them, solve the steady gas flow through them and compare the
// pressure drop with Ergun's at the bed's measured voidage.
#include <cmath>
#include <cstdio>

#include "command.hpp"
#include "model_help.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/cfd/packed_bed.hpp"

namespace demcal::app {

void RegisterFixedBed(CLI::App& app, Common& common, Runner& runner) {
  auto o = std::make_shared<cfd::FixedBedOptions>();
  auto mapping = std::make_shared<std::string>("trilinear");
  CLI::App* sub = app.add_subcommand(
      "fixed-bed", "pack spheres in a cylinder (DEM), freeze them, solve the gas flow; pressure drop vs Ergun");
  sub->add_option("--column-diameter-m", o->column_diameter_m, "cylinder diameter D (m)")->required();
  sub->add_option("--bed-height-m", o->bed_height_m, "target bed height H (m); particle count from voidage 0.40")
      ->required();
  sub->add_option("--superficial-velocity-m-s", o->superficial_velocity_m_s, "superficial gas velocity U (m/s)")
      ->required();
  sub->add_option("--particle-diameter-m", o->particle_diameter_m, "sphere diameter (default: reference ABS 2.93e-3)");
  sub->add_option("--particle-density-kg-m3", o->particle_density_kg_m3, "sphere density (default: reference ABS 1053)");
  sub->add_option("--gas-density-kg-m3", o->gas_density_kg_m3, "gas density (default: air 1.205)");
  sub->add_option("--gas-viscosity-pa-s", o->gas_viscosity_pa_s, "gas viscosity (default: air 1.81e-5)");
  sub->add_option("--drag", o->drag_law, "drag law: " + DragLawChoices(o->drag_law));
  sub->add_option("--mapping", *mapping, "void-fraction mapping: " + OptionChoices(cfd::kMappingMethods, *mapping));
  sub->add_option("--kernel-length-m", o->kernel_length_m,
                  "kernel mapping: half-width of the smoothing kernel (default 2 particle diameters)");
  sub->add_option("--cut-faces", o->cut_faces,
                  "cut faces of the gas grid: " + OptionChoices(cfd::kCutFaces, o->cut_faces) +
                      " (open: FAVOR-style area fractions; docs/cfd.md)");
  sub->add_option("--turbulence", o->turbulence_model,
                  "gas turbulence model: " + OptionChoices(cfd::kTurbulenceModels, o->turbulence_model) +
                      " (k_epsilon: standard k-epsilon, log-law wall functions)");
  sub->add_option("--cell-size-m", o->cell_size_m,
                  "gas cell size (default and minimum: 3 particle diameters; kernel mapping: >= d/2)");
  sub->add_option("--seed", o->seed, "seed of the packing jitter");
  sub->add_option("--fields", o->fields_prefix, "write gas fields to PREFIX.h5 + PREFIX.xmf (ParaView)");
  sub->callback([&runner, &common, o, mapping] {
    runner = [&common, o, mapping] {
      try {
        o->mapping = cfd::ParseMappingMethod(*mapping);
      } catch (const std::invalid_argument& e) {
        throw InputError("fixed-bed", 0, InputError::FieldKind::kNone, "--mapping", "\"" + *mapping + "\"", e.what());
      }
      std::string err;
      if (!o->IsValid(&err)) throw InputError::File("fixed-bed", 0, err);
      const cfd::FixedBedResult r = cfd::RunFixedBed(*o);
      std::fprintf(stderr,
                   "demcal fixed-bed: %d spheres (d = %.4g m, rho = %.5g kg/m3) in D = %.4g m, bed height %.4f m,"
                   " voidage %.4f\n  gas: %s drag, %s mapping, turbulence model %s, cell %.3g m (%d across), %d steps%s\n"
                   "  U = %.4g m/s (Re_p %.3g): pressure drop %.4g Pa, Ergun %.4g Pa (%+.1f %%); wall-corrected Ergun"
                   " (Eisfeld & Schnitzlein 2001 factor %.3f at D/d %.3g) %.4g Pa (%+.1f %%)\n",
                   r.particle_count, o->particle_diameter_m, o->particle_density_kg_m3, o->column_diameter_m,
                   r.bed_height_m, r.bed_voidage, r.drag_law.c_str(), mapping->c_str(), r.turbulence_model.c_str(),
                   r.cell_size_m, r.cells_across, r.gas_steps, r.converged ? "" : " (NOT converged)",
                   o->superficial_velocity_m_s, r.particle_reynolds_number, r.pressure_drop_pa, r.ergun_pa,
                   100.0 * (r.pressure_drop_pa / r.ergun_pa - 1.0), r.wall_factor,
                   o->column_diameter_m / o->particle_diameter_m, r.ergun_wall_corrected_pa,
                   100.0 * (r.pressure_drop_pa / r.ergun_wall_corrected_pa - 1.0));
      std::fprintf(stderr, "  cut faces %s: open z-face area in the bed %.4f of the cross-section%s\n",
                   o->cut_faces.c_str(), r.open_area_fraction,
                   r.kernel_length_m > 0.0 ? (", kernel half-width " + std::to_string(r.kernel_length_m) + " m").c_str()
                                           : "");
      EmitJson(common, {{"pressure_drop_pa", r.pressure_drop_pa},
                        {"bed_voidage", r.bed_voidage},
                        {"ergun_pa", r.ergun_pa},
                        {"wall_factor", r.wall_factor},
                        {"ergun_wall_corrected_pa", r.ergun_wall_corrected_pa},
                        {"eisfeld_schnitzlein_pa", r.eisfeld_schnitzlein_pa},
                        {"particle_reynolds_number", r.particle_reynolds_number},
                        {"column_to_particle_diameter_ratio", o->column_diameter_m / o->particle_diameter_m},
                        {"bed_height_m", r.bed_height_m},
                        {"particle_count", r.particle_count},
                        {"superficial_velocity_m_s", o->superficial_velocity_m_s},
                        {"cell_size_m", r.cell_size_m},
                        {"mapping", *mapping},
                        {"kernel_length_m", r.kernel_length_m},
                        {"cut_faces", o->cut_faces},
                        {"open_area_fraction", r.open_area_fraction},
                        {"drag_law", r.drag_law},
                        {"turbulence_model", r.turbulence_model},
                        {"converged", r.converged}});
      return r.converged ? 0 : 1;
    };
  });
}

}  // namespace demcal::app
