// `demcal gci` driver: the spouted-bed vessel's single-phase gas flow on
// three grids and Celik's GCI of the inlet pressure. See grid_convergence_run.hpp.
#include "demcal/calib/grid_convergence_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/named_option.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/options.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/solver.hpp"
#include "demcal/dem/h5_handle.hpp"
#include "demcal/dem/io.hpp"
#include "demcal/dem/progress.hpp"
#include "json_number.hpp"
#include "vessel_gas.hpp"

namespace demcal::calib {
namespace {

InputError OptionError(const std::string& field, const std::string& value, const std::string& rule) {
  return InputError("gci options", 0, InputError::FieldKind::kKey, field, value, rule);
}
std::string Num(double v) { return FormatNumberForMessage(v); }

void Validate(const VesselGciOptions& o) {
  if (o.cell_sizes_m.size() != 3)
    throw OptionError("cell_sizes_m", std::to_string(o.cell_sizes_m.size()) + " values", "give exactly three cell sizes");
  std::vector<double> h = o.cell_sizes_m;
  std::sort(h.begin(), h.end());
  for (double v : h)
    if (!(v > 0) || !std::isfinite(v)) throw OptionError("cell_sizes_m", Num(v), "every cell size must be > 0");
  if (!(h[1] > h[0] * (1 + 1e-9)) || !(h[2] > h[1] * (1 + 1e-9)))
    throw OptionError("cell_sizes_m", Num(h[0]) + ", " + Num(h[1]) + ", " + Num(h[2]), "the three cell sizes must differ");
  if (!(o.inlet_velocity_m_s > 0)) throw OptionError("inlet_velocity_m_s", Num(o.inlet_velocity_m_s), "must be > 0");
  if (!(o.simulated_time_s > 0)) throw OptionError("simulated_time_s", Num(o.simulated_time_s), "must be > 0");
  if (!(o.average_time_s > 0 && o.average_time_s < o.simulated_time_s))
    throw OptionError("average_time_s", Num(o.average_time_s), "must be in (0, simulated_time_s = " + Num(o.simulated_time_s) + ")");
  if (!(o.probe_height_above_inlet_m > 0))
    throw OptionError("probe_height_above_inlet_m", Num(o.probe_height_above_inlet_m), "must be > 0");
  if (!(o.pick_tolerance > 0)) throw OptionError("pick_tolerance", Num(o.pick_tolerance), "must be > 0");
  RequireNamedOption("gci options", "pressure_solver", o.pressure_solver, cfd::kPressureSolvers);
  RequireNamedOption("gci options", "turbulence_model", o.turbulence_model, cfd::kTurbulenceModels);
  RequireNamedOption("gci options", "cut_faces", o.cut_faces, cfd::kCutFaces);
  if (o.packed_bed_path && o.bed_checkpoint.empty())
    throw OptionError("packed_bed_path", "true", "the packed-bed path is the frozen bed's: needs a bed checkpoint");
  if (o.bed_checkpoint.empty()) return;
  if (!o.bed_set) throw OptionError("bed_set", "none", "a frozen bed needs the parameter set it was filled with");
  if (o.bed_particles <= 0)
    throw OptionError("bed_particles", std::to_string(o.bed_particles), "must be > 0 (the checkpoint's particle count)");
  if (!(o.bed_coarse_grain_ratio >= 1.0))
    throw OptionError("bed_coarse_grain_ratio", Num(o.bed_coarse_grain_ratio), "must be >= 1");
  RequireDragLawAndMapping("gci options", o.drag_law, o.mapping);
  std::error_code ec;
  if (!std::filesystem::is_regular_file(o.bed_checkpoint, ec))
    throw InputError::File(o.bed_checkpoint, 0, "the frozen bed's checkpoint does not exist or is not a file");
  if (const std::string problem = dem::h5::CheckpointFormatProblem(o.bed_checkpoint); !problem.empty())
    throw InputError::File(o.bed_checkpoint, 0, "cannot be read as the frozen bed: " + problem);
}

// What one grid run steps: the gas alone, or the gas through the frozen bed.
class GridCase {
 public:
  GridCase(const SpoutedBedGeometry& geo, const VesselGciOptions& o, cfd::FlowSolver solver) {
    if (o.bed_checkpoint.empty()) {
      solver_ = std::make_unique<cfd::FlowSolver>(std::move(solver));
      return;
    }
    // The DEM system and the coupling a spout run with these choices builds.
    SpoutRunOptions run;
    run.coarse_grain_ratio = o.bed_coarse_grain_ratio;
    run.drag_law = o.drag_law;
    run.mapping = o.mapping;
    scene_ = MakeSpoutedBedScene(*o.bed_set, geo, o.bed_particles, FillOptionsFor(*o.bed_set, run));
    try {
      dem::ReadCheckpoint(*scene_.system, o.bed_checkpoint);
    } catch (const std::exception& e) {
      throw InputError::File(o.bed_checkpoint, 0, std::string("cannot be read as the frozen bed: ") + e.what());
    }
    cfd::CouplingOptions co = SpoutCouplingOptions(run);
    if (o.packed_bed_path)
      ApplyPackedBedPathCoupling(geo, o.bed_set->particle.diameter_m * o.bed_coarse_grain_ratio, &co);
    coupling_ = std::make_unique<cfd::CfdDemCoupling>(std::move(solver), *scene_.system, co);
    coupling_->MapParticles();
  }
  cfd::FlowSolver& solver() { return coupling_ ? coupling_->solver() : *solver_; }
  cfd::StepReport Step(double dt) { return coupling_ ? coupling_->StepGasWithParticlesFixed(dt) : solver_->Step(dt); }

 private:
  std::unique_ptr<cfd::FlowSolver> solver_;
  DemScene scene_;
  std::unique_ptr<cfd::CfdDemCoupling> coupling_;
};

// Simulated times are compared with this slack (a sum of steps does not
// land exactly on the window's edges).
constexpr double kTimeTolerance_s = 1e-12;
// The time step follows the stable limit when the limit falls below it or
// rises above this multiple of it (fewer changes of a step that is close).
constexpr double kStepRaiseFactor = 1.5;
// Progress lines per grid run.
constexpr double kLogLinesPerRun = 10;

// The narrowest z-face layer strictly inside the grid (the throat): its
// radius and the open fraction of its faces.
void MeasureThroat(const cfd::FlowSolver& solver, const SpoutedBedGeometry& geo, double dx, VesselGridRun* run) {
  const cfd::Grid& g = solver.grid();
  double r_min = std::numeric_limits<double>::infinity();
  int k_min = -1;
  for (int k = 1; k < g.nz(); ++k) {
    const double z = g.origin().z() + k * dx;
    if (z <= geo.z_m.front() || z >= geo.z_m.back()) continue;
    const double r = g.vessel().RadiusAt(z);
    if (r < r_min) r_min = r, k_min = k;
  }
  if (k_min >= 0) {
    run->throat_radius_m = r_min;
    run->throat_open_fraction = solver.OpenFlowAreaZ_m2(k_min) / (std::numbers::pi * r_min * r_min);
  }
}

struct WindowStats {
  double mean = 0, standard_error = 0, drift = 0;
};

// Of the (dt, p) samples of the averaging window: time mean, block standard
// error (10 blocks of equal time), drift (second half minus first).
WindowStats WindowStatistics(const std::vector<std::pair<double, double>>& samples) {
  WindowStats run;
  double tw = 0, pw = 0;
  for (auto [w, p] : samples) tw += w, pw += w * p;
  run.mean = pw / tw;
  const int nb = 10;
  std::vector<double> bt(nb, 0), bp(nb, 0);
  double acc = 0;
  for (auto [w, p] : samples) {
    const int b = std::min(nb - 1, static_cast<int>(nb * (acc + 0.5 * w) / tw));
    bt[b] += w, bp[b] += w * p;
    acc += w;
  }
  double m = 0, m2 = 0;
  int n = 0;
  for (int b = 0; b < nb; ++b)
    if (bt[b] > 0) {
      const double v = bp[b] / bt[b];
      m += v, m2 += v * v, ++n;
    }
  m /= n;
  run.standard_error = n > 1 ? std::sqrt(std::max(0.0, (m2 / n - m * m) * n / (n - 1)) / n) : 0.0;
  double first = 0, second = 0, tf = 0, ts = 0;
  acc = 0;
  for (auto [w, p] : samples) {
    (acc + 0.5 * w < 0.5 * tw ? first : second) += w * p;
    (acc + 0.5 * w < 0.5 * tw ? tf : ts) += w;
    acc += w;
  }
  run.drift = (ts > 0 && tf > 0) ? second / ts - first / tf : 0.0;
  return run;
}

VesselGridRun RunOneGrid(const SpoutedBedGeometry& geo, const VesselGciOptions& o, double dx) {
  const auto w0 = std::chrono::steady_clock::now();
  cfd::Grid grid = VesselGrid(geo, dx);
  VesselGridRun run;
  run.cell_size_m = dx;
  run.nx = grid.nx(), run.ny = grid.ny(), run.nz = grid.nz();
  const double z_out = grid.origin().z() + grid.nz() * dx;
  cfd::SolverOptions so = GasSolverOptions(o);
  so.inlet_velocity_m_s = o.inlet_velocity_m_s;
  so.cut_faces = o.cut_faces;
  if (o.packed_bed_path) ApplyPackedBedPathGas(&so);
  GridCase gas_case(geo, o, cfd::FlowSolver(std::move(grid), so));
  cfd::FlowSolver& solver = gas_case.solver();
  for (std::size_t c = 0; c < solver.grid().cell_count(); ++c) run.open_cells += solver.IsOpenCell(c) ? 1 : 0;
  MeasureThroat(solver, geo, dx, &run);
  const double z_probe = geo.z_m.front() + o.probe_height_above_inlet_m;
  const double head = o.gas_density_kg_m3 * so.gravity_m_s2.z() * (z_out - z_probe);  // < 0
  auto inlet_pressure = [&] { return solver.SectionAveragePressure(z_probe) - so.outlet_pressure_pa + head; };
  // The spout run's dp: frictional drop from the bed's pressure section to
  // the top cell layer's centres (spouted_bed_run.cpp).
  const double z_dp_low = geo.pressure_section_z_m;
  const double z_dp_high = solver.grid().origin().z() + (solver.grid().nz() - 0.5) * dx;
  auto section_drop = [&] {
    return solver.PressureDrop(z_dp_low, z_dp_high) + o.gas_density_kg_m3 * so.gravity_m_s2.z() * (z_dp_high - z_dp_low);
  };
  const double t_avg0 = o.simulated_time_s - o.average_time_s;
  std::vector<std::pair<double, double>> samples, dp_samples;  // (dt, p) in the window
  double dt = solver.StableTimeStep();
  double next_log = 0;
  dem::Progress progress("gci grid dx = " + Num(dx * 1e3) + " mm", o.simulated_time_s, "s simulated");
  while (solver.time_s() < o.simulated_time_s - kTimeTolerance_s) {
    progress.Set(solver.time_s());
    const double lim = solver.StableTimeStep();
    if (lim < dt || lim > kStepRaiseFactor * dt) dt = lim;
    const double step = std::min(dt, o.simulated_time_s - solver.time_s());
    const cfd::StepReport rep = gas_case.Step(step);
    ++run.steps;
    run.time_step_s = step;
    const double p = inlet_pressure();
    if (!std::isfinite(p)) throw std::runtime_error("gci: inlet pressure not finite at t = " + Num(solver.time_s()) + " s");
    if (solver.time_s() > t_avg0 + kTimeTolerance_s) {
      samples.emplace_back(step, p);
      dp_samples.emplace_back(step, section_drop());
    }
    if (o.log && solver.time_s() >= next_log) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "  dx %.3g mm: t = %.4f s of %.3g, p_in = %.2f Pa, CG %d it, %.0f s wall", dx * 1e3,
                    solver.time_s(), o.simulated_time_s, p, rep.pressure_iterations,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
      o.log(buf);
      next_log += o.simulated_time_s / kLogLinesPerRun;
    }
  }
  const WindowStats inlet = WindowStatistics(samples), drop = WindowStatistics(dp_samples);
  run.inlet_pressure_pa = inlet.mean;
  run.standard_error_pa = inlet.standard_error;
  run.drift_pa = inlet.drift;
  run.section_drop_pa = drop.mean;
  run.section_drop_standard_error_pa = drop.standard_error;
  run.section_drop_drift_pa = drop.drift;
  run.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  return run;
}

nlohmann::json RunJson(const VesselGridRun& r) {
  return {{"cell_size_m", r.cell_size_m}, {"nx", r.nx}, {"ny", r.ny}, {"nz", r.nz}, {"open_cells", r.open_cells},
          {"steps", r.steps}, {"time_step_s", r.time_step_s}, {"inlet_pressure_pa", r.inlet_pressure_pa},
          {"standard_error_pa", r.standard_error_pa}, {"drift_pa", r.drift_pa}, {"wall_time_s", r.wall_time_s},
          {"throat_radius_m", r.throat_radius_m}, {"throat_open_fraction", r.throat_open_fraction},
          {"section_drop_pa", r.section_drop_pa}, {"section_drop_standard_error_pa", r.section_drop_standard_error_pa},
          {"section_drop_drift_pa", r.section_drop_drift_pa}};
}

nlohmann::json OptionsJson(const VesselGciOptions& o) {
  nlohmann::json j = {{"inlet_velocity_m_s", o.inlet_velocity_m_s}, {"simulated_time_s", o.simulated_time_s},
          {"average_time_s", o.average_time_s}, {"probe_height_above_inlet_m", o.probe_height_above_inlet_m},
          {"pressure_solver", o.pressure_solver}, {"turbulence_model", o.turbulence_model},
          {"cut_faces", o.packed_bed_path ? std::string("open") : o.cut_faces},
          {"pick_tolerance", o.pick_tolerance}};
  if (!o.bed_checkpoint.empty()) {
    j["bed_checkpoint"] = o.bed_checkpoint;
    j["bed_particles"] = o.bed_particles;
    j["bed_coarse_grain_ratio"] = o.bed_coarse_grain_ratio;
    j["drag_law"] = o.drag_law;
    j["mapping"] = o.packed_bed_path ? "kernel" : o.mapping;
    j["packed_bed_path"] = o.packed_bed_path;
  }
  return j;
}


}  // namespace

nlohmann::json ToJson(const cfd::GciResult& g) {
  return {{"method", "Celik et al. 2008, J. Fluids Eng. 130, 078001"},
          {"h_m", {g.h1, g.h2, g.h3}},
          {"phi", {g.phi1, g.phi2, g.phi3}},
          {"r21", g.r21},
          {"r32", g.r32},
          {"eps21", g.eps21},
          {"eps32", g.eps32},
          {"convergence_ratio", NumOrNull(g.convergence_ratio)},
          {"convergence", g.convergence},
          {"observed_order", NumOrNull(g.observed_order)},
          {"order_converged", g.order_converged},
          {"extrapolated", NumOrNull(g.extrapolated)},
          {"e_a21", NumOrNull(g.approximate_relative_error)},
          {"e_ext21", NumOrNull(g.extrapolated_relative_error)},
          {"gci_fine21", NumOrNull(g.gci_fine)},
          {"gci_coarse32", NumOrNull(g.gci_coarse)},
          {"asymptotic_ratio", NumOrNull(g.asymptotic_ratio)}};
}

nlohmann::json ToJson(const VesselGciResult& r) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& g : r.runs) runs.push_back(RunJson(g));
  return {{"case", r.options.bed_checkpoint.empty() ? "spouted-bed vessel, single-phase gas"
                                                    : "spouted-bed vessel, gas through the frozen static bed"},
          {"response", "inlet_pressure_pa"},
          {"options", OptionsJson(r.options)},
          {"grids", runs},
          {"gci", ToJson(r.gci)},
          {"picked_cell_size_m", r.picked_cell_size_m},
          {"pick_reason", r.pick_reason},
          {"section_drop",
           {{"response", "section_drop_pa: the spout run's dp, frictional, from the bed's pressure section to the top"
                         " cell layer"},
            {"gci", ToJson(r.gci_section_drop)},
            {"picked_cell_size_m", r.picked_cell_size_section_drop_m},
            {"pick_reason", r.pick_reason_section_drop}}}};
}

namespace {

// The coarsest grid within `tolerance` of the extrapolated value of the
// response `field` when the convergence is monotonic, else the finest.
void PickGrid(const std::vector<VesselGridRun>& runs, const cfd::GciResult& gci, double tolerance,
              double VesselGridRun::*field, double* picked_m, std::string* reason) {
  *picked_m = runs[0].cell_size_m;
  if (gci.convergence != "monotonic" || !std::isfinite(gci.extrapolated)) {
    *reason = "convergence " + gci.convergence + ": no extrapolated value to judge against; the finest grid";
    return;
  }
  *reason = "no grid within " + Num(100 * tolerance) + " % of the extrapolated value; the finest grid";
  for (int i = 2; i >= 0; --i) {
    const double dev = std::abs(runs[i].*field - gci.extrapolated) / std::abs(gci.extrapolated);
    if (dev <= tolerance) {
      *picked_m = runs[i].cell_size_m;
      *reason = "coarsest grid within " + Num(100 * tolerance) + " % of the extrapolated value (" + Num(100 * dev) + " %)";
      return;
    }
  }
}

}  // namespace

VesselGciResult RunVesselGci(const SpoutedBedGeometry& geo, const VesselGciOptions& o) {
  Validate(o);
  VesselGciResult res;
  res.options = o;
  std::vector<double> h = o.cell_sizes_m;
  std::sort(h.begin(), h.end(), std::greater<>());  // coarse first: the cheap answers come early
  std::vector<VesselGridRun> runs;
  for (double dx : h) {
    if (o.log) o.log("grid dx = " + Num(dx * 1e3) + " mm");
    runs.push_back(RunOneGrid(geo, o, dx));
    if (o.on_grid_done) {
      nlohmann::json partial = {{"options", OptionsJson(o)}, {"grids", nlohmann::json::array()}};
      for (const auto& g : runs) partial["grids"].push_back(RunJson(g));
      o.on_grid_done(partial);
    }
  }
  std::reverse(runs.begin(), runs.end());  // fine first
  res.runs = runs;
  res.gci = cfd::CelikGci(runs[0].cell_size_m, runs[1].cell_size_m, runs[2].cell_size_m, runs[0].inlet_pressure_pa,
                          runs[1].inlet_pressure_pa, runs[2].inlet_pressure_pa);
  PickGrid(runs, res.gci, o.pick_tolerance, &VesselGridRun::inlet_pressure_pa, &res.picked_cell_size_m, &res.pick_reason);
  res.gci_section_drop = cfd::CelikGci(runs[0].cell_size_m, runs[1].cell_size_m, runs[2].cell_size_m,
                                       runs[0].section_drop_pa, runs[1].section_drop_pa, runs[2].section_drop_pa);
  PickGrid(runs, res.gci_section_drop, o.pick_tolerance, &VesselGridRun::section_drop_pa,
           &res.picked_cell_size_section_drop_m, &res.pick_reason_section_drop);
  return res;
}

}  // namespace demcal::calib
