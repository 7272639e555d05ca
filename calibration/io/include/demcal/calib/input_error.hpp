// InputError: the one exception type for bad user input (data files,
// parameter sets, command-line values). Libraries throw it, never exit; the
// `demcal` app maps it to exit code 2 and prints what() as its one-line reason.
//
// what() has one of these shapes (line 0 means "no line", field empty means
// "the file as a whole"):
//   data/drops.csv:12: column 'rebound_height_m' = "abc": not a number
//   params.toml:7: key 'pp.restitution' = 1.3: must be in (0, 1]
//   data/drops.csv: file has no data rows
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace demcal {

struct InputError : std::runtime_error {
  enum class FieldKind { kNone, kColumn, kKey };

  // Primary constructor. `value` is written as given (pass it already quoted
  // for text, e.g. "\"abc\"", or use the factories below); an empty `value`
  // omits the ` = ...` part.
  InputError(std::string file, std::size_t line, FieldKind kind, std::string field,
             std::string value, std::string rule);

  // A CSV cell: the value is shown quoted, exactly as it was in the file.
  static InputError Column(std::string file, std::size_t line, std::string column,
                           std::string cell_text, std::string rule);
  // A TOML key (dotted path, e.g. "pp.restitution"); `value_repr` as TOML
  // would write it (numbers bare, strings quoted) or empty when absent.
  static InputError Key(std::string file, std::size_t line, std::string key,
                        std::string value_repr, std::string rule);
  // Something about the file or a line as a whole (no column or key).
  static InputError File(std::string file, std::size_t line, std::string rule);

  std::string file;        // path as the user gave it
  std::size_t line = 0;    // 1-based; 0 when not applicable
  FieldKind kind = FieldKind::kNone;
  std::string field;       // column name or dotted key
  std::string value;       // offending value as shown in what()
  std::string rule;        // the rule broken, e.g. "must be in (0, 1]"
};

// Formats a double the way the messages show it (shortest round-trip form).
std::string FormatNumberForMessage(double value);

}  // namespace demcal
