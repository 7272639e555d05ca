#include "demcal/calib/reference_case.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/toml_input.hpp"
#include "demcal/calib/text_file.hpp"

namespace demcal::calib {
namespace {

std::size_t LineOf(const toml::node& node) { return node.source().begin.line; }

std::string Dotted(const std::string& prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : prefix + "." + std::string(key);
}

// Per-load arrays: same length as bed.solid_load.
const std::vector<std::string> kPerLoadArrays = {
    "bed.static_height", "bed.particle_count", "spouting.u_ms_measured",
    "spouting.u_ms_simulated_paper", "spouting.u_ms_deviation_paper"};

// An entry's value: a finite number, an array of numbers or text.
void ReadEntryValue(const toml::node& node, const std::string& field, std::size_t line, const std::string& path,
                    ReferenceEntry& e) {
  if (node.is_number()) {
    e.kind = ReferenceEntry::Kind::kNumber;
    e.number = *node.value<double>();
    if (!std::isfinite(e.number))
      throw InputError::Key(path, line, field, "", "must be a finite number");
  } else if (node.is_string()) {
    e.kind = ReferenceEntry::Kind::kText;
    e.text = *node.value<std::string>();
  } else if (const toml::array* arr = node.as_array()) {
    e.kind = ReferenceEntry::Kind::kArray;
    for (const toml::node& item : *arr) {
      if (!item.is_number())
        throw InputError::Key(path, line, field, "[...]", "array items must be numbers");
      e.numbers.push_back(*item.value<double>());
    }
    if (e.numbers.empty()) throw InputError::Key(path, line, field, "[]", "must not be empty");
  } else {
    throw InputError::Key(path, line, field, "", "must be a number, array of numbers or text");
  }
}

// An entry's source: a sentence or an array of sentences.
void ReadEntrySources(const toml::node& node, const std::string& field, std::size_t line, const std::string& path,
                      ReferenceEntry& e) {
  if (node.is_string()) {
    e.sources.push_back(*node.value<std::string>());
  } else if (const toml::array* arr = node.as_array()) {
    for (const toml::node& item : *arr) {
      if (!item.is_string())
        throw InputError::Key(path, line, field, "[...]", "array items must be strings");
      e.sources.push_back(*item.value<std::string>());
    }
  } else {
    throw InputError::Key(path, line, field, "", "must be a sentence or array of sentences");
  }
}

// The fields every entry needs, and the provenance rule: a published value
// has its sentence, a reconstructed or assumed one its `why` and no sentence.
void CheckEntryComplete(const toml::table& t, const std::string& key, const std::string& path,
                        const ReferenceEntry& e) {
  if (!t.contains("value")) throw InputError::Key(path, e.line, key + ".value", "", "missing");
  if (!t.contains("status")) throw InputError::Key(path, e.line, key + ".status", "", "missing");
  if (!t.contains("unit")) throw InputError::Key(path, e.line, key + ".unit", "", "missing");
  if (e.kind != ReferenceEntry::Kind::kText && e.unit.empty())
    throw InputError::Key(path, e.line, key + ".unit", "\"\"", "a number needs a unit (\"1\" if dimensionless)");
  if (e.status == Provenance::kPublished) {
    bool any = false;
    for (const auto& s : e.sources) any = any || !s.empty();
    if (!any)
      throw InputError::Key(path, e.line, key + ".source", "",
                            "a published value needs the sentence it comes from");
  } else {
    if (e.why.empty())
      throw InputError::Key(path, e.line, key + ".why", "",
                            "a reconstructed or assumed value needs `why`");
    if (!e.sources.empty())
      throw InputError::Key(path, e.line, key + ".source", "",
                            "only published values carry a paper sentence; use `why`");
  }
}

ReferenceEntry ReadEntry(const toml::table& t, const std::string& key, const std::string& path) {
  ReferenceEntry e;
  e.key = key;
  e.line = LineOf(t);
  for (auto&& [k, node] : t) {
    const std::string_view name = k.str();
    const std::string field = key + "." + std::string(name);
    const std::size_t line = LineOf(node);
    if (name == "value") {
      ReadEntryValue(node, field, line, path, e);
    } else if (name == "unit" || name == "status" || name == "why" || name == "note") {
      if (!node.is_string()) throw InputError::Key(path, line, field, "", "must be a string");
      const std::string s = *node.value<std::string>();
      if (name == "unit") e.unit = s;
      if (name == "why") e.why = s;
      if (name == "note") e.note = s;
      if (name == "status") {
        if (s == "published") e.status = Provenance::kPublished;
        else if (s == "reconstructed") e.status = Provenance::kReconstructed;
        else if (s == "assumed") e.status = Provenance::kAssumed;
        else
          throw InputError::Key(path, line, field, "\"" + s + "\"",
                                "must be one of published, reconstructed, assumed");
      }
    } else if (name == "source") {
      ReadEntrySources(node, field, line, path, e);
    } else {
      throw InputError::Key(path, k.source().begin.line, field, "",
                            "unknown field (allowed: value, unit, status, source, why, note)");
    }
  }
  CheckEntryComplete(t, key, path, e);
  return e;
}

void Walk(const toml::table& table, const std::string& prefix, const std::string& path,
          std::vector<ReferenceEntry>& out) {
  for (auto&& [k, node] : table) {
    const std::string key = Dotted(prefix, k.str());
    if (const toml::table* sub = node.as_table()) {
      if (sub->contains("value") || sub->contains("status")) {
        out.push_back(ReadEntry(*sub, key, path));
      } else {
        Walk(*sub, key, path, out);
      }
    } else if (prefix.empty() && (k.str() == "schema_version" || k.str() == "paper_text")) {
      continue;  // metadata
    } else {
      throw InputError::Key(path, k.source().begin.line, key, "",
                            "expected an entry table with value, unit, status");
    }
  }
}

std::string ReadFile(const std::string& path) {
  std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, "cannot open reference case file");
  return *std::move(text);
}

}  // namespace

std::string_view ToString(Provenance p) {
  switch (p) {
    case Provenance::kPublished: return "published";
    case Provenance::kReconstructed: return "reconstructed";
    case Provenance::kAssumed: return "assumed";
  }
  return "assumed";
}

ReferenceCase::ReferenceCase(std::vector<ReferenceEntry> entries, std::string source_path)
    : entries_(std::move(entries)), source_path_(std::move(source_path)) {}

bool ReferenceCase::Has(std::string_view key) const {
  for (const auto& e : entries_)
    if (e.key == key) return true;
  return false;
}

const ReferenceEntry& ReferenceCase::Entry(std::string_view key) const {
  for (const auto& e : entries_)
    if (e.key == key) return e;
  throw InputError::Key(source_path_, 0, std::string(key), "", "missing reference-case entry");
}

double ReferenceCase::Number(std::string_view key) const {
  const ReferenceEntry& e = Entry(key);
  if (e.kind != ReferenceEntry::Kind::kNumber)
    throw InputError::Key(source_path_, e.line, e.key, "", "expected a single number");
  return e.number;
}

const std::vector<double>& ReferenceCase::Array(std::string_view key) const {
  const ReferenceEntry& e = Entry(key);
  if (e.kind != ReferenceEntry::Kind::kArray)
    throw InputError::Key(source_path_, e.line, e.key, "", "expected an array of numbers");
  return e.numbers;
}

const std::string& ReferenceCase::Text(std::string_view key) const {
  const ReferenceEntry& e = Entry(key);
  if (e.kind != ReferenceEntry::Kind::kText)
    throw InputError::Key(source_path_, e.line, e.key, "", "expected text");
  return e.text;
}

const std::vector<std::string>& RequiredReferenceEntries() {
  static const std::vector<std::string> keys = {
      "particle.diameter", "particle.density", "particle.bulk_voidage",
      "bed.solid_load", "bed.static_height", "bed.particle_count",
      "spouting.u_ms_measured", "spouting.u_ms_simulated_paper",
      "spouting.u_ms_deviation_paper", "spouting.u_ms_simulated_xiao_400g",
      "air.density", "air.dynamic_viscosity",
      "geometry.cone_bottom_diameter", "geometry.cone_half_angle", "geometry.cone_height",
      "geometry.column_diameter", "geometry.column_height", "geometry.venturi_inlet_diameter",
      "geometry.venturi_throat_diameter",
      "models.drag", "numerics.solid_dt_fraction_of_rayleigh", "numerics.fluid_dt_over_solid_dt",
      "numerics.simulated_time_per_point", "numerics.averaging_window",
      "bench.wall_plate_material", "bench.ramp_length", "bench.v_groove_half_angle",
      "bench.tilt_rate", "xiao2017.particle_diameter", "xiao2017.particle_density"};
  return keys;
}

ReferenceCase ParseReferenceCase(std::string_view toml_text, const std::string& path) {
  const toml::table root = ParseTomlOrThrow(toml_text, path);
  std::vector<ReferenceEntry> entries;
  Walk(root, "", path, entries);
  ReferenceCase ref(std::move(entries), path);
  for (const auto& key : RequiredReferenceEntries()) {
    if (!ref.Has(key)) throw InputError::Key(path, 0, key, "", "missing required reference-case entry");
  }
  const std::size_t n_loads = ref.Array("bed.solid_load").size();
  for (const auto& key : kPerLoadArrays) {
    const auto& arr = ref.Array(key);
    if (arr.size() != n_loads)
      throw InputError::Key(path, ref.Entry(key).line, key, "",
                            "needs one value per solid load (" + std::to_string(n_loads) + ")");
  }
  return ref;
}

ReferenceCase LoadReferenceCase(const std::string& path) {
  return ParseReferenceCase(ReadFile(path), path);
}

std::string DefaultReferenceCasePath() {
  if (const char* file = std::getenv("DEMCAL_REFERENCE_CASE"); file && *file) return file;
  if (const char* dir = std::getenv("DEMCAL_DATA_DIR"); dir && *dir)
    return (std::filesystem::path(dir) / "reference_case.toml").string();
  return (std::filesystem::path(DEMCAL_SOURCE_TREE) / "experiments_data" / "reference_case.toml").string();
}

const ReferenceCase& DefaultReferenceCase() {
  static const ReferenceCase ref = LoadReferenceCase(DefaultReferenceCasePath());
  return ref;
}

double ReferencePerLoad(const ReferenceCase& ref, std::string_view key, int load_g) {
  const std::vector<double>& loads_kg = ref.Array("bed.solid_load");
  const std::vector<double>& values = ref.Array(key);
  for (std::size_t i = 0; i < loads_kg.size() && i < values.size(); ++i)
    if (std::lround(loads_kg[i] * 1000.0) == load_g) return values[i];
  throw InputError(ref.source_path(), 0, InputError::FieldKind::kKey, std::string(key), std::to_string(load_g) + " g",
                   "no value for this solid load (the reference case has one per load of bed.solid_load)");
}


}  // namespace demcal::calib
