// demcal export liggghts --match-demcal (docs/export.md "Fitted decks"):
// the launch-ramp deck's coefficientRollingFriction fitted by short LIGGGHTS
// runs so that LIGGGHTS reproduces demcal's rolling distances where a
// convention difference keeps the plain mapping from doing so.
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "demcal/calib/export_liggghts.hpp"
#include "demcal/calib/number_format.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;

std::string Pct(double rel) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%+.2f %%", 100.0 * rel);
  return buf;
}
std::string Short(double v) { return FormatShort6(v); }

std::string ShellQuote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += (c == '\'') ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

// Runs the deck in dir; returns predicted.csv's values by row (1-based -> index).
std::vector<double> RunDeck(const std::string& dir, const std::string& command, std::size_t n_rows) {
  const fs::path pred = fs::path(dir) / "predicted.csv";
  std::error_code ec;
  fs::remove(pred, ec);
  const std::string cmd = "cd " + ShellQuote(dir) + " && " + command +
                          " -in in.launch_ramp -echo none -log none > liggghts_match.log 2>&1";
  const int status = std::system(cmd.c_str());
  if (status == -1 || !WIFEXITED(status) || WEXITSTATUS(status) != 0) {
    const int code = (status != -1 && WIFEXITED(status)) ? WEXITSTATUS(status) : -1;
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--liggghts", "\"" + command + "\"",
                     "running it in " + dir + " failed (exit status " + std::to_string(code) +
                         (code == 127 ? ": not found; the Debian package liggghts provides it" : "") +
                         "; see liggghts_match.log there)");
  }
  std::ifstream in(pred);
  if (!in) throw InputError::File(pred.string(), 0, "LIGGGHTS wrote no predicted.csv (see liggghts_match.log)");
  std::vector<double> out(n_rows, std::nan(""));
  std::string line;
  std::size_t lineno = 0;
  while (std::getline(in, line)) {
    ++lineno;
    if (lineno == 1) continue;  // row,predicted
    const auto comma = line.find(',');
    if (comma == std::string::npos) continue;
    const long row = std::strtol(line.c_str(), nullptr, 10);
    const double v = std::strtod(line.c_str() + comma + 1, nullptr);
    if (row >= 1 && static_cast<std::size_t>(row) <= n_rows) out[row - 1] = v;
  }
  for (std::size_t i = 0; i < n_rows; ++i)
    if (!std::isfinite(out[i]) || out[i] <= 0)
      throw InputError::File(pred.string(), 0,
                             "row " + std::to_string(i + 1) + ": LIGGGHTS gave no rolling distance (sphere not at "
                             "rest within the time limit?)");
  return out;
}


void CheckMatchOptions(const ParameterSet& set, const LiggghtsExportOptions& options, const MatchDemcalOptions& match) {
  if (options.which != LiggghtsCase::kLaunchRamp)
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--match-demcal", "\"" + match.mode + "\"",
                     "only for --case launch_ramp (the free-fall deck reproduces demcal to round-off without a fit)");
  if (match.mode != "pair" && match.mode != "row")
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--match-demcal", "\"" + match.mode + "\"",
                     "must be pair (one coefficient per pair) or row (one per data row)");
  if (!options.dataset)
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--data", "", "required for --case launch_ramp");
  CheckLiggghtsCompatible(set, options.which);
  if (options.dataset->launch_ramp.empty()) throw InputError::File(options.dataset->csv_path, 0, "no launch-ramp rows");
}

// demcal's observable, as `demcal virtual --test launch_ramp` (no air).
std::vector<double> DemcalDistances(const Dataset& d, const ParameterSet& set) {
  const std::size_t n = d.launch_ramp.size();
  std::vector<double> dem(n);
  for (std::size_t i = 0; i < n; ++i) {
    try {
      dem[i] = SimulateRow(d, i, set, VirtualTestOptions{});
    } catch (const std::exception& e) {
      throw InputError::File(d.csv_path, RowSourceLine(d, i), std::string("demcal virtual failed: ") + e.what());
    }
  }
  return dem;
}

// Per group: ln of the factor on the mapped coefficient; secant on the
// minimax objective f = (max_i r_i + min_i r_i) / 2, r_i = ln(L_i / D_i)
// over the group's rows. A rolling distance goes roughly as 1/mu_r, so the
// first step is ln s += f (slope -1).
struct Group {
  double ln_s = 0, prev_ln_s = 0, prev_f = 0, f = 0;
  bool has_prev = false, done = false, used = false;
  double best_ln_s = 0, best_abs_f = INFINITY;
};

// The fit in stages: the mapping (constructor), the secant runs (FitFactors),
// the notes, the verification run and the final deck.
class LaunchRampMatch {
 public:
  LaunchRampMatch(const ParameterSet& set, const LiggghtsExportOptions& options, const MatchDemcalOptions& match)
      : set_(set), options_(options), match_(match), d_(*options.dataset), n_(d_.launch_ramp.size()),
        dem_(DemcalDistances(d_, set)) {
    // The mapping's coefficient of each row's pair (LiggghtsPair, as the deck).
    const DatasetConditions& c = d_.conditions;
    const double dia = c.particle_diameter_m > 0 ? c.particle_diameter_m : set.particle.diameter_m;
    const double rho = c.particle_density_kg_m3 > 0 ? c.particle_density_kg_m3 : set.particle.density_kg_m3;
    const double mass = rho * dem::kPi / 6.0 * dia * dia * dia;
    psi_ = (c.v_groove_half_angle_deg > 0 && c.v_groove_half_angle_deg < 90) ? c.v_groove_half_angle_deg : 90.0;
    mapped_pp_ = LiggghtsPair(set, Pair::kPp, dia, rho, mass, psi_).rolling_friction;
    mapped_pw_ = LiggghtsPair(set, Pair::kPw, dia, rho, mass, psi_).rolling_friction;
    mapped_.resize(n_);
    group_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      const Pair p = d_.launch_ramp[i].pair;
      mapped_[i] = p == Pair::kPp ? mapped_pp_ : mapped_pw_;
      group_[i] = match.mode == "pair" ? (p == Pair::kPp ? 0 : 1) : static_cast<int>(i);
    }
    n_groups_ = match.mode == "pair" ? 2 : static_cast<int>(n_);
    g_.resize(n_groups_);
    for (std::size_t i = 0; i < n_; ++i) g_[group_[i]].used = true;
    eo_ = options;
    eo_.match_demcal = true;
    eo_.launch_ramp_rolling_friction.assign(n_, 0.0);
    res_.mode = match.mode;
    res_.rows.resize(n_);
  }

  MatchDemcalResult Run() {
    const bool all_done = FitFactors();
    std::vector<std::string> notes = Notes();
    // Not converged: one more run in the best state (its predicted.csv is the
    // verification below). Converged: the last run was that state.
    if (!all_done) WriteAndRun(notes);
    notes.push_back(Verification());
    // Rewrite the deck with the complete notes (same coefficients: predicted.csv stays valid).
    eo_.extra_notes = notes;
    res_.deck = ExportLiggghts(set_, eo_);
    return res_;
  }

 private:
  void WriteAndRun(const std::vector<std::string>& notes) {
    for (std::size_t i = 0; i < n_; ++i)
      eo_.launch_ramp_rolling_friction[i] = mapped_[i] * std::exp(g_[group_[i]].ln_s);
    eo_.extra_notes = notes;
    res_.deck = ExportLiggghts(set_, eo_);
    lig_ = RunDeck(options_.out_dir, match_.liggghts_command, n_);
    ++res_.liggghts_runs;
  }

  void Objectives() {
    std::vector<double> lo(n_groups_, INFINITY), hi(n_groups_, -INFINITY);
    for (std::size_t i = 0; i < n_; ++i) {
      const double r = std::log(lig_[i] / dem_[i]);
      lo[group_[i]] = std::min(lo[group_[i]], r);
      hi[group_[i]] = std::max(hi[group_[i]], r);
    }
    for (int k = 0; k < n_groups_; ++k)
      if (g_[k].used) g_[k].f = 0.5 * (lo[k] + hi[k]);
  }

  // One secant step of a group not yet within the tolerance (its best state
  // kept); false when the group is done.
  bool SecantStep(Group& k) const {
    if (std::abs(k.f) < k.best_abs_f) {
      k.best_abs_f = std::abs(k.f);
      k.best_ln_s = k.ln_s;
    }
    k.done = std::abs(k.f) < match_.tolerance;
    if (k.done) return false;
    double slope = -1.0;
    if (k.has_prev && k.ln_s != k.prev_ln_s) {
      const double sl = (k.f - k.prev_f) / (k.ln_s - k.prev_ln_s);
      if (sl < -0.05) slope = sl;
    }
    double step = -k.f / slope;
    step = std::clamp(step, -0.7, 0.7);
    k.prev_ln_s = k.ln_s;
    k.prev_f = k.f;
    k.has_prev = true;
    k.ln_s = std::clamp(k.ln_s + step, std::log(0.1), std::log(10.0));
    return true;
  }

  // The LIGGGHTS runs of the secant; true when every group converged (the
  // last run was the final state), else each group set to its best factor.
  bool FitFactors() {
    const std::vector<std::string> provisional = {"match-demcal: fit in progress (this deck is not the final one)"};
    const int max_runs = std::max(2, match_.max_runs);
    bool all_done = false;
    for (int run = 0; run < max_runs && !all_done; ++run) {
      WriteAndRun(provisional);
      if (run == 0)
        for (std::size_t i = 0; i < n_; ++i) res_.rows[i].liggghts_mapped_m = lig_[i];
      Objectives();
      all_done = true;
      for (Group& k : g_) {
        if (!k.used) continue;
        if (SecantStep(k)) all_done = false;
      }
    }
    // The final deck: each group at its best factor; rerun unless the last run was that state.
    for (Group& k : g_)
      if (k.used && !all_done) k.ln_s = k.best_ln_s;
    res_.converged = all_done;
    return all_done;
  }

  // What changed for one pair, from what to what.
  std::string PairNote(Pair pair, const std::pair<double, double>& mm) const {
    const bool groove = psi_ < 90.0;
    const double from = pair == Pair::kPp ? mapped_pp_ : mapped_pw_;
    const double set_mu = (pair == Pair::kPp ? set_.pp : set_.pw).rolling_friction;
    std::ostringstream o;
    o << ToString(pair) << ": changed from " << Short(from) << " (the mapping: the set's mu_r " << Short(set_mu)
      << (groove && set_.contact.rolling_model == "A" ? " / cos(90 deg - groove half angle)" : "") << ") to ";
    if (mm.first == mm.second)
      o << Short(mm.first) << " (" << Pct(mm.first / from - 1.0) << ")";
    else
      o << "a value per row between " << Short(mm.first) << " and " << Short(mm.second) << " ("
        << Pct(mm.first / from - 1.0) << " to " << Pct(mm.second / from - 1.0)
        << "): no single LIGGGHTS coefficient reproduces all of this pair's rows; use --match-demcal pair for the "
           "portable value";
    return o.str();
  }

  // Notes written into the deck and README: what changed, from what to what, why.
  std::vector<std::string> Notes() const {
    const bool groove = psi_ < 90.0;
    std::vector<std::string> notes;
    std::ostringstream head;
    head << "match-demcal (mode " << match_.mode << "): coefficientRollingFriction is FITTED in LIGGGHTS so that this "
         << "deck reproduces demcal's rolling distances (`demcal virtual --test launch_ramp`, no air); "
         << "the other coefficients are the mapping's (docs/export.md, 'Fitted decks')";
    notes.push_back(head.str());
    std::map<Pair, std::pair<double, double>> range;  // fitted min, max per pair
    for (std::size_t i = 0; i < n_; ++i) {
      const double v = mapped_[i] * std::exp(g_[group_[i]].ln_s);
      auto [it, fresh] = range.try_emplace(d_.launch_ramp[i].pair, v, v);
      if (!fresh) it->second = {std::min(it->second.first, v), std::max(it->second.second, v)};
    }
    for (const auto& [pair, mm] : range) notes.push_back(PairNote(pair, mm));
    if (groove)
      notes.push_back("why: on a V-groove the Cundall-Strack springs of the two flank contacts carry part of the "
                      "weight (a friction wedge) from the impact at the joint on, and with it set the flanks' normal forces "
                      "and the rolling torque. demcal tests the Coulomb limit on spring + damping with max(F_n, 0) and "
                      "keeps the damping while sliding; LIGGGHTS (tangential_model_history.h) tests the spring alone "
                      "against mu_s |F_n| and drops the damping while sliding. Measured: demcal with LIGGGHTS' "
                      "tangential law and CDT reproduces LIGGGHTS within 0.8 % (docs/export.md); no coefficient "
                      "mapping removes a state that depends on the joint impact of each row");
    else if (set_.contact.rolling_model == "C")
      notes.push_back("why: rolling model C (epsd) loses 1-3 % more in LIGGGHTS during the slip phase after the joint "
                      "(docs/export.md); beyond it both codes decelerate at 5/7 mu_r g");
    else
      notes.push_back("why: flat track, model A: the mapping already agrees within 0.3 % (CDT's elastic normal force "
                      "and unclipped torque at the joint); the fit removes the rest");
    notes.push_back("the fitted value is LIGGGHTS' equivalent of the set's mu_r on this bench (geometry, release "
                    "heights, ramp angles); that the same equivalent holds in a bed is not verified");
    return notes;
  }

  // The rows after the fit (the last run's distances) and their note.
  std::string Verification() {
    double worst = 0;
    std::ostringstream fit;
    fit << "fit: " << res_.liggghts_runs << " LIGGGHTS runs of all " << n_ << " rows (the last with this deck); "
        << (match_.mode == "pair" ? "per pair, minimax of ln(LIGGGHTS/demcal) over its rows" : "per row")
        << (res_.converged ? "" : " (not converged within the run limit: best state kept)") << ". After the fit:";
    for (std::size_t i = 0; i < n_; ++i) {
      MatchDemcalRow& r = res_.rows[i];
      const LaunchRampRow& lr = d_.launch_ramp[i];
      r.pair = lr.pair;
      r.demcal_m = dem_[i];
      r.liggghts_fitted_m = lig_[i];
      r.coefficient_mapped = mapped_[i];
      r.coefficient_fitted = eo_.launch_ramp_rolling_friction[i];
      const double rel = lig_[i] / dem_[i] - 1.0;
      worst = std::max(worst, std::abs(rel));
      fit << " row " << (i + 1) << " (" << ToString(lr.pair) << ", " << Short(lr.ramp_angle_deg) << " deg, "
          << Short(lr.release_height_m) << " m): demcal " << Short(dem_[i]) << " m, LIGGGHTS " << Short(lig_[i])
          << " m (" << Pct(rel) << "; mapping " << Pct(r.liggghts_mapped_m / dem_[i] - 1.0) << ");";
    }
    res_.max_abs_rel_diff = worst;
    fit << " largest |difference| " << Pct(worst).substr(1) << " (within 2 %: " << (worst <= 0.02 ? "yes" : "NO")
        << ")";
    return fit.str();
  }

  const ParameterSet& set_;
  const LiggghtsExportOptions& options_;
  const MatchDemcalOptions& match_;
  const Dataset& d_;
  const std::size_t n_;
  const std::vector<double> dem_;
  double psi_ = 90.0, mapped_pp_ = 0, mapped_pw_ = 0;
  std::vector<double> mapped_;
  std::vector<int> group_;
  int n_groups_ = 0;
  std::vector<Group> g_;
  LiggghtsExportOptions eo_;
  MatchDemcalResult res_;
  std::vector<double> lig_;
};

}  // namespace

MatchDemcalResult ExportLiggghtsMatchingDemcal(const ParameterSet& set, const LiggghtsExportOptions& options,
                                               const MatchDemcalOptions& match) {
  CheckMatchOptions(set, options, match);
  return LaunchRampMatch(set, options, match).Run();
}

}  // namespace demcal::calib
