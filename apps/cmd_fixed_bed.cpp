// demcal fixed-bed: pour reference ABS spheres into a cylinder with the DEM
// core, freeze them, solve the steady gas flow through them and compare the
// pressure drop with Ergun's at the bed's measured voidage.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string_view>

#include "command.hpp"
#include "model_help.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/cfd/packed_bed.hpp"

namespace demcal::app {

namespace {
// The choices of the two options that are not cfd tables, named once for the
// help text and the check.
constexpr std::array<std::string_view, 3> kWallDragChoices{"none", "cell", "particle"};
constexpr std::array<std::string_view, 2> kSideWallChoices{"renormalise", "image"};
// Throws the CLI's InputError when `v` is not one of `choices`.
// [[z_low_m, z_high_m, voidage], ...] from the floor to the bed top.
nlohmann::json AxialVoidageJson(const cfd::FixedBedResult& r) {
  nlohmann::json a = nlohmann::json::array();
  for (const cfd::AxialSlab& s : r.axial_voidage) a.push_back({s.z_low_m, s.z_high_m, s.voidage});
  return a;
}

void CheckChoice(const auto& choices, const std::string& option, const std::string& v) {
  if (std::find(choices.begin(), choices.end(), v) == choices.end())
    throw InputError("fixed-bed", 0, InputError::FieldKind::kNone, option, "\"" + v + "\"",
                     "must be one of " + ChoiceList(choices, ""));
}
}  // namespace

void RegisterFixedBed(CLI::App& app, Common& common, Runner& runner) {
  auto o = std::make_shared<cfd::FixedBedOptions>();
  auto mapping = std::make_shared<std::string>("trilinear");
  auto wall_drag = std::make_shared<std::string>("none");
  auto side_wall = std::make_shared<std::string>("renormalise");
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
  // Issue 13 point 1 (docs/cfd.md "Session 7" and "Session 10"): the
  // packed-bed repairs, each off by default (the defaults are the spouted
  // bed's). Added in session 11; the options above are unchanged.
  sub->add_option("--face-drag", o->face_drag,
                  "drag of a gas face between two cells: " + OptionChoices(cfd::kFaceDrag, o->face_drag) +
                      " (series: the two half cells' resistances in series)");
  sub->add_option("--drag-evaluation", o->drag_evaluation,
                  "where the gas-particle drag is evaluated: " + OptionChoices(cfd::kDragEvaluation, o->drag_evaluation) +
                      " (resistance: per cell, the particles' resistances beta/eps^2 summed)");
  sub->add_option("--wall-drag", *wall_drag,
                  "friction of the column wall (Carman 1937 specific surface, Mehta & Hawley 1969): " +
                      ChoiceList(kWallDragChoices, *wall_drag) +
                      " (cell: in the cut cells; particle: at the particles, seen by their voidage kernel)");
  sub->add_option("--particle-voidage", o->particle_voidage,
                  "voidage each particle's drag sees: " +
                      ChoiceList(std::array<std::string_view, 2>{"interpolated", "centred"}, o->particle_voidage) +
                      " (centred: the particle's own packing, a kernel centred on it, bounded by floor and wall)");
  sub->add_option("--particle-voidage-length-m", o->particle_voidage_length_m,
                  "half-width of the particle's kernel (the centred voidage and --wall-drag particle;"
                  " default 0: 2 particle diameters)");
  // Session 15 (docs/cfd.md), added; "voronoi" session 16:
  sub->add_option("--particle-voidage-volume", o->particle_voidage_volume,
                  "centred voidage: each neighbour's volume " +
                      ChoiceList(std::array<std::string_view, 3>{"point", "sphere", "voronoi"},
                                 o->particle_voidage_volume) +
                      " (point: at its centre; sphere: spread over its sphere, the kernel's ball mean; voronoi:"
                      " over its radical-Voronoi cell in the column, from the floor to the plane through the highest centre,"
                      " kernel-weighted and balanced,"
                      " docs/cfd.md \"Session 16\")");
  // Session 16 (continued), added:
  sub->add_option("--wall-drag-voidage", o->wall_drag_voidage,
                  "voidage of the wall term at the particles: " +
                      ChoiceList(std::array<std::string_view, 2>{"particle", "slab"}, o->wall_drag_voidage) +
                      " (slab: the column's cross-section mean over one particle diameter at the particle's height,"
                      " the voidage Mehta & Hawley's and Eisfeld & Schnitzlein's wall factors are written with;"
                      " needs --wall-drag particle --drag-evaluation resistance)");
  sub->add_option("--particle-voidage-axial-length-m", o->particle_voidage_axial_length_m,
                  "voronoi: the kernel's half-width along the flow (default 0: --particle-voidage-length-m's);"
                  " d/2 keeps each particle's estimate to its own layer axially");
  sub->add_option("--particle-voidage-ends-m", o->particle_voidage_ends_m,
                  "voronoi: keep the floor layer (centres below the floor + this) and the surface layer (centres"
                  " above the highest top - this) apart from the rest in the kernel (default 0: off)");
  // Session 17, added:
  sub->add_option("--particle-voidage-cell-top", o->particle_voidage_cell_top,
                  "voronoi: the surface layer's cells bounded above " +
                      ChoiceList(std::array<std::string_view, 2>{"centre", "own"}, o->particle_voidage_cell_top) +
                      " (centre: by the plane through the highest centre; own: each cell open to the surface cut at"
                      " its own sphere's top, under the plane through the highest top, docs/cfd.md \"Session 17\")");
  sub->add_option("--kernel-side-wall", *side_wall,
                  "kernel mapping at the column wall: " +
                      ChoiceList(kSideWallChoices, *side_wall) +
                      " (image: the particle's radial image r' = 2R - r, as at the floor)");
  sub->add_option("--turbulence", o->turbulence_model,
                  "gas turbulence model: " + OptionChoices(cfd::kTurbulenceModels, o->turbulence_model) +
                      " (k_epsilon: standard k-epsilon, log-law wall functions)");
  sub->add_option("--cell-size-m", o->cell_size_m,
                  "gas cell size (default and minimum: 3 particle diameters; kernel mapping: >= d/2)");
  sub->add_option("--seed", o->seed, "seed of the packing jitter");
  sub->add_option("--fields", o->fields_prefix, "write gas fields to PREFIX.h5 + PREFIX.xmf (ParaView)");
  sub->footer(
      "The packed-bed path of docs/cfd.md \"Session 10\" (issue 13; its table): --mapping kernel --cut-faces open"
      " --face-drag series --drag-evaluation resistance --wall-drag particle --particle-voidage centred"
      " --kernel-side-wall image (kernel half-widths default to 2 particle diameters).");
  sub->callback([&runner, &common, o, mapping, wall_drag, side_wall] {
    runner = [&common, o, mapping, wall_drag, side_wall] {
      try {
        o->mapping = cfd::ParseMappingMethod(*mapping);
      } catch (const std::invalid_argument& e) {
        throw InputError("fixed-bed", 0, InputError::FieldKind::kNone, "--mapping", "\"" + *mapping + "\"", e.what());
      }
      CheckChoice(kWallDragChoices, "--wall-drag", *wall_drag);
      CheckChoice(kSideWallChoices, "--kernel-side-wall", *side_wall);
      o->wall_drag = *wall_drag != "none";
      if (o->wall_drag) o->wall_drag_at = *wall_drag;
      o->kernel_reflect_side_wall = *side_wall == "image";
      if (o->kernel_reflect_side_wall && o->mapping != cfd::MappingMethod::kKernel)
        throw InputError("fixed-bed", 0, InputError::FieldKind::kNone, "--kernel-side-wall", "\"image\"",
                         "the side-wall image is the kernel mapping's: needs --mapping kernel");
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
      std::fprintf(stderr,
                   "  over the bed's axial voidage profile (slabs of one d in series, floor to top; the loose end"
                   " layers counted): Ergun %.4g Pa (%+.1f %%), wall-corrected %.4g Pa (%+.1f %%)\n",
                   r.ergun_axial_pa, 100.0 * (r.pressure_drop_pa / r.ergun_axial_pa - 1.0),
                   r.ergun_axial_wall_corrected_pa, 100.0 * (r.pressure_drop_pa / r.ergun_axial_wall_corrected_pa - 1.0));
      std::fprintf(stderr, "  cut faces %s: open z-face area in the bed %.4f of the cross-section%s\n",
                   o->cut_faces.c_str(), r.open_area_fraction,
                   r.kernel_length_m > 0.0 ? (", kernel half-width " + std::to_string(r.kernel_length_m) + " m").c_str()
                                           : "");
      std::fprintf(stderr,
                   "  packed-bed path: face drag %s, drag evaluation %s, wall drag %s, particle voidage %s%s,"
                   " kernel side wall %s; %d cells clamped at eps %.2f\n",
                   o->face_drag.c_str(), o->drag_evaluation.c_str(), wall_drag->c_str(), o->particle_voidage.c_str(),
                   r.particle_voidage_length_m > 0.0
                       ? (" (particle kernel half-width " + std::to_string(r.particle_voidage_length_m) + " m)").c_str()
                       : "",
                   side_wall->c_str(), r.clamped_cells, o->min_fluid_fraction);
      EmitJson(common, {{"pressure_drop_pa", r.pressure_drop_pa},
                        {"bed_voidage", r.bed_voidage},
                        {"ergun_pa", r.ergun_pa},
                        {"wall_factor", r.wall_factor},
                        {"ergun_wall_corrected_pa", r.ergun_wall_corrected_pa},
                        {"eisfeld_schnitzlein_pa", r.eisfeld_schnitzlein_pa},
                        {"ergun_axial_pa", r.ergun_axial_pa},
                        {"ergun_axial_wall_corrected_pa", r.ergun_axial_wall_corrected_pa},
                        {"axial_voidage", AxialVoidageJson(r)},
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
                        {"converged", r.converged},
                        // session 11 (issue 13 point 1), added:
                        {"face_drag", o->face_drag},
                        {"drag_evaluation", o->drag_evaluation},
                        {"wall_drag", *wall_drag},
                        {"particle_voidage", o->particle_voidage},
                        {"particle_voidage_length_m", r.particle_voidage_length_m},
                        {"kernel_side_wall", *side_wall},
                        {"clamped_cells", r.clamped_cells},
                        // session 15, added:
                        {"particle_voidage_volume", o->particle_voidage_volume},
                        // session 16 (continued), added:
                        {"wall_drag_voidage", o->wall_drag_voidage},
                        {"particle_voidage_axial_length_m", o->particle_voidage_axial_length_m},
                        {"particle_voidage_ends_m", o->particle_voidage_ends_m},
                        // session 17, added:
                        {"particle_voidage_cell_top", o->particle_voidage_cell_top}});
      return r.converged ? 0 : 1;
    };
  });
}

}  // namespace demcal::app
