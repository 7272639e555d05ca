// CFD-DEM runs of the conical spouted bed: the characteristic curve
// (bed pressure drop against inlet air velocity) and the minimum spouting
// velocity U_ms, for one load and one parameter set.
//
// Chain: the DEM bed (a fill checkpoint from FillSpoutedBed, or a fill made
// here) in the vessel of a SpoutedBedGeometry; the gas on a cut-cell Grid over
// the whole profile (Venturi entrance to column outlet); CfdDemCoupling with
// the chosen drag law; the inlet velocity imposed at the Venturi entrance (the
// reference paper's "inlet velocity"), the pressure drop read at the inlet
// section of the bed (the retention screen, z = pressure_section_z_m) against
// the outlet, without the gas's own hydrostatic head.
//
// Protocols (SpoutProtocol):
//  - points: independent runs per velocity (the reference paper's protocol:
//    each from the static bed, point_time_s simulated, the last
//    average_time_s averaged);
//  - ramp: one quasi-steady run, the inlet velocity rising linearly from
//    u_low to u_high, held hold_time_s, then falling back to u_low; the
//    record is cut into velocity bins per branch;
//  - falling: only the falling half (start spouting at u_high, hold, fall).
// U_ms by two criteria (docs/spouted_bed.md):
//  - pressure: on the falling branch, the lowest velocity before the
//    pressure drop leaves the stable-spouting level (rises above
//    dp_stable (1 + dp_jump_fraction) in two consecutive bins);
//  - solid fraction: on the central vertical plane (y = 0), the time-averaged
//    solid fraction of each velocity bin; spouting while a 4-connected path of
//    cells below channel_solid_fraction joins the bed inlet (the lowest
//    layer of open cells above the screen) to the freeboard above the bed
//    surface; U_ms is the lowest falling-branch velocity with a channel.
// Also dp_peak (max of the rising branch) and dp_stable (mean of the falling
// branch over its stable-spouting bins).
//
// Coarse graining (quick mode): parcels of diameter l d (l =
// coarse_grain_ratio), n / l^3 of them, drag scaled as in
// CouplingOptions::coarse_grain_ratio; same coefficients.
#pragma once

#include <functional>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/calib/spout_holds.hpp"

namespace demcal::cfd {
struct CouplingOptions;  // coupling.hpp (not included: the fuzz replay targets build without cfd_core's headers)
}

namespace demcal::calib {

enum class SpoutProtocol { kPoints, kRamp, kFalling };

struct SpoutRunOptions {
  int load_g = 400;           // 400 | 300 | 200: the reference paper's particle count
  int n_particles = 0;        // 0: reference count / coarse_grain_ratio^3
  double coarse_grain_ratio = 1.0;
  std::string drag_law = "gidaspow";  // the reference paper's
  std::string mapping = "trilinear";
  // Issue 13 point 1's packed-bed path for the whole run (vessel_gas.hpp
  // ApplyPackedBedPath: open cut faces, series face drag, kernel mapping and
  // particle-centred voidage of 2 d, resistance drag, wall drag at the
  // particles); it replaces `mapping`. The bed diagnosis's packed_bed_drag
  // candidate (bed_diagnosis.hpp).
  bool packed_bed_path = false;
  SpoutProtocol protocol = SpoutProtocol::kFalling;
  // Velocities are superficial at the Venturi entrance (m/s).
  double u_low_m_s = 8.0;
  double u_high_m_s = 19.0;
  double ramp_rate_m_s2 = 2.0;      // |dU/dt| of the ramps
  double hold_time_s = 0.5;         // at u_high before falling
  double start_time_s = 0.3;        // ramp/falling: at u_start before ramping (falling: at u_high)
  double bin_width_m_s = 0.5;       // velocity bins of the branches
  std::vector<double> velocities_m_s;  // points protocol
  double point_time_s = 9.0;        // points protocol: simulated per point
  double average_time_s = 2.0;      // points protocol: last part averaged
  // Gas: air at about 20 C, 1 atm (assumed; the reference paper's text gives
  // no gas properties).
  double gas_density_kg_m3 = 1.205;
  double gas_viscosity_pa_s = 1.81e-5;
  // Relative residual of the pressure CG. 1e-6: the divergence it leaves is
  // far below the d(eps)/dt of a moving bed; 1e-10 (the solver's default for
  // the single-phase validation cases) costs about twice the iterations.
  double pressure_tolerance = 1e-6;
  std::string pressure_solver = "amg_cg";   // cfd::SolverOptions::pressure_solver
  std::string turbulence_model = "laminar"; // or "k_epsilon" (the reference paper's)
  double cell_size_m = 0;           // 0: 3 x the original particle diameter (8.79 mm: the Venturi throat's
                                    // 16 mm stays open on an even grid)
  double dem_time_step_s = 0;       // 0: 1e-5 s x coarse_grain_ratio
  // Verlet-list skin of the DEM (m): a cost parameter only (the list holds
  // every pair within r_i + r_j + skin and is rebuilt before any particle
  // has moved half of it, so no contact is missed and, on one thread, the
  // forces are the same to the last bit whatever the skin). 0: 0.2 d of the
  // simulated particle (docs/performance.md: the spout's fast particles
  // rebuild a 0.1 d list every few steps).
  double dem_skin_m = 0;
  int coupling_interval = 5;        // fluid step = N x DEM step (reference paper: 5)
  // Particles reordered by position (dem::DemSystem::SortSpatially) every
  // this many fluid steps (cfd::CouplingOptions::sort_every_steps): cost
  // only, the physics the same up to the order of sums. 0: never. 100
  // (500 DEM steps at the reference interval; LIGGGHTS sorts every 1,000
  // steps by default): measured in docs/performance.md.
  int dem_sort_every_steps = 100;
  double dp_jump_fraction = 0.10;   // pressure criterion threshold
  double channel_solid_fraction = 0.25;  // solid-fraction criterion threshold
  int channel_closed_bins = 2;      // solid-fraction criterion: closed bins in a row that make a collapse
  std::string bed_checkpoint;       // fill checkpoint; empty: fill here
  std::string out_dir;              // empty: no files
  std::string checkpoint_path;      // coupled checkpoint (resume); empty: out_dir/spout_checkpoint
  double checkpoint_every_s = 0.25; // simulated seconds between checkpoints (0: never)
  bool resume = false;              // continue from checkpoint_path if it exists
  // Stop (checkpoint written, SpoutResult::stopped) once this simulated time
  // is reached: 0 = run to the end. For tests of resume and for splitting a
  // long run into sessions.
  double stop_at_s = 0;
  // A stop request (dem::RequestStop, from the app's SIGINT/SIGTERM handler)
  // is honoured the same way after the current fluid step; stop_signal says so.
  // Divergence guard: a particle faster than this (m/s) or not finite, or a
  // non-finite gas field, stops the run with dem::DivergenceError naming the
  // particle or cell, step and time; DIR/diverged.json and
  // series.partial.csv are written, the last good checkpoint is kept.
  // 0: dem_core's contact-resolution bound r_min / dt (docs/dem.md).
  double max_particle_speed_m_s = 0;
  bool write_fields = true;         // HDF5/XDMF snapshots per velocity bin
  double log_every_s = 0.05;        // simulated seconds between progress lines
  std::function<void(const std::string&)> log;  // progress lines; may be empty
};

struct SpoutCurvePoint {
  std::string branch;       // "rising" | "falling" | "point"
  double u_m_s = 0;         // bin centre (mean inlet velocity of the samples)
  double dp_pa = 0;         // mean bed pressure drop
  double dp_sd_pa = 0;      // standard deviation of the samples
  int samples = 0;
  bool channel = false;     // solid-fraction criterion: open channel in this bin
  double axis_solid_fraction_max = 0;  // largest time-averaged solid fraction on the axis in the bed
};

struct SpoutResult {
  std::vector<SpoutCurvePoint> curve;
  double u_ms_pressure_m_s = std::numeric_limits<double>::quiet_NaN();
  double u_ms_solid_fraction_m_s = std::numeric_limits<double>::quiet_NaN();
  double u_ms_solid_fraction_first_closed_m_s = std::numeric_limits<double>::quiet_NaN();  // single-bin rule
  double dp_peak_pa = std::numeric_limits<double>::quiet_NaN();
  double dp_stable_pa = std::numeric_limits<double>::quiet_NaN();
  double bed_weight_per_area_pa = 0;   // W / A_bottom, for scale
  int n_particles = 0;
  double particle_diameter_m = 0;
  double cell_size_m = 0;     // the gas cell used (SpoutCellSize)
  double coarse_grain_ratio = 1;
  double simulated_time_s = 0;
  double wall_time_s = 0;
  std::string turbulence_model;
  std::string notes;                   // what the criteria found (human-readable)
  bool stopped = false;                // stop_at_s reached or a stop requested: checkpoint written, no curve yet
  int stop_signal = 0;                 // the signal whose stop request ended the run (dem::StopRequested); 0: none
};

// Runs the protocol. Throws InputError for bad options, std::runtime_error
// for a failed simulation (e.g. Courant limit).
SpoutResult RunSpout(const ParameterSet& set, const SpoutedBedGeometry& geometry, const SpoutRunOptions& options);

// The quick-mode options (clearly a reduced run): coarse_grain_ratio 1.5 and
// shorter ramps; see docs/spouted_bed.md.
SpoutRunOptions QuickSpoutOptions(int load_g);

// The reference paper's particle count for a load: 29,399 / 20,743 / 13,857.
int ReferenceParticleCount(int load_g);
struct FillOptions;  // spouted_bed_fill.hpp (not included here: the fuzz replay targets build without the bench headers)
// The DEM options a run of `o` builds its system with before it reads a bed
// (step, parcel diameter, skin; also what `demcal gci --bed` rebuilds).
FillOptions FillOptionsFor(const ParameterSet& set, const SpoutRunOptions& o);
// The coupling options of a run of `o` (drag law, mapping, coupling
// interval, coarse-grain ratio, the particles above the gas outlet ignored;
// also what `demcal gci --bed` maps the frozen bed with).
cfd::CouplingOptions SpoutCouplingOptions(const SpoutRunOptions& o);
// The run's gas cell size (m): o.cell_size_m, or 3 original particle diameters when it is 0.
double SpoutCellSize(const ParameterSet& set, const SpoutRunOptions& o);
// The void-fraction mapping a run of `o` uses: "kernel" on the packed-bed path, else o.mapping.
std::string SpoutMappingName(const SpoutRunOptions& o);

std::string SpoutResultJson(const SpoutResult& r, const SpoutRunOptions& o);

// ---- the criteria on their own (used by RunSpout; exposed for tests)
struct SpoutCriteria {
  double u_ms_pressure_m_s = std::numeric_limits<double>::quiet_NaN();
  double u_ms_solid_fraction_m_s = std::numeric_limits<double>::quiet_NaN();
  double u_ms_solid_fraction_first_closed_m_s = std::numeric_limits<double>::quiet_NaN();  // single-bin rule
  double dp_peak_pa = std::numeric_limits<double>::quiet_NaN();
  double dp_stable_pa = std::numeric_limits<double>::quiet_NaN();
  std::string notes;
};
// From binned branches (SpoutCurvePoint with branch "rising"/"falling" and
// `channel` set): dp_peak = max of the rising bins; on the falling branch,
// sorted by falling velocity, the stable level is the mean dp of the upper
// third of the bins (extended down to the last bin before the jump), the
// pressure U_ms is where dp first exceeds stable x (1 + dp_jump_fraction) in
// two consecutive bins (linear between the last stable bin and the first bin
// above it; one bin above is a fluctuation, not a collapse). The
// solid-fraction U_ms: going down the falling branch, the spout has collapsed
// at the first run of closed-channel bins at least channel_closed_bins long,
// or reaching the end of the branch; a shorter closed run with an open bin
// below it is a fluctuation. U_ms = midpoint between the last open bin above
// the collapse and the first closed one. u_ms_solid_fraction_first_closed_m_s
// is the same with channel_closed_bins = 1 (the first closed bin: the rule
// before 2026-12-13, kept so both can be reported).
SpoutCriteria ApplySpoutCriteria(const std::vector<SpoutCurvePoint>& curve, double dp_jump_fraction,
                                 int channel_closed_bins = 2);
// Reads a curve.csv written by RunSpout (comment lines '#'; columns branch,
// u_m_s, dp_pa, dp_sd_pa, samples, channel, axis_solid_fraction_max). Throws
// InputError (file, line, column, value, rule).
std::vector<SpoutCurvePoint> ReadSpoutCurveCsv(const std::string& path);
// `demcal spout --reanalyse`: the criteria again on a finished run's
// curve.csv (the channel flags per bin come from the run and its threshold);
// dir/result.json rewritten with the new criteria fields, the first version
// kept as result.orig.json. dp_jump_fraction <= 0: the run's; closed bins 0:
// the default. Returns the new result.json text. Throws InputError.
std::string ReanalyseSpoutRun(const std::string& dir, double dp_jump_fraction, int channel_closed_bins);
// A 4-connected path of `inside` cells with phi < threshold from the top row
// (k = nz - 1, the freeboard) down to row k_bed0 (the lowest layer above the
// screen)? phi and inside: nx * nz, index k * nx + i.
bool OpenSpoutChannel(const std::vector<double>& phi, int nx, int nz, int k_bed0, const std::vector<char>& inside,
                      double threshold);

// Channel bottleneck of a central plane: over the 4-connected paths of
// `inside` cells from the top row down to row k_bed0, the smallest value of
// the largest phi met on the path (+inf when no path). OpenSpoutChannel(phi,
// ..., threshold) is true exactly when this is below threshold; the holds
// report it as the channel's solid fraction.
double ChannelBottleneck(const std::vector<double>& phi, int nx, int nz, int k_bed0, const std::vector<char>& inside);

// ---- Holds (spout_holds.hpp has the design and the estimator)

// Developed spouting from the static bed, the start of every hold.
struct SpoutStartOptions {
  double u_develop_m_s = 19.0;       // inlet velocity of the developed spout (the ramp's top)
  double develop_time_s = 0.5;       // from the static bed (5 assumed pulsation periods)
  double reference_average_s = 0.3;  // last part of it averaged: dp_reference (stable spouting drop)
  int n_start_states = 3;            // checkpoints at develop_time + k spacing (replicates' perturbed starts)
  double start_spacing_s = 0.05;     // half an assumed period: the pulsation's phase differs
};
struct SpoutStart {
  std::vector<std::string> checkpoints;  // coupled checkpoint prefixes, one per start state
  std::vector<double> times_s;
  double dp_reference_pa = 0, dp_reference_sd_pa = 0;
  bool dp_reference_stationary = false;  // its window's halves agree (6 blocks, StationarityCheck)
  double static_surface_z_m = 0;   // the static bed's surface (MeasureBed height above the screen + screen z)
  double bed_mass_kg = 0;
  double simulated_time_s = 0, wall_time_s = 0;
  double u_develop_m_s = 0;
  // Largest Courant number dt (max|u| + max|v| + max|w|) / dx over the
  // averaging window of the developed spout (NaN in start records written
  // before it was kept). The holds design caps its velocities with it
  // (HoldUMaxFromCourant).
  double courant_max = std::numeric_limits<double>::quiet_NaN();
};
// The highest inlet velocity a hold may use with the start's coupling
// interval: the Courant number of the gas grows about in proportion to the
// inlet velocity, and the coupling refuses a fluid step above Courant 1, so
// U_max = u_develop * safety / courant_max. `safety` (default 0.8) leaves
// room for the transient after the step to U and for the pulsation peaks
// beyond the window's maximum. +infinity when courant_max is not finite or
// not positive (no cap known). Never below u_develop (it ran).
double HoldUMaxFromCourant(double courant_max, double u_develop_m_s, double safety = 0.8);
// Applies that cap to a design (u_max rounded down to 0.5 m/s, u_high not
// above it); true when it lowered u_max.
bool CapHoldDesignAtCourantLimit(const SpoutStart& start, HoldDesign* design);
// Fills the bed (or reads o.bed_checkpoint), runs the developed spout and
// writes o.out_dir/start/ (checkpoints and start.json). With o.resume and a
// complete start.json, reads it back instead. Throws InputError / runtime_error.
SpoutStart PrepareSpoutStart(const ParameterSet& set, const SpoutedBedGeometry& geometry, const SpoutRunOptions& o,
                             const SpoutStartOptions& so);
SpoutStart LoadSpoutStart(const std::string& out_dir);  // throws InputError when missing or invalid
// The start record's text (`path` for the messages), validated: at least one
// checkpoint prefix with one finite time each, finite pressure drops with
// dp_reference_sd_pa >= 0, bed_mass_kg and u_develop_m_s > 0, times >= 0,
// courant_max null or >= 0. Throws InputError naming the field, the value and
// the rule (spout_run_state.cpp).
SpoutStart SpoutStartFromJson(const std::string& text, const std::string& path);

struct SpoutHoldOptions {
  double period_s = 0.1;          // ASSUMED pulsation period = block length (docs/spouted_bed.md section 9)
  double settle_s = 0.3;          // discarded after the step to U (3 periods)
  int window_blocks = 10;         // averaging window: 10 periods
  int max_extension_blocks = 5;   // a non-stationary window is extended block by block up to this
  double fountain_mass_fraction = 1e-3;  // fountain height: the level with this fraction of the bed mass above it
  double spout_region_radius_m = 0;      // 0: the cone bottom radius
  HoldThresholds thresholds;             // dp_reference_pa is taken from the start
  double sample_every_s = 0;             // series sampling (0: 4 fluid steps)
  // A running hold writes a checkpoint (o.out_dir/holds/hold_NNNN_ckpt.*:
  // the coupled state and the hold's sums, blocks and series so far) every
  // this many periods of hold time, settling included, and on SIGINT/SIGTERM;
  // a rerun of the hold continues from it and gives the bits an uninterrupted
  // hold gives. 0: none (a killed hold is redone from its start state).
  int checkpoint_every_periods = 2;
  int stop_after_checkpoints = 0;  // test hook: throw HoldInterrupted after this many checkpoints (0: never)
};
// A hold stopped by a stop request (dem::StopRequested: SIGINT/SIGTERM) or
// the test hook, after writing its checkpoint. signal: the signal, 0 for the hook.
class HoldInterrupted : public std::runtime_error {
 public:
  HoldInterrupted(const std::string& what, int signal) : std::runtime_error(what), signal_(signal) {}
  int signal() const { return signal_; }

 private:
  int signal_;
};
// One hold: from start state it.start_state, inlet set to it.u_m_s, run and
// classified (spout_holds.hpp, ClassifyHold). Writes
// o.out_dir/holds/hold_NNNN_series.csv (t, U, dp, fountain height and mass,
// channel bottleneck of each sample's plane) and returns the record (the
// caller writes the record file). Continues from the hold's checkpoint when
// one of the same hold exists (SpoutHoldOptions::checkpoint_every_periods)
// and removes it when done; throws HoldInterrupted on a stop request, and
// InputError when the checkpoint's state file is damaged.
HoldRecord RunSpoutHold(const ParameterSet& set, const SpoutedBedGeometry& geometry, const SpoutRunOptions& o,
                        const SpoutStart& start, const SpoutHoldOptions& ho, const HoldPlanItem& it);

}  // namespace demcal::calib
