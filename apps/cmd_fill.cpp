// demcal fill: pour a spouted-bed load into the reconstructed vessel, let it
// settle, report the static bed height and voidage, and write the DEM
// checkpoint + HDF5/XDMF snapshot that CFD-DEM runs start from.
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

namespace demcal::app {

namespace {
struct FillArgs {
  int load_g = 400;
  int particles = 0;
  std::string params = calib::DefaultMeasuredParameterSetPath();
  std::string geometry;
  std::string out_prefix = "out/fill";
  double diameter_m = 0;
  double time_step_s = 0;
  long long seed = 2026;
  bool seed_given = false;
  bool resume = false;
};

// The largest seed the fill's 32-bit generator takes.
constexpr long long kMaxFillSeed = 4294967295LL;

calib::FillOptions MakeFillOptions(const FillArgs& a) {
  calib::FillOptions o;
  if (a.diameter_m > 0) o.particle_diameter_m = a.diameter_m;
  if (a.time_step_s > 0) o.time_step_s = a.time_step_s;
  if (a.seed_given) {
    if (a.seed < 0 || a.seed > kMaxFillSeed)
      throw InputError("command line", 0, InputError::FieldKind::kKey, "--seed", std::to_string(a.seed),
                       "must be an integer in [0, 4294967295]");
    o.seed = static_cast<unsigned>(a.seed);
  }
  o.checkpoint_path = a.out_prefix + "_checkpoint.h5";
  o.snapshot_prefix = a.out_prefix + "_bed";
  o.log = [](const std::string& s) { std::fprintf(stderr, "%s\n", s.c_str()); };
  // SIGINT/SIGTERM: the settle loop stops after its check interval and writes the state so far
  // (docs/reliability.md); `--resume` continues from it.
  o.stop_on_request = true;
  o.partial_checkpoint_path = a.out_prefix + "_checkpoint.partial.h5";
  o.resume = a.resume;
  return o;
}

int RunFill(const Common& common, const FillArgs& a) {
  int n = a.particles;
  if (n <= 0) n = calib::ReferenceParticleCount(a.load_g);  // throws InputError for other loads
  const calib::ParameterSet set = calib::LoadParameterSet(a.params);
  const calib::SpoutedBedGeometry g =
      calib::LoadSpoutedBedGeometry(a.geometry.empty() ? calib::DefaultSpoutedBedGeometryPath() : a.geometry);
  const calib::FillOptions o = MakeFillOptions(a);
  InstallStopHandlers();
  const calib::FillResult r = calib::FillSpoutedBed(set, g, n, o);
  // FillResultJson's one line (keys in its order) with the interrupt keys added at the end
  std::string js = calib::FillResultJson(r);
  js.pop_back();  // the closing brace
  js += std::string(", \"interrupted\": ") + (r.interrupted ? "true" : "false") +
        ", \"resumed\": " + (r.resumed ? "true" : "false");
  if (r.interrupted) js += ", \"partial_checkpoint\": " + nlohmann::json(o.partial_checkpoint_path).dump();
  js += "}";
  const nlohmann::json j = nlohmann::json::parse(js);
  if (r.interrupted) {
    dem::WriteFileAtomically(a.out_prefix + ".partial.json", js + "\n");
    std::fprintf(stderr,
                 "demcal fill: interrupted by signal %d at t = %.4f s; the state so far is in %s (%s.partial.json). "
                 "Resume: the same command with --resume (exit %d)\n",
                 dem::StopSignal(), r.settle_time_s, o.partial_checkpoint_path.c_str(), a.out_prefix.c_str(),
                 InterruptedExitCode());
    EmitJson(common, j);
    return InterruptedExitCode();
  }
  dem::WriteFileAtomically(a.out_prefix + ".json", js + "\n");
  std::error_code ec;  // a finished fill leaves no partial state behind
  std::filesystem::remove(o.partial_checkpoint_path, ec);
  std::filesystem::remove(a.out_prefix + ".partial.json", ec);
  std::fprintf(stderr, "demcal fill: %d particles, bed height %.4f m, voidage %.4f, %s\n", r.n_particles,
               r.bed_height_m, r.bed_voidage, r.settled ? "settled" : "NOT settled");
  EmitJson(common, j);
  return r.settled ? 0 : 1;
}
}  // namespace

void RegisterFill(CLI::App& app, Common& common, Runner& runner) {
  auto args = std::make_shared<FillArgs>();
  CLI::App* sub = app.add_subcommand(
      "fill", "pour a spouted-bed load (reference particle counts) into the vessel and let it settle");
  sub->add_option("--load-g", args->load_g, "solid load: 400, 300 or 200 g (the reference paper's particle counts)");
  sub->add_option("--particles", args->particles, "override the particle count");
  sub->add_option("--params", args->params, "parameter set (TOML)")->capture_default_str();
  sub->add_option("--geometry", args->geometry, "vessel geometry (default experiments_data/spouted_bed/geometry.toml)");
  sub->add_option("--out", args->out_prefix, "output prefix: PREFIX_checkpoint.h5, PREFIX_bed.h5/.xmf, PREFIX.json");
  sub->add_option("--diameter-m", args->diameter_m, "particle diameter (coarse-grained runs); default: the set's");
  sub->add_option("--time-step-s", args->time_step_s, "DEM time step (default 1e-5 s)");
  CLI::Option* seed_opt = sub->add_option("--seed", args->seed,
                  "seed of the lattice jitter and the top layer's site order (default 2026): another seed is another "
                  "bed realisation");
  sub->add_flag("--resume", args->resume,
                "continue an interrupted fill from PREFIX_checkpoint.partial.h5 (SIGINT/SIGTERM write it; exit 130/143)");
  sub->callback([&common, &runner, args, seed_opt] {
    args->seed_given = seed_opt->count() > 0;
    runner = [&common, args]() -> int { return RunFill(common, *args); };
  });
}

}  // namespace demcal::app
