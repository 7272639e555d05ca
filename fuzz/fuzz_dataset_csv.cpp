// libFuzzer target: the bench-test dataset CSV reader (all three forms; the
// first byte picks the test; bounce-train free-fall headers included).
#include "demcal/calib/dataset.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  const demcal::calib::BenchTest tests[3] = {demcal::calib::BenchTest::kFreeFall, demcal::calib::BenchTest::kInclinedPlane,
                                             demcal::calib::BenchTest::kLaunchRamp};
  const auto test = tests[data[0] % 3];
  return demcal::fuzz::Run(data + 1, size - 1, [&](std::string_view t) {
    demcal::calib::ParseDatasetCsv(test, t, "fuzz.csv");
  });
}
