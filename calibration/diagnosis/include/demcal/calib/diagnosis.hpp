// Discrepancy diagnosis (`demcal diagnose`, design.md section 6): fit the
// baseline bench-test model, show what it gets wrong (residual structure),
// name the cause from the mechanism catalog (mechanisms.hpp) by extending the
// simulation with each mechanism, refitting and comparing by BIC and by
// cross-validated held-out error, and measure the gain. docs/diagnosis.md
// has the statistics and the decision rule.
//
// Residuals are relative: r_i = (pred_i - meas_i) / s_i with the fixed scale
// s_i of fit.hpp (closed-form model value at the pair's closed-form
// estimate), so multiplicative bench noise gives homoscedastic r_i. Gaussian
// log-likelihood with estimated sigma: BIC = n ln(SSR/n) + k ln n, k = the
// fitted coefficients (one per pair present) + the mechanisms' free
// parameters.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/fit.hpp"
#include "demcal/calib/mechanisms.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {

// Prediction of a row by the model "baseline + mechanisms" at the trial set
// (the fitted coefficient in it) and the mechanisms' parameter values. May
// throw (a failed point).
using ExtendedPredictor = std::function<double(const Dataset&, std::size_t row, const ParameterSet& trial,
                                               const std::vector<std::string>& mechanisms,
                                               const std::map<std::string, double>& mechanism_parameters)>;

// Full DEM: ApplyMechanisms then SimulateRow.
ExtendedPredictor DemExtendedPredictor(const VirtualTestOptions& options = {});

// ---- smooth surrogate built from DEM runs (per row, cached) ----
//
// For every row and every "DEM variant" (the mechanisms that change the
// simulation itself: air_drag, velocity_dependent_restitution and their
// pair), the virtual test at `coefficient_nodes` (relative to the pair's
// centre) of the row's pair coefficient, interpolated by a natural cubic
// spline of a smooth reduced observable (free fall h / (e^2 H); inclined
// plane angle - atan(mu_s); launch ramp d mu_r / h), extrapolated linearly up
// to half the table's width beyond it (further: VirtualTestError).
// Mechanisms of the test set-up are applied on top of a table exactly as the
// virtual test applies them: load_dependent_friction (the table at
// mu_0 (F_n/F_ref)^-n), tilt_rate_lag (+ rate x tau). The launch-ramp
// mechanisms viscous_rolling_resistance and ramp_transition_loss act on the
// roll on the plate: the surrogate scales the table's distance d by the
// flat-roll energy balance (model A+B deceleration 5/7 g (mu_r + mu_v v)
// from the speed v0 with d = 7 v0^2 / (10 g mu_r); the joint loss scales the
// kinetic energy and so d), each corrected per row by one DEM run at the
// table's centre (joint loss k = 0.5; mu_v = 0.004 s/m): the surrogate's
// change is scaled to match the DEM's there (linear in the energy loss and in
// the viscous shortening).
struct DiagnosisSurrogateOptions {
  std::map<Pair, double> centres;         // coefficient centre per pair (missing: the base set's value)
  std::vector<double> coefficient_nodes;  // relative nodes (empty: the test's default)
  std::vector<std::vector<std::string>> variants;  // DEM variants to build (empty: all the test needs)
  VirtualTestOptions virtual_options;
  // false: every variant's tables at construction. true: the baseline's at
  // construction, each other variant's when a model first needs it
  // (Prepare, or the first prediction); the same DEM runs, so the same
  // tables, but a variant no fitted model uses costs nothing (free fall: the
  // air_drag + Kuwabara-Kono pair, fitted only when a single improves on the
  // baseline). `demcal diagnose` sets it.
  bool lazy_variants = false;
};
class DiagnosisSurrogate {
 public:
  // Runs the DEM tables (rows in parallel). Throws VirtualTestError when a
  // table point fails.
  DiagnosisSurrogate(const Dataset& design, const ParameterSet& base, const DiagnosisSurrogateOptions& options);
  ExtendedPredictor Predictor() const;
  // Builds the tables a model with these mechanisms needs if they are not yet
  // (lazy surrogate; with all threads: call it outside parallel regions, as
  // DiagnoseOptions::prepare_model does). Throws VirtualTestError when a table
  // point fails. A prediction of an unprepared variant builds it too, on the
  // calling thread.
  void Prepare(const std::vector<std::string>& mechanisms) const;
  int simulations() const;      // DEM runs spent (so far, for a lazy surrogate)
  double build_time_s() const;
  // Default relative nodes per test.
  static std::vector<double> DefaultNodes(BenchTest test);
  struct Impl;

 private:
  std::shared_ptr<const Impl> impl_;
};

// Where `demcal diagnose` starts (docs/diagnosis.md, "Where the fits
// start"): per pair of `data`, the surrogate's table centre and the fits'
// start is the closed-form estimate corrected by the baseline's known bias
// (free fall: none; inclined plane: / 1.026, the onset criterion's lag;
// launch ramp: / 1.35, the roll's h/d; docs/calibration.md), on the CLI's
// relative nodes (free fall 0.88-1.12, inclined plane 0.8-1.2, launch ramp
// 0.55-1.6). Free fall: when the top node of a centre would exceed a
// restitution of 0.999, all centres are lowered by one factor (the fits'
// start is not). Sets `options->centres`, `options->coefficient_nodes` and
// the fitted coefficient of every pair in `base`. The CLI and the seed tests
// (DiagnosisSlow.*) call it, so the tests start where the CLI starts.
void CentreAtClosedFormEstimate(const Dataset& data, ParameterSet* base, DiagnosisSurrogateOptions* options);

// ---- statistics ----

struct TrendTest {
  std::string covariate;    // drop_height_m, added_mass_kg, tilt_rate_deg_per_s, ramp_angle_deg, release_height_m, trial
  double f = 0;             // F of the quadratic regression of r on the covariate (2 and n-3 dof)
  double p_value = 1;
  double slope = 0;         // linear slope of r on the covariate (per unit of the covariate)
  double spearman = 0;      // rank correlation of r with the covariate
  bool significant = false; // p < alpha / (number of covariates) (Bonferroni)
};
struct LackOfFitTest {
  std::string grouping;     // "replicates" (equal settings) or "near_replicates" (consecutive rows in covariate order)
  int groups = 0, pure_error_dof = 0, lack_of_fit_dof = 0;
  double f = 0, p_value = 1;
  bool applicable = false, significant = false;
};
struct ResidualStructure {
  std::vector<TrendTest> trends;
  LackOfFitTest lack_of_fit;
  bool structured = false;  // any trend significant or the lack-of-fit test significant
  bool StructuredExcept(const std::string& covariate) const;  // structure other than that covariate's trend
};
// Covariates of a test's rows (trial only when the dataset has a trial column).
std::vector<std::string> Covariates(const Dataset& dataset);
double CovariateValue(const Dataset& dataset, std::size_t row, const std::string& covariate);
ResidualStructure TestResidualStructure(const Dataset& dataset, const std::vector<double>& relative_residual,
                                        int fitted_parameters, double alpha);
// P(F > f) for F(d1, d2); P(|T| > t) for Student t(dof).
double FDistributionSurvival(double f, double d1, double d2);
double StudentTTwoSidedP(double t, double dof);

// ---- fits of a model ----

struct ModelFit {
  std::vector<std::string> mechanisms;           // empty: baseline
  std::string model;                             // "linear+A" or "linear+A+air_drag" ...
  std::map<Pair, double> coefficient;            // fitted coefficient per pair
  std::map<Pair, double> coefficient_std;
  std::map<std::string, double> parameters;      // fitted mechanism parameters
  std::map<std::string, double> parameter_std;
  std::vector<double> predicted, residual, relative_residual;  // per row (residual = predicted - measured)
  double ssr = 0;           // of the relative residuals
  double rmse = 0;          // observable unit
  double relative_rmse = 0;
  double bic = 0;
  int k = 0, n = 0;
  double heldout_rmse = 0;           // k-fold CV, observable unit
  double heldout_relative_rmse = 0;
  ResidualStructure structure;
  // Mechanism parameters fitted at a bound of their physical range
  // (MechanismParameter lower/upper; within 1e-3 of the range): "name=bound".
  std::vector<std::string> pinned;
  bool ok = false;
  std::string termination;
  // Cross-validation detail: the held-out prediction of each row (NaN where
  // it failed) and each fold's refitted coefficients and parameters (fold of
  // row i = i mod folds), so that a held-out row can be re-simulated.
  std::vector<double> heldout_predicted;
  std::vector<std::map<Pair, double>> fold_coefficient;
  std::vector<std::map<std::string, double>> fold_parameters;
};

struct DiagnoseOptions {
  double alpha = 0.01;           // family-wise level of the residual-structure tests (Bonferroni over covariates)
  double decisive_delta_bic = -10;  // Kass & Raftery "very strong"
  double ambiguity_bic = 6;      // a rival within this many BIC units: ambiguous
  double parsimony_bic = 2;      // a rival with fewer free parameters within this: preferred
  int folds = 5;                 // CV folds, fold of row i = i mod folds
  int max_mechanisms = 2;
  // An extension that lowers the BIC decisively and removes most of the
  // baseline's held-out error, held-out relative RMSE ratio <= this (1/sqrt 2:
  // more than half of the held-out mean square error), is named as the cause
  // even when structure remains (design.md 6a); the rest goes to findings.
  double most_heldout_ratio = 0.70710678118654752;
  // Full-DEM check of a named cause inside the decision (docs/diagnosis.md,
  // "DEM check of the named cause"). When set (demcal diagnose sets it to
  // DemExtendedPredictor), the named model and the baseline are re-simulated
  // with it on the held-out rows that carry most of the surrogate's held-out
  // gain (at most dem_verify_rows rows, each with its own fold's refitted
  // values); the cause is named only when the DEM confirms at least
  // dem_verify_min_gain_fraction of the surrogate's held-out gain on those
  // rows. Otherwise the gain is the surrogate's structure, not the data's:
  // no cause is named and a "surrogate_structure" finding says so.
  ExtendedPredictor dem_verifier;
  int dem_verify_rows = 16;
  // (demcal diagnose sets dem_verifier by default where DemCheckByDefault(test).)
  double dem_verify_min_gain_fraction = 0.5;
  // Called with a model's mechanisms before it is fitted (outside parallel
  // regions); `demcal diagnose` passes DiagnosisSurrogate::Prepare of a lazy
  // surrogate. Empty: nothing is called.
  std::function<void(const std::vector<std::string>&)> prepare_model;
  LeastSquaresOptions solver{.optimizer = Optimizer::kCeres, .relative_step = 1e-3, .max_iterations = 30,
                             .threads = 1, .compute_uncertainty = true};

  bool IsValid(std::string* error) const;
};

// Whether `demcal diagnose` checks a named cause with the full DEM by
// default: on the drop and the incline, yes; on the launch ramp, no. The
// ramp's DEM distance on the V-groove jumps by 2-4 % between coefficient
// values 0.2 % apart (measured, docs/calibration.md), as much as the gains
// the check would confirm: in the acceptance test (10 seeds, drawn designs)
// the check rejected 8 of 9 true viscous-rolling and 6 of 10 true
// joint-loss causes that the surrogate had named. `--dem-verify-rows N`
// turns it on for the ramp.
bool DemCheckByDefault(BenchTest test);

ModelFit FitModel(const Dataset& dataset, const ParameterSet& base, const std::vector<std::string>& mechanisms,
                  const ExtendedPredictor& predictor, const DiagnoseOptions& options,
                  const ModelFit* start = nullptr);

struct Candidate {
  std::string mechanism;    // one ID, or "a+b" for a combination tried on top of the best
  double delta_bic = 0;     // against the baseline
  double heldout_rmse = 0;
  double rmse = 0;
  bool removes_structure = false;
  ModelFit fit;
};

// One item of Diagnosis::finding_details (JSON "findings").
struct Finding {
  std::string kind;       // remaining_structure | pinned_at_bound | trial_drift | partial_extension | defaults |
                          // surrogate_structure
  std::string covariate;  // the covariate of a trend (empty otherwise)
  double size = 0;        // trend: linear slope of the relative residual per unit covariate; pinned: the bound;
                          // surrogate_structure: the fraction of the surrogate's gain the DEM confirmed
  double size_relative = 0;  // trend: slope x covariate range (relative residual change over the data); else 0
  double p_value = 1;
  std::string mechanism;  // the mechanism concerned (pinned, partial)
  std::string text;       // one sentence with the next step
};

// The full-DEM check of the named model (DiagnoseOptions::dem_verifier).
struct DemVerification {
  std::string mechanism;           // the model checked ("a" or "a+b")
  std::vector<std::size_t> rows;   // 0-based rows re-simulated (held out in their fold)
  int dem_runs = 0, failed_runs = 0;
  // Sums over `rows` of (baseline - extended) held-out squared relative error:
  // on the surrogate and with the full DEM.
  double surrogate_gain = 0, dem_gain = 0;
  // Held-out relative RMSE ratio (extended / baseline) over `rows`.
  double surrogate_ratio = 0, dem_ratio = 0;
  double min_gain_fraction = 0.5;
  bool confirmed = false;          // dem_gain >= min_gain_fraction x surrogate_gain (and > 0)
};

struct Diagnosis {
  BenchTest test = BenchTest::kFreeFall;
  ModelFit baseline;
  bool discrepancy_detected = false;
  std::string cause = "none";           // ID, "a+b", "none", "unexplained"
  std::vector<std::string> causes;      // the IDs named (empty for none/unexplained)
  std::optional<ModelFit> extended;     // the model of the named cause(s)
  std::vector<Candidate> candidates;    // singles, then combinations tried
  std::vector<std::string> ambiguous_with;
  std::string next_experiment;
  std::vector<std::string> findings;    // e.g. the trial-order drift (the texts of finding_details)
  std::vector<Finding> finding_details;
  std::string reason;                   // one sentence: why this cause
  std::optional<DemVerification> dem_verification;  // when a cause passed the surrogate's rule and a verifier was given
};

// Throws InputError when the dataset has no measured column or too few rows.
Diagnosis Diagnose(const Dataset& dataset, const ParameterSet& base, const ExtendedPredictor& predictor,
                   const DiagnoseOptions& options = {});

// JSON text of the design.md contract (plus extra keys), indent 2.
std::string DiagnosisToJson(const Diagnosis& d, const Dataset& dataset);
// Residual table: row, pair, covariates, measured, baseline and extended
// predictions and relative residuals. Returns the CSV text.
std::string ResidualCsv(const Diagnosis& d, const Dataset& dataset);

}  // namespace demcal::calib
