// Shared by the libFuzzer targets (scripts/fuzz.sh). A reader given any bytes
// must either succeed or throw demcal::InputError (the one-line reason with
// file, line, field, value and rule that the app turns into exit 2). Any
// other exception, a crash or a sanitizer report is a finding.
#pragma once
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string_view>

#include "demcal/calib/input_error.hpp"

namespace demcal::fuzz {
template <class F>
int Run(const uint8_t* data, size_t size, F&& parse) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    parse(text);
  } catch (const demcal::InputError&) {
    // expected for bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: a reader threw something other than InputError: %s\n", e.what());
    std::abort();
  }
  return 0;
}
}  // namespace demcal::fuzz
