// libFuzzer target: the reference-case TOML reader.
#include "demcal/calib/reference_case.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size, [](std::string_view t) { demcal::calib::ParseReferenceCase(t, "reference.toml"); });
}
