#include "demcal/calib/fit.hpp"

#include <ceres/ceres.h>
#include <nlopt.hpp>
#include <omp.h>

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <random>
#include <iomanip>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spline.hpp"
#include "demcal/dem/durable_file.hpp"  // StopRequested
#include "demcal/dem/progress.hpp"

namespace demcal::calib {
namespace {

constexpr double kFailedPenalty = 1e6;  // NLopt: squared residual of a failed row
const double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Counters {
  std::atomic<long> evaluations{0}, failed{0};
  // Off while Ceres computes the covariance: rows that stop evaluating half
  // way through its Jacobian crash it (seen: JacobiSVD on garbage), so a stop
  // request waits for that one Jacobian.
  std::atomic<bool> honour_stop{true};
};

// Residual of one row at x; false when the simulation failed.
bool RowResidual(const LeastSquaresProblem& p, std::size_t row, const std::vector<double>& x, Counters& c,
                 double* r, double* predicted = nullptr) {
  if (c.honour_stop.load() && dem::StopRequested()) return false;  // stop request: no more simulations (the caller marks the result)
  c.evaluations++;
  double pred;
  try {
    pred = p.predict(row, x);
  } catch (const std::exception&) {
    c.failed++;
    return false;
  }
  if (!std::isfinite(pred)) {
    c.failed++;
    return false;
  }
  if (predicted) *predicted = pred;
  const double m = p.measured[row];
  if (!p.scale.empty()) {
    *r = (pred - m) / p.scale[row];
  } else {
    *r = p.relative_residuals ? (pred - m) / m : pred - m;
  }
  return true;
}

// Robust loss rho(s) of a squared residual s (Ceres conventions).
double Rho(double s, Loss loss, double a) {
  switch (loss) {
    case Loss::kHuber: return s <= a * a ? s : 2 * a * std::sqrt(s) - a * a;
    case Loss::kCauchy: return a * a * std::log1p(s / (a * a));
    case Loss::kSquared:
    default: return s;
  }
}

ceres::LossFunction* MakeLoss(Loss loss, double a) {
  switch (loss) {
    case Loss::kHuber: return new ceres::HuberLoss(a);
    case Loss::kCauchy: return new ceres::CauchyLoss(a);
    case Loss::kSquared:
    default: return nullptr;
  }
}

double Step(double x, double rel) { return rel * std::max(std::abs(x), 1e-3); }

// d r_row / d x_k by central differences inside the bounds (one-sided at a
// bound or when one side fails). False when both sides fail.
bool RowDerivative(const LeastSquaresProblem& p, std::size_t row, std::vector<double> x, int k, double rel,
                   double r0, Counters& c, double* deriv) {
  const FitParameter& fp = p.parameters[k];
  const double x0 = x[k], h = Step(x0, rel);
  const double xp = std::min(x0 + h, fp.upper), xm = std::max(x0 - h, fp.lower);
  double rp = 0, rm = 0;
  x[k] = xp;
  const bool okp = xp > x0 && RowResidual(p, row, x, c, &rp);
  x[k] = xm;
  const bool okm = xm < x0 && RowResidual(p, row, x, c, &rm);
  if (okp && okm) {
    *deriv = (rp - rm) / (xp - xm);
  } else if (okp) {
    *deriv = (rp - r0) / (xp - x0);
  } else if (okm) {
    *deriv = (r0 - rm) / (x0 - xm);
  } else {
    return false;
  }
  return true;
}

class RowCost final : public ceres::CostFunction {
 public:
  RowCost(const LeastSquaresProblem& p, std::size_t row, std::vector<double> x_template, double rel, Counters& c)
      : p_(p), row_(row), x_(std::move(x_template)), rel_(rel), c_(c) {
    set_num_residuals(1);
    for (std::size_t k = 0; k < p.row_parameters[row].size(); ++k) mutable_parameter_block_sizes()->push_back(1);
  }
  bool Evaluate(double const* const* params, double* residuals, double** jacobians) const override {
    const auto& idx = p_.row_parameters[row_];
    std::vector<double> x = x_;
    for (std::size_t k = 0; k < idx.size(); ++k) x[idx[k]] = params[k][0];
    double r0;
    if (!RowResidual(p_, row_, x, c_, &r0)) return false;
    residuals[0] = r0;
    if (jacobians) {
      for (std::size_t k = 0; k < idx.size(); ++k) {
        if (!jacobians[k]) continue;
        double d;
        if (!RowDerivative(p_, row_, x, idx[k], rel_, r0, c_, &d)) return false;
        jacobians[k][0] = d;
      }
    }
    return true;
  }

 private:
  const LeastSquaresProblem& p_;
  std::size_t row_;
  std::vector<double> x_;
  double rel_;
  Counters& c_;
};

int Threads(const LeastSquaresOptions& o) { return o.threads > 0 ? o.threads : omp_get_max_threads(); }

// Residuals at x for all rows (parallel); failed rows NaN.
std::vector<double> AllResiduals(const LeastSquaresProblem& p, const std::vector<double>& x, Counters& c, int threads,
                                 std::vector<double>* predicted = nullptr) {
  const std::size_t n = p.measured.size();
  std::vector<double> r(n, kNaN), pr(n, kNaN);
#pragma omp parallel for schedule(dynamic) num_threads(threads)
  for (std::size_t i = 0; i < n; ++i) {
    double ri, pi;
    if (RowResidual(p, i, x, c, &ri, &pi)) {
      r[i] = ri;
      pr[i] = pi;
    }
  }
  if (predicted) *predicted = pr;
  return r;
}

void SolveNlopt(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c, std::vector<double>& x,
                std::string* termination);

// Ceres' problem: one residual block per row that evaluates at the start
// (rows NaN in r_start are left out and counted in *skipped), each
// coefficient bounded.
void AddCeresRows(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c, const std::vector<double>& x,
                  const std::vector<double>& r_start, const std::vector<double*>& blocks, ceres::Problem& problem,
                  int* skipped) {
  for (std::size_t i = 0; i < p.measured.size(); ++i) {
    if (std::isnan(r_start[i])) {
      ++*skipped;
      continue;
    }
    std::vector<double*> b;
    for (int k : p.row_parameters[i]) b.push_back(blocks[k]);
    problem.AddResidualBlock(new RowCost(p, i, x, o.relative_step, c), MakeLoss(o.loss, o.loss_scale), b);
  }
  for (std::size_t k = 0; k < x.size(); ++k) {
    if (!problem.HasParameterBlock(blocks[k])) continue;
    problem.SetParameterLowerBound(blocks[k], 0, p.parameters[k].lower);
    problem.SetParameterUpperBound(blocks[k], 0, p.parameters[k].upper);
  }
}

ceres::Solver::Options CeresSolverOptions(const LeastSquaresOptions& o) {
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = o.max_iterations;
  so.num_threads = Threads(o);
  so.function_tolerance = 1e-8;
  so.parameter_tolerance = 1e-4;
  so.gradient_tolerance = 1e-14;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  return so;
}

// Ceres' unscaled covariance of the coefficients in the problem (NaN for the
// others, and all NaN after a stop request or when Ceres cannot compute it).
void CeresCovariance(const LeastSquaresOptions& o, Counters& c, const std::vector<double*>& blocks,
                     ceres::Problem& problem, Eigen::MatrixXd* cov_unscaled) {
  const std::size_t nx = blocks.size();
  if (dem::StopRequested()) {  // rows no longer evaluate: Ceres' covariance must not see them (the caller stops)
    cov_unscaled->setConstant(nx, nx, kNaN);
    return;
  }
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.num_threads = Threads(o);
  ceres::Covariance cov(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  std::vector<int> used;
  for (std::size_t k = 0; k < nx; ++k)
    if (problem.HasParameterBlock(blocks[k])) used.push_back(static_cast<int>(k));
  for (int a : used)
    for (int b : used)
      if (a <= b) pairs.emplace_back(blocks[a], blocks[b]);
  cov_unscaled->setConstant(nx, nx, kNaN);
  c.honour_stop = false;
  const bool cov_ok = cov.Compute(pairs, &problem);
  c.honour_stop = true;
  if (!cov_ok) return;
  for (int a : used)
    for (int b : used) {
      if (a > b) continue;
      double v;
      cov.GetCovarianceBlock(blocks[a], blocks[b], &v);
      (*cov_unscaled)(a, b) = (*cov_unscaled)(b, a) = v;
    }
}

void SolveCeres(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c, std::vector<double>& x,
                std::string* termination, Eigen::MatrixXd* cov_unscaled) {
  // Ceres needs every residual block to evaluate at the start. If some rows
  // fail there, a bounded derivative-free pre-fit (failed rows penalised)
  // moves to a point where they work; rows that still fail are left out
  // (skipped residuals).
  std::string pre;
  std::vector<double> r_start = AllResiduals(p, x, c, Threads(o));
  if (std::any_of(r_start.begin(), r_start.end(), [](double v) { return std::isnan(v); })) {
    SolveNlopt(p, o, c, x, &pre);
    r_start = AllResiduals(p, x, c, Threads(o));
    pre = "pre-fit (rows failed at the start) " + pre;
  }
  ceres::Problem::Options po;
  po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(po);
  std::vector<double*> blocks;
  for (std::size_t k = 0; k < x.size(); ++k) blocks.push_back(&x[k]);
  int skipped = 0;
  AddCeresRows(p, o, c, x, r_start, blocks, problem, &skipped);
  if (problem.NumResidualBlocks() == 0) {
    *termination = "ceres: no row could be simulated";
    if (cov_unscaled) cov_unscaled->setConstant(x.size(), x.size(), kNaN);
    return;
  }
  ceres::Solver::Summary summary;
  ceres::Solve(CeresSolverOptions(o), &problem, &summary);
  *termination = std::string("ceres: ") + ceres::TerminationTypeToString(summary.termination_type) + ", " +
                 std::to_string(summary.iterations.size()) + " iterations" +
                 (skipped ? ", " + std::to_string(skipped) + " rows skipped (simulation failed)" : "") +
                 (pre.empty() ? "" : "; " + pre);
  if (cov_unscaled) CeresCovariance(o, c, blocks, problem, cov_unscaled);
}

// Groups of parameters connected through rows (solved independently by NLopt).
std::vector<std::vector<int>> ParameterGroups(const LeastSquaresProblem& p) {
  const int np = static_cast<int>(p.parameters.size());
  std::vector<int> parent(np);
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int a) { return parent[a] == a ? a : parent[a] = find(parent[a]); };
  for (const auto& rp : p.row_parameters)
    for (std::size_t k = 1; k < rp.size(); ++k) parent[find(rp[k])] = find(rp[0]);
  std::map<int, std::vector<int>> g;
  for (int k = 0; k < np; ++k) g[find(k)].push_back(k);
  std::vector<std::vector<int>> out;
  for (auto& [root, members] : g) out.push_back(members);
  return out;
}

struct NloptData {
  const LeastSquaresProblem* p;
  std::vector<std::size_t> rows;
  std::vector<int> group;
  std::vector<double> x;
  Counters* c;
  int threads;
  Loss loss = Loss::kSquared;
  double loss_scale = 0;
};

double NloptObjective(unsigned n, const double* xg, double* grad, void* data) {
  (void)grad;  // derivative-free algorithms only
  auto* d = static_cast<NloptData*>(data);
  std::vector<double> x = d->x;
  for (unsigned k = 0; k < n; ++k) x[d->group[k]] = xg[k];
  double ssr = 0;
#pragma omp parallel for schedule(dynamic) reduction(+ : ssr) num_threads(d->threads)
  for (std::size_t j = 0; j < d->rows.size(); ++j) {
    double r;
    ssr += RowResidual(*d->p, d->rows[j], x, *d->c, &r) ? Rho(r * r, d->loss, d->loss_scale) : kFailedPenalty;
  }
  return ssr;
}

void SolveNlopt(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c, std::vector<double>& x,
                std::string* termination) {
  std::ostringstream term;
  for (const auto& group : ParameterGroups(p)) {
    NloptData d{&p, {}, group, x, &c, Threads(o), o.loss, o.loss_scale};
    for (std::size_t i = 0; i < p.measured.size(); ++i)
      for (int k : p.row_parameters[i])
        if (std::find(group.begin(), group.end(), k) != group.end()) {
          d.rows.push_back(i);
          break;
        }
    if (d.rows.empty()) continue;
    const unsigned n = static_cast<unsigned>(group.size());
    std::vector<double> lo(n), hi(n), xg(n), step(n);
    for (unsigned k = 0; k < n; ++k) {
      const FitParameter& fp = p.parameters[group[k]];
      lo[k] = fp.lower;
      hi[k] = fp.upper;
      xg[k] = std::clamp(x[group[k]], fp.lower, fp.upper);
      step[k] = std::max(0.05 * std::abs(xg[k]), 1e-4);
    }
    double f = 0;
    auto run = [&](nlopt::algorithm alg, int maxeval) {
      nlopt::opt opt(alg, n);
      opt.set_lower_bounds(lo);
      opt.set_upper_bounds(hi);
      opt.set_min_objective(NloptObjective, &d);
      opt.set_maxeval(maxeval);
      if (alg == nlopt::LN_BOBYQA) {
        opt.set_initial_step(step);
        opt.set_xtol_rel(1e-7);
        opt.set_ftol_rel(1e-12);
      }
      nlopt::result res;
      try {
        res = opt.optimize(xg, f);
      } catch (const nlopt::roundoff_limited&) {
        res = nlopt::ROUNDOFF_LIMITED;
      } catch (const std::exception& e) {
        term << "nlopt " << opt.get_algorithm_name() << ": " << e.what() << "; ";
        return;
      }
      term << opt.get_algorithm_name() << ": result " << static_cast<int>(res) << ", " << opt.get_numevals()
           << " evaluations; ";
    };
    if (o.optimizer == Optimizer::kGlobal) {
      run(nlopt::GN_DIRECT_L, 30 * static_cast<int>(n) + 10);
      for (unsigned k = 0; k < n; ++k) step[k] = std::max(0.02 * std::abs(xg[k]), 1e-4);
    }
    // Restarts with a fresh trust region: on a jittery objective (launch
    // ramp) BOBYQA's radius can collapse far from the optimum.
    for (int restart = 0; restart < 4; ++restart) {
      const std::vector<double> before = xg;
      run(nlopt::LN_BOBYQA, 40 * o.max_iterations);
      double change = 0;
      for (unsigned k = 0; k < n; ++k) {
        change = std::max(change, std::abs(xg[k] - before[k]) / std::max(std::abs(before[k]), 1e-12));
        step[k] = std::max(0.05 * std::abs(xg[k]), 1e-4);
      }
      if (change < 1e-3) break;
    }
    for (unsigned k = 0; k < n; ++k) x[group[k]] = xg[k];
  }
  *termination = term.str();
}

// (J^T J)^-1 with J by central differences at x (Gauss-Newton).
Eigen::MatrixXd GaussNewtonCovariance(const LeastSquaresProblem& p, const std::vector<double>& x,
                                      const std::vector<double>& r0, const LeastSquaresOptions& o, Counters& c) {
  const std::size_t n = p.measured.size(), np = x.size();
  Eigen::MatrixXd J = Eigen::MatrixXd::Zero(n, np);
  std::vector<char> ok(n, 1);
#pragma omp parallel for schedule(dynamic) num_threads(Threads(o))
  for (std::size_t i = 0; i < n; ++i) {
    if (std::isnan(r0[i])) {
      ok[i] = 0;
      continue;
    }
    for (int k : p.row_parameters[i]) {
      double d;
      if (RowDerivative(p, i, x, k, o.relative_step, r0[i], c, &d)) {
        J(i, k) = d;
      } else {
        ok[i] = 0;
      }
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!ok[i]) J.row(i).setZero();
  const Eigen::MatrixXd jtj = J.transpose() * J;
  Eigen::MatrixXd cov = Eigen::MatrixXd::Constant(np, np, kNaN);
  Eigen::FullPivLU<Eigen::MatrixXd> lu(jtj);
  if (lu.isInvertible()) cov = lu.inverse();
  return cov;
}

void Optimize(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c, std::vector<double>& x,
              std::string* term, Eigen::MatrixXd* cov) {
  if (o.optimizer == Optimizer::kCeres) {
    SolveCeres(p, o, c, x, term, cov);
  } else {
    SolveNlopt(p, o, c, x, term);
  }
}

// ---- per-row local surrogates (FitOptions::Surrogate::kRows) ----

// One row's prediction as a function of its single coefficient, from three
// DEM runs: quadratic through the points in (log x, log y) (in (x, y) when a
// value is not positive), continued linearly with the end slopes beyond the
// outer points; `offset` (in the model's y units) anchors it to a DEM value.
struct LocalRowModel {
  double u[3] = {0, 0, 0}, v[3] = {0, 0, 0};
  bool log_y = true, failed = false;
  double offset = 0;
  // Pooled rows (the pair's rows scatter): a straight line in the logs with
  // the pair's median slope, its level the mean over all this row's DEM runs.
  bool pooled = false;
  double level_sum = 0;
  int level_n = 0;
  double Quadratic(double t) const {
    const double l0 = (t - u[1]) * (t - u[2]) / ((u[0] - u[1]) * (u[0] - u[2]));
    const double l1 = (t - u[0]) * (t - u[2]) / ((u[1] - u[0]) * (u[1] - u[2]));
    const double l2 = (t - u[0]) * (t - u[1]) / ((u[2] - u[0]) * (u[2] - u[1]));
    return v[0] * l0 + v[1] * l1 + v[2] * l2;
  }
  double Slope(double t) const {
    const double d0 = (2 * t - u[1] - u[2]) / ((u[0] - u[1]) * (u[0] - u[2]));
    const double d1 = (2 * t - u[0] - u[2]) / ((u[1] - u[0]) * (u[1] - u[2]));
    const double d2 = (2 * t - u[0] - u[1]) / ((u[2] - u[0]) * (u[2] - u[1]));
    return v[0] * d0 + v[1] * d1 + v[2] * d2;
  }
  double Raw(double x) const {  // without the anchor, in the model's y units
    const double t = std::log(x);
    if (t < u[0]) return v[0] + Slope(u[0]) * (t - u[0]);
    if (t > u[2]) return v[2] + Slope(u[2]) * (t - u[2]);
    return Quadratic(t);
  }
  double operator()(double x) const {
    if (failed) throw VirtualTestError("row surrogate: the DEM run at the optimum failed for this row");
    const double w = Raw(x) + offset;
    return log_y ? std::exp(w) : w;
  }
};

struct RowSurrogateOutcome {
  bool ok = false;
  std::string note;
  LeastSquaresResult ls;
  int rounds = 0;
  long dem_runs = 0, check_runs = 0;
  double check_max_rel = 0;
  int jump_rows = 0;            // rows given their pair's median slope in the last table
  int pooled_parameters = 0;    // parameters whose rows were pooled in the last table
  double check_rms_rel = 0;     // RMS of |DEM - surrogate| / DEM at the last check
  double last_move_in_se = 0;   // the last fit's largest move from the DEM check point, in standard errors
};

// The table points c (1 - h), c, c (1 + h), moved inside [lower, upper].
std::array<double, 3> TablePoints(const FitParameter& fp, double c, double h) {
  double lo = c * (1 - h), hi = c * (1 + h);
  if (hi > fp.upper) {
    hi = fp.upper;
    lo = hi * (1 - 2 * h);
  }
  if (lo < fp.lower) {
    lo = fp.lower;
    hi = std::min(fp.upper, lo * (1 + 2 * h));
  }
  return {lo, 0.5 * (lo + hi), hi};
}
// Rounds: a table (3 DEM runs per row) where the centre is new or more than
// 2h from the last table's centre, else a DEM check (1 DEM run per row at the
// centre: each row's surrogate is shifted to the DEM value there, or for
// pooled rows its level re-averaged; its error before the shift is the
// check); then a fit on the surrogates from the centre. Done after a check
// whose fit moves every parameter by at most max(1e-4 |c|, 0.25 standard
// errors), or after two checks in one table: the last DEM runs were at (or
// next to) the optimum.
class RowSurrogateSolver {
 public:
  RowSurrogateSolver(const LeastSquaresProblem& p, const LeastSquaresOptions& so, int max_rounds,
                     const std::string& label, double min_half_width, bool always_pool)
      : p_(p), so_(so), max_rounds_(max_rounds), label_(label), always_pool_(always_pool), n_(p.measured.size()),
        np_(p.parameters.size()), h_(std::max(so.relative_step, min_half_width)), threads_(Threads(so)),
        models_(std::make_shared<std::vector<LocalRowModel>>(n_)), q_(p), row_par_(p.row_parameters), inner_(so),
        centre_(np_), points_(np_), y_(3 * n_), errors_(3 * n_) {
    q_.predict = [models = models_, row_par = row_par_](std::size_t i, const std::vector<double>& x) {
      return (*models)[i](x[row_par[i][0]]);
    };
    inner_.relative_step = std::min(so.relative_step, 1e-4);  // on the smooth surrogate: small difference steps
    inner_.bootstrap_samples = 0;
    for (std::size_t k = 0; k < np_; ++k)
      centre_[k] = std::clamp(p.parameters[k].initial, p.parameters[k].lower, p.parameters[k].upper);
  }

  RowSurrogateOutcome Solve() {
    while (!converged_ && out_.rounds < max_rounds_) {
      ++out_.rounds;
      const bool need_table = NeedTable();
      if (need_table) {
        if (!BuildTable()) return out_;
        StraightenJumpsAndPool();
        have_table_ = true;
        checks_since_table_ = 0;
      } else {
        ++checks_since_table_;
        CheckAtCentre();
      }
      FitFromCentre(need_table);
    }
    return Finish();
  }

 private:
  // A new table at first and once the centre is more than 2h from the last
  // table's centre (the straight continuation in the logs serves up to there).
  bool NeedTable() const {
    bool need_table = !have_table_;
    for (std::size_t k = 0; k < np_ && !need_table; ++k)
      if (std::abs(std::log(centre_[k] / points_[k][1])) > 2 * h_) need_table = true;
    return need_table;
  }

  // DEM runs of the rows at the given coefficient per row (parallel).
  template <class CoefficientOf>
  void RunDem(std::size_t count, CoefficientOf&& coefficient_of) {
    std::fill(errors_.begin(), errors_.end(), std::string());
    dem::Progress progress(label_ + ": " + (count == n_ ? "DEM check at the optimum" : "surrogate table") +
                               ", round " + std::to_string(out_.rounds),
                           static_cast<double>(count), "DEM runs");
#pragma omp parallel for schedule(dynamic) num_threads(threads_)
    for (std::size_t t = 0; t < count; ++t) {
      const std::size_t i = count == n_ ? t : t / 3;
      std::vector<double> x = centre_;
      x[row_par_[i][0]] = coefficient_of(t);
      if (dem::StopRequested()) {  // stop request: no more DEM runs (the fit on the table is then interrupted)
        errors_[t] = "stop requested";
        continue;
      }
      try {
        y_[t] = p_.predict(i, x);
        if (!std::isfinite(y_[t])) errors_[t] = "non-finite prediction";
      } catch (const std::exception& e) {
        errors_[t] = e.what();
      }
      progress.Add();
    }
    out_.dem_runs += static_cast<long>(count);
  }

  // Three DEM runs per row around the centre and each row's quadratic
  // through them; false (with the note) when a run failed.
  bool BuildTable() {
    ++tables_;
    for (std::size_t k = 0; k < np_; ++k) points_[k] = TablePoints(p_.parameters[k], centre_[k], h_);
    RunDem(3 * n_, [&](std::size_t t) { return points_[row_par_[t / 3][0]][t % 3]; });
    for (std::size_t t = 0; t < 3 * n_; ++t)
      if (!errors_[t].empty()) {
        out_.note = "row surrogate: row " + std::to_string(t / 3 + 1) + " failed at " +
                    std::to_string(points_[row_par_[t / 3][0]][t % 3]) + " (" + errors_[t] + "): direct fit";
        return false;
      }
    for (std::size_t i = 0; i < n_; ++i) {
      LocalRowModel& m = (*models_)[i];
      const int k = row_par_[i][0];
      m = LocalRowModel{};
      m.log_y = y_[3 * i] > 0 && y_[3 * i + 1] > 0 && y_[3 * i + 2] > 0;
      for (int j = 0; j < 3; ++j) {
        m.u[j] = std::log(points_[k][j]);
        m.v[j] = m.log_y ? std::log(y_[3 * i + j]) : y_[3 * i + j];
      }
    }
    return true;
  }

  // A row whose DEM value jumps inside the table (on the launch ramp a
  // bounce at the joint that appears or vanishes) would give a slope far
  // from its pair's: such a row gets the median slope of its parameter's
  // rows (a straight line in the logs through its centre point).
  //
  // When the rows' secant slopes scatter by more than 10 % of their median
  // (robust spread 1.4826 MAD), the DEM values jitter within the table
  // (measured on the launch ramp with the 45 deg V-groove: +-2-4 % from one
  // coefficient value to the next 0.2 % away, docs/calibration.md): all
  // that pair's rows are pooled instead, a straight line in the logs with
  // the median slope and a level averaged over the row's DEM runs.
  void StraightenJumpsAndPool() {
    out_.jump_rows = 0;
    out_.pooled_parameters = 0;
    for (std::size_t k = 0; k < np_; ++k) {
      std::vector<double> slopes;
      for (std::size_t i = 0; i < n_; ++i)
        if (row_par_[i][0] == static_cast<int>(k)) {
          const LocalRowModel& m = (*models_)[i];
          slopes.push_back((m.v[2] - m.v[0]) / (m.u[2] - m.u[0]));
        }
      if (slopes.empty() || (slopes.size() < 5 && !always_pool_)) continue;
      std::vector<double> sorted = slopes;
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double med = sorted[sorted.size() / 2];
      for (double& v : sorted) v = std::abs(v - med);
      std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
      const double mad = 1.4826 * sorted[sorted.size() / 2];
      const bool pool = always_pool_ || mad > 0.1 * std::abs(med);
      if (pool) ++out_.pooled_parameters;
      const double tol = std::max(6.0 * mad, 0.1 * std::abs(med));
      for (std::size_t i = 0; i < n_; ++i) {
        if (row_par_[i][0] != static_cast<int>(k)) continue;
        LocalRowModel& m = (*models_)[i];
        if (pool) {
          m.pooled = true;
          m.level_n = 3;
          m.level_sum = 0;
          for (int j = 0; j < 3; ++j) m.level_sum += m.v[j] - med * (m.u[j] - m.u[1]);
          for (int j = 0; j < 3; ++j) m.v[j] = m.level_sum / m.level_n + med * (m.u[j] - m.u[1]);
          continue;
        }
        if (std::abs(m.Slope(m.u[1]) - med) <= tol) continue;
        ++out_.jump_rows;
        m.v[0] = m.v[1] + med * (m.u[0] - m.u[1]);
        m.v[2] = m.v[1] + med * (m.u[2] - m.u[1]);
      }
    }
  }

  // One DEM run per row at the centre: the check (error of the surrogate
  // there), then each row anchored to it (pooled rows: the level re-averaged).
  void CheckAtCentre() {
    RunDem(n_, [&](std::size_t t) { return centre_[row_par_[t][0]]; });
    out_.check_runs += static_cast<long>(n_);
    out_.check_max_rel = 0;
    double check_sq = 0;
    int check_count = 0;
    for (std::size_t i = 0; i < n_; ++i) {
      LocalRowModel& m = (*models_)[i];
      m.failed = !errors_[i].empty() || (m.log_y && !(y_[i] > 0));
      if (m.failed) continue;
      const double c = centre_[row_par_[i][0]];
      const double before = m.Raw(c) + m.offset;
      const double rel = std::abs(y_[i] - (m.log_y ? std::exp(before) : before)) / std::abs(y_[i]);
      out_.check_max_rel = std::max(out_.check_max_rel, rel);
      check_sq += rel * rel;
      ++check_count;
      const double vy = m.log_y ? std::log(y_[i]) : y_[i];
      if (m.pooled) {  // one more DEM run of the row: the level is the mean over all of them
        const double slope = (m.v[2] - m.v[0]) / (m.u[2] - m.u[0]);
        const double old_level = m.level_sum / m.level_n;
        m.level_sum += vy - slope * (std::log(c) - m.u[1]);
        ++m.level_n;
        for (double& v : m.v) v += m.level_sum / m.level_n - old_level;
      } else {
        m.offset += vy - before;
      }
    }
    out_.check_rms_rel = check_count ? std::sqrt(check_sq / check_count) : 0.0;
  }

  // The fit on the surrogates from the centre, which moves the centre.
  // Converged after a DEM check whose anchored fit moved every parameter by
  // at most max(1e-4 |c|, 0.25 standard errors); rows that jump between DEM
  // runs can make the optimum wander by a fraction of a standard error, so
  // after two checks in the same table the last one stands.
  void FitFromCentre(bool need_table) {
    for (std::size_t k = 0; k < np_; ++k) q_.parameters[k].initial = centre_[k];
    const LeastSquaresResult r = SolveLeastSquares(q_, inner_);
    converged_ = !need_table;
    out_.last_move_in_se = 0;
    for (std::size_t k = 0; k < np_; ++k) {
      const double se = std::isfinite(r.std_error[k]) ? r.std_error[k] : 0.0;
      if (se > 0) out_.last_move_in_se = std::max(out_.last_move_in_se, std::abs(r.x[k] - centre_[k]) / se);
      if (std::abs(r.x[k] - centre_[k]) > std::max(1e-4 * std::abs(centre_[k]), 0.25 * se)) converged_ = false;
      centre_[k] = r.x[k];
    }
    if (checks_since_table_ >= 2) converged_ = true;
  }

  // The last fit on the anchored surrogates (with the caller's uncertainty
  // and bootstrap) and the termination text.
  RowSurrogateOutcome Finish() {
    for (std::size_t k = 0; k < np_; ++k) q_.parameters[k].initial = centre_[k];
    LeastSquaresOptions fin = so_;
    fin.relative_step = inner_.relative_step;
    out_.ls = SolveLeastSquares(q_, fin);
    const int checks = out_.rounds - tables_;
    std::ostringstream term;
    term << "row surrogates (DEM runs per row at c(1-h), c, c(1+h), h = " << h_ << ", then at the optimum): "
         << tables_ << " table" << (tables_ == 1 ? "" : "s") << ", " << checks << " DEM check"
         << (checks == 1 ? "" : "s") << " at the optimum"
         << (converged_ ? "" : " (NOT converged within the rounds: the optimum moved after the last DEM runs)")
         << ", last check: |DEM - surrogate| / DEM largest " << std::setprecision(2) << 100 * out_.check_max_rel
         << " %, RMS " << 100 * out_.check_rms_rel << " %, then the optimum moved " << out_.last_move_in_se
         << " standard errors; " << std::setprecision(6) << out_.jump_rows
         << " rows with a jump in the last table (given their pair's median slope); " << out_.pooled_parameters
         << " parameter(s) whose rows jitter, pooled (median slope, level = mean of each row's DEM runs)"
         << "; fit on the anchored surrogates: " << out_.ls.termination;
    out_.ls.termination = term.str();
    out_.ok = true;
    return out_;
  }

  const LeastSquaresProblem& p_;
  const LeastSquaresOptions& so_;
  const int max_rounds_;
  const std::string label_;
  const bool always_pool_;
  const std::size_t n_, np_;
  const double h_;
  const int threads_;
  std::shared_ptr<std::vector<LocalRowModel>> models_;
  LeastSquaresProblem q_;  // p with each row's prediction from its surrogate
  const std::vector<std::vector<int>> row_par_;
  LeastSquaresOptions inner_;
  std::vector<double> centre_;
  std::vector<std::array<double, 3>> points_;
  std::vector<double> y_;
  std::vector<std::string> errors_;
  bool have_table_ = false, converged_ = false;
  int tables_ = 0, checks_since_table_ = 0;
  RowSurrogateOutcome out_;
};

RowSurrogateOutcome SolveWithRowSurrogates(const LeastSquaresProblem& p, const LeastSquaresOptions& so, int max_rounds,
                                           const std::string& label, double min_half_width, bool always_pool) {
  for (const auto& rp : p.row_parameters)
    if (rp.size() != 1) {
      RowSurrogateOutcome out;
      out.note = "row surrogate: a row depends on more than one parameter";
      return out;
    }
  return RowSurrogateSolver(p, so, max_rounds, label, min_half_width, always_pool).Solve();
}

}  // namespace

std::string_view ToString(FitOptions::Surrogate s) {
  switch (s) {
    case FitOptions::Surrogate::kDirect: return "direct";
    case FitOptions::Surrogate::kRows: return "rows";
    case FitOptions::Surrogate::kAutomatic:
    default: return "automatic";
  }
}

FitOptions::Surrogate ParseFitSurrogate(std::string_view text) {
  if (text == "automatic" || text == "auto") return FitOptions::Surrogate::kAutomatic;
  if (text == "direct" || text == "none") return FitOptions::Surrogate::kDirect;
  if (text == "rows") return FitOptions::Surrogate::kRows;
  throw InputError::Key("", 0, "surrogate", "\"" + std::string(text) + "\"", "must be one of automatic, direct, rows");
}

std::string_view ToString(Optimizer o) {
  switch (o) {
    case Optimizer::kCeres: return "ceres";
    case Optimizer::kBobyqa: return "bobyqa";
    case Optimizer::kGlobal:
    default: return "global";
  }
}

Optimizer ParseOptimizer(std::string_view text) {
  if (text == "ceres") return Optimizer::kCeres;
  if (text == "bobyqa") return Optimizer::kBobyqa;
  if (text == "global") return Optimizer::kGlobal;
  throw InputError::Key("", 0, "optimizer", "\"" + std::string(text) + "\"", "must be one of ceres, bobyqa, global");
}

std::string_view ToString(Loss l) {
  switch (l) {
    case Loss::kHuber: return "huber";
    case Loss::kCauchy: return "cauchy";
    case Loss::kSquared:
    default: return "squared";
  }
}

Loss ParseLoss(std::string_view text) {
  if (text == "squared" || text == "none") return Loss::kSquared;
  if (text == "huber") return Loss::kHuber;
  if (text == "cauchy") return Loss::kCauchy;
  throw InputError::Key("", 0, "loss", "\"" + std::string(text) + "\"", "must be one of squared, huber, cauchy");
}

double RobustScale(const std::vector<double>& values) {
  std::vector<double> v;
  for (double x : values)
    if (std::isfinite(x)) v.push_back(x);
  if (v.empty()) return kNaN;
  auto median = [](std::vector<double> w) {
    const std::size_t m = w.size() / 2;
    std::nth_element(w.begin(), w.begin() + m, w.end());
    const double hi = w[m];
    if (w.size() % 2) return hi;
    return 0.5 * (hi + *std::max_element(w.begin(), w.begin() + m));
  };
  const double med = median(v);
  for (double& x : v) x = std::abs(x - med);
  return 1.4826 * median(v);
}

bool LeastSquaresOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (!(loss_scale >= 0)) {
    os << "loss_scale = " << loss_scale << ": must be >= 0 (0: from the robust scale)";
  } else if (!(relative_step > 0 && relative_step < 0.5)) {
    os << "relative_step = " << relative_step << ": must be in (0, 0.5)";
  } else if (!(confidence > 0 && confidence < 1)) {
    os << "confidence = " << confidence << ": must be in (0, 1)";
  } else if (max_iterations < 1) {
    os << "max_iterations = " << max_iterations << ": must be >= 1";
  } else if (bootstrap_samples < 0) {
    os << "bootstrap_samples = " << bootstrap_samples << ": must be >= 0";
  } else {
    return true;
  }
  if (error) *error = os.str();
  return false;
}

bool FitOptions::IsValid(std::string* error) const {
  LeastSquaresOptions s = solver;
  if (s.relative_step == 0) s.relative_step = 1e-3;  // 0: the test's default
  if (surrogate_max_rounds < 1) {
    if (error) *error = "surrogate_max_rounds = " + std::to_string(surrogate_max_rounds) + ": must be >= 1";
    return false;
  }
  if (!(outlier_threshold > 0)) {
    if (error) *error = "outlier_threshold = " + std::to_string(outlier_threshold) + ": must be > 0";
    return false;
  }
  return s.IsValid(error) && virtual_options.IsValid(error);
}

double DefaultRelativeStep(BenchTest test) { return test == BenchTest::kLaunchRamp ? 3e-2 : 1e-3; }

double StudentTQuantile(double p, int dof) {
  // Normal quantile (Acklam's rational approximation, refined by one Newton step).
  auto norm_q = [](double q) {
    static const double a[] = {-3.969683028665376e+01, 2.209460984245205e+02, -2.759285104469687e+02,
                               1.383577518672690e+02, -3.066479806614716e+01, 2.506628277459239e+00};
    static const double b[] = {-5.447609879822406e+01, 1.615858368580409e+02, -1.556989798598866e+02,
                               6.680131188771972e+01, -1.328068155288572e+01};
    static const double cc[] = {-7.784894002430293e-03, -3.223964580411365e-01, -2.400758277161838e+00,
                                -2.549732539343734e+00, 4.374664141464968e+00, 2.938163982698783e+00};
    static const double d[] = {7.784695709041462e-03, 3.224671290700398e-01, 2.445134137142996e+00,
                               3.754408661907416e+00};
    double z;
    if (q < 0.02425) {
      const double t = std::sqrt(-2 * std::log(q));
      z = (((((cc[0] * t + cc[1]) * t + cc[2]) * t + cc[3]) * t + cc[4]) * t + cc[5]) /
          ((((d[0] * t + d[1]) * t + d[2]) * t + d[3]) * t + 1);
    } else if (q > 1 - 0.02425) {
      const double t = std::sqrt(-2 * std::log(1 - q));
      z = -(((((cc[0] * t + cc[1]) * t + cc[2]) * t + cc[3]) * t + cc[4]) * t + cc[5]) /
          ((((d[0] * t + d[1]) * t + d[2]) * t + d[3]) * t + 1);
    } else {
      const double s = q - 0.5, t = s * s;
      z = (((((a[0] * t + a[1]) * t + a[2]) * t + a[3]) * t + a[4]) * t + a[5]) * s /
          (((((b[0] * t + b[1]) * t + b[2]) * t + b[3]) * t + b[4]) * t + 1);
    }
    const double e = 0.5 * std::erfc(-z / std::sqrt(2.0)) - q;
    return z - e * std::sqrt(2 * dem::kPi) * std::exp(z * z / 2);
  };
  if (dof <= 0) return kNaN;
  const double z = norm_q(p);
  if (dof == 1) return std::tan(dem::kPi * (p - 0.5));
  if (dof == 2) return (2 * p - 1) / std::sqrt(2 * p * (1 - p));
  // Cornish-Fisher expansion (Abramowitz & Stegun 26.7.5).
  const double v = dof, z2 = z * z;
  const double g1 = (z2 + 1) * z / 4, g2 = ((5 * z2 + 16) * z2 + 3) * z / 96;
  const double g3 = (((3 * z2 + 19) * z2 + 17) * z2 - 15) * z / 384;
  const double g4 = ((((79 * z2 + 776) * z2 + 1482) * z2 - 1920) * z2 - 945) * z / 92160;
  return z + g1 / v + g2 / (v * v) + g3 / (v * v * v) + g4 / (v * v * v * v);
}

namespace {

// The first pass of a robust fit: plain least squares from res->x, then the
// loss scale a (given, or 1.345 / 2.385 robust scales of its residuals:
// Huber's / Cauchy's 95 % efficiency constants) for the robust pass.
void LeastSquaresPass(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c,
                      LeastSquaresOptions* ro, LeastSquaresResult* res) {
  LeastSquaresOptions so = o;
  so.loss = Loss::kSquared;
  std::string term0;
  Optimize(p, so, c, res->x, &term0, nullptr);
  const double sigma = RobustScale(AllResiduals(p, res->x, c, Threads(o)));
  ro->loss_scale = o.loss_scale > 0 ? o.loss_scale : (o.loss == Loss::kHuber ? 1.345 : 2.385) * sigma;
  if (!(ro->loss_scale > 0)) ro->loss_scale = 1e-12;  // exact data: any tiny a
  res->loss_scale = ro->loss_scale;
  res->termination = "least-squares pass: " + term0 + "; ";
}

// A result cut short by a stop request: the note and the counts so far.
LeastSquaresResult& Interrupted(LeastSquaresResult& res, const std::string& note, const Counters& c) {
  res.interrupted = true;
  res.termination += note;
  res.evaluations = c.evaluations.load();
  res.failed_evaluations = c.failed.load();
  return res;
}

// Residuals at the answer: sums, degrees of freedom, robust scale,
// standardised residuals and the residual variance.
void SummariseResiduals(const std::vector<double>& r, std::size_t np, Loss loss, LeastSquaresResult* res) {
  res->residual = r;
  res->n = 0;
  for (double ri : r)
    if (!std::isnan(ri)) {
      res->ssr += ri * ri;
      ++res->n;
    }
  res->dof = res->n - static_cast<int>(np);
  res->robust_scale = RobustScale(r);
  res->standardized.assign(r.size(), kNaN);
  for (std::size_t i = 0; i < r.size(); ++i)
    if (std::isfinite(r[i]) && res->robust_scale > 0) res->standardized[i] = r[i] / res->robust_scale;
  res->residual_variance = res->dof > 0 ? res->ssr / res->dof : kNaN;
  if (loss != Loss::kSquared) res->residual_variance = res->robust_scale * res->robust_scale;
}

// Standard errors and Student-t intervals from the unscaled covariance
// (Ceres' or, for NLopt, Gauss-Newton's at the answer).
void AddUncertainty(const LeastSquaresProblem& p, const LeastSquaresOptions& o, Counters& c,
                    const std::vector<double>& r, Eigen::MatrixXd cov, LeastSquaresResult* res) {
  const std::size_t np = p.parameters.size();
  if (o.optimizer != Optimizer::kCeres) cov = GaussNewtonCovariance(p, res->x, r, o, c);
  const double t = StudentTQuantile(0.5 + 0.5 * o.confidence, std::max(res->dof, 1));
  for (std::size_t k = 0; k < np; ++k) {
    const double var = cov.size() ? cov(k, k) * res->residual_variance : kNaN;
    res->std_error[k] = var >= 0 ? std::sqrt(var) : kNaN;
    res->ci_low[k] = res->x[k] - t * res->std_error[k];
    res->ci_high[k] = res->x[k] + t * res->std_error[k];
  }
}

// One bootstrap resample of p's rows (n draws with replacement), starting at x.
LeastSquaresProblem BootstrapResample(const LeastSquaresProblem& p, const std::vector<double>& x,
                                      std::mt19937_64& rng, std::uniform_int_distribution<std::size_t>& pick) {
  LeastSquaresProblem q;
  q.parameters = p.parameters;
  for (std::size_t k = 0; k < x.size(); ++k) q.parameters[k].initial = x[k];
  std::vector<std::size_t> map;
  for (std::size_t i = 0; i < p.measured.size(); ++i) {
    const std::size_t j = pick(rng);
    map.push_back(j);
    q.measured.push_back(p.measured[j]);
    q.row_parameters.push_back(p.row_parameters[j]);
    if (!p.scale.empty()) q.scale.push_back(p.scale[j]);
  }
  q.relative_residuals = p.relative_residuals;
  q.predict = [&p, map](std::size_t i, const std::vector<double>& x) { return p.predict(map[i], x); };
  return q;
}

// Percentile interval [alpha, 1 - alpha] of each coefficient's bootstrap
// samples (linear interpolation between order statistics).
void BootstrapIntervals(std::vector<std::vector<double>>& samples, double confidence, LeastSquaresResult* res) {
  const double alpha = 0.5 * (1 - confidence);
  for (std::size_t k = 0; k < samples.size() && res->bootstrap_done >= 2; ++k) {
    auto& s = samples[k];
    std::sort(s.begin(), s.end());
    auto quant = [&](double q) {
      const double pos = q * (s.size() - 1);
      const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
      const std::size_t hi = std::min(lo + 1, s.size() - 1);
      return s[lo] + (pos - lo) * (s[hi] - s[lo]);
    };
    res->bootstrap_low.push_back(quant(alpha));
    res->bootstrap_high.push_back(quant(1 - alpha));
  }
}

// o.bootstrap_samples refits on resampled rows from the answer (those an
// interrupted run recorded are restored with the same draws), then the
// percentile intervals.
void RunBootstrap(const LeastSquaresProblem& p, const LeastSquaresOptions& o, const LeastSquaresOptions& ro,
                  Counters& c, LeastSquaresResult* res) {
  const std::size_t np = p.parameters.size();
  std::mt19937_64 rng(o.bootstrap_seed);
  std::uniform_int_distribution<std::size_t> pick(0, p.measured.size() - 1);
  std::vector<std::vector<double>> samples(np);
  LeastSquaresOptions bo = ro;
  bo.bootstrap_samples = 0;
  bo.compute_uncertainty = false;
  const std::vector<std::vector<double>> previous =
      o.bootstrap_restore ? o.bootstrap_restore(res->x) : std::vector<std::vector<double>>{};
  dem::Progress progress("bootstrap", o.bootstrap_samples, "refits");
  for (int b = 0; b < o.bootstrap_samples; ++b) {
    if (static_cast<std::size_t>(b) < previous.size()) {  // done by the interrupted run: same draws, same x
      for (std::size_t i = 0; i < p.measured.size(); ++i) pick(rng);
      for (std::size_t k = 0; k < np; ++k) samples[k].push_back(previous[b].at(k));
      ++res->bootstrap_done;
      progress.Add();
      continue;
    }
    if (dem::StopRequested()) {
      res->bootstrap_interrupted = true;
      break;
    }
    const LeastSquaresProblem q = BootstrapResample(p, res->x, rng, pick);
    std::vector<double> xb = res->x;
    std::string term;
    Counters cb;
    Optimize(q, bo, cb, xb, &term, nullptr);
    c.evaluations += cb.evaluations.load();
    c.failed += cb.failed.load();
    if (dem::StopRequested()) {  // this refit was cut short: dropped
      res->bootstrap_interrupted = true;
      break;
    }
    for (std::size_t k = 0; k < np; ++k) samples[k].push_back(xb[k]);
    ++res->bootstrap_done;
    if (o.bootstrap_record) o.bootstrap_record(b, xb);
    progress.Add();
  }
  BootstrapIntervals(samples, o.confidence, res);
}

}  // namespace

LeastSquaresResult SolveLeastSquares(const LeastSquaresProblem& p, const LeastSquaresOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("least squares options: " + err);
  if (p.measured.size() != p.row_parameters.size() || !p.predict || p.parameters.empty())
    throw std::invalid_argument("least squares problem: rows, row_parameters and predict must be consistent");
  Counters c;
  LeastSquaresResult res;
  const std::size_t np = p.parameters.size();
  res.x.resize(np);
  for (std::size_t k = 0; k < np; ++k)
    res.x[k] = std::clamp(p.parameters[k].initial, p.parameters[k].lower, p.parameters[k].upper);
  Eigen::MatrixXd cov;
  const bool want_ceres_cov = o.compute_uncertainty && o.optimizer == Optimizer::kCeres;
  LeastSquaresOptions ro = o;  // the pass that gives the answer
  if (o.loss != Loss::kSquared) LeastSquaresPass(p, o, c, &ro, &res);
  std::string term;
  Optimize(p, ro, c, res.x, &term, want_ceres_cov ? &cov : nullptr);
  if (dem::StopRequested())  // the optimiser was starved of rows: x is not a fit
    return Interrupted(res, term + "; interrupted by a stop request", c);
  res.termination += (o.loss != Loss::kSquared ? std::string(ToString(o.loss)) + " loss (a = " +
                                                    std::to_string(res.loss_scale) + "): "
                                              : std::string()) +
                     term;
  const std::vector<double> r = AllResiduals(p, res.x, c, Threads(o), &res.predicted);
  SummariseResiduals(r, np, o.loss, &res);
  res.std_error.assign(np, kNaN);
  res.ci_low.assign(np, kNaN);
  res.ci_high.assign(np, kNaN);
  if (o.compute_uncertainty) AddUncertainty(p, o, c, r, cov, &res);
  if (dem::StopRequested())  // during the uncertainty: its rows were not simulated
    return Interrupted(res, "; interrupted by a stop request (uncertainty)", c);
  if (o.bootstrap_samples > 0) RunBootstrap(p, o, ro, c, &res);
  res.evaluations = c.evaluations.load();
  res.failed_evaluations = c.failed.load();
  return res;
}

// ---- datasets ----

std::pair<double, double> CoefficientBounds(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return {0.05, 1.0};
    case BenchTest::kInclinedPlane: return {0.01, 1.5};
    case BenchTest::kLaunchRamp:
    default: return {1e-4, 0.3};
  }
}

std::map<Pair, double> ClosedFormEstimates(const Dataset& d) {
  std::map<Pair, double> sum;
  std::map<Pair, int> count;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    if (std::isnan(RowMeasured(d, i))) continue;
    sum[RowPair(d, i)] += ClosedFormRowEstimate(d, i);
    count[RowPair(d, i)]++;
  }
  for (auto& [pair, s] : sum) s /= count[pair];
  return sum;
}

const FittedCoefficient* FitResult::Find(Pair pair) const {
  for (const auto& c : coefficients)
    if (c.pair == pair) return &c;
  return nullptr;
}

namespace {

// One fitted coefficient per pair in the data, started at the closed-form
// estimate (or o.start), inside the test's bounds (a box around the
// estimate for the global optimiser).
void AddPairParameters(const std::map<Pair, double>& cf, const FitOptions& o, BenchTest test, LeastSquaresProblem* p,
                       std::map<Pair, int>* index, std::vector<Pair>* pair_of) {
  const auto [lo, hi] = CoefficientBounds(test);
  for (const auto& [pair, estimate] : cf) {
    FitParameter fp;
    fp.name = std::string(ToString(pair)) + "." + std::string(FittedCoefficientName(test));
    const auto st = o.start.find(pair);
    fp.initial = std::clamp(st != o.start.end() ? st->second : estimate, lo, hi);
    fp.lower = lo;
    fp.upper = hi;
    if (o.solver.optimizer == Optimizer::kGlobal) {  // a box around the closed-form estimate
      fp.lower = std::max(lo, 0.5 * estimate);
      fp.upper = std::min(hi, 1.5 * estimate);
    }
    (*index)[pair] = static_cast<int>(p->parameters.size());
    pair_of->push_back(pair);
    p->parameters.push_back(fp);
  }
}

// One row per data row: its measurement, its pair's coefficient and its
// scale (the closed-form prediction, else the measurement).
void AddDataRows(const Dataset& d, const std::map<Pair, double>& cf, const std::map<Pair, int>& index,
                 LeastSquaresProblem* p) {
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    p->measured.push_back(RowMeasured(d, i));
    p->row_parameters.push_back({index.at(RowPair(d, i))});
    const double c = cf.at(RowPair(d, i));
    const double scale = ClosedFormRowPrediction(d, i, c);
    p->scale.push_back(scale > 0 ? scale : p->measured.back());
  }
}

// The fitted coefficients with their intervals, the fitted set (name,
// provenance, standard errors in its uncertainty table).
void FillCoefficients(const Dataset& d, const ParameterSet& base, const std::vector<Pair>& pair_of,
                      const std::map<Pair, double>& cf, const LeastSquaresResult& ls, FitResult* r) {
  const BenchTest test = d.test;
  r->fitted = base;
  r->fitted.name = base.name + "_fit_" + std::string(ToString(test));
  r->fitted.provenance = "fitted: demcal fit --test " + std::string(ToString(test)) + " to " + d.csv_path +
                         " (base set '" + base.name + "')";
  Uncertainty unc = base.uncertainty.value_or(Uncertainty{});
  unc.present = true;
  for (std::size_t k = 0; k < pair_of.size(); ++k) {
    FittedCoefficient fc;
    fc.pair = pair_of[k];
    fc.coefficient = std::string(FittedCoefficientName(test));
    fc.value = ls.x[k];
    fc.std_error = ls.std_error[k];
    fc.ci_low = ls.ci_low[k];
    fc.ci_high = ls.ci_high[k];
    if (!ls.bootstrap_low.empty()) {
      fc.has_bootstrap = true;
      fc.bootstrap_low = ls.bootstrap_low[k];
      fc.bootstrap_high = ls.bootstrap_high[k];
    }
    fc.closed_form = cf.at(fc.pair);
    fc.difference = fc.value - fc.closed_form;
    fc.relative_difference = fc.difference / fc.closed_form;
    for (std::size_t i = 0; i < d.RowCount(); ++i)
      if (RowPair(d, i) == fc.pair) ++fc.rows;
    r->coefficients.push_back(fc);
    CoefficientOf(r->fitted, fc.pair, test) = fc.value;
    PairCoefficients& s = fc.pair == Pair::kPp ? unc.pp_std : unc.pw_std;
    double& target = fc.coefficient == "restitution" ? s.restitution
                     : fc.coefficient == "static_friction" ? s.static_friction
                                                           : s.rolling_friction;
    if (std::isfinite(fc.std_error)) target = fc.std_error;
  }
  r->fitted.uncertainty = unc;
}

// Residuals, RMSE (absolute and relative), the robust scale and the rows
// beyond the outlier threshold (largest first).
void FillResiduals(const Dataset& d, const FitOptions& o, const LeastSquaresProblem& p, const LeastSquaresResult& ls,
                   FitResult* r) {
  r->measured = p.measured;
  r->predicted = ls.predicted;
  double s2 = 0, s2rel = 0;
  int n = 0;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    const double res = ls.predicted[i] - p.measured[i];
    r->residual.push_back(res);
    if (std::isnan(res)) continue;
    s2 += res * res;
    s2rel += (res / p.measured[i]) * (res / p.measured[i]);
    ++n;
  }
  r->n = n;
  r->loss = o.solver.loss;
  r->loss_scale = ls.loss_scale;
  r->robust_scale = ls.robust_scale;
  r->standardized_residual = ls.standardized;
  r->outlier_threshold = o.outlier_threshold;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    const double z = ls.standardized[i];
    if (!(std::abs(z) > o.outlier_threshold)) continue;
    OutlierRow out;
    out.row = i;
    out.source_line = RowSourceLine(d, i);
    out.measured = p.measured[i];
    out.predicted = ls.predicted[i];
    out.residual = ls.predicted[i] - p.measured[i];
    out.standardized = z;
    r->outliers.push_back(out);
  }
  std::sort(r->outliers.begin(), r->outliers.end(),
            [](const OutlierRow& a, const OutlierRow& b) { return std::abs(a.standardized) > std::abs(b.standardized); });
  r->rmse = n ? std::sqrt(s2 / n) : kNaN;
  r->relative_rmse = n ? std::sqrt(s2rel / n) : kNaN;
}

// Counts and termination: with the row surrogates the simulations are the
// DEM runs (the surrogate's own evaluations cost nothing).
void FillCounts(const RowSurrogateOutcome& rs, const LeastSquaresResult& ls, FitResult* r) {
  r->evaluations = ls.evaluations;
  r->failed_evaluations = ls.failed_evaluations;
  r->termination = ls.termination;
  if (rs.ok) {
    r->surrogate_used = true;
    r->surrogate_rounds = rs.rounds;
    r->surrogate_check_simulations = rs.check_runs;
    r->surrogate_check_max_relative_difference = rs.check_max_rel;
    r->evaluations = rs.dem_runs;
    r->failed_evaluations = 0;
    for (double v : ls.predicted)
      if (std::isnan(v)) ++r->failed_evaluations;
  } else if (!rs.note.empty()) {
    r->termination = rs.note + "; " + r->termination;
  }
}

double SecondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

FitResult FitDataset(const Dataset& d, const ParameterSet& base, const FitOptions& o, const RowPredictor& predictor) {
  const auto t0 = std::chrono::steady_clock::now();
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument("fit options: " + err);
  if (!d.has_measured)
    throw InputError::File(d.csv_path, 0,
                           "no '" + std::string(d.Measured()) + "' column: nothing to fit");
  if (d.RowCount() == 0) throw InputError::File(d.csv_path, 0, "file has no data rows");
  const std::map<Pair, double> cf = ClosedFormEstimates(d);
  const BenchTest test = d.test;
  LeastSquaresProblem p;
  std::map<Pair, int> index;
  std::vector<Pair> pair_of;
  AddPairParameters(cf, o, test, &p, &index, &pair_of);
  AddDataRows(d, cf, index, &p);
  const VirtualTestOptions vo = o.virtual_options;
  std::shared_ptr<dem::Progress> direct_progress;  // the direct path: a count of DEM runs
  p.predict = [&d, &base, &predictor, &index, vo, test, &direct_progress](std::size_t i, const std::vector<double>& x) {
    if (direct_progress) direct_progress->Add();
    ParameterSet trial = base;
    const Pair pair = RowPair(d, i);
    CoefficientOf(trial, pair, test) = x[index.at(pair)];
    return predictor ? predictor(d, i, trial) : SimulateRow(d, i, trial, vo);
  };
  LeastSquaresOptions so = o.solver;
  if (so.relative_step == 0) so.relative_step = DefaultRelativeStep(test);
  const bool rows_surrogate =
      !predictor && (o.surrogate == FitOptions::Surrogate::kRows || o.surrogate == FitOptions::Surrogate::kAutomatic);
  RowSurrogateOutcome rs;
  const std::string label = "fit " + std::string(ToString(test));
  // Table half-width: 0.03; 0.1 on the launch ramp, whose distances jitter by
  // a few per cent from one coefficient value to the next (a wider table
  // spans the slope over the jitter), and there the rows are always pooled:
  // the level of each row is the mean of all its DEM runs, which averages the
  // jitter instead of anchoring on one draw of it.
  const bool ramp = test == BenchTest::kLaunchRamp;
  if (rows_surrogate) rs = SolveWithRowSurrogates(p, so, o.surrogate_max_rounds, label, ramp ? 0.1 : 0.03, ramp);
  if (!rs.ok) direct_progress = std::make_shared<dem::Progress>(label, 0.0, "DEM runs");
  const LeastSquaresResult ls = rs.ok ? rs.ls : SolveLeastSquares(p, so);
  if (direct_progress) direct_progress->Finish();

  FitResult r;
  r.test = test;
  r.optimizer = o.solver.optimizer;
  r.interrupted = ls.interrupted;
  r.bootstrap_interrupted = ls.bootstrap_interrupted;
  r.bootstrap_requested = o.solver.bootstrap_samples;
  r.bootstrap_done = ls.bootstrap_done;
  r.model = base.contact.normal_model + "+" + base.contact.rolling_model;
  if (ls.interrupted) {  // nothing here is a fit (LeastSquaresResult::interrupted): no coefficients, no rows
    r.termination = ls.termination;
    r.evaluations = rs.ok ? rs.dem_runs : ls.evaluations;
    r.failed_evaluations = ls.failed_evaluations;
    r.wall_time_s = SecondsSince(t0);
    return r;
  }
  FillCoefficients(d, base, pair_of, cf, ls, &r);
  FillResiduals(d, o, p, ls, &r);
  FillCounts(rs, ls, &r);
  r.wall_time_s = SecondsSince(t0);
  return r;
}

// ---- surrogate ----

namespace {
// The tabulated surrogate refuses a coefficient outside its table (no extrapolation).
double EvaluateInTable(const NaturalCubicSpline& s, double t) {
  if (!(t >= s.x.front() && t <= s.x.back()))
    throw VirtualTestError("surrogate: coefficient " + std::to_string(t) + " outside the table [" +
                           std::to_string(s.x.front()) + ", " + std::to_string(s.x.back()) + "]");
  return s(t);
}
}  // namespace

RowPredictor MakeTabulatedSurrogate(const Dataset& d, const ParameterSet& base, int points, double half_width_rel,
                                    const std::map<Pair, double>& centres, const VirtualTestOptions& vo) {
  if (points < 3) throw std::invalid_argument("surrogate: points must be >= 3");
  if (!(half_width_rel > 0 && half_width_rel < 1)) throw std::invalid_argument("surrogate: half_width_rel in (0, 1)");
  const std::size_t n = d.RowCount();
  auto tables = std::make_shared<std::vector<NaturalCubicSpline>>(n);
  const BenchTest test = d.test;
  std::vector<std::string> errors(n);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < n; ++i) {
    const Pair pair = RowPair(d, i);
    const auto it = centres.find(pair);
    const double c = it != centres.end() ? it->second : CoefficientOf(base, pair, test);
    NaturalCubicSpline& s = (*tables)[i];
    for (int k = 0; k < points; ++k) {
      const double v = c * (1.0 - half_width_rel + 2.0 * half_width_rel * k / (points - 1));
      ParameterSet trial = base;
      CoefficientOf(trial, pair, test) = v;
      try {
        s.y.push_back(SimulateRow(d, i, trial, vo));
        s.x.push_back(v);
      } catch (const std::exception& e) {
        errors[i] = e.what();
        break;
      }
    }
    if (errors[i].empty()) s.Build();
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!errors[i].empty()) throw VirtualTestError("surrogate: row " + std::to_string(i) + ": " + errors[i]);
  return [tables, test](const Dataset& ds, std::size_t row, const ParameterSet& trial) {
    return EvaluateInTable((*tables)[row], CoefficientOf(trial, RowPair(ds, row), test));
  };
}

}  // namespace demcal::calib

#include <filesystem>
namespace demcal::calib {
std::string DefaultBaseParameterSetPath() {
  return DefaultMeasuredParameterSetPath();
}
}  // namespace demcal::calib
