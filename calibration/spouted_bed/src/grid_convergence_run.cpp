// `demcal gci` driver: the spouted-bed vessel's single-phase gas flow on
// three grids and Celik's GCI of the inlet pressure. See grid_convergence_run.hpp.
#include "demcal/calib/grid_convergence_run.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/named_option.hpp"
#include "demcal/cfd/options.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/solver.hpp"
#include "demcal/dem/progress.hpp"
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
}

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

// Of the (dt, p) samples of the averaging window: time mean, block standard
// error (10 blocks of equal time), drift (second half minus first).
void WindowStatistics(const std::vector<std::pair<double, double>>& samples, VesselGridRun* out) {
  VesselGridRun& run = *out;
  double tw = 0, pw = 0;
  for (auto [w, p] : samples) tw += w, pw += w * p;
  run.inlet_pressure_pa = pw / tw;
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
  run.standard_error_pa = n > 1 ? std::sqrt(std::max(0.0, (m2 / n - m * m) * n / (n - 1)) / n) : 0.0;
  double first = 0, second = 0, tf = 0, ts = 0;
  acc = 0;
  for (auto [w, p] : samples) {
    (acc + 0.5 * w < 0.5 * tw ? first : second) += w * p;
    (acc + 0.5 * w < 0.5 * tw ? tf : ts) += w;
    acc += w;
  }
  run.drift_pa = (ts > 0 && tf > 0) ? second / ts - first / tf : 0.0;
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
  cfd::FlowSolver solver(std::move(grid), so);
  for (std::size_t c = 0; c < solver.grid().cell_count(); ++c) run.open_cells += solver.IsOpenCell(c) ? 1 : 0;
  MeasureThroat(solver, geo, dx, &run);
  const double z_probe = geo.z_m.front() + o.probe_height_above_inlet_m;
  const double head = o.gas_density_kg_m3 * so.gravity_m_s2.z() * (z_out - z_probe);  // < 0
  auto inlet_pressure = [&] { return solver.SectionAveragePressure(z_probe) - so.outlet_pressure_pa + head; };
  const double t_avg0 = o.simulated_time_s - o.average_time_s;
  std::vector<std::pair<double, double>> samples;  // (dt, p) in the window
  double dt = solver.StableTimeStep();
  double next_log = 0;
  dem::Progress progress("gci grid dx = " + Num(dx * 1e3) + " mm", o.simulated_time_s, "s simulated");
  while (solver.time_s() < o.simulated_time_s - kTimeTolerance_s) {
    progress.Set(solver.time_s());
    const double lim = solver.StableTimeStep();
    if (lim < dt || lim > kStepRaiseFactor * dt) dt = lim;
    const double step = std::min(dt, o.simulated_time_s - solver.time_s());
    const cfd::StepReport rep = solver.Step(step);
    ++run.steps;
    run.time_step_s = step;
    const double p = inlet_pressure();
    if (!std::isfinite(p)) throw std::runtime_error("gci: inlet pressure not finite at t = " + Num(solver.time_s()) + " s");
    if (solver.time_s() > t_avg0 + kTimeTolerance_s) samples.emplace_back(step, p);
    if (o.log && solver.time_s() >= next_log) {
      char buf[256];
      std::snprintf(buf, sizeof buf, "  dx %.3g mm: t = %.4f s of %.3g, p_in = %.2f Pa, CG %d it, %.0f s wall", dx * 1e3,
                    solver.time_s(), o.simulated_time_s, p, rep.pressure_iterations,
                    std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count());
      o.log(buf);
      next_log += o.simulated_time_s / kLogLinesPerRun;
    }
  }
  WindowStatistics(samples, &run);
  run.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  return run;
}

nlohmann::json RunJson(const VesselGridRun& r) {
  return {{"cell_size_m", r.cell_size_m}, {"nx", r.nx}, {"ny", r.ny}, {"nz", r.nz}, {"open_cells", r.open_cells},
          {"steps", r.steps}, {"time_step_s", r.time_step_s}, {"inlet_pressure_pa", r.inlet_pressure_pa},
          {"standard_error_pa", r.standard_error_pa}, {"drift_pa", r.drift_pa}, {"wall_time_s", r.wall_time_s},
          {"throat_radius_m", r.throat_radius_m}, {"throat_open_fraction", r.throat_open_fraction}};
}

nlohmann::json OptionsJson(const VesselGciOptions& o) {
  return {{"inlet_velocity_m_s", o.inlet_velocity_m_s}, {"simulated_time_s", o.simulated_time_s},
          {"average_time_s", o.average_time_s}, {"probe_height_above_inlet_m", o.probe_height_above_inlet_m},
          {"pressure_solver", o.pressure_solver}, {"turbulence_model", o.turbulence_model},
          {"cut_faces", o.cut_faces},
          {"pick_tolerance", o.pick_tolerance}};
}


}  // namespace

nlohmann::json ToJson(const cfd::GciResult& g) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"method", "Celik et al. 2008, J. Fluids Eng. 130, 078001"},
          {"h_m", {g.h1, g.h2, g.h3}},
          {"phi", {g.phi1, g.phi2, g.phi3}},
          {"r21", g.r21},
          {"r32", g.r32},
          {"eps21", g.eps21},
          {"eps32", g.eps32},
          {"convergence_ratio", num(g.convergence_ratio)},
          {"convergence", g.convergence},
          {"observed_order", num(g.observed_order)},
          {"order_converged", g.order_converged},
          {"extrapolated", num(g.extrapolated)},
          {"e_a21", num(g.approximate_relative_error)},
          {"e_ext21", num(g.extrapolated_relative_error)},
          {"gci_fine21", num(g.gci_fine)},
          {"gci_coarse32", num(g.gci_coarse)},
          {"asymptotic_ratio", num(g.asymptotic_ratio)}};
}

nlohmann::json ToJson(const VesselGciResult& r) {
  nlohmann::json runs = nlohmann::json::array();
  for (const auto& g : r.runs) runs.push_back(RunJson(g));
  return {{"case", "spouted-bed vessel, single-phase gas"},
          {"response", "inlet_pressure_pa"},
          {"options", OptionsJson(r.options)},
          {"grids", runs},
          {"gci", ToJson(r.gci)},
          {"picked_cell_size_m", r.picked_cell_size_m},
          {"pick_reason", r.pick_reason}};
}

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
  res.picked_cell_size_m = runs[0].cell_size_m;
  if (res.gci.convergence != "monotonic" || !std::isfinite(res.gci.extrapolated)) {
    res.pick_reason = "convergence " + res.gci.convergence + ": no extrapolated value to judge against; the finest grid";
  } else {
    res.pick_reason = "no grid within " + Num(100 * o.pick_tolerance) + " % of the extrapolated value; the finest grid";
    for (int i = 2; i >= 0; --i) {
      const double dev = std::abs(runs[i].inlet_pressure_pa - res.gci.extrapolated) / std::abs(res.gci.extrapolated);
      if (dev <= o.pick_tolerance) {
        res.picked_cell_size_m = runs[i].cell_size_m;
        res.pick_reason = "coarsest grid within " + Num(100 * o.pick_tolerance) + " % of the extrapolated value (" +
                          Num(100 * dev) + " %)";
        break;
      }
    }
  }
  return res;
}

}  // namespace demcal::calib
