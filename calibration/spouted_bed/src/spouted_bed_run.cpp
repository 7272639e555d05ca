// CFD-DEM runs of the conical spouted bed: see spouted_bed_run.hpp and
// docs/spouted_bed.md ("CFD-DEM runs").
#include "demcal/calib/spouted_bed_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <array>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <numeric>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spout_run_state.hpp"
#include "demcal/calib/text_file.hpp"
#include "demcal/calib/named_option.hpp"
#include "demcal/cfd/options.hpp"
#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/field_io.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/dem/progress.hpp"
#include "demcal/dem/types.hpp"
#include "demcal/dem/io.hpp"
#include "json_number.hpp"
#include "vessel_gas.hpp"

namespace demcal::calib {
namespace {
using dem::kPi;
using Clock = std::chrono::steady_clock;

// Simulated times are compared with this slack (a sum of fluid steps does
// not land exactly on a schedule time).
constexpr double kTimeTolerance_s = 1e-12;
// The time series (series.csv) keeps every 4th fluid step (t, U, dp); the
// curve's bins use every step.
constexpr long kSeriesEveryFluidSteps = 4;
// The central-plane solid fraction of a bin is sampled every 5th fluid step
// (a time average; the pressure drop is sampled every step).
constexpr long kPlaneEveryFluidSteps = 5;
// A closed spout shows a dense plug on the axis in the lowest 12 cm above
// the screen (the axis_solid_fraction_max of the curve).
constexpr double kAxisPlugHeight_m = 0.12;
// Default DEM step when dem_time_step_s is 0: 1e-5 s per unit of the
// coarse-grain ratio (the parcel's collision time grows with its diameter).
constexpr double kDefaultDemStepPerCoarseGrain_s = 1e-5;
// Default gas cell when cell_size_m is 0: 3 original particle diameters.
constexpr double kDefaultCellDiameters = 3.0;
// A cell whose open fraction is at most this is left out of the central-plane
// solid fraction (a sliver cut by the wall: 0 instead of a noisy ratio).
constexpr double kMinPlaneOpenFraction = 1e-3;
// The points protocol bins by the exact velocity in mm/s (this many bins per m/s).
constexpr double kPointBinsPerMetrePerSecond = 1000.0;
// A ramp velocity on a bin edge goes to the upper bin despite round-off.
constexpr double kBinEdgeSlack = 1e-9;
// Smallest dp step between the last stable bin and the jump bin in the
// interpolation of the pressure criterion's crossing (no division by 0).
constexpr double kMinDpStep_pa = 1e-12;
// The falling branch needs this many bins for the criteria; its stable
// level is the mean of its upper 1 / this (the highest velocities).
constexpr std::size_t kFallingThirds = 3;
// The holds' develop run (and one hold) ramps down to at most this fraction
// of the develop velocity (SpoutRunOptions::u_low_m_s of the falling protocol).
constexpr double kDevelopLowFraction = 0.5;
// The start's stationarity test splits its reference window into this many
// block means (StationarityCheck: first half against second).
constexpr std::size_t kReferenceBlocks = 6;
// A hold samples the fountain and plane every this many fluid steps when
// SpoutHoldOptions::sample_every_s is 0.
constexpr long kHoldSampleEveryFluidSteps = 4;

InputError OptionError(const std::string& field, const std::string& value, const std::string& rule) {
  return InputError("spout options", 0, InputError::FieldKind::kKey, field, value, rule);
}

std::string Num(double v) { return FormatNumberForMessage(v); }
// Human text of the criteria notes: velocities to 0.01 m/s, pressures to
// 1 Pa (the full values are in the JSON numbers).
std::string Fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
std::string Speed(double v) { return Fixed(v, 2); }
std::string Pressure(double v) { return Fixed(v, 0); }
std::string Percent(double v) {  // 100 * 0.3 = 30.000000000000004
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// The branch of the curve a fluid step belongs to. The values are those of
// the run checkpoint's JSON (bins' "branch") and order the curve's bins.
enum class Branch : int {
  kHold = -1,    // held at u_high between rise and fall: not recorded
  kRising = 0,   // ramp up
  kFalling = 1,  // ramp down (the branch of the U_ms criteria)
  kPoint = 2,    // one velocity of the points protocol
};

const char* BranchName(Branch b) {
  switch (b) {
    case Branch::kRising: return "rising";
    case Branch::kFalling: return "falling";
    case Branch::kPoint: return "point";
    case Branch::kHold: break;
  }
  return "hold";
}

// Inlet velocity and branch of the ramp / falling protocols at time t since
// the start of the run.
struct Schedule {
  SpoutProtocol protocol;
  double u_low, u_high, rate, hold, start;
  double rise_time() const { return protocol == SpoutProtocol::kRamp ? (u_high - u_low) / rate : 0.0; }
  double fall_start() const {
    return protocol == SpoutProtocol::kRamp ? start + rise_time() + hold : start + hold;
  }
  double end() const { return fall_start() + (u_high - u_low) / rate; }
  std::pair<double, Branch> at(double t) const {
    if (protocol == SpoutProtocol::kRamp) {
      if (t < start) return {u_low, Branch::kRising};
      if (t < start + rise_time()) return {u_low + rate * (t - start), Branch::kRising};
    }
    if (t < fall_start()) return {u_high, Branch::kHold};
    return {std::max(u_low, u_high - rate * (t - fall_start())), Branch::kFalling};
  }
};

// Accumulators of one velocity bin of one branch.
using Bin = SpoutBinSums;  // spout_run_state.hpp

struct RunState {
  std::map<std::pair<Branch, int>, Bin> bins;  // (branch, bin index)
  std::vector<std::array<double, 3>> series;  // t, u, dp (every record_every steps)
  double time_s = 0;                          // simulated time since the start of the run
  long steps = 0;
};

nlohmann::json StateToJson(const RunState& s) {
  nlohmann::json j;
  j["time_s"] = s.time_s;
  j["steps"] = s.steps;
  j["series"] = s.series;
  nlohmann::json b = nlohmann::json::array();
  for (const auto& [k, v] : s.bins)
    b.push_back({{"branch", static_cast<int>(k.first)}, {"index", k.second}, {"u_sum", v.u_sum}, {"dp_sum", v.dp_sum},
                 {"dp_sq", v.dp_sq}, {"n", v.n}, {"phi_sum", v.phi_sum}, {"phi_n", v.phi_n}});
  j["bins"] = b;
  return j;
}

// The run state of a validated state file (spout_run_state.hpp has the rules).
RunState StateFromRecord(const SpoutRunStateRecord& r) {
  RunState s;
  s.time_s = r.time_s;
  s.steps = r.steps;
  s.series = r.series;
  for (const SpoutRunStateBin& b : r.bins) s.bins[{static_cast<Branch>(b.branch), b.index}] = static_cast<const Bin&>(b);
  return s;
}

using dem::WriteFileAtomically;  // temporary name, fsync, rename (dem/durable_file.hpp)

// The time series as CSV (series.csv; series.partial.csv of a stopped or
// diverged run).
std::string SeriesCsv(const RunState& st) {
  std::ostringstream f;
  f << "time_s,u_m_s,dp_pa\n";
  for (const auto& s : st.series) f << s[0] << ',' << s[1] << ',' << s[2] << '\n';
  return f.str();
}

// The coupled checkpoint of a run is three files: <ckpt>.g<steps>.dem.h5 and
// .gas.h5 (each written atomically), then <ckpt>.state.json naming that
// generation. The state file's rename commits the set, so a kill at any
// moment (SIGKILL included) leaves a complete set, older or newer; the files
// of the generation it replaced are removed after the commit.
// The generation a run checkpoint's state file names ("" when there is no
// readable state file).
std::string CheckpointGeneration(const std::string& state_path) {
  if (!std::filesystem::exists(state_path)) return "";
  try {
    std::ifstream f(state_path);
    return nlohmann::json::parse(f).value("checkpoint_files", std::string());
  } catch (const std::exception&) {
    return "";
  }
}

// Removes generation `gen`'s files from `dir`. Only a plain file name is
// removed (a damaged state never names another folder).
void RemoveCheckpointGeneration(const std::filesystem::path& dir, const std::string& gen) {
  if (gen.empty() || gen.find('/') != std::string::npos || gen == "..") return;
  std::error_code ec;
  for (const char* ext : {".dem.h5", ".gas.h5"}) std::filesystem::remove(dir / (gen + ext), ec);
}

void WriteRunCheckpoint(const cfd::CfdDemCoupling& cpl, const std::string& ckpt, const nlohmann::json& state) {
  namespace fs = std::filesystem;
  const std::string state_path = ckpt + ".state.json";
  const std::string previous = CheckpointGeneration(state_path);
  const std::string gen = fs::path(ckpt).filename().string() + ".g" + std::to_string(state.at("steps").get<long>());
  const fs::path dir = fs::path(ckpt).parent_path();
  cpl.WriteCheckpoint((dir / gen).string());
  nlohmann::json j = state;
  j["checkpoint_files"] = gen;  // beside the state file
  WriteFileAtomically(state_path, j.dump());
  if (previous != gen) RemoveCheckpointGeneration(dir, previous);
}

// The prefix to read a run checkpoint from: the generation its state names,
// or <ckpt> itself (state files written before generations existed).
std::string RunCheckpointPrefix(const std::string& ckpt, const std::string& gen) {
  if (gen.empty()) return ckpt;
  return (std::filesystem::path(ckpt).parent_path() / gen).string();
}

// The coupled model of one run: DEM scene + gas solver + coupling.
struct Model {
  DemScene scene;
  std::unique_ptr<cfd::CfdDemCoupling> coupling;
  int jc0 = 0, jc1 = 0;  // the two cell rows straddling y = 0
  int k_bed0 = 0;        // lowest cell layer with its centre above the screen
};

// Height of the top cell layer's centres: the upper end of the frictional
// pressure drop (the gas outlet).
double TopCellCentreZ_m(const cfd::Grid& g) { return g.origin().z() + (g.nz() - 0.5) * g.dx(); }

}  // namespace

int ReferenceParticleCount(int load_g) {
  // Reference paper, section 4.2: "29,399, 20,743, and 13,857 particles".
  if (load_g == 400) return 29399;
  if (load_g == 300) return 20743;
  if (load_g == 200) return 13857;
  throw InputError("options", 0, InputError::FieldKind::kKey, "load_g", std::to_string(load_g),
                   "must be 400, 300 or 200 (the reference paper's loads; give a particle count for others)");
}

SpoutRunOptions QuickSpoutOptions(int load_g) {
  SpoutRunOptions o;
  o.load_g = load_g;
  o.coarse_grain_ratio = 1.5;
  o.cell_size_m = 3.0 * 2.93e-3;  // 3 original diameters (2 parcel diameters), as the full run
  o.coupling_interval = 8;        // fluid step 1.2e-4 s (Courant about 0.7 in the 19 m/s throat jet)
  o.protocol = SpoutProtocol::kRamp;
  o.u_low_m_s = 8.0;
  o.u_high_m_s = 19.0;
  o.ramp_rate_m_s2 = 15.0;
  o.start_time_s = 0.1;
  o.hold_time_s = 0.15;
  o.bin_width_m_s = 1.0;
  o.checkpoint_every_s = 0.25;
  return o;
}

namespace {

void Validate(const SpoutRunOptions& o) {
  ReferenceParticleCount(o.load_g);
  if (!(o.coarse_grain_ratio >= 1.0 && o.coarse_grain_ratio <= 4.0))
    throw OptionError("coarse_grain_ratio", Num(o.coarse_grain_ratio), "must be in [1, 4]");
  if (o.n_particles < 0) throw OptionError("n_particles", std::to_string(o.n_particles), "must be >= 0");
  if (o.protocol != SpoutProtocol::kPoints) {
    if (!(o.u_low_m_s > 0)) throw OptionError("u_low_m_s", Num(o.u_low_m_s), "must be > 0");
    if (!(o.u_high_m_s > o.u_low_m_s))
      throw OptionError("u_high_m_s", Num(o.u_high_m_s), "must be above u_low_m_s = " + Num(o.u_low_m_s));
    if (!(o.ramp_rate_m_s2 > 0)) throw OptionError("ramp_rate_m_s2", Num(o.ramp_rate_m_s2), "must be > 0");
    if (!(o.bin_width_m_s > 0)) throw OptionError("bin_width_m_s", Num(o.bin_width_m_s), "must be > 0");
    if (!(o.hold_time_s >= 0)) throw OptionError("hold_time_s", Num(o.hold_time_s), "must be >= 0");
    if (!(o.start_time_s >= 0)) throw OptionError("start_time_s", Num(o.start_time_s), "must be >= 0");
  } else {
    if (o.velocities_m_s.empty()) throw OptionError("velocities_m_s", "[]", "the points protocol needs velocities");
    for (double u : o.velocities_m_s)
      if (!(u > 0)) throw OptionError("velocities_m_s", Num(u), "every velocity must be > 0");
    if (!(o.point_time_s > 0)) throw OptionError("point_time_s", Num(o.point_time_s), "must be > 0");
    if (!(o.average_time_s > 0 && o.average_time_s < o.point_time_s))
      throw OptionError("average_time_s", Num(o.average_time_s), "must be in (0, point_time_s)");
  }
  if (!(o.gas_density_kg_m3 > 0)) throw OptionError("gas_density_kg_m3", Num(o.gas_density_kg_m3), "must be > 0");
  if (!(o.gas_viscosity_pa_s > 0)) throw OptionError("gas_viscosity_pa_s", Num(o.gas_viscosity_pa_s), "must be > 0");
  if (!(o.pressure_tolerance > 0 && o.pressure_tolerance < 1e-3))
    throw OptionError("pressure_tolerance", Num(o.pressure_tolerance), "must be in (0, 1e-3)");
  if (o.cell_size_m < 0) throw OptionError("cell_size_m", Num(o.cell_size_m), "must be >= 0 (0: 3 d)");
  if (o.dem_time_step_s < 0) throw OptionError("dem_time_step_s", Num(o.dem_time_step_s), "must be >= 0 (0: default)");
  if (!(o.dem_skin_m >= 0)) throw OptionError("dem_skin_m", Num(o.dem_skin_m), "must be >= 0 (0: default)");
  if (o.coupling_interval < 1)
    throw OptionError("coupling_interval", std::to_string(o.coupling_interval), "must be an integer >= 1");
  if (o.dem_sort_every_steps < 0)
    throw OptionError("dem_sort_every_steps", std::to_string(o.dem_sort_every_steps), "must be >= 0 (0: never)");
  if (!(o.dp_jump_fraction > 0)) throw OptionError("dp_jump_fraction", Num(o.dp_jump_fraction), "must be > 0");
  if (!(o.channel_solid_fraction > 0 && o.channel_solid_fraction < 0.6))
    throw OptionError("channel_solid_fraction", Num(o.channel_solid_fraction), "must be in (0, 0.6)");
  if (o.channel_closed_bins < 1)
    throw OptionError("channel_closed_bins", std::to_string(o.channel_closed_bins), "must be >= 1");
  if (!(o.log_every_s > 0)) throw OptionError("log_every_s", Num(o.log_every_s), "must be > 0");
  RequireDragLawAndMapping("spout options", o.drag_law, o.mapping);
  RequireNamedOption("spout options", "turbulence_model", o.turbulence_model, cfd::kTurbulenceModels);
  RequireNamedOption("spout options", "pressure_solver", o.pressure_solver, cfd::kPressureSolvers);
}

// Default Verlet skin of the spouted-bed DEM, in simulated particle diameters
// (SpoutRunOptions::dem_skin_m; measured in docs/performance.md).
constexpr double kDefaultSkinDiameters = 0.2;

double DemStep(const SpoutRunOptions& o) {
  return o.dem_time_step_s > 0 ? o.dem_time_step_s : kDefaultDemStepPerCoarseGrain_s * o.coarse_grain_ratio;
}
int ParticleCount(const SpoutRunOptions& o) {
  if (o.n_particles > 0) return o.n_particles;
  const double l = o.coarse_grain_ratio;
  return static_cast<int>(std::lround(ReferenceParticleCount(o.load_g) / (l * l * l)));
}

}  // namespace

cfd::CouplingOptions SpoutCouplingOptions(const SpoutRunOptions& o) {
  cfd::CouplingOptions co;
  co.drag_law = o.drag_law;
  co.coupling_interval = o.coupling_interval;
  co.sort_every_steps = o.dem_sort_every_steps;
  co.mapping.method = cfd::ParseMappingMethod(o.mapping);
  co.coarse_grain_ratio = o.coarse_grain_ratio;
  co.mapping.ignore_above_top = true;  // the column continues above the gas outlet (docs/spouted_bed.md)
  return co;
}

std::string SpoutMappingName(const SpoutRunOptions& o) { return o.packed_bed_path ? "kernel" : o.mapping; }

double SpoutCellSize(const ParameterSet& set, const SpoutRunOptions& o) {
  return o.cell_size_m > 0 ? o.cell_size_m : kDefaultCellDiameters * set.particle.diameter_m;
}

FillOptions FillOptionsFor(const ParameterSet& set, const SpoutRunOptions& o) {
  FillOptions f;
  f.time_step_s = DemStep(o);
  f.particle_diameter_m = set.particle.diameter_m * o.coarse_grain_ratio;
  f.skin_m = o.dem_skin_m > 0 ? o.dem_skin_m : kDefaultSkinDiameters * f.particle_diameter_m;
  return f;
}

namespace {

Model BuildModel(const ParameterSet& set, const SpoutedBedGeometry& g, const SpoutRunOptions& o) {
  Model m;
  m.scene = MakeSpoutedBedScene(set, g, ParticleCount(o), FillOptionsFor(set, o));
  const double dx = SpoutCellSize(set, o);
  cfd::Grid grid = VesselGrid(g, dx);
  cfd::SolverOptions so = GasSolverOptions(o);
  so.gravity_m_s2 = Eigen::Vector3d(0.0, 0.0, -kSpoutedBedGravity_m_s2);
  so.inlet_velocity_m_s = o.protocol == SpoutProtocol::kPoints ? o.velocities_m_s.front()
                          : o.protocol == SpoutProtocol::kRamp ? o.u_low_m_s
                                                              : o.u_high_m_s;
  m.jc0 = grid.ny() / 2 - 1;
  m.jc1 = grid.ny() / 2;
  m.k_bed0 = static_cast<int>(std::ceil((g.bed_bottom_z_m - grid.origin().z()) / dx - 0.5));
  cfd::CouplingOptions co = SpoutCouplingOptions(o);
  if (o.packed_bed_path) {
    ApplyPackedBedPathGas(&so);
    ApplyPackedBedPathCoupling(g, set.particle.diameter_m * o.coarse_grain_ratio, &co);
  }
  cfd::FlowSolver solver(std::move(grid), so);
  m.coupling = std::make_unique<cfd::CfdDemCoupling>(std::move(solver), *m.scene.system, co);
  if (o.max_particle_speed_m_s > 0) m.scene.system->set_max_speed_m_s(o.max_particle_speed_m_s);
  return m;
}

// Central-plane solid fraction (mean of the two rows straddling y = 0), nx*nz.
void AddPlane(const Model& m, std::vector<double>& acc) {
  const cfd::Grid& g = m.coupling->solver().grid();
  const auto& solid = m.coupling->map().solid_volume_m3();
  const auto& kappa = g.cell_open_fraction();
  acc.resize(static_cast<std::size_t>(g.nx()) * g.nz(), 0.0);
  for (int k = 0; k < g.nz(); ++k)
    for (int i = 0; i < g.nx(); ++i) {
      double s = 0;
      for (int j : {m.jc0, m.jc1}) {
        const std::size_t c = g.cell(i, j, k);
        // unclamped solid fraction of the open volume
        s += kappa[c] > kMinPlaneOpenFraction ? std::min(1.0, solid[c] / (kappa[c] * g.cell_volume_m3())) : 0.0;
      }
      acc[static_cast<std::size_t>(k) * g.nx() + i] += 0.5 * s;
    }
}

// The cells of the mid plane (j = ny / 2) inside the vessel and above the screen.
std::vector<char> PlaneInside(const cfd::Grid& g, const SpoutedBedGeometry& geo) {
  const int nx = g.nx(), nz = g.nz();
  std::vector<char> inside(static_cast<std::size_t>(nx) * nz, 0);
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const Eigen::Vector3d c = g.CellCentre(i, g.ny() / 2, k);
      inside[static_cast<std::size_t>(k) * nx + i] = std::abs(c.x()) < geo.RadiusAt_m(c.z()) && c.z() > geo.bed_bottom_z_m;
    }
  return inside;
}

bool OpenChannelOnGrid(const cfd::Grid& g, const SpoutedBedGeometry& geo, const std::vector<double>& phi, int k_bed0,
                       double threshold, double* axis_max) {
  const int nx = g.nx(), nz = g.nz();
  const std::vector<char> inside = PlaneInside(g, geo);
  // Largest solid fraction on the axis (the columns straddling x = 0) in the
  // lowest 12 cm above the screen: a closed spout shows a dense plug there.
  double mx = 0;
  for (int k = k_bed0; k < nz; ++k) {
    if (g.CellCentre(0, 0, k).z() > geo.bed_bottom_z_m + kAxisPlugHeight_m) break;
    mx = std::max({mx, phi[static_cast<std::size_t>(k) * nx + nx / 2 - 1], phi[static_cast<std::size_t>(k) * nx + nx / 2]});
  }
  if (axis_max) *axis_max = mx;
  return OpenSpoutChannel(phi, nx, nz, k_bed0, inside, threshold);
}

}  // namespace

namespace {
// The first gas cell with a non-finite pressure, fluid fraction or velocity.
std::string NonFiniteGasReport(const cfd::CfdDemCoupling& cpl, long fluid_step, double time_s) {
  const cfd::FlowSolver& sol = cpl.solver();
  const cfd::Grid& g = sol.grid();
  const std::vector<double>& p = sol.pressure();
  const std::vector<double>& eps = sol.fluid_fraction();
  const std::vector<Eigen::Vector3d> u = sol.CellVelocity();
  std::string where = "no non-finite cell found (the pressure-drop sections)";
  for (std::size_t c = 0; c < p.size(); ++c)
    if (!std::isfinite(p[c]) || !std::isfinite(eps[c]) || (c < u.size() && !u[c].allFinite())) {
      const int i = static_cast<int>(c % g.nx()), j = static_cast<int>((c / g.nx()) % g.ny()),
                k = static_cast<int>(c / (static_cast<std::size_t>(g.nx()) * g.ny()));
      const Eigen::Vector3d x = g.CellCentre(i, j, k);
      where = "gas cell (" + std::to_string(i) + ", " + std::to_string(j) + ", " + std::to_string(k) + ") at (" +
              Num(x.x()) + ", " + Num(x.y()) + ", " + Num(x.z()) + ") m: pressure " + Num(p[c]) + " Pa, fluid fraction " +
              Num(eps[c]);
      break;
    }
  return "gas field not finite at fluid step " + std::to_string(fluid_step) + ", t = " + Num(time_s) + " s: " + where +
         ". Likely cause: the fluid step against the CFL and drag-relaxation limits (docs/cfd.md), or a particle "
         "state that blew up first";
}
// The static bed a run starts from: o.bed_checkpoint (must exist), or a
// fill into out_dir/bed_checkpoint.h5 (reused on resume), with its
// bed_fill.json.
std::string StaticBed(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o) {
  namespace fs = std::filesystem;
  std::string bed = o.bed_checkpoint;
  if (!bed.empty()) {
    if (!fs::exists(bed))
      throw OptionError("bed_checkpoint", "\"" + bed + "\"", "file not found (make one with `demcal fill`)");
    return bed;
  }
  if (o.out_dir.empty()) throw OptionError("bed_checkpoint", "\"\"", "give a fill checkpoint or an out_dir to fill into");
  bed = o.out_dir + "/bed_checkpoint.h5";
  if (o.resume && fs::exists(bed)) return bed;
  FillOptions f = FillOptionsFor(set, o);
  f.checkpoint_path = bed;
  f.log = o.log;
  if (o.log)
    o.log("filling the bed: " + std::to_string(ParticleCount(o)) + " particles of " + Num(f.particle_diameter_m * 1e3) +
          " mm");
  const FillResult fr = FillSpoutedBed(set, geo, ParticleCount(o), f);
  if (o.log) {  // human text: 0.01 cm and 3 digits of voidage (bed_fill.json keeps the full values)
    char buf[96];
    std::snprintf(buf, sizeof buf, "bed filled: height %.2f cm, voidage %.3f%s", fr.bed_height_m * 100, fr.bed_voidage,
                  fr.settled ? "" : " (NOT settled)");
    o.log(buf);
  }
  WriteFileAtomically(o.out_dir + "/bed_fill.json", FillResultJson(fr) + "\n");
  return bed;
}
}  // namespace

namespace {

// ---- RunSpout's stages: the time loop of a segment (SegmentRunner), the
// curve from the bins, the files.

// One segment of a run (the whole ramp, or one velocity point): advances the
// coupled model to t_end, records the series and the bins of the curve,
// writes progress lines and checkpoints, and stops early at stop_at_s or on
// SIGINT/SIGTERM (stopped() then tells). The timings of every segment add up.
class SegmentRunner {
 public:
  using VelocityBranchAt = std::function<std::pair<double, Branch>(double)>;  // t -> (U, branch)

  SegmentRunner(const SpoutRunOptions& o, const std::string& ckpt, double z_low, RunState* st)
      : o_(o), ckpt_(ckpt), z_low_(z_low), st_(*st) {}

  void Run(Model& m, double t_end, const VelocityBranchAt& velocity_branch_at, double t_record_from);

  bool stopped() const { return stopped_; }
  int stop_signal() const { return stop_signal_; }
  const cfd::CouplingTimings& timings() const { return timings_total_; }

 private:
  // Counters of the progress line since the last one.
  struct Progress {
    Clock::time_point wall0;
    double t0 = 0, next_log = 0;
    long cg_its = 0, cg_n = 0, builds0 = 0, dem_steps0 = 0;
  };

  void Log(const std::string& s) const {
    if (o_.log) o_.log(s);
  }
  // One fluid step; the frictional pressure drop after it. On divergence
  // writes series.partial.csv and diverged.json (the last good checkpoint
  // stays as it is) and rethrows.
  double StepOrReportDivergence(cfd::CfdDemCoupling& cpl, double u, double z_high, double dtf,
                                cfd::StepReport* rep) const;
  void AccumulateBin(Model& m, Branch branch, double u, double dp);
  void LogProgress(const Model& m, double t_end, double u, double dp, Branch branch, double dtf, Progress* p) const;
  // stop_at_s, a signal or the periodic checkpoint; true: leave the loop.
  bool CheckpointOrStop(const cfd::CfdDemCoupling& cpl, double t_end, double* next_ckpt);
  void AddTimings(const cfd::CouplingTimings& t);

  const SpoutRunOptions& o_;
  const std::string& ckpt_;
  const double z_low_;
  RunState& st_;
  bool stopped_ = false;
  int stop_signal_ = 0;
  cfd::CouplingTimings timings_total_;
};

void SegmentRunner::Run(Model& m, double t_end, const VelocityBranchAt& velocity_branch_at, double t_record_from) {
  cfd::CfdDemCoupling& cpl = *m.coupling;
  const cfd::Grid& g = cpl.solver().grid();
  const double z_high = TopCellCentreZ_m(g);
  const double dtf = cpl.fluid_time_step_s();
  double next_ckpt = st_.time_s + o_.checkpoint_every_s;
  Progress p;
  p.next_log = st_.time_s;
  p.builds0 = m.scene.system->neighbor_list().builds();
  p.dem_steps0 = m.scene.system->step_count();
  p.wall0 = Clock::now();
  p.t0 = st_.time_s;
  dem::Progress progress("spout", t_end - p.t0, "s simulated");
  while (st_.time_s < t_end - kTimeTolerance_s) {
    progress.Set(st_.time_s - p.t0);
    auto [u, branch] = velocity_branch_at(st_.time_s);
    cpl.solver().set_inlet_velocity(u);
    cfd::StepReport rep;
    const double dp = StepOrReportDivergence(cpl, u, z_high, dtf, &rep);
    p.cg_its += rep.pressure_iterations;
    ++p.cg_n;
    st_.time_s += dtf;
    ++st_.steps;
    if (st_.steps % kSeriesEveryFluidSteps == 0) st_.series.push_back({st_.time_s, u, dp});
    if (branch != Branch::kHold && st_.time_s >= t_record_from) AccumulateBin(m, branch, u, dp);
    if (st_.time_s >= p.next_log - kTimeTolerance_s) LogProgress(m, t_end, u, dp, branch, dtf, &p);
    if (CheckpointOrStop(cpl, t_end, &next_ckpt)) break;
  }
  AddTimings(cpl.timings());
}

double SegmentRunner::StepOrReportDivergence(cfd::CfdDemCoupling& cpl, double u, double z_high, double dtf,
                                             cfd::StepReport* rep) const {
  namespace fs = std::filesystem;
  try {
    *rep = cpl.Step();
    const double dp = cpl.FrictionalPressureDrop(z_low_, z_high);
    if (!std::isfinite(dp)) throw dem::DivergenceError(NonFiniteGasReport(cpl, st_.steps + 1, st_.time_s + dtf));
    return dp;
  } catch (const dem::DivergenceError& e) {
    if (!o_.out_dir.empty()) {
      WriteFileAtomically(o_.out_dir + "/series.partial.csv", SeriesCsv(st_));
      WriteFileAtomically(o_.out_dir + "/diverged.json",
                          nlohmann::json{{"diverged", true},
                                         {"reason", e.what()},
                                         {"fluid_step", st_.steps + 1},
                                         {"time_s", st_.time_s + dtf},
                                         {"inlet_velocity_m_s", u},
                                         {"last_good_checkpoint",
                                          !ckpt_.empty() && fs::exists(ckpt_ + ".state.json")
                                              ? nlohmann::json(ckpt_ + ".state.json")
                                              : nlohmann::json(nullptr)}}
                                  .dump(2) + "\n");
    }
    throw;
  }
}

// The points branch bins by the exact velocity in mm/s; the ramp branches by
// bin_width_m_s from u_low.
void SegmentRunner::AccumulateBin(Model& m, Branch branch, double u, double dp) {
  const int idx = branch == Branch::kPoint
                      ? static_cast<int>(std::lround(u * kPointBinsPerMetrePerSecond))
                      : static_cast<int>(std::floor((u - o_.u_low_m_s) / o_.bin_width_m_s + kBinEdgeSlack));
  Bin& b = st_.bins[{branch, idx}];
  b.u_sum += u;
  b.dp_sum += dp;
  b.dp_sq += dp * dp;
  ++b.n;
  if (st_.steps % kPlaneEveryFluidSteps == 0) {
    AddPlane(m, b.phi_sum);
    ++b.phi_n;
  }
}

void SegmentRunner::LogProgress(const Model& m, double t_end, double u, double dp, Branch branch, double dtf,
                                Progress* p) const {
  const dem::DemSystem& dem_sys = *m.scene.system;
  const double el = std::chrono::duration<double>(Clock::now() - p->wall0).count();
  const double rate = (st_.time_s - p->t0) > 0 ? el / (st_.time_s - p->t0) : 0;
  const long builds = dem_sys.neighbor_list().builds() - p->builds0, dem_steps = dem_sys.step_count() - p->dem_steps0;
  char buf[320];
  std::snprintf(buf, sizeof buf,
                "t = %.3f s of %.3f  U = %.2f m/s  dp = %.1f Pa  [%s]  CG %.0f it/step  Courant %.2f  DEM list "
                "rebuilt every %.1f steps  %.0f s wall, ~%.0f s left",
                st_.time_s, t_end, u, dp, BranchName(branch), p->cg_n ? double(p->cg_its) / p->cg_n : 0.0,
                m.coupling->solver().CourantNumber(dtf), builds > 0 ? double(dem_steps) / builds : 0.0, el,
                rate * (t_end - st_.time_s));
  p->cg_its = p->cg_n = 0;
  p->builds0 += builds;
  p->dem_steps0 += dem_steps;
  Log(buf);
  p->next_log += o_.log_every_s;
}

bool SegmentRunner::CheckpointOrStop(const cfd::CfdDemCoupling& cpl, double t_end, double* next_ckpt) {
  const bool before_end = st_.time_s < t_end - kTimeTolerance_s;
  if (o_.stop_at_s > 0 && st_.time_s >= o_.stop_at_s - kTimeTolerance_s && before_end) {
    if (ckpt_.empty()) throw OptionError("stop_at_s", Num(o_.stop_at_s), "needs a checkpoint path or out_dir");
    WriteRunCheckpoint(cpl, ckpt_, StateToJson(st_));
    stopped_ = true;
    Log("stopped at t = " + Num(st_.time_s) + " s (stop_at_s); continue with resume");
    return true;
  }
  if (dem::StopRequested() && before_end) {
    // SIGINT/SIGTERM (the app's handler): this step is finished; checkpoint and return.
    if (!ckpt_.empty()) WriteRunCheckpoint(cpl, ckpt_, StateToJson(st_));
    stopped_ = true;
    stop_signal_ = dem::StopSignal();
    Log("interrupted (signal " + std::to_string(stop_signal_) + ") at t = " + Num(st_.time_s) + " s" +
        (ckpt_.empty() ? std::string(": no checkpoint path, nothing kept") : "; checkpoint written, continue with resume"));
    return true;
  }
  if (!ckpt_.empty() && o_.checkpoint_every_s > 0 && st_.time_s >= *next_ckpt - kTimeTolerance_s) {
    WriteRunCheckpoint(cpl, ckpt_, StateToJson(st_));
    *next_ckpt += o_.checkpoint_every_s;
  }
  return false;
}

void SegmentRunner::AddTimings(const cfd::CouplingTimings& t) {
  timings_total_.mapping_s += t.mapping_s;
  timings_total_.drag_s += t.drag_s;
  timings_total_.gas_solve_s += t.gas_solve_s;
  timings_total_.gas_predictor_s += t.gas_predictor_s;
  timings_total_.gas_matrix_s += t.gas_matrix_s;
  timings_total_.gas_pressure_solve_s += t.gas_pressure_solve_s;
  timings_total_.gas_projection_s += t.gas_projection_s;
  timings_total_.dem_s += t.dem_s;
  timings_total_.fluid_steps += t.fluid_steps;
}

nlohmann::json TimingsJson(const cfd::CouplingTimings& t) {
  return nlohmann::json{{"fluid_steps", t.fluid_steps},
                        {"mapping_s", t.mapping_s},
                        {"drag_s", t.drag_s},
                        {"gas_solve_s", t.gas_solve_s},
                        {"gas_predictor_s", t.gas_predictor_s},
                        {"gas_matrix_s", t.gas_matrix_s},
                        {"gas_pressure_solve_s", t.gas_pressure_solve_s},
                        {"gas_projection_s", t.gas_projection_s},
                        {"dem_s", t.dem_s}};
}

// Ramp and falling protocols: one segment over the whole schedule, from the
// static bed or from the run's checkpoint.
void RunRampSegment(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o,
                    const std::string& ckpt, const std::string& bed, bool resuming, int n_particles, RunState* st,
                    SegmentRunner* runner, Model* model) {
  const Schedule sched{o.protocol, o.u_low_m_s, o.u_high_m_s, o.ramp_rate_m_s2, o.hold_time_s, o.start_time_s};
  auto log = [&](const std::string& s) {
    if (o.log) o.log(s);
  };
  *model = BuildModel(set, geo, o);
  if (resuming) {
    const std::string state_path = ckpt + ".state.json";
    const std::optional<std::string> text = ReadWholeFile(state_path);
    if (!text) throw InputError::File(state_path, 0, "cannot be read");
    const cfd::Grid& g = model->coupling->solver().grid();
    const SpoutRunStateRecord state =
        ParseSpoutRunState(*text, state_path, static_cast<std::size_t>(g.nx()) * static_cast<std::size_t>(g.nz()));
    model->coupling->ReadCheckpoint(RunCheckpointPrefix(ckpt, state.checkpoint_files));
    *st = StateFromRecord(state);
    log("resumed from " + ckpt + " at t = " + Num(st->time_s) + " s");
  } else {
    dem::ReadCheckpoint(*model->scene.system, bed);
  }
  const cfd::Grid& g = model->coupling->solver().grid();
  log(std::string("spout run: ") + std::to_string(n_particles) + " particles, grid " + std::to_string(g.nx()) + " x " +
      std::to_string(g.ny()) + " x " + std::to_string(g.nz()) + ", " + o.drag_law + ", " +
      std::string(model->coupling->turbulence_model()) + ", simulated " + Num(sched.end()) + " s");
  runner->Run(*model, sched.end(), [&](double t) { return sched.at(t); }, 0.0);
  if (!ckpt.empty() && !runner->stopped()) {  // final state: a resume after the end only re-analyses
    WriteRunCheckpoint(*model->coupling, ckpt, StateToJson(*st));
  }
}

// Points protocol: each velocity from the static bed, recorded over its
// last average_time_s.
void RunPointSegments(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o,
                      const std::string& bed, RunState* st, SegmentRunner* runner, Model* model) {
  for (std::size_t p = 0; p < o.velocities_m_s.size(); ++p) {
    const double u = o.velocities_m_s[p];
    SpoutRunOptions op = o;
    op.velocities_m_s = {u};
    *model = BuildModel(set, geo, op);
    dem::ReadCheckpoint(*model->scene.system, bed);
    const double t_begin = st->time_s;
    if (o.log)
      o.log("point " + std::to_string(p + 1) + " of " + std::to_string(o.velocities_m_s.size()) + ": U = " + Num(u) +
            " m/s, " + Num(o.point_time_s) + " s");
    runner->Run(*model, t_begin + o.point_time_s, [u](double) { return std::pair<double, Branch>(u, Branch::kPoint); },
                t_begin + o.point_time_s - o.average_time_s);
    if (runner->stopped()) break;
  }
}

// The curve (one point per bin with samples) and the U_ms criteria on it.
void AnalyseBins(const RunState& st, const Model& model, const SpoutedBedGeometry& geo, const SpoutRunOptions& o,
                 SpoutResult* res) {
  const cfd::Grid& g = model.coupling->solver().grid();
  for (const auto& [key, b] : st.bins) {
    if (b.n == 0) continue;
    SpoutCurvePoint c;
    c.branch = BranchName(key.first);
    c.u_m_s = b.u_sum / b.n;
    c.dp_pa = b.dp_sum / b.n;
    c.dp_sd_pa = std::sqrt(std::max(0.0, b.dp_sq / b.n - c.dp_pa * c.dp_pa));
    c.samples = b.n;
    if (b.phi_n > 0) {
      std::vector<double> phi(b.phi_sum);
      for (double& v : phi) v /= b.phi_n;
      c.channel = OpenChannelOnGrid(g, geo, phi, model.k_bed0, o.channel_solid_fraction, &c.axis_solid_fraction_max);
    }
    res->curve.push_back(c);
  }
  const SpoutCriteria cr = ApplySpoutCriteria(res->curve, o.dp_jump_fraction, o.channel_closed_bins);
  res->u_ms_pressure_m_s = cr.u_ms_pressure_m_s;
  res->u_ms_solid_fraction_m_s = cr.u_ms_solid_fraction_m_s;
  res->u_ms_solid_fraction_first_closed_m_s = cr.u_ms_solid_fraction_first_closed_m_s;
  res->dp_peak_pa = cr.dp_peak_pa;
  res->dp_stable_pa = cr.dp_stable_pa;
  res->notes = cr.notes;
  if (o.protocol == SpoutProtocol::kPoints)
    res->notes += "points protocol: the U_ms criteria need a falling branch (ramp or falling protocol); see the curve. ";
}

// curve.csv, series.csv, plane_solid_fraction.csv, the final fields,
// timings.json and result.json of a finished run.
void WriteSpoutFiles(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o,
                     const RunState& st, const Model& model, const cfd::CouplingTimings& timings, double z_low,
                     const SpoutResult& res) {
  namespace fs = std::filesystem;
  const cfd::Grid& g = model.coupling->solver().grid();
  {
    std::ostringstream f;
    f << "# demcal spout: " << res.n_particles << " particles (coarse-grain ratio " << o.coarse_grain_ratio
      << "), drag " << o.drag_law << ", mapping " << SpoutMappingName(o) << (o.packed_bed_path ? " (the packed-bed path)" : "")
      << ", turbulence " << res.turbulence_model
      << "; dp = frictional pressure drop from the bed inlet section (z = " << z_low << " m) to the outlet\n";
    f << "branch,u_m_s,dp_pa,dp_sd_pa,samples,channel,axis_solid_fraction_max\n";
    f.precision(17);  // round trip: --reanalyse reads this file back
    for (const auto& c : res.curve)
      f << c.branch << ',' << c.u_m_s << ',' << c.dp_pa << ',' << c.dp_sd_pa << ',' << c.samples << ','
        << (c.channel ? 1 : 0) << ',' << c.axis_solid_fraction_max << '\n';
    WriteFileAtomically(o.out_dir + "/curve.csv", f.str());
  }
  WriteFileAtomically(o.out_dir + "/series.csv", SeriesCsv(st));
  std::error_code ec;
  fs::remove(o.out_dir + "/series.partial.csv", ec);
  {
    // Central-plane time-averaged solid fraction per bin (long format).
    std::ostringstream f;
    f << "branch,u_m_s,x_m,z_m,solid_fraction\n";
    for (const auto& [key, b] : st.bins) {
      if (b.phi_n == 0 || b.n == 0) continue;
      for (int k = 0; k < g.nz(); ++k)
        for (int i = 0; i < g.nx(); ++i) {
          const Eigen::Vector3d c = g.CellCentre(i, 0, k);
          if (std::abs(c.x()) > geo.RadiusAt_m(c.z()) + g.dx()) continue;
          f << BranchName(key.first) << ',' << b.u_sum / b.n << ',' << c.x() << ',' << c.z() << ','
            << b.phi_sum[static_cast<std::size_t>(k) * g.nx() + i] / b.phi_n << '\n';
        }
    }
    WriteFileAtomically(o.out_dir + "/plane_solid_fraction.csv", f.str());
  }
  if (o.write_fields) {
    cfd::FieldWriter fw(o.out_dir + "/gas_final", ParameterSetAttributes(set));
    fw.Write(model.coupling->solver());
    dem::SnapshotWriter pw(o.out_dir + "/particles_final", ParameterSetAttributes(set));
    pw.Write(*model.scene.system);
  }
  WriteFileAtomically(o.out_dir + "/timings.json", TimingsJson(timings).dump(2) + "\n");
  WriteFileAtomically(o.out_dir + "/result.json", SpoutResultJson(res, o) + "\n");
}

}  // namespace

SpoutResult RunSpout(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o) {
  Validate(o);
  const auto wall0 = Clock::now();
  namespace fs = std::filesystem;
  if (!o.out_dir.empty()) fs::create_directories(o.out_dir);
  const std::string ckpt = !o.checkpoint_path.empty() ? o.checkpoint_path
                           : o.out_dir.empty()         ? std::string()
                                                       : o.out_dir + "/spout_checkpoint";

  // ---- the static bed (not needed when a ramp or hold resumes from its own
  // checkpoint, which holds every particle: no refill of a folder that has a
  // run checkpoint but no bed_checkpoint.h5)
  const bool resuming = o.protocol != SpoutProtocol::kPoints && o.resume && !ckpt.empty() &&
                        fs::exists(ckpt + ".state.json");
  const std::string bed = resuming ? std::string() : StaticBed(set, geo, o);

  SpoutResult res;
  res.n_particles = ParticleCount(o);
  res.particle_diameter_m = set.particle.diameter_m * o.coarse_grain_ratio;
  res.cell_size_m = SpoutCellSize(set, o);
  res.coarse_grain_ratio = o.coarse_grain_ratio;
  {
    const double mass = res.n_particles * set.particle.density_kg_m3 * kPi * std::pow(res.particle_diameter_m, 3) / 6;
    res.bed_weight_per_area_pa =
        mass * kSpoutedBedGravity_m_s2 / (kPi * geo.cone_bottom_radius_m * geo.cone_bottom_radius_m);
  }

  // ---- the time loop
  const double z_low = geo.pressure_section_z_m;
  RunState st;
  SegmentRunner runner(o, ckpt, z_low, &st);
  Model model;
  if (o.protocol != SpoutProtocol::kPoints)
    RunRampSegment(set, geo, o, ckpt, bed, resuming, res.n_particles, &st, &runner, &model);
  else
    RunPointSegments(set, geo, o, bed, &st, &runner, &model);
  res.turbulence_model = std::string(model.coupling->turbulence_model());
  res.simulated_time_s = st.time_s;
  if (runner.stopped()) {
    res.stopped = true;
    res.stop_signal = runner.stop_signal();
    // What it has so far: the time series (the curve needs the whole run).
    if (!o.out_dir.empty()) WriteFileAtomically(o.out_dir + "/series.partial.csv", SeriesCsv(st));
    res.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
    // The segment's own cost (this command only), for bench/spout_step.sh.
    if (!o.out_dir.empty())
      WriteFileAtomically(o.out_dir + "/timings.json", TimingsJson(runner.timings()).dump(2) + "\n");
    return res;
  }

  // ---- curve, criteria, files
  AnalyseBins(st, model, geo, o, &res);
  res.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  if (!o.out_dir.empty()) WriteSpoutFiles(set, geo, o, st, model, runner.timings(), z_low, res);
  return res;
}

namespace {

// Pressure criterion on the falling branch (sorted by falling velocity, at
// least kFallingThirds bins): the stable level, and U_ms where dp leaves it
// by more than dp_jump_fraction. Appends its note.
void PressureCriterion(const std::vector<SpoutCurvePoint>& falling, double dp_jump_fraction, SpoutCriteria* out,
                       std::string* notes) {
  // Stable spouting: the upper third of the falling branch (highest
  // velocities, well above U_ms by construction of u_high).
  const std::size_t n3 = std::max<std::size_t>(1, falling.size() / kFallingThirds);
  double s = 0;
  for (std::size_t i = 0; i < n3; ++i) s += falling[i].dp_pa;
  const double stable = s / n3;
  const double thr = stable * (1 + dp_jump_fraction);
  std::size_t jump = falling.size();
  // The collapse must persist: this bin and the next lower one both above
  // the threshold (a single bin above it is a fluctuation of the spout;
  // the bins hold 0.1-0.2 s of a signal that oscillates with about that
  // period). The lowest bin alone cannot show a collapse.
  for (std::size_t i = n3; i + 1 < falling.size(); ++i)
    if (falling[i].dp_pa > thr && falling[i + 1].dp_pa > thr) {
      jump = i;
      break;
    }
  double s2 = 0;
  for (std::size_t i = 0; i < jump; ++i) s2 += falling[i].dp_pa;
  out->dp_stable_pa = s2 / std::max<std::size_t>(1, jump);
  if (jump < falling.size()) {
    // Interpolate the threshold crossing between the last stable bin and the jump bin.
    const auto& a = falling[jump - 1];
    const auto& b = falling[jump];
    const double thr2 = out->dp_stable_pa * (1 + dp_jump_fraction);
    const double t = std::clamp((thr2 - a.dp_pa) / std::max(b.dp_pa - a.dp_pa, kMinDpStep_pa), 0.0, 1.0);
    out->u_ms_pressure_m_s = a.u_m_s + t * (b.u_m_s - a.u_m_s);
    *notes += "pressure criterion: dp leaves the stable level " + Pressure(out->dp_stable_pa) + " Pa by more than " +
              Percent(100 * dp_jump_fraction) + " % between " + Speed(a.u_m_s) + " and " + Speed(b.u_m_s) + " m/s. ";
  } else {
    *notes += "pressure criterion: no rise of dp on the falling branch down to " + Speed(falling.back().u_m_s) +
              " m/s (U_ms below the range, or the bed does not collapse). ";
  }
}

// Going down the falling branch, the spout has collapsed at the first run of
// closed-channel bins that is at least `need` long or that reaches the end
// of the branch (it is never seen to reopen). *last_open: the last open bin
// above it (falling.size() when the channel is closed at the top).
bool ChannelCollapse(const std::vector<SpoutCurvePoint>& falling, int need, std::size_t* last_open) {
  std::size_t lo = falling.size();
  for (std::size_t i = 0; i < falling.size(); ++i) {
    if (falling[i].channel) {
      lo = i;
      continue;
    }
    if (lo == falling.size()) break;  // closed at the top: never spouting
    std::size_t j = i;
    while (j < falling.size() && !falling[j].channel) ++j;
    if (static_cast<int>(j - i) >= need || j == falling.size()) {
      *last_open = lo;
      return true;
    }
    i = j - 1;
  }
  *last_open = lo;
  return false;
}

// Solid-fraction criterion. A closed run shorter than channel_closed_bins
// followed by an open bin is a fluctuation of the pulsating spout (a
// quick-mode bin of 1 m/s at 15 m/s2 lasts 0.067 s, less than the spout's
// 0.1 s period). U_ms is the midpoint between the last open bin above the
// collapse and the first closed one. Also kept: the first closed bin
// (channel_closed_bins = 1). Appends its note.
void SolidFractionCriterion(const std::vector<SpoutCurvePoint>& falling, int channel_closed_bins, SpoutCriteria* out,
                            std::string* notes) {
  std::size_t lo1 = 0, lo = 0;
  if (ChannelCollapse(falling, 1, &lo1))
    out->u_ms_solid_fraction_first_closed_m_s = 0.5 * (falling[lo1].u_m_s + falling[lo1 + 1].u_m_s);
  const bool found = ChannelCollapse(falling, std::max(1, channel_closed_bins), &lo);
  if (lo == falling.size()) {
    *notes += "solid-fraction criterion: no open channel even at " + Speed(falling.front().u_m_s) + " m/s. ";
  } else if (!found) {
    *notes += "solid-fraction criterion: channel open down to the lowest bin " + Speed(falling.back().u_m_s) +
              " m/s (closed runs shorter than " + std::to_string(channel_closed_bins) + " bins ignored). ";
  } else {
    out->u_ms_solid_fraction_m_s = 0.5 * (falling[lo].u_m_s + falling[lo + 1].u_m_s);
    *notes += "solid-fraction criterion: channel open at " + Speed(falling[lo].u_m_s) + " m/s, closed from " +
              Speed(falling[lo + 1].u_m_s) + " m/s (" + std::to_string(channel_closed_bins) +
              " closed bins in a row, or to the end of the branch). ";
    if (std::isfinite(out->u_ms_solid_fraction_first_closed_m_s) &&
        out->u_ms_solid_fraction_first_closed_m_s != out->u_ms_solid_fraction_m_s)
      *notes += "First closed bin (single-bin rule): U_ms " + Speed(out->u_ms_solid_fraction_first_closed_m_s) + " m/s. ";
  }
}

}  // namespace

SpoutCriteria ApplySpoutCriteria(const std::vector<SpoutCurvePoint>& curve, double dp_jump_fraction,
                                 int channel_closed_bins) {
  SpoutCriteria out;
  std::vector<SpoutCurvePoint> falling, rising;
  for (const auto& c : curve) {
    if (c.branch == "rising") rising.push_back(c);
    else if (c.branch == "falling") falling.push_back(c);
  }
  std::sort(falling.begin(), falling.end(), [](auto& a, auto& b) { return a.u_m_s > b.u_m_s; });
  std::string notes;
  if (!rising.empty()) {
    out.dp_peak_pa = std::max_element(rising.begin(), rising.end(), [](auto& a, auto& b) { return a.dp_pa < b.dp_pa; })->dp_pa;
  }
  if (falling.size() >= kFallingThirds) {
    PressureCriterion(falling, dp_jump_fraction, &out, &notes);
    SolidFractionCriterion(falling, channel_closed_bins, &out, &notes);
  } else if (!falling.empty()) {
    notes += "fewer than 3 falling-branch bins: no criteria. ";
  }
  out.notes = notes;
  return out;
}
std::vector<SpoutCurvePoint> ReadSpoutCurveCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError::File(path, 0, "cannot open the curve file");
  std::vector<SpoutCurvePoint> out;
  std::string line;
  std::size_t n = 0;
  bool header = false;
  const char* cols[] = {"branch", "u_m_s", "dp_pa", "dp_sd_pa", "samples", "channel", "axis_solid_fraction_max"};
  while (std::getline(in, line)) {
    ++n;
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string s; std::getline(ss, s, ',');) f.push_back(s);
    if (!header) {
      for (int c = 0; c < 7; ++c)
        if (c >= static_cast<int>(f.size()) || f[c] != cols[c])
          throw InputError::Column(path, n, cols[c], c < static_cast<int>(f.size()) ? f[c] : "", "header column expected here");
      header = true;
      continue;
    }
    if (f.size() != 7) throw InputError::Column(path, n, "row", line, "must have 7 fields");
    SpoutCurvePoint p;
    p.branch = f[0];
    if (p.branch != "rising" && p.branch != "falling" && p.branch != "point")
      throw InputError::Column(path, n, "branch", f[0], "must be rising, falling or point");
    auto num = [&](int c) {
      char* end = nullptr;
      const double v = std::strtod(f[c].c_str(), &end);
      if (end == f[c].c_str() || *end != '\0' || !std::isfinite(v))
        throw InputError::Column(path, n, cols[c], f[c], "must be a finite number");
      return v;
    };
    p.u_m_s = num(1);
    p.dp_pa = num(2);
    p.dp_sd_pa = num(3);
    p.samples = static_cast<int>(num(4));
    if (f[5] != "0" && f[5] != "1") throw InputError::Column(path, n, "channel", f[5], "must be 0 or 1");
    p.channel = f[5] == "1";
    p.axis_solid_fraction_max = num(6);
    out.push_back(p);
  }
  if (!header) throw InputError::File(path, n, "no header line (branch,u_m_s,...)");
  return out;
}

bool OpenSpoutChannel(const std::vector<double>& phi, int nx, int nz, int k_bed0, const std::vector<char>& inside,
                      double threshold) {
  if (phi.size() != static_cast<std::size_t>(nx) * nz || inside.size() != phi.size())
    throw std::invalid_argument("OpenSpoutChannel: plane sizes do not match nx * nz");
  std::vector<char> seen(phi.size(), 0);
  std::vector<std::pair<int, int>> stack;
  auto low = [&](int i, int k) {
    const std::size_t id = static_cast<std::size_t>(k) * nx + i;
    return inside[id] && phi[id] < threshold;
  };
  for (int i = 0; i < nx; ++i)
    if (low(i, nz - 1)) stack.emplace_back(i, nz - 1);
  while (!stack.empty()) {
    auto [i, k] = stack.back();
    stack.pop_back();
    const std::size_t id = static_cast<std::size_t>(k) * nx + i;
    if (seen[id]) continue;
    seen[id] = 1;
    if (k == k_bed0) return true;
    const int di[4] = {1, -1, 0, 0}, dk[4] = {0, 0, 1, -1};
    for (int q = 0; q < 4; ++q) {
      const int a = i + di[q], b = k + dk[q];
      if (a < 0 || a >= nx || b < k_bed0 || b >= nz || !low(a, b)) continue;
      stack.emplace_back(a, b);
    }
  }
  return false;
}

namespace {

// The criteria's part of result.json, one writer for a run and for
// --reanalyse: U_ms by both criteria (and the single-bin value), the two
// drops, the thresholds, the deviations from `measured` (absent when NaN),
// the notes.
void PutCriteria(nlohmann::json& j, const SpoutCriteria& c, double dp_jump_fraction, int channel_closed_bins,
                 double measured) {
  j["u_ms_m_s"] = {{"pressure_falling_branch", NumOrNull(c.u_ms_pressure_m_s)},
                   {"solid_fraction_channel", NumOrNull(c.u_ms_solid_fraction_m_s)}};
  j["u_ms_solid_fraction_first_closed_bin_m_s"] = NumOrNull(c.u_ms_solid_fraction_first_closed_m_s);
  j["dp_peak_pa"] = NumOrNull(c.dp_peak_pa);
  j["dp_stable_pa"] = NumOrNull(c.dp_stable_pa);
  j["criteria"]["dp_jump_fraction"] = dp_jump_fraction;
  j["criteria"]["channel_closed_bins"] = channel_closed_bins;
  for (auto [key, v] : {std::pair{"deviation_pressure_criterion_pct", c.u_ms_pressure_m_s},
                        std::pair{"deviation_solid_fraction_criterion_pct", c.u_ms_solid_fraction_m_s}}) {
    if (std::isfinite(v) && measured > 0) j[key] = 100 * (v - measured) / measured;
    else j.erase(key);
  }
  j["notes"] = c.notes;
}
}  // namespace

std::string SpoutResultJson(const SpoutResult& r, const SpoutRunOptions& o) {
  nlohmann::json j;
  j["load_g"] = o.load_g;
  j["reduced_run"] = o.coarse_grain_ratio > 1.0;
  j["coarse_grain_ratio"] = o.coarse_grain_ratio;
  j["n_particles"] = r.n_particles;
  j["particle_diameter_m"] = r.particle_diameter_m;
  j["protocol"] = o.protocol == SpoutProtocol::kPoints ? "points" : o.protocol == SpoutProtocol::kRamp ? "ramp" : "falling";
  j["drag_law"] = o.drag_law;
  j["mapping"] = SpoutMappingName(o);
  j["packed_bed_path"] = o.packed_bed_path;
  j["cell_size_m"] = r.cell_size_m;
  j["turbulence_model"] = r.turbulence_model;
  j["bed_weight_per_area_pa"] = r.bed_weight_per_area_pa;
  j["simulated_time_s"] = r.simulated_time_s;
  j["wall_time_s"] = r.wall_time_s;
  j["criteria"]["channel_solid_fraction"] = o.channel_solid_fraction;
  j["ramp"] = {{"u_low_m_s", o.u_low_m_s}, {"u_high_m_s", o.u_high_m_s}, {"rate_m_s2", o.ramp_rate_m_s2},
               {"hold_time_s", o.hold_time_s}, {"bin_width_m_s", o.bin_width_m_s}};
  // Reference paper (section 4.2 and conclusions): measured U_ms.
  const double measured = o.load_g == 400 ? 14.83 : o.load_g == 300 ? 13.21 : 11.83;
  j["reference_measured_u_ms_m_s"] = measured;
  SpoutCriteria c;
  c.u_ms_pressure_m_s = r.u_ms_pressure_m_s;
  c.u_ms_solid_fraction_m_s = r.u_ms_solid_fraction_m_s;
  c.u_ms_solid_fraction_first_closed_m_s = r.u_ms_solid_fraction_first_closed_m_s;
  c.dp_peak_pa = r.dp_peak_pa;
  c.dp_stable_pa = r.dp_stable_pa;
  c.notes = r.notes;
  PutCriteria(j, c, o.dp_jump_fraction, o.channel_closed_bins, measured);
  nlohmann::json curve = nlohmann::json::array();
  for (const auto& p : r.curve)
    curve.push_back({{"branch", p.branch}, {"u_m_s", p.u_m_s}, {"dp_pa", p.dp_pa}, {"dp_sd_pa", p.dp_sd_pa},
                     {"samples", p.samples}, {"channel", p.channel}, {"axis_solid_fraction_max", p.axis_solid_fraction_max}});
  j["curve"] = curve;
  return j.dump(2);
}

std::string ReanalyseSpoutRun(const std::string& dir, double dp_jump_fraction, int channel_closed_bins) {
  namespace fs = std::filesystem;
  const std::string rpath = dir + "/result.json";
  std::ifstream in(rpath);
  if (!in) throw InputError::File(rpath, 0, "not found: a finished run's folder is needed");
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw InputError::File(rpath, 0, std::string("not valid JSON: ") + e.what());
  }
  const std::vector<SpoutCurvePoint> curve = ReadSpoutCurveCsv(dir + "/curve.csv");
  if (dp_jump_fraction <= 0) dp_jump_fraction = j.value("/criteria/dp_jump_fraction"_json_pointer, SpoutRunOptions{}.dp_jump_fraction);
  if (channel_closed_bins == 0) channel_closed_bins = SpoutRunOptions{}.channel_closed_bins;
  if (channel_closed_bins < 1)
    throw OptionError("channel_closed_bins", std::to_string(channel_closed_bins), "must be >= 1");
  SpoutCriteria c = ApplySpoutCriteria(curve, dp_jump_fraction, channel_closed_bins);
  c.notes += "Reanalysed from curve.csv (demcal spout --reanalyse). ";
  if (!fs::exists(dir + "/result.orig.json")) fs::copy_file(rpath, dir + "/result.orig.json");
  PutCriteria(j, c, dp_jump_fraction, channel_closed_bins, j.value("reference_measured_u_ms_m_s", 0.0));
  j["reanalysed"] = true;
  const std::string text = j.dump(2);
  WriteFileAtomically(rpath, text + "\n");
  return text;
}

}  // namespace demcal::calib

// ---------------------------------------------------------------------------
// Holds: developed-spouting start states and one hold.
namespace demcal::calib {

double ChannelBottleneck(const std::vector<double>& phi, int nx, int nz, int k_bed0, const std::vector<char>& inside) {
  if (phi.size() != static_cast<std::size_t>(nx) * nz || inside.size() != phi.size())
    throw std::invalid_argument("ChannelBottleneck: plane sizes do not match nx * nz");
  // Widest-path (minimax) Dijkstra from the top row.
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> best(phi.size(), inf);
  using Item = std::pair<double, int>;
  std::vector<Item> heap;
  auto push = [&](double v, int id) {
    heap.emplace_back(v, id);
    std::push_heap(heap.begin(), heap.end(), std::greater<>());
  };
  for (int i = 0; i < nx; ++i) {
    const int id = (nz - 1) * nx + i;
    if (inside[id]) best[id] = phi[id], push(phi[id], id);
  }
  while (!heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), std::greater<>());
    const auto [v, id] = heap.back();
    heap.pop_back();
    if (v > best[id]) continue;
    const int i = id % nx, k = id / nx;
    if (k == k_bed0) return v;
    const int di[4] = {1, -1, 0, 0}, dk[4] = {0, 0, 1, -1};
    for (int q = 0; q < 4; ++q) {
      const int a = i + di[q], b = k + dk[q];
      if (a < 0 || a >= nx || b < k_bed0 || b >= nz) continue;
      const int n = b * nx + a;
      if (!inside[n]) continue;
      const double w = std::max(v, phi[n]);
      if (w < best[n]) best[n] = w, push(w, n);
    }
  }
  return inf;
}

namespace {

nlohmann::json StartToJson(const SpoutStart& s) {
  return {{"checkpoints", s.checkpoints},
          {"times_s", s.times_s},
          {"dp_reference_pa", s.dp_reference_pa},
          {"dp_reference_sd_pa", s.dp_reference_sd_pa},
          {"static_surface_z_m", s.static_surface_z_m},
          {"bed_mass_kg", s.bed_mass_kg},
          {"simulated_time_s", s.simulated_time_s},
          {"wall_time_s", s.wall_time_s},
          {"u_develop_m_s", s.u_develop_m_s},
          {"dp_reference_stationary", s.dp_reference_stationary},
          {"courant_max", std::isfinite(s.courant_max) ? nlohmann::json(s.courant_max) : nlohmann::json(nullptr)}};
}

// Fountain statistics of one sample: mass of the spout-region particles
// (r < radius) with centres above surface + margin, and the fountain height:
// the level above the static surface with `top_mass` of spout-region
// particle mass above it (0 when less than that lies above the surface).
void FountainSample(const dem::ParticleArrays& p, double surface_z, double radius, double margin, double top_mass,
                    double* height, double* mass_above) {
  std::vector<std::pair<double, double>> zm;  // (z, m) above the surface in the spout region
  double m_above = 0;
  const double r2 = radius * radius;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const auto& x = p.position_m[i];
    if (x.z() <= surface_z || x.x() * x.x() + x.y() * x.y() >= r2) continue;
    zm.emplace_back(x.z(), p.mass_kg[i]);
    if (x.z() > surface_z + margin) m_above += p.mass_kg[i];
  }
  std::sort(zm.begin(), zm.end(), [](auto& a, auto& b) { return a.first > b.first; });
  double cum = 0, h = 0;
  for (const auto& [z, m] : zm) {
    cum += m;
    if (cum >= top_mass) {
      h = z - surface_z;
      break;
    }
  }
  *height = h;
  *mass_above = m_above;
}

}  // namespace

SpoutStart LoadSpoutStart(const std::string& out_dir) {
  const std::string path = out_dir + "/start/start.json";
  const std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, "not found: the developed-spouting start has not been made");
  return SpoutStartFromJson(*text, path);
}

double HoldUMaxFromCourant(double courant_max, double u_develop_m_s, double safety) {
  if (!(std::isfinite(courant_max) && courant_max > 0) || !(safety > 0)) return std::numeric_limits<double>::infinity();
  return std::max(u_develop_m_s, u_develop_m_s * safety / courant_max);
}

bool CapHoldDesignAtCourantLimit(const SpoutStart& start, HoldDesign* d) {
  const double u_cap = HoldUMaxFromCourant(start.courant_max, start.u_develop_m_s);
  if (!(u_cap < d->u_max_m_s)) return false;
  d->u_max_m_s = std::floor(u_cap * 2) / 2;  // a multiple of 0.5 m/s below the cap
  d->u_high_m_s = std::min(d->u_high_m_s, d->u_max_m_s);
  return true;
}

namespace {

// The falling-protocol options of the holds' develop run and of one hold:
// the inlet held at the develop velocity (Validate's ramp fields filled in).
SpoutRunOptions DevelopRunOptions(const SpoutRunOptions& o0, double u_develop_m_s) {
  SpoutRunOptions o = o0;
  o.protocol = SpoutProtocol::kFalling;
  o.u_high_m_s = u_develop_m_s;
  o.u_low_m_s = std::min(o.u_low_m_s, kDevelopLowFraction * u_develop_m_s);
  return o;
}

// Fluid steps between two progress lines (at least 1).
long LogEverySteps(const SpoutRunOptions& o, double dtf) { return std::max(1L, std::lround(o.log_every_s / dtf)); }

void ValidateStartOptions(const SpoutStartOptions& so) {
  if (!(so.develop_time_s > 0)) throw OptionError("develop_time_s", Num(so.develop_time_s), "must be > 0");
  if (!(so.reference_average_s > 0 && so.reference_average_s <= so.develop_time_s))
    throw OptionError("reference_average_s", Num(so.reference_average_s), "must be in (0, develop_time_s]");
  if (so.n_start_states < 1) throw OptionError("n_start_states", std::to_string(so.n_start_states), "must be >= 1");
  if (!(so.start_spacing_s > 0)) throw OptionError("start_spacing_s", Num(so.start_spacing_s), "must be > 0");
}

// On resume: the start record of dir if it names n_start_states states that
// all exist.
bool ReuseStart(const SpoutRunOptions& o, const SpoutStartOptions& so, const std::string& dir, SpoutStart* out) {
  namespace fs = std::filesystem;
  if (!(o.resume && fs::exists(dir + "/start.json"))) return false;
  SpoutStart s = LoadSpoutStart(o.out_dir);
  bool ok = static_cast<int>(s.checkpoints.size()) == so.n_start_states;
  for (const auto& c : s.checkpoints) ok = ok && fs::exists(c + ".dem.h5");
  if (!ok) return false;
  if (o.log) o.log("developed-spouting start read from " + dir + "/start.json");
  *out = std::move(s);
  return true;
}

// Is the reference level stationary? kReferenceBlocks block means of the
// averaging window, first against second half (StationarityCheck).
bool ReferenceIsStationary(const std::vector<double>& ref_samples) {
  std::vector<double> blocks;
  const std::size_t nb = kReferenceBlocks, per = ref_samples.size() / nb;
  for (std::size_t k = 0; per > 0 && k < nb; ++k) {
    double b = 0;
    for (std::size_t i = k * per; i < (k + 1) * per; ++i) b += ref_samples[i];
    blocks.push_back(b / per);
  }
  return StationarityCheck(blocks).stationary;
}

// The develop run of the start: the inlet at u_develop for develop_time_s
// (dp and the Courant number recorded over its last reference_average_s),
// then n_start_states states start_spacing_s apart, each saved as
// dir/state_<k>. Fills s's reference level, Courant maximum, checkpoints and
// simulated time.
void DevelopStart(Model& m, const SpoutedBedGeometry& geo, const SpoutRunOptions& o, const SpoutStartOptions& so,
                  const std::string& dir, SpoutStart* s) {
  cfd::CfdDemCoupling& cpl = *m.coupling;
  const cfd::Grid& g = cpl.solver().grid();
  const double z_high = TopCellCentreZ_m(g);
  const double dtf = cpl.fluid_time_step_s();
  const long n_dev = std::lround(so.develop_time_s / dtf), n_ref = std::lround(so.reference_average_s / dtf);
  const long n_space = std::max(1L, std::lround(so.start_spacing_s / dtf));
  double sum = 0, sq = 0;
  long n = 0;
  long step = 0;
  std::vector<double> ref_samples;
  auto save = [&](int k) {
    char name[32];
    std::snprintf(name, sizeof name, "/state_%d", k);
    cpl.WriteCheckpoint(dir + name);
    s->checkpoints.push_back(dir + name);
    s->times_s.push_back(step * dtf);
  };
  const long n_total = n_dev + (so.n_start_states - 1) * n_space;
  cpl.solver().set_inlet_velocity(so.u_develop_m_s);
  dem::Progress progress("spout start (developed spout)", n_total * dtf, "s simulated");
  for (step = 1; step <= n_total; ++step) {
    progress.Set(step * dtf);
    cpl.Step();
    const double dp = cpl.FrictionalPressureDrop(geo.pressure_section_z_m, z_high);
    if (!std::isfinite(dp)) throw std::runtime_error("spout start: pressure drop not finite at step " + std::to_string(step));
    if (step > n_dev - n_ref && step <= n_dev) {
      sum += dp, sq += dp * dp, ++n, ref_samples.push_back(dp);
      const double c = cpl.solver().CourantNumber(dtf);
      s->courant_max = std::isfinite(s->courant_max) ? std::max(s->courant_max, c) : c;
    }
    if (step >= n_dev && (step - n_dev) % n_space == 0) save(static_cast<int>((step - n_dev) / n_space));
    if (o.log && step % LogEverySteps(o, dtf) == 0) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "start: t = %.3f of %.3f s at %.2f m/s, dp = %.1f Pa", step * dtf, n_total * dtf,
                    so.u_develop_m_s, dp);
      o.log(buf);
    }
  }
  s->dp_reference_pa = sum / std::max(1L, n);
  s->dp_reference_sd_pa = std::sqrt(std::max(0.0, sq / std::max(1L, n) - s->dp_reference_pa * s->dp_reference_pa));
  s->dp_reference_stationary = ReferenceIsStationary(ref_samples);
  s->simulated_time_s = n_total * dtf;
}

}  // namespace

SpoutStart PrepareSpoutStart(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o0,
                             const SpoutStartOptions& so) {
  const SpoutRunOptions o = DevelopRunOptions(o0, so.u_develop_m_s);
  Validate(o);
  ValidateStartOptions(so);
  if (o.out_dir.empty()) throw OptionError("out_dir", "\"\"", "the holds need an output folder");
  const std::string dir = o.out_dir + "/start";
  std::filesystem::create_directories(dir);
  SpoutStart s;
  if (ReuseStart(o, so, dir, &s)) return s;
  const auto wall0 = Clock::now();
  const std::string bed = StaticBed(set, geo, o);
  Model m = BuildModel(set, geo, o);
  dem::ReadCheckpoint(*m.scene.system, bed);
  s.u_develop_m_s = so.u_develop_m_s;
  s.static_surface_z_m = geo.bed_bottom_z_m + MeasureBed(*m.scene.system, geo).height_m;
  for (double mk : m.scene.system->particles().mass_kg) s.bed_mass_kg += mk;
  DevelopStart(m, geo, o, so, dir, &s);
  s.wall_time_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  WriteFileAtomically(dir + "/start.json", StartToJson(s).dump(1) + "\n");
  return s;
}

namespace {

void ValidateHold(const SpoutStart& start, const SpoutHoldOptions& ho, const HoldPlanItem& it) {
  if (!(ho.period_s > 0)) throw OptionError("period_s", Num(ho.period_s), "must be > 0");
  if (!(ho.settle_s >= 0)) throw OptionError("settle_s", Num(ho.settle_s), "must be >= 0");
  if (ho.window_blocks < 4) throw OptionError("window_blocks", std::to_string(ho.window_blocks), "must be >= 4");
  if (ho.max_extension_blocks < 0)
    throw OptionError("max_extension_blocks", std::to_string(ho.max_extension_blocks), "must be >= 0");
  if (it.start_state < 0 || it.start_state >= static_cast<int>(start.checkpoints.size()))
    throw OptionError("start_state", std::to_string(it.start_state),
                      "must be below the number of start states (" + std::to_string(start.checkpoints.size()) + ")");
  if (!(it.u_m_s > 0)) throw OptionError("u_m_s", Num(it.u_m_s), "must be > 0");
}

// One hold as stages: the constructor prepares (model from the start state,
// step counts, the record's fixed fields); Run advances fluid step by step,
// Sample accumulates the fountain and plane samples, CloseBlock turns them
// into a block and classifies the window, Finish writes the series.
class HoldRunner {
 public:
  HoldRunner(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o0, const SpoutStart& start,
             const SpoutHoldOptions& ho, const HoldPlanItem& it);
  void Run();
  HoldRecord Finish();

 private:
  // Sums of the samples of the block being recorded.
  struct Acc {
    double dp = 0, h = 0, mf = 0;
    long n_dp = 0, n_f = 0;
    std::vector<double> phi;
    int n_phi = 0;
  };
  void Sample(double t, double dp, bool recording);
  // true: the hold is finished (stationary window or no extension left).
  bool CloseBlock(double t);
  // The hold's checkpoint (ckpt_ + .state.json and the coupled state's
  // generation files): Save after `step`; Restore returns the step to
  // continue after (0: none, or one of another hold, which is removed).
  void Save(long step);
  long Restore();
  void RemoveCheckpoint() const;
  nlohmann::json Identity() const;
  double Bottleneck(const std::vector<double>& phi) const {
    return ChannelBottleneck(phi, g_.nx(), g_.nz(), m_.k_bed0, inside_);
  }

  const SpoutedBedGeometry& geo_;
  const SpoutRunOptions o_;
  const SpoutStart& start_;
  const SpoutHoldOptions& ho_;
  const HoldPlanItem& it_;
  Model m_;
  const cfd::Grid& g_;
  const std::vector<char> inside_;
  const double z_high_, dtf_;
  const long settle_steps_, block_steps_, sample_every_;
  const double radius_, top_mass_;
  HoldThresholds th_;
  HoldRecord r_;
  Acc acc_;
  std::vector<std::vector<double>> block_planes_;
  std::ostringstream series_;
  int target_;
  std::array<HoldCriterionResult, 3> cls_;
  std::vector<double> window_phi_;
  std::string ckpt_;  // empty: no checkpoints
  int checkpoints_written_ = 0;
};

Model HoldModel(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o,
                const SpoutStart& start, const HoldPlanItem& it) {
  Model m = BuildModel(set, geo, o);
  m.coupling->ReadCheckpoint(start.checkpoints[static_cast<std::size_t>(it.start_state)]);
  return m;
}

HoldRunner::HoldRunner(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o0,
                       const SpoutStart& start, const SpoutHoldOptions& ho, const HoldPlanItem& it)
    : geo_(geo),
      o_(DevelopRunOptions(o0, start.u_develop_m_s)),
      start_(start),
      ho_(ho),
      it_(it),
      m_(HoldModel(set, geo, o_, start, it)),
      g_(m_.coupling->solver().grid()),
      inside_(PlaneInside(g_, geo)),
      z_high_(TopCellCentreZ_m(g_)),
      dtf_(m_.coupling->fluid_time_step_s()),
      settle_steps_(std::lround(ho.settle_s / dtf_)),
      block_steps_(std::max(1L, std::lround(ho.period_s / dtf_))),
      sample_every_(ho.sample_every_s > 0 ? std::max(1L, std::lround(ho.sample_every_s / dtf_))
                                          : kHoldSampleEveryFluidSteps),
      radius_(ho.spout_region_radius_m > 0 ? ho.spout_region_radius_m : geo.cone_bottom_radius_m),
      top_mass_(ho.fountain_mass_fraction * start.bed_mass_kg),
      th_(ho.thresholds),
      target_(ho.window_blocks) {
  th_.dp_reference_pa = start.dp_reference_pa;
  r_.index = it.index;
  r_.u_m_s = it.u_m_s;
  r_.start_state = it.start_state;
  r_.settle_s = settle_steps_ * dtf_;
  r_.block_s = block_steps_ * dtf_;
  r_.window_blocks = ho.window_blocks;
  series_ << "time_s,u_m_s,dp_pa,fountain_height_m,fountain_mass_kg,channel_solid_fraction\n";
  series_.precision(8);
  if (!o_.out_dir.empty() && ho_.checkpoint_every_periods > 0) {
    char name[48];
    std::snprintf(name, sizeof name, "holds/hold_%04d_ckpt", it_.index);
    std::filesystem::create_directories(o_.out_dir + "/holds");
    ckpt_ = o_.out_dir + "/" + name;
  }
}

void HoldRunner::Run() {
  cfd::CfdDemCoupling& cpl = *m_.coupling;
  // The hold's length grows with its extension blocks: the total shown is the current target.
  dem::Progress progress("hold " + std::to_string(it_.index) + " at " + Num(it_.u_m_s) + " m/s",
                         ho_.settle_s + (ho_.window_blocks + ho_.max_extension_blocks) * ho_.period_s,
                         "s simulated (at most)");
  const long step0 = Restore();
  const long ckpt_steps = ho_.checkpoint_every_periods * block_steps_;
  for (long step = step0 + 1;; ++step) {
    cpl.solver().set_inlet_velocity(it_.u_m_s);
    cpl.Step();
    const double t = step * dtf_;
    progress.Set(t);
    const double dp = cpl.FrictionalPressureDrop(geo_.pressure_section_z_m, z_high_);
    if (!std::isfinite(dp)) throw std::runtime_error("spout hold: pressure drop not finite at t = " + Num(t));
    const bool recording = step > settle_steps_;
    if (recording) acc_.dp += dp, ++acc_.n_dp;
    if (step % sample_every_ == 0) Sample(t, dp, recording);
    if (recording && (step - settle_steps_) % block_steps_ == 0 && CloseBlock(t)) break;
    if (dem::StopRequested()) {
      // SIGINT/SIGTERM (the app's handler): this step is finished; keep it and stop.
      if (!ckpt_.empty()) Save(step);
      throw HoldInterrupted("hold " + std::to_string(it_.index) + " interrupted (signal " +
                                std::to_string(dem::StopSignal()) + ") at t = " + Num(t) + " s" +
                                (ckpt_.empty() ? std::string(": no checkpoint") : "; its checkpoint is written"),
                            dem::StopSignal());
    }
    if (!ckpt_.empty() && step % ckpt_steps == 0) {
      Save(step);
      if (ho_.stop_after_checkpoints > 0 && checkpoints_written_ >= ho_.stop_after_checkpoints)
        throw HoldInterrupted("hold " + std::to_string(it_.index) + " stopped after " +
                                  std::to_string(checkpoints_written_) + " checkpoints (test hook)",
                              0);
    }
    if (o_.log && step % LogEverySteps(o_, dtf_) == 0) {
      char buf[200];
      std::snprintf(buf, sizeof buf, "hold %d: t = %.3f s at %.2f m/s, dp = %.1f Pa, %zu of %d blocks", it_.index, t,
                    it_.u_m_s, dp, r_.blocks.size(), target_);
      o_.log(buf);
    }
  }
}

void HoldRunner::Sample(double t, double dp, bool recording) {
  double h = 0, mf = 0;
  FountainSample(m_.scene.system->particles(), start_.static_surface_z_m, radius_, th_.fountain_height_m, top_mass_, &h,
                 &mf);
  std::vector<double> plane;
  AddPlane(m_, plane);
  const double bottleneck = Bottleneck(plane);
  series_ << t << ',' << it_.u_m_s << ',' << dp << ',' << h << ',' << mf << ','
          << (std::isfinite(bottleneck) ? bottleneck : 1.0) << '\n';
  if (recording) {
    acc_.h += h, acc_.mf += mf, ++acc_.n_f;
    if (acc_.phi.empty()) acc_.phi.assign(plane.size(), 0.0);
    for (std::size_t c = 0; c < plane.size(); ++c) acc_.phi[c] += plane[c];
    ++acc_.n_phi;
  }
}

bool HoldRunner::CloseBlock(double t) {
  HoldBlock b;
  b.t_end_s = t;
  b.dp_pa = acc_.dp / std::max(1L, acc_.n_dp);
  b.fountain_height_m = acc_.h / std::max(1L, acc_.n_f);
  b.fountain_mass_kg = acc_.mf / std::max(1L, acc_.n_f);
  std::vector<double> phi = acc_.phi;
  for (double& v : phi) v /= std::max(1, acc_.n_phi);
  b.channel_solid_fraction = phi.empty() ? kHoldNaN : std::min(1.0, Bottleneck(phi));
  r_.blocks.push_back(b);
  block_planes_.push_back(std::move(phi));
  acc_ = Acc{};
  if (static_cast<int>(r_.blocks.size()) < target_) return false;
  window_phi_.assign(block_planes_.back().size(), 0.0);
  for (std::size_t k = block_planes_.size() - ho_.window_blocks; k < block_planes_.size(); ++k)
    for (std::size_t c = 0; c < window_phi_.size(); ++c) window_phi_[c] += block_planes_[k][c] / ho_.window_blocks;
  const double wb = window_phi_.empty() ? kHoldNaN : std::min(1.0, Bottleneck(window_phi_));
  cls_ = ClassifyHold(r_.blocks, ho_.window_blocks, wb, th_);
  r_.channel_solid_fraction = wb;
  const bool all_stationary =
      cls_[0].stationarity.stationary && cls_[1].stationarity.stationary && cls_[2].stationarity.stationary;
  if (all_stationary || r_.extension_blocks >= ho_.max_extension_blocks) {
    r_.duration_s = t;
    return true;
  }
  ++target_;
  ++r_.extension_blocks;
  return false;
}

HoldRecord HoldRunner::Finish() {
  r_.criteria = cls_;
  r_.fountain_height_m = cls_[0].value;
  r_.dp_mean_pa = cls_[2].value;
  double mf = 0;
  for (std::size_t k = r_.blocks.size() - ho_.window_blocks; k < r_.blocks.size(); ++k)
    mf += r_.blocks[k].fountain_mass_kg;
  r_.fountain_mass_kg = mf / ho_.window_blocks;
  if (!o_.out_dir.empty()) {
    char name[48];
    std::snprintf(name, sizeof name, "holds/hold_%04d_series.csv", it_.index);
    std::filesystem::create_directories(o_.out_dir + "/holds");
    WriteFileAtomically(o_.out_dir + "/" + name, series_.str());
    r_.series_csv = name;
  }
  RemoveCheckpoint();
  return r_;
}

// What makes a checkpoint this hold's: the hold, its start and its step counts.
nlohmann::json HoldRunner::Identity() const {
  return {{"index", it_.index},           {"u_m_s", it_.u_m_s},
          {"start_state", it_.start_state}, {"fluid_time_step_s", dtf_},
          {"settle_steps", settle_steps_},  {"block_steps", block_steps_},
          {"sample_every", sample_every_},  {"window_blocks", ho_.window_blocks},
          {"max_extension_blocks", ho_.max_extension_blocks}};
}

void HoldRunner::Save(long step) {
  nlohmann::json j;
  j["kind"] = "demcal spout hold checkpoint";
  j["identity"] = Identity();
  j["steps"] = step;
  j["target_blocks"] = target_;
  j["extension_blocks"] = r_.extension_blocks;
  j["acc"] = {{"dp", acc_.dp}, {"h", acc_.h},       {"mf", acc_.mf},      {"n_dp", acc_.n_dp},
              {"n_f", acc_.n_f}, {"phi", acc_.phi}, {"n_phi", acc_.n_phi}};
  j["blocks"] = HoldBlocksJson(r_.blocks);
  j["block_planes"] = block_planes_;
  j["series"] = series_.str();
  WriteRunCheckpoint(*m_.coupling, ckpt_, j);
  ++checkpoints_written_;
}

long HoldRunner::Restore() {
  namespace fs = std::filesystem;
  if (ckpt_.empty()) return 0;
  const std::string path = ckpt_ + ".state.json";
  if (!fs::exists(path)) return 0;
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(ReadWholeFile(path).value_or(""));
  } catch (const std::exception& e) {
    throw InputError::File(path, 0, std::string("not a hold checkpoint (JSON): ") + e.what() +
                                        "; delete it to redo the hold from its start state");
  }
  if (j.value("identity", nlohmann::json()) != Identity()) {
    if (o_.log) o_.log("hold " + std::to_string(it_.index) + ": the checkpoint in " + path +
                       " is of another hold or design; removed, the hold starts over");
    RemoveCheckpoint();
    return 0;
  }
  long step = 0;
  try {
    step = j.at("steps").get<long>();
    target_ = j.at("target_blocks").get<int>();
    r_.extension_blocks = j.at("extension_blocks").get<int>();
    const nlohmann::json& a = j.at("acc");
    acc_.dp = a.at("dp");
    acc_.h = a.at("h");
    acc_.mf = a.at("mf");
    acc_.n_dp = a.at("n_dp");
    acc_.n_f = a.at("n_f");
    acc_.phi = a.at("phi").get<std::vector<double>>();
    acc_.n_phi = a.at("n_phi");
    r_.blocks = HoldBlocksFromJson(j.at("blocks"));
    block_planes_ = j.at("block_planes").get<std::vector<std::vector<double>>>();
    series_.str("");
    series_ << j.at("series").get<std::string>();
  } catch (const std::exception& e) {
    throw InputError::File(path, 0, std::string("hold checkpoint: ") + e.what() +
                                        "; delete it to redo the hold from its start state");
  }
  const bool valid = step > 0 && target_ >= ho_.window_blocks && r_.extension_blocks >= 0 &&
                     block_planes_.size() == r_.blocks.size() && acc_.n_dp >= 0 && acc_.n_f >= 0 && acc_.n_phi >= 0;
  if (!valid)
    throw InputError::File(path, 0, "hold checkpoint: steps, blocks or counts out of range (steps " +
                                        std::to_string(step) + ", " + std::to_string(r_.blocks.size()) +
                                        " blocks); delete it to redo the hold from its start state");
  m_.coupling->ReadCheckpoint(RunCheckpointPrefix(ckpt_, j.value("checkpoint_files", std::string())));
  if (o_.log) o_.log("hold " + std::to_string(it_.index) + ": continued from its checkpoint at t = " +
                     Num(step * dtf_) + " s (" + std::to_string(r_.blocks.size()) + " blocks done)");
  return step;
}

void HoldRunner::RemoveCheckpoint() const {
  if (ckpt_.empty()) return;
  const std::string path = ckpt_ + ".state.json";
  const std::string gen = CheckpointGeneration(path);
  std::error_code ec;
  std::filesystem::remove(path, ec);
  RemoveCheckpointGeneration(std::filesystem::path(ckpt_).parent_path(), gen);
}

}  // namespace

HoldRecord RunSpoutHold(const ParameterSet& set, const SpoutedBedGeometry& geo, const SpoutRunOptions& o0,
                        const SpoutStart& start, const SpoutHoldOptions& ho, const HoldPlanItem& it) {
  ValidateHold(start, ho, it);
  const auto wall0 = Clock::now();
  HoldRunner hold(set, geo, o0, start, ho, it);
  hold.Run();
  HoldRecord r = hold.Finish();
  r.wall_s = std::chrono::duration<double>(Clock::now() - wall0).count();
  return r;
}

}  // namespace demcal::calib
