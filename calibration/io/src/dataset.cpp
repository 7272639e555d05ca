#include "demcal/calib/dataset.hpp"
#include "demcal/dem/durable_file.hpp"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/toml_input.hpp"
#include "demcal/calib/number_format.hpp"
#include "demcal/calib/text_file.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;

constexpr const char* kSidecarName = "dataset.toml";

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

std::string_view Trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string> SplitFields(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    std::size_t comma = line.find(',', start);
    std::string_view field =
        line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    out.emplace_back(Trim(field));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

// One data row being read: gives typed cells with messages naming the column.
class RowReader {
 public:
  RowReader(const std::string& path, std::size_t line, const std::vector<std::string>& fields,
            const std::map<std::string, std::size_t>& index)
      : path_(path), line_(line), fields_(fields), index_(index) {}

  bool HasColumn(const std::string& column) const { return index_.count(column) > 0; }
  const std::string& Cell(const std::string& column) const { return fields_[index_.at(column)]; }

  double Number(const std::string& column) const {
    const std::string& cell = Cell(column);
    if (cell.empty()) Fail(column, "missing value");
    std::string_view text = cell;
    if (text.front() == '+') text.remove_prefix(1);
    double v = 0;
    auto res = std::from_chars(text.data(), text.data() + text.size(), v);
    if (res.ec != std::errc() || res.ptr != text.data() + text.size() || !std::isfinite(v)) {
      Fail(column, "not a number");
    }
    return v;
  }

  int Integer(const std::string& column) const {
    const std::string& cell = Cell(column);
    if (cell.empty()) Fail(column, "missing value");
    std::string_view text = cell;
    if (text.front() == '+') text.remove_prefix(1);
    int v = 0;
    auto res = std::from_chars(text.data(), text.data() + text.size(), v);
    if (res.ec != std::errc() || res.ptr != text.data() + text.size()) Fail(column, "not an integer");
    return v;
  }

  Pair PairCell() const {
    auto p = TryParsePair(Cell("pair"));
    if (!p) Fail("pair", "unknown pair (valid: pp, pw)");
    return *p;
  }

  std::optional<int> Trial() const {
    if (!HasColumn("trial") || Cell("trial").empty()) return std::nullopt;
    int t = Integer("trial");
    if (t < 0) Fail("trial", "must be a non-negative integer");
    return t;
  }

  double Positive(const std::string& column) const {
    double v = Number(column);
    if (!(v > 0)) Fail(column, v < 0 ? "must be > 0 (negative height or length)" : "must be > 0");
    return v;
  }
  double NonNegative(const std::string& column) const {
    double v = Number(column);
    if (!(v >= 0)) Fail(column, "must be >= 0");
    return v;
  }
  double AngleDeg(const std::string& column) const {
    double v = Number(column);
    if (!(v > 0 && v < 90)) Fail(column, "must be in (0, 90) deg");
    return v;
  }

  [[noreturn]] void Fail(const std::string& column, const std::string& rule) const {
    throw InputError::Column(path_, line_, column, Cell(column), rule);
  }

 private:
  const std::string& path_;
  std::size_t line_;
  const std::vector<std::string>& fields_;
  const std::map<std::string, std::size_t>& index_;
};

void ReadRow(BenchTest test, const RowReader& r, std::size_t line, bool has_measured,
             Dataset& out) {
  const std::string measured(MeasuredColumn(test));
  switch (test) {
    case BenchTest::kFreeFall: {
      FreeFallRow row;
      row.pair = r.PairCell();
      row.drop_height_m = r.Positive("drop_height_m");
      if (has_measured) {
        row.rebound_height_m = r.Positive(measured);
        if (row.rebound_height_m > row.drop_height_m) {
          r.Fail(measured, "rebound above drop height (drop_height_m = " +
                               FormatNumberForMessage(row.drop_height_m) + ")");
        }
      }
      row.trial = r.Trial();
      row.source_line = line;
      out.free_fall.push_back(row);
      break;
    }
    case BenchTest::kInclinedPlane: {
      InclinedPlaneRow row;
      row.pair = r.PairCell();
      row.body_spheres = r.Integer("body_spheres");
      if (row.body_spheres < 1) r.Fail("body_spheres", "must be an integer >= 1");
      row.added_mass_kg = r.NonNegative("added_mass_kg");
      row.tilt_rate_deg_per_s = r.Positive("tilt_rate_deg_per_s");
      if (has_measured) row.slide_angle_deg = r.AngleDeg(measured);
      row.trial = r.Trial();
      row.source_line = line;
      out.inclined_plane.push_back(row);
      break;
    }
    case BenchTest::kLaunchRamp: {
      LaunchRampRow row;
      row.pair = r.PairCell();
      row.ramp_angle_deg = r.AngleDeg("ramp_angle_deg");
      row.release_height_m = r.Positive("release_height_m");
      if (has_measured) row.rolling_distance_m = r.Positive(measured);
      row.trial = r.Trial();
      row.source_line = line;
      out.launch_ramp.push_back(row);
      break;
    }
  }
}

// A bounce-train line as read (grouped into trials afterwards).
struct RawBounce {
  Pair pair = Pair::kPp;
  int bounce = 0;
  double interval_s = kNotMeasured;
  int trial = 0;
  double nominal_drop_height_m = kNotMeasured;
  std::size_t line = 0;
  std::string pair_text, interval_text;
};

RawBounce ReadBounceRow(const RowReader& r, std::size_t line) {
  RawBounce b;
  b.pair = r.PairCell();
  b.pair_text = r.Cell("pair");
  b.bounce = r.Integer("bounce");
  if (b.bounce < 1) r.Fail("bounce", "must be an integer >= 1");
  b.interval_text = r.Cell(kBounceIntervalColumn);
  if (!b.interval_text.empty()) b.interval_s = r.Positive(kBounceIntervalColumn);
  if (r.Cell("trial").empty()) r.Fail("trial", "missing value (a bounce train needs the trial of every row)");
  b.trial = *r.Trial();
  if (r.HasColumn("nominal_drop_height_m")) b.nominal_drop_height_m = r.Positive("nominal_drop_height_m");
  b.line = line;
  return b;
}

// Groups the lines into trials, checks them and fills out.free_fall with the
// later bounces (file order).
void FinishBounceTrain(const std::vector<RawBounce>& raw, const std::string& path, Dataset& out) {
  std::map<int, std::vector<std::size_t>> trials;  // trial -> indices into raw
  for (std::size_t k = 0; k < raw.size(); ++k) trials[raw[k].trial].push_back(k);
  std::map<int, std::size_t> first_of;  // trial -> raw index of its first interval
  for (auto& [trial, idx] : trials) {
    const RawBounce& head = raw[idx.front()];
    std::map<int, std::size_t> by_bounce;
    for (std::size_t k : idx) {
      const RawBounce& b = raw[k];
      if (b.pair != head.pair)
        throw InputError::Column(path, b.line, "pair", b.pair_text,
                                 "trial " + std::to_string(trial) + " has pair " + std::string(ToString(head.pair)) +
                                     " at line " + std::to_string(head.line) + ": one pair per trial");
      if (by_bounce.count(b.bounce))
        throw InputError::Column(path, b.line, "bounce", std::to_string(b.bounce),
                                 "duplicate bounce in trial " + std::to_string(trial) + " (also at line " +
                                     std::to_string(raw[by_bounce[b.bounce]].line) + ")");
      by_bounce[b.bounce] = k;
    }
    const RawBounce& first = raw[by_bounce.begin()->second];
    if (by_bounce.size() < 2)
      throw InputError::Column(path, first.line, "trial", std::to_string(trial),
                               "a bounce train needs at least two intervals per trial (the first is the initial state)");
    if (std::isnan(first.interval_s))
      throw InputError::Column(path, first.line, kBounceIntervalColumn, "",
                               "missing value: the first interval of trial " + std::to_string(trial) +
                                   " is its initial state and must be given");
    first_of[trial] = by_bounce.begin()->second;
  }
  // Later intervals: all measured or all empty.
  const RawBounce* given = nullptr;
  const RawBounce* empty = nullptr;
  for (std::size_t k = 0; k < raw.size(); ++k) {
    if (first_of.at(raw[k].trial) == k) continue;
    (std::isnan(raw[k].interval_s) ? empty : given) = &raw[k];
    if (given && empty) {
      const RawBounce* late = given->line > empty->line ? given : empty;
      const RawBounce* early = late == given ? empty : given;
      throw InputError::Column(path, late->line, kBounceIntervalColumn, late->interval_text,
                               std::string(std::isnan(late->interval_s) ? "missing value" : "unexpected value") +
                                   ": later intervals must be all given or all empty (line " +
                                   std::to_string(early->line) + (std::isnan(early->interval_s) ? " has none)" : " has one)"));
    }
  }
  out.has_measured = given != nullptr;
  for (std::size_t k = 0; k < raw.size(); ++k) {
    const RawBounce& b = raw[k];
    const std::size_t fk = first_of.at(b.trial);
    if (fk == k) continue;
    const RawBounce& f = raw[fk];
    FreeFallRow row;
    row.pair = b.pair;
    row.bounce = b.bounce;
    row.interval_s = b.interval_s;
    row.trial = b.trial;
    row.source_line = b.line;
    row.first_interval_s = f.interval_s;
    row.first_bounce = f.bounce;
    row.first_source_line = f.line;
    row.nominal_drop_height_m = b.nominal_drop_height_m;
    for (std::size_t j : trials.at(b.trial))
      if (raw[j].bounce == b.bounce - 1) row.previous_interval_s = raw[j].interval_s;
    out.free_fall.push_back(row);
  }
}

// ---------- sidecar ----------

struct SidecarValue {
  const char* table;
  const char* key;
  const char* reference_key;
  bool is_text;
};

// Which tests use a condition (for the `defaulted` report).
bool UsedBy(BenchTest test, std::string_view table) {
  if (table == "air") return test != BenchTest::kInclinedPlane;
  if (table == "ramp") return test == BenchTest::kLaunchRamp;
  return true;
}

const std::vector<SidecarValue>& SidecarValues() {
  static const std::vector<SidecarValue> values = {
      {"particle", "diameter_m", "particle.diameter", false},
      {"particle", "density_kg_m3", "particle.density", false},
      {"air", "density_kg_m3", "air.density", false},
      {"air", "dynamic_viscosity_pa_s", "air.dynamic_viscosity", false},
      {"plate", "material", "bench.wall_plate_material", true},
      {"ramp", "length_m", "bench.ramp_length", false},
      {"ramp", "v_groove_half_angle_deg", "bench.v_groove_half_angle", false},
  };
  return values;
}

double* NumberField(DatasetConditions& c, std::string_view table, std::string_view key) {
  if (table == "particle" && key == "diameter_m") return &c.particle_diameter_m;
  if (table == "particle" && key == "density_kg_m3") return &c.particle_density_kg_m3;
  if (table == "air" && key == "density_kg_m3") return &c.air_density_kg_m3;
  if (table == "air" && key == "dynamic_viscosity_pa_s") return &c.air_dynamic_viscosity_pa_s;
  if (table == "ramp" && key == "length_m") return &c.ramp_length_m;
  if (table == "ramp" && key == "v_groove_half_angle_deg") return &c.v_groove_half_angle_deg;
  return nullptr;
}

// nullopt when fine, else the rule.
std::optional<std::string> SidecarRule(std::string_view table, std::string_view key, double v) {
  if (table == "particle" && key == "diameter_m" && !(v > 0 && v < 1)) return "must be in (0, 1) m";
  if (table == "particle" && key == "density_kg_m3" && !(v > 0)) return "must be > 0";
  if (table == "air" && !(v >= 0)) return "must be >= 0";
  if (table == "ramp" && key == "length_m" && !(v > 0)) return "must be > 0";
  if (table == "ramp" && key == "v_groove_half_angle_deg" && !(v > 0 && v <= 90))
    return "must be in (0, 90] deg (90: flat track, no groove)";
  return std::nullopt;
}

void FillDefault(DatasetConditions& c, const SidecarValue& sv, BenchTest test,
                 const ReferenceCase& defaults, std::vector<std::string>* defaulted) {
  const ReferenceEntry& e = defaults.Entry(sv.reference_key);
  std::string shown;
  if (sv.is_text) {
    c.wall_plate_material = defaults.Text(sv.reference_key);
    shown = "\"" + c.wall_plate_material + "\"";
  } else {
    double v = defaults.Number(sv.reference_key);
    *NumberField(c, sv.table, sv.key) = v;
    shown = FormatNumberForMessage(v);
  }
  if (defaulted && UsedBy(test, sv.table)) {
    defaulted->push_back(std::string(sv.table) + "." + sv.key + " = " + shown +
                         " (reference case '" + sv.reference_key + "', " +
                         std::string(ToString(e.status)) + ")");
  }
}

std::string ReadTextFile(const std::string& path, const char* what) {
  std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, std::string("cannot open ") + what);
  return *std::move(text);
}

void WriteTextFile(const std::string& path, const std::string& text) {
  try {
    dem::WriteFileAtomically(path, text);  // temporary name, fsync, rename
  } catch (const std::runtime_error& e) {
    throw InputError::File(path, 0, std::string("cannot write file: ") + e.what());
  }
}

}  // namespace

// ---------- names ----------

std::string_view ToString(Pair pair) { return pair == Pair::kPp ? "pp" : "pw"; }

std::optional<Pair> TryParsePair(std::string_view text) {
  if (text == "pp") return Pair::kPp;
  if (text == "pw") return Pair::kPw;
  return std::nullopt;
}

std::string_view ToString(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return "free_fall";
    case BenchTest::kInclinedPlane: return "inclined_plane";
    case BenchTest::kLaunchRamp: return "launch_ramp";
  }
  return "free_fall";
}

std::optional<BenchTest> TryParseBenchTest(std::string_view text) {
  if (text == "free_fall") return BenchTest::kFreeFall;
  if (text == "inclined_plane") return BenchTest::kInclinedPlane;
  if (text == "launch_ramp") return BenchTest::kLaunchRamp;
  return std::nullopt;
}

BenchTest ParseBenchTest(std::string_view text) {
  if (auto t = TryParseBenchTest(text)) return *t;
  throw InputError::Key("", 0, "test", "\"" + std::string(text) + "\"",
                        "unknown bench test (valid: free_fall, inclined_plane, launch_ramp)");
}

std::string_view CsvFileName(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return "free_fall.csv";
    case BenchTest::kInclinedPlane: return "inclined_plane.csv";
    case BenchTest::kLaunchRamp: return "launch_ramp.csv";
  }
  return "free_fall.csv";
}

std::string_view FittedCoefficientName(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return "restitution";
    case BenchTest::kInclinedPlane: return "static_friction";
    case BenchTest::kLaunchRamp:
    default: return "rolling_friction";
  }
}

std::string_view MeasuredColumn(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return "rebound_height_m";
    case BenchTest::kInclinedPlane: return "slide_angle_deg";
    case BenchTest::kLaunchRamp: return "rolling_distance_m";
  }
  return "rebound_height_m";
}

std::string AcceptedForms(BenchTest test) {
  std::string s;
  for (const auto& c : InputColumns(test)) s += c + ",";
  s += std::string(MeasuredColumn(test)) + "[,trial]";
  if (test == BenchTest::kFreeFall) s += " or pair,bounce,interval_s,trial[,nominal_drop_height_m]";
  return s;
}

std::string_view Dataset::Measured() const {
  return test == BenchTest::kFreeFall && bounce_train ? std::string_view(kBounceIntervalColumn) : MeasuredColumn(test);
}

std::string_view Dataset::Unit() const {
  if (test == BenchTest::kInclinedPlane) return "deg";
  return test == BenchTest::kFreeFall && bounce_train ? "s" : "m";
}

const std::vector<std::string>& InputColumns(BenchTest test) {
  static const std::vector<std::string> ff = {"pair", "drop_height_m"};
  static const std::vector<std::string> ip = {"pair", "body_spheres", "added_mass_kg",
                                              "tilt_rate_deg_per_s"};
  static const std::vector<std::string> lr = {"pair", "ramp_angle_deg", "release_height_m"};
  switch (test) {
    case BenchTest::kFreeFall: return ff;
    case BenchTest::kInclinedPlane: return ip;
    case BenchTest::kLaunchRamp: return lr;
  }
  return ff;
}

std::size_t Dataset::RowCount() const {
  switch (test) {
    case BenchTest::kFreeFall: return free_fall.size();
    case BenchTest::kInclinedPlane: return inclined_plane.size();
    case BenchTest::kLaunchRamp: return launch_ramp.size();
  }
  return 0;
}

// ---------- reading ----------

namespace {

// The header line: the form (a bounce train when a bounce column is there),
// every column known and given once, the required ones present, and which
// optional columns are given.
void ReadHeader(BenchTest test, std::string_view line, std::size_t line_no, const std::string& path,
                std::vector<std::string>& header, std::map<std::string, std::size_t>& index, Dataset& out) {
  std::vector<std::string> allowed = InputColumns(test);
  allowed.emplace_back(MeasuredColumn(test));
  allowed.emplace_back("trial");
  std::vector<std::string> required = InputColumns(test);
  header = SplitFields(line);
  if (test == BenchTest::kFreeFall) {
    for (const auto& h : header) out.bounce_train = out.bounce_train || h == "bounce" || h == kBounceIntervalColumn;
    if (out.bounce_train) {
      allowed = {"pair", "bounce", kBounceIntervalColumn, "trial", "nominal_drop_height_m"};
      required = {"pair", "bounce", kBounceIntervalColumn, "trial"};
    }
  }
  const std::string forms = test == BenchTest::kFreeFall ? "; accepted forms: " + AcceptedForms(test) : "";
  for (std::size_t i = 0; i < header.size(); ++i) {
    const std::string& name = header[i];
    bool known = false;
    for (const auto& a : allowed) known = known || a == name;
    if (!known) {
      throw InputError(path, line_no, InputError::FieldKind::kColumn, name, "",
                       "unknown column for " + std::string(ToString(test)) +
                           " (allowed: " + Join(allowed) + forms + ")");
    }
    if (index.count(name)) {
      throw InputError(path, line_no, InputError::FieldKind::kColumn, name, "",
                       "duplicate column");
    }
    index[name] = i;
  }
  for (const auto& req : required) {
    if (!index.count(req)) {
      throw InputError(path, line_no, InputError::FieldKind::kColumn, req, "",
                       "missing required column (header has: " + Join(header) + forms + ")");
    }
  }
  out.has_measured = index.count(std::string(MeasuredColumn(test))) > 0;
  out.has_trial = index.count("trial") > 0;
  out.has_nominal_height = out.bounce_train && index.count("nominal_drop_height_m") > 0;
}

}  // namespace

Dataset ParseDatasetCsv(BenchTest test, std::string_view text, const std::string& path) {
  Dataset out;
  out.test = test;
  out.csv_path = path;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // UTF-8 BOM

  std::vector<RawBounce> raw_bounces;
  std::map<std::string, std::size_t> index;
  std::vector<std::string> header;
  std::size_t header_line = 0;
  std::size_t line_no = 0;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    std::size_t nl = text.find('\n', pos);
    std::string_view raw = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
    pos = (nl == std::string_view::npos) ? text.size() + 1 : nl + 1;
    ++line_no;
    if (!raw.empty() && raw.back() == '\r') raw.remove_suffix(1);
    std::string_view line = Trim(raw);
    if (line.empty()) continue;
    if (line.front() == '#') {
      if (header_line == 0) out.comments.emplace_back(raw.substr(raw.find('#') + 1));
      continue;  // later comment lines are skipped
    }
    if (header_line == 0) {
      header_line = line_no;
      ReadHeader(test, line, line_no, path, header, index, out);
      continue;
    }
    std::vector<std::string> fields = SplitFields(line);
    if (fields.size() != header.size()) {
      throw InputError::File(path, line_no,
                             "wrong number of fields: expected " + std::to_string(header.size()) +
                                 " (" + Join(header) + "), got " + std::to_string(fields.size()));
    }
    RowReader reader(path, line_no, fields, index);
    if (out.bounce_train) {
      raw_bounces.push_back(ReadBounceRow(reader, line_no));
    } else {
      ReadRow(test, reader, line_no, out.has_measured, out);
    }
  }
  if (header_line == 0) throw InputError::File(path, 0, "empty file: no header line and no data rows");
  if (out.bounce_train && !raw_bounces.empty()) FinishBounceTrain(raw_bounces, path, out);
  if (out.RowCount() == 0)
    throw InputError::File(path, header_line, "no data rows after the header");
  return out;
}

DatasetConditions DefaultConditions(BenchTest test, const ReferenceCase& defaults,
                                    std::vector<std::string>* defaulted) {
  DatasetConditions c;
  for (const auto& sv : SidecarValues()) FillDefault(c, sv, test, defaults, defaulted);
  return c;
}

DatasetConditions ParseSidecar(std::string_view toml_text, const std::string& path, BenchTest test,
                               const ReferenceCase& defaults, std::vector<std::string>* defaulted) {
  const toml::table root = ParseTomlOrThrow(toml_text, path);
  DatasetConditions c;
  const std::vector<std::string> tables = {"particle", "air", "plate", "ramp"};
  for (auto&& [k, node] : root) {
    const std::string key(k.str());
    const std::size_t line = k.source().begin.line;
    if (key == "description") {
      if (!node.is_string()) throw InputError::Key(path, line, key, "", "must be a string");
      c.description = *node.value<std::string>();
      continue;
    }
    bool is_table_name = false;
    for (const auto& t : tables) is_table_name = is_table_name || t == key;
    if (!is_table_name) {
      throw InputError::Key(path, line, key, "",
                            "unknown key (allowed: description, particle, air, plate, ramp)");
    }
    const toml::table* table = node.as_table();
    if (!table) throw InputError::Key(path, line, key, "", "must be a table");
    for (auto&& [sk, snode] : *table) {
      const std::string sub(sk.str());
      const std::string dotted = key + "." + sub;
      const std::size_t sline = sk.source().begin.line;
      bool known = false;
      std::vector<std::string> valid;
      for (const auto& sv : SidecarValues()) {
        if (key != sv.table) continue;
        valid.emplace_back(sv.key);
        if (sub == sv.key) known = true;
      }
      if (!known)
        throw InputError::Key(path, sline, dotted, "", "unknown key (allowed here: " + Join(valid) + ")");
      if (key == "plate") {
        if (!snode.is_string() || snode.value<std::string>()->empty())
          throw InputError::Key(path, sline, dotted, "", "must be a non-empty string");
        c.wall_plate_material = *snode.value<std::string>();
        continue;
      }
      if (!snode.is_number()) throw InputError::Key(path, sline, dotted, "", "must be a number");
      const double v = *snode.value<double>();
      if (!std::isfinite(v))
        throw InputError::Key(path, sline, dotted, FormatNumberForMessage(v), "must be finite");
      if (auto rule = SidecarRule(key, sub, v))
        throw InputError::Key(path, sline, dotted, FormatNumberForMessage(v), *rule);
      *NumberField(c, key, sub) = v;
    }
  }
  // Fall back for what the sidecar did not give.
  for (const auto& sv : SidecarValues()) {
    const toml::node* node = root.at_path(std::string(sv.table) + "." + sv.key).node();
    if (!node) FillDefault(c, sv, test, defaults, defaulted);
  }
  return c;
}

Dataset LoadDataset(BenchTest test, const std::string& path, const ReferenceCase& defaults) {
  std::error_code ec;
  std::string csv_path = path;
  if (fs::is_directory(path, ec)) {
    csv_path = (fs::path(path) / CsvFileName(test)).string();
    if (!fs::exists(csv_path, ec)) {
      throw InputError::File(path, 0, "folder has no " + std::string(CsvFileName(test)));
    }
  } else if (!fs::exists(path, ec)) {
    throw InputError::File(path, 0, "no such file or folder");
  }
  Dataset out = ParseDatasetCsv(test, ReadTextFile(csv_path, "data file"), csv_path);
  const fs::path sidecar = fs::path(csv_path).parent_path() / kSidecarName;
  if (fs::exists(sidecar, ec)) {
    out.sidecar_path = sidecar.string();
    out.conditions = ParseSidecar(ReadTextFile(out.sidecar_path, "sidecar"), out.sidecar_path, test,
                                  defaults, &out.defaulted);
  } else {
    out.conditions = DefaultConditions(test, defaults, &out.defaulted);
  }
  return out;
}

Dataset LoadDataset(BenchTest test, const std::string& path) {
  return LoadDataset(test, path, DefaultReferenceCase());
}

// ---------- writing ----------

namespace {
std::string BounceTrainCsv(const Dataset& d) {
  std::ostringstream out;
  for (const auto& c : d.comments) out << "#" << c << "\n";
  out << "pair,bounce,interval_s,trial" << (d.has_nominal_height ? ",nominal_drop_height_m" : "") << "\n";
  std::map<int, bool> written;
  auto line = [&](const FreeFallRow& r, int bounce, double interval) {
    out << ToString(r.pair) << "," << bounce << "," << (std::isnan(interval) ? std::string() : FormatNumber(interval))
        << "," << (r.trial ? std::to_string(*r.trial) : std::string());
    if (d.has_nominal_height)
      out << "," << (std::isnan(r.nominal_drop_height_m) ? std::string() : FormatNumber(r.nominal_drop_height_m));
    out << "\n";
  };
  for (const auto& r : d.free_fall) {
    const int t = r.trial.value_or(0);
    if (!written[t]) {
      line(r, r.first_bounce, r.first_interval_s);
      written[t] = true;
    }
    line(r, r.bounce, d.has_measured ? r.interval_s : kNotMeasured);
  }
  return out.str();
}
}  // namespace

std::string ToCsv(const Dataset& d) {
  if (d.test == BenchTest::kFreeFall && d.bounce_train) return BounceTrainCsv(d);
  std::ostringstream out;
  for (const auto& c : d.comments) out << "#" << c << "\n";
  std::vector<std::string> cols = InputColumns(d.test);
  if (d.has_measured) cols.emplace_back(MeasuredColumn(d.test));
  if (d.has_trial) cols.emplace_back("trial");
  for (std::size_t i = 0; i < cols.size(); ++i) out << (i ? "," : "") << cols[i];
  out << "\n";
  const std::string text = out.str();

  auto measured = [&](double v, std::size_t row) {
    if (std::isnan(v))
      throw std::invalid_argument("ToCsv: row " + std::to_string(row) +
                                  " has no measured value but has_measured is set");
    return FormatNumber(v);
  };
  auto trial = [](const std::optional<int>& t) { return t ? std::to_string(*t) : std::string(); };
  std::ostringstream rows;
  switch (d.test) {
    case BenchTest::kFreeFall:
      for (std::size_t i = 0; i < d.free_fall.size(); ++i) {
        const auto& r = d.free_fall[i];
        rows << ToString(r.pair) << "," << FormatNumber(r.drop_height_m);
        if (d.has_measured) rows << "," << measured(r.rebound_height_m, i);
        if (d.has_trial) rows << "," << trial(r.trial);
        rows << "\n";
      }
      break;
    case BenchTest::kInclinedPlane:
      for (std::size_t i = 0; i < d.inclined_plane.size(); ++i) {
        const auto& r = d.inclined_plane[i];
        rows << ToString(r.pair) << "," << r.body_spheres << "," << FormatNumber(r.added_mass_kg)
             << "," << FormatNumber(r.tilt_rate_deg_per_s);
        if (d.has_measured) rows << "," << measured(r.slide_angle_deg, i);
        if (d.has_trial) rows << "," << trial(r.trial);
        rows << "\n";
      }
      break;
    case BenchTest::kLaunchRamp:
      for (std::size_t i = 0; i < d.launch_ramp.size(); ++i) {
        const auto& r = d.launch_ramp[i];
        rows << ToString(r.pair) << "," << FormatNumber(r.ramp_angle_deg) << ","
             << FormatNumber(r.release_height_m);
        if (d.has_measured) rows << "," << measured(r.rolling_distance_m, i);
        if (d.has_trial) rows << "," << trial(r.trial);
        rows << "\n";
      }
      break;
  }
  return text + rows.str();
}

std::string SidecarToToml(const DatasetConditions& c) {
  auto quote = [](const std::string& s) {
    std::string out = "\"";
    for (char ch : s) {
      if (ch == '"' || ch == '\\') out += '\\';
      out += ch;
    }
    return out + "\"";
  };
  auto num = [](double v) {
    std::string s = FormatNumber(v);
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  };
  std::ostringstream out;
  if (!c.description.empty()) out << "description = " << quote(c.description) << "\n\n";
  out << "[particle]\n"
      << "diameter_m = " << num(c.particle_diameter_m) << "\n"
      << "density_kg_m3 = " << num(c.particle_density_kg_m3) << "\n\n"
      << "[air]\n"
      << "density_kg_m3 = " << num(c.air_density_kg_m3) << "\n"
      << "dynamic_viscosity_pa_s = " << num(c.air_dynamic_viscosity_pa_s) << "\n\n"
      << "[plate]\n"
      << "material = " << quote(c.wall_plate_material) << "\n\n"
      << "[ramp]\n"
      << "length_m = " << num(c.ramp_length_m) << "\n"
      << "v_groove_half_angle_deg = " << num(c.v_groove_half_angle_deg) << "\n";
  return out.str();
}

std::string WriteDatasetCsv(const Dataset& dataset, const std::string& path) {
  std::error_code ec;
  std::string csv_path = path;
  if (fs::is_directory(path, ec)) csv_path = (fs::path(path) / CsvFileName(dataset.test)).string();
  WriteTextFile(csv_path, ToCsv(dataset));
  return csv_path;
}

void WriteSidecar(const DatasetConditions& conditions, const std::string& toml_path) {
  WriteTextFile(toml_path, SidecarToToml(conditions));
}

}  // namespace demcal::calib
