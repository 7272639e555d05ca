#include "demcal/calib/bed_diagnosis.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/reference_case.hpp"
#include "demcal/calib/spout_holds.hpp"  // kHoldCriteria
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/calib/toml_input.hpp"
#include "json_number.hpp"

namespace demcal::calib {
namespace {

constexpr const char* kBaseline = "baseline";
const std::vector<std::string> kScales = {"full", "quick"};
const std::vector<std::string> kChecks = {"kept", "broken", "not_run"};

std::size_t LineOf(const toml::node& node) { return node.source().begin.line; }

std::string Quoted(const std::string& s) { return "\"" + s + "\""; }

std::string Join(const std::vector<std::string>& v, const char* sep = ", ") {
  std::string s;
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + v[i];
  return s;
}

std::string LoadsText(const std::vector<int>& loads) {
  std::vector<std::string> v;
  for (int l : loads) v.push_back(std::to_string(l));
  return Join(v) + " g";
}

std::string Fmt(const char* f, double a) {
  char b[64];
  std::snprintf(b, sizeof b, f, a);
  return b;
}

// A required string key of a table.
std::string RequiredString(const toml::table& t, const std::string& key, const std::string& where,
                           const std::string& path, std::size_t line) {
  const toml::node* n = t.get(key);
  if (!n) throw InputError::Key(path, line, where + key, "", "missing");
  if (!n->is_string()) throw InputError::Key(path, LineOf(*n), where + key, "", "must be text");
  const std::string v = *n->value<std::string>();
  if (v.empty()) throw InputError::Key(path, LineOf(*n), where + key, "\"\"", "must not be empty");
  return v;
}

std::string OptionalString(const toml::table& t, const std::string& key, const std::string& where,
                           const std::string& path) {
  const toml::node* n = t.get(key);
  if (!n) return {};
  if (!n->is_string()) throw InputError::Key(path, LineOf(*n), where + key, "", "must be text");
  return *n->value<std::string>();
}

double NumberOr(const nlohmann::json& j, const char* key, double fallback) {
  return j.contains(key) && j[key].is_number() ? j[key].get<double>() : fallback;
}

// Reads DIR/result.json of one study into `s`; the file's own errors name it.
void ReadStudyResult(BedStudy& s, const std::string& manifest_path) {
  const std::string file = (std::filesystem::path(s.dir) / "result.json").string();
  if (!std::filesystem::exists(file))
    throw InputError::Key(manifest_path, s.line, "study.dir", Quoted(s.dir),
                          "has no result.json (run the study: demcal spout --protocol holds ... --out DIR)");
  const std::optional<std::string> text = ReadWholeFile(file);
  if (!text) throw InputError::File(file, 0, "cannot be read");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(*text);
  } catch (const nlohmann::json::exception& e) {
    throw InputError::File(file, 0, std::string("not valid JSON: ") + e.what());
  }
  if (j.value("protocol", std::string()) != "holds" || !j.contains("u_ms_estimates") ||
      !j["u_ms_estimates"].is_array())
    throw InputError::File(file, 0, "not the result of a holds study (needs protocol = \"holds\" and u_ms_estimates)");
  const int load = j.value("load_g", 0);
  if (load != s.load_g)
    throw InputError::Key(manifest_path, s.line, "study.load_g", std::to_string(s.load_g),
                          "differs from the study's own load_g " + std::to_string(load) + " in " + file);
  s.coarse_grain_ratio = NumberOr(j, "coarse_grain_ratio", 1.0);
  const std::string scale = s.coarse_grain_ratio > 1.0 + 1e-12 ? "quick" : "full";
  if (scale != s.scale)
    throw InputError::Key(manifest_path, s.line, "study.scale", Quoted(s.scale),
                          "differs from the study's coarse-grain ratio " + Fmt("%g", s.coarse_grain_ratio) + " (" +
                              scale + ") in " + file);
  s.parameter_set = j.value("parameter_set", std::string());
  s.drag_law = j.value("drag_law", std::string());
  s.turbulence_model = j.value("turbulence_model", std::string());
  s.geometry = j.value("geometry", std::string());
  s.mapping = j.value("mapping", std::string());
  s.packed_bed_path = j.value("packed_bed_path", false);
  s.cell_size_m = NumberOr(j, "cell_size_m", 0.0);
  s.n_holds = j.value("n_holds", 0);
  s.complete = j.value("complete", false);
  s.simulated_time_s = NumberOr(j, "simulated_time_s", 0);
  s.hold_wall_time_s = NumberOr(j, "hold_wall_time_s_sum", 0);
  for (const auto& e : j["u_ms_estimates"]) {
    BedStudyEstimate est;
    est.criterion = e.value("criterion", std::string());
    est.n_holds = e.value("n_holds", 0);
    est.transition_width_m_s = NumberOr(e, "transition_width_m_s", std::nan(""));
    est.reason = e.value("reason", std::string());
    const bool have_ci = e.contains("ci95_m_s") && e["ci95_m_s"].is_array() && e["ci95_m_s"].size() == 2 &&
                         e["ci95_m_s"][0].is_number() && e["ci95_m_s"][1].is_number();
    est.bracketed = e.contains("u_ms_m_s") && e["u_ms_m_s"].is_number() && have_ci;
    if (est.bracketed) {
      est.u_ms_m_s = e["u_ms_m_s"].get<double>();
      est.ci_low_m_s = e["ci95_m_s"][0].get<double>();
      est.ci_high_m_s = e["ci95_m_s"][1].get<double>();
      if (!(est.ci_low_m_s <= est.u_ms_m_s && est.u_ms_m_s <= est.ci_high_m_s))
        throw InputError::File(file, 0, "u_ms_estimates[" + est.criterion + "]: the interval does not contain U_ms");
    } else if (est.reason.empty()) {
      est.reason = "no U_ms in the study (the holds do not bracket a transition)";
    }
    s.estimates.push_back(est);
  }
}

// a - b of two independent estimates: each side from the matching sides of
// the two intervals in quadrature.
void Difference(const BedStudyEstimate& a, const BedStudyEstimate& b, double* diff, double* low, double* high) {
  *diff = a.u_ms_m_s - b.u_ms_m_s;
  *low = *diff - std::hypot(a.u_ms_m_s - a.ci_low_m_s, b.ci_high_m_s - b.u_ms_m_s);
  *high = *diff + std::hypot(a.ci_high_m_s - a.u_ms_m_s, b.u_ms_m_s - b.ci_low_m_s);
}

std::string MarkdownCell(std::string s) {
  for (std::size_t i = 0; (i = s.find('|', i)) != std::string::npos; i += 2) s.insert(i, "\\");
  return s;
}

const BedStudy* FindStudy(const BedDiagnosisManifest& m, const std::string& candidate, const std::string& scale,
                          int load) {
  for (const auto& s : m.studies)
    if (s.candidate == candidate && s.scale == scale && s.load_g == load) return &s;
  return nullptr;
}

// The velocity rescale of a candidate: u_scale = (D_shipped / D_candidate)^2
// from the two geometries' velocity inlets, after checking that the
// candidate's profile differs from the shipped one only there (the points at
// the shipped inlet radius: the inlet straight).
double RescaleFactor(const BedCandidate& c, const std::string& manifest_path, std::size_t line) {
  const SpoutedBedGeometry shipped = LoadSpoutedBedGeometry(DefaultSpoutedBedGeometryPath());
  SpoutedBedGeometry cand;
  try {
    cand = LoadSpoutedBedGeometry(c.rescale_geometry);
  } catch (const std::exception& e) {
    throw InputError::Key(manifest_path, line, "candidate." + c.name + ".rescale_geometry", Quoted(c.rescale_geometry),
                          std::string("cannot be loaded: ") + e.what());
  }
  const char* rule =
      "must differ from the shipped geometry only in the Venturi inlet diameter (the same profile z, the same r "
      "wherever the shipped r is not the inlet's)";
  bool same = shipped.z_m.size() == cand.z_m.size();
  for (std::size_t i = 0; same && i < shipped.z_m.size(); ++i) {
    same = std::abs(shipped.z_m[i] - cand.z_m[i]) <= 1e-9;
    if (same && std::abs(shipped.r_m[i] - shipped.venturi_inlet_radius_m) > 1e-12)
      same = std::abs(shipped.r_m[i] - cand.r_m[i]) <= 1e-9;
  }
  if (!same) throw InputError::Key(manifest_path, line, "candidate." + c.name + ".rescale_geometry", Quoted(c.rescale_geometry), rule);
  const double ratio = shipped.venturi_inlet_radius_m / cand.venturi_inlet_radius_m;
  return ratio * ratio;
}

// A study derived from a baseline study by the rescale.
BedStudy RescaledStudy(const BedStudy& b, const BedCandidate& c) {
  BedStudy s = b;
  s.candidate = c.name;
  s.derived = true;
  s.u_scale = c.u_scale;
  s.derived_from = b.dir;
  s.note = "derived: the baseline study's estimates with every U x " + Fmt("%.4f", c.u_scale) + " (" +
           c.rescale_geometry + "); not a run";
  s.geometry = c.rescale_geometry;
  for (auto& e : s.estimates)
    if (e.bracketed) {
      e.u_ms_m_s *= c.u_scale;
      e.ci_low_m_s *= c.u_scale;
      e.ci_high_m_s *= c.u_scale;
      e.transition_width_m_s *= c.u_scale;
    }
  return s;
}

void DeriveRescaledStudies(BedDiagnosisManifest& m, const std::map<std::string, std::size_t>& lines) {
  std::vector<BedStudy> derived;
  for (auto& c : m.candidates) {
    if (c.rescale_geometry.empty()) continue;
    // Read (and check) the rescale geometry when the manifest names the
    // candidate's rescale keys or has a run of it: a manifest that does
    // neither never uses the factor.
    const auto l = lines.find(c.name);
    const bool has_run = std::any_of(m.studies.begin(), m.studies.end(),
                                     [&](const BedStudy& s) { return s.candidate == c.name; });
    if (l == lines.end() && !has_run) continue;
    c.u_scale = RescaleFactor(c, m.path, l == lines.end() ? 0 : l->second);
    if (!c.derive_from_baseline) continue;
    for (const auto& b : m.studies)
      if (b.candidate == kBaseline && !FindStudy(m, c.name, b.scale, b.load_g)) derived.push_back(RescaledStudy(b, c));
  }
  for (auto& s : derived) m.studies.push_back(std::move(s));
}

}  // namespace

const BedStudyEstimate* BedStudy::Find(const std::string& criterion) const {
  for (const auto& e : estimates)
    if (e.criterion == criterion) return &e;
  return nullptr;
}

const std::vector<BedCandidate>& BedCandidateCatalog() {
  // Issue 13's list, each with the extension demcal can run today.
  static const std::vector<BedCandidate> catalog = {
      {"drag_high_voidage",
       "the drag-law family at high voidage (the spout and fountain, eps > 0.8, where Gidaspow switches to Wen & Yu)",
       "another drag law for the whole run, --drag-law di_felice (beetstra, koch_hill): scripts/run_bed_candidate.sh drag_high_voidage LOAD quick|full DIR",
       "published laws only (cfd_core/src/drag.cpp cites each)", "not_run", "", "", 1.0},
      {"packed_bed_drag",
       "packed-bed drag in the annulus below its Ergun value on the spout run's grid (issue 13 point 1; the frozen "
       "400 g bed's dp 7.6-17 % below its grid-converged value, docs/cfd.md \"Grid convergence\")",
       "the packed-bed path in the spout run (--packed-bed-path: open cut faces, the Venturi's too, series face drag, kernel voidage of 2 d; about 2.2x the cost): scripts/run_bed_candidate.sh packed_bed_drag LOAD quick|full DIR",
       "no free parameter (the kernel length 2 d is fixed by the fixed-bed study)", "not_run", "", "", 1.0},
      {"grid",
       "the gas grid: the default 8.79 mm cells (3 d) resolve the 16 mm Venturi throat and the cone bottom by a few "
       "cells",
       "the grid picked by demcal gci on the frozen bed, --packed-bed-path --cell-size-m 6.76e-3: scripts/run_bed_candidate.sh grid LOAD quick|full DIR",
       "a grid of the GCI table", "not_run", "", "", 1.0},
      {"turbulence",
       "gas turbulence in the spout jet, the standard k-epsilon without particle source terms",
       "--turbulence k_epsilon: scripts/run_bed_candidate.sh turbulence LOAD quick|full DIR",
       "the standard constants (Launder & Spalding 1974)", "not_run", "", "", 1.0},
      {"turbulence_dispersed",
       "gas turbulence modulated by the particles: the dispersed k-epsilon the reference paper used (the drag drains "
       "k and epsilon, Tchen-theory covariance; docs/cfd.md section 8)",
       "--turbulence k_epsilon_dispersed: scripts/run_bed_candidate.sh turbulence_dispersed LOAD quick|full DIR",
       "the standard constants, C3e 1.2, C_V 0.5 (Simonin & Viollet 1990; Elgobashi & Abou-Arab 1983)", "not_run", "", "", 1.0},
      {"wall_friction",
       "particle-wall sliding friction (the annulus slides along the cone wall into the spout)",
       "pw.static_friction at its mean + 2 sd, 0.47 (experiments_data/spouted_bed/candidates/measured_pw_static_friction_plus2sd.toml): scripts/run_bed_candidate.sh wall_friction LOAD quick|full DIR",
       "the measured mean +- 2 standard deviations of the set's [std.pw]", "not_run", "", "", 1.0},
      {"rolling_friction",
       "the fitted rolling friction (annulus flow into the spout, the fountain's collapse)",
       "pp / pw rolling friction at their mean + 2 sd, 0.028 / 0.021 (candidates/measured_rolling_friction_plus2sd.toml): scripts/run_bed_candidate.sh rolling_friction LOAD quick|full DIR",
       "the set's stated mean +- 2 standard deviations ([std.pp], [std.pw])", "not_run", "", "", 1.0},
      {"venturi_cone_dimensions",
       "the assumed Venturi throat and cone dimensions (the gas jet that enters the bed)",
       "the Venturi throat at 20 mm, the upper end of its stated 13-20 mm (candidates/geometry_throat_20mm.toml): scripts/run_bed_candidate.sh venturi_cone_dimensions LOAD quick|full DIR",
       "the dimension's stated range in experiments_data/spouted_bed/geometry.toml (throat 13-20 mm)", "not_run", "", "", 1.0},
      {"velocity_reference_section",
       "the section every inlet velocity is referred to: the assumed Venturi inlet diameter D_i (Figure 1 of the "
       "reference paper not recovered; the paper names a 1 in nominal PVC pipeline, the shipped geometry takes 1 in "
       "Schedule 40, 26.64 mm). The measured U is a flow rate from an orifice plate divided by that section, and the "
       "simulation imposes U at the Venturi entrance, so a different D_i rescales every U_ms at equal flow rate",
       "D_i at 24.30 mm, 1 in Schedule 80 (candidates/geometry_inlet_24p30mm.toml): derived from the baseline's holds "
       "with every U x (26.64 / 24.30)^2; a run to check the rescale: scripts/run_bed_candidate.sh "
       "velocity_reference_section LOAD quick|full DIR",
       "the alternatives the shipped entry names for D_i (Schedule 80 24.30 mm to a DN 32 soldavel pipe about 27.8 mm)",
       "not_run", "", "candidates/geometry_inlet_24p30mm.toml", 1.0},
  };
  return catalog;
}

std::string DefaultBedDiagnosisManifestPath() {
  return (std::filesystem::path(DEMCAL_SOURCE_TREE) / "experiments_data" / "spouted_bed" / "bed_diagnosis.toml")
      .string();
}

BedDiagnosisManifest LoadBedDiagnosisManifest(const std::string& path) {
  const std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, "cannot be read");
  const toml::table root = ParseTomlOrThrow(*text, path);
  BedDiagnosisManifest m;
  m.path = path;
  m.candidates = BedCandidateCatalog();
  const std::filesystem::path base = std::filesystem::path(path).parent_path();
  // The catalog's rescale geometries live beside the shipped manifest.
  const std::filesystem::path shipped_dir = std::filesystem::path(DefaultBedDiagnosisManifestPath()).parent_path();
  for (auto& c : m.candidates)
    if (!c.rescale_geometry.empty()) c.rescale_geometry = (shipped_dir / c.rescale_geometry).lexically_normal().string();
  std::map<std::string, std::size_t> rescale_lines;  // manifest line of a rescale_geometry key

  for (const auto& [key, node] : root) {
    const std::string k(key.str());
    if (k != "primary_criterion" && k != "study" && k != "candidate")
      throw InputError::Key(path, LineOf(node), k, "", "unknown key (known: primary_criterion, [[study]], [candidate.NAME])");
  }
  if (const toml::node* n = root.get("primary_criterion")) {
    if (!n->is_string()) throw InputError::Key(path, LineOf(*n), "primary_criterion", "", "must be text");
    m.primary_criterion = *n->value<std::string>();
    if (std::find(kHoldCriteria.begin(), kHoldCriteria.end(), m.primary_criterion) == kHoldCriteria.end())
      throw InputError::Key(path, LineOf(*n), "primary_criterion", Quoted(m.primary_criterion),
                            "must be one of fountain, channel, pressure");
  }

  // [candidate.NAME]: the checks of a catalog candidate, or a new one.
  if (const toml::node* n = root.get("candidate")) {
    const toml::table* t = n->as_table();
    if (!t) throw InputError::Key(path, LineOf(*n), "candidate", "", "must be a table of [candidate.NAME] tables");
    for (const auto& [name_key, cnode] : *t) {
      const std::string name(name_key.str());
      const std::string where = "candidate." + name + ".";
      const toml::table* ct = cnode.as_table();
      if (!ct) throw InputError::Key(path, LineOf(cnode), "candidate." + name, "", "must be a table");
      if (name == kBaseline)
        throw InputError::Key(path, LineOf(cnode), "candidate." + name, "", "\"baseline\" is not a candidate");
      for (const auto& [f, fnode] : *ct) {
        const std::string fs(f.str());
        if (fs != "checks" && fs != "checks_evidence" && fs != "mechanism" && fs != "extension" && fs != "range" &&
            fs != "rescale_geometry" && fs != "derive_from_baseline")
          throw InputError::Key(path, LineOf(fnode), where + fs, "",
                                "unknown key (known: checks, checks_evidence, mechanism, extension, range, "
                                "rescale_geometry, derive_from_baseline)");
      }
      auto it = std::find_if(m.candidates.begin(), m.candidates.end(),
                             [&](const BedCandidate& c) { return c.name == name; });
      if (it == m.candidates.end()) {
        BedCandidate c;
        c.name = name;
        c.mechanism = RequiredString(*ct, "mechanism", where, path, LineOf(cnode));
        c.extension = RequiredString(*ct, "extension", where, path, LineOf(cnode));
        c.range = OptionalString(*ct, "range", where, path);
        m.candidates.push_back(c);
        it = m.candidates.end() - 1;
      }
      if (const toml::node* cn = ct->get("checks")) {
        if (!cn->is_string()) throw InputError::Key(path, LineOf(*cn), where + "checks", "", "must be text");
        const std::string v = *cn->value<std::string>();
        if (std::find(kChecks.begin(), kChecks.end(), v) == kChecks.end())
          throw InputError::Key(path, LineOf(*cn), where + "checks", Quoted(v), "must be kept, broken or not_run");
        it->checks = v;
      }
      it->checks_evidence = OptionalString(*ct, "checks_evidence", where, path);
      if (const toml::node* rn = ct->get("rescale_geometry")) {
        const std::string g = OptionalString(*ct, "rescale_geometry", where, path);
        if (g.empty()) throw InputError::Key(path, LineOf(*rn), where + "rescale_geometry", "\"\"", "must not be empty");
        it->rescale_geometry = std::filesystem::path(g).is_absolute() ? g : (base / g).lexically_normal().string();
        rescale_lines[name] = LineOf(*rn);
      }
      if (const toml::node* dn = ct->get("derive_from_baseline")) {
        if (!dn->is_boolean())
          throw InputError::Key(path, LineOf(*dn), where + "derive_from_baseline", "", "must be true or false");
        it->derive_from_baseline = *dn->value<bool>();
        if (it->derive_from_baseline && it->rescale_geometry.empty())
          throw InputError::Key(path, LineOf(*dn), where + "derive_from_baseline", "true",
                                "needs a velocity rescale (rescale_geometry): only a rescale can be derived from the "
                                "baseline's studies");
        rescale_lines.emplace(name, LineOf(*dn));
      }
      if (it->checks != "not_run" && it->checks_evidence.empty())
        throw InputError::Key(path, LineOf(cnode), where + "checks_evidence", "",
                              "missing: checks = \"" + it->checks + "\" needs its evidence (the tests or docs)");
    }
  }

  // [[study]] tables.
  const toml::node* sn = root.get("study");
  if (!sn) throw InputError::Key(path, 0, "study", "", "missing: list the studies as [[study]] tables");
  const toml::array* arr = sn->as_array();
  if (!arr || !arr->is_array_of_tables())
    throw InputError::Key(path, LineOf(*sn), "study", "", "must be an array of [[study]] tables");
  for (const toml::node& item : *arr) {
    const toml::table& t = *item.as_table();
    const std::size_t line = LineOf(item);
    for (const auto& [f, fnode] : t) {
      const std::string fs(f.str());
      if (fs != "candidate" && fs != "scale" && fs != "load_g" && fs != "dir" && fs != "note")
        throw InputError::Key(path, LineOf(fnode), "study." + fs, "",
                              "unknown key (known: candidate, scale, load_g, dir, note)");
    }
    BedStudy s;
    s.line = line;
    s.candidate = RequiredString(t, "candidate", "study.", path, line);
    if (s.candidate != kBaseline &&
        std::none_of(m.candidates.begin(), m.candidates.end(), [&](const BedCandidate& c) { return c.name == s.candidate; })) {
      std::vector<std::string> names{kBaseline};
      for (const auto& c : m.candidates) names.push_back(c.name);
      throw InputError::Key(path, line, "study.candidate", Quoted(s.candidate),
                            "unknown candidate (known: " + Join(names) + "; declare a new one as [candidate.NAME])");
    }
    s.scale = RequiredString(t, "scale", "study.", path, line);
    if (std::find(kScales.begin(), kScales.end(), s.scale) == kScales.end())
      throw InputError::Key(path, line, "study.scale", Quoted(s.scale), "must be full or quick");
    const toml::node* ln = t.get("load_g");
    if (!ln) throw InputError::Key(path, line, "study.load_g", "", "missing");
    if (!ln->is_integer()) throw InputError::Key(path, LineOf(*ln), "study.load_g", "", "must be an integer (g)");
    s.load_g = static_cast<int>(*ln->value<int64_t>());
    try {
      (void)ReferencePerLoad(DefaultReferenceCase(), "spouting.u_ms_measured", s.load_g);
    } catch (const std::exception&) {
      throw InputError::Key(path, LineOf(*ln), "study.load_g", std::to_string(s.load_g),
                            "must be a load of the reference case (400, 300 or 200)");
    }
    const std::string dir = RequiredString(t, "dir", "study.", path, line);
    s.dir = std::filesystem::path(dir).is_absolute() ? dir : (base / dir).lexically_normal().string();
    s.note = OptionalString(t, "note", "study.", path);
    if (FindStudy(m, s.candidate, s.scale, s.load_g))
      throw InputError::Key(path, line, "study", "", "a second study of " + s.candidate + ", " + s.scale + ", " +
                                                         std::to_string(s.load_g) + " g (one per candidate, scale and load)");
    ReadStudyResult(s, path);
    m.studies.push_back(std::move(s));
  }
  DeriveRescaledStudies(m, rescale_lines);
  return m;
}

BedDiagnosis DiagnoseBed(const BedDiagnosisManifest& m) {
  BedDiagnosis d;
  d.primary_criterion = m.primary_criterion;
  const ReferenceCase& ref = DefaultReferenceCase();
  for (double l : ref.Array("bed.solid_load")) d.reference_loads_g.push_back(static_cast<int>(std::lround(l * 1e3)));
  auto measured = [&](int load) { return ReferencePerLoad(ref, "spouting.u_ms_measured", load); };

  for (const auto& s : m.studies)
    for (const auto& e : s.estimates) {
      BedDeviation v;
      v.candidate = s.candidate, v.scale = s.scale, v.criterion = e.criterion, v.load_g = s.load_g;
      v.measured_m_s = measured(s.load_g);
      v.paper_cfd_dem_m_s = ReferencePerLoad(ref, "spouting.u_ms_simulated_paper", s.load_g);
      v.bracketed = e.bracketed;
      v.n_holds = e.n_holds;
      v.derived = s.derived;
      if (e.bracketed) {
        v.u_ms_m_s = e.u_ms_m_s;
        v.deviation_m_s = e.u_ms_m_s - v.measured_m_s;
        v.deviation_low_m_s = e.ci_low_m_s - v.measured_m_s;
        v.deviation_high_m_s = e.ci_high_m_s - v.measured_m_s;
        v.measured_inside = e.ci_low_m_s <= v.measured_m_s && v.measured_m_s <= e.ci_high_m_s;
        v.paper_cfd_dem_inside = e.ci_low_m_s <= v.paper_cfd_dem_m_s && v.paper_cfd_dem_m_s <= e.ci_high_m_s;
      }
      d.deviations.push_back(v);
    }

  // Before / after per load: the baseline's deviation and the candidate's,
  // by the primary criterion, where both are bracketed.
  auto primary_deviation = [&](const std::string& candidate, const std::string& scale, int load) -> const BedDeviation* {
    for (const auto& v : d.deviations)
      if (v.candidate == candidate && v.scale == scale && v.load_g == load && v.criterion == m.primary_criterion &&
          v.bracketed)
        return &v;
    return nullptr;
  };
  for (const std::string& scale : kScales)
    for (const auto& cand : m.candidates)
      for (int load : d.reference_loads_g) {
        const BedDeviation* b = primary_deviation(kBaseline, scale, load);
        const BedDeviation* c = primary_deviation(cand.name, scale, load);
        if (!b || !c) continue;
        BedDiagnosis::Gain g;
        g.candidate = cand.name, g.scale = scale, g.load_g = load, g.derived = c->derived;
        g.before_m_s = b->deviation_m_s, g.before_low_m_s = b->deviation_low_m_s, g.before_high_m_s = b->deviation_high_m_s;
        g.after_m_s = c->deviation_m_s, g.after_low_m_s = c->deviation_low_m_s, g.after_high_m_s = c->deviation_high_m_s;
        g.gain_m_s = std::abs(b->deviation_m_s) - std::abs(c->deviation_m_s);
        g.inside_before = b->measured_inside, g.inside_after = c->measured_inside;
        d.gains.push_back(g);
      }

  // The rescale candidates' runs against their derived predictions.
  for (const auto& cand : m.candidates) {
    if (cand.rescale_geometry.empty()) continue;
    for (const auto& s : m.studies) {
      if (s.candidate != cand.name || s.derived) continue;
      const BedStudy* b = FindStudy(m, kBaseline, s.scale, s.load_g);
      if (!b) continue;
      const BedStudy predicted = RescaledStudy(*b, cand);
      for (const char* crit : kHoldCriteria) {
        const BedStudyEstimate* pe = predicted.Find(crit);
        const BedStudyEstimate* re = s.Find(crit);
        if (!pe || !re || !pe->bracketed || !re->bracketed) continue;
        BedDiagnosis::RescaleCheck r;
        r.candidate = cand.name, r.scale = s.scale, r.criterion = crit, r.load_g = s.load_g, r.u_scale = cand.u_scale;
        r.predicted_m_s = pe->u_ms_m_s, r.predicted_low_m_s = pe->ci_low_m_s, r.predicted_high_m_s = pe->ci_high_m_s;
        r.run_m_s = re->u_ms_m_s, r.run_low_m_s = re->ci_low_m_s, r.run_high_m_s = re->ci_high_m_s;
        Difference(*re, *pe, &r.difference_m_s, &r.difference_low_m_s, &r.difference_high_m_s);
        r.consistent = r.difference_low_m_s <= 0 && 0 <= r.difference_high_m_s;
        d.rescale_checks.push_back(r);
      }
    }
  }

  for (int load : d.reference_loads_g) {
    const BedStudy* q = FindStudy(m, kBaseline, "quick", load);
    const BedStudy* f = FindStudy(m, kBaseline, "full", load);
    if (!q || !f) continue;
    for (const char* crit : kHoldCriteria) {
      const BedStudyEstimate* qe = q->Find(crit);
      const BedStudyEstimate* fe = f->Find(crit);
      if (!qe || !fe || !qe->bracketed || !fe->bracketed) continue;
      BedDiagnosis::ScaleOffset o;
      o.load_g = load;
      o.criterion = crit;
      Difference(*qe, *fe, &o.offset_m_s, &o.low_m_s, &o.high_m_s);
      o.resolved = o.low_m_s > 0 || o.high_m_s < 0;
      d.quick_minus_full.push_back(o);
    }
  }

  // Load trend: relative deviation at the lightest load minus at the heaviest.
  if (d.reference_loads_g.size() >= 2) {
    const int heavy = *std::max_element(d.reference_loads_g.begin(), d.reference_loads_g.end());
    const int light = *std::min_element(d.reference_loads_g.begin(), d.reference_loads_g.end());
    const double mh = measured(heavy), ml = measured(light);
    const double ph = ReferencePerLoad(ref, "spouting.u_ms_simulated_paper", heavy);
    const double pl = ReferencePerLoad(ref, "spouting.u_ms_simulated_paper", light);
    d.paper_cfd_dem_trend_points = 100.0 * ((pl - ml) / ml - (ph - mh) / mh);
    std::vector<std::string> names{kBaseline};
    for (const auto& c : m.candidates) names.push_back(c.name);
    for (const std::string& scale : kScales)
      for (const std::string& name : names) {
        const BedStudy* sl = FindStudy(m, name, scale, light);
        const BedStudy* sh = FindStudy(m, name, scale, heavy);
        const BedStudyEstimate* el = sl ? sl->Find(m.primary_criterion) : nullptr;
        const BedStudyEstimate* eh = sh ? sh->Find(m.primary_criterion) : nullptr;
        if (!el || !eh || !el->bracketed || !eh->bracketed) continue;
        // Relative deviations as estimates of their own (U / measured - 1, in %).
        auto rel = [](const BedStudyEstimate& e, double meas) {
          BedStudyEstimate r = e;
          r.u_ms_m_s = 100.0 * (e.u_ms_m_s / meas - 1.0);
          r.ci_low_m_s = 100.0 * (e.ci_low_m_s / meas - 1.0);
          r.ci_high_m_s = 100.0 * (e.ci_high_m_s / meas - 1.0);
          return r;
        };
        BedDiagnosis::LoadTrend t;
        t.candidate = name;
        t.scale = scale;
        t.light_load_g = light;
        t.heavy_load_g = heavy;
        Difference(rel(*el, ml), rel(*eh, mh), &t.trend_points, &t.low_points, &t.high_points);
        t.resolved = t.low_points > 0 || t.high_points < 0;
        d.load_trends.push_back(t);
      }
  }

  for (const std::string& scale : kScales) {
    BedDiagnosis::Conclusion c;
    c.scale = scale;
    for (int load : d.reference_loads_g) {
      const BedStudy* b = FindStudy(m, kBaseline, scale, load);
      if (!b) continue;
      c.baseline_loads.push_back(load);
      const BedStudyEstimate* e = b->Find(m.primary_criterion);
      const double u = measured(load);
      if (e && e->bracketed && (u < e->ci_low_m_s || u > e->ci_high_m_s)) c.loads_outside.push_back(load);
    }
    const bool any_study = std::any_of(m.studies.begin(), m.studies.end(),
                                       [&](const BedStudy& s) { return s.scale == scale; });
    if (!any_study) continue;

    std::vector<int> missing_baseline;
    for (int load : d.reference_loads_g)
      if (std::find(c.baseline_loads.begin(), c.baseline_loads.end(), load) == c.baseline_loads.end())
        missing_baseline.push_back(load);

    for (const auto& cand : m.candidates) {
      BedVerdict v;
      v.candidate = cand.name;
      v.scale = scale;
      int n_studies = 0, n_inside = 0, n_outside = 0;
      for (int load : d.reference_loads_g) {
        const BedStudy* cs = FindStudy(m, cand.name, scale, load);
        if (!cs) {
          v.missing_loads.push_back(load);
          continue;
        }
        ++n_studies;
        const BedStudyEstimate* ce = cs->Find(m.primary_criterion);
        const BedStudy* bs = FindStudy(m, kBaseline, scale, load);
        const BedStudyEstimate* be = bs ? bs->Find(m.primary_criterion) : nullptr;
        BedEffect f;
        f.load_g = load;
        f.scale = scale;
        const double u = measured(load);
        if (ce && ce->bracketed) {
          const double half = 0.5 * (ce->ci_high_m_s - ce->ci_low_m_s);
          if (!(v.max_ci95_half_width_m_s >= half)) v.max_ci95_half_width_m_s = half;
          f.inside_after = ce->ci_low_m_s <= u && u <= ce->ci_high_m_s;
          n_inside += f.inside_after ? 1 : 0;
          n_outside += f.inside_after ? 0 : 1;
        }
        if (ce && ce->bracketed && be && be->bracketed && cs->derived) {
          // A derived study is the baseline's times u_scale: the effect is
          // (u_scale - 1) x the baseline's estimate, its interval exactly so.
          const double k = cs->u_scale - 1.0;
          f.effect_m_s = k * be->u_ms_m_s;
          f.effect_low_m_s = std::min(k * be->ci_low_m_s, k * be->ci_high_m_s);
          f.effect_high_m_s = std::max(k * be->ci_low_m_s, k * be->ci_high_m_s);
          f.resolved = f.effect_low_m_s > 0 || f.effect_high_m_s < 0;
          f.toward_measured = std::abs(ce->u_ms_m_s - u) < std::abs(be->u_ms_m_s - u);
        } else if (ce && ce->bracketed && be && be->bracketed) {
          Difference(*ce, *be, &f.effect_m_s, &f.effect_low_m_s, &f.effect_high_m_s);
          f.resolved = f.effect_low_m_s > 0 || f.effect_high_m_s < 0;
          f.toward_measured = std::abs(ce->u_ms_m_s - u) < std::abs(be->u_ms_m_s - u);
        }
        v.effects.push_back(f);
      }
      if (n_studies == 0) {
        v.verdict = "not_run";
        v.why = "no study (to run: " + cand.extension + ")";
      } else if (n_outside > 0) {
        // One load outside is enough: the rule needs every load inside.
        v.verdict = "excluded";
        v.why = "the measured U_ms lies outside the candidate's interval at " + std::to_string(n_outside) + " of " +
                std::to_string(n_studies) + " loads run" +
                (v.missing_loads.empty() ? std::string() : " (not run at " + LoadsText(v.missing_loads) + ")");
      } else if (!v.missing_loads.empty() || !missing_baseline.empty()) {
        v.verdict = "incomplete";
        std::vector<std::string> parts;
        if (!v.missing_loads.empty()) parts.push_back("no candidate study at " + LoadsText(v.missing_loads));
        if (!missing_baseline.empty()) parts.push_back("no baseline study at " + LoadsText(missing_baseline));
        v.why = Join(parts, "; ") + " (the cause is named only from every load)";
      } else if (n_inside < static_cast<int>(d.reference_loads_g.size())) {
        v.verdict = "incomplete";
        v.why = "no U_ms (not bracketed) in the candidate's study at " +
                std::to_string(static_cast<int>(d.reference_loads_g.size()) - n_inside) + " load(s)";
      } else if (c.loads_outside.empty()) {
        v.verdict = "excluded";
        v.why = "nothing to explain: the baseline's intervals already contain the measured U_ms at every load";
      } else if (cand.checks == "broken") {
        v.verdict = "breaks_checks";
        v.why = "inside at every load, but the extension breaks the fixed-bed or bench checks: " + cand.checks_evidence;
      } else if (cand.checks == "not_run") {
        v.verdict = "unverified";
        v.why = "inside at every load; the fixed-bed and bench checks of the extension are not run yet";
      } else if (!cand.rescale_geometry.empty() &&
                 std::any_of(d.rescale_checks.begin(), d.rescale_checks.end(), [&](const auto& r) {
                   return r.candidate == cand.name && r.scale == scale && r.criterion == m.primary_criterion &&
                          !r.consistent;
                 })) {
        v.verdict = "unverified";
        v.why = "inside at every load, but a run of the extension disagrees with its derived prediction (rescale "
                "checks): the derived studies do not stand, run the candidate at every load";
      } else if (!cand.rescale_geometry.empty() &&
                 std::none_of(d.rescale_checks.begin(), d.rescale_checks.end(), [&](const auto& r) {
                   return r.candidate == cand.name && r.scale == scale && r.criterion == m.primary_criterion;
                 })) {
        v.verdict = "unverified";
        v.why = "inside at every load on studies derived from the baseline's (every U x " + Fmt("%.3f", cand.u_scale) +
                "); the rescale is not checked by a run of the extension at this scale yet (to run: " + cand.extension +
                ")";
      } else {
        v.verdict = "named";
        v.why = "inside at every load, the baseline outside at " + LoadsText(c.loads_outside) + "; checks kept: " +
                cand.checks_evidence;
        if (!cand.rescale_geometry.empty())
          v.why += "; a velocity rescale (U x " + Fmt("%.3f", cand.u_scale) +
                   "): the cause named is an assumed dimension, the section U is referred to, not a physical "
                   "mechanism; the real drawing confirms or refutes it, and it scales the load trend by the same factor "
                   "instead of removing it";
        if (v.max_ci95_half_width_m_s > kTargetHalfWidth_m_s) {
          std::ostringstream w;
          w.precision(2);
          w << std::fixed << "; weak evidence: its intervals are up to " << v.max_ci95_half_width_m_s
            << " m/s half-width against the 0.3 m/s target (issue 12), so 'inside' may be the intervals' width";
          v.why += w.str();
        }
      }
      d.verdicts.push_back(v);
    }

    std::vector<std::string> named;
    for (const auto& v : d.verdicts)
      if (v.scale == scale && v.verdict == "named") named.push_back(v.candidate);
    c.cause = named.size() == 1 ? named.front() : "";
    std::ostringstream os;
    os << scale << " scale, " << m.primary_criterion << " criterion: baseline at "
       << (c.baseline_loads.empty() ? std::string("no load") : LoadsText(c.baseline_loads));
    if (!c.baseline_loads.empty())
      os << ", measured U_ms outside its interval at "
         << (c.loads_outside.empty() ? std::string("none") : LoadsText(c.loads_outside));
    if (named.size() == 1)
      os << "; cause named: " << named.front();
    else if (named.size() > 1)
      os << "; more than one candidate brings every load inside (" << Join(named)
         << "): not separated, no single cause named";
    else if (!c.loads_outside.empty()) {
      std::vector<std::string> run;
      for (const auto& v : d.verdicts)
        if (v.scale == scale && v.verdict != "not_run") run.push_back(v.candidate + " " + v.verdict);
      std::vector<std::string> unverified;
      for (const auto& v : d.verdicts)
        if (v.scale == scale && v.verdict == "unverified") unverified.push_back(v.candidate);
      if (run.empty())
        os << "; not diagnosed yet: no candidate study at this scale";
      else if (!unverified.empty())
        os << "; no cause named yet: " << Join(unverified)
           << " bring(s) every load inside, unverified (its verdict says what is missing) (" << Join(run) << ")";
      else
        os << "; unexplained: no candidate brings every load inside its interval with the checks kept (" << Join(run)
           << ")";
    }
    else
      os << "; no deviation outside the intervals";
    if (!missing_baseline.empty()) os << " (no baseline at " << LoadsText(missing_baseline) << ")";
    c.summary = os.str();
    d.conclusions.push_back(c);
  }
  return d;
}

nlohmann::json ToJson(const BedDiagnosis& d, const BedDiagnosisManifest& m) {
  nlohmann::json j;
  j["manifest"] = m.path;
  j["primary_criterion"] = d.primary_criterion;
  j["reference_loads_g"] = d.reference_loads_g;
  j["measured_u_ms_status"] = "published (reference case spouting.u_ms_measured)";
  j["effect_interval_method"] =
      "independent studies: each side of candidate - baseline combines the matching sides of the two profile-likelihood"
      " intervals in quadrature (approximate)";
  nlohmann::json studies = nlohmann::json::array();
  for (const auto& s : m.studies)
    studies.push_back({{"candidate", s.candidate},
                       {"scale", s.scale},
                       {"load_g", s.load_g},
                       {"dir", s.dir},
                       {"note", s.note},
                       {"parameter_set", s.parameter_set},
                       {"drag_law", s.drag_law},
                       {"turbulence_model", s.turbulence_model},
                       {"geometry", s.geometry},
                       {"mapping", s.mapping},
                       {"packed_bed_path", s.packed_bed_path},
                       {"cell_size_m", s.cell_size_m > 0 ? nlohmann::json(s.cell_size_m) : nlohmann::json(nullptr)},
                       {"coarse_grain_ratio", s.coarse_grain_ratio},
                       {"n_holds", s.n_holds},
                       {"complete", s.complete},
                       {"simulated_time_s", s.simulated_time_s},
                       {"hold_wall_time_s", s.hold_wall_time_s},
                       {"derived", s.derived},
                       {"u_scale", s.u_scale},
                       {"derived_from", s.derived ? nlohmann::json(s.derived_from) : nlohmann::json(nullptr)}});
  j["studies"] = studies;
  nlohmann::json devs = nlohmann::json::array();
  for (const auto& v : d.deviations)
    devs.push_back({{"candidate", v.candidate},
                    {"scale", v.scale},
                    {"load_g", v.load_g},
                    {"criterion", v.criterion},
                    {"measured_u_ms_m_s", v.measured_m_s},
                    {"u_ms_m_s", NumOrNull(v.u_ms_m_s)},
                    {"deviation_m_s", NumOrNull(v.deviation_m_s)},
                    {"deviation_ci95_m_s", {NumOrNull(v.deviation_low_m_s), NumOrNull(v.deviation_high_m_s)}},
                    {"measured_inside", v.measured_inside},
                    {"paper_cfd_dem_u_ms_m_s", NumOrNull(v.paper_cfd_dem_m_s)},
                    {"paper_cfd_dem_inside", v.paper_cfd_dem_inside},
                    {"n_holds", v.n_holds},
                    {"derived", v.derived}});
  j["deviations"] = devs;
  nlohmann::json cands = nlohmann::json::array();
  for (const auto& c : m.candidates)
    cands.push_back({{"name", c.name},
                     {"mechanism", c.mechanism},
                     {"extension", c.extension},
                     {"range", c.range},
                     {"checks", c.checks},
                     {"checks_evidence", c.checks_evidence},
                     {"rescale_geometry", c.rescale_geometry.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.rescale_geometry)},
                     {"u_scale", c.u_scale}});
  j["candidates"] = cands;
  nlohmann::json checks = nlohmann::json::array();
  for (const auto& r : d.rescale_checks)
    checks.push_back({{"candidate", r.candidate},
                      {"scale", r.scale},
                      {"load_g", r.load_g},
                      {"criterion", r.criterion},
                      {"u_scale", r.u_scale},
                      {"predicted_u_ms_m_s", NumOrNull(r.predicted_m_s)},
                      {"predicted_ci95_m_s", {NumOrNull(r.predicted_low_m_s), NumOrNull(r.predicted_high_m_s)}},
                      {"run_u_ms_m_s", NumOrNull(r.run_m_s)},
                      {"run_ci95_m_s", {NumOrNull(r.run_low_m_s), NumOrNull(r.run_high_m_s)}},
                      {"run_minus_predicted_m_s", NumOrNull(r.difference_m_s)},
                      {"run_minus_predicted_ci95_m_s", {NumOrNull(r.difference_low_m_s), NumOrNull(r.difference_high_m_s)}},
                      {"consistent", r.consistent}});
  j["rescale_checks"] = checks;
  nlohmann::json gains = nlohmann::json::array();
  for (const auto& g : d.gains)
    gains.push_back({{"candidate", g.candidate},
                     {"scale", g.scale},
                     {"load_g", g.load_g},
                     {"criterion", d.primary_criterion},
                     {"derived", g.derived},
                     {"deviation_before_m_s", NumOrNull(g.before_m_s)},
                     {"deviation_before_ci95_m_s", {NumOrNull(g.before_low_m_s), NumOrNull(g.before_high_m_s)}},
                     {"deviation_after_m_s", NumOrNull(g.after_m_s)},
                     {"deviation_after_ci95_m_s", {NumOrNull(g.after_low_m_s), NumOrNull(g.after_high_m_s)}},
                     {"gain_m_s", NumOrNull(g.gain_m_s)},
                     {"measured_inside_before", g.inside_before},
                     {"measured_inside_after", g.inside_after}});
  j["gains"] = gains;
  nlohmann::json verdicts = nlohmann::json::array();
  for (const auto& v : d.verdicts) {
    nlohmann::json eff = nlohmann::json::array();
    for (const auto& f : v.effects)
      eff.push_back({{"load_g", f.load_g},
                     {"effect_m_s", NumOrNull(f.effect_m_s)},
                     {"effect_ci95_m_s", {NumOrNull(f.effect_low_m_s), NumOrNull(f.effect_high_m_s)}},
                     {"resolved", f.resolved},
                     {"toward_measured", f.toward_measured},
                     {"measured_inside_after", f.inside_after}});
    verdicts.push_back({{"candidate", v.candidate},
                        {"scale", v.scale},
                        {"verdict", v.verdict},
                        {"why", v.why},
                        {"missing_loads_g", v.missing_loads},
                        {"max_ci95_half_width_m_s", NumOrNull(v.max_ci95_half_width_m_s)},
                        {"effects", eff}});
  }
  j["verdicts"] = verdicts;
  nlohmann::json offsets = nlohmann::json::array();
  for (const auto& o : d.quick_minus_full)
    offsets.push_back({{"load_g", o.load_g},
                       {"criterion", o.criterion},
                       {"quick_minus_full_m_s", NumOrNull(o.offset_m_s)},
                       {"ci95_m_s", {NumOrNull(o.low_m_s), NumOrNull(o.high_m_s)}},
                       {"resolved", o.resolved}});
  j["quick_minus_full"] = offsets;
  nlohmann::json trends = nlohmann::json::array();
  for (const auto& t : d.load_trends)
    trends.push_back({{"candidate", t.candidate},
                      {"scale", t.scale},
                      {"light_load_g", t.light_load_g},
                      {"heavy_load_g", t.heavy_load_g},
                      {"trend_points", NumOrNull(t.trend_points)},
                      {"ci95_points", {NumOrNull(t.low_points), NumOrNull(t.high_points)}},
                      {"resolved", t.resolved}});
  j["load_trends"] = trends;
  j["paper_cfd_dem_trend_points"] = NumOrNull(d.paper_cfd_dem_trend_points);
  nlohmann::json concl = nlohmann::json::array();
  for (const auto& c : d.conclusions)
    concl.push_back({{"scale", c.scale},
                     {"baseline_loads_g", c.baseline_loads},
                     {"loads_outside_g", c.loads_outside},
                     {"cause", c.cause.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.cause)},
                     {"summary", c.summary}});
  j["conclusions"] = concl;
  return j;
}

std::string BedDiagnosisMarkdown(const BedDiagnosis& d, const BedDiagnosisManifest& m) {
  std::ostringstream os;
  auto f2 = [](double v) { return std::isfinite(v) ? Fmt("%.2f", v) : std::string("-"); };
  auto signed2 = [](double v) { return std::isfinite(v) ? Fmt("%+.2f", v) : std::string("-"); };
  os << "Deviation of U_ms from the measured value (published), per study and criterion (95 % intervals):\n\n"
     << "| candidate | scale | load (g) | criterion | holds | U_ms (m/s) | measured (m/s) | deviation (m/s) | "
        "deviation 95 % (m/s) | measured inside? | paper's CFD-DEM (m/s) | it inside? |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& v : d.deviations)
    os << "| " << v.candidate << (v.derived ? " (derived)" : "") << " | " << v.scale << " | " << v.load_g << " | "
       << v.criterion << " | " << v.n_holds
       << " | " << (v.bracketed ? f2(v.u_ms_m_s) : std::string("not bracketed")) << " | " << f2(v.measured_m_s)
       << " | " << signed2(v.deviation_m_s) << " | "
       << (v.bracketed ? "[" + signed2(v.deviation_low_m_s) + ", " + signed2(v.deviation_high_m_s) + "]"
                       : std::string("-"))
       << " | " << (v.bracketed ? (v.measured_inside ? "yes" : "**no**") : "-") << " | " << f2(v.paper_cfd_dem_m_s)
       << " | " << (v.bracketed && std::isfinite(v.paper_cfd_dem_m_s) ? (v.paper_cfd_dem_inside ? "yes" : "no") : "-")
       << " |\n";
  os << "\nCandidates (" << d.primary_criterion << " criterion; effect = candidate - baseline, same scale and load):\n\n"
     << "| candidate | scale | verdict | effect per load (m/s, 95 %) | why |\n|---|---|---|---|---|\n";
  std::vector<std::string> not_run;  // no study at any scale
  std::set<std::string> run;
  for (const auto& v : d.verdicts)
    if (v.verdict != "not_run") run.insert(v.candidate);
  for (const auto& v : d.verdicts)
    if (!run.count(v.candidate) && std::find(not_run.begin(), not_run.end(), v.candidate) == not_run.end())
      not_run.push_back(v.candidate);
  if (run.empty()) os << "| (no candidate study yet) | | | | |\n";
  for (const auto& v : d.verdicts) {
    if (v.verdict == "not_run") continue;
    std::string eff;
    for (const auto& f : v.effects) {
      if (!eff.empty()) eff += "; ";
      eff += std::to_string(f.load_g) + " g: " +
             (std::isfinite(f.effect_m_s)
                  ? signed2(f.effect_m_s) + " [" + signed2(f.effect_low_m_s) + ", " + signed2(f.effect_high_m_s) + "]"
                  : std::string("-"));
    }
    os << "| " << v.candidate << " | " << v.scale << " | " << v.verdict << " | " << (eff.empty() ? "-" : eff)
       << " | " << MarkdownCell(v.why) << " |\n";
  }
  if (!not_run.empty()) {
    os << "\nNot run at any scale yet (no study in the manifest):\n\n";
    for (const auto& name : not_run)
      for (const auto& c : m.candidates)
        if (c.name == name) os << "- " << c.name << ": " << c.mechanism << "; to run: " << c.extension << ".\n";
  }
  if (!d.gains.empty()) {
    os << "\nGain per load (" << d.primary_criterion
       << " criterion): deviation U_ms - measured before (baseline) and after (candidate), each with its 95 % interval; "
          "gain = |before| - |after| (> 0: closer), its uncertainty the effect's above:\n\n"
       << "| candidate | scale | load (g) | before (m/s, 95 %) | after (m/s, 95 %) | gain (m/s) | measured inside "
          "before / after |\n|---|---|---|---|---|---|---|\n";
    auto dev = [&](double v, double lo, double hi) {
      return signed2(v) + " [" + signed2(lo) + ", " + signed2(hi) + "]";
    };
    for (const auto& g : d.gains)
      os << "| " << g.candidate << (g.derived ? " (derived)" : "") << " | " << g.scale << " | " << g.load_g << " | "
         << dev(g.before_m_s, g.before_low_m_s, g.before_high_m_s) << " | "
         << dev(g.after_m_s, g.after_low_m_s, g.after_high_m_s) << " | " << signed2(g.gain_m_s) << " | "
         << (g.inside_before ? "yes" : "no") << " / " << (g.inside_after ? "yes" : "no") << " |\n";
  }
  if (!d.quick_minus_full.empty()) {
    os << "\nQuick minus full scale, baseline (95 %, independent studies):\n\n"
       << "| load (g) | criterion | quick - full (m/s) | 95 % (m/s) | resolved from 0? |\n|---|---|---|---|---|\n";
    for (const auto& o : d.quick_minus_full)
      os << "| " << o.load_g << " | " << o.criterion << " | " << signed2(o.offset_m_s) << " | [" << signed2(o.low_m_s)
         << ", " << signed2(o.high_m_s) << "] | " << (o.resolved ? "yes" : "no") << " |\n";
  }
  if (!d.rescale_checks.empty()) {
    os << "\nRescale checks: a velocity-rescale candidate's run against its prediction from the baseline (U x u_scale; "
          "95 %, independent studies):\n\n"
       << "| candidate | scale | load (g) | criterion | predicted (m/s) | run (m/s) | run - predicted (m/s, 95 %) | "
          "consistent? |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& r : d.rescale_checks)
      os << "| " << r.candidate << " | " << r.scale << " | " << r.load_g << " | " << r.criterion << " | "
         << f2(r.predicted_m_s) << " [" << f2(r.predicted_low_m_s) << ", " << f2(r.predicted_high_m_s) << "] | "
         << f2(r.run_m_s) << " [" << f2(r.run_low_m_s) << ", " << f2(r.run_high_m_s) << "] | "
         << signed2(r.difference_m_s) << " [" << signed2(r.difference_low_m_s) << ", " << signed2(r.difference_high_m_s)
         << "] | " << (r.consistent ? "yes" : "**no**") << " |\n";
  }
  if (!d.load_trends.empty()) {
    os << "\nLoad trend (" << d.primary_criterion
       << " criterion): relative deviation at the lightest load minus at the heaviest, percentage points (95 %); "
          "the reference paper's own CFD-DEM: "
       << Fmt("%+.1f", d.paper_cfd_dem_trend_points) << " points, the measurement itself 0:\n\n"
       << "| candidate | scale | loads (g) | trend (points) | 95 % (points) | resolved from 0? |\n|---|---|---|---|---|---|\n";
    for (const auto& t : d.load_trends)
      os << "| " << t.candidate << " | " << t.scale << " | " << t.light_load_g << " - " << t.heavy_load_g << " | "
         << Fmt("%+.1f", t.trend_points) << " | [" << Fmt("%+.1f", t.low_points) << ", " << Fmt("%+.1f", t.high_points)
         << "] | " << (t.resolved ? "yes" : "no") << " |\n";
  }
  os << "\n";
  for (const auto& c : d.conclusions) os << "- " << c.summary << ".\n";
  return os.str();
}

}  // namespace demcal::calib
