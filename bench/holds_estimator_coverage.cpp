// Coverage of the U_ms estimators (issue 12) on a constructed classifier:
// the whole sequential design of `demcal spout --protocol holds` (the CLI's
// default HoldDesign: bracket 8-19 m/s, bisection to 0.5 m/s, replicates
// from 3 start states, rounds of 2) run against a known transition
// P(spouting | U) = logistic((U - u50) / s), each criterion drawn
// independently, then both fits of the same holds:
//   firth: Firth-penalised profile likelihood (the default until session 17);
//   plain: the unpenalised profile likelihood, the slope bounded as in the
//          default options (logistic scale 0.01-10 m/s).
// Prints one CSV row per (u50, s, holds, estimator): replays, intervals,
// coverage of the truth u50, mean and median half-width, the point
// estimate's bias and RMSE against u50, the 95 % quantile of the deviance
// at the truth (the interval uses 3.841: a lower quantile means the interval
// is conservative, and says what a calibrated threshold would be), and the
// share of replays whose holds were separated (no overlap of the classes).
//
// Usage: holds_estimator_coverage [replays_per_cell=100] [u50_list=8.3,12.3]
//          [s_list=0.01,0.05,0.1,0.2,0.3,0.6] [holds_list=12,24]
// The truth is a logistic with hold-to-hold independence: a real bed's holds
// from one start state may be correlated, which this does not model.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "demcal/calib/spout_holds.hpp"

namespace {
std::vector<double> List(const char* s) {
  std::vector<double> v;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) v.push_back(std::atof(item.c_str()));
  return v;
}
bool Separated(const std::vector<double>& u, const std::vector<int>& y) {
  double max_no = -1e300, min_yes = 1e300;
  for (std::size_t i = 0; i < u.size(); ++i) {
    if (y[i])
      min_yes = std::min(min_yes, u[i]);
    else
      max_no = std::max(max_no, u[i]);
  }
  return max_no < min_yes;
}
}  // namespace

int main(int argc, char** argv) {
  using namespace demcal::calib;
  const int replays = argc > 1 ? std::atoi(argv[1]) : 100;
  const std::vector<double> u50s = List(argc > 2 ? argv[2] : "8.3,12.3");
  const std::vector<double> ss = List(argc > 3 ? argv[3] : "0.01,0.05,0.1,0.2,0.3,0.6");
  const std::vector<double> holds = List(argc > 4 ? argv[4] : "12,24");
  std::printf("u50_m_s,s_m_s,width_10_90_m_s,holds,estimator,replays,intervals,covered,coverage,"
              "mean_half_width_m_s,median_half_width_m_s,bias_m_s,rmse_m_s,deviance_at_truth_q95,separated_share\n");
  for (double u50 : u50s)
    for (double s : ss)
      for (double nh : holds) {
        struct Acc {
          int intervals = 0, covered = 0;
          std::vector<double> half;
          double err_sum = 0, err2_sum = 0;  // u_ms - u50
          std::vector<double> dev_truth;     // 2 (profile(u50) - min)
        } acc[2];
        int separated = 0, fits = 0;
        for (int seed = 1; seed <= replays; ++seed) {
          const HoldEvaluator eval = SyntheticHoldEvaluator(u50, s, static_cast<unsigned long long>(seed));
          HoldDesign d;
          d.max_holds = static_cast<int>(nh);
          std::vector<HoldRecord> done;
          for (;;) {
            const auto plan = PlanNextHolds(done, d, 2);
            if (plan.empty()) break;
            for (const auto& it : plan) done.push_back(eval(it));
          }
          for (int c = 0; c < 3; ++c) {
            std::vector<double> u;
            std::vector<int> y;
            DecidedHolds(done, c, &u, &y);
            ++fits;
            if (Separated(u, y)) ++separated;
            for (int e = 0; e < 2; ++e) {
              TransitionFitOptions o = d.fit;
              o.firth = e == 0;
              const TransitionFit f = FitTransition(u, y, o);
              if (!f.bracketed) continue;
              ++acc[e].intervals;
              if (f.ci_low_m_s <= u50 && u50 <= f.ci_high_m_s) ++acc[e].covered;
              acc[e].half.push_back(0.5 * (f.ci_high_m_s - f.ci_low_m_s));
              acc[e].err_sum += f.u_ms_m_s - u50;
              acc[e].err2_sum += (f.u_ms_m_s - u50) * (f.u_ms_m_s - u50);
              acc[e].dev_truth.push_back(2 * (ProfileNllAt(u, y, u50, o) - f.nll_min));
            }
          }
        }
        for (int e = 0; e < 2; ++e) {
          auto& a = acc[e];
          std::sort(a.half.begin(), a.half.end());
          double mean = 0;
          for (double h : a.half) mean += h;
          mean = a.half.empty() ? NAN : mean / a.half.size();
          const double median = a.half.empty() ? NAN : a.half[a.half.size() / 2];
          const double n = a.intervals ? a.intervals : NAN;
          std::sort(a.dev_truth.begin(), a.dev_truth.end());
          const double q95 = a.dev_truth.empty() ? NAN : a.dev_truth[static_cast<std::size_t>(0.95 * (a.dev_truth.size() - 1))];
          std::printf("%.2f,%.3f,%.3f,%d,%s,%d,%d,%d,%.3f,%.3f,%.3f,%+.3f,%.3f,%.3f,%.3f\n", u50, s, 2 * std::log(9.0) * s,
                      static_cast<int>(nh), e == 0 ? "firth" : "plain", replays, a.intervals, a.covered,
                      a.covered / n, mean, median, a.err_sum / n, std::sqrt(a.err2_sum / n), q95,
                      static_cast<double>(separated) / fits);
          std::fflush(stdout);
        }
      }
  return 0;
}
