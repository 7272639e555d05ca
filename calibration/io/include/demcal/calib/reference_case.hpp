// The reference case (experiments_data/reference_case.toml): every number the
// reference paper's text gives, plus the reconstructed and assumed values the
// toolkit needs, each with its provenance. One source of truth for the
// spouted-bed driver, dataset defaults and docs.
//
// Entry keys are dotted paths, e.g. "particle.diameter", "bed.static_height"
// (arrays hold one value per solid load 400/300/200 g, in that order).
// Values are SI; `unit` says which unit.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace demcal::calib {

enum class Provenance { kPublished, kReconstructed, kAssumed };
std::string_view ToString(Provenance p);

struct ReferenceEntry {
  enum class Kind { kNumber, kArray, kText };
  std::string key;                 // dotted path, e.g. "particle.diameter"
  Kind kind = Kind::kNumber;
  double number = 0;               // Kind::kNumber
  std::vector<double> numbers;     // Kind::kArray
  std::string text;                // Kind::kText
  std::string unit;                // SI unit; "1" dimensionless; "" for text
  Provenance status = Provenance::kAssumed;
  std::vector<std::string> sources;  // published: exact sentence(s) of the paper
  std::string why;                 // reconstructed / assumed: how or why
  std::string note;                // optional remark
  std::size_t line = 0;            // line of the entry's table header
};

class ReferenceCase {
 public:
  ReferenceCase() = default;
  ReferenceCase(std::vector<ReferenceEntry> entries, std::string source_path);

  const std::vector<ReferenceEntry>& entries() const { return entries_; }
  const std::string& source_path() const { return source_path_; }

  bool Has(std::string_view key) const;
  // All of these throw InputError (file = source_path, key) when the entry is
  // missing or has another kind.
  const ReferenceEntry& Entry(std::string_view key) const;
  double Number(std::string_view key) const;
  const std::vector<double>& Array(std::string_view key) const;
  const std::string& Text(std::string_view key) const;
  Provenance Status(std::string_view key) const { return Entry(key).status; }

 private:
  std::vector<ReferenceEntry> entries_;
  std::string source_path_;
};

// Entries other code relies on; loading fails (InputError naming the key)
// when one is missing.
const std::vector<std::string>& RequiredReferenceEntries();

// Throws InputError on a missing file, TOML error, malformed entry (status
// not in {published, reconstructed, assumed}, published without source,
// reconstructed/assumed without why, unknown field), missing required entry,
// or per-load arrays of different lengths.
ReferenceCase LoadReferenceCase(const std::string& path);
ReferenceCase ParseReferenceCase(std::string_view toml_text, const std::string& path_for_messages);

// Where the shipped reference case is: $DEMCAL_REFERENCE_CASE (a file), else
// $DEMCAL_DATA_DIR/reference_case.toml, else experiments_data/ of the source
// tree this library was built from.
std::string DefaultReferenceCasePath();
// Loaded once from DefaultReferenceCasePath(); throws InputError if absent.
const ReferenceCase& DefaultReferenceCase();

// The value of a per-load array entry (e.g. "spouting.u_ms_measured") for a
// solid load in grams, matched against "bed.solid_load" (kg). Throws
// InputError for a load the reference case has no value for.
double ReferencePerLoad(const ReferenceCase& ref, std::string_view key, int load_g);

}  // namespace demcal::calib
