// libFuzzer target: the spouted-bed geometry TOML reader.
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size,
                           [](std::string_view t) { demcal::calib::ParseSpoutedBedGeometry(t, "geometry.toml"); });
}
