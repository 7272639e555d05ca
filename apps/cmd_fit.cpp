// demcal fit: fit the coefficient a bench test measures, with uncertainties.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <vector>

#include "command.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/calib/fit.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/text_file.hpp"

namespace demcal::app {

namespace {
struct FitArgs {
  std::string test, data, params, optimizer = "ceres", out, loss = "squared", surrogate = "automatic";
  double loss_scale = 0, outlier_threshold = 3.5;
  int bootstrap = 0;
  unsigned seed = 1;
  bool air = false;
  double slide_threshold_m = 0.5e-3;
  double rel_step = 0;
  std::string checkpoint;  // bootstrap checkpoint file
  bool resume = false;
};

void AddFitOptions(CLI::App* sub, FitArgs* a) {
  sub->add_option("--test", a->test, "free_fall | inclined_plane | launch_ramp")->required();
  sub->add_option("--data", a->data, "data CSV (or folder) with the measured column")->required();
  sub->add_option("--params", a->params,
                  "base parameter set: contact model, stiffness and the coefficients not fitted "
                  "(default experiments_data/parameter_sets/measured.toml)");
  sub->add_option("--optimizer", a->optimizer, "ceres (least squares, covariance) | bobyqa (NLopt, bounded) | global (NLopt DIRECT + BOBYQA)");
  sub->add_option("--bootstrap", a->bootstrap, "bootstrap resamples for a percentile interval (0: none)");
  sub->add_option("--seed", a->seed, "bootstrap seed");
  sub->add_option("--surrogate", a->surrogate,
                  "automatic (= rows, the default) | rows (per-row local surrogates from DEM runs, DEM checks at the optimum) | "
                  "direct (every residual and difference quotient a DEM run)");
  sub->add_option("--rel-step", a->rel_step, "finite-difference step relative to the coefficient (0: test default)");
  sub->add_option("--slide-threshold-m", a->slide_threshold_m,
                  "inclined plane: onset when the body has slipped this far on the plate (m, default 0.5e-3); set it to how the lab detects motion");
  sub->add_flag("--air", a->air, "ambient air drag and buoyancy in the virtual tests");
  sub->add_option("--loss", a->loss,
                  "squared (least squares) | huber | cauchy (Ceres robust losses on the relative residuals, scale "
                  "from the residuals' MAD unless --loss-scale)");
  sub->add_option("--loss-scale", a->loss_scale, "scale a of the robust loss in relative-residual units (0: automatic)");
  sub->add_option("--outlier-threshold", a->outlier_threshold,
                  "report rows whose |residual| / (1.4826 MAD) exceeds this (default 3.5)");
  sub->add_option("--out", a->out, "write the fitted parameter set (TOML, with [std]) here");
  sub->add_option("--checkpoint", a->checkpoint,
                  "bootstrap: write every finished refit to this JSON file, so that a killed or interrupted "
                  "bootstrap can be resumed");
  sub->add_flag("--resume", a->resume,
                "bootstrap: reuse the refits in --checkpoint (same data, set, options and thread count: the "
                "interval is then the uninterrupted run's) and do the rest");
}

// The bootstrap checkpoint (--checkpoint): the fit it belongs to and its
// finished refits, rewritten atomically after each refit.
constexpr const char* kBootstrapCheckpointFormat = "demcal-fit-bootstrap-checkpoint-1";

class BootstrapCheckpoint {
 public:
  BootstrapCheckpoint(const FitArgs& a, const std::string& base_path)
      : path_(a.checkpoint),
        header_({{"format", kBootstrapCheckpointFormat},
                  {"test", a.test},
                  {"data", a.data},
                  {"params", base_path},
                  {"seed", a.seed},
                  {"bootstrap_samples", a.bootstrap},
                  {"optimizer", a.optimizer},
                  {"loss", a.loss},
                  {"surrogate", a.surrogate}}) {}

  // The refits of the earlier run, checked against this run's fit.
  std::vector<std::vector<double>> Restore(const std::vector<double>& fit_x) {
    const std::optional<std::string> text = calib::ReadWholeFile(path_);
    if (!text) throw InputError::File(path_, 0, "no bootstrap checkpoint to resume from (run once without --resume)");
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(*text);
      (void)j.at("fit_x").get<std::vector<double>>();
      (void)j.at("refits").get<std::vector<std::vector<double>>>();
    } catch (const std::exception& e) {
      throw InputError::File(path_, 0, std::string("cannot resume from this bootstrap checkpoint: ") + e.what());
    }
    for (const auto& [key, value] : header_.items())
      if (!j.contains(key) || j[key] != value)
        throw InputError::Key(path_, 0, key, j.contains(key) ? j[key].dump() : "(missing)",
                              "must be " + value.dump() + " to resume this fit");
    const std::vector<double> x = j.at("fit_x").get<std::vector<double>>();
    if (x != fit_x)
      throw InputError::Key(path_, 0, "fit_x", nlohmann::json(x).dump(),
                            "differs from this run's fit " + nlohmann::json(fit_x).dump() +
                                ": resume needs the same data, parameter set, options and OMP thread count");
    refits_ = j.at("refits").get<std::vector<std::vector<double>>>();
    fit_x_ = fit_x;
    std::fprintf(stderr, "demcal fit: resuming the bootstrap from %s: %zu of %d refits done\n", path_.c_str(),
                 refits_.size(), header_["bootstrap_samples"].get<int>());
    return refits_;
  }

  void Record(const std::vector<double>& fit_x, int refit, const std::vector<double>& x) {
    if (fit_x_ != fit_x) fit_x_ = fit_x, refits_.clear();
    if (static_cast<std::size_t>(refit) != refits_.size()) return;  // only in order
    refits_.push_back(x);
    nlohmann::json j = header_;
    j["fit_x"] = fit_x_;
    j["refits"] = refits_;
    dem::WriteFileAtomically(path_, j.dump() + "\n");
  }

 private:
  std::string path_;
  nlohmann::json header_;
  std::vector<double> fit_x_;
  std::vector<std::vector<double>> refits_;
};

calib::FitOptions MakeFitOptions(const FitArgs& a) {
  using namespace demcal::calib;
  if (a.bootstrap < 0) throw InputError::Key("", 0, "bootstrap", std::to_string(a.bootstrap), "must be >= 0");
  FitOptions o;
  o.solver.optimizer = ParseOptimizer(a.optimizer);
  o.solver.bootstrap_samples = a.bootstrap;
  o.solver.bootstrap_seed = a.seed;
  o.solver.relative_step = a.rel_step;
  o.virtual_options.air = a.air;
  o.virtual_options.slide_threshold_m = a.slide_threshold_m;
  o.solver.loss = ParseLoss(a.loss);
  o.solver.loss_scale = a.loss_scale;
  if (!(a.loss_scale >= 0))
    throw InputError::Key("", 0, "loss-scale", FormatNumberForMessage(a.loss_scale), "must be >= 0");
  if (!(a.outlier_threshold > 0))
    throw InputError::Key("", 0, "outlier-threshold", FormatNumberForMessage(a.outlier_threshold), "must be > 0");
  o.outlier_threshold = a.outlier_threshold;
  o.surrogate = ParseFitSurrogate(a.surrogate);
  std::string err;
  if (!o.IsValid(&err)) throw InputError::Key("", 0, "fit", "", err);
  return o;
}

// The fitted coefficients (human lines) and their JSON blocks.
struct CoefficientJson {
  nlohmann::json params = nlohmann::json::object(), std = nlohmann::json::object(), ci = nlohmann::json::object(),
                 closed = nlohmann::json::object(), boot = nlohmann::json::object();
};

CoefficientJson ReportCoefficients(const calib::FitResult& r) {
  CoefficientJson out;
  for (const auto& c : r.coefficients) {
    const std::string p(calib::ToString(c.pair));
    out.params[p][c.coefficient] = c.value;
    out.std[p][c.coefficient] = JsonNumber(c.std_error);
    out.ci[p][c.coefficient] = {JsonNumber(c.ci_low), JsonNumber(c.ci_high)};
    out.closed[p][c.coefficient] = {{"value", c.closed_form},
                                    {"difference", c.difference},
                                    {"relative_difference", c.relative_difference}};
    if (c.has_bootstrap) out.boot[p][c.coefficient] = {JsonNumber(c.bootstrap_low), JsonNumber(c.bootstrap_high)};
    std::fprintf(stderr, "  %s.%s = %.6g +- %.2g (95 %% CI [%.6g, %.6g]; %zu rows)", p.c_str(), c.coefficient.c_str(),
                 c.value, c.std_error, c.ci_low, c.ci_high, c.rows);
    if (c.has_bootstrap) std::fprintf(stderr, "; bootstrap 95 %% [%.6g, %.6g]", c.bootstrap_low, c.bootstrap_high);
    std::fprintf(stderr, "\n    closed form %.6g: simulation-based value differs by %+.4g (%+.2f %%)\n", c.closed_form,
                 c.difference, 100.0 * c.relative_difference);
  }
  return out;
}

nlohmann::json RowJson(const calib::Dataset& d, const calib::FitResult& r, std::size_t i) {
  nlohmann::json j = {{"row", i + 1},
                      {"line", calib::RowSourceLine(d, i)},
                      {"pair", std::string(calib::ToString(calib::RowPair(d, i)))},
                      {"measured", r.measured[i]},
                      {"predicted", JsonNumber(r.predicted[i])},
                      {"residual", JsonNumber(r.residual[i])},
                      {"standardized_residual", JsonNumber(r.standardized_residual[i])}};
  if (d.test == calib::BenchTest::kFreeFall && d.bounce_train) {
    j["bounce"] = d.free_fall[i].bounce;
    j["trial"] = d.free_fall[i].trial.value_or(0);
  }
  return j;
}

// Every row, and the flagged ones (printed with their file line).
void ReportRows(const calib::Dataset& d, const calib::FitResult& r, nlohmann::json* rows, nlohmann::json* outliers) {
  *rows = nlohmann::json::array();
  *outliers = nlohmann::json::array();
  for (std::size_t i = 0; i < r.measured.size(); ++i) rows->push_back(RowJson(d, r, i));
  std::fprintf(stderr, "  outliers (|residual| > %.3g x robust scale %.3g): %zu\n", r.outlier_threshold, r.robust_scale,
               r.outliers.size());
  for (const auto& ol : r.outliers) {
    outliers->push_back(RowJson(d, r, ol.row));
    std::fprintf(stderr, "    %s:%zu: measured %.6g, predicted %.6g, standardized residual %+.2f\n", d.csv_path.c_str(),
                 ol.source_line, ol.measured, ol.predicted, ol.standardized);
  }
}

nlohmann::json FitJson(const FitArgs& a, const std::string& base_path, const calib::Dataset& d,
                       const calib::FitOptions& o, const calib::FitResult& r) {
  const CoefficientJson c = ReportCoefficients(r);
  nlohmann::json rows, outliers;
  const std::string unit(d.Unit());
  std::fprintf(stderr, "  rmse %.4g %s (relative %.2f %%), loss %s\n", r.rmse, unit.c_str(), 100.0 * r.relative_rmse,
               std::string(calib::ToString(r.loss)).c_str());
  ReportRows(d, r, &rows, &outliers);
  const nlohmann::json surrogate = {
      {"mode", std::string(calib::ToString(o.surrogate))},
      {"used", r.surrogate_used},
      {"rounds", r.surrogate_rounds},
      {"check_simulations", r.surrogate_check_simulations},
      {"check_max_relative_difference",
       r.surrogate_used ? JsonNumber(r.surrogate_check_max_relative_difference) : nlohmann::json(nullptr)}};
  const nlohmann::json bootstrap = {
      {"requested", r.bootstrap_requested},
      {"done", r.bootstrap_done},
      {"interrupted_by_signal", r.bootstrap_interrupted ? nlohmann::json(dem::StopSignal()) : nlohmann::json(nullptr)}};
  return {{"test", std::string(calib::ToString(d.test))},
          {"model", r.model},
          {"optimizer", std::string(calib::ToString(o.solver.optimizer))},
          {"base_params", base_path},
          {"params", c.params},
          {"std", c.std},
          {"ci95", c.ci},
          {"bootstrap_ci95", c.boot},
          {"closed_form", c.closed},
          {"rmse", JsonNumber(r.rmse)},
          {"unit", unit},
          {"loss", {{"name", std::string(calib::ToString(r.loss))}, {"scale", JsonNumber(r.loss_scale)}}},
          {"robust_scale", JsonNumber(r.robust_scale)},
          {"outlier_threshold", r.outlier_threshold},
          {"outliers", outliers},
          {"defaulted", d.defaulted},
          {"relative_rmse", JsonNumber(r.relative_rmse)},
          {"n", r.n},
          {"simulations", r.evaluations},
          {"failed_simulations", r.failed_evaluations},
          {"termination", r.termination},
          {"surrogate", surrogate},
          {"rows", rows},
          {"bootstrap", bootstrap}};
}

void WriteFittedSet(const std::string& path, const calib::FitResult& r) {
  try {
    dem::WriteFileAtomically(path, calib::ToToml(r.fitted));
  } catch (const std::runtime_error& e) {
    throw InputError::File(path, 0, std::string("cannot write the fitted parameter set: ") + e.what());
  }
  std::fprintf(stderr, "  wrote the fitted set to %s\n", path.c_str());
}

int RunFit(const Common& common, const FitArgs& a) {
  using namespace demcal::calib;
  const BenchTest test = ParseBenchTest(a.test);
  FitOptions o = MakeFitOptions(a);  // bad options are reported before the files are read
  if (a.resume && a.checkpoint.empty())
    throw InputError::Key("", 0, "resume", "", "needs --checkpoint FILE (the bootstrap checkpoint to resume from)");
  if (!a.checkpoint.empty() && a.bootstrap <= 0)
    throw InputError::Key("", 0, "checkpoint", a.checkpoint, "needs --bootstrap N > 0 (it checkpoints the bootstrap)");
  const std::string base_path = a.params.empty() ? DefaultBaseParameterSetPath() : a.params;
  const ParameterSet base = LoadParameterSet(base_path);
  const Dataset d = LoadDataset(test, a.data);
  for (const auto& s : d.defaulted) std::fprintf(stderr, "demcal fit: defaulted %s\n", s.c_str());
  // SIGINT/SIGTERM: the fit stops simulating at once. Cut short in the
  // fit itself, nothing is written (no half-fitted set); cut short in
  // the bootstrap, the fit is written with the interval of the refits
  // done so far. Both exit 128 + signal.
  std::shared_ptr<BootstrapCheckpoint> checkpoint;
  if (!a.checkpoint.empty()) {
    checkpoint = std::make_shared<BootstrapCheckpoint>(a, base_path);
    auto fit_x = std::make_shared<std::vector<double>>();
    if (a.resume)
      o.solver.bootstrap_restore = [checkpoint, fit_x](const std::vector<double>& x) {
        *fit_x = x;
        return checkpoint->Restore(x);
      };
    else
      o.solver.bootstrap_restore = [fit_x](const std::vector<double>& x) {
        *fit_x = x;
        return std::vector<std::vector<double>>{};
      };
    o.solver.bootstrap_record = [checkpoint, fit_x](int b, const std::vector<double>& x) {
      checkpoint->Record(*fit_x, b, x);
    };
  }
  InstallStopHandlers();
  const FitResult r = FitDataset(d, base, o);
  if (r.interrupted) {
    std::fprintf(stderr,
                 "demcal fit: interrupted by signal %d during the fit after %ld simulations: nothing written "
                 "(rerun to fit)\n",
                 dem::StopSignal(), r.evaluations);
    EmitJson(common, {{"test", std::string(ToString(test))}, {"complete", false},
                      {"interrupted_by_signal", dem::StopSignal()}, {"simulations", r.evaluations}});
    return InterruptedExitCode();
  }
  std::fprintf(stderr, "demcal fit: %s, %s, model %s, base '%s' (%s), %d rows, %ld simulations (%ld failed), %.1f s\n",
               std::string(ToString(test)).c_str(), std::string(ToString(o.solver.optimizer)).c_str(),
               r.model.c_str(), base.name.c_str(), base_path.c_str(), r.n, r.evaluations, r.failed_evaluations,
               r.wall_time_s);
  std::fprintf(stderr, "  %s\n", r.termination.c_str());
  const nlohmann::json j = FitJson(a, base_path, d, o, r);
  if (!a.out.empty()) WriteFittedSet(a.out, r);
  EmitJson(common, j);
  if (r.bootstrap_interrupted) {
    std::fprintf(stderr,
                 "demcal fit: bootstrap interrupted by signal %d after %d of %d refits; the fit is complete and "
                 "written, its bootstrap interval rests on the %d refits%s\n",
                 dem::StopSignal(), r.bootstrap_done, r.bootstrap_requested, r.bootstrap_done,
                 r.bootstrap_done < 2 ? " (fewer than 2: no bootstrap interval)" : "");
    return InterruptedExitCode();
  }
  return 0;
}
}  // namespace

void RegisterFit(CLI::App& app, Common& common, Runner& runner) {
  auto a = std::make_shared<FitArgs>();
  CLI::App* sub = app.add_subcommand("fit", "fit contact coefficients to bench data with the DEM virtual tests");
  AddFitOptions(sub, a.get());
  sub->callback([&runner, &common, a] { runner = [&common, a] { return RunFit(common, *a); }; });
}

}  // namespace demcal::app
