// One check for every named gas-side option of the spouted-bed drivers
// (spout, gci): the value must name a row of its cfd_core table
// (cfd/options.hpp), else InputError(source, field, "value", "must be a or b").
#pragma once
#include <array>
#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/drag.hpp"
#include "demcal/cfd/options.hpp"

namespace demcal::calib {

template <class Kind, std::size_t N>
void RequireNamedOption(const std::string& source, const std::string& field, const std::string& value,
                        const std::array<cfd::NamedOption<Kind>, N>& table) {
  if (cfd::FindOption(table, value)) return;
  throw InputError(source, 0, InputError::FieldKind::kKey, field, "\"" + value + "\"",
                   "must be " + cfd::OptionNames(table, false, " or "));
}

// The drag law (cfd::MakeDragLaw's names) and the void-fraction mapping
// (cfd::kMappingMethods) of a driver's options.
inline void RequireDragLawAndMapping(const std::string& source, const std::string& drag_law, const std::string& mapping) {
  try {
    cfd::MakeDragLaw(drag_law);
  } catch (const std::invalid_argument&) {
    std::string names;
    for (const auto& n : cfd::DragLawNames()) names += (names.empty() ? "" : ", ") + n;
    throw InputError(source, 0, InputError::FieldKind::kKey, "drag_law", "\"" + drag_law + "\"", "must be one of " + names);
  }
  try {
    cfd::ParseMappingMethod(mapping);
  } catch (const std::invalid_argument&) {
    throw InputError(source, 0, InputError::FieldKind::kKey, "mapping", "\"" + mapping + "\"",
                     "must be one of " + cfd::OptionNames(cfd::kMappingMethods));
  }
}

}  // namespace demcal::calib
