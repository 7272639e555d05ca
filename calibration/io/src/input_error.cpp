#include "demcal/calib/input_error.hpp"

#include <string_view>
#include <utility>

#include "demcal/calib/number_format.hpp"

namespace demcal {
namespace {

std::string Format(const std::string& file, std::size_t line, InputError::FieldKind kind,
                   const std::string& field, const std::string& value, const std::string& rule) {
  std::string out;
  out.append(file.empty() ? std::string_view("<input>") : std::string_view(file));
  if (line > 0) {
    out.push_back(':');
    out.append(std::to_string(line));
  }
  out.append(": ");
  if (!field.empty()) {
    switch (kind) {
      case InputError::FieldKind::kColumn: out += "column '" + field + "'"; break;
      case InputError::FieldKind::kKey: out += "key '" + field + "'"; break;
      case InputError::FieldKind::kNone: out += "'" + field + "'"; break;
    }
    if (!value.empty()) out += " = " + value;
    out += ": ";
  }
  out += rule;
  return out;
}

std::string Quote(const std::string& text) {
  std::string out = "\"";
  for (char c : text) {
    if (c == '"' || c == '\\') out += '\\';
    out += c;
  }
  out += '"';
  return out;
}

}  // namespace

InputError::InputError(std::string file_in, std::size_t line_in, FieldKind kind_in,
                       std::string field_in, std::string value_in, std::string rule_in)
    : std::runtime_error(Format(file_in, line_in, kind_in, field_in, value_in, rule_in)),
      file(std::move(file_in)),
      line(line_in),
      kind(kind_in),
      field(std::move(field_in)),
      value(std::move(value_in)),
      rule(std::move(rule_in)) {}

InputError InputError::Column(std::string file, std::size_t line, std::string column,
                              std::string cell_text, std::string rule) {
  return InputError(std::move(file), line, FieldKind::kColumn, std::move(column),
                    Quote(cell_text), std::move(rule));
}

InputError InputError::Key(std::string file, std::size_t line, std::string key,
                           std::string value_repr, std::string rule) {
  return InputError(std::move(file), line, FieldKind::kKey, std::move(key), std::move(value_repr),
                    std::move(rule));
}

InputError InputError::File(std::string file, std::size_t line, std::string rule) {
  return InputError(std::move(file), line, FieldKind::kNone, "", "", std::move(rule));
}

std::string FormatNumberForMessage(double value) { return calib::FormatNumber(value); }

}  // namespace demcal
