// The run-state file of a spouted-bed run's checkpoint
// (<checkpoint>.state.json: the velocity bins accumulated so far, the time
// series, the simulated time and steps, and the checkpoint generation it
// names), read back by `demcal spout --resume`. Written by the run
// (spouted_bed_run.cpp); read and validated here so that a damaged or
// hand-edited file gives an InputError naming the file, the field, the value
// and the rule (the app's exit 2), never an out-of-range read later.
#pragma once
#include <array>
#include <cstddef>
#include <string>
#include <vector>

namespace demcal::calib {

// The sums of one velocity bin (the run accumulates them, the state file keeps them).
struct SpoutBinSums {
  double u_sum = 0, dp_sum = 0, dp_sq = 0;
  int n = 0;                    // samples
  std::vector<double> phi_sum;  // central-plane solid fraction sums, nx * nz (empty before the first plane)
  int phi_n = 0;                // planes summed
};
struct SpoutRunStateBin : SpoutBinSums {
  int branch = 0;  // 0 rising, 1 falling, 2 point (the run's Branch codes; held steps are not binned)
  int index = 0;   // velocity bin index within the branch
};
struct SpoutRunStateRecord {
  double time_s = 0;  // simulated time since the start of the run
  long steps = 0;
  std::vector<std::array<double, 3>> series;  // t (s), u (m/s), dp (Pa)
  std::vector<SpoutRunStateBin> bins;
  std::string checkpoint_files;  // the generation's file prefix beside the state file (empty: <checkpoint> itself)
};

// Highest branch code a state file may hold (Branch::kPoint of the run).
inline constexpr int kSpoutRunStateMaxBranch = 2;

// Parses and validates `text` (the contents of `path`); `plane_cells` is
// nx * nz of the run's grid (every non-empty phi_sum must have that many
// values). Rules: an object with time_s (finite, >= 0), steps (integer,
// >= 0), series (arrays of 3 finite numbers), bins (objects with an integer
// branch in [0, 2], an integer index, finite sums with dp_sq >= 0, counts
// n >= 0 and 0 <= phi_n <= n, phi_sum empty or of plane_cells finite values,
// and of plane_cells values when phi_n > 0; no bin twice), and an optional
// checkpoint_files that is a plain file name (no directory part). Throws
// InputError otherwise.
SpoutRunStateRecord ParseSpoutRunState(const std::string& text, const std::string& path, std::size_t plane_cells);

}  // namespace demcal::calib
