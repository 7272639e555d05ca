#include "demcal/calib/parameter_set.hpp"

#include <toml++/toml.h>

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/toml_input.hpp"
#include "demcal/calib/number_format.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/calib/reference_case.hpp"

namespace demcal::calib {
namespace {

// ---------- TOML reading helpers (positions from toml++ go into messages) ----------

std::size_t LineOf(const toml::node& node) { return node.source().begin.line; }

std::string Join(const std::vector<std::string>& names) {
  std::string out;
  for (std::size_t i = 0; i < names.size(); ++i) out += (i ? ", " : "") + names[i];
  return out;
}

std::string QuoteToml(std::string_view text) {
  std::string out = "\"";
  for (char c : text) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\t': out += "\\t"; break;
      case '\r': out += "\\r"; break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char buf[8];
          std::snprintf(buf, sizeof(buf), "\\u%04x", static_cast<unsigned>(c));
          out += buf;
        } else {
          out += c;
        }
    }
  }
  return out + "\"";
}

std::string Repr(const toml::node& node) {
  if (auto d = node.value<double>(); d && node.is_number()) return FormatNumberForMessage(*d);
  if (auto s = node.value<std::string>(); s && node.is_string()) return QuoteToml(*s);
  if (auto b = node.value<bool>(); b && node.is_boolean()) return *b ? "true" : "false";
  if (node.is_table()) return "{...}";
  if (node.is_array()) return "[...]";
  return "<value>";
}

std::string Dotted(const std::string& prefix, std::string_view key) {
  return prefix.empty() ? std::string(key) : prefix + "." + std::string(key);
}

class Reader {
 public:
  explicit Reader(std::string path) : path_(std::move(path)) {}
  const std::string& path() const { return path_; }

  // Rejects keys of `table` that are not in `allowed`.
  void CheckKeys(const toml::table& table, const std::string& prefix,
                 const std::vector<std::string>& allowed) const {
    for (auto&& [key, node] : table) {
      bool ok = false;
      for (const auto& a : allowed) ok = ok || key.str() == a;
      if (!ok) {
        throw InputError::Key(path_, key.source().begin.line, Dotted(prefix, key.str()), "",
                              "unknown key (allowed here: " + Join(allowed) + ")");
      }
    }
  }

  const toml::table* OptionalTable(const toml::table& parent, const std::string& prefix,
                                   std::string_view key) const {
    const toml::node* node = parent.get(key);
    if (!node) return nullptr;
    if (!node->is_table()) {
      throw InputError::Key(path_, LineOf(*node), Dotted(prefix, key), Repr(*node),
                            "must be a table");
    }
    return node->as_table();
  }

  const toml::table& RequiredTable(const toml::table& parent, const std::string& prefix,
                                   std::string_view key, std::size_t parent_line) const {
    const toml::table* t = OptionalTable(parent, prefix, key);
    if (!t) {
      throw InputError::Key(path_, parent_line, Dotted(prefix, key), "",
                            "missing required table");
    }
    return *t;
  }

  // Number (integer or float), finite. Returns nullopt when absent.
  std::optional<double> OptionalNumber(const toml::table& table, const std::string& prefix,
                                       std::string_view key, std::size_t* line_out) const {
    const toml::node* node = table.get(key);
    if (!node) return std::nullopt;
    if (!node->is_number()) {
      throw InputError::Key(path_, LineOf(*node), Dotted(prefix, key), Repr(*node),
                            "must be a number");
    }
    double v = *node->value<double>();
    if (!std::isfinite(v)) {
      throw InputError::Key(path_, LineOf(*node), Dotted(prefix, key), Repr(*node),
                            "must be a finite number");
    }
    if (line_out) *line_out = LineOf(*node);
    return v;
  }

  double RequiredNumber(const toml::table& table, const std::string& prefix, std::string_view key,
                        std::size_t table_line, std::size_t* line_out) const {
    auto v = OptionalNumber(table, prefix, key, line_out);
    if (!v) {
      throw InputError::Key(path_, table_line, Dotted(prefix, key), "",
                            "missing required key (no default for required physics)");
    }
    return *v;
  }

  std::optional<std::string> OptionalString(const toml::table& table, const std::string& prefix,
                                            std::string_view key, std::size_t* line_out) const {
    const toml::node* node = table.get(key);
    if (!node) return std::nullopt;
    if (!node->is_string()) {
      throw InputError::Key(path_, LineOf(*node), Dotted(prefix, key), Repr(*node),
                            "must be a string");
    }
    if (line_out) *line_out = LineOf(*node);
    return *node->value<std::string>();
  }

  std::string RequiredString(const toml::table& table, const std::string& prefix,
                             std::string_view key, std::size_t table_line) const {
    std::size_t line = 0;
    auto v = OptionalString(table, prefix, key, &line);
    if (!v) throw InputError::Key(path_, table_line, Dotted(prefix, key), "", "missing required key");
    if (v->empty()) {
      throw InputError::Key(path_, line, Dotted(prefix, key), "\"\"", "must not be empty");
    }
    return *v;
  }

 private:
  std::string path_;
};

// ---------- rules (shared by parsing and ValidateParameterSet) ----------

using Rule = std::optional<std::string>;  // nullopt = ok, else the rule text

Rule RestitutionRule(double e) {
  if (!(e > 0.0 && e <= 1.0)) return "must be in (0, 1]";
  return std::nullopt;
}
Rule NonNegativeRule(double v) {
  if (!(v >= 0.0) || !std::isfinite(v)) return "must be >= 0";
  return std::nullopt;
}
Rule PositiveRule(double v) {
  if (!(v > 0.0) || !std::isfinite(v)) return "must be > 0";
  return std::nullopt;
}
Rule DiameterRule(double d) {
  if (!(d > 0.0 && d < 1.0)) return "must be in (0, 1) m";
  return std::nullopt;
}
Rule PoissonRule(double nu) {
  if (!(nu > -1.0 && nu < 0.5)) return "must be in (-1, 0.5)";
  return std::nullopt;
}
Rule StiffnessRatioRule(double r) {
  if (!(r > 0.0 && r <= 1.0)) return "must be in (0, 1]";
  return std::nullopt;
}
Rule FiniteRule(double v) {
  if (!std::isfinite(v)) return "must be a finite number";
  return std::nullopt;
}
Rule NameInRule(const std::string& name, const std::vector<std::string>& valid) {
  for (const auto& v : valid)
    if (v == name) return std::nullopt;
  return "unknown name; valid: " + Join(valid);
}

void Check(const Rule& rule, const std::string& path, std::size_t line, const std::string& key,
           const std::string& value_repr) {
  if (rule) throw InputError::Key(path, line, key, value_repr, *rule);
}
void CheckNumber(Rule (*rule)(double), double v, const std::string& path, std::size_t line,
                 const std::string& key) {
  Check(rule(v), path, line, key, FormatNumberForMessage(v));
}

// Reads one required number and applies its rule.
double ReadChecked(const Reader& r, const toml::table& t, const std::string& prefix,
                   std::string_view key, std::size_t table_line, Rule (*rule)(double)) {
  std::size_t line = 0;
  double v = r.RequiredNumber(t, prefix, key, table_line, &line);
  CheckNumber(rule, v, r.path(), line, Dotted(prefix, key));
  return v;
}
void ReadOptionalChecked(const Reader& r, const toml::table& t, const std::string& prefix,
                         std::string_view key, Rule (*rule)(double), double& target) {
  std::size_t line = 0;
  if (auto v = r.OptionalNumber(t, prefix, key, &line)) {
    CheckNumber(rule, *v, r.path(), line, Dotted(prefix, key));
    target = *v;
  }
}

const std::vector<std::string> kPairKeys = {"restitution", "static_friction", "rolling_friction"};

PairCoefficients ReadPair(const Reader& r, const toml::table& t, const std::string& prefix,
                          bool is_std) {
  std::size_t tl = LineOf(t);
  r.CheckKeys(t, prefix, kPairKeys);
  PairCoefficients c;
  c.restitution = ReadChecked(r, t, prefix, "restitution", tl, is_std ? NonNegativeRule : RestitutionRule);
  c.static_friction = ReadChecked(r, t, prefix, "static_friction", tl, NonNegativeRule);
  c.rolling_friction = ReadChecked(r, t, prefix, "rolling_friction", tl, NonNegativeRule);
  return c;
}

void ValidatePair(const PairCoefficients& c, const std::string& path, const std::string& prefix,
                  bool is_std) {
  CheckNumber(is_std ? NonNegativeRule : RestitutionRule, c.restitution, path, 0,
              prefix + ".restitution");
  CheckNumber(NonNegativeRule, c.static_friction, path, 0, prefix + ".static_friction");
  CheckNumber(NonNegativeRule, c.rolling_friction, path, 0, prefix + ".rolling_friction");
}

void ValidateContact(const ContactModelChoice& c, const std::string& path) {
  Check(NameInRule(c.normal_model, NormalModelNames()), path, 0, "contact.normal_model",
        QuoteToml(c.normal_model));
  Check(NameInRule(c.rolling_model, RollingModelNames()), path, 0, "contact.rolling_model",
        QuoteToml(c.rolling_model));
  CheckNumber(NonNegativeRule, c.normal_stiffness_n_m, path, 0, "contact.normal_stiffness_n_m");
  CheckNumber(PositiveRule, c.young_modulus_pa, path, 0, "contact.young_modulus_pa");
  CheckNumber(PoissonRule, c.poisson_ratio, path, 0, "contact.poisson_ratio");
  CheckNumber(StiffnessRatioRule, c.tangential_stiffness_ratio, path, 0,
              "contact.tangential_stiffness_ratio");
  CheckNumber(PositiveRule, c.characteristic_velocity_m_s, path, 0,
              "contact.characteristic_velocity_m_s");
  CheckNumber(PositiveRule, c.kk_reference_speed_m_s, path, 0, "contact.kk_reference_speed_m_s");
  CheckNumber(NonNegativeRule, c.viscous_rolling_coefficient, path, 0,
              "contact.viscous_rolling_coefficient");
}

// ---------- TOML writing ----------

std::string TomlNumber(double v) {
  std::string s = FormatNumber(v);
  if (s.find_first_of(".eEn") == std::string::npos) s += ".0";  // keep it a TOML float
  return s;
}

bool IsBareKey(const std::string& key) {
  if (key.empty()) return false;
  for (char c : key) {
    bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '_' || c == '-';
    if (!ok) return false;
  }
  return true;
}
std::string TomlKey(const std::string& key) { return IsBareKey(key) ? key : QuoteToml(key); }

void WritePair(std::ostringstream& out, const char* header, const PairCoefficients& c) {
  out << "\n[" << header << "]\n"
      << "restitution = " << TomlNumber(c.restitution) << "\n"
      << "static_friction = " << TomlNumber(c.static_friction) << "\n"
      << "rolling_friction = " << TomlNumber(c.rolling_friction) << "\n";
}

// [contact]: the model names (from the lists) and the optional numbers with their rules.
void ReadContact(Reader& r, const toml::table& contact, const std::string& path, ContactModelChoice& c) {
  const std::string p = "contact";
  r.CheckKeys(contact, p,
              {"normal_model", "rolling_model", "normal_stiffness_n_m", "young_modulus_pa",
               "poisson_ratio", "tangential_stiffness_ratio", "characteristic_velocity_m_s",
               "kk_reference_speed_m_s", "viscous_rolling_coefficient"});
  std::size_t line = 0;
  if (auto m = r.OptionalString(contact, p, "normal_model", &line)) {
    Check(NameInRule(*m, NormalModelNames()), path, line, "contact.normal_model", QuoteToml(*m));
    c.normal_model = *m;
  }
  if (auto m = r.OptionalString(contact, p, "rolling_model", &line)) {
    Check(NameInRule(*m, RollingModelNames()), path, line, "contact.rolling_model", QuoteToml(*m));
    c.rolling_model = *m;
  }
  ReadOptionalChecked(r, contact, p, "normal_stiffness_n_m", NonNegativeRule, c.normal_stiffness_n_m);
  ReadOptionalChecked(r, contact, p, "young_modulus_pa", PositiveRule, c.young_modulus_pa);
  ReadOptionalChecked(r, contact, p, "poisson_ratio", PoissonRule, c.poisson_ratio);
  ReadOptionalChecked(r, contact, p, "tangential_stiffness_ratio", StiffnessRatioRule, c.tangential_stiffness_ratio);
  ReadOptionalChecked(r, contact, p, "characteristic_velocity_m_s", PositiveRule, c.characteristic_velocity_m_s);
  ReadOptionalChecked(r, contact, p, "kk_reference_speed_m_s", PositiveRule, c.kk_reference_speed_m_s);
  ReadOptionalChecked(r, contact, p, "viscous_rolling_coefficient", NonNegativeRule, c.viscous_rolling_coefficient);
}

}  // namespace

const std::vector<std::string>& NormalModelNames() {
  static const std::vector<std::string> names = {"linear", "hertz_tsuji", "hertz_kuwabara_kono"};
  return names;
}

const std::vector<std::string>& RollingModelNames() {
  static const std::vector<std::string> names = {"A", "B", "C"};
  return names;
}

ParameterSet ParseParameterSet(std::string_view toml_text, const std::string& path_for_messages) {
  const std::string& path = path_for_messages;
  const toml::table root = ParseTomlOrThrow(toml_text, path);
  Reader r(path);
  r.CheckKeys(root, "",
              {"name", "provenance", "wall_material", "particle", "pp", "pw", "contact", "std",
               "mechanisms", "notes"});

  ParameterSet set;
  set.source_path = path;
  set.name = r.RequiredString(root, "", "name", 0);
  set.provenance = r.RequiredString(root, "", "provenance", 0);
  {
    std::size_t line = 0;
    if (auto w = r.OptionalString(root, "", "wall_material", &line)) {
      if (w->empty()) throw InputError::Key(path, line, "wall_material", "\"\"", "must not be empty");
      set.wall_material = *w;
    }
  }

  const toml::table& particle = r.RequiredTable(root, "", "particle", 0);
  r.CheckKeys(particle, "particle", {"diameter_m", "density_kg_m3"});
  set.particle.diameter_m =
      ReadChecked(r, particle, "particle", "diameter_m", LineOf(particle), DiameterRule);
  set.particle.density_kg_m3 =
      ReadChecked(r, particle, "particle", "density_kg_m3", LineOf(particle), PositiveRule);

  set.pp = ReadPair(r, r.RequiredTable(root, "", "pp", 0), "pp", false);
  set.pw = ReadPair(r, r.RequiredTable(root, "", "pw", 0), "pw", false);

  if (const toml::table* contact = r.OptionalTable(root, "", "contact")) ReadContact(r, *contact, path, set.contact);

  if (const toml::table* std_table = r.OptionalTable(root, "", "std")) {
    r.CheckKeys(*std_table, "std", {"pp", "pw"});
    Uncertainty u;
    u.present = true;
    u.pp_std = ReadPair(r, r.RequiredTable(*std_table, "std", "pp", LineOf(*std_table)), "std.pp", true);
    u.pw_std = ReadPair(r, r.RequiredTable(*std_table, "std", "pw", LineOf(*std_table)), "std.pw", true);
    set.uncertainty = u;
  }

  if (const toml::table* mech = r.OptionalTable(root, "", "mechanisms")) {
    for (auto&& [key, node] : *mech) {
      std::size_t line = 0;
      double v = *r.OptionalNumber(*mech, "mechanisms", key.str(), &line);
      set.mechanisms[std::string(key.str())] = v;
    }
  }
  if (const toml::table* notes = r.OptionalTable(root, "", "notes")) {
    for (auto&& [key, node] : *notes) {
      set.notes[std::string(key.str())] = *r.OptionalString(*notes, "notes", key.str(), nullptr);
    }
  }
  return set;
}

ParameterSet LoadParameterSet(const std::string& path) {
  const std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, "cannot open parameter set file");
  return ParseParameterSet(*text, path);
}

void ValidateParameterSet(const ParameterSet& set) {
  const std::string& path = set.source_path;
  if (set.name.empty()) throw InputError::Key(path, 0, "name", "\"\"", "must not be empty");
  if (set.provenance.empty())
    throw InputError::Key(path, 0, "provenance", "\"\"", "must not be empty");
  if (set.wall_material.empty())
    throw InputError::Key(path, 0, "wall_material", "\"\"", "must not be empty");
  CheckNumber(DiameterRule, set.particle.diameter_m, path, 0, "particle.diameter_m");
  CheckNumber(PositiveRule, set.particle.density_kg_m3, path, 0, "particle.density_kg_m3");
  ValidatePair(set.pp, path, "pp", false);
  ValidatePair(set.pw, path, "pw", false);
  ValidateContact(set.contact, path);
  if (set.uncertainty) {
    ValidatePair(set.uncertainty->pp_std, path, "std.pp", true);
    ValidatePair(set.uncertainty->pw_std, path, "std.pw", true);
  }
  for (const auto& [k, v] : set.mechanisms) CheckNumber(FiniteRule, v, path, 0, "mechanisms." + k);
}

std::string ToToml(const ParameterSet& set) {
  std::ostringstream out;
  out << "name = " << QuoteToml(set.name) << "\n"
      << "provenance = " << QuoteToml(set.provenance) << "\n"
      << "wall_material = " << QuoteToml(set.wall_material) << "\n"
      << "\n[particle]\n"
      << "diameter_m = " << TomlNumber(set.particle.diameter_m) << "\n"
      << "density_kg_m3 = " << TomlNumber(set.particle.density_kg_m3) << "\n";
  WritePair(out, "pp", set.pp);
  WritePair(out, "pw", set.pw);
  const ContactModelChoice& c = set.contact;
  out << "\n[contact]\n"
      << "normal_model = " << QuoteToml(c.normal_model) << "\n"
      << "rolling_model = " << QuoteToml(c.rolling_model) << "\n"
      << "normal_stiffness_n_m = " << TomlNumber(c.normal_stiffness_n_m) << "\n"
      << "young_modulus_pa = " << TomlNumber(c.young_modulus_pa) << "\n"
      << "poisson_ratio = " << TomlNumber(c.poisson_ratio) << "\n"
      << "tangential_stiffness_ratio = " << TomlNumber(c.tangential_stiffness_ratio) << "\n"
      << "characteristic_velocity_m_s = " << TomlNumber(c.characteristic_velocity_m_s) << "\n"
      << "kk_reference_speed_m_s = " << TomlNumber(c.kk_reference_speed_m_s) << "\n"
      << "viscous_rolling_coefficient = " << TomlNumber(c.viscous_rolling_coefficient) << "\n";
  if (set.uncertainty) {
    WritePair(out, "std.pp", set.uncertainty->pp_std);
    WritePair(out, "std.pw", set.uncertainty->pw_std);
  }
  if (!set.mechanisms.empty()) {
    out << "\n[mechanisms]\n";
    for (const auto& [k, v] : set.mechanisms) out << TomlKey(k) << " = " << TomlNumber(v) << "\n";
  }
  if (!set.notes.empty()) {
    out << "\n[notes]\n";
    for (const auto& [k, v] : set.notes) out << TomlKey(k) << " = " << QuoteToml(v) << "\n";
  }
  return out.str();
}

std::string DefaultMeasuredParameterSetPath() {
  // Beside the reference case, so DEMCAL_DATA_DIR / DEMCAL_REFERENCE_CASE move both.
  return (std::filesystem::path(DefaultReferenceCasePath()).parent_path() / "parameter_sets" / "measured.toml").string();
}

std::vector<std::pair<std::string, std::string>> ParameterSetAttributes(const ParameterSet& set) {
  return {{"parameter_set_name", set.name}, {"parameter_set_path", set.source_path},
          {"parameter_set_toml", ToToml(set)}};
}

}  // namespace demcal::calib
