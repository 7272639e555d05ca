// demcal sensitivity: one-at-a-time and Morris elementary effects of the
// minimum spouting velocity and the two pressure drops of the spouted bed on
// the six contact coefficients and on the drag law. The independent runs
// spread over MPI ranks (mpirun -np N demcal sensitivity ...); a killed study
// resumes without rerunning finished points. See docs/sensitivity.md.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "command.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/sensitivity.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/cfd/drag.hpp"
#include "demcal/dem/durable_file.hpp"

#include "process_group.hpp"

namespace demcal::app {
namespace {

InputError BadOption(const std::string& option, const std::string& value, const std::string& rule) {
  return InputError("command line", 0, InputError::FieldKind::kKey, option, value, rule);
}

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    const auto a = item.find_first_not_of(" \t");
    const auto b = item.find_last_not_of(" \t");
    if (a != std::string::npos) out.push_back(item.substr(a, b - a + 1));
  }
  return out;
}

double ParseNumber(const std::string& option, const std::string& text) {
  try {
    std::size_t pos = 0;
    const double v = std::stod(text, &pos);
    if (pos == text.size() && std::isfinite(v)) return v;
  } catch (const std::exception&) {
  }
  throw BadOption(option, "\"" + text + "\"", "not a number");
}

// Bar chart of mu* (one panel per output) with /usr/bin/python3 matplotlib.
void PlotMuStar(const std::string& out_dir) {
  const std::string script = out_dir + "/plot_mu_star.py";
  std::ofstream(script) << R"PY(import json, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
d = sys.argv[1]
j = json.load(open(d + "/sensitivity.json"))
outs = j["outputs"]; fac = j["morris"]["factors"]
fig, axes = plt.subplots(1, len(outs), figsize=(3.2 * len(outs), 3.4), squeeze=False)
for ax, o in zip(axes[0], outs):
    names = [f["factor"] for f in fac]
    mus = [f["mu_star"][o] if f["mu_star"][o] is not None else 0.0 for f in fac]
    sig = [f["sigma"][o] if f["sigma"][o] is not None else 0.0 for f in fac]
    y = range(len(names))
    ax.barh(y, mus, color="tab:blue", label="mu*")
    ax.plot(sig, y, "k|", markersize=12, label="sigma")
    ax.set_yticks(list(y)); ax.set_yticklabels(names, fontsize=7)
    ax.set_title(o, fontsize=8); ax.tick_params(axis="x", labelsize=7)
axes[0][0].legend(fontsize=7)
fig.suptitle("Morris mu* (per factor range), r=%d, p=%d" % (j["morris"]["trajectories"], j["morris"]["levels"]), fontsize=9)
fig.tight_layout(); fig.savefig(d + "/sensitivity_mu_star.png", dpi=120)
)PY";
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + out_dir + "' 2>&1";
  if (std::system(cmd.c_str()) != 0)
    std::fprintf(stderr, "demcal sensitivity: warning: the mu* plot failed (needs /usr/bin/python3 with matplotlib)\n");
  else
    std::fprintf(stderr, "demcal sensitivity: wrote %s/sensitivity_mu_star.png\n", out_dir.c_str());
}

// The spouted-bed evaluator: one CFD-DEM run (RunSpout) per point, its files
// under out/runs/<id>/ with a coupled checkpoint, so a point killed half-way
// also resumes from its last checkpoint.
calib::Evaluator MakeSpoutEvaluator(const calib::ParameterSet& set, const calib::SpoutedBedGeometry& geometry,
                                    const calib::SpoutRunOptions& base_options, const std::string& out_dir,
                                    const std::string& context, int rank) {
  return [set, geometry, base_options, out_dir, context, rank](const calib::Factors& x) {
    const calib::ParameterSet s = calib::ApplyCoefficientFactors(set, x);
    calib::SpoutRunOptions o = base_options;
    if (!x.drag_law.empty()) o.drag_law = x.drag_law;
    o.out_dir = out_dir + "/runs/" + calib::PointId(context, x);
    std::filesystem::create_directories(o.out_dir);
    o.resume = true;
    o.write_fields = false;
    o.log = [rank](const std::string& line) { std::fprintf(stderr, "  [rank %d] %s\n", rank, line.c_str()); };
    const calib::SpoutResult r = calib::RunSpout(s, geometry, o);
    if (r.stopped) throw std::runtime_error("spout run stopped at t = " + std::to_string(r.simulated_time_s) + " s");
    dem::WriteFileAtomically(o.out_dir + "/spout.json", calib::SpoutResultJson(r, o) + "\n");
    return calib::Outputs{{"u_ms_pressure_m_s", r.u_ms_pressure_m_s},
                          {"u_ms_solid_fraction_m_s", r.u_ms_solid_fraction_m_s},
                          {"dp_peak_pa", r.dp_peak_pa},
                          {"dp_stable_pa", r.dp_stable_pa}};
  };
}

// The parsed options of `demcal sensitivity`.
struct SensitivityArgs {
  int load_g = 400;
  std::string params = calib::DefaultMeasuredParameterSetPath();
  std::string geometry;
  std::string method = "both";
  int trajectories = 10;
  int levels = 4;
  std::uint64_t seed = 1;
  std::string drag_laws = "gidaspow";
  std::string factors;
  std::vector<std::string> ranges;
  double fallback_fraction = 0.10;
  bool quick = false;
  std::string out = "out/sensitivity";
  std::string model = "spout";
  int stop_after = 0;
  bool retry_failed = false;
  bool plot = false;
  double analytic_delay_s = 0;
};

// The design's options (method, Morris grid, drag laws), checked.
calib::StudyDesign DesignFromArgs(const SensitivityArgs& a) {
  calib::StudyDesign d;
  if (a.method == "oat") d.morris = false;
  else if (a.method == "morris") d.oat = false;
  else if (a.method != "both") throw BadOption("--method", "\"" + a.method + "\"", "must be oat, morris or both");
  if (a.trajectories < 1) throw BadOption("--trajectories", std::to_string(a.trajectories), "must be >= 1");
  if (a.levels < 2 || a.levels % 2 != 0)
    throw BadOption("--levels", std::to_string(a.levels), "must be even and >= 2");
  if (a.model != "spout" && a.model != "analytic")
    throw BadOption("--model", "\"" + a.model + "\"", "must be spout or analytic");
  if (!(a.fallback_fraction > 0) || a.fallback_fraction >= 1)
    throw BadOption("--fallback-fraction", FormatNumberForMessage(a.fallback_fraction), "must be in (0, 1)");
  if (a.stop_after < 0) throw BadOption("--stop-after", std::to_string(a.stop_after), "must be >= 0");
  if (a.out.empty()) throw BadOption("--out", "\"\"", "must not be empty");
  d.trajectories = a.trajectories;
  d.levels = a.levels;
  d.seed = a.seed;

  const std::vector<std::string> known = cfd::DragLawNames();
  d.drag_laws = SplitList(a.drag_laws);
  if (d.drag_laws.empty()) throw BadOption("--drag-laws", "\"\"", "give at least one drag law");
  for (const auto& l : d.drag_laws)
    if (std::find(known.begin(), known.end(), l) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw BadOption("--drag-laws", "\"" + l + "\"", "unknown drag law; valid: " + list);
    }
  return d;
}

// The factors: the set's six coefficients with --range overrides, all or
// those named by --factors.
std::vector<calib::SensitivityFactor> FactorsFromArgs(const SensitivityArgs& a, const calib::ParameterSet& set) {
  std::vector<calib::SensitivityFactor> all = calib::DefaultCoefficientFactors(set, a.fallback_fraction);
  for (const auto& r : a.ranges) {
    const auto eq = r.find('='), colon = r.find(':');
    if (eq == std::string::npos || colon == std::string::npos || colon < eq)
      throw BadOption("--range", "\"" + r + "\"", "must be NAME=LOW:HIGH");
    const std::string name = r.substr(0, eq);
    auto it = std::find_if(all.begin(), all.end(), [&](const auto& f) { return f.name == name; });
    if (it == all.end()) throw BadOption("--range", "\"" + r + "\"", "unknown factor '" + name + "'");
    it->low = ParseNumber("--range", r.substr(eq + 1, colon - eq - 1));
    it->high = ParseNumber("--range", r.substr(colon + 1));
    if (!(it->low <= it->base && it->base <= it->high && it->low < it->high))
      throw BadOption("--range", "\"" + r + "\"",
                      "must satisfy LOW <= base (" + FormatNumberForMessage(it->base) + ") <= HIGH, LOW < HIGH");
    for (double v : {it->low, it->high})   // InputError on an invalid coefficient value
      calib::ApplyCoefficientFactors(set, calib::Factors{{name}, {v}, ""});
  }
  if (a.factors.empty()) return all;
  std::vector<calib::SensitivityFactor> chosen;
  for (const auto& n : SplitList(a.factors)) {
    auto it = std::find_if(all.begin(), all.end(), [&](const auto& f) { return f.name == n; });
    if (it == all.end()) {
      std::string list;
      for (const auto& k : calib::CoefficientFactorNames()) list += (list.empty() ? "" : ", ") + k;
      throw BadOption("--factors", "\"" + n + "\"", "unknown factor; valid: " + list);
    }
    chosen.push_back(*it);
  }
  return chosen;
}

// The CFD-DEM model: geometry, run options and the study context (what fixes
// the outputs besides the factors).
void SetUpSpoutModel(const SensitivityArgs& a, const calib::ParameterSet& set, calib::StudyDesign* design,
                     calib::SpoutedBedGeometry* geometry, calib::SpoutRunOptions* spout_options) {
  calib::StudyDesign& d = *design;
  if (a.load_g != 200 && a.load_g != 300 && a.load_g != 400)
    throw BadOption("--load-g", std::to_string(a.load_g), "must be 400, 300 or 200");
  const std::string gpath = a.geometry.empty() ? calib::DefaultSpoutedBedGeometryPath() : a.geometry;
  *geometry = calib::LoadSpoutedBedGeometry(gpath);
  if (a.quick) {
    *spout_options = calib::QuickSpoutOptions(a.load_g);
  } else {
    spout_options->load_g = a.load_g;
  }
  d.output_names = {"u_ms_pressure_m_s", "u_ms_solid_fraction_m_s", "dp_peak_pa", "dp_stable_pa"};
  // What fixes the outputs besides the factors: the set without its
  // varied coefficients and texts, the geometry file, load, run mode.
  calib::ParameterSet fixed = set;
  fixed.name = "x";
  fixed.provenance = "x";
  fixed.notes.clear();
  fixed.uncertainty.reset();
  fixed.source_path.clear();
  fixed.pp = fixed.pw = calib::PairCoefficients{0.5, 0, 0};
  const std::string geometry_text = calib::ReadWholeFile(gpath).value_or("");
  d.context = "model=spout;load_g=" + std::to_string(a.load_g) + ";quick=" + (a.quick ? "1" : "0") +
              ";set=" + calib::PointId(calib::ToToml(fixed), {}) + ";geometry=" + calib::PointId(geometry_text, {});
}

// Rank 0's summary lines and JSON of a finished (or partial) study.
int ReportStudy(const SensitivityArgs& a, Common& common, const calib::StudyDesign& d, const calib::StudyRun& run,
                const calib::StudyComm& comm, const ProcessGroup& group) {
  nlohmann::json run_j = {{"n_points", run.report.n_points},
                          {"n_done_before", run.report.n_done_before},
                          {"n_computed_rank0", run.report.n_computed},
                          {"ranks", comm.size},
                          {"mpi", group.mpi()},
                          {"out", a.out}};
  if (!run.results) {
    nlohmann::json j = {{"complete", false}, {"run", run_j}};
    EmitJson(common, j);
    return 0;
  }
  const calib::SensitivityResults& r = *run.results;
  std::fprintf(stderr, "demcal sensitivity: wrote %s/sensitivity.json, points.csv%s%s (%d failed points)\n",
               a.out.c_str(), r.has_oat ? ", sensitivity_oat.csv" : "",
               r.has_morris ? ", sensitivity_morris.csv" : "", r.n_failed);
  if (r.has_morris) {
    for (const auto& o : d.output_names) {
      std::fprintf(stderr, "  mu* of %s:", o.c_str());
      for (const auto& f : r.morris) std::fprintf(stderr, " %s %.4g", f.factor.c_str(), f.mu_star.at(o));
      std::fprintf(stderr, "\n");
    }
  }
  if (a.plot && r.has_morris) PlotMuStar(a.out);
  nlohmann::json j = nlohmann::json::parse(calib::SensitivityResultsJson(r));
  j["run"] = run_j;
  EmitJson(common, j);
  return 0;
}

int RunSensitivity(const SensitivityArgs& a, Common& common) {
  // ---- Inputs (all ranks, before MPI) ----
  calib::StudyDesign d = DesignFromArgs(a);
  const calib::ParameterSet set = calib::LoadParameterSet(a.params);
  d.factors = FactorsFromArgs(a, set);
  calib::Evaluator evaluator;
  calib::SpoutedBedGeometry geometry;
  calib::SpoutRunOptions spout_options;
  if (a.model == "analytic") {
    d.output_names = calib::AnalyticOutputNames();
    d.context = "model=analytic";
  } else {
    SetUpSpoutModel(a, set, &d, &geometry, &spout_options);
  }
  // Validates the design (InputError) before any rank starts.
  const calib::StudyPlan plan = calib::PlanStudy(d);

  // ---- Process group ----
  ProcessGroup group;
  const calib::StudyComm& comm = group.comm();
  if (comm.size > 1 && common.threads <= 0) {
    const int t = std::max(1, omp_get_num_procs() / comm.size);
    omp_set_num_threads(t);
  }
  if (a.model == "analytic") {
    const calib::Evaluator f = calib::MakeAnalyticEvaluator(d.factors, d.drag_laws);
    const double delay_s = a.analytic_delay_s;
    evaluator = [f, delay_s](const calib::Factors& x) {
      if (delay_s > 0) std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
      return f(x);
    };
  } else {
    evaluator = MakeSpoutEvaluator(set, geometry, spout_options, a.out, d.context, comm.rank);
  }
  if (comm.rank == 0)
    std::fprintf(stderr,
                 "demcal sensitivity: %s, %zu factors, %zu drag laws, %zu points (%s), %d rank%s, out %s\n",
                 a.model.c_str(), d.factors.size(), d.drag_laws.size(), plan.points.size(), a.method.c_str(),
                 comm.size, comm.size == 1 ? "" : "s", a.out.c_str());

  calib::EvaluateOptions eo;
  eo.out_dir = a.out;
  eo.stop_after = a.stop_after;
  eo.retry_failed = a.retry_failed;
  eo.log = [](const std::string& s) { std::fprintf(stderr, "demcal sensitivity: %s\n", s.c_str()); };
  InstallStopHandlers();
  calib::StudyRun run;
  try {
    run = calib::RunSensitivityStudy(d, evaluator, comm, eo);
  } catch (const std::exception& e) {
    if (comm.size > 1) {
      std::fprintf(stderr, "demcal: rank %d: %s\n", comm.rank, e.what());
      group.Abort(1);
    }
    throw;
  }
  std::fprintf(stderr, "demcal sensitivity: rank %d computed %d point%s (%d failed)\n", comm.rank,
               run.report.n_computed, run.report.n_computed == 1 ? "" : "s", run.report.n_failed);
  if (run.report.stop_signal != 0) {
    std::fprintf(stderr,
                 "demcal sensitivity: rank %d interrupted by signal %d; %d finished points kept in %s/points; "
                 "resume: the same command again (exit %d)\n",
                 comm.rank, run.report.stop_signal, run.report.n_done_before + run.report.n_computed, a.out.c_str(),
                 InterruptedExitCode());
    if (comm.rank == 0)
      EmitJson(common, {{"complete", false},
                        {"interrupted_by_signal", run.report.stop_signal},
                        {"run", {{"n_points", run.report.n_points}, {"out", a.out}}}});
    return InterruptedExitCode();
  }
  if (comm.rank != 0) return 0;
  return ReportStudy(a, common, d, run, comm, group);
}

}  // namespace

void RegisterSensitivity(CLI::App& app, Common& common, Runner& runner) {
  auto args = std::make_shared<SensitivityArgs>();
  CLI::App* sub = app.add_subcommand(
      "sensitivity",
      "OAT and Morris sensitivity of U_ms and the bed pressure drops to the six coefficients and the drag law "
      "(MPI: mpirun -np N demcal sensitivity ...; resumes a killed study)");
  sub->add_option("--load-g", args->load_g, "solid load: 400, 300 or 200 g");
  sub->add_option("--params", args->params, "parameter set (TOML): the base point; [std.pp]/[std.pw] give the ranges")->capture_default_str();
  sub->add_option("--geometry", args->geometry, "vessel geometry (default experiments_data/spouted_bed/geometry.toml)");
  sub->add_option("--method", args->method, "oat | morris | both");
  sub->add_option("--trajectories", args->trajectories, "Morris trajectories r (r (k + 1) runs)");
  sub->add_option("--levels", args->levels, "Morris grid levels p (even)");
  sub->add_option("--seed", args->seed, "seed of the Morris trajectories");
  sub->add_option("--drag-laws", args->drag_laws,
                  "comma list; the first is the base law, the others are run at the base point");
  sub->add_option("--factors", args->factors, "comma list of coefficients to vary (default: all six)");
  sub->add_option("--range", args->ranges, "NAME=LOW:HIGH overrides a factor's range (repeatable)");
  sub->add_option("--fallback-fraction", args->fallback_fraction,
                  "half-range as a fraction of the base where the set has no std (default 0.10)");
  sub->add_flag("--quick", args->quick, "reduced runs (QuickSpoutOptions: coarse-grained, shorter ramps)");
  sub->add_option("--out", args->out, "study folder: points/<id>.json, sensitivity.json, *.csv");
  sub->add_option("--model", args->model, "spout (CFD-DEM, default) | analytic (closed-form test function, seconds)");
  sub->add_option("--stop-after", args->stop_after, "each rank stops after computing K points (rerun to resume)");
  sub->add_flag("--retry-failed", args->retry_failed, "rerun points whose evaluation failed");
  sub->add_flag("--plot", args->plot, "bar chart of Morris mu* (PNG, /usr/bin/python3 matplotlib)");
  sub->add_option("--analytic-delay-s", args->analytic_delay_s, "test only: sleep per analytic point")->group("");

  sub->callback([&common, &runner, args] { runner = [&common, args]() -> int { return RunSensitivity(*args, common); }; });
}

}  // namespace demcal::app
