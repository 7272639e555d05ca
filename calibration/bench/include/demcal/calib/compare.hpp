// Predictions of whole datasets and side-by-side comparison of parameter
// sets against bench data (`demcal virtual`, `demcal compare`).
#pragma once
#include <string>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {

// Virtual test of every row (rows in parallel). A row whose simulation fails
// gets NaN and its message in (*errors)[row].
std::vector<double> PredictDataset(const Dataset& dataset, const ParameterSet& set, const VirtualTestOptions& options,
                                   std::vector<std::string>* errors = nullptr);

struct TestComparison {
  BenchTest test = BenchTest::kFreeFall;
  std::string csv_path;
  std::vector<Pair> pair;                               // per row
  std::vector<double> measured, predicted, residual;    // residual = predicted - measured (NaN: failed)
  std::vector<std::string> errors;                      // per row; empty when it ran
  double rmse = 0;            // observable unit
  double bias = 0;            // mean residual
  double relative_rmse = 0;   // RMS of residual / measured
  int n = 0, failed = 0;
};

struct SetComparison {
  std::string name, path;
  std::vector<TestComparison> tests;
  double score = 0;  // root mean square over the tests of the relative RMSE (a failed row counts as 100 %)
  int rank = 0;      // 1 = best
};

struct ComparisonReport {
  std::string data_dir;
  std::vector<BenchTest> tests;   // tests found in data_dir
  std::vector<SetComparison> sets;
};

TestComparison CompareDataset(const Dataset& dataset, const ParameterSet& set, const VirtualTestOptions& options);
// data_dir holds some of free_fall.csv, inclined_plane.csv, launch_ramp.csv
// (with the measured column) and optionally dataset.toml. Throws InputError
// when none is there.
ComparisonReport CompareParameterSets(const std::vector<ParameterSet>& sets, const std::string& data_dir,
                                      const VirtualTestOptions& options = {});

}  // namespace demcal::calib
