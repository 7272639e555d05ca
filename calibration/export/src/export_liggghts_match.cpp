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

}  // namespace

MatchDemcalResult ExportLiggghtsMatchingDemcal(const ParameterSet& set, const LiggghtsExportOptions& options,
                                               const MatchDemcalOptions& match) {
  if (options.which != LiggghtsCase::kLaunchRamp)
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--match-demcal", "\"" + match.mode + "\"",
                     "only for --case launch_ramp (the free-fall deck reproduces demcal to round-off without a fit)");
  if (match.mode != "pair" && match.mode != "row")
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--match-demcal", "\"" + match.mode + "\"",
                     "must be pair (one coefficient per pair) or row (one per data row)");
  if (!options.dataset)
    throw InputError("command line", 0, InputError::FieldKind::kKey, "--data", "", "required for --case launch_ramp");
  CheckLiggghtsCompatible(set, options.which);
  const Dataset& d = *options.dataset;
  const std::size_t n = d.launch_ramp.size();
  if (n == 0) throw InputError::File(d.csv_path, 0, "no launch-ramp rows");

  // demcal's observable, as `demcal virtual --test launch_ramp` (no air).
  std::vector<double> dem(n);
  for (std::size_t i = 0; i < n; ++i) {
    try {
      dem[i] = SimulateRow(d, i, set, VirtualTestOptions{});
    } catch (const std::exception& e) {
      throw InputError::File(d.csv_path, RowSourceLine(d, i), std::string("demcal virtual failed: ") + e.what());
    }
  }
  // The mapping's coefficient of each row's pair (LiggghtsPair, as the deck).
  const DatasetConditions& c = d.conditions;
  const double dia = c.particle_diameter_m > 0 ? c.particle_diameter_m : set.particle.diameter_m;
  const double rho = c.particle_density_kg_m3 > 0 ? c.particle_density_kg_m3 : set.particle.density_kg_m3;
  const double mass = rho * dem::kPi / 6.0 * dia * dia * dia;
  const double psi = (c.v_groove_half_angle_deg > 0 && c.v_groove_half_angle_deg < 90) ? c.v_groove_half_angle_deg : 90.0;
  const double mapped_pp = LiggghtsPair(set, Pair::kPp, dia, rho, mass, psi).rolling_friction;
  const double mapped_pw = LiggghtsPair(set, Pair::kPw, dia, rho, mass, psi).rolling_friction;
  std::vector<double> mapped(n);
  std::vector<int> group(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Pair p = d.launch_ramp[i].pair;
    mapped[i] = p == Pair::kPp ? mapped_pp : mapped_pw;
    group[i] = match.mode == "pair" ? (p == Pair::kPp ? 0 : 1) : static_cast<int>(i);
  }
  const int n_groups = match.mode == "pair" ? 2 : static_cast<int>(n);

  // Per group: ln of the factor on the mapped coefficient; secant on the
  // minimax objective f = (max_i r_i + min_i r_i) / 2, r_i = ln(L_i / D_i)
  // over the group's rows. A rolling distance goes roughly as 1/mu_r, so the
  // first step is ln s += f (slope -1).
  struct Group {
    double ln_s = 0, prev_ln_s = 0, prev_f = 0, f = 0;
    bool has_prev = false, done = false, used = false;
    double best_ln_s = 0, best_abs_f = INFINITY;
  };
  std::vector<Group> g(n_groups);
  for (std::size_t i = 0; i < n; ++i) g[group[i]].used = true;

  LiggghtsExportOptions eo = options;
  eo.match_demcal = true;
  eo.launch_ramp_rolling_friction.assign(n, 0.0);
  MatchDemcalResult res;
  res.mode = match.mode;
  res.rows.resize(n);
  std::vector<double> lig;
  auto write_and_run = [&](const std::vector<std::string>& notes) {
    for (std::size_t i = 0; i < n; ++i) eo.launch_ramp_rolling_friction[i] = mapped[i] * std::exp(g[group[i]].ln_s);
    eo.extra_notes = notes;
    res.deck = ExportLiggghts(set, eo);
    lig = RunDeck(options.out_dir, match.liggghts_command, n);
    ++res.liggghts_runs;
  };
  auto objectives = [&]() {
    std::vector<double> lo(n_groups, INFINITY), hi(n_groups, -INFINITY);
    for (std::size_t i = 0; i < n; ++i) {
      const double r = std::log(lig[i] / dem[i]);
      lo[group[i]] = std::min(lo[group[i]], r);
      hi[group[i]] = std::max(hi[group[i]], r);
    }
    for (int k = 0; k < n_groups; ++k)
      if (g[k].used) g[k].f = 0.5 * (lo[k] + hi[k]);
  };
  const std::vector<std::string> provisional = {"match-demcal: fit in progress (this deck is not the final one)"};
  const int max_runs = std::max(2, match.max_runs);
  bool all_done = false;
  for (int run = 0; run < max_runs && !all_done; ++run) {
    write_and_run(provisional);
    if (run == 0)
      for (std::size_t i = 0; i < n; ++i) res.rows[i].liggghts_mapped_m = lig[i];
    objectives();
    all_done = true;
    for (Group& k : g) {
      if (!k.used) continue;
      if (std::abs(k.f) < k.best_abs_f) {
        k.best_abs_f = std::abs(k.f);
        k.best_ln_s = k.ln_s;
      }
      k.done = std::abs(k.f) < match.tolerance;
      if (k.done) continue;
      all_done = false;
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
    }
  }
  // The final deck: each group at its best factor; rerun unless the last run was that state.
  for (Group& k : g)
    if (k.used && !all_done) k.ln_s = k.best_ln_s;
  res.converged = all_done;

  // Notes written into the deck and README: what changed, from what to what, why.
  const bool groove = psi < 90.0;
  std::vector<std::string> notes;
  std::ostringstream head;
  head << "match-demcal (mode " << match.mode << "): coefficientRollingFriction is FITTED in LIGGGHTS so that this "
       << "deck reproduces demcal's rolling distances (`demcal virtual --test launch_ramp`, no air); "
       << "the other coefficients are the mapping's (docs/export.md, 'Fitted decks')";
  notes.push_back(head.str());
  std::map<Pair, std::pair<double, double>> range;  // fitted min, max per pair
  for (std::size_t i = 0; i < n; ++i) {
    const double v = mapped[i] * std::exp(g[group[i]].ln_s);
    auto [it, fresh] = range.try_emplace(d.launch_ramp[i].pair, v, v);
    if (!fresh) it->second = {std::min(it->second.first, v), std::max(it->second.second, v)};
  }
  for (const auto& [pair, mm] : range) {
    const double from = pair == Pair::kPp ? mapped_pp : mapped_pw;
    const double set_mu = (pair == Pair::kPp ? set.pp : set.pw).rolling_friction;
    std::ostringstream o;
    o << ToString(pair) << ": changed from " << Short(from) << " (the mapping: the set's mu_r " << Short(set_mu)
      << (groove && set.contact.rolling_model == "A" ? " / cos(90 deg - groove half angle)" : "") << ") to ";
    if (mm.first == mm.second)
      o << Short(mm.first) << " (" << Pct(mm.first / from - 1.0) << ")";
    else
      o << "a value per row between " << Short(mm.first) << " and " << Short(mm.second) << " ("
        << Pct(mm.first / from - 1.0) << " to " << Pct(mm.second / from - 1.0)
        << "): no single LIGGGHTS coefficient reproduces all of this pair's rows; use --match-demcal pair for the "
           "portable value";
    notes.push_back(o.str());
  }
  if (groove)
    notes.push_back("why: on a V-groove the Cundall-Strack springs of the two flank contacts carry part of the weight "
                    "(a friction wedge) from the impact at the joint on, and with it set the flanks' normal forces "
                    "and the rolling torque. demcal tests the Coulomb limit on spring + damping with max(F_n, 0) and "
                    "keeps the damping while sliding; LIGGGHTS (tangential_model_history.h) tests the spring alone "
                    "against mu_s |F_n| and drops the damping while sliding. Measured: demcal with LIGGGHTS' "
                    "tangential law and CDT reproduces LIGGGHTS within 0.8 % (docs/export.md); no coefficient "
                    "mapping removes a state that depends on the joint impact of each row");
  else if (set.contact.rolling_model == "C")
    notes.push_back("why: rolling model C (epsd) loses 1-3 % more in LIGGGHTS during the slip phase after the joint "
                    "(docs/export.md); beyond it both codes decelerate at 5/7 mu_r g");
  else
    notes.push_back("why: flat track, model A: the mapping already agrees within 0.3 % (CDT's elastic normal force "
                    "and unclipped torque at the joint); the fit removes the rest");
  notes.push_back("the fitted value is LIGGGHTS' equivalent of the set's mu_r on this bench (geometry, release "
                  "heights, ramp angles); that the same equivalent holds in a bed is not verified");

  // Not converged: one more run in the best state (its predicted.csv is the
  // verification below). Converged: the last run was that state.
  if (!all_done) write_and_run(notes);
  double worst = 0;
  std::ostringstream fit;
  fit << "fit: " << res.liggghts_runs << " LIGGGHTS runs of all " << n << " rows (the last with this deck); "
      << (match.mode == "pair" ? "per pair, minimax of ln(LIGGGHTS/demcal) over its rows" : "per row")
      << (res.converged ? "" : " (not converged within the run limit: best state kept)") << ". After the fit:";
  for (std::size_t i = 0; i < n; ++i) {
    MatchDemcalRow& r = res.rows[i];
    const LaunchRampRow& lr = d.launch_ramp[i];
    r.pair = lr.pair;
    r.demcal_m = dem[i];
    r.liggghts_fitted_m = lig[i];
    r.coefficient_mapped = mapped[i];
    r.coefficient_fitted = eo.launch_ramp_rolling_friction[i];
    const double rel = lig[i] / dem[i] - 1.0;
    worst = std::max(worst, std::abs(rel));
    fit << " row " << (i + 1) << " (" << ToString(lr.pair) << ", " << Short(lr.ramp_angle_deg) << " deg, "
        << Short(lr.release_height_m) << " m): demcal " << Short(dem[i]) << " m, LIGGGHTS " << Short(lig[i]) << " m ("
        << Pct(rel) << "; mapping " << Pct(r.liggghts_mapped_m / dem[i] - 1.0) << ");";
  }
  res.max_abs_rel_diff = worst;
  fit << " largest |difference| " << Pct(worst).substr(1) << " (within 2 %: " << (worst <= 0.02 ? "yes" : "NO") << ")";
  notes.push_back(fit.str());
  // Rewrite the deck with the complete notes (same coefficients: predicted.csv stays valid).
  eo.extra_notes = notes;
  res.deck = ExportLiggghts(set, eo);
  return res;
}

}  // namespace demcal::calib
