// A number for the spouted-bed drivers' JSON: null when it is not finite
// (NaN and inf are not JSON). The one copy for spout_holds.cpp,
// spouted_bed_run.cpp, grid_convergence_run.cpp and bed_diagnosis.cpp.
#pragma once
#include <cmath>
#include <nlohmann/json.hpp>

namespace demcal::calib {

inline nlohmann::json NumOrNull(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace demcal::calib
