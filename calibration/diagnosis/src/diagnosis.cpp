#include "demcal/calib/diagnosis.hpp"

#include <omp.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <mutex>
#include <numeric>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spline.hpp"
#include "demcal/dem/types.hpp"
#include "demcal/dem/progress.hpp"

namespace demcal::calib {
namespace {

constexpr double kDeg = dem::kPi / 180.0;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Mechanisms without a free parameter are tabulated as DEM variants (catalog flag).
bool IsDemVariantMechanism(const std::string& id) {
  const Mechanism* m = FindMechanism(id);
  return m != nullptr && m->dem_variant;
}

std::string VariantKey(const std::vector<std::string>& mechanisms) {
  std::vector<std::string> v;
  for (const auto& m : mechanisms)
    if (IsDemVariantMechanism(m)) v.push_back(m);
  std::sort(v.begin(), v.end());
  return JoinMechanismList(v);
}


bool Has(const std::vector<std::string>& v, const std::string& id) { return std::find(v.begin(), v.end(), id) != v.end(); }

// A surrogate table of one row: the spline (demcal/calib/spline.hpp) with
// linear extrapolation up to `reach` beyond its end nodes.
struct Spline : NaturalCubicSpline {
  double reach = 0;
  double operator()(double t) const {
    if (x.size() > 1 && t < x.front() - reach) throw VirtualTestError("surrogate: coefficient below the table");
    if (x.size() > 1 && t > x.back() + reach) throw VirtualTestError("surrogate: coefficient above the table");
    return NaturalCubicSpline::operator()(t);
  }
};

// Reduced observable (smooth and nearly flat in the coefficient) and back.
double Reduce(const Dataset& d, std::size_t i, double c, double obs) {
  switch (d.test) {
    case BenchTest::kFreeFall: return obs / ClosedFormRowPrediction(d, i, c);
    case BenchTest::kInclinedPlane: return obs - std::atan(c) / kDeg;
    default: return obs * c / d.launch_ramp[i].release_height_m;
  }
}
double Unreduce(const Dataset& d, std::size_t i, double c, double y) {
  switch (d.test) {
    case BenchTest::kFreeFall: return y * ClosedFormRowPrediction(d, i, c);
    case BenchTest::kInclinedPlane: return y + std::atan(c) / kDeg;
    default: return y * d.launch_ramp[i].release_height_m / c;
  }
}

}  // namespace

ExtendedPredictor DemExtendedPredictor(const VirtualTestOptions& options) {
  return [options](const Dataset& d, std::size_t row, const ParameterSet& trial, const std::vector<std::string>& mechs,
                   const std::map<std::string, double>& params) {
    ParameterSet s = trial;
    VirtualTestOptions o = options;
    ApplyMechanisms(d.test, mechs, params, &s, &o);
    return SimulateRow(d, row, s, o);
  };
}

// ---------------------------------------------------------------- surrogate

// One DEM variant's tables: a spline per row. `built` guards the lazy
// build (DiagnosisSurrogateOptions::lazy_variants); the eager build sets it
// at construction.
struct VariantTables {
  std::vector<std::string> mechanisms;
  std::vector<Spline> rows;
  std::once_flag built;
};

struct DiagnosisSurrogate::Impl {
  Dataset design;
  ParameterSet base;
  VirtualTestOptions vo;
  DiagnosisSurrogateOptions options;
  // variant key -> tables; every variant has its entry from the construction
  // on (the map is never changed afterwards, so lookups need no lock). Mutable:
  // a lazy surrogate builds a variant's tables on its first use.
  mutable std::map<std::string, VariantTables> tables;
  // The design's mechanisms with surrogate hooks: coefficient hooks in
  // catalog order, observable hooks by SurrogateHooks::order (then catalog order).
  std::vector<const Mechanism*> coefficient_hooks, observable_hooks;
  // Per-row DEM calibration factor of each mechanism that has one (1 = the
  // closed form as it is; launch ramp: joint loss effectiveness, viscous factor).
  std::map<std::string, std::vector<double>> calibration;
  mutable std::atomic<int> sims{0};
  mutable std::atomic<double> seconds{0};

  SurrogateRow Row(const Mechanism* m, std::size_t i) const {
    const auto it = calibration.find(m->id);
    return {design, i, base, vo.gravity_m_s2, it == calibration.end() ? 1.0 : it->second[i]};
  }
  double Centre(const DiagnosisSurrogateOptions& o, Pair p) const;  // the table centre of a pair
  void BuildTables(const DiagnosisSurrogateOptions& o, const std::vector<std::vector<std::string>>& variants) const;
  // The variant's tables, built now when the surrogate is lazy and they are not yet.
  const std::vector<Spline>& Tables(const std::string& key) const {
    const auto it = tables.find(key);
    if (it == tables.end()) throw VirtualTestError("surrogate: variant " + key + " not tabulated");
    VariantTables& t = it->second;
    std::call_once(t.built, [&] {  // once per variant; callers of the same variant wait for it
      const auto t0 = std::chrono::steady_clock::now();
      BuildTables(options, {t.mechanisms});
      AddSeconds(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    });
    return t.rows;
  }
  void AddSeconds(double s) const {
    double old = seconds.load();
    while (!seconds.compare_exchange_weak(old, old + s)) {
    }
  }
  void Calibrate(const DiagnosisSurrogateOptions& o, const std::vector<const Mechanism*>& calibrated);
  // Fills the hook lists; returns the mechanisms with a per-row calibration run (catalog order).
  std::vector<const Mechanism*> CollectHooks() {
    std::vector<const Mechanism*> calibrated;
    for (const Mechanism* m : MechanismsFor(design.test)) {
      if (m->surrogate.coefficient) coefficient_hooks.push_back(m);
      if (m->surrogate.observable) observable_hooks.push_back(m);
      if (m->surrogate.calibrate) calibrated.push_back(m);
    }
    std::stable_sort(observable_hooks.begin(), observable_hooks.end(),
                     [](const Mechanism* a, const Mechanism* b) { return a->surrogate.order < b->surrogate.order; });
    return calibrated;
  }

  double Predict(const Dataset& d, std::size_t i, const ParameterSet& trial, const std::vector<std::string>& mechs,
                 const std::map<std::string, double>& params) const {
    if (d.RowCount() != design.RowCount()) throw VirtualTestError("surrogate: dataset does not match the design");
    const std::vector<Spline>& table = Tables(VariantKey(mechs));
    const Pair pair = RowPair(design, i);
    double c = CoefficientOf(trial, pair, design.test);
    // The catalog's surrogate hooks (mechanisms.cpp) of the model's mechanisms.
    for (const Mechanism* m : coefficient_hooks)
      if (Has(mechs, m->id)) c = m->surrogate.coefficient(Row(m, i), params, c);
    double obs = Unreduce(design, i, c, table[i](c));
    for (const Mechanism* m : observable_hooks)
      if (Has(mechs, m->id)) obs = m->surrogate.observable(Row(m, i), params, c, obs);
    return obs;
  }
};

std::vector<double> DiagnosisSurrogate::DefaultNodes(BenchTest test) {
  switch (test) {
    case BenchTest::kFreeFall: return {0.84, 0.92, 1.0, 1.08};
    case BenchTest::kInclinedPlane: return {0.82, 0.91, 1.0, 1.09, 1.18};
    default: return {0.6, 0.8, 1.0, 1.25};
  }
}

namespace {
// Every combination of the test's DEM-variant mechanisms (catalog order, by
// bit mask: {}, {a}, {b}, {a, b}, ...).
std::vector<std::vector<std::string>> AllDemVariants(BenchTest test) {
  std::vector<std::string> ids;
  for (const Mechanism* m : MechanismsFor(test))
    if (m->dem_variant) ids.push_back(m->id);
  std::vector<std::vector<std::string>> variants;
  for (unsigned mask = 0; mask < (1u << ids.size()); ++mask) {
    std::vector<std::string> v;
    for (std::size_t b = 0; b < ids.size(); ++b)
      if (mask & (1u << b)) v.push_back(ids[b]);
    variants.push_back(v);
  }
  return variants;
}
}  // namespace

double DiagnosisSurrogate::Impl::Centre(const DiagnosisSurrogateOptions& o, Pair p) const {
  const auto it = o.centres.find(p);
  return it != o.centres.end() ? it->second : CoefficientOf(base, p, design.test);
}

// The DEM at every (row, variant, node) (rows in parallel), then one spline
// of the reduced observable per row and variant.
void DiagnosisSurrogate::Impl::BuildTables(const DiagnosisSurrogateOptions& o,
                                           const std::vector<std::vector<std::string>>& variants) const {
  const std::vector<double> nodes = o.coefficient_nodes.empty() ? DefaultNodes(design.test) : o.coefficient_nodes;
  const std::size_t n = design.RowCount(), nv = variants.size(), nn = nodes.size();
  std::vector<double> value(n * nv * nn, kNaN);
  std::vector<std::string> err(value.size());
  const ExtendedPredictor dem = DemExtendedPredictor(o.virtual_options);
  dem::Progress progress("diagnose: surrogate tables", static_cast<double>(value.size()), "DEM runs");
#pragma omp parallel for schedule(dynamic)
  for (std::size_t k = 0; k < value.size(); ++k) {
    const std::size_t i = k / (nv * nn), v = (k / nn) % nv, j = k % nn;
    try {
      ParameterSet s = base;
      const Pair p = RowPair(design, i);
      CoefficientOf(s, p, design.test) = Centre(o, p) * nodes[j];
      value[k] = dem(design, i, s, variants[v], {});
    } catch (const std::exception& e) {
      err[k] = e.what();
    }
    progress.Add();
  }
  progress.Finish();
  for (std::size_t k = 0; k < value.size(); ++k)
    if (!err[k].empty()) throw VirtualTestError("surrogate table, row " + std::to_string(k / (nv * nn) + 1) + ": " + err[k]);
  for (std::size_t v = 0; v < nv; ++v) {
    std::vector<Spline> rows(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double cc = Centre(o, RowPair(design, i));
      Spline& s = rows[i];
      for (std::size_t j = 0; j < nn; ++j) {
        const double c = cc * nodes[j];
        s.x.push_back(c);
        s.y.push_back(Reduce(design, i, c, value[(i * nv + v) * nn + j]));
      }
      s.reach = 0.5 * (s.x.back() - s.x.front());
      s.Build();
    }
    tables.at(VariantKey(variants[v])).rows = std::move(rows);
  }
  sims += static_cast<int>(value.size());
}

// Per row, one DEM run at the centre per calibrated mechanism (launch ramp:
// joint loss k = 0.5, model B mu_v = 0.004 s/m); the factor = the DEM's
// change over the plain closed form's (the catalog's `calibrate`).
void DiagnosisSurrogate::Impl::Calibrate(const DiagnosisSurrogateOptions& o,
                                         const std::vector<const Mechanism*>& calibrated) {
  if (calibrated.empty()) return;
  const ExtendedPredictor dem = DemExtendedPredictor(o.virtual_options);
  const std::vector<Spline>& t0 = Tables(VariantKey({}));
  const std::size_t n = design.RowCount(), nc = calibrated.size();
  std::vector<double> dem_obs(nc * n);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t k = 0; k < nc * n; ++k) {
    const std::size_t i = k / nc;
    const Mechanism& m = *calibrated[k % nc];
    ParameterSet s = base;
    const Pair p = RowPair(design, i);
    CoefficientOf(s, p, design.test) = Centre(o, p);
    try {
      dem_obs[k] = dem(design, i, s, {m.id}, {{m.surrogate.calibration_parameter, m.surrogate.calibration_value}});
    } catch (const std::exception&) {
      dem_obs[k] = kNaN;
    }
  }
  for (std::size_t mi = 0; mi < nc; ++mi) {
    const Mechanism& m = *calibrated[mi];
    std::vector<double>& factor = calibration[m.id];
    factor.assign(n, 1.0);
    for (std::size_t i = 0; i < n; ++i) {
      const double c = Centre(o, RowPair(design, i));
      const double d0 = Unreduce(design, i, c, t0[i](c));
      const SurrogateRow row{design, i, base, o.virtual_options.gravity_m_s2, 1.0};
      if (const auto f = m.surrogate.calibrate(row, m.surrogate.calibration_value, c, d0, dem_obs[i * nc + mi]))
        factor[i] = *f;
    }
  }
  sims += int(nc * n);
}

DiagnosisSurrogate::DiagnosisSurrogate(const Dataset& design, const ParameterSet& base,
                                       const DiagnosisSurrogateOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  auto impl = std::make_shared<Impl>();
  impl->design = design;
  impl->base = base;
  impl->vo = o.virtual_options;
  impl->options = o;
  const std::vector<std::vector<std::string>> variants = o.variants.empty() ? AllDemVariants(design.test) : o.variants;
  for (const auto& v : variants) impl->tables[VariantKey(v)].mechanisms = v;
  if (o.lazy_variants) {
    impl->Tables(VariantKey({}));  // the baseline: every fit starts from it, and the calibration runs use it
  } else {
    impl->BuildTables(o, variants);
    for (auto& [key, t] : impl->tables) std::call_once(t.built, [] {});
  }
  impl->Calibrate(o, impl->CollectHooks());
  impl->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  impl_ = impl;
}

void DiagnosisSurrogate::Prepare(const std::vector<std::string>& mechanisms) const {
  impl_->Tables(VariantKey(mechanisms));
}

ExtendedPredictor DiagnosisSurrogate::Predictor() const {
  auto impl = impl_;
  return [impl](const Dataset& d, std::size_t row, const ParameterSet& trial, const std::vector<std::string>& mechs,
                const std::map<std::string, double>& params) { return impl->Predict(d, row, trial, mechs, params); };
}
int DiagnosisSurrogate::simulations() const { return impl_->sims; }
double DiagnosisSurrogate::build_time_s() const { return impl_->seconds; }

void CentreAtClosedFormEstimate(const Dataset& d, ParameterSet* base, DiagnosisSurrogateOptions* so) {
  // The closed-form estimate's known bias per test (docs/calibration.md:
  // tilt lag +2.6 %, launch ramp h/d about +35 %).
  auto centre = [&](double closed_form) {
    switch (d.test) {
      case BenchTest::kFreeFall: return closed_form;
      case BenchTest::kInclinedPlane: return closed_form / 1.026;
      default: return closed_form / 1.35;
    }
  };
  for (const auto& [pair, cf] : ClosedFormEstimates(d)) {
    so->centres[pair] = centre(cf);
    CoefficientOf(*base, pair, d.test) = centre(cf);  // fits start at the table centre
  }
  switch (d.test) {
    case BenchTest::kFreeFall: so->coefficient_nodes = {0.88, 0.94, 1.0, 1.06, 1.12}; break;
    case BenchTest::kInclinedPlane: so->coefficient_nodes = {0.8, 0.9, 1.0, 1.1, 1.2}; break;
    default: so->coefficient_nodes = {0.55, 0.75, 1.0, 1.3, 1.6}; break;
  }
  if (d.test == BenchTest::kFreeFall) {  // restitution <= 1: shift the nodes down if needed
    double top = 0;
    for (const auto& [p, c] : so->centres) top = std::max(top, c * so->coefficient_nodes.back());
    if (top > 0.999)
      for (auto& [p, c] : so->centres) c *= 0.999 / top;
  }
}

// ---------------------------------------------------------------- statistics

namespace {
// Regularized incomplete beta I_x(a, b) (continued fraction, Lentz).
double BetaCf(double a, double b, double x) {
  const double tiny = 1e-300;
  double c = 1, d = 1 - (a + b) * x / (a + 1);
  if (std::abs(d) < tiny) d = tiny;
  d = 1 / d;
  double h = d;
  for (int m = 1; m <= 300; ++m) {
    const double m2 = 2.0 * m;
    double aa = m * (b - m) * x / ((a + m2 - 1) * (a + m2));
    d = 1 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    h *= d * c;
    aa = -(a + m) * (a + b + m) * x / ((a + m2) * (a + m2 + 1));
    d = 1 + aa * d;
    if (std::abs(d) < tiny) d = tiny;
    c = 1 + aa / c;
    if (std::abs(c) < tiny) c = tiny;
    d = 1 / d;
    const double del = d * c;
    h *= del;
    if (std::abs(del - 1) < 1e-14) break;
  }
  return h;
}
double IncompleteBeta(double a, double b, double x) {
  if (x <= 0) return 0;
  if (x >= 1) return 1;
  const double lbt = std::lgamma(a + b) - std::lgamma(a) - std::lgamma(b) + a * std::log(x) + b * std::log1p(-x);
  if (x < (a + 1) / (a + b + 2)) return std::exp(lbt) * BetaCf(a, b, x) / a;
  return 1 - std::exp(lbt) * BetaCf(b, a, 1 - x) / b;
}

std::vector<double> Ranks(const std::vector<double>& v) {
  std::vector<std::size_t> idx(v.size());
  std::iota(idx.begin(), idx.end(), 0);
  std::sort(idx.begin(), idx.end(), [&](auto a, auto b) { return v[a] < v[b]; });
  std::vector<double> r(v.size());
  for (std::size_t i = 0; i < idx.size();) {
    std::size_t j = i;
    while (j + 1 < idx.size() && v[idx[j + 1]] == v[idx[i]]) ++j;
    for (std::size_t k = i; k <= j; ++k) r[idx[k]] = 0.5 * (i + j) + 1;
    i = j + 1;
  }
  return r;
}
double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const double n = a.size();
  const double ma = std::accumulate(a.begin(), a.end(), 0.0) / n, mb = std::accumulate(b.begin(), b.end(), 0.0) / n;
  double sab = 0, saa = 0, sbb = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}
}  // namespace

double FDistributionSurvival(double f, double d1, double d2) {
  if (!(f > 0)) return 1.0;
  return IncompleteBeta(d2 / 2, d1 / 2, d2 / (d2 + d1 * f));
}
double StudentTTwoSidedP(double t, double dof) { return IncompleteBeta(dof / 2, 0.5, dof / (dof + t * t)); }

std::vector<std::string> Covariates(const Dataset& d) {
  std::vector<std::string> c;
  switch (d.test) {
    case BenchTest::kFreeFall:
      c = d.bounce_train ? std::vector<std::string>{"impact_speed_m_s", "bounce"} : std::vector<std::string>{"drop_height_m"};
      break;
    case BenchTest::kInclinedPlane: c = {"added_mass_kg", "tilt_rate_deg_per_s"}; break;
    case BenchTest::kLaunchRamp: c = {"ramp_angle_deg", "release_height_m"}; break;
  }
  if (d.has_trial) c.push_back("trial");
  return c;
}

double CovariateValue(const Dataset& d, std::size_t i, const std::string& c) {
  if (c == "trial") {
    std::optional<int> t;
    if (d.test == BenchTest::kFreeFall) t = d.free_fall[i].trial;
    if (d.test == BenchTest::kInclinedPlane) t = d.inclined_plane[i].trial;
    if (d.test == BenchTest::kLaunchRamp) t = d.launch_ramp[i].trial;
    return t ? *t : double(i);
  }
  if (c == "drop_height_m") return d.free_fall[i].drop_height_m;
  if (c == "bounce") return d.free_fall[i].bounce;
  if (c == "impact_speed_m_s") {  // ballistic speed of the impact that starts the interval: g T_(n-1) / 2
    const auto& r = d.free_fall[i];
    // measured previous interval, else the geometric interpolation from the first
    const double prev = std::isfinite(r.previous_interval_s)
                            ? r.previous_interval_s
                            : r.first_interval_s * std::pow(r.interval_s / r.first_interval_s,
                                                            double(r.bounce - 1 - r.first_bounce) / (r.bounce - r.first_bounce));
    return 0.5 * 9.81 * prev;
  }
  if (c == "added_mass_kg") return d.inclined_plane[i].added_mass_kg;
  if (c == "tilt_rate_deg_per_s") return d.inclined_plane[i].tilt_rate_deg_per_s;
  if (c == "ramp_angle_deg") return d.launch_ramp[i].ramp_angle_deg;
  if (c == "release_height_m") return d.launch_ramp[i].release_height_m;
  throw InputError::Key("", 0, "covariate", c, "unknown");
}

bool ResidualStructure::StructuredExcept(const std::string& covariate) const {
  if (lack_of_fit.significant) return true;
  for (const auto& t : trends)
    if (t.significant && t.covariate != covariate) return true;
  return false;
}

namespace {
// Trend of the residuals rr in one covariate x: F test of a quadratic in the
// standardised covariate against the mean (2 dof), the slope and Spearman's
// rank correlation. `mean` and `ss0`: the residuals' mean and sum of squares
// about it.
TrendTest TrendOf(const std::string& covariate, const std::vector<double>& x, const std::vector<double>& rr,
                  double mean, double ss0, double level) {
  TrendTest t;
  t.covariate = covariate;
  const std::size_t n = rr.size();
  if (n >= 6) {
    const double mx = std::accumulate(x.begin(), x.end(), 0.0) / n;
    double sd = 0;
    for (double v : x) sd += (v - mx) * (v - mx);
    sd = std::sqrt(sd / n);
    if (sd > 0) {
      Eigen::MatrixXd A(n, 3);
      Eigen::VectorXd b(n);
      for (std::size_t k = 0; k < n; ++k) {
        const double z = (x[k] - mx) / sd;
        A(k, 0) = 1;
        A(k, 1) = z;
        A(k, 2) = z * z;
        b(k) = rr[k];
      }
      const Eigen::VectorXd beta = A.colPivHouseholderQr().solve(b);
      const double ss2 = (A * beta - b).squaredNorm();
      const double dof = double(n) - 3.0;
      t.f = ss2 > 0 ? ((ss0 - ss2) / 2.0) / (ss2 / dof) : 0.0;
      t.p_value = FDistributionSurvival(t.f, 2.0, dof);
      double sxy = 0, sxx = 0;
      for (std::size_t k = 0; k < n; ++k) {
        sxy += (x[k] - mx) * (rr[k] - mean);
        sxx += (x[k] - mx) * (x[k] - mx);
      }
      t.slope = sxy / sxx;
      t.spearman = Correlation(Ranks(x), Ranks(rr));
    }
  }
  t.significant = t.p_value < level;
  return t;
}

// The groups of the lack-of-fit test: exact replicates (equal pair and
// settings) when they give enough pure-error dof, else near replicates: rows
// sorted by pair and the first covariate, grouped in fours. Indices into `ok`.
std::vector<std::vector<std::size_t>> LackOfFitGroups(const Dataset& d, const std::vector<std::size_t>& ok,
                                                      const std::vector<std::string>& covs, LackOfFitTest* l) {
  const std::size_t n = ok.size();
  std::map<std::string, std::vector<std::size_t>> groups;
  for (std::size_t k = 0; k < n; ++k) {
    std::ostringstream key;
    key.precision(6);
    key << ToString(RowPair(d, ok[k]));
    for (const auto& c : covs)
      if (c != "trial") key << "," << CovariateValue(d, ok[k], c);
    groups[key.str()].push_back(k);
  }
  int pe_dof = 0;
  for (const auto& [key, g] : groups) pe_dof += int(g.size()) - 1;
  std::vector<std::vector<std::size_t>> gl;
  if (pe_dof >= 5) {
    l->grouping = "replicates";
    for (auto& [key, g] : groups) gl.push_back(g);
    return gl;
  }
  l->grouping = "near_replicates";
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  const auto primary = covs.front();
  // Order by pair, then by the covariates (lexicographic on the first two).
  std::sort(order.begin(), order.end(), [&](auto a, auto b) {
    const Pair pa = RowPair(d, ok[a]), pb = RowPair(d, ok[b]);
    if (pa != pb) return pa < pb;
    return CovariateValue(d, ok[a], primary) < CovariateValue(d, ok[b], primary);
  });
  for (std::size_t k = 0; k < n; k += 4) {
    std::vector<std::size_t> g(order.begin() + k, order.begin() + std::min(n, k + 4));
    if (g.size() == 1 && !gl.empty()) gl.back().push_back(g[0]);
    else gl.push_back(g);
  }
  return gl;
}

// Lack of fit: a one-way ANOVA of the residuals over LackOfFitGroups.
LackOfFitTest LackOfFit(const Dataset& d, const std::vector<std::size_t>& ok, const std::vector<double>& rr,
                        const std::vector<std::string>& covs, double mean, int p, double level) {
  LackOfFitTest l;
  const std::vector<std::vector<std::size_t>> gl = LackOfFitGroups(d, ok, covs, &l);
  double ss_pe = 0, ss_lof = 0;
  int groups_used = 0, dof_pe = 0;
  for (const auto& g : gl) {
    double m = 0;
    for (auto k : g) m += rr[k];
    m /= g.size();
    for (auto k : g) ss_pe += (rr[k] - m) * (rr[k] - m);
    ss_lof += g.size() * (m - mean) * (m - mean);
    dof_pe += int(g.size()) - 1;
    ++groups_used;
  }
  l.groups = groups_used;
  l.pure_error_dof = dof_pe;
  l.lack_of_fit_dof = groups_used - 1 - std::max(0, p - 1);
  l.applicable = dof_pe >= 3 && l.lack_of_fit_dof >= 1 && ss_pe > 0;
  if (l.applicable) {
    l.f = (ss_lof / l.lack_of_fit_dof) / (ss_pe / dof_pe);
    l.p_value = FDistributionSurvival(l.f, l.lack_of_fit_dof, dof_pe);
    l.significant = l.p_value < level;
  }
  return l;
}
}  // namespace

ResidualStructure TestResidualStructure(const Dataset& d, const std::vector<double>& r, int p, double alpha) {
  ResidualStructure s;
  std::vector<std::size_t> ok;
  for (std::size_t i = 0; i < r.size(); ++i)
    if (std::isfinite(r[i])) ok.push_back(i);
  const std::size_t n = ok.size();
  const auto covs = Covariates(d);
  const double level = alpha / double(covs.size() + 1);
  std::vector<double> rr;
  for (auto i : ok) rr.push_back(r[i]);
  const double mean = n ? std::accumulate(rr.begin(), rr.end(), 0.0) / n : 0.0;
  double ss0 = 0;
  for (double v : rr) ss0 += (v - mean) * (v - mean);
  for (const auto& c : covs) {
    std::vector<double> x;
    for (auto i : ok) x.push_back(CovariateValue(d, i, c));
    s.trends.push_back(TrendOf(c, x, rr, mean, ss0, level));
  }
  s.lack_of_fit = LackOfFit(d, ok, rr, covs, mean, p, level);
  s.structured = s.lack_of_fit.significant;
  for (const auto& t : s.trends) s.structured = s.structured || t.significant;
  return s;
}

// ---------------------------------------------------------------- fits

bool DiagnoseOptions::IsValid(std::string* error) const {
  std::ostringstream os;
  if (!(alpha > 0 && alpha < 1)) os << "alpha = " << alpha << ": must be in (0, 1)";
  else if (!(decisive_delta_bic < 0)) os << "decisive_delta_bic = " << decisive_delta_bic << ": must be < 0";
  else if (folds < 2) os << "folds = " << folds << ": must be >= 2";
  else if (max_mechanisms < 1) os << "max_mechanisms = " << max_mechanisms << ": must be >= 1";
  else if (dem_verify_rows < 1) os << "dem_verify_rows = " << dem_verify_rows << ": must be >= 1";
  else if (!(dem_verify_min_gain_fraction > 0 && dem_verify_min_gain_fraction <= 1))
    os << "dem_verify_min_gain_fraction = " << dem_verify_min_gain_fraction << ": must be in (0, 1]";
  else return solver.IsValid(error);
  if (error) *error = os.str();
  return false;
}

namespace {

double RowScale(const Dataset& d, std::size_t i, const std::map<Pair, double>& cf) {
  const double c = cf.at(RowPair(d, i));
  switch (d.test) {
    case BenchTest::kFreeFall: return ClosedFormRowPrediction(d, i, c);
    case BenchTest::kInclinedPlane: return std::atan(c) / kDeg;
    default: return d.launch_ramp[i].release_height_m / c;
  }
}

struct Layout {
  std::vector<Pair> pairs;
  std::vector<std::string> params;
};

// Fits on `rows` (all if empty); returns x (pairs then mechanism parameters).
LeastSquaresResult Solve(const Dataset& d, const ParameterSet& base, const std::vector<std::string>& mechs,
                         const ExtendedPredictor& predictor, const DiagnoseOptions& o, const Layout& lay,
                         const std::vector<double>& x0, const std::vector<std::size_t>& rows, bool uncertainty) {
  const std::map<Pair, double> cf = ClosedFormEstimates(d);
  const auto [lo, hi] = CoefficientBounds(d.test);
  LeastSquaresProblem p;
  for (std::size_t k = 0; k < lay.pairs.size(); ++k)
    p.parameters.push_back({std::string(ToString(lay.pairs[k])), x0[k], lo, hi});
  for (std::size_t k = 0; k < lay.params.size(); ++k) {
    const MechanismParameter* mp = nullptr;
    for (const auto& m : mechs)
      for (const auto& q : FindMechanism(m)->parameters)
        if (q.name == lay.params[k]) mp = &q;
    p.parameters.push_back({lay.params[k], x0[lay.pairs.size() + k], mp->lower, mp->upper});
  }
  std::vector<std::size_t> idx = rows;
  if (idx.empty()) {
    idx.resize(d.RowCount());
    std::iota(idx.begin(), idx.end(), 0);
  }
  for (auto i : idx) {
    p.measured.push_back(RowMeasured(d, i));
    p.scale.push_back(RowScale(d, i, cf));
    std::vector<int> rp{int(std::find(lay.pairs.begin(), lay.pairs.end(), RowPair(d, i)) - lay.pairs.begin())};
    for (std::size_t k = 0; k < lay.params.size(); ++k) rp.push_back(int(lay.pairs.size() + k));
    p.row_parameters.push_back(rp);
  }
  const int threads = o.solver.threads > 0 ? o.solver.threads : omp_get_max_threads();
  auto sets = std::make_shared<std::vector<ParameterSet>>(threads, base);
  p.predict = [&, sets, idx](std::size_t r, const std::vector<double>& x) {
    ParameterSet& s = (*sets)[std::min<int>(omp_get_thread_num(), int(sets->size()) - 1)];
    for (std::size_t k = 0; k < lay.pairs.size(); ++k) CoefficientOf(s, lay.pairs[k], d.test) = x[k];
    std::map<std::string, double> mp;
    for (std::size_t k = 0; k < lay.params.size(); ++k) mp[lay.params[k]] = x[lay.pairs.size() + k];
    return predictor(d, idx[r], s, mechs, mp);
  };
  LeastSquaresOptions so = o.solver;
  so.compute_uncertainty = uncertainty;
  so.bootstrap_samples = 0;
  return SolveLeastSquares(p, so);
}

}  // namespace

namespace {

// The fit's unknowns (pairs, then the mechanisms' parameters) and their
// start: the base set's coefficients and the parameters' start values, or
// those of `start` where it has them.
Layout StartLayout(const Dataset& d, const ParameterSet& base, const std::vector<std::string>& mechs,
                   const ModelFit* start, std::vector<double>* x0) {
  Layout lay;
  for (const auto& [pair, v] : ClosedFormEstimates(d)) lay.pairs.push_back(pair);
  for (Pair p : lay.pairs) {
    double v = CoefficientOf(base, p, d.test);
    if (start && start->coefficient.count(p)) v = start->coefficient.at(p);
    x0->push_back(v);
  }
  for (const auto& m : mechs)
    for (const auto& q : RequireMechanism(m, d.test).parameters) {
      lay.params.push_back(q.name);
      x0->push_back(start && start->parameters.count(q.name) ? start->parameters.at(q.name) : q.start);
    }
  return lay;
}

// The fitted values and standard errors into `f`; a parameter within 1e-3
// of its range of a bound is pinned.
void RecordValues(const Dataset& d, const std::vector<std::string>& mechs, const Layout& lay,
                  const LeastSquaresResult& r, ModelFit* f) {
  for (std::size_t k = 0; k < lay.pairs.size(); ++k) {
    f->coefficient[lay.pairs[k]] = r.x[k];
    f->coefficient_std[lay.pairs[k]] = r.std_error.size() > k ? r.std_error[k] : kNaN;
  }
  for (std::size_t k = 0; k < lay.params.size(); ++k) {
    const std::size_t j = lay.pairs.size() + k;
    f->parameters[lay.params[k]] = r.x[j];
    f->parameter_std[lay.params[k]] = r.std_error.size() > j ? r.std_error[j] : kNaN;
    for (const auto& m : mechs)
      for (const auto& q : RequireMechanism(m, d.test).parameters) {
        if (q.name != lay.params[k]) continue;
        const double tol = 1e-3 * (q.upper - q.lower);
        std::ostringstream os;
        if (r.x[j] <= q.lower + tol) os << q.name << "=" << q.lower;
        else if (r.x[j] >= q.upper - tol) os << q.name << "=" << q.upper;
        if (!os.str().empty()) f->pinned.push_back(os.str());
      }
  }
}

// Residuals, RMSEs and BIC of the full fit into `f`.
void RecordResiduals(const Dataset& d, const LeastSquaresResult& r, ModelFit* f) {
  const std::map<Pair, double> cf = ClosedFormEstimates(d);
  const std::size_t n = d.RowCount();
  f->predicted = r.predicted;
  f->residual.assign(n, kNaN);
  f->relative_residual.assign(n, kNaN);
  double ss_abs = 0, ss_rel = 0;
  int used = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!std::isfinite(r.predicted[i])) continue;
    const double m = RowMeasured(d, i);
    f->residual[i] = r.predicted[i] - m;
    f->relative_residual[i] = f->residual[i] / RowScale(d, i, cf);
    ss_abs += f->residual[i] * f->residual[i];
    ss_rel += f->relative_residual[i] * f->relative_residual[i];
    ++used;
  }
  f->n = used;
  f->k = int(r.x.size());
  f->ssr = ss_rel;
  f->ok = used > f->k + 1;
  f->rmse = used ? std::sqrt(ss_abs / used) : kNaN;
  f->relative_rmse = used ? std::sqrt(ss_rel / used) : kNaN;
  f->bic = used ? used * std::log(std::max(ss_rel, 1e-300) / used) + f->k * std::log(double(used)) : kNaN;
}

// k-fold cross-validation: fold of row i = i mod folds, each refit from the
// full fit's values x; held-out predictions, each fold's values and the
// held-out RMSEs into `f`.
void CrossValidate(const Dataset& d, const ParameterSet& base, const std::vector<std::string>& mechs,
                   const ExtendedPredictor& predictor, const DiagnoseOptions& o, const Layout& lay,
                   const std::vector<double>& x, ModelFit* f) {
  const std::map<Pair, double> cf = ClosedFormEstimates(d);
  const std::size_t n = d.RowCount();
  double ho_abs = 0, ho_rel = 0;
  int ho_n = 0;
  f->heldout_predicted.assign(n, kNaN);
  f->fold_coefficient.assign(o.folds, {});
  f->fold_parameters.assign(o.folds, {});
  for (int fold = 0; fold < o.folds; ++fold) {
    std::vector<std::size_t> train, test;
    for (std::size_t i = 0; i < n; ++i) (int(i % o.folds) == fold ? test : train).push_back(i);
    if (test.empty()) continue;
    const LeastSquaresResult rf = Solve(d, base, mechs, predictor, o, lay, x, train, false);
    ParameterSet s = base;
    for (std::size_t k = 0; k < lay.pairs.size(); ++k) {
      CoefficientOf(s, lay.pairs[k], d.test) = rf.x[k];
      f->fold_coefficient[fold][lay.pairs[k]] = rf.x[k];
    }
    std::map<std::string, double> mp;
    for (std::size_t k = 0; k < lay.params.size(); ++k) mp[lay.params[k]] = rf.x[lay.pairs.size() + k];
    f->fold_parameters[fold] = mp;
    for (auto i : test) {
      try {
        const double pred = predictor(d, i, s, mechs, mp);
        f->heldout_predicted[i] = pred;
        const double e = pred - RowMeasured(d, i);
        ho_abs += e * e;
        ho_rel += std::pow(e / RowScale(d, i, cf), 2);
        ++ho_n;
      } catch (const std::exception&) {
      }
    }
  }
  f->heldout_rmse = ho_n ? std::sqrt(ho_abs / ho_n) : kNaN;
  f->heldout_relative_rmse = ho_n ? std::sqrt(ho_rel / ho_n) : kNaN;
}

}  // namespace

ModelFit FitModel(const Dataset& d, const ParameterSet& base, const std::vector<std::string>& mechs,
                  const ExtendedPredictor& predictor, const DiagnoseOptions& o, const ModelFit* start) {
  ModelFit f;
  f.mechanisms = mechs;
  f.model = base.contact.normal_model + "+" + base.contact.rolling_model;
  for (const auto& m : mechs) f.model += "+" + m;
  std::vector<double> x0;
  const Layout lay = StartLayout(d, base, mechs, start, &x0);
  const LeastSquaresResult r = Solve(d, base, mechs, predictor, o, lay, x0, {}, o.solver.compute_uncertainty);
  f.termination = r.termination;
  RecordValues(d, mechs, lay, r, &f);
  RecordResiduals(d, r, &f);
  CrossValidate(d, base, mechs, predictor, o, lay, r.x, &f);
  f.structure = TestResidualStructure(d, f.relative_residual, f.k, o.alpha);
  return f;
}

// ---------------------------------------------------------------- decision

namespace {

int FreeParameters(const std::vector<std::string>& mechs, BenchTest test) {
  int k = 0;
  for (const auto& m : mechs) k += int(RequireMechanism(m, test).parameters.size());
  return k;
}

// The catalog rows' experiments that tell two mechanisms apart, else a generic one.
std::string NextExperiment(const std::string& a, const std::string& b) {
  const std::string text = TellApartExperiment(a, b);
  return text.empty() ? "vary each covariate on its own at fixed values of the others" : text;
}

// Full-DEM check of the named model `ext` against the baseline `b` on the
// held-out rows that carry most of the surrogate's held-out gain (see
// DiagnoseOptions::dem_verifier).
DemVerification VerifyWithDem(const Dataset& d, const ParameterSet& base, const ModelFit& b, const ModelFit& ext,
                              const DiagnoseOptions& o) {
  DemVerification v;
  v.mechanism = JoinMechanismList(ext.mechanisms);
  v.min_gain_fraction = o.dem_verify_min_gain_fraction;
  const std::map<Pair, double> cf = ClosedFormEstimates(d);
  const std::size_t n = d.RowCount();
  auto rel2 = [&](double pred, std::size_t i) { return std::pow((pred - RowMeasured(d, i)) / RowScale(d, i, cf), 2); };
  std::vector<std::pair<double, std::size_t>> gain;
  for (std::size_t i = 0; i < n; ++i)
    if (std::isfinite(b.heldout_predicted[i]) && std::isfinite(ext.heldout_predicted[i]))
      gain.push_back({rel2(b.heldout_predicted[i], i) - rel2(ext.heldout_predicted[i], i), i});
  std::sort(gain.begin(), gain.end(), [](const auto& x, const auto& y) { return x.first > y.first; });
  const std::size_t m = std::min<std::size_t>(gain.size(), std::size_t(std::max(1, o.dem_verify_rows)));
  for (std::size_t k = 0; k < m; ++k) v.rows.push_back(gain[k].second);
  std::sort(v.rows.begin(), v.rows.end());
  // 2 m DEM runs: each row with its fold's refitted values, baseline and extension.
  std::vector<double> dem(2 * m, kNaN);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t k = 0; k < 2 * m; ++k) {
    const std::size_t i = v.rows[k / 2];
    const ModelFit& f = k % 2 == 0 ? b : ext;
    const int fold = int(i % f.fold_coefficient.size());
    ParameterSet s = base;
    for (const auto& [p, c] : f.fold_coefficient[fold]) CoefficientOf(s, p, d.test) = c;
    try {
      dem[k] = o.dem_verifier(d, i, s, f.mechanisms, f.fold_parameters[fold]);
    } catch (const std::exception&) {
    }
  }
  double sb = 0, se = 0, db = 0, de = 0;
  for (std::size_t k = 0; k < m; ++k) {
    const std::size_t i = v.rows[k];
    ++v.dem_runs, ++v.dem_runs;
    if (!std::isfinite(dem[2 * k]) || !std::isfinite(dem[2 * k + 1])) {
      ++v.failed_runs;
      continue;
    }
    sb += rel2(b.heldout_predicted[i], i);
    se += rel2(ext.heldout_predicted[i], i);
    db += rel2(dem[2 * k], i);
    de += rel2(dem[2 * k + 1], i);
  }
  v.surrogate_gain = sb - se;
  v.dem_gain = db - de;
  v.surrogate_ratio = sb > 0 ? std::sqrt(se / sb) : kNaN;
  v.dem_ratio = db > 0 ? std::sqrt(de / db) : kNaN;
  v.confirmed = v.dem_gain > 0 && v.dem_gain >= v.min_gain_fraction * v.surrogate_gain;
  return v;
}

// Diagnose's stages, in the order they run: fit every single mechanism,
// report pinned fits, pick the best single, extend it (greedy, then the
// pairs the greedy path cannot reach), name the cause or say why not, and
// add the findings that do not depend on the cause.
class Diagnoser {
 public:
  Diagnoser(const Dataset& d, const ParameterSet& base, const ExtendedPredictor& predictor, const DiagnoseOptions& o)
      : d_(d), base_(base), predictor_(predictor), o_(o) {}

  Diagnosis Run() {
    out_.test = d_.test;
    Prepare({});
    out_.baseline = FitModel(d_, base_, {}, predictor_, o_);
    out_.discrepancy_detected = Baseline().structure.structured;
    FitSingles();
    ReportPinned();
    PickBestSingle();
    const bool trial_trend = [&] {
      for (const auto& t : Baseline().structure.trends)
        if (t.covariate == "trial" && t.significant) return true;
      return false;
    }();
    const Candidate& bc = out_.candidates[best_];
    if (!Improves(bc.fit, Baseline())) {
      NoDecisiveSingle();
    } else {
      ModelFit current = bc.fit;
      std::vector<std::string> chosen{bc.mechanism};
      ExtendGreedily(&chosen, &current);
      if (o_.max_mechanisms >= 2) TryUnreachedPairs(&chosen, &current);
      NameCause(chosen, current);
    }
    if (trial_trend) AddTrialDrift();
    AddAirDefaults();
    for (const auto& f : out_.finding_details) out_.findings.push_back(f.text);
    AddAmbiguity();
    return out_;
  }

 private:
  const ModelFit& Baseline() const { return out_.baseline; }
  void Prepare(const std::vector<std::string>& mechanisms) const {
    if (o_.prepare_model) o_.prepare_model(mechanisms);
  }

  // Decisive against `ref`: inside the physical ranges, BIC lower by more
  // than decisive_delta_bic and a better held-out error.
  bool Improves(const ModelFit& ext, const ModelFit& ref) const {
    return ext.ok && ext.pinned.empty() && ext.bic - ref.bic < o_.decisive_delta_bic &&
           ext.heldout_relative_rmse < ref.heldout_relative_rmse;
  }

  Candidate MakeCandidate(std::string name, const std::vector<std::string>& mechanisms, const ModelFit* start) const {
    Candidate c;
    c.mechanism = std::move(name);
    Prepare(mechanisms);
    c.fit = FitModel(d_, base_, mechanisms, predictor_, o_, start);
    c.delta_bic = c.fit.bic - Baseline().bic;
    c.heldout_rmse = c.fit.heldout_rmse;
    c.rmse = c.fit.rmse;
    c.removes_structure = !c.fit.structure.structured;
    return c;
  }

  void FitSingles() {
    for (const Mechanism* m : MechanismsFor(d_.test)) out_.candidates.push_back(MakeCandidate(m->id, {m->id}, &Baseline()));
    // Singles by BIC, lowest first.
    order_.resize(out_.candidates.size());
    std::iota(order_.begin(), order_.end(), 0);
    std::sort(order_.begin(), order_.end(),
              [&](auto x, auto y) { return out_.candidates[x].fit.bic < out_.candidates[y].fit.bic; });
  }

  // A single whose best fit sits at a physical bound is a finding about the
  // baseline, not a cause. Reported when the baseline's residuals are
  // structured (a pinned parameter on clean data is only noise around the bound).
  void ReportPinned() {
    for (std::size_t k : order_) {
      const Candidate& c = out_.candidates[k];
      if (c.fit.pinned.empty() || !Baseline().structure.structured) continue;
      for (const std::string& pin : c.fit.pinned) {
        Finding f;
        f.kind = "pinned_at_bound";
        f.mechanism = c.mechanism;
        f.size = std::stod(pin.substr(pin.find('=') + 1));
        f.p_value = kNaN;
        std::string next = RequireMechanism(c.mechanism, d_.test).pinned_next_step;
        if (next.empty()) next = "check the baseline's own assumptions on this covariate";
        f.text = c.mechanism + ": the best fit puts " + pin.substr(0, pin.find('=')) + " at its physical bound " +
                 pin.substr(pin.find('=') + 1) + " (delta BIC " + std::to_string(c.delta_bic) +
                 "; the baseline's residuals are structured): a best fit past a physical bound is a finding about the "
                 "baseline, not a cause; " + next;
        out_.finding_details.push_back(f);
      }
    }
  }

  // Best single by BIC among those fitted inside their physical ranges; a
  // rival with fewer free parameters within parsimony_bic wins.
  void PickBestSingle() {
    best_ = order_.front();
    for (std::size_t k : order_)
      if (out_.candidates[k].fit.pinned.empty()) {
        best_ = k;
        break;
      }
    for (std::size_t k : order_) {
      const Candidate& r = out_.candidates[k];
      if (k == best_ || !r.fit.pinned.empty()) continue;
      if (r.fit.bic - out_.candidates[best_].fit.bic < o_.parsimony_bic &&
          FreeParameters({r.mechanism}, d_.test) < FreeParameters({out_.candidates[best_].mechanism}, d_.test))
        best_ = k;
    }
  }

  void NoDecisiveSingle() {
    if (!Baseline().structure.structured) {
      out_.cause = "none";
      out_.reason = "no residual structure (trend and lack-of-fit tests) and no mechanism lowers the BIC by more than " +
                    std::to_string(-o_.decisive_delta_bic) + " with a better held-out error";
    } else {
      out_.cause = "unexplained";
      out_.reason = "the baseline residuals are structured but no catalog mechanism gives decisive evidence";
    }
  }

  // Adds the mechanism that improves the current model most, while one does
  // and fewer than max_mechanisms are chosen.
  void ExtendGreedily(std::vector<std::string>* chosen, ModelFit* current) {
    while (int(chosen->size()) < o_.max_mechanisms) {
      std::optional<Candidate> add;
      for (const Mechanism* m : MechanismsFor(d_.test)) {
        if (Has(*chosen, m->id)) continue;
        std::vector<std::string> ms = *chosen;
        ms.push_back(m->id);
        Candidate c = MakeCandidate(JoinMechanismList(ms), ms, current);
        const bool better = Improves(c.fit, *current) && (!add || c.fit.bic < add->fit.bic);
        out_.candidates.push_back(c);
        if (better) add = c;
      }
      if (!add) break;
      *chosen = add->fit.mechanisms;
      *current = add->fit;
    }
  }

  // Pairs the greedy path cannot reach: a single with a free parameter
  // (e.g. the free-exponent restitution law) can mimic two fixed-physics
  // mechanisms (air drag + Kuwabara-Kono) and block them. Every pair not
  // yet tried whose fit is decisive against the baseline and against each
  // of its own singles replaces the choice when its BIC is lower.
  void TryUnreachedPairs(std::vector<std::string>* chosen, ModelFit* current) {
    const auto singles = MechanismsFor(d_.test);
    auto single_fit = [&](const std::string& id) -> const ModelFit* {
      for (const auto& c : out_.candidates)
        if (c.mechanism == id) return &c.fit;
      return nullptr;
    };
    for (std::size_t a = 0; a < singles.size(); ++a)
      for (std::size_t q = a + 1; q < singles.size(); ++q) {
        const std::vector<std::string> ms{singles[a]->id, singles[q]->id};
        bool tried = false;
        for (const auto& c : out_.candidates) {
          const auto m = c.fit.mechanisms;
          tried = tried || (m.size() == 2 && Has(m, ms[0]) && Has(m, ms[1]));
        }
        if (tried) continue;
        Candidate c = MakeCandidate(JoinMechanismList(ms), ms, &Baseline());
        const ModelFit* fa = single_fit(ms[0]);
        const ModelFit* fb = single_fit(ms[1]);
        const bool qualifies =
            Improves(c.fit, Baseline()) && fa && fb && Improves(c.fit, *fa) && Improves(c.fit, *fb);
        out_.candidates.push_back(c);
        if (qualifies && c.fit.bic < current->bic) {
          *chosen = c.fit.mechanisms;
          *current = c.fit;
        }
      }
  }

  // The chosen extension is named the cause unless it leaves structure and
  // most of the held-out error, or the full DEM does not confirm its gain.
  void NameCause(const std::vector<std::string>& chosen, const ModelFit& current) {
    const ModelFit& b = Baseline();
    const double ratio = current.heldout_relative_rmse / b.heldout_relative_rmse;
    const bool structure_left = current.structure.StructuredExcept("trial");
    if (structure_left && !(ratio <= o_.most_heldout_ratio)) {
      PartialExtension(chosen, ratio);
    } else if (o_.dem_verifier &&
               !(out_.dem_verification = VerifyWithDem(d_, base_, b, current, o_))->confirmed) {
      SurrogateStructure(chosen, current, ratio);
    } else {
      out_.causes = chosen;
      out_.cause = JoinMechanismList(chosen);
      out_.extended = current;
      out_.reason = "decisive: delta BIC " + std::to_string(current.bic - b.bic) + ", held-out RMSE ratio " +
                    std::to_string(ratio) +
                    (structure_left ? " (<= " + std::to_string(o_.most_heldout_ratio) +
                                          ": it removes most of the held-out error; the remaining structure is in findings)"
                                    : ", no residual structure left");
      AddRemainingStructure(current);
    }
  }

  void PartialExtension(const std::vector<std::string>& chosen, double ratio) {
    out_.cause = "unexplained";
    out_.reason = "the best extension (" + JoinMechanismList(chosen) +
                  ") lowers the BIC but leaves structured residuals and removes only part of the held-out error "
                  "(held-out RMSE ratio " + std::to_string(ratio) + " > " + std::to_string(o_.most_heldout_ratio) +
                  "): no catalog mechanism explains the data";
    Finding f;
    f.kind = "partial_extension";
    f.mechanism = JoinMechanismList(chosen);
    f.size = ratio;
    f.p_value = kNaN;
    f.text = f.mechanism + " lowers the held-out error to " + std::to_string(ratio) +
             " of the baseline's but leaves structure: part of the effect may be this mechanism, the rest is "
             "outside the catalog";
    out_.finding_details.push_back(f);
  }

  // The gain is not the data's: re-simulated with the full DEM, the named
  // model does not beat the baseline on the rows that carried the
  // surrogate's gain. The structure is the surrogate's (its interpolation
  // between DEM runs), not a cause.
  void SurrogateStructure(const std::vector<std::string>& chosen, const ModelFit& current, double ratio) {
    const ModelFit& b = Baseline();
    const DemVerification& v = *out_.dem_verification;
    out_.cause = b.structure.structured ? "unexplained" : "none";
    std::ostringstream os;
    os.precision(3);
    os << JoinMechanismList(chosen) << " passed the rule on the surrogate (delta BIC " << current.bic - b.bic
       << ", held-out RMSE ratio " << ratio << ") but the full DEM on the " << v.rows.size()
       << " held-out rows that carried its gain confirms " << (v.surrogate_gain > 0 ? v.dem_gain / v.surrogate_gain : 0.0)
       << " of it (rule: >= " << v.min_gain_fraction << "; held-out RMSE ratio on those rows " << v.surrogate_ratio
       << " surrogate, " << v.dem_ratio << " DEM)";
    out_.reason = os.str() + ": the structure is the surrogate's, not a cause";
    Finding f;
    f.kind = "surrogate_structure";
    f.mechanism = JoinMechanismList(chosen);
    f.size = v.surrogate_gain > 0 ? v.dem_gain / v.surrogate_gain : 0.0;
    f.p_value = kNaN;
    f.text = os.str() + ": the surrogate (per-row tables of DEM runs) differs from the DEM where this extension "
                        "gained; no cause is named. Next: denser surrogate tables (more coefficient nodes) or a "
                        "fit on the full DEM";
    out_.finding_details.push_back(f);
  }

  // Remaining structure after the named cause (covariate, size).
  void AddRemainingStructure(const ModelFit& current) {
    for (const auto& t : current.structure.trends) {
      if (!t.significant || t.covariate == "trial") continue;
      double lo = 1e300, hi = -1e300;
      for (std::size_t i = 0; i < d_.RowCount(); ++i) {
        const double x = CovariateValue(d_, i, t.covariate);
        lo = std::min(lo, x);
        hi = std::max(hi, x);
      }
      Finding f;
      f.kind = "remaining_structure";
      f.covariate = t.covariate;
      f.size = t.slope;
      f.size_relative = t.slope * (hi - lo);
      f.p_value = t.p_value;
      f.mechanism = out_.cause;
      std::ostringstream os;
      os.precision(3);
      os << "after " << out_.cause << " the relative residuals still trend with " << t.covariate << ": slope "
         << t.slope << " per unit (" << 100 * f.size_relative << " % over the data's range), p = " << t.p_value
         << "; next: the real law differs from the catalog's shape (e.g. a free exponent, a lab's air not the "
            "default), measure over a wider range of "
         << t.covariate;
      f.text = os.str();
      out_.finding_details.push_back(f);
    }
    if (current.structure.lack_of_fit.significant) {
      Finding f;
      f.kind = "remaining_structure";
      f.covariate = "lack_of_fit";
      f.size = current.structure.lack_of_fit.f;
      f.p_value = current.structure.lack_of_fit.p_value;
      f.mechanism = out_.cause;
      f.text = "after " + out_.cause + " a lack-of-fit test between (near) replicates is still significant (F = " +
               std::to_string(f.size) + "): rows at equal settings differ more than the noise";
      out_.finding_details.push_back(f);
    }
  }

  void AddTrialDrift() {
    Finding f;
    f.kind = "trial_drift";
    f.covariate = "trial";
    for (const auto& t : Baseline().structure.trends)
      if (t.covariate == "trial") {
        f.size = t.slope;
        f.p_value = t.p_value;
      }
    f.text =
        "the baseline residuals drift with trial order (a trend with the trial number): outside the catalog; look for "
        "wear, temperature or a change of operator or set-up during the series";
    out_.finding_details.push_back(f);
  }

  // Air drag named with air properties the sidecar did not give.
  void AddAirDefaults() {
    if (!Has(out_.causes, "air_drag")) return;
    std::string air;
    for (const auto& v : d_.defaulted)
      if (v.rfind("air.", 0) == 0) air += (air.empty() ? "" : "; ") + v;
    if (air.empty()) return;
    Finding f;
    f.kind = "defaults";
    f.mechanism = "air_drag";
    f.p_value = kNaN;
    f.text = "air_drag is named with air properties the dataset's sidecar does not give (" + air +
             "): put the lab's air density and viscosity in dataset.toml [air] and rerun";
    out_.finding_details.push_back(f);
  }

  // Ambiguity between the best single and its closest rival.
  void AddAmbiguity() {
    if (!out_.extended || order_.size() <= 1) return;
    const std::string named = out_.causes.front();
    for (std::size_t k : order_) {
      const Candidate& r = out_.candidates[k];
      if (r.mechanism == named || Has(out_.causes, r.mechanism)) continue;
      if (r.fit.bic - out_.candidates[best_].fit.bic < o_.ambiguity_bic && Improves(r.fit, Baseline())) {
        out_.ambiguous_with.push_back(r.mechanism);
        out_.next_experiment = NextExperiment(named, r.mechanism);
      }
      break;
    }
  }

  const Dataset& d_;
  const ParameterSet& base_;
  const ExtendedPredictor& predictor_;
  const DiagnoseOptions& o_;
  Diagnosis out_;
  std::vector<std::size_t> order_;  // the singles, lowest BIC first
  std::size_t best_ = 0;            // the best single (index into out_.candidates)
};

}  // namespace

Diagnosis Diagnose(const Dataset& d, const ParameterSet& base, const ExtendedPredictor& predictor,
                   const DiagnoseOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw InputError::Key("", 0, "diagnose", "", err);
  if (!d.has_measured) throw InputError::File(d.csv_path, 0, "the diagnosis needs the measured column");
  if (d.RowCount() < 12) throw InputError::File(d.csv_path, 0, "the diagnosis needs at least 12 rows");
  return Diagnoser(d, base, predictor, o).Run();
}

// ---------------------------------------------------------------- output

namespace {
nlohmann::json FitJson(const ModelFit& f, BenchTest test) {
  nlohmann::json params, stdj;
  for (const auto& [p, v] : f.coefficient) params[std::string(ToString(p))][std::string(FittedCoefficientName(test))] = v;
  for (const auto& [p, v] : f.coefficient_std)
    stdj[std::string(ToString(p))][std::string(FittedCoefficientName(test))] = std::isfinite(v) ? nlohmann::json(v) : nlohmann::json();
  nlohmann::json mech = nlohmann::json::object();
  for (const auto& [k, v] : f.parameters) mech[k] = v;
  params["mechanisms"] = mech;
  nlohmann::json trends = nlohmann::json::array();
  for (const auto& t : f.structure.trends)
    trends.push_back({{"covariate", t.covariate}, {"f", t.f}, {"p_value", t.p_value}, {"slope", t.slope},
                      {"spearman", t.spearman}, {"significant", t.significant}});
  const auto& l = f.structure.lack_of_fit;
  return {{"model", f.model},
          {"mechanisms", f.mechanisms},
          {"params", params},
          {"std", stdj},
          {"rmse", f.rmse},
          {"relative_rmse", f.relative_rmse},
          {"bic", f.bic},
          {"k", f.k},
          {"n", f.n},
          {"heldout_rmse", f.heldout_rmse},
          {"heldout_relative_rmse", f.heldout_relative_rmse},
          {"residual_structure",
           {{"structured", f.structure.structured},
            {"trends", trends},
            {"lack_of_fit",
             {{"grouping", l.grouping}, {"applicable", l.applicable}, {"groups", l.groups}, {"f", l.f},
              {"p_value", l.p_value}, {"dof", {l.lack_of_fit_dof, l.pure_error_dof}}, {"significant", l.significant}}}}}};
}
}  // namespace

namespace {
nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); }

nlohmann::json FindingsJson(const Diagnosis& d) {
  nlohmann::json findings = nlohmann::json::array();
  for (const auto& f : d.finding_details)
    findings.push_back({{"kind", f.kind}, {"covariate", f.covariate}, {"size", Num(f.size)},
                        {"size_relative", Num(f.size_relative)}, {"p_value", Num(f.p_value)},
                        {"mechanism", f.mechanism}, {"text", f.text}});
  return findings;
}

// The named model's gain over the baseline (null without a named model).
nlohmann::json GainJson(const Diagnosis& d) {
  if (!d.extended) return nullptr;
  nlohmann::json change;
  for (const auto& [p, v] : d.extended->coefficient)
    change[std::string(ToString(p))] = {{"baseline", d.baseline.coefficient.at(p)},
                                        {"extended", v},
                                        {"change", v - d.baseline.coefficient.at(p)}};
  return {{"rmse_ratio", d.extended->rmse / d.baseline.rmse},
          {"delta_bic", d.extended->bic - d.baseline.bic},
          {"heldout_rmse_ratio", d.extended->heldout_relative_rmse / d.baseline.heldout_relative_rmse},
          {"heldout_abs_rmse_ratio", d.extended->heldout_rmse / d.baseline.heldout_rmse},
          {"coefficient_change", change}};
}

nlohmann::json CandidatesJson(const Diagnosis& d) {
  nlohmann::json c = nlohmann::json::array();
  for (const auto& k : d.candidates)
    c.push_back({{"mechanism", k.mechanism}, {"delta_bic", k.delta_bic}, {"heldout_rmse", k.heldout_rmse},
                 {"heldout_relative_rmse", k.fit.heldout_relative_rmse},
                 {"rmse", k.rmse}, {"removes_structure", k.removes_structure}, {"pinned_at_bound", k.fit.pinned},
                 {"params", FitJson(k.fit, d.test)["params"]}});
  return c;
}

// The free-shape law's exponent with its interval, and whether the
// viscoelastic 1/5 lies inside it (the last restitution_power_law candidate;
// nullopt when there is none).
std::optional<nlohmann::json> RestitutionExponentJson(const Diagnosis& d) {
  std::optional<nlohmann::json> out;
  for (const auto& k : d.candidates) {
    const auto it = k.fit.parameters.find(kMechRestitutionExponent);
    if (it == k.fit.parameters.end() || k.mechanism != "restitution_power_law") continue;
    const double sd = k.fit.parameter_std.count(kMechRestitutionExponent) ? k.fit.parameter_std.at(kMechRestitutionExponent)
                                                                          : kNaN;
    const double t = StudentTQuantile(0.975, std::max(k.fit.n - k.fit.k, 1));
    const double lo = it->second - t * sd, hi = it->second + t * sd;
    out = nlohmann::json{{"value", it->second},
                         {"std", Num(sd)},
                         {"ci95", {Num(lo), Num(hi)}},
                         {"kuwabara_kono_0_2_inside", std::isfinite(sd) && lo <= 0.2 && 0.2 <= hi},
                         {"pinned_at_bound", !k.fit.pinned.empty()},
                         {"delta_bic", k.delta_bic}};
  }
  return out;
}

nlohmann::json DemVerificationJson(const Diagnosis& d) {
  if (!d.dem_verification) return nullptr;
  const DemVerification& v = *d.dem_verification;
  std::vector<std::size_t> rows;
  for (auto i : v.rows) rows.push_back(i + 1);
  return {{"mechanism", v.mechanism},
          {"rows", rows},
          {"dem_runs", v.dem_runs},
          {"failed_rows", v.failed_runs},
          {"surrogate_heldout_gain", Num(v.surrogate_gain)},
          {"dem_heldout_gain", Num(v.dem_gain)},
          {"surrogate_heldout_rmse_ratio", Num(v.surrogate_ratio)},
          {"dem_heldout_rmse_ratio", Num(v.dem_ratio)},
          {"min_gain_fraction", v.min_gain_fraction},
          {"confirmed", v.confirmed}};
}
}  // namespace

std::string DiagnosisToJson(const Diagnosis& d, const Dataset& ds) {
  nlohmann::json j;
  j["test"] = std::string(ToString(d.test));
  j["data"] = ds.csv_path;
  j["n"] = ds.RowCount();
  j["baseline"] = FitJson(d.baseline, d.test);
  j["discrepancy_detected"] = d.discrepancy_detected;
  j["cause"] = d.cause;
  j["causes"] = d.causes;
  j["reason"] = d.reason;
  j["findings"] = FindingsJson(d);
  j["defaulted"] = ds.defaulted;
  j["extended"] = d.extended ? FitJson(*d.extended, d.test) : nlohmann::json(nullptr);
  j["gain"] = GainJson(d);
  j["candidates"] = CandidatesJson(d);
  if (const auto e = RestitutionExponentJson(d)) j["restitution_exponent"] = *e;
  j["dem_verification"] = DemVerificationJson(d);
  if (!d.ambiguous_with.empty()) {
    j["ambiguous_with"] = d.ambiguous_with;
    j["next_experiment"] = d.next_experiment;
  }
  return j.dump(2);
}

std::string ResidualCsv(const Diagnosis& d, const Dataset& ds) {
  std::ostringstream os;
  os.precision(10);
  const auto covs = Covariates(ds);
  os << "row,pair";
  for (const auto& c : covs) os << "," << c;
  os << ",measured,baseline_predicted,baseline_relative_residual,extended_predicted,extended_relative_residual\n";
  for (std::size_t i = 0; i < ds.RowCount(); ++i) {
    os << i + 1 << "," << ToString(RowPair(ds, i));
    for (const auto& c : covs) os << "," << CovariateValue(ds, i, c);
    os << "," << RowMeasured(ds, i) << "," << d.baseline.predicted[i] << "," << d.baseline.relative_residual[i] << ",";
    if (d.extended) os << d.extended->predicted[i] << "," << d.extended->relative_residual[i];
    else os << ",";
    os << "\n";
  }
  return os.str();
}

bool DemCheckByDefault(BenchTest test) { return test != BenchTest::kLaunchRamp; }

}  // namespace demcal::calib
