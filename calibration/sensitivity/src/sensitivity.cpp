// Sensitivity studies: plan, point files, round-robin evaluation, OAT and
// Morris statistics. See sensitivity.hpp and docs/sensitivity.md.
#include "demcal/calib/sensitivity.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/number_format.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/dem/durable_file.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
const char* const kDesignFile = "sensitivity design";

// Shortest round-trip text of a double (exact, locale-free).
std::string Exact(double v) { return FormatNumber(v); }

std::uint64_t Fnv1a64(std::string_view s) {
  std::uint64_t h = 14695981039346656037ull;
  for (unsigned char c : s) {
    h ^= c;
    h *= 1099511628211ull;
  }
  return h;
}

// Unbiased integer in [0, n) from a 64-bit engine (std distributions are
// implementation-defined; this keeps the plan identical across libraries).
std::uint64_t Below(std::mt19937_64& rng, std::uint64_t n) {
  const std::uint64_t limit = std::numeric_limits<std::uint64_t>::max() -
                              std::numeric_limits<std::uint64_t>::max() % n;
  for (;;) {
    const std::uint64_t r = rng();
    if (r < limit) return r % n;
  }
}

void Log(const EvaluateOptions& o, const std::string& s) {
  if (o.log) o.log(s);
}

json NumberOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }
double NumberOrNaN(const json& j) { return j.is_number() ? j.get<double>() : kNaN; }

json OutputsJson(const Outputs& o, const std::vector<std::string>& names) {
  json j = json::object();
  for (const auto& n : names) {
    auto it = o.find(n);
    j[n] = NumberOrNull(it == o.end() ? kNaN : it->second);
  }
  return j;
}

double Get(const Outputs& o, const std::string& name) {
  auto it = o.find(name);
  return it == o.end() ? kNaN : it->second;
}

// Atomic file write: temporary name in the same folder, fsync, rename, fsync
// the folder (dem/durable_file.hpp).
void WriteAtomically(const fs::path& path, const std::string& text) { dem::WriteFileAtomically(path.string(), text); }

std::string ReadFile(const fs::path& p) {
  std::optional<std::string> text = ReadWholeFile(p.string());
  if (!text) throw std::runtime_error("cannot read " + p.string());
  return *std::move(text);
}

fs::path PointsDir(const std::string& out_dir) { return fs::path(out_dir) / "points"; }

// A finished record whose factors are those of the plan's point.
bool Matches(const PointRecord& r, const StudyPoint& p) {
  return r.id == p.id && r.x.names == p.x.names && r.x.values == p.x.values && r.x.drag_law == p.x.drag_law;
}

std::optional<PointRecord> ReadPoint(const StudyPoint& p, const std::string& out_dir) {
  const fs::path path = PointsDir(out_dir) / (p.id + ".json");
  std::error_code ec;
  if (!fs::exists(path, ec)) return std::nullopt;
  try {
    PointRecord r = ParsePointRecord(ReadFile(path));
    if (!Matches(r, p)) return std::nullopt;
    return r;
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

struct PlanBuilder {
  const StudyDesign& d;
  StudyPlan plan;
  std::map<std::string, int> index;

  int Add(std::vector<double> values, const std::string& law, const std::string& role) {
    StudyPoint p;
    p.x.names.reserve(d.factors.size());
    for (const auto& f : d.factors) p.x.names.push_back(f.name);
    p.x.values = std::move(values);
    p.x.drag_law = law;
    p.id = PointId(d.context, p.x);
    auto [it, inserted] = index.emplace(p.id, static_cast<int>(plan.points.size()));
    if (inserted) plan.points.push_back(std::move(p));
    plan.points[it->second].roles.push_back(role);
    return it->second;
  }
};

double Mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? kNaN : s / static_cast<double>(v.size());
}

std::string CsvNumber(double v) { return std::isfinite(v) ? Exact(v) : std::string(); }

}  // namespace

double Factors::at(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return values.at(i);
  throw std::out_of_range("no factor named " + std::string(name));
}

void ValidateStudyDesign(const StudyDesign& d) {
  auto bad = [](const std::string& key, const std::string& value, const std::string& rule) {
    return InputError(kDesignFile, 0, InputError::FieldKind::kKey, key, value, rule);
  };
  if (!d.oat && !d.morris) throw bad("method", "", "choose oat, morris or both");
  if (d.factors.empty() && d.drag_laws.size() < 2) throw bad("factors", "", "no factor to vary");
  std::set<std::string> names;
  for (const auto& f : d.factors) {
    if (f.name.empty()) throw bad("factor", "\"\"", "factor names must not be empty");
    if (!names.insert(f.name).second) throw bad("factor", f.name, "appears twice");
    if (!std::isfinite(f.low) || !std::isfinite(f.high) || !std::isfinite(f.base))
      throw bad("factor " + f.name, "", "low, base and high must be finite");
    if (!(f.low < f.high))
      throw bad("factor " + f.name, FormatNumberForMessage(f.low) + ":" + FormatNumberForMessage(f.high),
                "range must have low < high");
    if (f.base < f.low || f.base > f.high)
      throw bad("factor " + f.name, FormatNumberForMessage(f.base),
                "base must lie in [" + FormatNumberForMessage(f.low) + ", " + FormatNumberForMessage(f.high) + "]");
  }
  std::set<std::string> laws;
  for (const auto& l : d.drag_laws)
    if (!laws.insert(l).second) throw bad("drag_laws", l, "appears twice");
  if (d.morris) {
    if (d.factors.empty()) throw bad("method", "morris", "Morris needs at least one continuous factor");
    if (d.trajectories < 1) throw bad("trajectories", std::to_string(d.trajectories), "must be >= 1");
    if (d.levels < 2 || d.levels % 2 != 0)
      throw bad("levels", std::to_string(d.levels), "must be even and >= 2 (Delta = p / (2 (p - 1)))");
  }
  if (d.output_names.empty()) throw bad("outputs", "", "no output names");
}

std::string PointId(const std::string& context, const Factors& x) {
  std::string s = "demcal-sensitivity-point-v1\n" + context + "\n";
  for (std::size_t i = 0; i < x.names.size(); ++i) s += x.names[i] + "=" + Exact(x.values.at(i)) + "\n";
  s += "drag_law=" + x.drag_law + "\n";
  char buf[17];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(Fnv1a64(s)));
  return buf;
}

StudyPlan PlanStudy(const StudyDesign& d) {
  ValidateStudyDesign(d);
  PlanBuilder b{d, {}, {}};
  const std::size_t k = d.factors.size();
  const std::string base_law = d.drag_laws.empty() ? std::string() : d.drag_laws[0];
  std::vector<double> base(k);
  for (std::size_t i = 0; i < k; ++i) base[i] = d.factors[i].base;

  // OAT points. The drag-law alternatives at the base point are planned
  // whenever there are several laws (Morris does not vary the law).
  if (d.oat || d.drag_laws.size() > 1) {
    b.plan.oat_base = b.Add(base, base_law, "oat:base");
    if (!d.drag_laws.empty()) b.plan.oat_drag.push_back(b.plan.oat_base);
    for (std::size_t l = 1; l < d.drag_laws.size(); ++l)
      b.plan.oat_drag.push_back(b.Add(base, d.drag_laws[l], "oat:drag:" + d.drag_laws[l]));
  }
  if (d.oat) {
    for (std::size_t i = 0; i < k; ++i) {
      std::vector<double> lo = base, hi = base;
      lo[i] = d.factors[i].low;
      hi[i] = d.factors[i].high;
      b.plan.oat_low.push_back(b.Add(lo, base_law, "oat:low:" + d.factors[i].name));
      b.plan.oat_high.push_back(b.Add(hi, base_law, "oat:high:" + d.factors[i].name));
    }
  }

  // Morris trajectories: start level uniform on {0..p-1} per factor, factors
  // moved in a random order, each by Delta up if that stays on the grid, else
  // down (p even: every level has exactly one admissible move, which samples
  // the pairs (l, l + Delta) and both directions with equal probability, as
  // Morris's orientation matrix B* does).
  if (d.morris) {
    const int p = d.levels;
    const int step = p / 2;
    b.plan.morris_delta = static_cast<double>(step) / static_cast<double>(p - 1);
    std::mt19937_64 rng(d.seed);
    auto value_at = [&](std::size_t i, int level) {
      const auto& f = d.factors[i];
      return f.low + (f.high - f.low) * (static_cast<double>(level) / static_cast<double>(p - 1));
    };
    for (int t = 0; t < d.trajectories; ++t) {
      std::vector<int> level(k);
      for (std::size_t i = 0; i < k; ++i) level[i] = static_cast<int>(Below(rng, static_cast<std::uint64_t>(p)));
      std::vector<int> order(k);
      for (std::size_t i = 0; i < k; ++i) order[i] = static_cast<int>(i);
      for (std::size_t i = k; i > 1; --i) std::swap(order[i - 1], order[Below(rng, i)]);
      auto values = [&] {
        std::vector<double> v(k);
        for (std::size_t i = 0; i < k; ++i) v[i] = value_at(i, level[i]);
        return v;
      };
      const std::string tag = "morris:t" + std::to_string(t) + ":s";
      std::vector<int> pts{b.Add(values(), base_law, tag + "0")};
      std::vector<int> fac, dir;
      for (std::size_t s = 0; s < k; ++s) {
        const int i = order[s];
        const int dsign = (level[i] + step <= p - 1) ? +1 : -1;
        level[i] += dsign * step;
        pts.push_back(b.Add(values(), base_law, tag + std::to_string(s + 1)));
        fac.push_back(i);
        dir.push_back(dsign);
      }
      b.plan.morris_points.push_back(std::move(pts));
      b.plan.morris_factor.push_back(std::move(fac));
      b.plan.morris_direction.push_back(std::move(dir));
    }
  }
  return std::move(b.plan);
}

std::string PointRecordJson(const PointRecord& r) {
  json j;
  j["id"] = r.id;
  json f = json::object();
  for (std::size_t i = 0; i < r.x.names.size(); ++i) f[r.x.names[i]] = r.x.values.at(i);
  j["factor_names"] = r.x.names;   // order matters for the id
  j["factors"] = f;
  j["drag_law"] = r.x.drag_law;
  json o = json::object();
  for (const auto& [k, v] : r.outputs) o[k] = NumberOrNull(v);
  j["outputs"] = o;
  j["ok"] = r.ok;
  j["error"] = r.error;
  j["rank"] = r.rank;
  j["wall_time_s"] = r.wall_time_s;
  return j.dump(2);
}

PointRecord ParsePointRecord(std::string_view text) {
  const json j = json::parse(text);   // throws json::parse_error (a std::exception)
  PointRecord r;
  r.id = j.at("id").get<std::string>();
  r.x.names = j.at("factor_names").get<std::vector<std::string>>();
  for (const auto& n : r.x.names) r.x.values.push_back(j.at("factors").at(n).get<double>());
  r.x.drag_law = j.at("drag_law").get<std::string>();
  for (const auto& [k, v] : j.at("outputs").items()) r.outputs[k] = NumberOrNaN(v);
  r.ok = j.at("ok").get<bool>();
  r.error = j.value("error", std::string());
  r.rank = j.value("rank", 0);
  r.wall_time_s = j.value("wall_time_s", 0.0);
  return r;
}

namespace {

// Scan (every rank, before anyone writes): the plan's points still to do
// (not on disk, or failed with o.retry_failed); counts the done ones in rep.
std::vector<int> PendingPoints(const StudyPlan& plan, const EvaluateOptions& o, EvaluateReport& rep) {
  std::vector<int> pending;
  for (int i = 0; i < rep.n_points; ++i) {
    const auto r = ReadPoint(plan.points[i], o.out_dir);
    if (r && (r->ok || !o.retry_failed))
      ++rep.n_done_before;
    else
      pending.push_back(i);
  }
  return pending;
}

// Temporary files of a killed run (".<id>.json.tmp.<pid>"): nobody writes
// before the barrier that follows, so they are all stale.
void RemoveStaleTemporaries(const fs::path& dir) {
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.size() > 1 && n[0] == '.' && n.find(".json.tmp.") != std::string::npos) fs::remove(e.path(), ec);
  }
}

// True when this rank stops before its next point (--stop-after reached or a stop request).
bool StopBeforeNextPoint(const StudyComm& comm, const EvaluateOptions& o, EvaluateReport& rep) {
  if (o.stop_after > 0 && rep.n_computed >= o.stop_after) {
    rep.stopped_early = true;
    Log(o, "rank " + std::to_string(comm.rank) + ": stopping after " + std::to_string(rep.n_computed) +
               " points (--stop-after); rerun to resume");
    return true;
  }
  if (dem::StopRequested()) {
    rep.stop_signal = dem::StopSignal();
    Log(o, "rank " + std::to_string(comm.rank) + ": interrupted (signal " + std::to_string(rep.stop_signal) +
               ") after " + std::to_string(rep.n_computed) + " points; rerun the same command to resume");
    return true;
  }
  return false;
}

// Evaluates one point and writes its file (a failure is recorded in it);
// false when a stop request interrupted the point (no file: a rerun resumes it).
bool EvaluatePoint(const StudyPoint& p, const Evaluator& evaluator, const StudyComm& comm, const EvaluateOptions& o,
                   const fs::path& dir, EvaluateReport& rep) {
  PointRecord r;
  r.id = p.id;
  r.x = p.x;
  r.rank = comm.rank;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    r.outputs = evaluator(p.x);
  } catch (const std::exception& e) {
    if (dem::StopRequested()) {  // interrupted part-way: no file, a rerun resumes it
      rep.stop_signal = dem::StopSignal();
      Log(o, "rank " + std::to_string(comm.rank) + ": point " + p.id + " interrupted (signal " +
                 std::to_string(rep.stop_signal) + "): " + e.what() + "; rerun the same command to resume");
      return false;
    }
    r.ok = false;
    r.error = e.what();
    r.outputs.clear();
    ++rep.n_failed;
    Log(o, "rank " + std::to_string(comm.rank) + ": point " + p.id + " failed: " + r.error);
  }
  r.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  WriteAtomically(dir / (p.id + ".json"), PointRecordJson(r));
  ++rep.n_computed;
  char took[64];
  std::snprintf(took, sizeof(took), " done in %.3g s", r.wall_time_s);
  Log(o, "rank " + std::to_string(comm.rank) + ": point " + p.id + took);
  return true;
}

}  // namespace

EvaluateReport EvaluateStudyPoints(const StudyPlan& plan, const Evaluator& evaluator, const StudyComm& comm,
                                   const EvaluateOptions& o) {
  if (o.out_dir.empty()) throw InputError(kDesignFile, 0, InputError::FieldKind::kKey, "out_dir", "", "must not be empty");
  if (comm.size < 1 || comm.rank < 0 || comm.rank >= comm.size)
    throw std::invalid_argument("StudyComm: rank " + std::to_string(comm.rank) + " of " + std::to_string(comm.size));
  const fs::path dir = PointsDir(o.out_dir);
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec && !fs::is_directory(dir)) throw std::runtime_error("cannot create " + dir.string() + ": " + ec.message());

  // Scan, then the barrier: all ranks see the same set of finished points
  // and deal the same pending list.
  EvaluateReport rep;
  rep.n_points = static_cast<int>(plan.points.size());
  const std::vector<int> pending = PendingPoints(plan, o, rep);
  if (comm.rank == 0) RemoveStaleTemporaries(dir);
  if (comm.barrier) comm.barrier();
  if (comm.rank == 0)
    Log(o, "resuming: " + std::to_string(rep.n_done_before) + " of " + std::to_string(rep.n_points) +
               " points already done");

  std::vector<int> mine;
  for (std::size_t k = 0; k < pending.size(); ++k)
    if (static_cast<int>(k % static_cast<std::size_t>(comm.size)) == comm.rank) mine.push_back(pending[k]);
  rep.n_assigned = static_cast<int>(mine.size());

  for (std::size_t m = 0; m < mine.size(); ++m) {
    if (StopBeforeNextPoint(comm, o, rep)) break;
    const StudyPoint& p = plan.points[mine[m]];
    Log(o, "rank " + std::to_string(comm.rank) + "/" + std::to_string(comm.size) + ": point " +
               std::to_string(m + 1) + " of " + std::to_string(mine.size()) + " (" +
               std::to_string(pending.size()) + " pending, " + std::to_string(rep.n_points) + " in all) id " +
               p.id);
    if (!EvaluatePoint(p, evaluator, comm, o, dir, rep)) break;
  }
  if (comm.barrier) comm.barrier();
  return rep;
}

std::vector<std::optional<PointRecord>> ReadPointRecords(const StudyPlan& plan, const std::string& out_dir) {
  std::vector<std::optional<PointRecord>> out;
  out.reserve(plan.points.size());
  for (const auto& p : plan.points) out.push_back(ReadPoint(p, out_dir));
  return out;
}

namespace {

// Output `out` of a plan point (NaN when its record is missing or lacks it).
class PointOutputs {
 public:
  explicit PointOutputs(const std::vector<std::optional<PointRecord>>& records) : records_(records) {}
  double operator()(int point, const std::string& out) const {
    const auto& r = records_.at(point);
    return r ? Get(r->outputs, out) : kNaN;
  }

 private:
  const std::vector<std::optional<PointRecord>>& records_;
};

// One factor's OAT result: outputs at low and high, swing, the derivative
// at the base and its normalised form.
OatFactorResult OatFactor(const StudyDesign& d, const StudyPlan& plan, std::size_t i, const PointOutputs& y) {
  const auto& f = d.factors[i];
  OatFactorResult fr;
  fr.factor = f.name;
  fr.low = f.low;
  fr.base = f.base;
  fr.high = f.high;
  const double hl = f.base - f.low, hh = f.high - f.base;
  fr.one_sided = !(hl > 0 && hh > 0);
  for (const auto& n : d.output_names) {
    const double yl = y(plan.oat_low[i], n), yh = y(plan.oat_high[i], n), y0 = y(plan.oat_base, n);
    fr.y_low[n] = yl;
    fr.y_high[n] = yh;
    fr.swing[n] = yh - yl;
    double der;
    if (hl > 0 && hh > 0)
      // Three-point derivative at the base on unequal spacing, exact for
      // a quadratic (reduces to (yh - yl) / (2h) for hl = hh = h).
      der = (hl * hl * yh - hh * hh * yl + (hh * hh - hl * hl) * y0) / (hl * hh * (hl + hh));
    else if (hh > 0)
      der = (yh - y0) / hh;
    else
      der = (y0 - yl) / hl;
    fr.derivative[n] = der;
    fr.normalised[n] = (std::isfinite(der) && std::isfinite(y0) && y0 != 0) ? der * f.base / y0 : kNaN;
  }
  return fr;
}

// Each drag law other than the base's against the base point.
void AddDragLawResults(const StudyDesign& d, const StudyPlan& plan, const PointOutputs& y, SensitivityResults& res) {
  for (std::size_t l = 1; l < plan.oat_drag.size(); ++l) {
    DragLawResult dr;
    dr.drag_law = d.drag_laws[l];
    for (const auto& n : d.output_names) {
      const double yl = y(plan.oat_drag[l], n), y0 = y(plan.oat_base, n);
      dr.y[n] = yl;
      dr.difference[n] = yl - y0;
      dr.relative[n] = (std::isfinite(y0) && y0 != 0) ? (yl - y0) / y0 : kNaN;
    }
    res.drag_laws.push_back(std::move(dr));
  }
}

// Morris: the finite elementary effects of each factor along the
// trajectories, then mu, mu* and sigma per output.
void AddMorrisResults(const StudyDesign& d, const StudyPlan& plan, const PointOutputs& y, SensitivityResults& res) {
  const auto& outs = d.output_names;
  res.has_morris = true;
  res.morris_delta = plan.morris_delta;
  const std::size_t k = d.factors.size();
  // effects[factor][output] -> finite elementary effects
  std::vector<std::map<std::string, std::vector<double>>> ee(k);
  for (std::size_t t = 0; t < plan.morris_points.size(); ++t) {
    for (std::size_t s = 0; s < plan.morris_factor[t].size(); ++s) {
      const int i = plan.morris_factor[t][s];
      const double step = plan.morris_direction[t][s] * plan.morris_delta;
      for (const auto& n : outs) {
        const double e = (y(plan.morris_points[t][s + 1], n) - y(plan.morris_points[t][s], n)) / step;
        if (std::isfinite(e)) ee[i][n].push_back(e);
      }
    }
  }
  for (std::size_t i = 0; i < k; ++i) {
    MorrisFactorResult mr;
    mr.factor = d.factors[i].name;
    for (const auto& n : outs) {
      const std::vector<double>& v = ee[i][n];
      std::vector<double> a(v.size());
      for (std::size_t j = 0; j < v.size(); ++j) a[j] = std::abs(v[j]);
      const double mu = Mean(v);
      double ss = 0;
      for (double e : v) ss += (e - mu) * (e - mu);
      mr.mu[n] = mu;
      mr.mu_star[n] = Mean(a);
      mr.sigma[n] = v.size() >= 2 ? std::sqrt(ss / static_cast<double>(v.size() - 1)) : kNaN;
      mr.n_effects[n] = static_cast<int>(v.size());
    }
    res.morris.push_back(std::move(mr));
  }
}

}  // namespace

SensitivityResults AnalyseStudy(const StudyDesign& d, const StudyPlan& plan,
                                const std::vector<std::optional<PointRecord>>& records) {
  if (records.size() != plan.points.size()) throw std::invalid_argument("AnalyseStudy: records do not match the plan");
  SensitivityResults res;
  res.design = d;
  res.records = records;
  res.n_points = static_cast<int>(plan.points.size());
  for (const auto& p : plan.points) {
    std::string roles;
    for (const auto& role : p.roles) roles += (roles.empty() ? "" : ";") + role;
    res.point_roles.push_back(roles);
  }
  for (const auto& r : records) {
    if (!r) ++res.n_missing;
    else if (!r->ok) ++res.n_failed;
  }
  const PointOutputs y(records);
  if (plan.oat_base >= 0) {
    for (const auto& n : d.output_names) res.oat_base[n] = y(plan.oat_base, n);
  }
  if (d.oat) {
    res.has_oat = true;
    for (std::size_t i = 0; i < d.factors.size(); ++i) res.oat.push_back(OatFactor(d, plan, i, y));
  }
  AddDragLawResults(d, plan, y, res);
  if (d.morris) AddMorrisResults(d, plan, y, res);
  return res;
}

std::string SensitivityResultsJson(const SensitivityResults& r) {
  const auto& d = r.design;
  const auto& outs = d.output_names;
  json j;
  j["method"] = (d.oat && d.morris) ? "both" : (d.oat ? "oat" : "morris");
  j["context"] = d.context;
  j["outputs"] = outs;
  json fs = json::array();
  for (const auto& f : d.factors) fs.push_back({{"name", f.name}, {"base", f.base}, {"low", f.low}, {"high", f.high}});
  j["factors"] = fs;
  j["drag_laws"] = d.drag_laws;
  j["n_points"] = r.n_points;
  j["n_missing"] = r.n_missing;
  j["n_failed"] = r.n_failed;
  j["complete"] = r.n_missing == 0;
  if (!r.oat_base.empty()) j["base_outputs"] = OutputsJson(r.oat_base, outs);
  if (r.has_oat) {
    json a = json::array();
    for (const auto& f : r.oat)
      a.push_back({{"factor", f.factor}, {"low", f.low}, {"base", f.base}, {"high", f.high},
                   {"one_sided", f.one_sided}, {"y_low", OutputsJson(f.y_low, outs)},
                   {"y_high", OutputsJson(f.y_high, outs)}, {"derivative", OutputsJson(f.derivative, outs)},
                   {"normalised", OutputsJson(f.normalised, outs)}, {"swing", OutputsJson(f.swing, outs)}});
    j["oat"] = a;
  } else {
    j["oat"] = nullptr;
  }
  json dl = json::array();
  for (const auto& l : r.drag_laws)
    dl.push_back({{"drag_law", l.drag_law}, {"y", OutputsJson(l.y, outs)},
                  {"difference", OutputsJson(l.difference, outs)}, {"relative", OutputsJson(l.relative, outs)}});
  j["drag_law_effects"] = dl;
  if (r.has_morris) {
    json m;
    m["trajectories"] = d.trajectories;
    m["levels"] = d.levels;
    m["delta"] = r.morris_delta;
    m["seed"] = d.seed;
    m["units"] = "output units per factor range (low to high)";
    json fa = json::array();
    for (const auto& f : r.morris) {
      json n = json::object();
      for (const auto& o : outs) n[o] = f.n_effects.count(o) ? f.n_effects.at(o) : 0;
      fa.push_back({{"factor", f.factor}, {"mu", OutputsJson(f.mu, outs)}, {"mu_star", OutputsJson(f.mu_star, outs)},
                    {"sigma", OutputsJson(f.sigma, outs)}, {"n_effects", n}});
    }
    m["factors"] = fa;
    j["morris"] = m;
  } else {
    j["morris"] = nullptr;
  }
  json failed = json::array();
  for (const auto& rec : r.records)
    if (rec && !rec->ok) failed.push_back({{"id", rec->id}, {"error", rec->error}});
  j["failed_points"] = failed;
  return j.dump(2);
}

std::string OatCsv(const SensitivityResults& r) {
  std::string s = "factor,output,low,base,high,y_low,y_base,y_high,derivative,normalised,swing\n";
  for (const auto& f : r.oat)
    for (const auto& n : r.design.output_names)
      s += f.factor + "," + n + "," + CsvNumber(f.low) + "," + CsvNumber(f.base) + "," + CsvNumber(f.high) + "," +
           CsvNumber(Get(f.y_low, n)) + "," + CsvNumber(Get(r.oat_base, n)) + "," + CsvNumber(Get(f.y_high, n)) +
           "," + CsvNumber(Get(f.derivative, n)) + "," + CsvNumber(Get(f.normalised, n)) + "," +
           CsvNumber(Get(f.swing, n)) + "\n";
  for (const auto& l : r.drag_laws)
    for (const auto& n : r.design.output_names)
      s += "drag_law:" + l.drag_law + "," + n + ",,,,," + CsvNumber(Get(r.oat_base, n)) + "," +
           CsvNumber(Get(l.y, n)) + ",,," + CsvNumber(Get(l.difference, n)) + "\n";
  return s;
}

std::string MorrisCsv(const SensitivityResults& r) {
  std::string s = "factor,output,mu,mu_star,sigma,n_effects\n";
  for (const auto& f : r.morris)
    for (const auto& n : r.design.output_names)
      s += f.factor + "," + n + "," + CsvNumber(Get(f.mu, n)) + "," + CsvNumber(Get(f.mu_star, n)) + "," +
           CsvNumber(Get(f.sigma, n)) + "," + std::to_string(f.n_effects.count(n) ? f.n_effects.at(n) : 0) + "\n";
  return s;
}

std::string PointsCsv(const SensitivityResults& r) {
  const auto& d = r.design;
  std::string s = "id,roles";
  auto cell = [&s](const std::string& text) {
    s.push_back(',');
    s.append(text);
  };
  for (const auto& f : d.factors) cell(f.name);
  cell("drag_law");
  for (const auto& n : d.output_names) cell(n);
  cell("ok\n");
  for (std::size_t k = 0; k < r.records.size(); ++k) {
    const auto& rec = r.records[k];
    if (!rec) continue;
    s.append(rec->id);
    cell(k < r.point_roles.size() ? r.point_roles[k] : std::string());
    for (double v : rec->x.values) cell(Exact(v));
    cell(rec->x.drag_law);
    for (const auto& n : d.output_names) cell(CsvNumber(Get(rec->outputs, n)));
    cell(rec->ok ? "1\n" : "0\n");
  }
  return s;
}

std::string StudyPlanJson(const StudyDesign& d, const StudyPlan& plan) {
  json j;
  j["context"] = d.context;
  j["method"] = (d.oat && d.morris) ? "both" : (d.oat ? "oat" : "morris");
  j["trajectories"] = d.trajectories;
  j["levels"] = d.levels;
  j["seed"] = d.seed;
  json fs = json::array();
  for (const auto& f : d.factors) fs.push_back({{"name", f.name}, {"base", f.base}, {"low", f.low}, {"high", f.high}});
  j["factors"] = fs;
  j["drag_laws"] = d.drag_laws;
  j["outputs"] = d.output_names;
  json pts = json::array();
  for (const auto& p : plan.points) {
    json v = json::object();
    for (std::size_t i = 0; i < p.x.names.size(); ++i) v[p.x.names[i]] = p.x.values[i];
    pts.push_back({{"id", p.id}, {"factors", v}, {"drag_law", p.x.drag_law}, {"roles", p.roles}});
  }
  j["points"] = pts;
  return j.dump(2);
}

void WriteStudyResults(const SensitivityResults& r, const StudyPlan& plan, const std::string& out_dir) {
  const fs::path dir(out_dir);
  fs::create_directories(dir);
  WriteAtomically(dir / "sensitivity.json", SensitivityResultsJson(r) + "\n");
  if (r.has_oat || !r.drag_laws.empty()) WriteAtomically(dir / "sensitivity_oat.csv", OatCsv(r));
  if (r.has_morris) WriteAtomically(dir / "sensitivity_morris.csv", MorrisCsv(r));
  WriteAtomically(dir / "points.csv", PointsCsv(r));
  WriteAtomically(dir / "study.json", StudyPlanJson(r.design, plan) + "\n");
}

StudyRun RunSensitivityStudy(const StudyDesign& design, const Evaluator& evaluator, const StudyComm& comm,
                             const EvaluateOptions& options) {
  const StudyPlan plan = PlanStudy(design);
  StudyRun run;
  run.report = EvaluateStudyPoints(plan, evaluator, comm, options);
  if (comm.rank != 0) return run;
  const auto records = ReadPointRecords(plan, options.out_dir);
  SensitivityResults res = AnalyseStudy(design, plan, records);
  if (res.n_missing > 0) {
    Log(options, "incomplete: " + std::to_string(res.n_missing) + " of " + std::to_string(res.n_points) +
                     " points have no file yet; rerun the same command to resume");
    return run;
  }
  WriteStudyResults(res, plan, options.out_dir);
  run.results = std::move(res);
  return run;
}

// ---- Coefficients as factors ----

const std::vector<std::string>& CoefficientFactorNames() {
  static const std::vector<std::string> names{"pp.restitution",      "pp.static_friction", "pp.rolling_friction",
                                              "pw.restitution",      "pw.static_friction", "pw.rolling_friction"};
  return names;
}

namespace {

double* Coefficient(ParameterSet& s, std::string_view name) {
  if (name == "pp.restitution") return &s.pp.restitution;
  if (name == "pp.static_friction") return &s.pp.static_friction;
  if (name == "pp.rolling_friction") return &s.pp.rolling_friction;
  if (name == "pw.restitution") return &s.pw.restitution;
  if (name == "pw.static_friction") return &s.pw.static_friction;
  if (name == "pw.rolling_friction") return &s.pw.rolling_friction;
  return nullptr;
}

double StdOf(const Uncertainty& u, std::string_view name) {
  ParameterSet tmp;
  tmp.pp = u.pp_std;
  tmp.pw = u.pw_std;
  const double* p = Coefficient(tmp, name);
  return p ? *p : 0.0;
}

}  // namespace

std::vector<SensitivityFactor> DefaultCoefficientFactors(const ParameterSet& set, double fallback_fraction) {
  constexpr double kMinRestitution = 0.01;   // (0, 1]: keep clear of 0
  ParameterSet s = set;
  std::vector<SensitivityFactor> out;
  for (const auto& name : CoefficientFactorNames()) {
    SensitivityFactor f;
    f.name = name;
    f.base = *Coefficient(s, name);
    double half = 0;
    if (set.uncertainty && set.uncertainty->present) half = StdOf(*set.uncertainty, name);
    if (!(half > 0)) half = std::abs(f.base) * fallback_fraction;
    f.low = f.base - half;
    f.high = f.base + half;
    if (name.ends_with("restitution")) {
      f.low = std::max(f.low, kMinRestitution);
      f.high = std::min(f.high, 1.0);
    } else {
      f.low = std::max(f.low, 0.0);
    }
    if (!(f.low < f.high))
      throw InputError(set.source_path, 0, InputError::FieldKind::kKey, name, FormatNumberForMessage(f.base),
                       "gives an empty sensitivity range (no [std] value and base 0); give the range explicitly");
    out.push_back(f);
  }
  return out;
}

ParameterSet ApplyCoefficientFactors(const ParameterSet& set, const Factors& x) {
  ParameterSet s = set;
  for (std::size_t i = 0; i < x.names.size(); ++i)
    if (double* p = Coefficient(s, x.names[i])) *p = x.values.at(i);
  ValidateParameterSet(s);
  return s;
}

const std::vector<std::string>& AnalyticOutputNames() {
  static const std::vector<std::string> names{"linear", "interaction", "quadratic", "partial"};
  return names;
}

Evaluator MakeAnalyticEvaluator(const std::vector<SensitivityFactor>& factors, const std::vector<std::string>& drag_laws) {
  const double base0 = factors.empty() ? 0.0 : factors[0].base;
  return [base0, drag_laws](const Factors& x) {
    double lin = 0, quad = 0;
    for (std::size_t i = 0; i < x.values.size(); ++i) {
      const double a = static_cast<double>(i + 1);
      lin += a * x.values[i];
      quad += a * x.values[i] * x.values[i];
    }
    double law = 0;
    for (std::size_t l = 0; l < drag_laws.size(); ++l)
      if (drag_laws[l] == x.drag_law) law = static_cast<double>(l);
    const double x0 = x.values.empty() ? 0.0 : x.values[0];
    const double x1 = x.values.size() > 1 ? x.values[1] : 0.0;
    Outputs o;
    o["linear"] = lin + 0.5 * law;
    o["interaction"] = lin + 10.0 * x0 * x1;
    o["quadratic"] = quad;
    o["partial"] = x0 <= base0 ? lin + 0.5 * law : kNaN;
    return o;
  };
}

}  // namespace demcal::calib
