// demcal diagnose: what the baseline bench-test model gets wrong, its cause
// from the mechanism catalog, and the gain of the extended model
// (design.md section 6; docs/diagnosis.md).
//
// Runs real DEM simulations: a DiagnosisSurrogate (per-row tables of the
// virtual test over the fitted coefficient, for the DEM variants the
// mechanisms need) is built from DEM runs, the fits and cross-validation run
// on it, and the baseline and the extended model are then re-simulated with
// the full DEM at their fitted values ("dem_check").
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "command.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/calib/diagnosis.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/reference_case.hpp"

namespace demcal::app {

namespace {

std::string PlotScript() {
  if (const char* s = std::getenv("DEMCAL_PLOT_SCRIPT"); s && *s) return s;
  const std::filesystem::path ref(calib::DefaultReferenceCasePath());
  return (ref.parent_path().parent_path() / "scripts" / "plot_residuals.py").string();
}

struct DiagnoseArgs {
  std::string test, data, params, out_dir = "diagnose_out";
  bool no_plots = false, no_dem_check = false;
  double alpha = 0.01, slide_threshold_m = 0.5e-3;
  int folds = 5;
  int dem_verify_rows = 16;
  bool dem_verify_given = false;  // --dem-verify-rows on the command line
};

void AddDiagnoseOptions(CLI::App* sub, DiagnoseArgs* a, CLI::Option** dem_verify_opt) {
  sub->add_option("--test", a->test, "free_fall | inclined_plane | launch_ramp")->required();
  sub->add_option("--data", a->data, "data CSV (or folder) with the measured column")->required();
  sub->add_option("--params", a->params,
                  "base parameter set: contact model, stiffness, coefficients not fitted "
                  "(default experiments_data/parameter_sets/measured.toml)");
  sub->add_option("--out-dir", a->out_dir, "folder for residuals.csv and residuals.png (default ./diagnose_out)");
  sub->add_option("--alpha", a->alpha, "family-wise level of the residual-structure tests (default 0.01)");
  sub->add_option("--folds", a->folds, "cross-validation folds (default 5; fold of row i = i mod folds)");
  sub->add_option("--slide-threshold-m", a->slide_threshold_m,
                  "inclined plane: onset when the body has slipped this far on the plate (m, default 0.5e-3); set it to how the lab detects motion");
  *dem_verify_opt = sub->add_option(
      "--dem-verify-rows", a->dem_verify_rows,
      "re-simulate the named model and the baseline with the full DEM on this many held-out rows (those carrying "
      "most of the surrogate's gain) before naming a cause (default 16 on the drop and the incline, off on the "
      "launch ramp, whose DEM distance jitters by 2-4 % on a V-groove; giving N turns it on for any test; 0: off)");
  sub->add_flag("--no-plots", a->no_plots, "do not call scripts/plot_residuals.py");
  sub->add_flag("--no-dem-check", a->no_dem_check, "skip the full-DEM re-simulation of the fitted models");
}

calib::DiagnoseOptions MakeDiagnoseOptions(const DiagnoseArgs& a) {
  calib::DiagnoseOptions o;
  o.alpha = a.alpha;
  o.folds = a.folds;
  if (a.dem_verify_rows < 0)
    throw InputError::Key("", 0, "dem-verify-rows", std::to_string(a.dem_verify_rows), "must be >= 0 (0: off)");
  if (a.dem_verify_rows > 0) o.dem_verify_rows = a.dem_verify_rows;
  std::string err;
  if (!o.IsValid(&err)) throw InputError::Key("", 0, "diagnose", "", err);
  return o;
}

// RMSE of the full DEM at a model's fitted values over every row (rows
// whose simulation fails are left out).
double DemRmse(const calib::Dataset& d, const calib::ParameterSet& base, const calib::ExtendedPredictor& dem,
               const calib::ModelFit& f) {
  calib::ParameterSet s = base;
  for (const auto& [p, v] : f.coefficient) calib::CoefficientOf(s, p, d.test) = v;
  std::vector<double> e(d.RowCount(), NAN);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    try {
      e[i] = dem(d, i, s, f.mechanisms, f.parameters) - calib::RowMeasured(d, i);
    } catch (const std::exception&) {
    }
  }
  double ss = 0;
  int n = 0;
  for (double v : e)
    if (std::isfinite(v)) ss += v * v, ++n;
  return n ? std::sqrt(ss / n) : NAN;
}

// residuals.csv and (unless --no-plots) residuals.png in the output folder.
void WriteResiduals(const DiagnoseArgs& a, const calib::Diagnosis& dg, const calib::Dataset& d, nlohmann::json* j) {
  std::filesystem::create_directories(a.out_dir);
  const std::string csv = (std::filesystem::path(a.out_dir) / "residuals.csv").string();
  dem::WriteFileAtomically(csv, calib::ResidualCsv(dg, d));
  (*j)["residuals_csv"] = csv;
  (*j)["plot_png"] = nullptr;
  if (a.no_plots) return;
  const std::string png = (std::filesystem::path(a.out_dir) / "residuals.png").string();
  const std::string title = std::string(calib::ToString(d.test)) + ": baseline vs " +
                            (dg.extended ? dg.cause : std::string("(no extension)")) + ", cause " + dg.cause;
  const std::string cmd =
      "/usr/bin/python3 '" + PlotScript() + "' '" + csv + "' '" + png + "' '" + title + "' > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  if (rc == 0 && std::filesystem::exists(png)) {
    (*j)["plot_png"] = png;
  } else {
    (*j)["plot_note"] = "no PNG: /usr/bin/python3 with matplotlib (Debian python3-matplotlib) not available or "
                        "the plot failed; the residuals are in residuals_csv";
    std::fprintf(stderr, "demcal diagnose: no plot (python3-matplotlib missing?); residuals in %s\n", csv.c_str());
  }
}

void PrintDiagnosis(const calib::Diagnosis& dg) {
  std::fprintf(stderr, "demcal diagnose: cause %s (%s)\n", dg.cause.c_str(), dg.reason.c_str());
  std::fprintf(stderr, "  baseline rmse %.4g, BIC %.1f, held-out rmse %.4g\n", dg.baseline.rmse, dg.baseline.bic,
               dg.baseline.heldout_rmse);
  for (const auto& c : dg.candidates) {
    std::string left;
    for (const auto& t : c.fit.structure.trends)
      if (t.significant) left += " " + t.covariate;
    if (c.fit.structure.lack_of_fit.significant) left += " lack_of_fit";
    std::fprintf(stderr, "  candidate %-45s delta BIC %8.1f  held-out rmse %.4g%s%s\n", c.mechanism.c_str(),
                 c.delta_bic, c.heldout_rmse, left.empty() ? "" : "  structure left:", left.c_str());
  }
  if (!dg.ambiguous_with.empty())
    std::fprintf(stderr, "  ambiguous with %s; next experiment: %s\n", dg.ambiguous_with.front().c_str(),
                 dg.next_experiment.c_str());
  for (const auto& f : dg.findings) std::fprintf(stderr, "  finding: %s\n", f.c_str());
}

int RunDiagnose(const Common& common, const DiagnoseArgs& a) {
  using namespace demcal::calib;
  const BenchTest test = ParseBenchTest(a.test);
  const std::string base_path = a.params.empty() ? DefaultBaseParameterSetPath() : a.params;
  ParameterSet base = LoadParameterSet(base_path);
  const Dataset d = LoadDataset(test, a.data);
  if (!d.has_measured) throw InputError::File(d.csv_path, 0, "no measured column '" + std::string(d.Measured()) + "'");
  DiagnoseOptions o = MakeDiagnoseOptions(a);
  for (const auto& s : d.defaulted) std::fprintf(stderr, "demcal diagnose: defaulted %s\n", s.c_str());
  DiagnosisSurrogateOptions so;
  so.lazy_variants = true;  // a DEM variant's tables only when a fitted model needs them
  so.virtual_options.slide_threshold_m = a.slide_threshold_m;
  std::string verr;
  if (!so.virtual_options.IsValid(&verr))
    throw InputError::Key("", 0, "slide-threshold-m", FormatNumberForMessage(a.slide_threshold_m), verr);
  CentreAtClosedFormEstimate(d, &base, &so);  // table centres and the fits' start (the seed tests' too)
  const DiagnosisSurrogate sur(d, base, so);
  std::fprintf(stderr, "demcal diagnose: %s, %zu rows; baseline surrogate from %d DEM runs (%.1f s); the variants' "
                       "tables when a model needs them\n",
               std::string(ToString(test)).c_str(), d.RowCount(), sur.simulations(), sur.build_time_s());
  // The DEM check: on by default where DemCheckByDefault says so; an
  // explicit --dem-verify-rows N > 0 turns it on for any test, 0 off.
  const bool verify = a.dem_verify_rows > 0 && (a.dem_verify_given || DemCheckByDefault(test));
  if (verify) o.dem_verifier = DemExtendedPredictor(so.virtual_options);
  o.prepare_model = [&sur](const std::vector<std::string>& mechanisms) { sur.Prepare(mechanisms); };
  const Diagnosis dg = Diagnose(d, base, sur.Predictor(), o);
  nlohmann::json j = nlohmann::json::parse(DiagnosisToJson(dg, d));
  j["params"] = base_path;
  j["surrogate"] = {{"dem_runs", sur.simulations()},
                    {"build_time_s", sur.build_time_s()},
                    {"note", "fits and cross-validation on per-row tables of DEM runs (docs/diagnosis.md)"}};
  if (!a.no_dem_check) {  // full-DEM check at the fitted values
    const ExtendedPredictor dem = DemExtendedPredictor(so.virtual_options);
    nlohmann::json c = {{"baseline_rmse", DemRmse(d, base, dem, dg.baseline)}};
    if (dg.extended) c["extended_rmse"] = DemRmse(d, base, dem, *dg.extended);
    j["dem_check"] = c;
  }
  WriteResiduals(a, dg, d, &j);
  PrintDiagnosis(dg);
  EmitJson(common, j);
  return 0;
}

}  // namespace

void RegisterDiagnose(CLI::App& app, Common& common, Runner& runner) {
  auto a = std::make_shared<DiagnoseArgs>();
  CLI::App* sub = app.add_subcommand(
      "diagnose", "show what the baseline model gets wrong, name the cause from the mechanism catalog, measure the gain");
  CLI::Option* dem_verify_opt = nullptr;
  AddDiagnoseOptions(sub, a.get(), &dem_verify_opt);
  sub->callback([&runner, &common, a, dem_verify_opt] {
    a->dem_verify_given = dem_verify_opt->count() > 0;
    runner = [&common, a] { return RunDiagnose(common, *a); };
  });
}

}  // namespace demcal::app
