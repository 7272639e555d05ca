// Export to LIGGGHTS-PUBLIC 3.8: a calibrated parameter set and a
// case (the free-fall and launch-ramp bench tests of a dataset, or the
// spouted-bed fill) written as a ready LIGGGHTS input deck, with the set's
// coefficients in LIGGGHTS' conventions. docs/export.md has the convention
// table and the cross-code verification.
//
// Contract (../shared/design.md 6a; docs/contracts.md): for the bench cases, DIR/in.<case> run
// from DIR as `liggghts -in in.<case>` simulates every data row and writes
// DIR/predicted.csv with columns `row,predicted` (1-based data row; rebound
// height of the sphere's bottom in m, or rolling distance from the joint in
// m: the observables of `demcal virtual` without --air).
//
// Mapping (each with its source in LIGGGHTS-PUBLIC 3.8):
//   linear spring-dashpot -> `model hooke/stiffness` with `absolute_damping
//     on` (normal_model_hooke_stiffness.h): k_n = demcal's K of the pair,
//     k_t = tangential_stiffness_ratio K, gamman_abs = gammat_abs =
//     2 beta sqrt(m_c K), beta = -ln e / sqrt(pi^2 + ln^2 e) (reference paper
//     Eqs. 24-27), m_c the contact mass of the case (sphere on a plate: m;
//     two equal spheres: m/2). `model hooke` would recompute K from Young's
//     modulus with the wall geometry (reff = r, meff = m) for every wall,
//     also for the pp bench plate, where demcal uses the particle-particle K.
//   Cundall-Strack tangential -> `tangential history`.
//   rolling model A -> `rolling_friction cdt` (rolling_model_cdt.h), with
//     the coefficient divided by cos(b) on a V-groove of half angle psi,
//     b = 90 deg - psi: CDT removes the normal component of the torque
//     after scaling by mu_r |F_n| R, demcal removes the normal component of
//     the rolling velocity first, so about the rolling axis CDT gives
//     mu_r |F_n| R cos^2 b and demcal mu_r |F_n| R cos b.
//   rolling model C (EPSD, Ai et al. 2011 Eqs. 13-19) -> `rolling_friction
//     epsd` (rolling_model_epsd.h: k_r = 2.25 k_n mu_r^2 R^2, limit
//     mu_r R |F_n|, dashpot 2 eta_r sqrt(I_r k_r), eta_r = 0.3 =
//     coefficientRollingViscousDamping).
//   Hertz-Tsuji -> `model hertz` with limitForce on and coefficientRestitution
//     e_L, |beta(e_L)| = alpha(e)/sqrt(5) (LiggghtsHertzRestitution): the same
//     damping law; free fall only (LIGGGHTS hertz fixes its own k_t, gamma_t).
// Verified in LIGGGHTS 3.8.0 (tests/cli/export_liggghts.sh, docs/export.md):
// free fall to round-off (linear and Hertz-Tsuji), flat launch ramp (model A)
// within 0.3 %, the 400 g fill's bed height within 0.01 cm. The V-groove
// launch ramp (1-15 %: the Cundall-Strack Coulomb test, measured) and model C
// (1-3 %) are not reproduced by the mapping; ExportLiggghtsMatchingDemcal
// (--match-demcal) fits the deck's rolling coefficient in LIGGGHTS instead
// (tests/cli/export_liggghts_match.sh).
// Refused (ExportUnsupportedError, exit 2 in the app): hertz_kuwabara_kono,
// hertz_tsuji except for the free fall, rolling model B, load-dependent
// friction (mechanisms.load_friction_exponent) for the bed, and rolling
// model C on a V-groove launch ramp unless fitted. Other [mechanisms] entries
// are ignored, as `demcal virtual` and `demcal fill` ignore them.
#pragma once

#include <string>
#include <vector>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"

namespace demcal::calib {

enum class LiggghtsCase { kFreeFall, kLaunchRamp, kSpoutedBedFill };
// "free_fall" | "launch_ramp" | "spouted_bed_fill"; throws InputError (field
// --case) for anything else.
LiggghtsCase ParseLiggghtsCase(const std::string& name);
const char* ToString(LiggghtsCase c);

// A model of the set that LIGGGHTS cannot express with the same meaning.
// An InputError (field = the parameter-set key, rule = the reason), so the
// app exits with code 2 and one line.
struct ExportUnsupportedError : demcal::InputError {
  using demcal::InputError::InputError;
};

// The coefficients of one contact pair as LIGGGHTS takes them.
struct LiggghtsPairCoefficients {
  double kn_n_m = 0;          // k_n
  double kt_n_m = 0;          // k_t
  double gamman_abs_kg_s = 0; // normal damping (absolute_damping on)
  double gammat_abs_kg_s = 0; // tangential damping
  double static_friction = 0; // coefficientFriction
  double rolling_friction = 0;  // coefficientRollingFriction (after the groove factor)
  double contact_mass_kg = 0; // m_c used for the damping
  double restitution = 0;     // the set's e (reproduced exactly by gamman_abs)
  // Hertz-Tsuji sets only (`model hertz`): Young's modulus and Poisson ratio
  // of the pair's materials, and LIGGGHTS' coefficientRestitution e_L whose
  // damping 2 sqrt(5/6) |beta(e_L)| sqrt(S_n m*) equals demcal's Tsuji
  // damping alpha(e) sqrt(m* k_H) delta^1/4 (LiggghtsHertzRestitution).
  double young_modulus_pa = 0, poisson_ratio = 0;
  double tsuji_alpha = 0;
  double liggghts_restitution = 0;
};

// LIGGGHTS `model hertz` (normal_model_hertz.h) damps with
// gamma_n = -2 sqrt(5/6) beta_L sqrt(S_n m*), S_n = 2 Y* sqrt(R* delta),
// beta_L = ln e_L / sqrt(ln^2 e_L + pi^2); demcal's Hertz-Tsuji damping is
// alpha(e) sqrt(m* k_H) delta^1/4, k_H = 4/3 Y* sqrt(R*) (Tsuji, Tanaka &
// Ishida 1992, Eq. 12). Both are c sqrt(m* Y* sqrt(R*)) delta^1/4 v_n; equal
// when |beta_L| = alpha / sqrt(5). Returns e_L = exp(-pi b / sqrt(1 - b^2)),
// b = alpha / sqrt(5); throws std::invalid_argument when alpha >= sqrt(5)
// (demcal's e too small for LIGGGHTS' form).
double LiggghtsHertzRestitution(double tsuji_alpha);

struct LiggghtsExportOptions {
  LiggghtsCase which = LiggghtsCase::kFreeFall;
  std::string out_dir;                    // created if absent
  const Dataset* dataset = nullptr;       // bench cases: the rows to simulate (required)
  // spouted_bed_fill:
  std::string geometry_path;              // empty: DefaultSpoutedBedGeometryPath()
  int load_g = 400;                       // reference particle count of this load
  int n_particles = 0;                    // > 0 overrides the load's count
  FillOptions fill;                       // time step, lattice, seed, rest criterion (as `demcal fill`)
  double gravity_m_s2 = 9.81;
  // launch_ramp: LIGGGHTS coefficientRollingFriction of each data row's pair
  // (empty: the mapping of LiggghtsPair). Set by ExportLiggghtsMatchingDemcal.
  std::vector<double> launch_ramp_rolling_friction;
  // Lines added to the deck's header and README (what the fit changed and why).
  std::vector<std::string> extra_notes;
  // The deck is fitted to demcal's observable (match-demcal): lifts the
  // refusal of rolling model C on a V-groove launch ramp.
  bool match_demcal = false;
};

struct LiggghtsExportResult {
  std::vector<std::string> files;   // written, relative to out_dir
  std::vector<std::string> notes;   // conventions applied, one line each (also in the deck)
};

// Checks that the set's models have LIGGGHTS counterparts; throws
// ExportUnsupportedError naming the key and the reason.
void CheckLiggghtsCompatible(const ParameterSet& set, LiggghtsCase which);

// The pp and pw coefficients for a sphere of the given diameter and density,
// contact masses as stated for each case (bench: sphere on a plate, m; bed:
// pp m/2, pw m). groove_half_angle_deg in (0, 90) applies the CDT groove
// factor; 90 (or 0) = flat.
LiggghtsPairCoefficients LiggghtsPair(const ParameterSet& set, Pair pair, double diameter_m, double density_kg_m3,
                                      double contact_mass_kg, double groove_half_angle_deg);

// Writes the deck, its include files, meshes and README into options.out_dir.
// Throws InputError (bad options, unwritable folder), ExportUnsupportedError.
LiggghtsExportResult ExportLiggghts(const ParameterSet& set, const LiggghtsExportOptions& options);

// ---- match-demcal (docs/export.md "Fitted decks") ----
// Where a convention difference makes the exported launch-ramp deck roll
// another distance than `demcal virtual` (V-groove: the Cundall-Strack
// Coulomb test; model C: the joint), the deck's coefficientRollingFriction
// is fitted by short LIGGGHTS runs so that LIGGGHTS reproduces demcal's
// distances: one coefficient per pair (mode "pair": the portable value,
// minimax of ln(LIGGGHTS/demcal) over that pair's rows) or one per row
// (mode "row"). Each iteration runs the whole deck once.
struct MatchDemcalOptions {
  std::string mode = "pair";                 // "pair" | "row"
  std::string liggghts_command = "liggghts"; // run as `cd DIR && CMD -in in.launch_ramp -echo none -log none`
  int max_runs = 8;                          // LIGGGHTS runs of the whole deck, at most
  double tolerance = 2e-3;                   // |objective| in ln units (0.2 %)
};
struct MatchDemcalRow {
  Pair pair = Pair::kPp;
  double demcal_m = 0, liggghts_mapped_m = 0, liggghts_fitted_m = 0;
  double coefficient_mapped = 0, coefficient_fitted = 0;  // LIGGGHTS coefficientRollingFriction
};
struct MatchDemcalResult {
  std::string mode;
  std::vector<MatchDemcalRow> rows;
  int liggghts_runs = 0;
  double max_abs_rel_diff = 0;  // after the fit, over all rows
  bool converged = false;
  LiggghtsExportResult deck;
};
// Runs demcal's virtual launch ramp for every row (no air, as `demcal
// virtual`), then LIGGGHTS on the exported deck, and refits. Leaves the
// fitted deck (and its LIGGGHTS predicted.csv) in options.out_dir. Throws
// InputError when LIGGGHTS cannot be run or a row gives no distance.
MatchDemcalResult ExportLiggghtsMatchingDemcal(const ParameterSet& set, const LiggghtsExportOptions& options,
                                               const MatchDemcalOptions& match);

// Binary STL (LIGGGHTS `fix mesh/surface file ... type N`) of the vessel wall
// above the screen: the profile r(z) for z >= bed_bottom, revolved with
// `segments` facets per ring. Returns the triangle count.
int WriteVesselStl(const SpoutedBedGeometry& geometry, int segments, const std::string& path);

// Bed height etc. (MeasureBed, the definition of `demcal fill`) of the
// particles in a LIGGGHTS dump (`write_dump all custom FILE id x y z radius`)
// in the geometry's vessel. Throws InputError on a malformed dump.
BedMeasurement MeasureLiggghtsDumpBed(const std::string& dump_path, const ParameterSet& set,
                                      const SpoutedBedGeometry& geometry, int* n_particles = nullptr);

}  // namespace demcal::calib
