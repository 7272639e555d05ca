// Conical spouted bed geometry: the axisymmetric vessel profile
// r(z) from the Venturi entrance through the Venturi, the cone and the
// cylindrical column, read from one file a user can replace with the real
// drawing (experiments_data/spouted_bed/geometry.toml; docs/spouted_bed.md).
//
// Coordinates: z upwards along the axis; z = bed_bottom_z_m is the cone
// bottom, where the particle retention screen sits, which is also the "inlet
// section of the bed" where the pressure is read. The Venturi lies below it
// (z < bed_bottom_z_m), the velocity inlet at the lowest profile point.
//
// The profile is the one truth for the walls; the named dimensions in the
// file carry the provenance (status published / reconstructed / assumed with
// source or why) and the loader checks that they agree with the profile.
//
// Also here: the frustum relation between bed load and static bed height and
// its least-squares fit to (load, height) pairs (cone angle, bottom diameter;
// the voidage is not identifiable from such pairs, see FitConeToLoads).
#pragma once

#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "demcal/dem/walls.hpp"

namespace demcal::calib {

// Gravity of the spouted-bed model (standard gravity to 3 digits): the DEM
// scene, the gas solvers, the fill's settling threshold and result.json's
// bed weight per area all take this one value.
inline constexpr double kSpoutedBedGravity_m_s2 = 9.81;

// One named dimension of the geometry file with its provenance.
struct GeometryDimension {
  std::string key;      // e.g. "cone_half_angle"
  double value = 0;     // SI (angles in degrees, as the unit says)
  std::string unit;
  std::string status;   // published | reconstructed | assumed
  std::vector<std::string> sources;  // published: sentence(s) of the reference paper
  std::string why;      // reconstructed / assumed: how or why
  std::string note;
  std::size_t line = 0;
};

struct SpoutedBedGeometry {
  std::string name;
  std::string provenance;
  std::string source_path;
  // Profile, z strictly increasing, r > 0 (m). Exposed as plain vectors so
  // cfd_core's RevolutionProfile and dem::RevolutionWall take them as they are.
  std::vector<double> z_m, r_m;
  double inlet_z_m = 0;             // Venturi entrance (velocity inlet) = z_m.front()
  double bed_bottom_z_m = 0;        // cone bottom = retention screen = pressure section
  double pressure_section_z_m = 0;  // where the bed pressure drop is read (= bed_bottom_z_m)
  double cone_top_z_m = 0;          // cone / column junction
  double top_z_m = 0;               // column outlet = z_m.back()
  double cone_bottom_radius_m = 0;  // r at bed_bottom_z_m
  double cone_half_angle_deg = 0;   // from the axis
  double column_radius_m = 0;
  double venturi_inlet_radius_m = 0;
  double venturi_throat_radius_m = 0;
  double bed_voidage = 0;           // for the load/height relation (dimension "bed_voidage")
  std::map<std::string, GeometryDimension> dimensions;

  const GeometryDimension& Dimension(std::string_view key) const;  // throws InputError if absent
  double RadiusAt_m(double z_m) const;                            // clamped at the profile ends
  // Vessel volume between bed_bottom_z_m and bed_bottom_z_m + height (m3).
  double VolumeAboveScreen_m3(double height_m) const;
  // Inverse of VolumeAboveScreen_m3 (m).
  double HeightForVolume_m(double volume_m3) const;
  // Static bed height (m) of a bed of solid volume v_s and voidage eps: the
  // height whose vessel volume is v_s / (1 - eps) (level top surface).
  double StaticBedHeight_m(double solid_volume_m3, double voidage) const {
    return HeightForVolume_m(solid_volume_m3 / (1.0 - voidage));
  }
  // The part of the profile from the screen up (cone and column): the vessel
  // wall the particles can touch.
  void BedProfile(std::vector<double>& z, std::vector<double>& r) const;
};

// Reads and checks the geometry file. Throws demcal::InputError (file, line,
// key, rule) on a missing file, TOML error, missing key, non-increasing z,
// non-positive r, unknown status, a published value without source, a
// reconstructed/assumed one without why, or a named dimension that disagrees
// with the profile (tolerance 0.05 mm on radii and z, 0.05 deg on the angle).
SpoutedBedGeometry LoadSpoutedBedGeometry(const std::string& path);
SpoutedBedGeometry ParseSpoutedBedGeometry(std::string_view toml_text, const std::string& path_for_messages);
// $DEMCAL_SPOUTED_BED_GEOMETRY, else experiments_data/spouted_bed/geometry.toml
// of the source tree.
std::string DefaultSpoutedBedGeometryPath();

// Walls. The vessel: a RevolutionWall on BedProfile() (cone and column; the
// particles never reach the Venturi), the column continued 2 m above the gas
// outlet (assumed: particles thrown above the gas domain fall back inside). The retention screen: an infinite
// PlaneWall z = bed_bottom_z_m, normal +z (the cone wall keeps every sphere
// inside r < cone bottom radius there, so it acts as the screen disc; gas
// passes it, particles do not).
std::unique_ptr<dem::RevolutionWall> MakeVesselWall(const SpoutedBedGeometry& g, int material);
std::unique_ptr<dem::PlaneWall> MakeRetentionScreen(const SpoutedBedGeometry& g, int material);

// ---------------------------------------------------------------- the cone fit
// Frustum of bottom radius r0 and half angle gamma (tan_gamma = tan gamma):
// V(h) = pi h (r0^2 + r0 R + R^2) / 3, R = r0 + h tan_gamma.
double FrustumVolume_m3(double r0_m, double tan_gamma, double h_m);
double FrustumHeight_m(double r0_m, double tan_gamma, double volume_m3);

struct ConeFitInput {
  std::vector<double> solid_volume_m3;  // per load: m / rho_p (or N pi d^3 / 6)
  std::vector<double> height_m;         // static bed heights
  double height_sigma_m = 1e-3;         // reading uncertainty of one height
  double voidage = 0.40;                // bulk voidage used (not identifiable, see below)
};

struct ConeFitResult {
  double r0_m = 0, tan_gamma = 0, gamma_deg = 0, voidage = 0;
  std::vector<double> height_pred_m, height_residual_m;  // residual = measured - predicted
  std::vector<double> volume_residual_rel;              // (V_bulk - V_frustum(h_meas)) / V_bulk
  double rms_residual_m = 0;
  int dof = 0;                       // n - 2
  // Linearised standard deviations from height_sigma_m (fixed voidage).
  double sd_r0_m = 0, sd_gamma_deg = 0, corr_r0_gamma = 0;
  // Same, scaled by the residuals (s^2 = SSR/dof) instead of height_sigma_m.
  double sd_r0_resid_m = 0, sd_gamma_resid_deg = 0;
  // Singular values of the 3-column Jacobian d h_pred / d(ln r0, ln tan g,
  // ln(1 - eps)), largest first; the smallest is 0 up to rounding because the
  // relation is invariant under r0 -> s r0, tan g -> s tan g,
  // (1 - eps) -> (1 - eps)/s^2: the voidage cannot be fitted from the pairs.
  std::vector<double> singular_values_3;
  double condition_2 = 0;            // condition number of the 2-column (r0, tan g) Jacobian
  int iterations = 0;
};

// Gauss-Newton / Levenberg-Marquardt least squares of the measured heights
// against the frustum relation, unknowns r0 and tan gamma at the given
// voidage. Needs >= 2 pairs. Throws std::invalid_argument on bad input.
ConeFitResult FitConeToLoads(const ConeFitInput& in);

}  // namespace demcal::calib
