// Parameter sets: the contact coefficients (and the particle they belong to)
// that a virtual bench test or a spouted-bed run uses. File format: TOML, as
// in ../shared/design.md 5; see docs/data.md for every key and its default.
//
// Required keys (a missing one throws InputError naming it; never defaulted):
//   name, provenance,
//   particle.diameter_m, particle.density_kg_m3,
//   pp.restitution, pp.static_friction, pp.rolling_friction,
//   pw.restitution, pw.static_friction, pw.rolling_friction
// Optional tables (documented defaults in ContactModelChoice):
//   [contact]      model choices and stiffness
//   [std.pp] [std.pw]  one standard deviation of each coefficient (all three)
//   [mechanisms]   open table: mechanism parameter name -> number
//   [notes]        open table: key -> text (e.g. per-value provenance)
//   wall_material  top-level string, default "acrylic"
// Any other key is an error (typo protection); [mechanisms] and [notes] are
// the only open tables.
//
// Validation rules (InputError message names key, value and rule):
//   restitution in (0, 1]; static_friction >= 0; rolling_friction >= 0;
//   particle.diameter_m in (0, 1) m; particle.density_kg_m3 > 0;
//   contact.normal_model in {linear, hertz_tsuji, hertz_kuwabara_kono};
//   contact.rolling_model in {A, B, C}; stiffnesses and speeds as below.
#pragma once

#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace demcal::calib {

// The three coefficients of one contact pair (dimensionless).
// rolling_friction is the constant-torque (Ai et al. 2011 model A/B/C) rolling
// coefficient: torque magnitude = rolling_friction * |F_n| * R_eff.
struct PairCoefficients {
  double restitution = 0;        // normal coefficient of restitution, (0, 1]
  double static_friction = 0;    // Coulomb sliding limit |F_t| <= mu_s |F_n|
  double rolling_friction = 0;   // dimensionless rolling resistance coefficient
  bool operator==(const PairCoefficients&) const = default;
};

// Optional [contact] table. Defaults are documented here and in docs/data.md.
struct ContactModelChoice {
  // linear | hertz_tsuji | hertz_kuwabara_kono
  std::string normal_model = "linear";
  // A (constant directional torque) | B (A plus viscous torque) |
  // C (elastic-plastic spring-dashpot, EPSD), naming of Ai, Chen, Rotter & Ooi,
  // Powder Technol. 206 (2011) 269-282.
  std::string rolling_model = "A";
  // Linear law spring K (N/m). 0 = derive from young_modulus_pa with the
  // LIGGGHTS hooke convention at characteristic_velocity_m_s.
  double normal_stiffness_n_m = 0;
  // Assumed (same as the shared LIGGGHTS benchmark inputs, shared/bench/liggghts
  // beside the repository, not in it).
  double young_modulus_pa = 5.0e6;
  double poisson_ratio = 0.35;              // in (-1, 0.5)
  double tangential_stiffness_ratio = 2.0 / 7.0;  // k_t / k_n, in (0, 1]
  double characteristic_velocity_m_s = 2.0; // > 0; for linear K from E (hooke)
  double kk_reference_speed_m_s = 1.0;      // > 0; Kuwabara-Kono: `restitution` holds here
  // Model B viscous part, in seconds: extra torque magnitude
  // c_B * |F_n| * R_eff * |omega_rel| (so c_B*|omega_rel| acts as an added
  // rolling coefficient). >= 0; ignored by models A and C.
  double viscous_rolling_coefficient = 0.0;
  bool operator==(const ContactModelChoice&) const = default;
};

// One standard deviation per coefficient ([std.pp], [std.pw]).
struct Uncertainty {
  PairCoefficients pp_std;
  PairCoefficients pw_std;
  bool present = false;  // true whenever read from a file or set by a fit
  bool operator==(const Uncertainty&) const = default;
};

struct ParticleProps {
  double diameter_m = 0;       // (0, 1) m
  double density_kg_m3 = 0;    // > 0
  bool operator==(const ParticleProps&) const = default;
};

struct ParameterSet {
  std::string name;
  std::string provenance;            // "measured: ...", "assumed: why", ...
  ParticleProps particle;
  PairCoefficients pp;               // particle-particle
  PairCoefficients pw;               // particle-wall
  ContactModelChoice contact;
  std::optional<Uncertainty> uncertainty;     // TOML [std.pp] / [std.pw]
  std::string wall_material = "acrylic";
  std::map<std::string, double> mechanisms;   // TOML [mechanisms] (open)
  std::map<std::string, std::string> notes;   // TOML [notes] (open)
  std::string source_path;           // file it was read from; not written by ToToml
  bool operator==(const ParameterSet&) const = default;
};

// Valid names, for messages and command-line help.
const std::vector<std::string>& NormalModelNames();   // linear, hertz_tsuji, hertz_kuwabara_kono
const std::vector<std::string>& RollingModelNames();  // A, B, C

// Reads and validates a parameter set. Throws InputError (file, line, key,
// value, rule) on a missing file, TOML syntax error, missing required key,
// unknown key, wrong type or broken rule.
ParameterSet LoadParameterSet(const std::string& path);
// The shipped measured set (parameter_sets/measured.toml beside
// DefaultReferenceCasePath(): the source tree's experiments_data/ unless
// DEMCAL_DATA_DIR says otherwise): the default of every command's --params,
// wherever the command is run from.
std::string DefaultMeasuredParameterSetPath();
ParameterSet ParseParameterSet(std::string_view toml_text, const std::string& path_for_messages);

// Checks the rules above on a set built in code (e.g. a fit result); throws
// InputError with file = set.source_path and line 0.
void ValidateParameterSet(const ParameterSet& set);

// TOML text that ParseParameterSet reads back to an equal set (all numbers
// are written in shortest round-trip form). [contact] is always written.
std::string ToToml(const ParameterSet& set);

// The set as text attributes for the root group of an HDF5 output
// (dem::FileAttributes): parameter_set_name, parameter_set_path (the file it
// was read from; "" for a set built in code) and parameter_set_toml (ToToml:
// the whole set as the run used it, which ParseParameterSet reads back).
std::vector<std::pair<std::string, std::string>> ParameterSetAttributes(const ParameterSet& set);

}  // namespace demcal::calib
