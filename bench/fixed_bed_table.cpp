// Fixed-bed table (issue 13 point 3): pours one bed per (column diameter,
// bed height), then solves the gas through it on several grids, mappings and
// cut-face treatments at several superficial velocities, and prints one CSV
// row per case: the drop against Ergun at the bed's own voidage and against
// the wall-corrected Ergun (Eisfeld & Schnitzlein 2001 factor).
//
// Usage: fixed_bed_table D_m H_m "U1,U2,..." "case1;case2;..." [seed]
//   a case is mapping:cell_size_m[:kernel_length_m[:cut_faces]], e.g.
//   "trilinear:0.00879;kernel:0.00586:0.00586;trilinear:0.00879:0:closed"
// Rows (stdout): D_m,D_over_d,H_target_m,H_m,voidage,particles,mapping,
//   cell_m,kernel_m,cut_faces,open_area,U_m_s,Re_p,dp_pa,ergun_pa,dev,
//   wall_factor,dev_wall,steps,converged,clamped
// Reference spheres and air (cfd_core defaults); one packing per call.
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/cfd/packed_bed.hpp"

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
}  // namespace

int main(int argc, char** argv) {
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
    std::printf("D_m,D_over_d,H_target_m,H_m,voidage,particles,mapping,cell_m,kernel_m,cut_faces,open_area,U_m_s,Re_p,"
                "dp_pa,ergun_pa,dev,wall_factor,dev_wall,steps,converged,clamped\n");
    for (const auto& c : Split(argv[4], ';')) {
      const auto f = Split(c, ':');
      FixedBedOptions oc = o;
      oc.mapping = ParseMappingMethod(f.at(0));
      oc.cell_size_m = std::atof(f.at(1).c_str());
      if (f.size() > 2) oc.kernel_length_m = std::atof(f[2].c_str());
      if (f.size() > 3) oc.cut_faces = f[3];
      const std::vector<FixedBedResult> rs = SolveFixedBed(bed, oc, us);
      for (std::size_t k = 0; k < rs.size(); ++k) {
        const FixedBedResult& r = rs[k];
        std::printf("%.4g,%.3g,%.4g,%.5f,%.4f,%d,%s,%.5g,%.5g,%s,%.4f,%.4g,%.3g,%.5g,%.5g,%+.4f,%.4f,%+.4f,%d,%d,%d\n",
                    o.column_diameter_m, o.column_diameter_m / o.particle_diameter_m, o.bed_height_m, r.bed_height_m,
                    r.bed_voidage, r.particle_count, f[0].c_str(), r.cell_size_m, r.kernel_length_m,
                    oc.cut_faces.c_str(), r.open_area_fraction, us[k], r.particle_reynolds_number, r.pressure_drop_pa,
                    r.ergun_pa, r.pressure_drop_pa / r.ergun_pa - 1.0, r.wall_factor,
                    r.pressure_drop_pa / r.ergun_wall_corrected_pa - 1.0, r.gas_steps, r.converged ? 1 : 0,
                    r.clamped_cells);
        std::fflush(stdout);
      }
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fixed_bed_table: %s\n", e.what());
    return 2;
  }
  return 0;
}
