// Help texts of the model options, made from the registries (cfd_core's
// option tables and drag-law table), so that a model added there appears in
// every subcommand's --help without an edit here.
#pragma once
#include <string>
#include <string_view>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/drag.hpp"
#include "demcal/cfd/options.hpp"

namespace demcal::app {

// "a (default) | b | c" over the names of a table.
template <class Names>
std::string ChoiceList(const Names& names, std::string_view default_name) {
  std::string s;
  for (const auto& n : names) {
    if (!s.empty()) s += " | ";
    s += n;
    if (n == default_name) s += " (default)";
  }
  return s;
}

template <class Kind, std::size_t N>
std::string OptionChoices(const std::array<cfd::NamedOption<Kind>, N>& table, std::string_view default_name) {
  std::array<std::string_view, N> names;
  for (std::size_t i = 0; i < N; ++i) names[i] = table[i].name;
  return ChoiceList(names, default_name);
}

inline std::string DragLawChoices(std::string_view default_name) {
  return ChoiceList(cfd::DragLawNames(), default_name);
}

}  // namespace demcal::app
