#include "demcal/calib/spout_run_state.hpp"

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <set>
#include <utility>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

namespace demcal::calib {
namespace {

using Json = nlohmann::json;

// The value as the message shows it: JSON text, cut to a readable length.
std::string Shown(const Json& v) {
  constexpr std::size_t kMaxShown = 60;  // characters of a value in a message
  std::string s = v.dump();
  if (s.size() > kMaxShown) s = s.substr(0, kMaxShown) + "...";
  return s;
}

class StateReader {
 public:
  explicit StateReader(const std::string& path) : path_(path) {}

  [[noreturn]] void Fail(const std::string& field, const Json* value, const std::string& rule) const {
    throw InputError::Key(path_, 0, field, value ? Shown(*value) : "", rule);
  }
  const Json& At(const Json& obj, const std::string& key, const std::string& field) const {
    if (!obj.contains(key)) Fail(field, nullptr, "missing");
    return obj.at(key);
  }
  double Finite(const Json& v, const std::string& field) const {
    if (!v.is_number() || !std::isfinite(v.get<double>())) Fail(field, &v, "must be a finite number");
    return v.get<double>();
  }
  long long Integer(const Json& v, const std::string& field, long long lo, long long hi) const {
    const bool integral = v.is_number_integer() && (v.is_number_unsigned() ? v.get<unsigned long long>() <=
                                                                                 static_cast<unsigned long long>(hi)
                                                                           : true);
    if (!integral || v.get<long long>() < lo || v.get<long long>() > hi)
      Fail(field, &v, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return v.get<long long>();
  }
  const Json& Array(const Json& v, const std::string& field) const {
    if (!v.is_array()) Fail(field, &v, "must be an array");
    return v;
  }

  SpoutRunStateBin Bin(const Json& b, const std::string& f, std::size_t plane_cells) const {
    constexpr long long kIntMax = std::numeric_limits<int>::max();
    if (!b.is_object()) Fail(f, &b, "must be an object");
    SpoutRunStateBin v;
    v.branch = static_cast<int>(Integer(At(b, "branch", f + ".branch"), f + ".branch", 0, kSpoutRunStateMaxBranch));
    v.index = static_cast<int>(Integer(At(b, "index", f + ".index"), f + ".index", -kIntMax, kIntMax));
    v.u_sum = Finite(At(b, "u_sum", f + ".u_sum"), f + ".u_sum");
    v.dp_sum = Finite(At(b, "dp_sum", f + ".dp_sum"), f + ".dp_sum");
    const Json& dp_sq = At(b, "dp_sq", f + ".dp_sq");
    v.dp_sq = Finite(dp_sq, f + ".dp_sq");
    if (v.dp_sq < 0) Fail(f + ".dp_sq", &dp_sq, "must be >= 0 (a sum of squares)");
    v.n = static_cast<int>(Integer(At(b, "n", f + ".n"), f + ".n", 0, kIntMax));
    v.phi_n = static_cast<int>(Integer(At(b, "phi_n", f + ".phi_n"), f + ".phi_n", 0, v.n));
    const Json& phi = Array(At(b, "phi_sum", f + ".phi_sum"), f + ".phi_sum");
    if (!(phi.empty() && v.phi_n == 0) && phi.size() != plane_cells)
      Fail(f + ".phi_sum", nullptr,
           "has " + std::to_string(phi.size()) + " values; must have the grid's nx * nz = " +
               std::to_string(plane_cells) + (v.phi_n == 0 ? " (or none)" : ""));
    v.phi_sum.reserve(phi.size());
    for (std::size_t c = 0; c < phi.size(); ++c) v.phi_sum.push_back(Finite(phi[c], f + ".phi_sum[" + std::to_string(c) + "]"));
    return v;
  }

  SpoutRunStateRecord Read(const Json& j, std::size_t plane_cells) const {
    if (!j.is_object()) Fail("", nullptr, "not a run state (a JSON object expected)");
    SpoutRunStateRecord s;
    const Json& t = At(j, "time_s", "time_s");
    s.time_s = Finite(t, "time_s");
    if (s.time_s < 0) Fail("time_s", &t, "must be >= 0");
    s.steps = static_cast<long>(Integer(At(j, "steps", "steps"), "steps", 0, std::numeric_limits<long>::max()));
    const Json& series = Array(At(j, "series", "series"), "series");
    s.series.reserve(series.size());
    for (std::size_t r = 0; r < series.size(); ++r) {
      const std::string f = "series[" + std::to_string(r) + "]";
      if (!series[r].is_array() || series[r].size() != 3) Fail(f, &series[r], "must be [t, u, dp]");
      s.series.push_back({Finite(series[r][0], f + "[0]"), Finite(series[r][1], f + "[1]"), Finite(series[r][2], f + "[2]")});
    }
    const Json& bins = Array(At(j, "bins", "bins"), "bins");
    std::set<std::pair<int, int>> seen;
    for (std::size_t k = 0; k < bins.size(); ++k) {
      const std::string f = "bins[" + std::to_string(k) + "]";
      s.bins.push_back(Bin(bins[k], f, plane_cells));
      if (!seen.insert({s.bins.back().branch, s.bins.back().index}).second)
        Fail(f, nullptr, "branch " + std::to_string(s.bins.back().branch) + ", index " +
                             std::to_string(s.bins.back().index) + " appears twice");
    }
    if (j.contains("checkpoint_files")) {
      const Json& g = j.at("checkpoint_files");
      if (!g.is_string()) Fail("checkpoint_files", &g, "must be a string");
      s.checkpoint_files = g.get<std::string>();
      if (s.checkpoint_files.find('/') != std::string::npos || s.checkpoint_files == "." ||
          s.checkpoint_files == ".." || s.checkpoint_files.find('\0') != std::string::npos)
        Fail("checkpoint_files", &g, "must be a file name beside the state file (no directory part)");
    }
    return s;
  }

  // The developed-spouting start record (start/start.json; StartToJson in spouted_bed_run.cpp writes it).
  SpoutStart Start(const Json& j) const {
    if (!j.is_object()) Fail("", nullptr, "not a start record (a JSON object expected)");
    SpoutStart s;
    const Json& cks = Array(At(j, "checkpoints", "checkpoints"), "checkpoints");
    if (cks.empty()) Fail("checkpoints", &cks, "must name at least one start state");
    for (std::size_t k = 0; k < cks.size(); ++k) {
      if (!cks[k].is_string() || cks[k].get<std::string>().empty())
        Fail("checkpoints[" + std::to_string(k) + "]", &cks[k], "must be a checkpoint prefix (a non-empty string)");
      s.checkpoints.push_back(cks[k].get<std::string>());
    }
    const Json& times = Array(At(j, "times_s", "times_s"), "times_s");
    if (times.size() != cks.size())
      Fail("times_s", nullptr, "has " + std::to_string(times.size()) + " values; must have one per checkpoint (" +
                                   std::to_string(cks.size()) + ")");
    for (std::size_t k = 0; k < times.size(); ++k) s.times_s.push_back(Finite(times[k], "times_s[" + std::to_string(k) + "]"));
    auto at_least = [&](const char* key, double lo, bool strict) {
      const Json& v = At(j, key, key);
      const double x = Finite(v, key);
      if (strict ? !(x > lo) : !(x >= lo)) Fail(key, &v, std::string("must be ") + (strict ? "> " : ">= ") + Shown(Json(lo)));
      return x;
    };
    s.dp_reference_pa = Finite(At(j, "dp_reference_pa", "dp_reference_pa"), "dp_reference_pa");
    s.dp_reference_sd_pa = at_least("dp_reference_sd_pa", 0, false);
    s.static_surface_z_m = Finite(At(j, "static_surface_z_m", "static_surface_z_m"), "static_surface_z_m");
    s.bed_mass_kg = at_least("bed_mass_kg", 0, true);
    s.simulated_time_s = at_least("simulated_time_s", 0, false);
    s.wall_time_s = at_least("wall_time_s", 0, false);
    s.u_develop_m_s = at_least("u_develop_m_s", 0, true);
    if (j.contains("dp_reference_stationary")) {
      const Json& v = j.at("dp_reference_stationary");
      if (!v.is_boolean()) Fail("dp_reference_stationary", &v, "must be true or false");
      s.dp_reference_stationary = v.get<bool>();
    }
    if (j.contains("courant_max") && !j.at("courant_max").is_null()) s.courant_max = at_least("courant_max", 0, false);
    return s;
  }

 private:
  std::string path_;
};

}  // namespace

SpoutRunStateRecord ParseSpoutRunState(const std::string& text, const std::string& path, std::size_t plane_cells) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::exception& e) {
    throw InputError::File(path, 0, std::string("not a run state (JSON): ") + e.what());
  }
  return StateReader(path).Read(j, plane_cells);
}

SpoutStart SpoutStartFromJson(const std::string& text, const std::string& path) {
  Json j;
  try {
    j = Json::parse(text);
  } catch (const Json::exception& e) {
    throw InputError::File(path, 0, std::string("not a start record (JSON): ") + e.what());
  }
  return StateReader(path).Start(j);
}

}  // namespace demcal::calib
