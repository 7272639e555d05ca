// demcal spout: CFD-DEM characteristic curve and minimum spouting velocity of
// the conical spouted bed for one load and one parameter set (issue 6).
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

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
}  // namespace

void RegisterSpout(CLI::App& app, Common& common, Runner& runner) {
  struct Args {
    int load_g = 400;
    std::string params = "experiments_data/parameter_sets/measured.toml";
    std::string geometry, bed, out, protocol, drag = "gidaspow", mapping = "trilinear", turbulence = "laminar", pressure_solver = "amg_cg";
    bool quick = false, resume = false, no_fields = false, no_plots = false;
    int particles = 0, interval = 0;
    double cg = 0, u_low = 0, u_high = 0, rate = 0, hold = -1, start = -1, bin = 0, point_time = 0, avg_time = 0;
    double max_speed = 0;
    double cell = 0, dt = 0, skin = 0, jump = 0, channel = 0, log_every = 0, ckpt_every = -1, stop_at = 0;
    std::vector<double> velocities;
    std::string reanalyse;
    int closed_bins = 0;
  };
  auto a = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "spout", "CFD-DEM characteristic curve and minimum spouting velocity of the conical spouted bed");
  sub->add_option("--load-g", a->load_g, "solid load: 400, 300 or 200 g (the reference paper's particle counts)");
  sub->add_option("--params", a->params, "parameter set (TOML)");
  sub->add_option("--geometry", a->geometry, "vessel geometry (default experiments_data/spouted_bed/geometry.toml)");
  sub->add_flag("--quick", a->quick,
                "REDUCED run: coarse-grained parcels (1.5 d, 1/3.4 of the particles), ramp 8-19-8 m/s at 15 m/s2 "
                "(docs/spouted_bed.md gives its measured run time)");
  sub->add_option("--protocol", a->protocol, "ramp (rising then falling, default), falling, or points");
  sub->add_option("--velocities", a->velocities, "points protocol: inlet velocities (m/s)")->delimiter(',');
  sub->add_option("--u-low", a->u_low, "ramp: lowest inlet velocity (m/s)");
  sub->add_option("--u-high", a->u_high, "ramp: highest inlet velocity (m/s)");
  sub->add_option("--rate", a->rate, "ramp: |dU/dt| (m/s2)");
  sub->add_option("--hold", a->hold, "ramp: time held at the top velocity (s)");
  sub->add_option("--start-time", a->start, "ramp: time at the starting velocity before ramping (s)");
  sub->add_option("--bin-width", a->bin, "ramp: velocity bin of the curve (m/s)");
  sub->add_option("--point-time", a->point_time, "points: simulated time per point (s; default 9)");
  sub->add_option("--average-time", a->avg_time, "points: averaged final part (s; default 2)");
  sub->add_option("--drag-law", a->drag, "gidaspow (default), wen_yu, ergun, di_felice, beetstra, koch_hill");
  sub->add_option("--pressure-solver", a->pressure_solver, "amg_cg (default) or ic_cg (Eigen CG + incomplete Cholesky)");
  sub->add_option("--turbulence", a->turbulence, "laminar (default) or k_epsilon (the reference paper's model)");
  sub->add_option("--mapping", a->mapping, "void-fraction mapping: trilinear (default), divided, gaussian");
  sub->add_option("--coarse-grain", a->cg, "coarse-grain ratio l >= 1 (parcels of l d; n / l^3 of them)");
  sub->add_option("--particles", a->particles, "override the particle (parcel) count");
  sub->add_option("--cell-size-m", a->cell, "gas cell size (default 3 d of the original particle)");
  sub->add_option("--time-step-s", a->dt, "DEM time step (default 1e-5 s x coarse-grain ratio)");
  sub->add_option("--dem-skin-m", a->skin,
                  "DEM Verlet-list skin (m; cost only, no effect on the physics; default 0.2 particle diameters)");
  sub->add_option("--max-particle-speed-m-s", a->max_speed,
                  "divergence guard: stop (exit 4, DIR/diverged.json) when a particle is faster than this or not "
                  "finite (default r_min / dt, the contact-resolution bound; docs/dem.md)");
  sub->add_option("--coupling-interval", a->interval, "fluid step = N DEM steps (default 5, the reference paper's)");
  sub->add_option("--dp-jump", a->jump, "pressure criterion: relative rise above the stable level (default 0.10)");
  sub->add_option("--channel-solid-fraction", a->channel, "solid-fraction criterion threshold (default 0.25)");
  sub->add_option("--channel-closed-bins", a->closed_bins,
                  "solid-fraction criterion: closed-channel bins in a row that make a collapse (default 2)");
  sub->add_option("--reanalyse", a->reanalyse,
                  "apply the criteria again to a finished run's curve.csv in this folder and update its result.json "
                  "(the first version is kept as result.orig.json); no simulation");
  sub->add_option("--log-every", a->log_every, "simulated seconds between progress lines (default 0.05)");
  sub->add_option("--bed", a->bed, "fill checkpoint to start from (default: fill into the output directory)");
  sub->add_option("--out", a->out, "output directory (default out/spout_<load>g[_quick])");
  sub->add_option("--checkpoint-every", a->ckpt_every, "simulated seconds between checkpoints (default 0.25; 0: none)");
  sub->add_option("--stop-at", a->stop_at, "stop at this simulated time with a checkpoint (continue with --resume)");
  sub->add_flag("--resume", a->resume, "continue a killed run from its checkpoint in the output directory");
  sub->add_flag("--no-fields", a->no_fields, "do not write HDF5/XDMF fields");
  sub->add_flag("--no-plots", a->no_plots, "do not call scripts/plot_spout.py");
  sub->callback([&common, &runner, a] {
    runner = [&common, a]() -> int {
      if (!a->reanalyse.empty()) return Reanalyse(common, a->reanalyse, a->jump, a->closed_bins);
      calib::SpoutRunOptions o = a->quick ? calib::QuickSpoutOptions(a->load_g) : calib::SpoutRunOptions{};
      o.load_g = a->load_g;
      if (!a->protocol.empty()) {
        if (a->protocol == "ramp") o.protocol = calib::SpoutProtocol::ramp;
        else if (a->protocol == "falling") o.protocol = calib::SpoutProtocol::falling;
        else if (a->protocol == "points") o.protocol = calib::SpoutProtocol::points;
        else
          throw InputError("command line", 0, InputError::FieldKind::key, "--protocol", a->protocol,
                           "must be ramp, falling or points");
      } else if (!a->quick) {
        o.protocol = calib::SpoutProtocol::ramp;
      }
      if (!a->velocities.empty()) o.velocities_m_s = a->velocities;
      if (o.protocol == calib::SpoutProtocol::points && o.velocities_m_s.empty())
        o.velocities_m_s = {10, 12, 14, 16, 18};
      if (a->u_low > 0) o.u_low_m_s = a->u_low;
      if (a->u_high > 0) o.u_high_m_s = a->u_high;
      if (a->rate > 0) o.ramp_rate_m_s2 = a->rate;
      if (a->hold >= 0) o.hold_time_s = a->hold;
      if (a->start >= 0) o.start_time_s = a->start;
      if (a->bin > 0) o.bin_width_m_s = a->bin;
      if (a->point_time > 0) o.point_time_s = a->point_time;
      if (a->avg_time > 0) o.average_time_s = a->avg_time;
      if (a->cg > 0) o.coarse_grain_ratio = a->cg;
      if (a->particles > 0) o.n_particles = a->particles;
      if (a->cell > 0) o.cell_size_m = a->cell;
      if (a->dt > 0) o.dem_time_step_s = a->dt;
      if (a->skin > 0) o.dem_skin_m = a->skin;
      if (a->interval > 0) o.coupling_interval = a->interval;
      if (a->max_speed > 0) o.max_particle_speed_m_s = a->max_speed;
      if (a->jump > 0) o.dp_jump_fraction = a->jump;
      if (a->channel > 0) o.channel_solid_fraction = a->channel;
      if (a->closed_bins != 0) o.channel_closed_bins = a->closed_bins;
      if (a->log_every > 0) o.log_every_s = a->log_every;
      if (a->ckpt_every >= 0) o.checkpoint_every_s = a->ckpt_every;
      if (a->stop_at > 0) o.stop_at_s = a->stop_at;
      o.drag_law = a->drag;
      o.mapping = a->mapping;
      o.turbulence_model = a->turbulence;
      o.pressure_solver = a->pressure_solver;
      o.bed_checkpoint = a->bed;
      o.out_dir = !a->out.empty() ? a->out : "out/spout_" + std::to_string(a->load_g) + "g" + (a->quick ? "_quick" : "");
      o.resume = a->resume;
      o.write_fields = !a->no_fields;
      o.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
      const calib::ParameterSet set = calib::LoadParameterSet(a->params);
      const calib::SpoutedBedGeometry g =
          calib::LoadSpoutedBedGeometry(a->geometry.empty() ? calib::DefaultSpoutedBedGeometryPath() : a->geometry);
      if (a->quick)
        std::fprintf(stderr,
                     "demcal spout --quick: REDUCED RUN (coarse-grain ratio %.2f, fast ramps); not the full-scale "
                     "prediction\n",
                     o.coarse_grain_ratio);
      InstallStopHandlers();
      const calib::SpoutResult r = calib::RunSpout(set, g, o);
      if (r.stopped && r.stop_signal != 0) {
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
      if (r.stopped) {
        std::fprintf(stderr, "demcal spout: stopped at t = %.4f s as asked (--stop-at); rerun with --resume\n",
                     r.simulated_time_s);
        EmitJson(common, {{"stopped", true}, {"simulated_time_s", r.simulated_time_s}, {"out_dir", o.out_dir}});
        return 3;
      }
      nlohmann::json j = nlohmann::json::parse(calib::SpoutResultJson(r, o));
      j["parameter_set"] = a->params;
      j["out_dir"] = o.out_dir;
      j["curve_csv"] = o.out_dir + "/curve.csv";
      if (!a->no_plots) {
        const std::string cmd = "/usr/bin/python3 '" + SpoutPlotScript() + "' '" + o.out_dir + "' > '" + o.out_dir +
                                "/plot.log' 2>&1";
        const int rc = std::system(cmd.c_str());
        if (rc == 0) {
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
                   o.load_g, a->quick ? "QUICK (reduced)" : j.value("reduced_run", false) ? "REDUCED (coarse-grained)" : "full",
                   Speed(r.u_ms_pressure_m_s).c_str(), Speed(r.u_ms_solid_fraction_m_s).c_str(),
                   Pressure(r.dp_peak_pa).c_str(), Pressure(r.dp_stable_pa).c_str(),
                   Speed(j["reference_measured_u_ms_m_s"].get<double>()).c_str(), r.wall_time_s);
      if (!r.notes.empty()) std::fprintf(stderr, "%s\n", r.notes.c_str());
      EmitJson(common, j);
      return 0;
    };
  });
}

}  // namespace demcal::app
