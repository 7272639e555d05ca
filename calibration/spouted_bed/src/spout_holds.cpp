// U_ms from holds: see spout_holds.hpp and docs/spouted_bed.md
// section 9.
#include "demcal/calib/spout_holds.hpp"
#include "json_number.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <nlopt.hpp>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/dem/durable_file.hpp"

namespace demcal::calib {
namespace {

void Log(const HoldStudyOptions& o, const std::string& s) {
  if (o.log) o.log(s);
}

// Temporary name, fsync, rename, fsync of the folder (dem/durable_file.hpp).
void WriteAtomically(const std::string& path, const std::string& text) { dem::WriteFileAtomically(path, text); }

double NumOrNaN(const nlohmann::json& j) { return j.is_number() ? j.get<double>() : kHoldNaN; }

double MeanOf(const std::vector<double>& v, std::size_t a, std::size_t b) {
  double s = 0;
  for (std::size_t i = a; i < b; ++i) s += v[i];
  return s / static_cast<double>(b - a);
}
double SeOf(const std::vector<double>& v, std::size_t a, std::size_t b, double mean) {
  const std::size_t n = b - a;
  if (n < 2) return kHoldNaN;
  double s = 0;
  for (std::size_t i = a; i < b; ++i) s += (v[i] - mean) * (v[i] - mean);
  return std::sqrt(s / static_cast<double>(n - 1) / static_cast<double>(n));
}

// Softplus log(1 + exp(x)) without overflow.
double Softplus(double x) { return x > 0 ? x + std::log1p(std::exp(-x)) : std::log1p(std::exp(x)); }
double Sigmoid(double x) { return x >= 0 ? 1 / (1 + std::exp(-x)) : std::exp(x) / (1 + std::exp(x)); }

// Negative log-likelihood of the logistic model with slope b = 1/s and
// midpoint mu: sum over holds of softplus(-z) for spouting, softplus(z) for
// not spouting, z = b (u - mu).
struct NllData {
  const std::vector<double>* u;
  const std::vector<int>* y;
  double mu;
};
double Nll(const std::vector<double>& u, const std::vector<int>& y, double mu, double b, double* grad_b) {
  double f = 0, g = 0;
  for (std::size_t i = 0; i < u.size(); ++i) {
    const double d = u[i] - mu, z = b * d;
    if (y[i]) {
      f += Softplus(-z);
      g += -(1 - Sigmoid(z)) * d;
    } else {
      f += Softplus(z);
      g += Sigmoid(z) * d;
    }
  }
  if (grad_b) *grad_b = g;
  return f;
}
double NllObjective(unsigned n, const double* x, double* grad, void* data) {
  (void)n;
  const auto* d = static_cast<const NllData*>(data);
  double gb = 0;
  const double f = Nll(*d->u, *d->y, d->mu, x[0], grad ? &gb : nullptr);
  if (grad) grad[0] = gb;
  return f;
}

// Firth's penalty (Firth 1993, Biometrika 80, 27; for logistic regression
// Heinze & Schemper 2002, Stat. Med. 21, 2409): -0.5 log det I, with I the
// Fisher information of (alpha, beta) in logit = alpha + beta u, i.e.
// sum w [1 u; u u^2], w = p (1 - p). It keeps the estimates finite for
// separated holds and is what the profile interval is built on.
double FirthPenalty(const std::vector<double>& u, double mu, double b) {
  double sw = 0, swu = 0;
  for (double x : u) {
    const double p = Sigmoid(b * (x - mu));
    const double w = p * (1 - p);
    sw += w;
    swu += w * x;
  }
  if (!(sw > 0)) return 1e300;
  const double ubar = swu / sw;
  double sww = 0;
  for (double x : u) {
    const double p = Sigmoid(b * (x - mu));
    sww += p * (1 - p) * (x - ubar) * (x - ubar);
  }
  const double det = sw * sww;
  return det > 0 ? -0.5 * std::log(det) : 1e300;
}
struct PenData {
  const std::vector<double>* u;
  const std::vector<int>* y;
  double mu;
};
double PenObjective(unsigned, const double* x, double*, void* data) {
  const auto* d = static_cast<const PenData*>(data);
  const double b = std::exp(x[0]);
  return Nll(*d->u, *d->y, d->mu, b, nullptr) + FirthPenalty(*d->u, d->mu, b);
}

// min over b in [1/s_max, 1/s_min] of the NLL at fixed mu (convex in b: the
// logistic NLL is convex in the linear predictor b u - b mu, which is linear in
// b at fixed mu). NLopt MMA with the analytic gradient.
double ProfileNll(const std::vector<double>& u, const std::vector<int>& y, double mu, const TransitionFitOptions& o,
                  double* b_out) {
  const double lo = 1.0 / o.s_max_m_s, hi = 1.0 / o.s_min_m_s;
  if (o.firth) {
    // Not convex in b: a log grid, then NLopt subplex (bounded) from its best point.
    PenData data{&u, &y, mu};
    const double l0 = std::log(lo), l1 = std::log(hi);
    double best_l = l0, best = 1e300;
    for (int i = 0; i <= 24; ++i) {
      const double l = l0 + (l1 - l0) * i / 24;
      const double f = PenObjective(1, &l, nullptr, &data);
      if (f < best) best = f, best_l = l;
    }
    nlopt::opt opt(nlopt::LN_SBPLX, 1);
    opt.set_lower_bounds(std::vector<double>{l0});
    opt.set_upper_bounds(std::vector<double>{l1});
    opt.set_min_objective(PenObjective, &data);
    opt.set_xtol_abs(1e-6);
    opt.set_initial_step(std::vector<double>{(l1 - l0) / 24});
    opt.set_maxeval(200);
    std::vector<double> x{best_l};
    double f = best;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      x[0] = best_l;
      f = best;
    }
    if (f > best) f = best, x[0] = best_l;
    if (b_out) *b_out = std::exp(x[0]);
    return f;
  }
  NllData data{&u, &y, mu};
  // Start from the better of the two bounds and a middle value (convex, so any
  // start converges; this only saves iterations).
  double best_b = lo, best = Nll(u, y, mu, lo, nullptr);
  for (double b : {std::sqrt(lo * hi), hi}) {
    const double f = Nll(u, y, mu, b, nullptr);
    if (f < best) best = f, best_b = b;
  }
  nlopt::opt opt(nlopt::LD_MMA, 1);
  opt.set_lower_bounds(std::vector<double>{lo});
  opt.set_upper_bounds(std::vector<double>{hi});
  opt.set_min_objective(NllObjective, &data);
  opt.set_xtol_rel(1e-8);
  opt.set_ftol_abs(1e-12);
  opt.set_maxeval(200);
  std::vector<double> x{best_b};
  double f = best;
  try {
    opt.optimize(x, f);
  } catch (const std::exception&) {
    // roundoff_limited and similar: keep the best point NLopt reached
    x[0] = best_b;
    f = best;
  }
  if (f > best) f = best, x[0] = best_b;
  if (b_out) *b_out = x[0];
  return f;
}

}  // namespace

const char* HoldClassName(HoldClass c) {
  return c == HoldClass::kSpouting ? "spouting" : c == HoldClass::kNotSpouting ? "not_spouting" : "undecided";
}
HoldClass ParseHoldClass(const std::string& name) {
  if (name == "spouting") return HoldClass::kSpouting;
  if (name == "not_spouting") return HoldClass::kNotSpouting;
  if (name == "undecided") return HoldClass::kUndecided;
  throw std::invalid_argument("hold class must be spouting, not_spouting or undecided: " + name);
}

Stationarity StationarityCheck(const std::vector<double>& v, double z, double abs_tolerance) {
  Stationarity s;
  const std::size_t h = v.size() / 2;
  s.blocks_per_half = static_cast<int>(h);
  if (h < 2) return s;
  const std::size_t b0 = v.size() - h;  // odd: the middle block is left out
  s.mean_first = MeanOf(v, 0, h);
  s.mean_second = MeanOf(v, b0, v.size());
  s.se_first = SeOf(v, 0, h, s.mean_first);
  s.se_second = SeOf(v, b0, v.size(), s.mean_second);
  const double tol = z * std::sqrt(s.se_first * s.se_first + s.se_second * s.se_second) + abs_tolerance;
  s.stationary = std::abs(s.mean_first - s.mean_second) <= tol;
  return s;
}

// A criterion is decided when its window is stationary, or when it drifts
// but both halves, with their z-standard-error bands, lie on the same side
// of the threshold: the drift cannot change the answer. (A settled bed
// creeps: its channel solid fraction moves by 1e-3 between halves with a
// standard error of 1e-4, a failed stationarity check on a value far from
// any threshold.)
bool Decided(const Stationarity& s, double threshold, double z) {
  if (s.stationary) return true;
  if (!std::isfinite(threshold) || s.blocks_per_half < 2) return false;
  const double lo = std::min(s.mean_first - z * s.se_first, s.mean_second - z * s.se_second);
  const double hi = std::max(s.mean_first + z * s.se_first, s.mean_second + z * s.se_second);
  return lo > threshold || hi < threshold;
}

std::array<HoldCriterionResult, 3> ClassifyHold(const std::vector<HoldBlock>& blocks, int window_blocks,
                                                double window_channel_solid_fraction, const HoldThresholds& t) {
  if (window_blocks < 1 || window_blocks > static_cast<int>(blocks.size()))
    throw std::invalid_argument("ClassifyHold: window of " + std::to_string(window_blocks) + " blocks, " +
                                std::to_string(blocks.size()) + " blocks recorded");
  const std::size_t a = blocks.size() - static_cast<std::size_t>(window_blocks);
  std::vector<double> h, c, dp;
  for (std::size_t i = a; i < blocks.size(); ++i) {
    h.push_back(blocks[i].fountain_height_m);
    c.push_back(blocks[i].channel_solid_fraction);
    dp.push_back(blocks[i].dp_pa);
  }
  std::array<HoldCriterionResult, 3> r;
  // fountain
  r[0].value = MeanOf(h, 0, h.size());
  r[0].threshold = t.fountain_height_m;
  r[0].stationarity = StationarityCheck(h, t.stationarity_z);
  r[0].cls = !Decided(r[0].stationarity, t.fountain_height_m, t.stationarity_z) ? HoldClass::kUndecided
             : r[0].value >= t.fountain_height_m ? HoldClass::kSpouting
                                                 : HoldClass::kNotSpouting;
  // channel
  r[1].value = window_channel_solid_fraction;
  r[1].threshold = t.channel_solid_fraction;
  r[1].stationarity = StationarityCheck(c, t.stationarity_z);
  r[1].cls = !Decided(r[1].stationarity, t.channel_solid_fraction, t.stationarity_z) ||
                     !std::isfinite(window_channel_solid_fraction)
                 ? HoldClass::kUndecided
             : window_channel_solid_fraction < t.channel_solid_fraction                    ? HoldClass::kSpouting
                                                                                           : HoldClass::kNotSpouting;
  // pressure
  r[2].value = MeanOf(dp, 0, dp.size());
  r[2].threshold = t.dp_reference_pa * (1 + t.dp_jump_fraction);
  r[2].stationarity = StationarityCheck(dp, t.stationarity_z);
  r[2].cls = !Decided(r[2].stationarity, r[2].threshold, t.stationarity_z) || !std::isfinite(r[2].threshold)
                 ? HoldClass::kUndecided
             : r[2].value > r[2].threshold                                  ? HoldClass::kNotSpouting
                                                                            : HoldClass::kSpouting;
  return r;
}

// ---- records
std::string HoldRecordJson(const HoldRecord& r) {
  nlohmann::json j;
  j["index"] = r.index;
  j["u_m_s"] = r.u_m_s;
  j["start_state"] = r.start_state;
  j["duration_s"] = r.duration_s;
  j["settle_s"] = r.settle_s;
  j["block_s"] = r.block_s;
  j["window_blocks"] = r.window_blocks;
  j["extension_blocks"] = r.extension_blocks;
  j["wall_s"] = r.wall_s;
  j["dp_mean_pa"] = NumOrNull(r.dp_mean_pa);
  j["fountain_height_m"] = NumOrNull(r.fountain_height_m);
  j["fountain_mass_kg"] = NumOrNull(r.fountain_mass_kg);
  j["channel_solid_fraction"] = NumOrNull(r.channel_solid_fraction);
  j["series_csv"] = r.series_csv;
  for (std::size_t c = 0; c < 3; ++c) {
    const auto& q = r.criteria[c];
    j["criteria"][kHoldCriteria[c]] = {{"class", HoldClassName(q.cls)},
                                      {"value", NumOrNull(q.value)},
                                      {"threshold", NumOrNull(q.threshold)},
                                      {"stationary", q.stationarity.stationary},
                                      {"mean_first_half", NumOrNull(q.stationarity.mean_first)},
                                      {"se_first_half", NumOrNull(q.stationarity.se_first)},
                                      {"mean_second_half", NumOrNull(q.stationarity.mean_second)},
                                      {"se_second_half", NumOrNull(q.stationarity.se_second)},
                                      {"blocks_per_half", q.stationarity.blocks_per_half}};
  }
  j["blocks_columns"] = {"t_end_s", "dp_pa", "fountain_height_m", "fountain_mass_kg", "channel_solid_fraction"};
  j["blocks"] = HoldBlocksJson(r.blocks);
  return j.dump(1);
}

nlohmann::json HoldBlocksJson(const std::vector<HoldBlock>& blocks) {
  nlohmann::json b = nlohmann::json::array();
  for (const auto& x : blocks)
    b.push_back({NumOrNull(x.t_end_s), NumOrNull(x.dp_pa), NumOrNull(x.fountain_height_m), NumOrNull(x.fountain_mass_kg),
                 NumOrNull(x.channel_solid_fraction)});
  return b;
}

std::vector<HoldBlock> HoldBlocksFromJson(const nlohmann::json& rows) {
  std::vector<HoldBlock> out;
  for (const auto& b : rows) {
    HoldBlock x;
    x.t_end_s = NumOrNaN(b.at(0));
    x.dp_pa = NumOrNaN(b.at(1));
    x.fountain_height_m = NumOrNaN(b.at(2));
    x.fountain_mass_kg = NumOrNaN(b.at(3));
    x.channel_solid_fraction = NumOrNaN(b.at(4));
    out.push_back(x);
  }
  return out;
}

HoldRecord HoldRecordFromJson(const std::string& text, const std::string& path) {
  HoldRecord r;
  try {
    const nlohmann::json j = nlohmann::json::parse(text);
    r.index = j.at("index");
    r.u_m_s = j.at("u_m_s");
    r.start_state = j.at("start_state");
    r.duration_s = j.at("duration_s");
    r.settle_s = j.value("settle_s", 0.0);
    r.block_s = j.value("block_s", 0.0);
    r.window_blocks = j.value("window_blocks", 0);
    r.extension_blocks = j.value("extension_blocks", 0);
    r.wall_s = j.value("wall_s", 0.0);
    r.dp_mean_pa = NumOrNaN(j.value("dp_mean_pa", nlohmann::json()));
    r.fountain_height_m = NumOrNaN(j.value("fountain_height_m", nlohmann::json()));
    r.fountain_mass_kg = NumOrNaN(j.value("fountain_mass_kg", nlohmann::json()));
    r.channel_solid_fraction = NumOrNaN(j.value("channel_solid_fraction", nlohmann::json()));
    r.series_csv = j.value("series_csv", "");
    for (std::size_t c = 0; c < 3; ++c) {
      const auto& q = j.at("criteria").at(kHoldCriteria[c]);
      auto& o = r.criteria[c];
      o.cls = ParseHoldClass(q.at("class"));
      o.value = NumOrNaN(q.value("value", nlohmann::json()));
      o.threshold = NumOrNaN(q.value("threshold", nlohmann::json()));
      o.stationarity.stationary = q.value("stationary", false);
      o.stationarity.mean_first = NumOrNaN(q.value("mean_first_half", nlohmann::json()));
      o.stationarity.se_first = NumOrNaN(q.value("se_first_half", nlohmann::json()));
      o.stationarity.mean_second = NumOrNaN(q.value("mean_second_half", nlohmann::json()));
      o.stationarity.se_second = NumOrNaN(q.value("se_second_half", nlohmann::json()));
      o.stationarity.blocks_per_half = q.value("blocks_per_half", 0);
    }
    r.blocks = HoldBlocksFromJson(j.value("blocks", nlohmann::json::array()));
  } catch (const std::exception& e) {
    throw InputError::File(path, 0, std::string("not a hold record: ") + e.what());
  }
  return r;
}

// ---- fit
double ProfileNllAt(const std::vector<double>& u, const std::vector<int>& y, double mu, const TransitionFitOptions& o) {
  if (u.size() != y.size()) throw std::invalid_argument("ProfileNllAt: u and y sizes differ");
  return ProfileNll(u, y, mu, o, nullptr);
}

TransitionFit FitTransition(const std::vector<double>& u, const std::vector<int>& y, const TransitionFitOptions& o) {
  if (u.size() != y.size()) throw std::invalid_argument("FitTransition: u and y sizes differ");
  if (!(o.s_min_m_s > 0 && o.s_max_m_s > o.s_min_m_s && o.grid_step_m_s > 0 && o.margin_m_s >= 0))
    throw std::invalid_argument("FitTransition: bad options");
  TransitionFit f;
  f.n_holds = static_cast<int>(u.size());
  f.n_spouting = static_cast<int>(std::count(y.begin(), y.end(), 1));
  if (u.empty()) {
    f.reason = "no decided holds";
    return f;
  }
  const double umin = *std::min_element(u.begin(), u.end()), umax = *std::max_element(u.begin(), u.end());
  if (f.n_spouting == 0 || f.n_spouting == f.n_holds) {
    char buf[200];
    std::snprintf(buf, sizeof buf, "not bracketed: all %d decided holds %s (U from %.2f to %.2f m/s)", f.n_holds,
                  f.n_spouting == 0 ? "not spouting" : "spouting", umin, umax);
    f.reason = buf;
    return f;
  }
  f.bracketed = true;
  const double g0 = umin - o.margin_m_s, g1 = umax + o.margin_m_s;
  const int ng = static_cast<int>(std::ceil((g1 - g0) / o.grid_step_m_s)) + 1;
  std::vector<double> mu(ng), prof(ng), bs(ng);
  for (int i = 0; i < ng; ++i) {
    mu[i] = g0 + i * (g1 - g0) / (ng - 1);
    prof[i] = ProfileNll(u, y, mu[i], o, &bs[i]);
  }
  const double fmin = *std::min_element(prof.begin(), prof.end());
  f.nll_min = fmin;
  // The minimum set (flat for separated data): its centre, its edges refined
  // by bisection between grid points.
  int a = ng, b = -1;
  for (int i = 0; i < ng; ++i)
    if (prof[i] <= fmin + 1e-6) a = std::min(a, i), b = std::max(b, i);
  auto crossing = [&](double inside, double outside, double level) {  // prof(inside) <= level < prof(outside)
    for (int it = 0; it < 30; ++it) {
      const double m = 0.5 * (inside + outside);
      (ProfileNll(u, y, m, o, nullptr) <= level ? inside : outside) = m;
    }
    return 0.5 * (inside + outside);
  };
  const double flat_lo = a > 0 ? crossing(mu[a], mu[a - 1], fmin + 1e-6) : mu[a];
  const double flat_hi = b + 1 < ng ? crossing(mu[b], mu[b + 1], fmin + 1e-6) : mu[b];
  f.u_ms_m_s = 0.5 * (flat_lo + flat_hi);
  double b_hat = 0;
  ProfileNll(u, y, f.u_ms_m_s, o, &b_hat);
  f.transition_width_m_s = 2 * std::log(9.0) / b_hat;
  f.width_at_lower_bound = b_hat >= (1.0 / o.s_min_m_s) * (1 - 1e-6);
  // 95 % interval: deviance <= chi2(1, 0.95) = 3.841.
  constexpr double kChi2 = 3.841458820694124;
  auto edge = [&](int inside, int outside) { return crossing(mu[inside], mu[outside], fmin + 0.5 * kChi2); };
  int il = a, ih = b;
  while (il > 0 && 2 * (prof[il - 1] - fmin) <= kChi2) --il;
  while (ih + 1 < ng && 2 * (prof[ih + 1] - fmin) <= kChi2) ++ih;
  std::string notes;
  if (il == 0) {
    f.ci_low_m_s = mu[0];
    notes += "the interval reaches the lower edge of the searched range; ";
  } else {
    f.ci_low_m_s = edge(il, il - 1);
  }
  if (ih == ng - 1) {
    f.ci_high_m_s = mu[ng - 1];
    notes += "the interval reaches the upper edge of the searched range; ";
  } else {
    f.ci_high_m_s = edge(ih, ih + 1);
  }
  if (f.width_at_lower_bound)
    notes += "the holds are separated (no overlap of the classes): the width is at its lower bound and is not "
             "resolved; ";
  f.reason = notes;
  return f;
}

// ---- design
void DecidedHolds(const std::vector<HoldRecord>& done, int criterion, std::vector<double>* u, std::vector<int>* y) {
  u->clear();
  y->clear();
  for (const auto& r : done) {
    const HoldClass c = r.criteria[static_cast<std::size_t>(criterion)].cls;
    if (c == HoldClass::kUndecided) continue;
    u->push_back(r.u_m_s);
    y->push_back(c == HoldClass::kSpouting ? 1 : 0);
  }
}

namespace {
double Round2(double u) { return std::round(u * 100) / 100; }

// Velocity slack of the planner's comparisons (a velocity on the design's
// edge counts as on it despite round-off).
constexpr double kPlanSlack_m_s = 1e-9;
// Replicates cycle through these offsets from a criterion's fitted U_ms, in
// transition widths.
constexpr double kReplicateOffsets[] = {0.0, -1.0, 1.0, -0.5, 0.5};
constexpr int kReplicateOffsetCount = 5;

// The next round's plan, phase by phase (PlanNextHolds): the items it adds
// get consecutive indices after the finished holds' and the start states in turn.
class HoldPlanner {
 public:
  HoldPlanner(const std::vector<HoldRecord>& done, const HoldDesign& d, int n) : done_(done), d_(d), n_(n) {
    for (const auto& r : done) next_ = std::max(next_, r.index + 1);
    ns_ = std::max(1, d.n_start_states);
  }
  std::vector<HoldPlanItem> Plan();

 private:
  void Add(double u, const std::string& phase) {
    HoldPlanItem it;
    it.index = next_ + static_cast<int>(out_.size());
    it.u_m_s = Round2(std::clamp(u, d_.u_min_m_s, d_.u_max_m_s));
    it.start_state = it.index % ns_;
    it.phase = phase;
    out_.push_back(it);
  }
  // The first bracket: u_high, then u_low (when n > 1).
  void Bracket() {
    Add(d_.u_high_m_s, "bracket");
    if (n_ > 1) Add(d_.u_low_m_s, "bracket");
  }
  // One side only has decided holds (nothing spouts: up = true): the other
  // end of the first bracket, then widen by widen_step_m_s.
  void BracketOrWiden(bool up);
  // The fitted U_ms and spread of each criterion whose decided holds bracket
  // a transition, the primary first.
  std::vector<std::pair<double, double>> TransitionCentres() const;
  void Replicates(const std::vector<std::pair<double, double>>& centres);

  const std::vector<HoldRecord>& done_;
  const HoldDesign& d_;
  const int n_;
  int next_ = 0, ns_ = 1;
  std::vector<HoldPlanItem> out_;
};

std::vector<HoldPlanItem> HoldPlanner::Plan() {
  if (done_.empty()) {
    Bracket();
    for (int k = 1; k <= n_ - 2; ++k) Add(d_.u_low_m_s + (d_.u_high_m_s - d_.u_low_m_s) * k / (n_ - 1), "bracket");
    return out_;
  }
  // The primary criterion drives the bracket; if it has no decided hold yet,
  // the next criterion that has one.
  std::vector<double> u;
  std::vector<int> y;
  for (int c = 0; c < 3 && u.empty(); ++c) DecidedHolds(done_, (d_.primary + c) % 3, &u, &y);
  if (u.empty()) {  // nothing decided at all: the first bracket again, from other start states
    Bracket();
    return out_;
  }
  double s_min = kHoldNaN, n_max = kHoldNaN;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (y[i]) s_min = std::isnan(s_min) ? u[i] : std::min(s_min, u[i]);
    else n_max = std::isnan(n_max) ? u[i] : std::max(n_max, u[i]);
  }
  if (std::isnan(s_min) || std::isnan(n_max)) {
    BracketOrWiden(std::isnan(s_min));
    return out_;
  }
  // Bisection while the classes do not overlap and the gap is wider than the resolution.
  if (n_max < s_min && s_min - n_max > d_.resolution_m_s + kPlanSlack_m_s) {
    for (int k = 1; k <= n_; ++k) Add(n_max + (s_min - n_max) * k / (n_ + 1), "bisect");  // inside (n_max, s_min)
    return out_;
  }
  Replicates(TransitionCentres());
  return out_;
}

void HoldPlanner::BracketOrWiden(bool up) {
  double tried_min = d_.u_max_m_s, tried_max = d_.u_min_m_s;
  for (const auto& r : done_) tried_min = std::min(tried_min, r.u_m_s), tried_max = std::max(tried_max, r.u_m_s);
  if (up) {  // nothing spouts yet: the top of the first bracket, then widen upwards
    if (tried_max < d_.u_high_m_s - kPlanSlack_m_s) {
      Add(d_.u_high_m_s, "bracket");
      return;
    }
    if (tried_max >= d_.u_max_m_s - kPlanSlack_m_s) return;
    for (int k = 1; k <= n_; ++k) Add(tried_max + k * d_.widen_step_m_s, "widen");
    return;
  }
  // everything spouts: the bottom of the first bracket, then widen downwards
  if (tried_min > d_.u_low_m_s + kPlanSlack_m_s) {
    Add(d_.u_low_m_s, "bracket");
    return;
  }
  if (tried_min <= d_.u_min_m_s + kPlanSlack_m_s) return;
  for (int k = 1; k <= n_; ++k) Add(tried_min - k * d_.widen_step_m_s, "widen");
}

std::vector<std::pair<double, double>> HoldPlanner::TransitionCentres() const {
  std::vector<std::pair<double, double>> centres;  // (u_ms, spread)
  std::optional<std::pair<double, double>> fallback;  // the first too-wide one
  for (int c = 0; c < 3; ++c) {
    int cc = (d_.primary + c) % 3;
    std::vector<double> uc;
    std::vector<int> yc;
    DecidedHolds(done_, cc, &uc, &yc);
    TransitionFitOptions fo = d_.fit;
    fo.grid_step_m_s = std::max(fo.grid_step_m_s, 0.1);  // planning only: a centre and a spread
    fo.firth = false;                                     // (plain ML is convex in b, so cheaper)
    const TransitionFit f = FitTransition(uc, yc, fo);
    if (!f.bracketed) continue;
    const double w = std::isfinite(f.transition_width_m_s) ? f.transition_width_m_s : 0.0;
    // A "transition" wider than the first bracket is none the holds can
    // locate (e.g. a criterion that calls low velocities spouting and a high
    // one not: its fit runs to the widest logistic); replicates at +- that
    // width land on the design's edges (session 14: the 200 g quick study's
    // pressure criterion sent holds to 3 and 19 m/s). Left out, unless it is
    // the only criterion with a transition.
    if (w > d_.u_high_m_s - d_.u_low_m_s) {
      if (!fallback) fallback.emplace(f.u_ms_m_s, std::max(w, 2 * d_.resolution_m_s));
      continue;
    }
    centres.emplace_back(f.u_ms_m_s, std::max(w, 2 * d_.resolution_m_s));
  }
  if (centres.empty() && fallback) centres.push_back(*fallback);
  return centres;
}

// Replicates near the transition of each criterion that has one, in turn,
// at the fitted U_ms and at +- one transition width (at least twice the
// resolution), from the start states in turn.
void HoldPlanner::Replicates(const std::vector<std::pair<double, double>>& centres) {
  if (centres.empty()) return;
  for (int k = 0; k < n_; ++k) {
    const int r = next_ + k;
    const auto& [c, w] = centres[static_cast<std::size_t>(r) % centres.size()];
    Add(c + kReplicateOffsets[(r / static_cast<int>(centres.size())) % kReplicateOffsetCount] * w, "replicate");
  }
}
}  // namespace

std::vector<HoldPlanItem> PlanNextHolds(const std::vector<HoldRecord>& done, const HoldDesign& d, int n) {
  n = std::min(n, d.max_holds - static_cast<int>(done.size()));
  if (n <= 0) return {};
  return HoldPlanner(done, d, n).Plan();
}

// ---- study loop
std::vector<HoldRecord> ReadHoldRecords(const std::string& out_dir) {
  namespace fs = std::filesystem;
  std::vector<HoldRecord> out;
  const fs::path dir = fs::path(out_dir) / "holds";
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    // hold_<digits>.json only: not the series, nor a running hold's checkpoint (hold_NNNN_ckpt.state.json)
    const std::string name = e.path().filename().string();
    if (name.rfind("hold_", 0) != 0 || e.path().extension() != ".json") continue;
    const std::string digits = name.substr(5, name.size() - 10);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const std::string text = ReadWholeFile(e.path().string()).value_or("");
    try {
      out.push_back(HoldRecordFromJson(text, e.path().string()));
    } catch (const std::exception&) {
      // a torn or foreign file: ignored (records are written atomically, so not ours)
    }
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.index < b.index; });
  return out;
}

namespace {
std::string HoldPath(const std::string& out_dir, int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "hold_%04d.json", index);
  return out_dir + "/holds/" + buf;
}
}  // namespace

HoldStudyReport RunHoldStudy(const HoldDesign& d, const HoldEvaluator& evaluate, const StudyComm& comm,
                             const HoldStudyOptions& o) {
  namespace fs = std::filesystem;
  if (o.out_dir.empty()) throw std::invalid_argument("RunHoldStudy: out_dir is empty");
  fs::create_directories(o.out_dir + "/holds");
  const int batch = o.batch > 0 ? o.batch : std::max(1, comm.size);
  auto barrier = [&] {
    if (comm.size > 1 && comm.barrier) comm.barrier();
  };
  HoldStudyReport rep;
  bool first = true;
  bool stopped = false;
  int rounds = 0;
  for (;;) {
    barrier();
    std::vector<HoldRecord> done = ReadHoldRecords(o.out_dir);
    barrier();  // every rank has read before any rank writes again
    if (first) {
      rep.n_done_before = static_cast<int>(done.size());
      if (comm.rank == 0 && !done.empty())
        Log(o, std::to_string(done.size()) + " finished hold" + (done.size() == 1 ? "" : "s") + " found in " +
                   o.out_dir + "/holds; not recomputed");
      first = false;
    }
    // Stopping is decided from the shared files only, so all ranks agree.
    const std::vector<HoldPlanItem> plan = stopped ? std::vector<HoldPlanItem>{} : PlanNextHolds(done, d, batch);
    if (plan.empty()) {
      rep.complete = !stopped;
      rep.records = std::move(done);
      break;
    }
    for (std::size_t k = 0; k < plan.size(); ++k) {
      if (static_cast<int>(k % static_cast<std::size_t>(comm.size)) != comm.rank) continue;
      const HoldPlanItem& it = plan[k];
      char buf[200];
      std::snprintf(buf, sizeof buf, "rank %d: hold %d (%s) at U = %.2f m/s from start state %d", comm.rank, it.index,
                    it.phase.c_str(), it.u_m_s, it.start_state);
      Log(o, buf);
      HoldRecord r = evaluate(it);
      r.index = it.index;
      r.u_m_s = it.u_m_s;
      r.start_state = it.start_state;
      WriteAtomically(HoldPath(o.out_dir, it.index), HoldRecordJson(r) + "\n");
      ++rep.n_computed;
      std::snprintf(buf, sizeof buf, "rank %d: hold %d done: fountain %s, channel %s, pressure %s (%.0f s wall)",
                    comm.rank, it.index, HoldClassName(r.criteria[0].cls), HoldClassName(r.criteria[1].cls),
                    HoldClassName(r.criteria[2].cls), r.wall_s);
      Log(o, buf);
    }
    // stop_after_rounds: a test hook; rounds are counted the same on every rank.
    ++rounds;
    if (o.stop_after_rounds > 0 && rounds >= o.stop_after_rounds) stopped = true;
  }
  return rep;
}

// ---- outputs
std::string UmsEstimatesJson(const std::vector<HoldRecord>& records, const TransitionFitOptions& o) {
  nlohmann::json a = nlohmann::json::array();
  for (int c = 0; c < 3; ++c) {
    std::vector<double> u;
    std::vector<int> y;
    DecidedHolds(records, c, &u, &y);
    const TransitionFit f = FitTransition(u, y, o);
    int undecided = 0;
    for (const auto& r : records) undecided += r.criteria[static_cast<std::size_t>(c)].cls == HoldClass::kUndecided;
    nlohmann::json e;
    e["criterion"] = kHoldCriteria[static_cast<std::size_t>(c)];
    e["u_ms_m_s"] = f.bracketed ? NumOrNull(f.u_ms_m_s) : nlohmann::json(nullptr);
    e["ci95_m_s"] = f.bracketed ? nlohmann::json::array({f.ci_low_m_s, f.ci_high_m_s}) : nlohmann::json(nullptr);
    e["n_holds"] = f.n_holds;
    e["n_spouting"] = f.n_spouting;
    e["n_undecided"] = undecided;
    e["transition_width_m_s"] = f.bracketed ? NumOrNull(f.transition_width_m_s) : nlohmann::json(nullptr);
    if (f.bracketed) {
      e["width_at_lower_bound"] = f.width_at_lower_bound;
      e["ci95_half_width_m_s"] = 0.5 * (f.ci_high_m_s - f.ci_low_m_s);
    }
    e["model"] = o.firth ? "logistic, Firth-penalised maximum likelihood; interval by penalised profile likelihood "
                           "(chi-square 1 dof, 95 %)"
                         : "logistic, maximum likelihood; interval by profile likelihood (chi-square 1 dof, 95 %)";
    if (!f.reason.empty()) e[f.bracketed ? "notes" : "reason"] = f.reason;
    a.push_back(e);
  }
  return a.dump();
}

void WriteHoldsCsv(const std::vector<HoldRecord>& records, const std::string& path) {
  std::ostringstream f;
  f << "index,u_m_s,start_state,duration_s,extension_blocks,fountain,channel,pressure,dp_mean_pa,fountain_height_m,"
       "fountain_mass_kg,channel_solid_fraction,stationary_fountain,stationary_channel,stationary_pressure,wall_s\n";
  f.precision(10);
  for (const auto& r : records) {
    f << r.index << ',' << r.u_m_s << ',' << r.start_state << ',' << r.duration_s << ',' << r.extension_blocks;
    for (const auto& c : r.criteria) f << ',' << HoldClassName(c.cls);
    f << ',' << r.dp_mean_pa << ',' << r.fountain_height_m << ',' << r.fountain_mass_kg << ','
      << r.channel_solid_fraction;
    for (const auto& c : r.criteria) f << ',' << (c.stationarity.stationary ? 1 : 0);
    f << ',' << r.wall_s << '\n';
  }
  WriteAtomically(path, f.str());
}

HoldEvaluator SyntheticHoldEvaluator(double u50, double s, unsigned long long seed) {
  return [u50, s, seed](const HoldPlanItem& it) {
    std::mt19937_64 rng(seed * 1000003ULL + static_cast<unsigned long long>(it.index));
    std::uniform_real_distribution<double> uni(0.0, 1.0);
    const double p = Sigmoid((it.u_m_s - u50) / s);
    HoldRecord r;
    r.index = it.index;
    r.u_m_s = it.u_m_s;
    r.start_state = it.start_state;
    for (auto& c : r.criteria) {
      c.cls = uni(rng) < p ? HoldClass::kSpouting : HoldClass::kNotSpouting;
      c.stationarity.stationary = true;
    }
    return r;
  };
}

}  // namespace demcal::calib
