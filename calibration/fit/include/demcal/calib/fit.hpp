// Fitting contact coefficients to bench-test data with the virtual tests.
//
// Per test, the free coefficient is the one the test measures, one per pair
// present in the data (pp and pw are fitted jointly as two parameters; each
// row depends only on its own pair's coefficient):
//   free_fall -> restitution, inclined_plane -> static_friction,
//   launch_ramp -> rolling_friction.
// Residual of row i: r_i = (predicted_i - measured_i) / s_i with the fixed
// scale s_i = the closed-form model's value for the row at the pair's
// closed-form estimate (e^2 H, atan(mu_s), h / mu_r): relative residuals
// (the bench noise is proportional to the observable) with weights that do
// not depend on the noisy measurement, so no O(noise^2) bias; predicted_i from the
// DEM simulation of the row (or from a surrogate built from DEM runs).
//
// Optimizers (--optimizer):
//   ceres  - Levenberg-Marquardt (Ceres), Jacobian by central differences
//            with a relative step (default 1e-3: large enough that the
//            step-quantised observables, e.g. slide angle quantised by
//            dt x tilt rate, change by many quanta); covariance from
//            ceres::Covariance, scaled by s^2 = SSR / (n - p).
//   bobyqa - NLopt LN_BOBYQA, bounded derivative-free, per independent
//            group of parameters; covariance s^2 (J^T J)^-1 with J by central
//            differences at the optimum (Gauss-Newton).
//   global - NLopt GN_DIRECT_L over the bounds, then LN_BOBYQA polish;
//            covariance as bobyqa.
// 95 % interval: value +- t_{0.975, n-p} x std. Bootstrap on request: rows
// resampled with replacement, refitted from the optimum, percentile interval.
// A simulation that fails at a trial point (VirtualTestError, SetupError) is
// an infinite residual for Ceres (the step is rejected) and a penalty of 1e6
// per row for NLopt; it never ends the fit.
#pragma once
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {

enum class Optimizer { kCeres, kBobyqa, kGlobal };

// Loss on the (relative) residuals (--loss). squared: least squares. huber,
// cauchy: Ceres HuberLoss / CauchyLoss (rho(s) = 2 a sqrt(s) - a^2 beyond a^2,
// a^2 log(1 + s / a^2)), applied after a least-squares pass whose residuals
// give the robust scale sigma = 1.4826 MAD; the loss's a = 1.345 sigma
// (Huber) or 2.385 sigma (Cauchy), the 95 %-efficiency constants of Holland &
// Welsch (Commun. Stat. A6 (1977) 813), unless loss_scale > 0 gives a.
enum class Loss { kSquared, kHuber, kCauchy };
std::string_view ToString(Loss l);
// Throws InputError (key 'loss', the value, valid names).
Loss ParseLoss(std::string_view text);
std::string_view ToString(Optimizer o);
// Throws InputError (key 'optimizer', the value, valid names).
Optimizer ParseOptimizer(std::string_view text);

// ---- generic row-wise least squares (the engine) ----

struct FitParameter {
  std::string name;
  double initial = 0, lower = 0, upper = 0;
};

struct LeastSquaresProblem {
  std::vector<FitParameter> parameters;
  std::vector<double> measured;                  // one per row; > 0 for relative residuals
  std::vector<std::vector<int>> row_parameters;  // indices of the parameters each row depends on
  // Prediction of row i at the full parameter vector x. May throw: the point
  // then counts as failed for that row.
  std::function<double(std::size_t row, const std::vector<double>& x)> predict;
  bool relative_residuals = true;
  // Fixed residual scale per row (if non-empty): r = (pred - meas) / scale.
  // Fixed weights keep the estimate unbiased under proportional noise
  // (dividing by the measured value biases it by O(noise^2)).
  std::vector<double> scale;
};

struct LeastSquaresOptions {
  Optimizer optimizer = Optimizer::kCeres;
  // Finite-difference step relative to |x| (floor 1e-3 x rel absolute).
  // FitDataset: 0 = the test's default (DefaultRelativeStep).
  double relative_step = 1e-3;
  double confidence = 0.95;
  int max_iterations = 20;      // Ceres iterations; NLopt: 40 x this evaluations at most
  int threads = 0;              // rows evaluated in parallel; 0 = OpenMP default
  int bootstrap_samples = 0;
  unsigned bootstrap_seed = 1;
  // A resumable bootstrap (demcal fit --checkpoint): `bootstrap_restore`,
  // given the fit's x, returns the refits an earlier, interrupted run of the
  // same fit finished, in order (it may throw when they belong to another
  // fit). They are taken as they are and the resampling stream is advanced
  // past them, so the interval is the one an uninterrupted run gives.
  // `bootstrap_record` is called after every finished refit with its index
  // and x (to write a checkpoint).
  std::function<std::vector<std::vector<double>>(const std::vector<double>& fit_x)> bootstrap_restore;
  std::function<void(int refit, const std::vector<double>& x)> bootstrap_record;
  bool compute_uncertainty = true;
  Loss loss = Loss::kSquared;
  double loss_scale = 0;        // a of the robust loss; 0: from the robust scale (see Loss)
  bool IsValid(std::string* error) const;
};

struct LeastSquaresResult {
  std::vector<double> x, std_error, ci_low, ci_high;
  std::vector<double> bootstrap_low, bootstrap_high;  // empty without bootstrap
  int bootstrap_done = 0;                             // refits that converged
  // A stop request (dem::RequestStop: the app's SIGINT/SIGTERM handler).
  // During the main fit: rows are no longer simulated, the optimiser ends
  // at once and `interrupted` is set: x is NOT a fit and must not be used.
  // During the bootstrap: the refit under way is dropped, the interval
  // comes from the bootstrap_done refits before it (none below 2) and
  // `bootstrap_interrupted` is set.
  bool interrupted = false;
  bool bootstrap_interrupted = false;
  std::vector<double> predicted;                      // at x; NaN where the row failed
  double ssr = 0;                                     // sum of squared residuals at x
  int n = 0, dof = 0;
  double residual_variance = 0;                       // s^2 = ssr / dof (robust loss: sigma_MAD^2)
  // Robust scale of the residuals at x: 1.4826 x median |r - median r| (NaN
  // rows left out); standardized[i] = r_i / robust_scale (NaN where failed).
  double robust_scale = 0;
  std::vector<double> residual, standardized;
  double loss_scale = 0;                              // a used by a robust loss (0: squared)
  long evaluations = 0, failed_evaluations = 0;       // row simulations
  std::string termination;
};

// 1.4826 x the median absolute deviation from the median (finite values only).
double RobustScale(const std::vector<double>& values);

LeastSquaresResult SolveLeastSquares(const LeastSquaresProblem& problem, const LeastSquaresOptions& options);

// Two-sided Student t quantile: t with P(T <= t) = p, dof degrees of freedom.
double StudentTQuantile(double p, int dof);

// ---- fitting a bench dataset ----

// Predicts a row of the dataset with a trial parameter set.
using RowPredictor = std::function<double(const Dataset&, std::size_t row, const ParameterSet& trial)>;

struct FitOptions {
  LeastSquaresOptions solver{.relative_step = 0};  // 0: DefaultRelativeStep(test)
  std::map<Pair, double> start;                    // starting values; missing: the closed-form estimate
  VirtualTestOptions virtual_options;
  // Rows whose standardized residual |r_i / sigma_MAD| exceeds this are
  // reported as outliers (FitResult::outliers). 3.5: a Gaussian row passes
  // with probability 1 - 4.7e-4 (about 1 false flag in 2000 rows).
  double outlier_threshold = 3.5;
  // How the optimizer sees the simulation (ignored when FitDataset is given a
  // predictor):
  //  direct: every residual and central difference is a DEM run;
  //  rows: per-row local surrogates built from DEM runs (each row's virtual
  //    test at its pair's coefficient c (1 - h), c, c (1 + h), h the relative
  //    step, interpolated quadratically in log(coefficient), log(observable),
  //    linear in the logs beyond the three points; h = max(relative step,
  //    0.03), 0.1 on the launch ramp; a pair whose rows' slopes scatter by
  //    more than 10 % is pooled: its median slope, each row's level the mean
  //    of its DEM runs), a new table when the surrogate optimum is more than 2h from the
  //    table's centre, then
  //    full DEM runs of every row at the optimum that anchor each row's
  //    surrogate there, until the optimum moves by <= 0.25 standard errors
  //    (the reported predictions, residuals and outliers are the DEM values
  //    at the last check); a row whose value jumps inside its table gets its
  //    pair's median slope; any failed table run: the direct path;
  //  automatic (default): rows. Measured on the shipped synthetic data (100
  //    rows, CPU seconds on the shared 2-core machine): free fall 61 -> 17 s,
  //    inclined plane 117 -> 25 s, the same coefficients to 5-6 digits; the
  //    launch ramp, whose distance jitters and for some rows jumps as the
  //    coefficient moves, needs no wide difference steps on the surrogate.
  enum class Surrogate { kAutomatic, kDirect, kRows };
  Surrogate surrogate = Surrogate::kAutomatic;
  int surrogate_max_rounds = 6;
  bool IsValid(std::string* error) const;
};

std::string_view ToString(FitOptions::Surrogate s);
FitOptions::Surrogate ParseFitSurrogate(std::string_view text);  // automatic | direct | rows; throws InputError

// A row the fit flags: its standardized residual is beyond the threshold.
struct OutlierRow {
  std::size_t row = 0;          // 0-based row of the dataset
  std::size_t source_line = 0;  // line in the CSV
  double measured = 0, predicted = 0, residual = 0;
  double standardized = 0;      // relative residual / robust scale
};

struct FittedCoefficient {
  Pair pair = Pair::kPp;
  std::string coefficient;     // restitution | static_friction | rolling_friction
  double value = 0, std_error = 0, ci_low = 0, ci_high = 0;
  double bootstrap_low = 0, bootstrap_high = 0;
  bool has_bootstrap = false;
  double closed_form = 0;           // mean of the row estimates sqrt(h/H), tan(theta), h/d
  double difference = 0;            // value - closed_form
  double relative_difference = 0;   // (value - closed_form) / closed_form
  std::size_t rows = 0;
};

struct FitResult {
  BenchTest test = BenchTest::kFreeFall;
  Optimizer optimizer = Optimizer::kCeres;
  std::string model;                     // e.g. "linear+A"
  std::vector<FittedCoefficient> coefficients;
  ParameterSet fitted;                   // the base set with the fitted values and their std
  std::vector<double> measured, predicted, residual;  // per row (residual = predicted - measured)
  std::vector<double> standardized_residual;          // per row: relative residual / robust scale
  double robust_scale = 0;                            // of the relative residuals
  Loss loss = Loss::kSquared;
  double loss_scale = 0;                              // a of the robust loss (relative units)
  double outlier_threshold = 3.5;
  std::vector<OutlierRow> outliers;                   // |standardized| > threshold, by decreasing size
  double rmse = 0;                       // in the observable's unit
  double relative_rmse = 0;              // RMS of residual / measured
  int n = 0;
  long evaluations = 0, failed_evaluations = 0;
  std::string termination;
  double wall_time_s = 0;
  // Stop requests (see LeastSquaresResult): `interrupted` = the fit itself
  // was cut short (nothing in this result is a fit); bootstrap_interrupted =
  // the fit is complete, its bootstrap interval rests on bootstrap_done of
  // bootstrap_requested refits.
  bool interrupted = false;
  bool bootstrap_interrupted = false;
  int bootstrap_requested = 0, bootstrap_done = 0;
  // The row-surrogate path (FitOptions::Surrogate::kRows): rounds of tables,
  // DEM runs in the tables and in the final check (all counted in
  // `evaluations`), and the largest |DEM - surrogate| / DEM over the rows at
  // the optimum before the anchoring (the surrogate's own error there).
  bool surrogate_used = false;
  int surrogate_rounds = 0;
  long surrogate_check_simulations = 0;
  double surrogate_check_max_relative_difference = 0;
  const FittedCoefficient* Find(Pair pair) const;
};

// Default finite-difference step: 1e-3 (free fall, inclined plane: smooth in
// the coefficient); 3e-2 for the launch ramp, whose rolling distance jitters
// by ~1 % as the coefficient moves (the bounces at the ramp-plate joint end on
// different steps; the linear dashpot force enters and leaves a contact in
// one step), so the difference must span many jitters.
double DefaultRelativeStep(BenchTest test);

// Physical bounds used by the fit: restitution [0.05, 1], static friction
// [0.01, 1.5], rolling friction [1e-4, 0.3].
std::pair<double, double> CoefficientBounds(BenchTest test);

// Closed-form estimate per pair (mean of the row estimates). Rows need a measurement.
std::map<Pair, double> ClosedFormEstimates(const Dataset& dataset);

// Fits the dataset's coefficient(s). `base` supplies the contact model,
// stiffness and every coefficient that is not fitted. predictor: empty = the
// DEM virtual test (SimulateRow with options.virtual_options). Throws
// InputError when the dataset has no measured column or no rows.
FitResult FitDataset(const Dataset& dataset, const ParameterSet& base, const FitOptions& options,
                     const RowPredictor& predictor = {});

// A smooth surrogate of the simulation, built from DEM runs: for every row,
// the virtual test at `points` values of its pair's coefficient spread evenly
// over [centre x (1 - half_width_rel), centre x (1 + half_width_rel)]
// (centre: `centres` per pair, else the base set's value), interpolated by a
// natural cubic spline. Outside the table it throws VirtualTestError (a
// failed point). Rows are simulated in parallel.
RowPredictor MakeTabulatedSurrogate(const Dataset& dataset, const ParameterSet& base, int points,
                                    double half_width_rel, const std::map<Pair, double>& centres,
                                    const VirtualTestOptions& options = {});

}  // namespace demcal::calib

namespace demcal::calib {
// experiments_data/parameter_sets/measured.toml next to the reference case
// (DefaultReferenceCasePath()): the base set `demcal fit` uses by default.
std::string DefaultBaseParameterSetPath();
}  // namespace demcal::calib
