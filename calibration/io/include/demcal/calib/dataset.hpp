// Bench-test datasets: the three CSV contracts (../shared/design.md 5), an
// optional sidecar dataset.toml, readers (with InputError naming file, line
// and column) and writers (used by `demcal synth`).
//
// CSV: `#` comment lines at the top (kept: the header records e.g. the synth
// command), then a header line, then data rows, comma separated. Columns:
//   free_fall       pair,drop_height_m,rebound_height_m          [+ trial]
//     or (bounce train, docs/calibration.md "Bounce trains") pair,bounce,interval_s,trial [+ nominal_drop_height_m]
//   inclined_plane  pair,body_spheres,added_mass_kg,tilt_rate_deg_per_s,slide_angle_deg [+ trial]
//   launch_ramp     pair,ramp_angle_deg,release_height_m,rolling_distance_m [+ trial]
// Column order is free. The measured column (last of each list) may be
// absent: the file then only asks for virtual predictions. If present, every
// row must have a value. Unknown and duplicate columns are errors (typo
// protection). Blank lines are skipped.
// The free-fall form is told apart by the header: a header with `bounce` or
// `interval_s` is a bounce train. Bounce train: interval n (s) is the time
// from impact n to impact n+1 of one drop (trial). Within a trial the pair is
// the same and the bounce numbers are distinct integers >= 1 (any row
// order; a missing bounce, e.g. a row removed as a slip, is predicted
// through by the chain and simply has no row); the lowest bounce's interval is the trial's initial state and must
// be given; the trial needs at least one later bounce; the later intervals
// are all given (measured) or all empty (virtual predictions only). The
// dataset's free_fall rows are the later bounces only (the predicted rows);
// each carries its trial's first interval.
// Rules: pair in {pp, pw}; heights > 0; rebound <= drop height; angles in
// (0, 90) deg; body_spheres integer >= 1; added_mass_kg >= 0;
// tilt_rate_deg_per_s > 0; rolling_distance_m > 0; trial integer >= 0.
//
// Sidecar dataset.toml (next to the CSV; every key optional):
//   description = "text"
//   [particle] diameter_m, density_kg_m3
//   [air]      density_kg_m3, dynamic_viscosity_pa_s
//   [plate]    material          (the wall plate of the pw rows)
//   [ramp]     length_m, v_groove_half_angle_deg
// A missing value falls back to the reference case (reference_case.toml) and
// is listed in Dataset::defaulted (only values the test uses are listed).
#pragma once

#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/calib/reference_case.hpp"

namespace demcal::calib {

enum class Pair { kPp, kPw };
std::string_view ToString(Pair pair);
std::optional<Pair> TryParsePair(std::string_view text);

enum class BenchTest { kFreeFall, kInclinedPlane, kLaunchRamp };
std::string_view ToString(BenchTest test);               // "free_fall", ...
std::optional<BenchTest> TryParseBenchTest(std::string_view text);
// Throws InputError (key 'test', the value, valid names) on an unknown name.
BenchTest ParseBenchTest(std::string_view text);
std::string_view CsvFileName(BenchTest test);            // "free_fall.csv", ...
std::string_view MeasuredColumn(BenchTest test);         // "rebound_height_m", ...
std::string_view FittedCoefficientName(BenchTest test);  // "restitution", "static_friction", "rolling_friction"
// The accepted column lists of a test, for messages ("pair,drop_height_m,... or pair,bounce,...").
std::string AcceptedForms(BenchTest test);
inline constexpr const char* kBounceIntervalColumn = "interval_s";
// Required input columns (without the measured column and trial).
const std::vector<std::string>& InputColumns(BenchTest test);

inline constexpr double kNotMeasured = std::numeric_limits<double>::quiet_NaN();

struct FreeFallRow {
  Pair pair = Pair::kPp;
  double drop_height_m = 0;                  // release height of the sphere bottom above the plate
  double rebound_height_m = kNotMeasured;    // NaN when not measured
  std::optional<int> trial;
  std::size_t source_line = 0;               // line in the CSV (0 if built in code)
  // Bounce-train form (bounce > 0): this row is interval `bounce` of its trial.
  int bounce = 0;                            // 0: drop-height form
  double interval_s = kNotMeasured;          // measured interval (impact n to n+1); NaN when not measured
  double first_interval_s = 0;               // the trial's first interval (its initial state)
  int first_bounce = 1;                      // the bounce number of that first interval
  std::size_t first_source_line = 0;         // its line in the CSV
  double previous_interval_s = kNotMeasured; // measured interval bounce - 1 (NaN when not measured)
  double nominal_drop_height_m = kNotMeasured;  // optional column; NaN when absent
  bool IsBounce() const { return bounce > 0; }
  bool HasMeasurement() const { return IsBounce() ? !std::isnan(interval_s) : !std::isnan(rebound_height_m); }
};

struct InclinedPlaneRow {
  Pair pair = Pair::kPw;
  int body_spheres = 4;                      // spheres glued into the test body
  double added_mass_kg = 0;                  // extra load on the body
  double tilt_rate_deg_per_s = 0;
  double slide_angle_deg = kNotMeasured;     // NaN when not measured
  std::optional<int> trial;
  std::size_t source_line = 0;
  bool HasMeasurement() const { return !std::isnan(slide_angle_deg); }
};

struct LaunchRampRow {
  Pair pair = Pair::kPw;
  double ramp_angle_deg = 0;
  double release_height_m = 0;               // height of the sphere centre above its rest height on the flat
  double rolling_distance_m = kNotMeasured;  // NaN when not measured
  std::optional<int> trial;
  std::size_t source_line = 0;
  bool HasMeasurement() const { return !std::isnan(rolling_distance_m); }
};

// Conditions of the bench tests (sidecar values or reference-case defaults).
struct DatasetConditions {
  std::string description;
  double particle_diameter_m = 0;
  double particle_density_kg_m3 = 0;
  double air_density_kg_m3 = 0;
  double air_dynamic_viscosity_pa_s = 0;
  std::string wall_plate_material;           // material of the plate in pw rows
  double ramp_length_m = 0;
  double v_groove_half_angle_deg = 0;
};

struct Dataset {
  BenchTest test = BenchTest::kFreeFall;
  std::string csv_path;
  std::string sidecar_path;              // empty when there was no dataset.toml
  std::vector<std::string> comments;     // top `#` lines, text after the '#', verbatim
  bool has_measured = false;             // the measured column is present
  bool has_trial = false;
  bool bounce_train = false;             // free fall in the bounce-train form
  bool has_nominal_height = false;       // bounce train with nominal_drop_height_m
  std::vector<FreeFallRow> free_fall;            // filled when test == free_fall
  std::vector<InclinedPlaneRow> inclined_plane;  // ... inclined_plane
  std::vector<LaunchRampRow> launch_ramp;        // ... launch_ramp
  DatasetConditions conditions;
  // Values taken from the reference case because the sidecar lacked them,
  // e.g. "air.density_kg_m3 = 1.159 (reference case 'air.density', assumed)".
  std::vector<std::string> defaulted;

  std::size_t RowCount() const;
  // The measured column of this dataset's form (interval_s for a bounce train).
  std::string_view Measured() const;
  // Unit of the observable: "m", "deg" or "s".
  std::string_view Unit() const;
};

// `path` is a CSV file, or a folder holding CsvFileName(test). The sidecar is
// dataset.toml in the CSV's folder. Defaults come from `defaults`, or from
// DefaultReferenceCase() (read only if a value is missing). Throws InputError.
Dataset LoadDataset(BenchTest test, const std::string& path);
Dataset LoadDataset(BenchTest test, const std::string& path, const ReferenceCase& defaults);

// Rows and comments only (conditions untouched, no sidecar). Throws InputError.
Dataset ParseDatasetCsv(BenchTest test, std::string_view csv_text,
                        const std::string& path_for_messages);

// Sidecar text -> conditions; missing values from `defaults`, recorded in
// *defaulted (those `test` uses). Throws InputError.
DatasetConditions ParseSidecar(std::string_view toml_text, const std::string& path_for_messages,
                               BenchTest test, const ReferenceCase& defaults,
                               std::vector<std::string>* defaulted);
// All conditions from the reference case (no sidecar); all recorded.
DatasetConditions DefaultConditions(BenchTest test, const ReferenceCase& defaults,
                                    std::vector<std::string>* defaulted);

// Writers. The CSV has the comment lines, a header (trial column if
// has_trial, measured column if has_measured) and the rows in shortest
// round-trip number form: ParseDatasetCsv(ToCsv(d)) gives the same rows.
std::string ToCsv(const Dataset& dataset);
std::string SidecarToToml(const DatasetConditions& conditions);
// `path` is a .csv file or an existing folder (then CsvFileName(test) in it).
// Throws InputError when the file cannot be written. Returns the CSV path.
std::string WriteDatasetCsv(const Dataset& dataset, const std::string& path);
void WriteSidecar(const DatasetConditions& conditions, const std::string& toml_path);

}  // namespace demcal::calib
