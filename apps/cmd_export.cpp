// demcal export liggghts: a calibrated parameter set and a case (free-fall or
// launch-ramp rows of a dataset, or the spouted-bed fill) as a ready
// LIGGGHTS-PUBLIC input deck (calibration/export_liggghts.hpp, docs/export.md).
#include <cstdio>

#include "command.hpp"
#include "demcal/calib/dataset.hpp"
#include "demcal/calib/export_liggghts.hpp"
#include "demcal/calib/input_error.hpp"

namespace demcal::app {

namespace {
struct ExportArgs {
  std::string target, params, which, data, out, geometry, match, liggghts = "liggghts";
  int match_runs = 8;
  int load_g = 400;
  int particles = 0;
};

void AddExportOptions(CLI::App* sub, ExportArgs* a) {
  sub->add_option("target", a->target, "target code: liggghts")->required();
  sub->add_option("--params", a->params, "parameter set (TOML)")->required();
  sub->add_option("--case", a->which, "free_fall | launch_ramp | spouted_bed_fill")->required();
  sub->add_option("--data", a->data, "bench cases: the data CSV (or folder) whose rows the deck simulates");
  sub->add_option("--out", a->out, "output folder (created)")->required();
  sub->add_option("--geometry", a->geometry, "spouted_bed_fill: vessel geometry TOML (default: the reference case's)");
  sub->add_option("--load-g", a->load_g, "spouted_bed_fill: 400, 300 or 200 g (the reference particle counts)");
  sub->add_option("--particles", a->particles, "spouted_bed_fill: override the particle count");
  sub->add_option("--match-demcal", a->match,
                  "launch_ramp: fit the deck's coefficientRollingFriction by LIGGGHTS runs so that LIGGGHTS "
                  "reproduces demcal's distances: pair (one value per pair, the portable one) or row (one per row); "
                  "the deck says what changed and why (docs/export.md)");
  sub->add_option("--liggghts", a->liggghts, "--match-demcal: the LIGGGHTS command (default liggghts)");
  sub->add_option("--match-runs", a->match_runs, "--match-demcal: LIGGGHTS runs of the deck, at most (default 8)");
}

// --match-demcal: the deck fitted by LIGGGHTS runs; its JSON block.
calib::LiggghtsExportResult ExportMatching(const ExportArgs& a, const calib::ParameterSet& set,
                                           const calib::LiggghtsExportOptions& o, nlohmann::json* match_json) {
  using namespace demcal::calib;
  MatchDemcalOptions mo;
  mo.mode = a.match;
  mo.liggghts_command = a.liggghts;
  mo.max_runs = a.match_runs;
  const MatchDemcalResult m = ExportLiggghtsMatchingDemcal(set, o, mo);
  nlohmann::json rows = nlohmann::json::array();
  for (std::size_t i = 0; i < m.rows.size(); ++i) {
    const MatchDemcalRow& x = m.rows[i];
    rows.push_back({{"row", i + 1},
                    {"pair", ToString(x.pair)},
                    {"demcal_m", x.demcal_m},
                    {"liggghts_mapped_m", x.liggghts_mapped_m},
                    {"liggghts_fitted_m", x.liggghts_fitted_m},
                    {"coefficient_mapped", x.coefficient_mapped},
                    {"coefficient_fitted", x.coefficient_fitted}});
  }
  *match_json = {{"mode", m.mode},
                 {"coefficient", "coefficientRollingFriction"},
                 {"liggghts_runs", m.liggghts_runs},
                 {"converged", m.converged},
                 {"max_abs_rel_diff", m.max_abs_rel_diff},
                 {"rows", rows}};
  return m.deck;
}

int RunExport(const Common& common, const ExportArgs& a) {
  using namespace demcal::calib;
  if (a.target != "liggghts")
    throw InputError("command line", 0, InputError::FieldKind::kKey, "target", "\"" + a.target + "\"",
                     "must be liggghts (the only export target)");
  LiggghtsExportOptions o;
  o.which = ParseLiggghtsCase(a.which);
  o.out_dir = a.out;
  o.geometry_path = a.geometry;
  o.load_g = a.load_g;
  o.n_particles = a.particles;
  const ParameterSet set = LoadParameterSet(a.params);
  CheckLiggghtsCompatible(set, o.which);  // refuse before reading data
  Dataset d;
  if (o.which != LiggghtsCase::kSpoutedBedFill) {
    if (a.data.empty())
      throw InputError("command line", 0, InputError::FieldKind::kKey, "--data", "", "required for --case " + a.which);
    d = LoadDataset(o.which == LiggghtsCase::kFreeFall ? BenchTest::kFreeFall : BenchTest::kLaunchRamp, a.data);
    o.dataset = &d;
  }
  nlohmann::json match_json = nullptr;
  const LiggghtsExportResult r = a.match.empty() ? ExportLiggghts(set, o) : ExportMatching(a, set, o, &match_json);
  std::fprintf(stderr, "demcal export liggghts: %s, set '%s' -> %s (%zu files)\n", a.which.c_str(), set.name.c_str(),
               a.out.c_str(), r.files.size());
  for (const auto& n : r.notes) std::fprintf(stderr, "  %s\n", n.c_str());
  nlohmann::json out = {{"target", "liggghts"},
                        {"case", a.which},
                        {"params", a.params},
                        {"out", a.out},
                        {"deck", std::string("in.") + ToString(o.which)},
                        {"files", r.files},
                        {"notes", r.notes}};
  if (!match_json.is_null()) out["match_demcal"] = match_json;
  EmitJson(common, out);
  return 0;
}
}  // namespace

void RegisterExport(CLI::App& app, Common& common, Runner& runner) {
  auto a = std::make_shared<ExportArgs>();
  CLI::App* sub = app.add_subcommand(
      "export", "write a LIGGGHTS input deck (coefficients in LIGGGHTS' conventions, STL meshes, README) for a case");
  AddExportOptions(sub, a.get());
  sub->callback([&common, &runner, a] { runner = [&common, a]() -> int { return RunExport(common, *a); }; });
}

}  // namespace demcal::app
