// Bed height of a LIGGGHTS spouted-bed fill, by demcal's own
// definition (calib::MeasureBed, docs/spouted_bed.md): reads the
// `write_dump all custom FILE id x y z radius` of the exported deck
// (demcal export liggghts --case spouted_bed_fill) and prints one JSON object.
//
//   measure_liggghts_bed DUMP PARAMS.toml [GEOMETRY.toml]
// GEOMETRY defaults to the reference vessel (DefaultSpoutedBedGeometryPath).
#include <cstdio>
#include <exception>
#include <string>

#include "demcal/calib/export_liggghts.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"

int main(int argc, char** argv) {
  using namespace demcal::calib;
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s DUMP PARAMS.toml [GEOMETRY.toml]\n", argv[0]);
    return 2;
  }
  try {
    const std::string params = argv[2];
    const std::string geometry = argc > 3 ? argv[3] : DefaultSpoutedBedGeometryPath();
    const ParameterSet set = LoadParameterSet(params);
    const SpoutedBedGeometry g = LoadSpoutedBedGeometry(geometry);
    int n = 0;
    const BedMeasurement m = MeasureLiggghtsDumpBed(argv[1], set, g, &n);
    std::printf(
        "{\"dump\": \"%s\", \"n_particles\": %d, \"bed_height_m\": %.5f, \"bed_height_axis_top_m\": %.5f, "
        "\"bed_voidage\": %.4f, \"core_voidage\": %.4f, \"bulk_solid_fraction\": %.4f}\n",
        argv[1], n, m.height_m, m.axis_top_m, m.voidage, m.core_voidage, m.bulk_solid_fraction);
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "measure_liggghts_bed: %s\n", e.what());
    return 2;
  }
}
