// The bed-level diagnosis of issue 13 (point 3): what the spouted-bed
// simulation gets wrong about U_ms, from holds studies (spout_holds.hpp) of
// a baseline and of candidate extensions, each with its 95 % interval.
//
// Input: a manifest (TOML) that lists the studies (candidate, scale, load,
// folder with the study's result.json) and, per candidate, whether its
// extension keeps the fixed-bed and bench checks. The measured U_ms per load
// comes from the reference case (published, spouting.u_ms_measured).
//
// Per study and criterion: the deviation U_ms - measured with its interval
// [low - measured, high - measured]; per candidate and load: the effect
// against the baseline of the same scale and load. The effect's interval is
// an approximation: the two studies are independent and each side of the
// difference combines the matching sides of the two profile-likelihood
// intervals in quadrature (the intervals are not symmetric, so neither is
// this one).
//
// The rule (issue 13, design.md section 1): a candidate is named as the
// cause only when, at every load of the reference case, its study's interval
// by the primary criterion contains the measured U_ms, the baseline's did
// not at one load at least, and its extension keeps the fixed-bed and bench
// checks ("kept" in the manifest, with the evidence). Anything less is
// reported as what it is: not run, incomplete (loads missing), excluded (with
// its effect per load) or unverified (checks not run). Nothing is fitted.
#pragma once

#include <cstddef>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace demcal::calib {

// One criterion's estimate of one study (result.json "u_ms_estimates").
struct BedStudyEstimate {
  std::string criterion;  // fountain | channel | pressure
  bool bracketed = false;  // false: u_ms_m_s null in the study (reason says why)
  double u_ms_m_s = std::numeric_limits<double>::quiet_NaN();
  double ci_low_m_s = std::numeric_limits<double>::quiet_NaN();
  double ci_high_m_s = std::numeric_limits<double>::quiet_NaN();
  int n_holds = 0;
  double transition_width_m_s = std::numeric_limits<double>::quiet_NaN();
  std::string reason;
};

// One study of the manifest and what its result.json holds.
struct BedStudy {
  std::string candidate;  // "baseline" or a candidate's name
  std::string scale;      // "full" (coarse-grain ratio 1) | "quick" (> 1)
  int load_g = 0;
  std::string dir;        // as resolved (relative paths from the manifest's folder)
  std::string note;       // optional, from the manifest
  std::size_t line = 0;   // the manifest line of its [[study]] table
  // From result.json:
  std::string parameter_set, drag_law, turbulence_model;
  std::string geometry, mapping;   // empty when the study's result.json predates them (session 14)
  bool packed_bed_path = false;
  double cell_size_m = 0;          // 0: not recorded
  double coarse_grain_ratio = 1;
  int n_holds = 0;
  bool complete = false;
  double simulated_time_s = 0, hold_wall_time_s = 0;
  std::vector<BedStudyEstimate> estimates;
  // A derived study (a candidate with a velocity rescale, below): not a run,
  // but the baseline's study of the same scale and load with every velocity
  // (U_ms, interval, width) times u_scale; `derived_from` is that study's dir.
  bool derived = false;
  double u_scale = 1.0;
  std::string derived_from;
  const BedStudyEstimate* Find(const std::string& criterion) const;
};

// A mechanism the diagnosis may name. The built-in catalog holds issue 13's
// list; a manifest may declare more ([candidate.NAME] with mechanism and
// extension).
struct BedCandidate {
  std::string name;
  std::string mechanism;  // the physical cause it stands for
  std::string extension;  // what the model change is, and how to run it
  std::string range;      // the bound it must stay within (design.md section 1)
  std::string checks = "not_run";  // kept | broken | not_run (manifest)
  std::string checks_evidence;     // the manifest's sentence (tests, docs)
  // A velocity rescale (empty: none): a geometry TOML whose velocity inlet
  // differs from the shipped geometry's only in its diameter. Every inlet
  // velocity is referred to that section, so at equal flow rate U changes by
  // u_scale = (D_shipped / D_candidate)^2; if the bed responds to the flow
  // rate (the throat, divergent and cone are the same), every U_ms of the
  // baseline maps to the candidate's as U_ms x u_scale, interval and width
  // too (the holds' classes unchanged, the logistic fit in U is then
  // equivariant under the scale). With derive_from_baseline (manifest,
  // default false) the loader derives such a study from each baseline study
  // where the candidate has none of its own; the verdict "named" then also
  // needs one real study at that scale that agrees with its derived
  // prediction (DiagnoseBed, rescale_checks). Every real study of a rescale
  // candidate is checked against its prediction, derived or not.
  std::string rescale_geometry;
  double u_scale = 1.0;
  bool derive_from_baseline = false;
};
const std::vector<BedCandidate>& BedCandidateCatalog();

struct BedDiagnosisManifest {
  std::string path;
  std::string primary_criterion = "fountain";  // the experiment's (docs/spouted_bed.md section 9)
  std::vector<BedCandidate> candidates;         // the catalog, with the manifest's checks, plus its own
  std::vector<BedStudy> studies;
};

// Reads the manifest and every study's result.json. Throws InputError (file,
// line, key, value, rule) for a bad manifest, a missing or unreadable
// result.json, or a study whose result.json contradicts its manifest row
// (load, scale).
BedDiagnosisManifest LoadBedDiagnosisManifest(const std::string& path);
// The shipped manifest, experiments_data/spouted_bed/bed_diagnosis.toml of
// the source tree (wherever the command runs).
std::string DefaultBedDiagnosisManifestPath();

// The deviation of one estimate from the measured value.
struct BedDeviation {
  std::string candidate, scale, criterion;
  int load_g = 0;
  double measured_m_s = 0;
  bool bracketed = false;
  double u_ms_m_s = std::numeric_limits<double>::quiet_NaN();
  double deviation_m_s = std::numeric_limits<double>::quiet_NaN();  // u_ms - measured
  double deviation_low_m_s = std::numeric_limits<double>::quiet_NaN();
  double deviation_high_m_s = std::numeric_limits<double>::quiet_NaN();
  bool measured_inside = false;  // low <= measured <= high
  // The reference paper's own CFD-DEM U_ms at this load (published, its
  // channel criterion; reference_case.toml spouting.u_ms_simulated_paper)
  // and whether this study's interval contains it: a model-against-model
  // comparison beside the model-against-measurement one.
  double paper_cfd_dem_m_s = std::numeric_limits<double>::quiet_NaN();
  bool paper_cfd_dem_inside = false;
  int n_holds = 0;
  bool derived = false;  // from a derived study (BedStudy::derived): not a run
};

// A candidate's effect at one load and scale, by the primary criterion.
struct BedEffect {
  int load_g = 0;
  std::string scale;
  double effect_m_s = std::numeric_limits<double>::quiet_NaN();  // candidate - baseline
  double effect_low_m_s = std::numeric_limits<double>::quiet_NaN();
  double effect_high_m_s = std::numeric_limits<double>::quiet_NaN();
  bool resolved = false;          // the effect's interval excludes zero
  bool toward_measured = false;   // it moves U_ms toward the measured value
  bool inside_after = false;      // the candidate's interval contains the measured value
};

struct BedVerdict {
  std::string candidate;
  std::string scale;
  // not_run | incomplete | excluded | unverified | breaks_checks | named
  std::string verdict;
  std::string why;
  std::vector<BedEffect> effects;
  std::vector<int> missing_loads;
  // The widest 95 % half-width of the candidate's primary-criterion
  // intervals over its loads (NaN without one): a "named" verdict resting on
  // intervals wider than issue 12's 0.3 m/s target says so in `why`.
  double max_ci95_half_width_m_s = std::numeric_limits<double>::quiet_NaN();
};

// Issue 12's target half-width of a U_ms interval [m/s]; a cause named from
// wider intervals is reported as weak evidence.
inline constexpr double kTargetHalfWidth_m_s = 0.3;

struct BedDiagnosis {
  std::string primary_criterion;
  std::vector<int> reference_loads_g;
  std::vector<BedDeviation> deviations;  // every study x criterion
  std::vector<BedVerdict> verdicts;      // every candidate x scale with a baseline (and the not-run ones)
  // Quick minus full scale of the baseline, per load and criterion where both
  // exist (issue 12: the offset of quick mode, so that it can be used
  // knowingly); interval as for the effects.
  struct ScaleOffset {
    int load_g = 0;
    std::string criterion;
    double offset_m_s = std::numeric_limits<double>::quiet_NaN();
    double low_m_s = std::numeric_limits<double>::quiet_NaN();
    double high_m_s = std::numeric_limits<double>::quiet_NaN();
    bool resolved = false;  // the interval excludes zero
  };
  std::vector<ScaleOffset> quick_minus_full;
  // The load trend by the primary criterion, per candidate (baseline
  // included) and scale with bracketed studies at the lightest and the
  // heaviest reference load: the relative deviation at the lightest minus
  // that at the heaviest, in percentage points, with its interval (each
  // study's interval divided by its measured value, the sides in
  // quadrature as for the effects). The reference paper's own CFD-DEM gives
  // -0.9 / -6.9 / -20.5 % at 400 / 300 / 200 g, a trend of -19.6 points
  // (published U_ms values, reference case); a model that reproduces the
  // measurement has a trend of 0.
  struct LoadTrend {
    std::string candidate, scale;
    int light_load_g = 0, heavy_load_g = 0;
    double trend_points = std::numeric_limits<double>::quiet_NaN();
    double low_points = std::numeric_limits<double>::quiet_NaN();
    double high_points = std::numeric_limits<double>::quiet_NaN();
    bool resolved = false;  // the interval excludes zero
  };
  std::vector<LoadTrend> load_trends;
  // A velocity-rescale candidate's real study against its derived
  // prediction (the baseline's estimate x u_scale), by criterion: the
  // difference real - predicted with its interval (as for the effects);
  // consistent when that interval contains 0.
  struct RescaleCheck {
    std::string candidate, scale, criterion;
    int load_g = 0;
    double u_scale = 1.0;
    double predicted_m_s = std::numeric_limits<double>::quiet_NaN();
    double predicted_low_m_s = std::numeric_limits<double>::quiet_NaN();
    double predicted_high_m_s = std::numeric_limits<double>::quiet_NaN();
    double run_m_s = std::numeric_limits<double>::quiet_NaN();
    double run_low_m_s = std::numeric_limits<double>::quiet_NaN();
    double run_high_m_s = std::numeric_limits<double>::quiet_NaN();
    double difference_m_s = std::numeric_limits<double>::quiet_NaN();
    double difference_low_m_s = std::numeric_limits<double>::quiet_NaN();
    double difference_high_m_s = std::numeric_limits<double>::quiet_NaN();
    bool consistent = false;
  };
  std::vector<RescaleCheck> rescale_checks;
  // Issue 13's "gain reported as before/after deviation per load with
  // intervals": per candidate, scale and load where the baseline and the
  // candidate both have a bracketed estimate by the primary criterion, the
  // deviation from the measured U_ms before (the baseline's) and after (the
  // candidate's), each with its own 95 % interval, and the gain |before| -
  // |after| of the point estimates (> 0: the candidate comes closer; its
  // uncertainty is the effect's, BedEffect).
  struct Gain {
    std::string candidate, scale;
    int load_g = 0;
    bool derived = false;  // the candidate's study is derived (BedStudy::derived)
    double before_m_s = std::numeric_limits<double>::quiet_NaN();
    double before_low_m_s = std::numeric_limits<double>::quiet_NaN();
    double before_high_m_s = std::numeric_limits<double>::quiet_NaN();
    double after_m_s = std::numeric_limits<double>::quiet_NaN();
    double after_low_m_s = std::numeric_limits<double>::quiet_NaN();
    double after_high_m_s = std::numeric_limits<double>::quiet_NaN();
    double gain_m_s = std::numeric_limits<double>::quiet_NaN();
    bool inside_before = false, inside_after = false;
  };
  std::vector<Gain> gains;
  double paper_cfd_dem_trend_points = std::numeric_limits<double>::quiet_NaN();
  // Per scale: the baseline's loads outside their interval, the named cause
  // (empty: none) and a one-line conclusion.
  struct Conclusion {
    std::string scale;
    std::vector<int> baseline_loads;
    std::vector<int> loads_outside;
    std::string cause;
    std::string summary;
  };
  std::vector<Conclusion> conclusions;
};

BedDiagnosis DiagnoseBed(const BedDiagnosisManifest& m);

nlohmann::json ToJson(const BedDiagnosis& d, const BedDiagnosisManifest& m);
// The tables for docs/validation.md (GitHub markdown).
std::string BedDiagnosisMarkdown(const BedDiagnosis& d, const BedDiagnosisManifest& m);

}  // namespace demcal::calib
