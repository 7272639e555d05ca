// libFuzzer target: the parameter-set TOML reader.
#include "demcal/calib/parameter_set.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size, [](std::string_view t) { demcal::calib::ParseParameterSet(t, "fuzz.toml"); });
}
