// U_ms as an estimate with a 95 % interval: holds of the inlet
// velocity from developed spouting, classified by three criteria, placed by a
// sequential design, and P(spouting | U) fitted per criterion by maximum
// likelihood. docs/spouted_bed.md section 9 gives every definition.
//
// Pieces (each testable alone):
//  - StationarityCheck: first against second half of a series of block means.
//  - ClassifyHold: a hold's block series (and its window-averaged channel
//    value) -> spouting / not spouting / undecided per criterion.
//  - FitTransition: logistic P(spouting | U) by maximum likelihood, U_ms at
//    P = 0.5, 95 % profile-likelihood interval, 10-90 % transition width.
//  - PlanNextHolds: the sequential design (bracket, bisect, replicates).
//  - RunHoldStudy: the loop over rounds of holds, spread over ranks like
//    `demcal sensitivity` (StudyComm), one result file per hold written
//    atomically, so a killed study resumes without redoing finished holds.
// The CFD-DEM part (developed-spouting start states and one hold) is in
// spouted_bed_run.hpp (PrepareSpoutStart, RunSpoutHold).
#pragma once

#include <array>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "demcal/calib/sensitivity.hpp"  // StudyComm

namespace demcal::calib {

inline constexpr double kHoldNaN = std::numeric_limits<double>::quiet_NaN();

// The three criteria, in this order everywhere (holds.csv, JSON).
inline constexpr std::array<const char*, 3> kHoldCriteria{"fountain", "channel", "pressure"};

enum class HoldClass { kNotSpouting = 0, kSpouting = 1, kUndecided = 2 };
const char* HoldClassName(HoldClass c);            // "not_spouting" | "spouting" | "undecided"
HoldClass ParseHoldClass(const std::string& name);  // throws std::invalid_argument

// First half against second half of a series of block means (each block one
// assumed pulsation period long, so neighbouring blocks are nearly
// independent): the mean and standard error (sd / sqrt(n)) of each half;
// stationary when |m1 - m2| <= z sqrt(se1^2 + se2^2) + abs_tolerance. An odd
// count leaves the middle block out. Needs at least 4 blocks (2 per half),
// else stationary = false.
struct Stationarity {
  double mean_first = kHoldNaN, se_first = kHoldNaN, mean_second = kHoldNaN, se_second = kHoldNaN;
  int blocks_per_half = 0;
  bool stationary = false;
};
Stationarity StationarityCheck(const std::vector<double>& block_means, double z = 2.0, double abs_tolerance = 1e-12);

// Per-block statistics of one hold (block k covers [settle + k T, settle + (k+1) T)).
struct HoldBlock {
  double t_end_s = 0;                 // hold time at the end of the block
  double dp_pa = 0;                   // mean bed pressure drop
  double fountain_height_m = 0;       // mean fountain height above the static surface
  double fountain_mass_kg = 0;        // mean mass above the surface in the spout region
  double channel_solid_fraction = 0;  // channel bottleneck of the block-averaged central plane
};

struct HoldThresholds {
  double fountain_height_m = 0.01;        // spouting: time-averaged fountain height >= this
  double channel_solid_fraction = 0.25;   // spouting: bottleneck of the averaged plane < this
  double dp_jump_fraction = 0.10;         // not spouting: mean dp > dp_reference (1 + this)
  double dp_reference_pa = kHoldNaN;          // stable spouting drop of the start state
  double stationarity_z = 2.0;
};

struct HoldCriterionResult {
  double value = kHoldNaN;        // the window statistic that is compared with the threshold
  double threshold = kHoldNaN;
  HoldClass cls = HoldClass::kUndecided;
  Stationarity stationarity;  // of the block values in the window
};

// The window is the last `window_blocks` blocks. fountain: the mean of the
// block fountain heights; pressure: the mean of the block dp; channel:
// `window_channel_solid_fraction` (the bottleneck of the plane averaged over
// the whole window: the reference paper's time-averaged criterion), with the
// stationarity of the block bottlenecks. A criterion whose window is not
// stationary is undecided. Throws std::invalid_argument when the window is
// longer than the blocks.
std::array<HoldCriterionResult, 3> ClassifyHold(const std::vector<HoldBlock>& blocks, int window_blocks,
                                                double window_channel_solid_fraction, const HoldThresholds& t);

// ---- One hold's record (holds/hold_NNNN.json)
struct HoldRecord {
  int index = 0;
  double u_m_s = 0;
  int start_state = 0;
  double duration_s = 0;      // simulated, settle and extensions included
  double settle_s = 0;
  double block_s = 0;         // assumed pulsation period
  int window_blocks = 0;
  int extension_blocks = 0;   // blocks added because a criterion was not stationary
  double wall_s = 0;
  std::array<HoldCriterionResult, 3> criteria;
  double dp_mean_pa = kHoldNaN, fountain_height_m = kHoldNaN, fountain_mass_kg = kHoldNaN, channel_solid_fraction = kHoldNaN;
  std::vector<HoldBlock> blocks;
  std::string series_csv;     // per-sample time series (relative to the study folder), may be empty
};
std::string HoldRecordJson(const HoldRecord& r);
HoldRecord HoldRecordFromJson(const std::string& text, const std::string& path_for_errors);  // throws InputError
// A hold's blocks as JSON rows [t_end_s, dp_pa, fountain_height_m,
// fountain_mass_kg, channel_solid_fraction] (a value that is not finite as
// null), and back: the record's "blocks" and a running hold's checkpoint.
// HoldBlocksFromJson throws nlohmann::json's errors on a malformed row.
nlohmann::json HoldBlocksJson(const std::vector<HoldBlock>& blocks);
std::vector<HoldBlock> HoldBlocksFromJson(const nlohmann::json& rows);

// ---- The transition fit
// P(spouting | U) = 1 / (1 + exp(-(U - u50) / s)), s in [s_min, s_max].
// Maximum likelihood over the decided holds of one criterion; the profile
// likelihood of u50 (s minimised for each u50 on a grid of step grid_step
// over [U_min - margin, U_max + margin]; the one-dimensional problem in
// b = 1/s is convex and solved with NLopt MMA), U_ms = the centre of the set
// where the profile is at its minimum (for separated data the whole gap
// between the highest not-spouting and lowest spouting hold is a flat
// minimum), 95 % interval = {u50 : 2 (NLL_prof - NLL_min) <= 3.841}
// (chi-square, 1 dof), edges refined by bisection between grid points.
// Transition width = 2 ln 9 s (P from 0.1 to 0.9) at the estimate.
struct TransitionFitOptions {
  double s_min_m_s = 0.01, s_max_m_s = 10.0;
  double grid_step_m_s = 0.05;   // edges of the minimum and of the interval are then refined by bisection
  double margin_m_s = 3.0;
  bool firth = true;   // Firth-penalised likelihood (finite for separated holds)
};
struct TransitionFit {
  bool bracketed = false;          // both classes among the decided holds
  std::string reason;              // why not, or notes (interval at the edge, width at a bound)
  double u_ms_m_s = kHoldNaN, ci_low_m_s = kHoldNaN, ci_high_m_s = kHoldNaN;
  double transition_width_m_s = kHoldNaN;
  bool width_at_lower_bound = false;  // separated data: the width is below what the holds resolve
  int n_holds = 0;                 // decided holds used
  int n_spouting = 0;
  double nll_min = kHoldNaN;
};
TransitionFit FitTransition(const std::vector<double>& u_m_s, const std::vector<int>& spouting,
                            const TransitionFitOptions& o = {});
// The (penalised, as o.firth says) profile negative log-likelihood at U_ms =
// mu, the scale minimised as in FitTransition: 2 (ProfileNllAt(mu) -
// fit.nll_min) is the deviance the interval compares with 3.841 (used by
// bench/holds_estimator_coverage to measure the deviance at the truth).
double ProfileNllAt(const std::vector<double>& u_m_s, const std::vector<int>& spouting, double mu_m_s,
                    const TransitionFitOptions& o = {});

// ---- The sequential design
struct HoldDesign {
  double u_low_m_s = 8.0, u_high_m_s = 19.0;   // first bracket
  double u_min_m_s = 3.0, u_max_m_s = 25.0;    // the bracket is widened up to these
  double widen_step_m_s = 3.0;
  double resolution_m_s = 0.5;     // bisection stops when the gap is at most this
  int max_holds = 12;
  int n_start_states = 3;          // replicates cycle over the start states
  int primary = 0;                 // criterion that drives the bracket and the bisection (0 fountain)
  TransitionFitOptions fit;
};
struct HoldPlanItem {
  int index = 0;
  double u_m_s = 0;
  int start_state = 0;
  std::string phase;   // "bracket" | "widen" | "bisect" | "replicate"
};
// The next n holds, a function of the finished records only (so every rank
// plans the same). Empty when the design can do no more (max_holds reached,
// or the bracket cannot be widened further). New indices follow the largest
// index among `done`.
std::vector<HoldPlanItem> PlanNextHolds(const std::vector<HoldRecord>& done, const HoldDesign& d, int n);

// Classes of one criterion over the records: (U, 0/1) of the decided holds.
void DecidedHolds(const std::vector<HoldRecord>& done, int criterion, std::vector<double>* u, std::vector<int>* y);

// ---- The study loop
using HoldEvaluator = std::function<HoldRecord(const HoldPlanItem&)>;
struct HoldStudyOptions {
  std::string out_dir;   // hold records in out_dir/holds/
  int batch = 0;         // holds per round (0: comm.size)
  int stop_after_rounds = 0;  // > 0: stop after this many rounds of holds (tests, time boxes)
  std::function<void(const std::string&)> log;
};
struct HoldStudyReport {
  int n_done_before = 0;   // records found at the start
  int n_computed = 0;      // by this rank in this run
  bool complete = false;   // the design has finished (max_holds or exhausted)
  std::vector<HoldRecord> records;   // rank 0: all, sorted by index
};
HoldStudyReport RunHoldStudy(const HoldDesign& d, const HoldEvaluator& evaluate, const StudyComm& comm,
                             const HoldStudyOptions& o);
std::vector<HoldRecord> ReadHoldRecords(const std::string& out_dir);  // sorted by index; unreadable files skipped

// result.json's u_ms_estimates (one object per criterion) and holds.csv.
std::string UmsEstimatesJson(const std::vector<HoldRecord>& records, const TransitionFitOptions& o);
void WriteHoldsCsv(const std::vector<HoldRecord>& records, const std::string& path);

// A constructed classifier for tests and `--model synthetic`: spouting with
// probability 1 / (1 + exp(-(U - u50) / s)) for every criterion (seeded by
// seed and the hold index), no simulation.
HoldEvaluator SyntheticHoldEvaluator(double u50_m_s, double s_m_s, unsigned long long seed);

}  // namespace demcal::calib
