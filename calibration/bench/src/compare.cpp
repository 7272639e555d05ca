#include "demcal/calib/compare.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <numeric>

#include "demcal/calib/input_error.hpp"

namespace demcal::calib {

std::vector<double> PredictDataset(const Dataset& d, const ParameterSet& set, const VirtualTestOptions& o,
                                   std::vector<std::string>* errors) {
  const std::size_t n = d.RowCount();
  std::vector<double> out(n, std::numeric_limits<double>::quiet_NaN());
  std::vector<std::string> err(n);
#pragma omp parallel for schedule(dynamic)
  for (std::size_t i = 0; i < n; ++i) {
    try {
      out[i] = SimulateRow(d, i, set, o);
    } catch (const std::exception& e) {
      err[i] = e.what();
    }
  }
  if (errors) *errors = std::move(err);
  return out;
}

TestComparison CompareDataset(const Dataset& d, const ParameterSet& set, const VirtualTestOptions& o) {
  if (!d.has_measured)
    throw InputError::File(d.csv_path, 0, "no '" + std::string(d.Measured()) + "' column: nothing to compare");
  TestComparison t;
  t.test = d.test;
  t.csv_path = d.csv_path;
  t.predicted = PredictDataset(d, set, o, &t.errors);
  double s2 = 0, s2rel = 0, sum = 0;
  for (std::size_t i = 0; i < d.RowCount(); ++i) {
    t.pair.push_back(RowPair(d, i));
    const double m = RowMeasured(d, i);
    t.measured.push_back(m);
    const double r = t.predicted[i] - m;
    t.residual.push_back(r);
    if (std::isnan(r)) {
      ++t.failed;
      continue;
    }
    s2 += r * r;
    s2rel += (r / m) * (r / m);
    sum += r;
    ++t.n;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  t.rmse = t.n ? std::sqrt(s2 / t.n) : nan;
  t.bias = t.n ? sum / t.n : nan;
  t.relative_rmse = t.n ? std::sqrt(s2rel / t.n) : nan;
  return t;
}

ComparisonReport CompareParameterSets(const std::vector<ParameterSet>& sets, const std::string& dir,
                                      const VirtualTestOptions& o) {
  namespace fs = std::filesystem;
  ComparisonReport rep;
  rep.data_dir = dir;
  std::vector<Dataset> data;
  if (!fs::is_directory(dir)) throw InputError::File(dir, 0, "not a folder (give the folder holding the bench CSVs)");
  for (BenchTest t : {BenchTest::kFreeFall, BenchTest::kInclinedPlane, BenchTest::kLaunchRamp}) {
    if (!fs::exists(fs::path(dir) / CsvFileName(t))) continue;
    data.push_back(LoadDataset(t, dir));
    rep.tests.push_back(t);
  }
  if (data.empty())
    throw InputError::File(dir, 0, "no free_fall.csv, inclined_plane.csv or launch_ramp.csv in this folder");
  for (const ParameterSet& s : sets) {
    SetComparison sc;
    sc.name = s.name;
    sc.path = s.source_path;
    double score = 0;
    for (const Dataset& d : data) {
      sc.tests.push_back(CompareDataset(d, s, o));
      const TestComparison& t = sc.tests.back();
      const int total = t.n + t.failed;
      score += total ? (t.relative_rmse * t.relative_rmse * t.n + 1.0 * t.failed) / total : 1.0;
    }
    sc.score = std::sqrt(score / data.size());
    rep.sets.push_back(std::move(sc));
  }
  std::vector<std::size_t> order(rep.sets.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return rep.sets[a].score < rep.sets[b].score; });
  for (std::size_t r = 0; r < order.size(); ++r) rep.sets[order[r]].rank = static_cast<int>(r) + 1;
  return rep;
}

}  // namespace demcal::calib
