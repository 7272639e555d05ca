// One check for every named gas-side option of the spouted-bed drivers
// (spout, gci): the value must name a row of its cfd_core table
// (cfd/options.hpp), else InputError(source, field, "value", "must be a or b").
#pragma once
#include <array>
#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/cfd/options.hpp"

namespace demcal::calib {

template <class Kind, std::size_t N>
void RequireNamedOption(const std::string& source, const std::string& field, const std::string& value,
                        const std::array<cfd::NamedOption<Kind>, N>& table) {
  if (cfd::FindOption(table, value)) return;
  throw InputError(source, 0, InputError::FieldKind::kKey, field, "\"" + value + "\"",
                   "must be " + cfd::OptionNames(table, false, " or "));
}

}  // namespace demcal::calib
