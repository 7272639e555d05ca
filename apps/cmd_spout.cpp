// demcal spout: CFD-DEM characteristic curve and minimum spouting velocity of
// the conical spouted bed for one load and one parameter set.
#include <omp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/reference_case.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spout_holds.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

#include "model_help.hpp"
#include "process_group.hpp"

namespace demcal::app {
namespace {
// Human summary values: velocities to 0.01 m/s, pressures to 1 Pa, and
// "not found" for a missing value (the JSON keeps the full numbers and null).
std::string Fixed(double v, int digits, const char* unit) {
  if (!std::isfinite(v)) return "not found";
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f %s", digits, v, unit);
  return buf;
}
std::string Speed(double v) { return Fixed(v, 2, "m/s"); }
std::string Pressure(double v) { return Fixed(v, 0, "Pa"); }
double Value(const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); }
std::string SpoutPlotScript() {
  if (const char* s = std::getenv("DEMCAL_SPOUT_PLOT_SCRIPT"); s && *s) return s;
  const std::filesystem::path geo(calib::DefaultSpoutedBedGeometryPath());
  return (geo.parent_path().parent_path().parent_path() / "scripts" / "plot_spout.py").string();
}

// ---- --protocol holds

std::string HoldsPlotScript() {
  if (const char* s = std::getenv("DEMCAL_SPOUT_HOLDS_PLOT_SCRIPT"); s && *s) return s;
  const std::filesystem::path geo(calib::DefaultSpoutedBedGeometryPath());
  return (geo.parent_path().parent_path().parent_path() / "scripts" / "plot_spout_holds.py").string();
}

InputError HoldsOption(const std::string& option, const std::string& value, const std::string& rule) {
  return InputError("command line", 0, InputError::FieldKind::kKey, option, value, rule);
}

struct HoldsArgs {
  int max_holds = 12;
  double period = 0.1, settle = 0.3, develop_u = 0, develop_time = 0.5, start_spacing = 0.05, resolution = 0.5;
  double fountain_height = 0.01, stationarity_z = 2.0;
  int window_blocks = 10, extension_blocks = 5, start_states = 3, stop_after_rounds = 0, batch = 0;
  int checkpoint_every = 2;  // periods between a running hold's checkpoints (0: none)
  std::string model = "spout";
  double synthetic_u50 = 12.0, synthetic_s = 0.3, synthetic_delay = 0;
  unsigned long long synthetic_seed = 1;
};

// --reanalyse DIR: calib::ReanalyseSpoutRun, then the same summary line as a run.
int Reanalyse(const Common& common, const std::string& dir, double jump, int closed_bins) {
  const nlohmann::json j = nlohmann::json::parse(calib::ReanalyseSpoutRun(dir, jump, closed_bins));
  std::fprintf(stderr,
               "demcal spout --reanalyse %s: U_ms = %s (pressure), %s (solid-fraction channel, %d closed bins), %s "
               "(first closed bin); dp_peak %s, dp_stable %s\n%s\n",
               dir.c_str(), Speed(Value(j["u_ms_m_s"]["pressure_falling_branch"])).c_str(),
               Speed(Value(j["u_ms_m_s"]["solid_fraction_channel"])).c_str(),
               j["criteria"]["channel_closed_bins"].get<int>(),
               Speed(Value(j["u_ms_solid_fraction_first_closed_bin_m_s"])).c_str(), Pressure(Value(j["dp_peak_pa"])).c_str(),
               Pressure(Value(j["dp_stable_pa"])).c_str(), j.value("notes", "").c_str());
  EmitJson(common, j);
  return 0;
}

// Throws InputError for a holds option out of its range.
void CheckHoldsArgs(const HoldsArgs& h) {
  if (h.max_holds < 2) throw HoldsOption("--max-holds", std::to_string(h.max_holds), "must be >= 2");
  if (!(h.period > 0)) throw HoldsOption("--hold-period", FormatNumberForMessage(h.period), "must be > 0");
  if (!(h.settle >= 0)) throw HoldsOption("--hold-settle", FormatNumberForMessage(h.settle), "must be >= 0");
  if (h.window_blocks < 4) throw HoldsOption("--hold-blocks", std::to_string(h.window_blocks), "must be >= 4");
  if (h.extension_blocks < 0)
    throw HoldsOption("--hold-extension-blocks", std::to_string(h.extension_blocks), "must be >= 0");
  if (h.batch < 0) throw HoldsOption("--hold-batch", std::to_string(h.batch), "must be >= 0 (0: the number of ranks)");
  if (h.checkpoint_every < 0)
    throw HoldsOption("--hold-checkpoint-every", std::to_string(h.checkpoint_every), "must be >= 0 (0: none)");
  if (h.start_states < 1) throw HoldsOption("--start-states", std::to_string(h.start_states), "must be >= 1");
  if (!(h.resolution > 0)) throw HoldsOption("--resolution", FormatNumberForMessage(h.resolution), "must be > 0");
  if (!(h.fountain_height > 0))
    throw HoldsOption("--fountain-height-m", FormatNumberForMessage(h.fountain_height), "must be > 0");
  if (h.model != "spout" && h.model != "synthetic")
    throw HoldsOption("--model", "\"" + h.model + "\"", "must be spout or synthetic");
}

// Widest range the design may widen to before the Courant cap (m/s).
constexpr double kHoldDesignFloor_m_s = 3.0;
constexpr double kHoldDesignCeiling_m_s = 25.0;

calib::HoldDesign MakeHoldDesign(const calib::SpoutRunOptions& o, const HoldsArgs& h) {
  calib::HoldDesign d;
  d.u_low_m_s = o.u_low_m_s;
  d.u_high_m_s = o.u_high_m_s;
  if (!(d.u_low_m_s > 0 && d.u_high_m_s > d.u_low_m_s))
    throw HoldsOption("--u-high", FormatNumberForMessage(d.u_high_m_s),
                      "must be above --u-low = " + FormatNumberForMessage(d.u_low_m_s) + " (> 0)");
  d.u_min_m_s = std::min(kHoldDesignFloor_m_s, d.u_low_m_s);
  d.u_max_m_s = std::max(kHoldDesignCeiling_m_s, d.u_high_m_s);
  d.resolution_m_s = h.resolution;
  d.max_holds = h.max_holds;
  d.n_start_states = h.start_states;
  return d;
}

calib::SpoutHoldOptions MakeHoldOptions(const calib::SpoutRunOptions& o, const HoldsArgs& h) {
  calib::SpoutHoldOptions ho;
  ho.period_s = h.period;
  ho.settle_s = h.settle;
  ho.window_blocks = h.window_blocks;
  ho.max_extension_blocks = h.extension_blocks;
  ho.checkpoint_every_periods = h.checkpoint_every;
  ho.thresholds.fountain_height_m = h.fountain_height;
  ho.thresholds.channel_solid_fraction = o.channel_solid_fraction;
  ho.thresholds.dp_jump_fraction = o.dp_jump_fraction;
  ho.thresholds.stationarity_z = h.stationarity_z;
  return ho;
}

// The developed-spouting start: prepared by rank 0, read by the others; the
// design is capped at the start's Courant limit.
calib::SpoutStart PrepareHoldsStart(const calib::ParameterSet& set, const calib::SpoutedBedGeometry& g,
                                    const calib::SpoutRunOptions& o, const HoldsArgs& h, ProcessGroup& group,
                                    calib::HoldDesign* d) {
  const int rank = group.comm().rank;
  calib::SpoutStartOptions so;
  so.u_develop_m_s = h.develop_u > 0 ? h.develop_u : o.u_high_m_s;
  so.develop_time_s = h.develop_time;
  so.reference_average_s = std::min(0.6 * h.develop_time, 3 * h.period);
  so.n_start_states = h.start_states;
  so.start_spacing_s = h.start_spacing;
  calib::SpoutStart start;
  if (rank == 0) start = calib::PrepareSpoutStart(set, g, o, so);
  group.Barrier();
  if (rank != 0) start = calib::LoadSpoutStart(o.out_dir);
  if (rank != 0) {
    calib::CapHoldDesignAtCourantLimit(start, d);
    return start;
  }
  std::fprintf(stderr,
               "demcal spout --protocol holds: start at %.2f m/s, stable dp %.1f Pa (sd %.1f), static surface "
               "%.4f m, %zu start states\n",
               start.u_develop_m_s, start.dp_reference_pa, start.dp_reference_sd_pa, start.static_surface_z_m,
               start.checkpoints.size());
  if (!start.dp_reference_stationary)
    std::fprintf(stderr,
                 "demcal spout --protocol holds: WARNING: the stable-spouting drop of the start is not stationary "
                 "over its averaging window (lengthen --develop-time); the pressure criterion rests on it\n");
  // The design may widen only as far as the coupling interval's Courant
  // limit allows (a hold above it would stop the study with "fluid step
  // exceeds the convective limit").
  if (calib::CapHoldDesignAtCourantLimit(start, d))
    std::fprintf(stderr,
                 "demcal spout --protocol holds: holds capped at %.1f m/s (Courant %.2f at %.2f m/s in the "
                 "start, coupling interval %d; 0.8 / Courant); lower --coupling-interval to go higher\n",
                 d->u_max_m_s, start.courant_max, start.u_develop_m_s, o.coupling_interval);
  return start;
}

calib::HoldEvaluator SyntheticEvaluator(const HoldsArgs& h) {
  const calib::HoldEvaluator f = calib::SyntheticHoldEvaluator(h.synthetic_u50, h.synthetic_s, h.synthetic_seed);
  const double delay = h.synthetic_delay;
  return [f, delay](const calib::HoldPlanItem& it) {
    if (delay > 0) std::this_thread::sleep_for(std::chrono::duration<double>(delay));
    return f(it);
  };
}


// What the study ran and found, for result.json (docs/spouted_bed.md section 9).
struct HoldsSummary {
  const calib::HoldStudyReport* report = nullptr;
  const calib::HoldDesign* design = nullptr;
  const calib::SpoutStart* start = nullptr;
  const calib::SpoutHoldOptions* hold_options = nullptr;
  int ranks = 1;
  bool mpi = false;
  double simulated_time_s = 0, hold_wall_s = 0, wall_s = 0;
};

nlohmann::json HoldsResultJson(const calib::SpoutRunOptions& o, const HoldsArgs& h, const std::string& params_path,
                               const HoldsSummary& s) {
  const calib::HoldDesign& d = *s.design;
  const calib::SpoutStart& start = *s.start;
  const auto& recs = s.report->records;
  nlohmann::json j;
  j["protocol"] = "holds";
  j["complete"] = s.report->complete;
  j["model"] = h.model;
  j["load_g"] = o.load_g;
  j["parameter_set"] = params_path;
  j["reduced_run"] = o.coarse_grain_ratio > 1.0;
  j["coarse_grain_ratio"] = o.coarse_grain_ratio;
  j["drag_law"] = o.drag_law;
  j["turbulence_model"] = o.turbulence_model;
  j["mapping"] = calib::SpoutMappingName(o);
  j["packed_bed_path"] = o.packed_bed_path;
  j["coupling_interval"] = o.coupling_interval;
  j["u_ms_estimates"] = nlohmann::json::parse(calib::UmsEstimatesJson(recs, d.fit));
  j["n_holds"] = recs.size();
  j["n_holds_computed_this_run_rank0"] = s.report->n_computed;
  j["n_holds_found_finished"] = s.report->n_done_before;
  j["ranks"] = s.ranks;
  j["holds_per_round"] = h.batch > 0 ? h.batch : s.ranks;
  j["mpi"] = s.mpi;
  j["simulated_time_s"] = s.simulated_time_s;
  j["hold_wall_time_s_sum"] = s.hold_wall_s;
  j["wall_time_s_this_run"] = s.wall_s;
  const calib::ReferenceCase& ref = calib::DefaultReferenceCase();
  j["reference_measured_u_ms_m_s"] = calib::ReferencePerLoad(ref, "spouting.u_ms_measured", o.load_g);
  j["reference_paper_cfd_dem_u_ms_m_s"] = calib::ReferencePerLoad(ref, "spouting.u_ms_simulated_paper", o.load_g);
  j["design"] = {{"u_low_m_s", d.u_low_m_s},
                 {"u_high_m_s", d.u_high_m_s},
                 {"u_min_m_s", d.u_min_m_s},
                 {"u_max_m_s", d.u_max_m_s},
                 {"courant_max_start", JsonNumber(start.courant_max)},
                 {"resolution_m_s", d.resolution_m_s},
                 {"max_holds", d.max_holds},
                 {"n_start_states", d.n_start_states},
                 {"primary_criterion", calib::kHoldCriteria[d.primary]}};
  j["hold"] = {{"pulsation_period_s", h.period},
               {"pulsation_period_status",
                "assumed: about 0.1 s seen in the pressure signal of our own full-scale and quick runs "
                "(docs/validation.md); not a published value"},
               {"settle_s", h.settle},
               {"window_blocks", h.window_blocks},
               {"max_extension_blocks", h.extension_blocks},
               {"checkpoint_every_periods", h.checkpoint_every},
               {"stationarity_z", h.stationarity_z}};
  j["criteria"] = {{"fountain_height_m", h.fountain_height},
                   {"fountain_mass_fraction", s.hold_options->fountain_mass_fraction},
                   {"channel_solid_fraction", o.channel_solid_fraction},
                   {"dp_jump_fraction", o.dp_jump_fraction}};
  if (h.model == "spout")
    j["start"] = {{"u_develop_m_s", start.u_develop_m_s},       {"dp_reference_pa", start.dp_reference_pa},
                  {"dp_reference_sd_pa", start.dp_reference_sd_pa}, {"static_surface_z_m", start.static_surface_z_m},
                  {"bed_mass_kg", start.bed_mass_kg},             {"simulated_time_s", start.simulated_time_s},
                  {"wall_time_s", start.wall_time_s},             {"times_s", start.times_s},
                  {"dp_reference_stationary", start.dp_reference_stationary}};
  j["out_dir"] = o.out_dir;
  j["holds_csv"] = o.out_dir + "/holds.csv";
  return j;
}

// Runs a plot script on the folder (quietly, its log in DIR/plot.log);
// true when it succeeded.
bool RunPlotScript(const std::string& script, const std::string& dir) {
  const std::string cmd = "/usr/bin/python3 '" + script + "' '" + dir + "' > '" + dir + "/plot.log' 2>&1";
  return std::system(cmd.c_str()) == 0;
}

void WriteResultJson(const nlohmann::json& j, const std::string& dir) {
  dem::WriteFileAtomically(dir + "/result.json", j.dump(2) + "\n");
}

// result.json (written before the plot, so a failed plot loses nothing),
// the P(spouting) plot, then the summary lines.
void WriteHoldsOutputs(nlohmann::json* j, const std::string& dir, bool no_plots) {
  WriteResultJson(*j, dir);
  if (!no_plots) {
    if (RunPlotScript(HoldsPlotScript(), dir)) {
      (*j)["plot_png"] = dir + "/p_spouting.png";
    } else {
      (*j)["plot_png"] = nullptr;
      (*j)["plot_note"] = "no PNG: /usr/bin/python3 with matplotlib not available or the plot failed (" + dir +
                          "/plot.log); the data are in holds.csv and result.json";
    }
    WriteResultJson(*j, dir);
  }
  for (const auto& e : (*j)["u_ms_estimates"]) {
    if (e["u_ms_m_s"].is_number())
      std::fprintf(stderr, "  U_ms %-8s %.2f m/s, 95 %% [%.2f, %.2f], width %.2f m/s, %d holds\n",
                   e["criterion"].get<std::string>().c_str(), e["u_ms_m_s"].get<double>(),
                   e["ci95_m_s"][0].get<double>(), e["ci95_m_s"][1].get<double>(),
                   e["transition_width_m_s"].get<double>(), e["n_holds"].get<int>());
    else
      std::fprintf(stderr, "  U_ms %-8s not found: %s\n", e["criterion"].get<std::string>().c_str(),
                   e.value("reason", "").c_str());
  }
}

// The holds study: developed-spouting start (rank 0), holds over the ranks,
// then (rank 0) the fits, result.json, holds.csv and the plot.
int RunHolds(const Common& common, const calib::ParameterSet& set, const calib::SpoutedBedGeometry& g,
             calib::SpoutRunOptions o, const HoldsArgs& h, const std::string& params_path, bool quick, bool no_plots) {
  const auto wall0 = std::chrono::steady_clock::now();
  CheckHoldsArgs(h);
  calib::HoldDesign d = MakeHoldDesign(o, h);
  ProcessGroup group;
  const calib::StudyComm& comm = group.comm();
  if (comm.size > 1 && common.threads <= 0) omp_set_num_threads(std::max(1, omp_get_num_procs() / comm.size));
  const int rank = comm.rank;
  std::filesystem::create_directories(o.out_dir);
  o.resume = true;  // a rerun of the same command continues the study
  o.write_fields = false;
  o.log = [rank](const std::string& s) { std::fprintf(stderr, "  [rank %d] %s\n", rank, s.c_str()); };
  const calib::SpoutHoldOptions ho = MakeHoldOptions(o, h);
  try {
    calib::SpoutStart start;
    calib::HoldEvaluator evaluate;
    if (h.model == "spout") {
      start = PrepareHoldsStart(set, g, o, h, group, &d);
      evaluate = [&set, &g, o, start, ho](const calib::HoldPlanItem& it) {
        return calib::RunSpoutHold(set, g, o, start, ho, it);
      };
    } else {
      evaluate = SyntheticEvaluator(h);
    }
    calib::HoldStudyOptions so;
    so.out_dir = o.out_dir;
    so.stop_after_rounds = h.stop_after_rounds;
    so.batch = h.batch;
    so.log = [](const std::string& s) { std::fprintf(stderr, "demcal spout --protocol holds: %s\n", s.c_str()); };
    // From here SIGINT/SIGTERM stop a running hold after its step, with its
    // checkpoint (the start above, when it is made, still ends at once).
    if (h.model == "spout") InstallStopHandlers();
    const calib::HoldStudyReport rep = calib::RunHoldStudy(d, evaluate, comm, so);
    std::fprintf(stderr, "demcal spout --protocol holds: rank %d computed %d hold%s (%d found finished)\n", rank,
                 rep.n_computed, rep.n_computed == 1 ? "" : "s", rep.n_done_before);
    if (rank != 0) return 0;
    calib::WriteHoldsCsv(rep.records, o.out_dir + "/holds.csv");
    HoldsSummary s{&rep, &d, &start, &ho, comm.size, group.mpi()};
    s.simulated_time_s = h.model == "spout" ? start.simulated_time_s : 0.0;
    for (const auto& r : rep.records) s.simulated_time_s += r.duration_s, s.hold_wall_s += r.wall_s;
    s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    nlohmann::json j = HoldsResultJson(o, h, params_path, s);
    j["cell_size_m"] = calib::SpoutCellSize(set, o);
    j["geometry"] = g.source_path;
    j["geometry_name"] = g.name;
    WriteHoldsOutputs(&j, o.out_dir, no_plots);
    std::fprintf(stderr, "demcal spout --protocol holds: %d g%s, %zu holds, %.2f s simulated; measured U_ms %.2f m/s\n",
                 o.load_g, quick ? " QUICK (reduced)" : "", rep.records.size(), s.simulated_time_s,
                 j["reference_measured_u_ms_m_s"].get<double>());
    EmitJson(common, j);
    return rep.complete ? 0 : 3;
  } catch (const calib::HoldInterrupted& e) {
    // mpirun forwards the signal to every rank: each rank in a hold keeps its
    // checkpoint; a rank waiting for the others holds nothing unfinished, so
    // the group is ended at once (a normal return could wait in a barrier).
    std::fprintf(stderr,
                 "demcal spout --protocol holds: rank %d: %s; finished holds are in %s/holds; rerun the same "
                 "command to continue (exit %d)\n",
                 rank, e.what(), o.out_dir.c_str(), InterruptedExitCode());
    if (comm.size > 1) group.Abort(InterruptedExitCode());
    return InterruptedExitCode();
  } catch (const std::exception& e) {
    if (comm.size > 1) {
      std::fprintf(stderr, "demcal: rank %d: %s\n", rank, e.what());
      group.Abort(1);
    }
    throw;
  }
}

struct SpoutArgs {
  int load_g = 400;
  std::string params = calib::DefaultMeasuredParameterSetPath();
  std::string geometry, bed, out, protocol, drag = "gidaspow", mapping = "trilinear", turbulence = "laminar",
                                            pressure_solver = "amg_cg";
  bool quick = false, resume = false, no_fields = false, no_plots = false, packed_bed_path = false;
  int particles = 0, interval = 0, sort_every = -1;
  double cg = 0, u_low = 0, u_high = 0, rate = 0, hold = -1, start = -1, bin = 0, point_time = 0, avg_time = 0;
  double max_speed = 0;
  double cell = 0, dt = 0, skin = 0, jump = 0, channel = 0, log_every = 0, ckpt_every = -1, stop_at = 0;
  std::vector<double> velocities;
  std::string reanalyse;
  int closed_bins = 0;
  HoldsArgs holds;
};

void AddHoldsOptions(CLI::App* sub, HoldsArgs* h) {
  sub->add_option("--max-holds", h->max_holds, "holds: number of holds of the study (default 12)");
  sub->add_option("--hold-period", h->period, "holds: ASSUMED pulsation period = block length (s; default 0.1)");
  sub->add_option("--hold-settle", h->settle, "holds: discarded after the step to U (s; default 0.3)");
  sub->add_option("--hold-blocks", h->window_blocks, "holds: averaging window in periods (default 10)");
  sub->add_option("--hold-extension-blocks", h->extension_blocks,
                  "holds: periods a non-stationary window may be extended by (default 5)");
  sub->add_option("--hold-checkpoint-every", h->checkpoint_every,
                  "holds: a running hold writes a checkpoint every N periods and on SIGINT/SIGTERM; a rerun "
                  "continues it (default 2; 0: none, a killed hold is redone)");
  sub->add_option("--develop-u", h->develop_u, "holds: inlet velocity of the developed spout (default --u-high)");
  sub->add_option("--develop-time", h->develop_time, "holds: developed spouting from the static bed (s; default 0.5)");
  sub->add_option("--start-states", h->start_states, "holds: perturbed start states (default 3)");
  sub->add_option("--start-spacing", h->start_spacing, "holds: time between start states (s; default 0.05)");
  sub->add_option("--resolution", h->resolution, "holds: bisection stops at this gap (m/s; default 0.5)");
  sub->add_option("--fountain-height-m", h->fountain_height,
                  "holds: fountain criterion threshold (m above the static surface; default 0.01)");
  sub->add_option("--stationarity-z", h->stationarity_z,
                  "holds: halves agree within z combined standard errors (default 2)");
  sub->add_option("--model", h->model, "holds: spout (CFD-DEM, default) or synthetic (test classifier)")->group("");
  sub->add_option("--synthetic-u50", h->synthetic_u50, "test only")->group("");
  sub->add_option("--synthetic-width", h->synthetic_s, "test only: logistic scale s")->group("");
  sub->add_option("--synthetic-seed", h->synthetic_seed, "test only")->group("");
  sub->add_option("--synthetic-delay-s", h->synthetic_delay, "test only: sleep per hold")->group("");
  sub->add_option("--hold-batch", h->batch, "holds: holds per round of the design (default: the number of MPI ranks)");
  sub->add_option("--stop-after-rounds", h->stop_after_rounds, "holds: stop after N rounds (exit 3; rerun resumes)");
}

// The ramp / points protocol and the criteria of the curve.
void AddCurveOptions(CLI::App* sub, SpoutArgs* a) {
  sub->add_option("--velocities", a->velocities, "points protocol: inlet velocities (m/s)")->delimiter(',');
  sub->add_option("--u-low", a->u_low, "ramp: lowest inlet velocity (m/s)");
  sub->add_option("--u-high", a->u_high, "ramp: highest inlet velocity (m/s)");
  sub->add_option("--rate", a->rate, "ramp: |dU/dt| (m/s2)");
  sub->add_option("--hold", a->hold, "ramp: time held at the top velocity (s)");
  sub->add_option("--start-time", a->start, "ramp: time at the starting velocity before ramping (s)");
  sub->add_option("--bin-width", a->bin, "ramp: velocity bin of the curve (m/s)");
  sub->add_option("--point-time", a->point_time, "points: simulated time per point (s; default 9)");
  sub->add_option("--average-time", a->avg_time, "points: averaged final part (s; default 2)");
  sub->add_option("--dp-jump", a->jump, "pressure criterion: relative rise above the stable level (default 0.10)");
  sub->add_option("--channel-solid-fraction", a->channel, "solid-fraction criterion threshold (default 0.25)");
  sub->add_option("--channel-closed-bins", a->closed_bins,
                  "solid-fraction criterion: closed-channel bins in a row that make a collapse (default 2)");
  sub->add_option("--reanalyse", a->reanalyse,
                  "apply the criteria again to a finished run's curve.csv in this folder and update its result.json "
                  "(the first version is kept as result.orig.json); no simulation");
}

// The gas and DEM models and their numerics.
void AddModelOptions(CLI::App* sub, SpoutArgs* a) {
  sub->add_option("--drag-law", a->drag, "drag law: " + DragLawChoices(a->drag));
  sub->add_option("--pressure-solver", a->pressure_solver,
                  "pressure solver: " + OptionChoices(cfd::kPressureSolvers, a->pressure_solver));
  sub->add_option("--turbulence", a->turbulence,
                  "turbulence model: " + OptionChoices(cfd::kTurbulenceModels, a->turbulence) +
                      " (k_epsilon: the reference paper's model)");
  sub->add_option("--mapping", a->mapping, "void-fraction mapping: " + OptionChoices(cfd::kMappingMethods, a->mapping));
  sub->add_flag("--packed-bed-path", a->packed_bed_path,
                "issue 13's packed-bed path for the whole run (open cut faces, series face drag, kernel mapping and"
                " particle-centred voidage of 2 d, resistance drag, wall drag at the particles; replaces --mapping;"
                " docs/cfd.md): the bed diagnosis's packed_bed_drag candidate");
  sub->add_option("--coarse-grain", a->cg, "coarse-grain ratio l >= 1 (parcels of l d; n / l^3 of them)");
  sub->add_option("--particles", a->particles, "override the particle (parcel) count");
  sub->add_option("--cell-size-m", a->cell, "gas cell size (default 3 d of the original particle)");
  sub->add_option("--time-step-s", a->dt, "DEM time step (default 1e-5 s x coarse-grain ratio)");
  sub->add_option("--dem-skin-m", a->skin,
                  "DEM Verlet-list skin (m; cost only, no effect on the physics; default 0.2 particle diameters)");
  sub->add_option("--max-particle-speed-m-s", a->max_speed,
                  "divergence guard: stop (exit 4, DIR/diverged.json) when a particle is faster than this or not "
                  "finite (default r_min / dt, the contact-resolution bound; docs/dem.md)");
  sub->add_option("--coupling-interval", a->interval, "fluid step = N DEM steps (default 5, the reference paper's; 10 is validated for full-scale developed spouting, "
                  "0.72x the cost: docs/cfd.md \"Coupling interval\")");
  sub->add_option("--dem-sort-every", a->sort_every,
                  "reorder the particles by position every N fluid steps (cost only: memory locality in a "
                  "mixing bed; default 100; 0: never)")
      ->check(CLI::NonNegativeNumber);
}

// The case, the run's files and its control.
void AddRunOptions(CLI::App* sub, SpoutArgs* a) {
  sub->add_option("--load-g", a->load_g, "solid load: 400, 300 or 200 g (the reference paper's particle counts)");
  sub->add_option("--params", a->params, "parameter set (TOML)")->capture_default_str();
  sub->add_option("--geometry", a->geometry, "vessel geometry (default experiments_data/spouted_bed/geometry.toml)");
  sub->add_flag("--quick", a->quick,
                "REDUCED run: coarse-grained parcels (1.5 d, 1/3.4 of the particles), ramp 8-19-8 m/s at 15 m/s2 "
                "(docs/spouted_bed.md gives its measured run time)");
  sub->add_option("--protocol", a->protocol,
                  "ramp (rising then falling, default), falling, points, or holds (U_ms with a 95 % interval from "
                  "holds of the inlet velocity; docs/spouted_bed.md section 9)");
  sub->add_option("--log-every", a->log_every, "simulated seconds between progress lines (default 0.05)");
  sub->add_option("--bed", a->bed, "fill checkpoint to start from (default: fill into the output directory)");
  sub->add_option("--out", a->out, "output directory (default out/spout_<load>g[_quick])");
  sub->add_option("--checkpoint-every", a->ckpt_every, "simulated seconds between checkpoints (default 0.25; 0: none)");
  sub->add_option("--stop-at", a->stop_at, "stop at this simulated time with a checkpoint (continue with --resume)");
  sub->add_flag("--resume", a->resume, "continue a killed run from its checkpoint in the output directory");
  sub->add_flag("--no-fields", a->no_fields, "do not write HDF5/XDMF fields");
  sub->add_flag("--no-plots", a->no_plots, "do not call scripts/plot_spout.py");
}

// The holds protocol's first bracket is the ramp's range.
constexpr double kHoldsBracketLow_m_s = 8.0, kHoldsBracketHigh_m_s = 19.0;

calib::SpoutProtocol ParseProtocol(const std::string& text) {
  if (text == "ramp") return calib::SpoutProtocol::kRamp;
  if (text == "falling") return calib::SpoutProtocol::kFalling;
  if (text == "points") return calib::SpoutProtocol::kPoints;
  throw InputError("command line", 0, InputError::FieldKind::kKey, "--protocol", text,
                   "must be ramp, falling, points or holds");
}

// A value given on the command line (> 0, or >= 0 where 0 means something)
// replaces the default.
template <class T, class U>
void Override(T given, bool is_given, U* target) {
  if (is_given) *target = given;
}

calib::SpoutRunOptions MakeSpoutOptions(const SpoutArgs& a) {
  calib::SpoutRunOptions o = a.quick ? calib::QuickSpoutOptions(a.load_g) : calib::SpoutRunOptions{};
  o.load_g = a.load_g;
  const bool holds = a.protocol == "holds";
  if (holds) {
    o.u_low_m_s = kHoldsBracketLow_m_s;
    o.u_high_m_s = kHoldsBracketHigh_m_s;
  } else if (!a.protocol.empty()) {
    o.protocol = ParseProtocol(a.protocol);
  } else if (!a.quick) {
    o.protocol = calib::SpoutProtocol::kRamp;
  }
  if (!a.velocities.empty()) o.velocities_m_s = a.velocities;
  if (o.protocol == calib::SpoutProtocol::kPoints && o.velocities_m_s.empty()) o.velocities_m_s = {10, 12, 14, 16, 18};
  Override(a.u_low, a.u_low > 0, &o.u_low_m_s);
  Override(a.u_high, a.u_high > 0, &o.u_high_m_s);
  Override(a.rate, a.rate > 0, &o.ramp_rate_m_s2);
  Override(a.hold, a.hold >= 0, &o.hold_time_s);
  Override(a.start, a.start >= 0, &o.start_time_s);
  Override(a.bin, a.bin > 0, &o.bin_width_m_s);
  Override(a.point_time, a.point_time > 0, &o.point_time_s);
  Override(a.avg_time, a.avg_time > 0, &o.average_time_s);
  Override(a.cg, a.cg > 0, &o.coarse_grain_ratio);
  Override(a.particles, a.particles > 0, &o.n_particles);
  Override(a.cell, a.cell > 0, &o.cell_size_m);
  Override(a.dt, a.dt > 0, &o.dem_time_step_s);
  Override(a.skin, a.skin > 0, &o.dem_skin_m);
  Override(a.interval, a.interval > 0, &o.coupling_interval);
  Override(a.sort_every, a.sort_every >= 0, &o.dem_sort_every_steps);
  Override(a.max_speed, a.max_speed > 0, &o.max_particle_speed_m_s);
  Override(a.jump, a.jump > 0, &o.dp_jump_fraction);
  Override(a.channel, a.channel > 0, &o.channel_solid_fraction);
  Override(a.closed_bins, a.closed_bins != 0, &o.channel_closed_bins);
  Override(a.log_every, a.log_every > 0, &o.log_every_s);
  Override(a.ckpt_every, a.ckpt_every >= 0, &o.checkpoint_every_s);
  Override(a.stop_at, a.stop_at > 0, &o.stop_at_s);
  o.drag_law = a.drag;
  o.mapping = a.mapping;
  o.packed_bed_path = a.packed_bed_path;
  o.turbulence_model = a.turbulence;
  o.pressure_solver = a.pressure_solver;
  o.bed_checkpoint = a.bed;
  o.out_dir = !a.out.empty() ? a.out
                             : "out/spout_" + std::to_string(a.load_g) + "g" + (holds ? "_holds" : "") +
                                   (a.quick ? "_quick" : "");
  o.resume = a.resume;
  o.write_fields = !a.no_fields;
  o.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  return o;
}

// A run that stopped before the end (signal or --stop-at): what to say and
// the exit code.
int ReportStoppedRun(const Common& common, const calib::SpoutResult& r, const calib::SpoutRunOptions& o) {
  if (r.stop_signal != 0) {
    std::fprintf(stderr,
                 "demcal spout: interrupted by signal %d at t = %.4f s; checkpoint %s/spout_checkpoint.state.json "
                 "and the series so far (series.partial.csv) written. Resume: the same command with --resume "
                 "(exit %d)\n",
                 r.stop_signal, r.simulated_time_s, o.out_dir.c_str(), InterruptedExitCode());
    EmitJson(common, {{"stopped", true},
                      {"interrupted_by_signal", r.stop_signal},
                      {"simulated_time_s", r.simulated_time_s},
                      {"out_dir", o.out_dir}});
    return InterruptedExitCode();
  }
  std::fprintf(stderr, "demcal spout: stopped at t = %.4f s as asked (--stop-at); rerun with --resume\n",
               r.simulated_time_s);
  EmitJson(common, {{"stopped", true}, {"simulated_time_s", r.simulated_time_s}, {"out_dir", o.out_dir}});
  return 3;
}

// The ramp, falling or points protocol: one run, its curve and the criteria.
int RunCurve(const Common& common, const SpoutArgs& a, const calib::ParameterSet& set,
             const calib::SpoutedBedGeometry& g, const calib::SpoutRunOptions& o) {
  if (a.quick)
    std::fprintf(stderr,
                 "demcal spout --quick: REDUCED RUN (coarse-grain ratio %.2f, fast ramps); not the full-scale "
                 "prediction\n",
                 o.coarse_grain_ratio);
  InstallStopHandlers();
  const calib::SpoutResult r = calib::RunSpout(set, g, o);
  if (r.stopped) return ReportStoppedRun(common, r, o);
  nlohmann::json j = nlohmann::json::parse(calib::SpoutResultJson(r, o));
  j["parameter_set"] = a.params;
  j["out_dir"] = o.out_dir;
  j["curve_csv"] = o.out_dir + "/curve.csv";
  if (!a.no_plots) {
    if (RunPlotScript(SpoutPlotScript(), o.out_dir)) {
      j["plot_png"] = {o.out_dir + "/curve.png", o.out_dir + "/solid_fraction_plane.png"};
    } else {
      j["plot_png"] = nullptr;
      j["plot_note"] = "no PNG: /usr/bin/python3 with matplotlib not available or the plot failed (" + o.out_dir +
                       "/plot.log); the data are in curve.csv and plane_solid_fraction.csv";
    }
  }
  std::fprintf(stderr,
               "demcal spout: %d g, %s: U_ms = %s (pressure, falling branch), %s (solid-fraction channel); "
               "dp_peak %s, dp_stable %s; measured U_ms %s; %.0f s wall\n",
               o.load_g, a.quick ? "QUICK (reduced)" : j.value("reduced_run", false) ? "REDUCED (coarse-grained)" : "full",
               Speed(r.u_ms_pressure_m_s).c_str(), Speed(r.u_ms_solid_fraction_m_s).c_str(),
               Pressure(r.dp_peak_pa).c_str(), Pressure(r.dp_stable_pa).c_str(),
               Speed(j["reference_measured_u_ms_m_s"].get<double>()).c_str(), r.wall_time_s);
  if (!r.notes.empty()) std::fprintf(stderr, "%s\n", r.notes.c_str());
  EmitJson(common, j);
  return 0;
}

int RunSpoutCommand(const Common& common, const SpoutArgs& a) {
  if (!a.reanalyse.empty()) return Reanalyse(common, a.reanalyse, a.jump, a.closed_bins);
  const calib::SpoutRunOptions o = MakeSpoutOptions(a);
  const calib::ParameterSet set = calib::LoadParameterSet(a.params);
  const calib::SpoutedBedGeometry g =
      calib::LoadSpoutedBedGeometry(a.geometry.empty() ? calib::DefaultSpoutedBedGeometryPath() : a.geometry);
  if (a.protocol != "holds") return RunCurve(common, a, set, g, o);
  if (a.quick)
    std::fprintf(stderr, "demcal spout --quick --protocol holds: REDUCED RUN (coarse-grain ratio %.2f)\n",
                 o.coarse_grain_ratio);
  return RunHolds(common, set, g, o, a.holds, a.params, a.quick, a.no_plots);
}
}  // namespace

void RegisterSpout(CLI::App& app, Common& common, Runner& runner) {
  auto a = std::make_shared<SpoutArgs>();
  CLI::App* sub = app.add_subcommand(
      "spout", "CFD-DEM characteristic curve and minimum spouting velocity of the conical spouted bed");
  AddRunOptions(sub, a.get());
  AddHoldsOptions(sub, &a->holds);
  AddCurveOptions(sub, a.get());
  AddModelOptions(sub, a.get());
  sub->callback([&common, &runner, a] { runner = [&common, a]() -> int { return RunSpoutCommand(common, *a); }; });
}

}  // namespace demcal::app
