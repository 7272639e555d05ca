// libFuzzer target: the dataset sidecar (dataset.toml) reader, with defaults
// from the shipped reference case (DEMCAL_FUZZ_REFERENCE_CASE or the source tree).
#include <cstdlib>
#include <string>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/reference_case.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const demcal::calib::ReferenceCase ref = [] {
    const char* p = std::getenv("DEMCAL_FUZZ_REFERENCE_CASE");
    return demcal::calib::LoadReferenceCase(p ? p : demcal::calib::DefaultReferenceCasePath());
  }();
  if (size < 1) return 0;
  const demcal::calib::BenchTest tests[3] = {demcal::calib::BenchTest::kFreeFall, demcal::calib::BenchTest::kInclinedPlane,
                                             demcal::calib::BenchTest::kLaunchRamp};
  const auto test = tests[data[0] % 3];
  return demcal::fuzz::Run(data + 1, size - 1, [&](std::string_view t) {
    std::vector<std::string> defaulted;
    demcal::calib::ParseSidecar(t, "dataset.toml", test, ref, &defaulted);
  });
}
