// Basic types and constants of the DEM core. SI units throughout.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

namespace demcal::dem {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using Quat = Eigen::Quaterniond;

inline constexpr double kPi = std::numbers::pi;

// Errors of the DEM core. Libraries throw; only apps/ decide to exit.
struct SetupError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};
struct TimeStepError : SetupError {
  using SetupError::SetupError;
};
struct SimulationError : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// The run blew up: a NaN or a particle speed beyond the stated bound
// (DemConfig::max_speed_m_s; docs/dem.md "Divergence guard"). The message
// names the particle or cell, the step and the time, and the likely cause.
struct DivergenceError : SimulationError {
  using SimulationError::SimulationError;
};

inline double SphereVolume_m3(double radius_m) { return 4.0 / 3.0 * kPi * radius_m * radius_m * radius_m; }
inline double SphereInertia_kg_m2(double mass_kg, double radius_m) { return 0.4 * mass_kg * radius_m * radius_m; }

}  // namespace demcal::dem
