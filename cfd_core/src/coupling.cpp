// CFD-DEM coupling: void-fraction mapping, drag and pressure-gradient forces,
// fluid/solid sub-stepping, probes, coupled checkpoint. See coupling.hpp.
#include "demcal/cfd/coupling.hpp"
#include "format_number.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <sstream>
#include <stdexcept>

#include "demcal/cfd/particle_voidage.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/dem/io.hpp"
#include "h5_util.hpp"

namespace demcal::cfd {
namespace {

using internal::fmt;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

std::vector<char> open_cells(const FlowSolver& s) {
  std::vector<char> open(s.grid().cell_count());
  for (std::size_t c = 0; c < open.size(); ++c) open[c] = s.IsOpenCell(c) ? 1 : 0;
  return open;
}

}  // namespace

MappingMethod ParseMappingMethod(std::string_view name) {
  if (const auto m = FindOption(kMappingMethods, name)) return *m;
  throw std::invalid_argument("void-fraction mapping '" + std::string(name) + "': unknown; valid: " +
                              OptionNames(kMappingMethods));
}

std::string_view ToString(MappingMethod m) { return OptionName(kMappingMethods, m); }

bool MappingOptions::IsValid(std::string* error) const {
  if (!(gaussian_sigma_m >= 0.0) || !std::isfinite(gaussian_sigma_m)) {
    if (error) *error = "mapping options: gaussian_sigma_m = " + fmt(gaussian_sigma_m) + "; must be finite and >= 0";
    return false;
  }
  if (!(kernel_length_m >= 0.0) || !std::isfinite(kernel_length_m)) {
    if (error) *error = "mapping options: kernel_length_m = " + fmt(kernel_length_m) + "; must be finite and >= 0";
    return false;
  }
  if (std::isinf(kernel_reflect_below_m)) {
    if (error) *error = "mapping options: kernel_reflect_below_m = " + fmt(kernel_reflect_below_m) +
                        "; must be finite (a plane z) or NaN (none)";
    return false;
  }
  if (!(min_fluid_fraction > 0.0 && min_fluid_fraction < 1.0)) {
    if (error) *error = "mapping options: min_fluid_fraction = " + fmt(min_fluid_fraction) + "; must be in (0, 1)";
    return false;
  }
  if (error) error->clear();
  return true;
}

// ---- VoidFractionMap ----------------------------------------------------------

VoidFractionMap::VoidFractionMap(const Grid& grid, std::vector<char> open, MappingOptions options)
    : grid_(&grid), open_(std::move(open)), opt_(options) {
  std::string err;
  if (!opt_.IsValid(&err)) throw std::invalid_argument(err);
  if (open_.size() != grid.cell_count())
    throw std::invalid_argument("void-fraction map: open mask size " + std::to_string(open_.size()) +
                                "; must equal the cell count " + std::to_string(grid.cell_count()));
  solid_.assign(grid.cell_count(), 0.0);
  eps_.assign(grid.cell_count(), 1.0);
}

// Calls fn(q, cell) for the cells q of the 3 x 3 x 3 block around cell own
// that lie inside the grid, k outermost, then j, then i (the order the
// Gaussian weights and the fallback's tie-break depend on).
namespace {
template <class Fn>
inline void ForEachCellAround(const Grid& g, const int own[3], Fn&& fn) {
  const int n[3] = {g.nx(), g.ny(), g.nz()};
  for (int dk = -1; dk <= 1; ++dk)
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di) {
        const int q[3] = {own[0] + di, own[1] + dj, own[2] + dk};
        if (q[0] < 0 || q[0] >= n[0] || q[1] < 0 || q[1] >= n[1] || q[2] < 0 || q[2] >= n[2]) continue;
        fn(q, g.cell(q[0], q[1], q[2]));
      }
}
}  // namespace

namespace {
// Stencil slots of one particle being filled: cells, raw weights and their
// running sum (normalised by StencilOf at the end).
struct StencilSlots {
  std::size_t* cells;
  double* w;
  int m = 0;
  double sum = 0.0;
  void Add(std::size_t cc, double wt) {
    cells[m] = cc;
    w[m] = wt;
    sum += w[m];
    ++m;
  }
  // Adds to cell cc's slot if it has one (linear search), else a new slot.
  void Merge(std::size_t cc, double wt) {
    for (int k = 0; k < m; ++k)
      if (cells[k] == cc) {
        w[k] += wt;
        sum += wt;
        return;
      }
    Add(cc, wt);
  }
};

// What the stencil stages read of the map: its grid, open cells and options,
// the kernel half-width in use and the stencil slots per particle.
struct StencilContext {
  const Grid& g;
  const std::vector<char>& open;
  const MappingOptions& opt;
  double kernel_length_m;
  std::size_t stride;
};

// The 2 x 2 x 2 cells from corner i0, weighted per axis by lo[d] (lower
// cell) and 1 - lo[d] (upper cell): shared by the divided and trilinear
// mappings; cells outside the grid or closed get nothing.
// (Inlined into both callers, as the lambda it replaces was.)
[[gnu::always_inline]] inline void AddCorners(const StencilContext& ctx, const int i0[3], const double lo[3],
                                              StencilSlots& s) {
  const Grid& g = ctx.g;
  const int n[3] = {g.nx(), g.ny(), g.nz()};
  for (int c = 0; c < 8; ++c) {
    int q[3];
    double wt = 1.0;
    bool inside = true;
    for (int d = 0; d < 3; ++d) {
      const int bit = (c >> d) & 1;
      q[d] = i0[d] + bit;
      wt *= bit ? 1.0 - lo[d] : lo[d];
      inside = inside && q[d] >= 0 && q[d] < n[d];
    }
    if (!inside || !(wt > 0.0)) continue;
    const std::size_t cc = g.cell(q[0], q[1], q[2]);
    if (!ctx.open[cc]) continue;
    s.Add(cc, wt);
  }
}

// Volume fraction of the sphere below a plane at t = (z_plane - z_c) / r:
// F(t) = (t + 1)^2 (2 - t) / 4 (spherical cap), clamped to [0, 1]. The
// fraction in a cell is the product of the per-axis fractions (exact when
// one plane cuts the sphere; cells >= 2 r so at most 2 cells per axis).
void DividedStencil(const StencilContext& ctx, const Eigen::Vector3d& x, std::size_t p, double r, const int own[3],
                    StencilSlots& s) {
  const Grid& g = ctx.g;
  const double h = g.dx();
  if (2.0 * r > h)
    throw std::runtime_error("void-fraction map: particle " + std::to_string(p) + " diameter " + fmt(2 * r) +
                             " m exceeds the cell size " + fmt(h) + " m (divided mapping needs cells >= d)");
  int i0[3];
  double lo_frac[3];
  for (int d = 0; d < 3; ++d) {
    const double face = g.origin()[d] + (own[d] + 1) * h;  // upper face of the own cell
    double t = (face - x[d]) / r;
    if (t < 1.0) {
      i0[d] = own[d];  // sphere spans own and own + 1
    } else {
      const double lower = g.origin()[d] + own[d] * h;
      t = (lower - x[d]) / r;  // spans own - 1 and own (or only own)
      i0[d] = own[d] - 1;
    }
    t = std::clamp(t, -1.0, 1.0);
    lo_frac[d] = 0.25 * (t + 1.0) * (t + 1.0) * (2.0 - t);
  }
  AddCorners(ctx, i0, lo_frac, s);
}

void TrilinearStencil(const StencilContext& ctx, const Eigen::Vector3d& x, StencilSlots& s) {
  const Grid& g = ctx.g;
  const double h = g.dx();
  int i0[3];
  double t[3];
  for (int d = 0; d < 3; ++d) {
    const double sd = (x[d] - g.origin()[d]) / h - 0.5;
    i0[d] = static_cast<int>(std::floor(sd));
    t[d] = sd - i0[d];
  }
  double lo_weight[3];
  for (int d = 0; d < 3; ++d) lo_weight[d] = 1.0 - t[d];
  AddCorners(ctx, i0, lo_weight, s);
}

// Biweight product kernel of half-width L: per axis the exact integral
// over each cell, C(b) - C(a) with C the kernel's cumulative
// distribution, C(s) = 1/2 + 15/16 (s - 2 s^3/3 + s^5/5), s = (t - x)/L
// clamped to [-1, 1]. With a reflection plane z0 the image particle at
// 2 z0 - x adds its integral and no cell below z0 takes part.
void KernelAxisWeights(const StencilContext& ctx, const Eigen::Vector3d& x, std::size_t p, int d, int& first,
                       int& count, std::vector<double>& axis_w) {
  const Grid& g = ctx.g;
  const double h = g.dx();
  const int n[3] = {g.nx(), g.ny(), g.nz()};
  const double L = ctx.kernel_length_m;
  auto cdf = [L](double t, double centre) {
    const double u = std::clamp((t - centre) / L, -1.0, 1.0), u2 = u * u;
    return 0.5 + 15.0 / 16.0 * u * (1.0 - u2 * (2.0 / 3.0 - u2 / 5.0));
  };
  const double z0 = ctx.opt.kernel_reflect_below_m;
  const bool reflect = !std::isnan(z0);
  const std::size_t cap_axis = static_cast<std::size_t>(std::llround(std::cbrt(static_cast<double>(ctx.stride))));
  double lo = x[d] - L, hi = x[d] + L;
  const bool mirror = reflect && d == 2;
  if (mirror) {  // the supports of the particle and its image above z0: the upper one's
    const double top = std::max(x[d], 2.0 * z0 - x[d]);
    lo = std::max(top - L, z0);
    hi = top + L;
  }
  const int c0 = std::max(0, static_cast<int>(std::floor((lo - g.origin()[d]) / h)));
  const int c1 = std::min(n[d] - 1, static_cast<int>(std::floor((hi - g.origin()[d]) / h)));
  first = c0;
  count = std::max(0, c1 - c0 + 1);
  if (static_cast<std::size_t>(count) > cap_axis)
    throw std::runtime_error("void-fraction map: particle " + std::to_string(p) + " kernel spans " +
                             std::to_string(count) + " cells along an axis, more than the stencil's " +
                             std::to_string(cap_axis) + " (a particle below the reflection plane?)");
  axis_w.assign(count, 0.0);
  for (int q = 0; q < count; ++q) {
    double a = g.origin()[d] + (c0 + q) * h, b = a + h;
    if (mirror) {
      if (b <= z0) continue;
      a = std::max(a, z0);
      const double xi = 2.0 * z0 - x[d];
      axis_w[q] = (cdf(b, x[d]) - cdf(a, x[d])) + (cdf(b, xi) - cdf(a, xi));
    } else {
      axis_w[q] = cdf(b, x[d]) - cdf(a, x[d]);
    }
  }
}

// The kernel's cell weights (exact integrals x kappa) of a particle at x; with
// merge, added to existing slots (the side-wall image).
void AddKernelCells(const StencilContext& ctx, const Eigen::Vector3d& x, std::size_t p, bool merge, StencilSlots& s) {
  const Grid& g = ctx.g;
  const auto& kappa = g.cell_open_fraction();
  int first[3], count[3];
  std::vector<double> axis_w[3];
  for (int d = 0; d < 3; ++d) KernelAxisWeights(ctx, x, p, d, first[d], count[d], axis_w[d]);
  for (int qk = 0; qk < count[2]; ++qk) {
    if (!(axis_w[2][qk] > 0.0)) continue;
    for (int qj = 0; qj < count[1]; ++qj) {
      const double wjk = axis_w[2][qk] * axis_w[1][qj];
      if (!(wjk > 0.0)) continue;
      for (int qi = 0; qi < count[0]; ++qi) {
        const double wt = wjk * axis_w[0][qi];
        if (!(wt > 0.0)) continue;
        const std::size_t cc = g.cell(first[0] + qi, first[1] + qj, first[2] + qk);
        if (!ctx.open[cc]) continue;
        if (merge)
          s.Merge(cc, wt * kappa[cc]);
        else
          s.Add(cc, wt * kappa[cc]);
      }
    }
  }
}

void KernelStencil(const StencilContext& ctx, const Eigen::Vector3d& x, std::size_t p, StencilSlots& s) {
  AddKernelCells(ctx, x, p, false, s);
  if (!ctx.opt.kernel_reflect_side_wall) return;
  // Side-wall image (method of images, as at the floor plane): the particle
  // mirrored radially in the vessel wall at its height, r' = 2 R - r; its
  // kernel mass inside the vessel is the original's mass outside it, to
  // first order in L / R.
  const double R = ctx.g.vessel().RadiusAt(x.z()), r = std::hypot(x.x(), x.y());
  const double L = ctx.kernel_length_m;
  if (!(r > 1e-12) || r + std::sqrt(2.0) * L <= R) return;
  const double f = (2.0 * R - r) / r;
  AddKernelCells(ctx, Eigen::Vector3d(f * x.x(), f * x.y(), x.z()), p, true, s);
}

void GaussianStencil(const StencilContext& ctx, const Eigen::Vector3d& x, const int own[3], StencilSlots& s) {
  const Grid& g = ctx.g;
  const double h = g.dx();
  const double sigma = ctx.opt.gaussian_sigma_m > 0.0 ? ctx.opt.gaussian_sigma_m : 0.5 * h;
  const double inv = 1.0 / (2.0 * sigma * sigma);
  ForEachCellAround(g, own, [&](const int q[3], std::size_t cc) {
    if (!ctx.open[cc]) return;
    const double r2 = (x - g.CellCentre(q[0], q[1], q[2])).squaredNorm();
    s.Add(cc, std::exp(-r2 * inv));
  });
}

// No open cell among the kernel's: take the open cell of largest open
// fraction among the 27 around the particle's own cell.
void NearestOpenCellStencil(const StencilContext& ctx, const Eigen::Vector3d& x, std::size_t p, const int own[3],
                            StencilSlots& s) {
  const auto& kappa = ctx.g.cell_open_fraction();
  s.m = 0;
  double best = 0.0;
  ForEachCellAround(ctx.g, own, [&](const int*, std::size_t cc) {
    if (ctx.open[cc] && kappa[cc] > best) {
      best = kappa[cc];
      s.cells[0] = cc;
      s.m = 1;
    }
  });
  if (s.m == 0)
    throw std::runtime_error("void-fraction map: particle " + std::to_string(p) + " at (" + fmt(x.x()) + ", " +
                             fmt(x.y()) + ", " + fmt(x.z()) + ") m has no open gas cell near it");
  s.w[0] = s.sum = 1.0;
}
}  // namespace

void VoidFractionMap::StencilOf(const Eigen::Vector3d& x, std::size_t p) {
  const Grid& g = *grid_;
  const double h = g.dx();
  const int n[3] = {g.nx(), g.ny(), g.nz()};
  StencilSlots s{&cells_[p * stride_], &weights_[p * stride_]};
  const StencilContext ctx{g, open_, opt_, kernel_length_, stride_};
  if (opt_.ignore_above_top && x.z() >= g.origin().z() + n[2] * h) {
    count_[p] = 0;  // in the freeboard above the gas domain: no stencil, no gas force
    return;
  }
  int own[3];
  for (int d = 0; d < 3; ++d) {
    const double sd = (x[d] - g.origin()[d]) / h;
    own[d] = static_cast<int>(std::floor(sd));
    if (own[d] < 0 || own[d] >= n[d])
      throw std::runtime_error("void-fraction map: particle " + std::to_string(p) + " at (" + fmt(x.x()) + ", " +
                               fmt(x.y()) + ", " + fmt(x.z()) + ") m lies outside the gas grid");
  }
  if (opt_.method == MappingMethod::kDivided) {
    DividedStencil(ctx, x, p, radius_[p], own, s);
  } else if (opt_.method == MappingMethod::kTrilinear) {
    TrilinearStencil(ctx, x, s);
  } else if (opt_.method == MappingMethod::kKernel) {
    KernelStencil(ctx, x, p, s);
  } else {
    GaussianStencil(ctx, x, own, s);
  }
  if (!(s.sum > 0.0)) NearestOpenCellStencil(ctx, x, p, own, s);
  for (int k = 0; k < s.m; ++k) s.w[k] /= s.sum;
  count_[p] = s.m;
}

void VoidFractionMap::Build(const dem::ParticleArrays& p) {
  const std::size_t np = p.size();
  if (opt_.method == MappingMethod::kKernel) {
    if (!(kernel_length_ > 0.0)) {
      double dmax = 0.0;
      for (double r : p.radius_m) dmax = std::max(dmax, 2.0 * r);
      kernel_length_ = opt_.kernel_length_m > 0.0 ? opt_.kernel_length_m : 2.0 * dmax;
      if (!(kernel_length_ > 0.0))
        throw std::invalid_argument("void-fraction map: kernel mapping needs kernel_length_m > 0 or particles");
    }
    const std::size_t per_axis = static_cast<std::size_t>(std::floor(2.0 * kernel_length_ / grid_->dx())) + 2;
    stride_ = std::max<std::size_t>(per_axis * per_axis * per_axis, 1);
    if (opt_.kernel_reflect_side_wall) stride_ *= 2;  // the image's cells
  }
  cells_.resize(np * stride_);
  weights_.resize(np * stride_);
  count_.assign(np, 0);
  radius_ = p.radius_m;
  // Stencils in parallel (independent per particle); the scatter is serial so
  // the cell sums are deterministic.
  std::vector<std::string> errors;
  bool failed = false;
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    try {
      StencilOf(p.position_m[i], i);
    } catch (const std::exception& e) {
#pragma omp critical
      {
        failed = true;
        errors.emplace_back(e.what());
      }
    }
  }
  if (failed) throw std::runtime_error(errors.front());
  std::fill(solid_.begin(), solid_.end(), 0.0);
  particle_volume_ = 0.0;
  for (std::size_t i = 0; i < np; ++i) {
    const double v = dem::SphereVolume_m3(p.radius_m[i]);
    particle_volume_ += v;
    for (int s = 0; s < count_[i]; ++s) solid_[cells_[i * stride_ + s]] += weights_[i * stride_ + s] * v;
  }
  const auto& kappa = grid_->cell_open_fraction();
  const double vc = grid_->cell_volume_m3();
  clamped_ = 0;
  for (std::size_t c = 0; c < eps_.size(); ++c) {
    if (!open_[c]) {
      eps_[c] = 1.0;
      continue;
    }
    const double e = 1.0 - solid_[c] / (kappa[c] * vc);
    if (e < opt_.min_fluid_fraction) {
      eps_[c] = opt_.min_fluid_fraction;
      ++clamped_;
    } else {
      eps_[c] = e;
    }
  }
}

double VoidFractionMap::MappedSolidVolume_m3() const {
  double s = 0.0;
  for (double v : solid_) s += v;
  return s;
}

double VoidFractionMap::Interpolate(std::size_t i, const std::vector<double>& f) const {
  double v = 0.0;
  for (int s = 0; s < count_[i]; ++s) v += weights_[i * stride_ + s] * f[cells_[i * stride_ + s]];
  return v;
}

Eigen::Vector3d VoidFractionMap::Interpolate(std::size_t i, const std::vector<Eigen::Vector3d>& f) const {
  Eigen::Vector3d v = Eigen::Vector3d::Zero();
  for (int s = 0; s < count_[i]; ++s) v += weights_[i * stride_ + s] * f[cells_[i * stride_ + s]];
  return v;
}

// ---- CouplingOptions ------------------------------------------------------------

bool CouplingOptions::IsValid(std::string* error) const {
  auto bad = [error](const std::string& msg) {
    if (error) *error = "coupling options: " + msg;
    return false;
  };
  if (coupling_interval < 1)
    return bad("coupling_interval = " + std::to_string(coupling_interval) +
               "; must be an integer >= 1 (fluid step = N x DEM step)");
  if (probe_every < 1) return bad("probe_every = " + std::to_string(probe_every) + "; must be >= 1");
  if (sort_every_steps < 0)
    return bad("sort_every_steps = " + std::to_string(sort_every_steps) + "; must be >= 0 (0: never)");
  if (!(coarse_grain_ratio >= 1.0) || !std::isfinite(coarse_grain_ratio))
    return bad("coarse_grain_ratio = " + fmt(coarse_grain_ratio) + "; must be a finite number >= 1 (1: no coarse graining)");
  const bool lo = std::isnan(drop_low_m), hi = std::isnan(drop_high_m);
  if (lo != hi) return bad("drop_low_m and drop_high_m: give both or neither");
  if (!lo && !(drop_high_m > drop_low_m))
    return bad("drop_high_m = " + fmt(drop_high_m) + "; must be above drop_low_m = " + fmt(drop_low_m));
  if (!FindOption(kDragEvaluation, drag_evaluation))
    return bad("drag_evaluation = \"" + drag_evaluation + "\"; must be " + OptionNames(kDragEvaluation, true, " or "));
  if (particle_voidage != "interpolated" && particle_voidage != "centred")
    return bad("particle_voidage = \"" + particle_voidage + "\"; must be \"interpolated\" or \"centred\"");
  if (!(particle_voidage_length_m >= 0.0) || !std::isfinite(particle_voidage_length_m))
    return bad("particle_voidage_length_m = " + fmt(particle_voidage_length_m) + "; must be finite and >= 0 (0: 2 d)");
  if (wall_drag_at != "cell" && wall_drag_at != "particle")
    return bad("wall_drag_at = \"" + wall_drag_at + "\"; must be \"cell\" or \"particle\"");
  if (particle_voidage_volume != "point" && particle_voidage_volume != "sphere" && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_volume = \"" + particle_voidage_volume +
               "\"; must be \"point\", \"sphere\" or \"voronoi\"");
  if (particle_voidage_volume != "point" && particle_voidage != "centred")
    return bad("particle_voidage_volume = \"" + particle_voidage_volume +
               "\" is the centred voidage's: needs particle_voidage \"centred\"");
  if (particle_voidage_volume == "voronoi" && !std::isfinite(particle_voidage_floor_m))
    return bad("particle_voidage_volume = \"voronoi\": the Laguerre cells need a floor: particle_voidage_floor_m must be finite");
  if (particle_voidage_volume == "voronoi" && particle_voidage_top_cut)
    return bad("particle_voidage_volume = \"voronoi\": the cells bound the packing's top; particle_voidage_top_cut must be off");
  if (wall_drag_voidage != "particle" && wall_drag_voidage != "slab")
    return bad("wall_drag_voidage = \"" + wall_drag_voidage + "\"; must be \"particle\" or \"slab\"");
  if (wall_drag_voidage == "slab" && !(wall_drag && wall_drag_at == "particle" && drag_evaluation == "resistance"))
    return bad("wall_drag_voidage = \"slab\" is the wall term's at the particles: needs wall_drag, wall_drag_at "
               "\"particle\" and drag_evaluation \"resistance\"");
  if (!(particle_voidage_axial_length_m >= 0.0) || !std::isfinite(particle_voidage_axial_length_m))
    return bad("particle_voidage_axial_length_m = " + fmt(particle_voidage_axial_length_m) +
               "; must be finite and >= 0 (0: particle_voidage_length_m)");
  if (particle_voidage_axial_length_m > 0.0 && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_axial_length_m = " + fmt(particle_voidage_axial_length_m) +
               " is the Laguerre estimate's: needs particle_voidage_volume \"voronoi\"");
  if (!(particle_voidage_ends_m >= 0.0) || !std::isfinite(particle_voidage_ends_m))
    return bad("particle_voidage_ends_m = " + fmt(particle_voidage_ends_m) + "; must be finite and >= 0 (0: off)");
  if (particle_voidage_ends_m > 0.0 && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_ends_m = " + fmt(particle_voidage_ends_m) +
               " keeps the Laguerre estimate's end layers apart: needs particle_voidage_volume \"voronoi\"");
  if (particle_voidage_cell_top != "centre" && particle_voidage_cell_top != "own")
    return bad("particle_voidage_cell_top = \"" + particle_voidage_cell_top + "\"; must be centre or own");
  if (particle_voidage_cell_top != "centre" && particle_voidage_volume != "voronoi")
    return bad("particle_voidage_cell_top = \"" + particle_voidage_cell_top +
               "\" bounds the Laguerre cells' top: needs particle_voidage_volume \"voronoi\"");
  if (std::isinf(particle_voidage_floor_m))
    return bad("particle_voidage_floor_m = " + fmt(particle_voidage_floor_m) + "; must be finite or NaN (none)");
  std::string merr;
  if (!mapping.IsValid(&merr)) return bad(merr);
  try {
    (void)MakeDragLaw(drag_law);
  } catch (const std::invalid_argument& e) {
    return bad(e.what());
  }
  if (error) error->clear();
  return true;
}

// ---- CfdDemCoupling ------------------------------------------------------------

CfdDemCoupling::CfdDemCoupling(FlowSolver solver, dem::DemSystem& dem, CouplingOptions options)
    : solver_(std::move(solver)),
      dem_(&dem),
      opt_(std::move(options)),
      map_(solver_.grid(), open_cells(solver_), opt_.mapping) {
  std::string err;
  if (!opt_.IsValid(&err)) throw std::invalid_argument(err);
  if (dem.config().air.enabled)
    throw std::invalid_argument(
        "coupling: the DEM system has AmbientAir enabled; in a coupled run the gas solver gives drag and buoyancy "
        "(buoyancy is in -V_p grad p), so AmbientAir must be off to avoid counting them twice");
  if (!(dem.config().time_step_s > 0.0))
    throw std::invalid_argument("coupling: DEM time_step_s = " + fmt(dem.config().time_step_s) + "; must be > 0");
  law_ = MakeDragLaw(opt_.drag_law);
  resistance_drag_ = FindOption(kDragEvaluation, opt_.drag_evaluation) == DragEvaluationKind::kResistance;
  centred_voidage_ = opt_.particle_voidage == "centred";
  // The map points into solver_'s grid: rebuild it now that solver_ is in place.
  map_ = VoidFractionMap(solver_.grid(), open_cells(solver_), opt_.mapping);
  if (opt_.wall_drag) {
    const Grid& g = solver_.grid();
    wall_area_m2_.assign(g.cell_count(), 0.0);
    const auto& kap = g.cell_open_fraction();
    for (int k = 0; k < g.nz(); ++k)
      for (int j = 0; j < g.ny(); ++j)
        for (int i = 0; i < g.nx(); ++i) {
          const std::size_t c = g.cell(i, j, k);
          if (!solver_.IsOpenCell(c) || kap[c] >= 1.0 - 1e-12) continue;
          Eigen::Vector3d n = Eigen::Vector3d::Zero();
          for (int a = 0; a < 3; ++a) {
            const Axis ax = static_cast<Axis>(a);
            int hi[3] = {i, j, k};
            hi[a] += 1;
            n[a] = g.face_open_fraction(ax, hi[0], hi[1], hi[2]) - g.face_open_fraction(ax, i, j, k);
          }
          wall_area_m2_[c] = n.norm() * g.dx() * g.dx();
        }
  }
}

void CfdDemCoupling::MapParticles() {
  auto t0 = Clock::now();
  map_.Build(dem_->particles());
  const bool wall_at_particles = opt_.wall_drag && opt_.wall_drag_at == "particle";
  if (centred_voidage_ || wall_at_particles) {
    const auto& p = dem_->particles();
    if (!(eps_p_length_m_ > 0.0)) {
      double dmax = 0.0;
      for (double r : p.radius_m) dmax = std::max(dmax, 2.0 * r);
      eps_p_length_m_ = opt_.particle_voidage_length_m > 0.0 ? opt_.particle_voidage_length_m : 2.0 * dmax;
    }
    if (wall_at_particles) {
      wall_aw_p_.resize(p.size());
      for (std::size_t i = 0; i < p.size(); ++i)
        wall_aw_p_[i] = KernelWallSurface_1_m(p.position_m[i], eps_p_length_m_, solver_.grid().vessel(),
                                              opt_.particle_voidage_floor_m);
      if (opt_.wall_drag_voidage == "slab")
        wall_eps_p_ = CrossSectionSlabVoidage(p, solver_.grid().vessel(), opt_.particle_voidage_floor_m);
    }
  }
  if (centred_voidage_) {
    const auto& p = dem_->particles();
    ParticleVoidageOptions po;
    po.kernel_length_m = eps_p_length_m_;
    po.floor_m = opt_.particle_voidage_floor_m;
    po.cut_at_packing_top = opt_.particle_voidage_top_cut;
    po.spread_volume = opt_.particle_voidage_volume == "sphere";
    po.laguerre_volume = opt_.particle_voidage_volume == "voronoi";
    po.axial_length_m = opt_.particle_voidage_axial_length_m;
    po.ends_apart_m = opt_.particle_voidage_ends_m;
    po.laguerre_top = opt_.particle_voidage_cell_top;
    po.min_fluid_fraction = opt_.mapping.min_fluid_fraction;
    if (p.size() > 0) eps_p_ = ParticleCentredVoidage(p, solver_.grid().vessel(), po);
  }
  if (fluid_fraction_initialized_) {
    solver_.set_fluid_fraction(map_.fluid_fraction());
  } else {
    solver_.InitializeFluidFraction(map_.fluid_fraction());
    fluid_fraction_initialized_ = true;
  }
  timings_.mapping_s += seconds_since(t0);
  t0 = Clock::now();
  EvaluateDragCoefficients();
  timings_.drag_s += seconds_since(t0);
}

void CfdDemCoupling::EvaluateDragCoefficients() {
  const auto& p = dem_->particles();
  const std::size_t np = p.size();
  const Grid& g = solver_.grid();
  const bool resistance = resistance_drag_;
  const std::vector<Eigen::Vector3d> u_cell = resistance ? solver_.CellSuperficialVelocity() : solver_.CellVelocity();
  const std::vector<double>& eps = map_.fluid_fraction();
  std::vector<double> eps_at_p(np);
  EvaluateParticleDrag(u_cell, eps, eps_at_p);
  const bool wall_at_particles = opt_.wall_drag && opt_.wall_drag_at == "particle";
  const SolverOptions& so = solver_.options();
  // wall_drag_voidage "slab": MapParticles filled wall_eps_p_ (one per particle).
  const bool wall_at_slab = wall_at_particles && opt_.wall_drag_voidage == "slab";
  if (wall_at_slab && wall_eps_p_.size() != np)
    throw std::logic_error("coupling: wall_drag_voidage slab without the slab voidage of every particle");
  // Cell fields: beta_c = sum w beta_p / (kappa V), v_c = sum w beta_p v_p / sum w beta_p.
  std::vector<double> beta(g.cell_count(), 0.0);
  std::vector<Eigen::Vector3d> vsum(g.cell_count(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < np; ++i) {
    const std::size_t* c = map_.stencil_cells(i);
    const double* w = map_.stencil_weights(i);
    for (int s = 0; s < map_.stencil_size(i); ++s) {
      const double wb = resistance ? w[s] * beta_p_[i] / (eps_at_p[i] * eps_at_p[i]) : w[s] * beta_p_[i];
      beta[c[s]] += wb;
      vsum[c[s]] += wb * p.velocity_m_s[i];
    }
    if (wall_at_particles && wall_aw_p_[i] > 0.0 && map_.stencil_size(i) > 0) {
      // Carman / Mehta & Hawley wall surface seen by the particle's kernel
      // (CouplingOptions::wall_drag_at); towards the wall at rest.
      // wall_drag_voidage "slab" (coupling.hpp): e and M at the cross-section
      // slab voidage, the particle's volume share V_p / (1 - eps_p) kept, the
      // slip the interstitial speed at e.
      const double e_p = eps_at_p[i];
      const double e = wall_at_slab ? wall_eps_p_[i] : e_p;
      const double dp = 2.0 * p.radius_m[i] / opt_.coarse_grain_ratio;
      const double slip = (u_at_p_[i] - p.velocity_m_s[i]).norm() * (wall_at_slab ? e_p / e : 1.0);
      const double extra = CarmanWallResistance(e, e_p, wall_aw_p_[i], dp, dem::SphereVolume_m3(p.radius_m[i]),
                                                so.viscosity_pa_s, so.density_kg_m3, slip);
      for (int s = 0; s < map_.stencil_size(i); ++s)
        beta[c[s]] += resistance ? w[s] * extra / (e * e) : w[s] * extra;
    }
  }
  const auto& kappa = g.cell_open_fraction();
  const double vc = g.cell_volume_m3();
  std::vector<Eigen::Vector3d> vp(g.cell_count(), Eigen::Vector3d::Zero());
  for (std::size_t c = 0; c < beta.size(); ++c) {
    if (beta[c] > 0.0) {
      vp[c] = vsum[c] / beta[c];
      beta[c] /= kappa[c] * vc;
      if (resistance) beta[c] *= eps[c] * eps[c];
    }
  }
  if (opt_.wall_drag && !wall_at_particles) AddWallDrag(eps, beta);
  if (so.IsDispersedTurbulence() && np > 0) {
    // The dispersed k-epsilon model's particle relaxation time needs the
    // particles' material density: their mass over their volume.
    double mass = 0.0, volume = 0.0;
    for (std::size_t i = 0; i < np; ++i) {
      mass += p.mass_kg[i];
      volume += dem::SphereVolume_m3(p.radius_m[i]);
    }
    if (volume > 0.0) solver_.set_dispersed_phase_density(mass / volume);
  }
  solver_.set_particle_drag(std::move(beta), std::move(vp));
}

// Per particle: the gas velocity at the particle into u_at_p_ and the drag
// coefficient into beta_p_ (resistance form: interstitial velocity, and the
// fluid fraction at the particle into eps_at_p).
void CfdDemCoupling::EvaluateParticleDrag(const std::vector<Eigen::Vector3d>& u_cell, const std::vector<double>& eps,
                                          std::vector<double>& eps_at_p) {
  const auto& p = dem_->particles();
  const std::size_t np = p.size();
  const SolverOptions& so = solver_.options();
  beta_p_.resize(np);
  u_at_p_.resize(np);
  const bool resistance = resistance_drag_;
  bool bad = false;
  std::size_t bad_i = 0;
  std::string why;  // the drag law's own message, when it refused the particle's input
  const double cg = opt_.coarse_grain_ratio, cg3 = cg * cg * cg;
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    DragInput in;
    in.fluid_fraction = centred_voidage_ ? eps_p_[i]
                                         : std::clamp(map_.Interpolate(i, eps), opt_.mapping.min_fluid_fraction, 1.0);
    u_at_p_[i] = map_.Interpolate(i, u_cell);
    if (resistance) u_at_p_[i] /= in.fluid_fraction;  // superficial -> interstitial at the particle
    eps_at_p[i] = in.fluid_fraction;
    in.diameter_m = 2.0 * p.radius_m[i] / cg;
    in.fluid_density_kg_m3 = so.density_kg_m3;
    in.fluid_viscosity_pa_s = so.viscosity_pa_s;
    in.slip_speed_m_s = (u_at_p_[i] - p.velocity_m_s[i]).norm();
    // An exception may not leave an OpenMP region (std::terminate): a law
    // that refuses its input (a NaN or infinite slip after a diverging gas
    // step, say) is caught here, the particle with the lowest index kept,
    // and thrown after the loop.
    double b = 0.0;
    std::string refused;
    if (map_.stencil_size(i) != 0) {
      try {
        b = cg3 * law_->CoefficientPerParticle(in);
      } catch (const std::exception& e) {
        refused = e.what();
        b = std::numeric_limits<double>::quiet_NaN();
      }
    }
    if (!std::isfinite(b)) {
#pragma omp critical
      {
        if (!bad || i < bad_i) {
          bad_i = i;
          why = refused;
        }
        bad = true;
      }
    }
    beta_p_[i] = b;
  }
  if (bad)
    throw std::runtime_error("coupling: drag coefficient of particle " + std::to_string(bad_i) + " is not finite" +
                             (why.empty() ? std::string() : " (" + why + ")"));
}

double CarmanWallResistance(double e, double eps_p, double a_w, double d, double v_p, double mu, double rho,
                            double slip) {
  const double solid = 1.0 - e;
  const double m = 1.0 + a_w * d / (6.0 * solid);
  const double per_volume =
      150.0 * mu * solid * solid * (m * m - 1.0) / (e * d * d) + 1.75 * rho * solid * (m - 1.0) * slip / d;
  return per_volume * v_p / (1.0 - eps_p);
}

// Carman / Mehta & Hawley wall surface (CouplingOptions::wall_drag) added to
// the cell drag coefficients beta.
void CfdDemCoupling::AddWallDrag(const std::vector<double>& eps, std::vector<double>& beta) const {
  const auto& p = dem_->particles();
  const std::size_t np = p.size();
  const Grid& g = solver_.grid();
  const SolverOptions& so = solver_.options();
  const auto& kappa = g.cell_open_fraction();
  const double vc = g.cell_volume_m3();
  const double cg = opt_.coarse_grain_ratio;
  const std::vector<Eigen::Vector3d> us = solver_.CellSuperficialVelocity();
  const double mu = so.viscosity_pa_s, rho = so.density_kg_m3;
  // Sauter-type mean diameter of the particles (volume / surface; one size: d), at the original size.
  double v3 = 0.0, v2 = 0.0;
  for (std::size_t i = 0; i < np; ++i) {
    v3 += p.radius_m[i] * p.radius_m[i] * p.radius_m[i];
    v2 += p.radius_m[i] * p.radius_m[i];
  }
  const double d = v2 > 0.0 ? 2.0 * v3 / v2 / cg : 0.0;
  for (std::size_t c = 0; c < beta.size() && d > 0.0; ++c) {
    if (wall_area_m2_[c] <= 0.0 || !(beta[c] > 0.0)) continue;
    const double e = eps[c], solid = 1.0 - e;
    if (!(solid > 0.0)) continue;
    const double a_w = wall_area_m2_[c] / (kappa[c] * vc);
    const double m = 1.0 + a_w * d / (6.0 * solid);
    const double speed = us[c].norm() / e;
    beta[c] += 150.0 * mu * solid * solid * (m * m - 1.0) / (e * d * d) + 1.75 * rho * solid * (m - 1.0) * speed / d;
  }
}

void CfdDemCoupling::ComputeParticleForces() {
  const auto t0 = Clock::now();
  auto& p = dem_->particles();
  const std::size_t np = p.size();
  const bool resistance = resistance_drag_;
  const std::vector<Eigen::Vector3d> u_cell = resistance ? solver_.CellSuperficialVelocity() : solver_.CellVelocity();
  std::vector<Eigen::Vector3d> grad;
  if (opt_.pressure_gradient_force) grad = solver_.CellPressureGradient();
  drag_f_.resize(np);
  press_f_.resize(np);
  u_at_p_.resize(np);
  if (beta_p_.size() != np) throw std::logic_error("coupling: ComputeParticleForces before MapParticles");
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    u_at_p_[i] = map_.Interpolate(i, u_cell);
    if (resistance)
      u_at_p_[i] /= centred_voidage_
                        ? eps_p_[i]
                        : std::clamp(map_.Interpolate(i, map_.fluid_fraction()), opt_.mapping.min_fluid_fraction, 1.0);
    drag_f_[i] = beta_p_[i] * (u_at_p_[i] - p.velocity_m_s[i]);
    press_f_[i] = opt_.pressure_gradient_force ? Eigen::Vector3d(-dem::SphereVolume_m3(p.radius_m[i]) *
                                                                 map_.Interpolate(i, grad))
                                               : Eigen::Vector3d::Zero();
    p.external_force_n[i] = drag_f_[i] + press_f_[i];
  }
  timings_.drag_s += seconds_since(t0);
}

StepReport CfdDemCoupling::Step() {
  // Reordered before the mapping, so that every per-particle array of this
  // step (stencils, beta_p, forces) is in the new order.
  if (opt_.sort_every_steps > 0 && steps_ % opt_.sort_every_steps == 0) {
    const auto t0 = Clock::now();
    dem_->SortSpatially();
    timings_.dem_s += seconds_since(t0);
  }
  MapParticles();
  const double dt = fluid_time_step_s();
  // Convective limit: Courant number (|u|+|v|+|w|) dt / dx must stay <= 1.
  const double limit = solver_.StableTimeStep() / solver_.options().cfl;
  if (dt > limit)
    throw std::runtime_error("coupling: fluid step " + fmt(dt) + " s = " + std::to_string(opt_.coupling_interval) +
                             " x DEM step exceeds the convective limit " + fmt(limit) +
                             " s (Courant number > 1); lower coupling_interval or the DEM step");
  auto t0 = Clock::now();
  const StepReport rep = solver_.Step(dt);
  timings_.gas_solve_s += seconds_since(t0);
  timings_.gas_predictor_s += rep.predictor_s;
  timings_.gas_matrix_s += rep.matrix_s;
  timings_.gas_pressure_solve_s += rep.pressure_solve_s;
  timings_.gas_projection_s += rep.projection_s;
  ++timings_.fluid_steps;
  ComputeParticleForces();
  t0 = Clock::now();
  dem_->Run(opt_.coupling_interval);
  timings_.dem_s += seconds_since(t0);
  ++steps_;
  if (steps_ % opt_.probe_every == 0) RecordProbes();
  return rep;
}

SteadyReport CfdDemCoupling::SolveGasWithParticlesFixed(double tolerance, int max_steps) {
  if (!(tolerance > 0.0)) throw std::invalid_argument("coupling: steady tolerance = " + fmt(tolerance) + "; must be > 0");
  MapParticles();
  double dt = solver_.StableTimeStep();
  SteadyReport out;
  for (int n = 0; n < max_steps; ++n) {
    // Fixed dt (and factorised matrix) unless the convective limit moved a lot.
    const double lim = solver_.StableTimeStep();
    if (lim < dt || lim > 1.5 * dt) dt = lim;
    if (n > 0) {
      out.last = StepGasWithParticlesFixed(dt);
    } else {  // MapParticles evaluated the drag coefficients
      const auto t0 = Clock::now();
      out.last = solver_.Step(dt);
      timings_.gas_solve_s += seconds_since(t0);
      ++timings_.fluid_steps;
    }
    out.steps = n + 1;
    out.time_s = solver_.time_s();
    if (out.last.max_velocity_change_m_s <= tolerance * out.last.max_speed_m_s) {
      out.converged = true;
      break;
    }
  }
  ComputeParticleForces();
  RecordProbes();
  return out;
}

StepReport CfdDemCoupling::StepGasWithParticlesFixed(double dt) {
  auto t0 = Clock::now();
  EvaluateDragCoefficients();
  timings_.drag_s += seconds_since(t0);
  t0 = Clock::now();
  const StepReport rep = solver_.Step(dt);
  timings_.gas_solve_s += seconds_since(t0);
  ++timings_.fluid_steps;
  return rep;
}

double CfdDemCoupling::FrictionalPressureDrop(double z_low, double z_high) const {
  const SolverOptions& so = solver_.options();
  return solver_.PressureDrop(z_low, z_high) + so.density_kg_m3 * so.gravity_m_s2.z() * (z_high - z_low);
}

void CfdDemCoupling::RecordProbes() {
  ProbeSample s;
  s.time_s = solver_.time_s();
  s.inlet_velocity_m_s = solver_.inlet_velocity();
  for (double z : opt_.probe_heights_m) s.section_pressure_pa.push_back(solver_.SectionAveragePressure(z));
  if (!std::isnan(opt_.drop_low_m)) s.pressure_drop_pa = solver_.PressureDrop(opt_.drop_low_m, opt_.drop_high_m);
  samples_.push_back(std::move(s));
}

void CfdDemCoupling::WriteProbesCsv(const std::string& path) const {
  std::ofstream f(path);
  if (!f) throw std::runtime_error(path + ": cannot open for writing");
  f.precision(10);
  f << "# demcal CFD-DEM probes: drag law " << opt_.drag_law << ", mapping " << ToString(opt_.mapping.method)
    << ", fluid step = " << opt_.coupling_interval << " x DEM step, turbulence model " << turbulence_model() << "\n";
  f << "# section pressures include the gas hydrostatic head; pressure_drop_pa = p(" << opt_.drop_low_m << " m) - p("
    << opt_.drop_high_m << " m)\n";
  f << "time_s,inlet_velocity_m_s";
  for (double z : opt_.probe_heights_m) f << ",p_at_" << z << "m_pa";
  f << ",pressure_drop_pa\n";
  for (const ProbeSample& s : samples_) {
    f << s.time_s << "," << s.inlet_velocity_m_s;
    for (double v : s.section_pressure_pa) f << "," << v;
    f << ",";
    if (!std::isnan(s.pressure_drop_pa)) f << s.pressure_drop_pa;
    f << "\n";
  }
}

namespace {
std::string signature(const CouplingOptions& o) {
  return "drag=" + o.drag_law + ";interval=" + std::to_string(o.coupling_interval) +
         ";mapping=" + std::string(ToString(o.mapping.method)) + ";min_eps=" + fmt(o.mapping.min_fluid_fraction) +
         ";sigma=" + fmt(o.mapping.gaussian_sigma_m);
}
}  // namespace

void CfdDemCoupling::WriteCheckpoint(const std::string& prefix) const {
  dem::WriteCheckpoint(*dem_, prefix + ".dem.h5");
  // Temporary name, closed, then fsync + rename (dem::CommitFile): never torn.
  const std::string path = prefix + ".gas.h5";
  const std::string tmp = dem::TemporaryPathFor(path);
  {
    h5::Handle fapl(dem::h5::ChecksummedFileAccess(), H5Pclose);
    h5::Check(fapl, "checksummed file access for " + tmp);
    h5::Handle file(H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
    h5::Check(file, "create " + tmp);
    const FlowState s = solver_.State();
    const hsize_t nc = s.pressure_pa.size();
    for (int a = 0; a < 3; ++a)
      h5::WriteDoubles(file, std::string("velocity_") + "xyz"[a], s.velocity_m_s[a].data(), {s.velocity_m_s[a].size()});
    h5::WriteDoubles(file, "pressure_pa", s.pressure_pa.data(), {nc});
    h5::WriteDoubles(file, "fluid_fraction", s.fluid_fraction.data(), {nc});
    h5::WriteDoubles(file, "fluid_fraction_old", s.fluid_fraction_old.data(), {nc});
    h5::WriteDoubles(file, "beta_n_s_m4", s.beta_n_s_m4.data(), {nc});
    h5::WriteDoubles(file, "particle_velocity_m_s", s.particle_velocity_m_s.empty() ? nullptr : s.particle_velocity_m_s[0].data(),
                     {nc, 3});
    const double scalars[4] = {s.time_s, s.inlet_velocity_m_s, s.fluid_fraction_changed ? 1.0 : 0.0,
                               static_cast<double>(steps_)};
    h5::WriteDoubles(file, "scalars", scalars, {4});
    h5::WriteDoubles(file, "particle_beta_n_s_m", beta_p_.data(), {beta_p_.size()});
    h5::WriteString(file, "signature", signature(opt_));
    h5::WriteString(file, "turbulence_model", std::string(turbulence_model()));
    if (!s.turbulent_kinetic_energy_m2_s2.empty()) {
      h5::WriteDoubles(file, "turbulent_kinetic_energy_m2_s2", s.turbulent_kinetic_energy_m2_s2.data(), {nc});
      h5::WriteDoubles(file, "dissipation_rate_m2_s3", s.dissipation_rate_m2_s3.data(), {nc});
    }
  }
  dem::CommitFile(tmp, path);
}

namespace {
// A gas state read from a file holds finite numbers, fluid fractions in
// [0, 1] and non-negative drag coefficients, as every state the solver
// writes does; anything else is a damaged file (a NaN there would surface
// steps later as a diverging drag, fuzz_gas_checkpoint).
void RequirePlausibleGasState(const FlowState& s, const std::string& path) {
  constexpr double kMax = std::numeric_limits<double>::max();
  auto check = [&](const std::string& name, const std::vector<double>& v, double lo, double hi, const char* rule) {
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!(v[k] >= lo && v[k] <= hi))  // false for NaN too
        throw std::runtime_error(path + ": dataset '" + name + "' value " + std::to_string(k) + " = " + fmt(v[k]) + "; " + rule);
  };
  for (int a = 0; a < 3; ++a) check(std::string("velocity_") + "xyz"[a], s.velocity_m_s[a], -kMax, kMax, "must be finite");
  check("pressure_pa", s.pressure_pa, -kMax, kMax, "must be finite");
  check("fluid_fraction", s.fluid_fraction, 0.0, 1.0, "must lie in [0, 1]");
  check("fluid_fraction_old", s.fluid_fraction_old, 0.0, 1.0, "must lie in [0, 1]");
  check("beta_n_s_m4", s.beta_n_s_m4, 0.0, kMax, "must be finite and >= 0");
  check("turbulent_kinetic_energy_m2_s2", s.turbulent_kinetic_energy_m2_s2, 0.0, kMax, "must be finite and >= 0");
  check("dissipation_rate_m2_s3", s.dissipation_rate_m2_s3, 0.0, kMax, "must be finite and >= 0");
  for (std::size_t c = 0; c < s.particle_velocity_m_s.size(); ++c)
    if (!s.particle_velocity_m_s[c].allFinite())
      throw std::runtime_error(path + ": dataset 'particle_velocity_m_s' row " + std::to_string(c) + "; must be finite");
  if (!std::isfinite(s.time_s) || !std::isfinite(s.inlet_velocity_m_s))
    throw std::runtime_error(path + ": 'scalars' time or inlet velocity is not finite");
}
}  // namespace

void CfdDemCoupling::ReadCheckpoint(const std::string& prefix) {
  const std::string path = prefix + ".gas.h5";
  if (const std::string problem = dem::h5::CheckpointFormatProblem(path); !problem.empty())
    throw std::runtime_error(path + ": coupled checkpoint: " + problem);
  h5::Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (file < 0) throw std::runtime_error(path + ": cannot open coupled checkpoint");
  const std::string sig = h5::ReadString(file, "signature", path);
  if (sig != signature(opt_))
    throw std::invalid_argument(path + ": checkpoint written with '" + sig + "'; this coupling is '" + signature(opt_) + "'");
  FlowState s;
  for (int a = 0; a < 3; ++a) s.velocity_m_s[a] = h5::ReadDoubles(file, std::string("velocity_") + "xyz"[a], path);
  s.pressure_pa = h5::ReadDoubles(file, "pressure_pa", path);
  s.fluid_fraction = h5::ReadDoubles(file, "fluid_fraction", path);
  s.fluid_fraction_old = h5::ReadDoubles(file, "fluid_fraction_old", path);
  s.beta_n_s_m4 = h5::ReadDoubles(file, "beta_n_s_m4", path);
  const std::vector<double> vp = h5::ReadDoubles(file, "particle_velocity_m_s", path);
  s.particle_velocity_m_s.resize(vp.size() / 3);
  for (std::size_t c = 0; c < s.particle_velocity_m_s.size(); ++c)
    s.particle_velocity_m_s[c] = Eigen::Vector3d(vp[3 * c], vp[3 * c + 1], vp[3 * c + 2]);
  const std::vector<double> sc = h5::ReadDoubles(file, "scalars", path);
  if (sc.size() != 4) throw std::runtime_error(path + ": 'scalars' has " + std::to_string(sc.size()) + " values; want 4");
  s.time_s = sc[0];
  s.inlet_velocity_m_s = sc[1];
  s.fluid_fraction_changed = sc[2] != 0.0;
  // Checkpoints written before the k-epsilon model have no model name: laminar.
  const std::string turb =
      H5Lexists(file, "turbulence_model", H5P_DEFAULT) > 0 ? h5::ReadString(file, "turbulence_model", path) : "laminar";
  if (turb != turbulence_model())
    throw std::invalid_argument(path + ": checkpoint written with turbulence model '" + turb + "'; this coupling uses '" +
                                std::string(turbulence_model()) + "'");
  if (solver_.options().IsKEpsilon()) {
    s.turbulent_kinetic_energy_m2_s2 = h5::ReadDoubles(file, "turbulent_kinetic_energy_m2_s2", path);
    s.dissipation_rate_m2_s3 = h5::ReadDoubles(file, "dissipation_rate_m2_s3", path);
  }
  if (!(sc[3] >= 0 && sc[3] <= 9007199254740992.0 && sc[3] == std::floor(sc[3])))
    throw std::runtime_error(path + ": 'scalars' step count " + std::to_string(sc[3]) + " is not a step count");
  RequirePlausibleGasState(s, path);
  solver_.Restore(s);
  steps_ = static_cast<long>(sc[3]);
  fluid_fraction_initialized_ = true;
  beta_p_ = h5::ReadDoubles(file, "particle_beta_n_s_m", path);
  dem::ReadCheckpoint(*dem_, prefix + ".dem.h5");
  if (beta_p_.size() != dem_->particles().size())
    throw std::runtime_error(path + ": " + std::to_string(beta_p_.size()) + " particle drag coefficients; the DEM has " +
                             std::to_string(dem_->particles().size()) + " particles");
  map_.Build(dem_->particles());
}

std::unique_ptr<dem::RevolutionWall> MakeRevolutionWall(int material, const RevolutionProfile& profile,
                                                        std::string name) {
  return std::make_unique<dem::RevolutionWall>(material, profile.z_points_m(), profile.r_points_m(), std::move(name));
}

}  // namespace demcal::cfd
