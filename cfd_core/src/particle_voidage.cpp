// Particle-centred voidage of a fixed length. See particle_voidage.hpp.
#include "demcal/cfd/particle_voidage.hpp"
#include "demcal/cfd/laguerre_cells.hpp"
#include "format_number.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "demcal/dem/types.hpp"

namespace demcal::cfd {
namespace {

using internal::fmt;

// 1-D biweight of half-width L: density and cumulative distribution.
inline double Biweight(double s, double L) {
  const double u = s / L;
  if (!(std::abs(u) < 1.0)) return 0.0;
  const double a = 1.0 - u * u;
  return 15.0 / (16.0 * L) * a * a;
}
inline double BiweightCdf(double s, double L) {
  const double u = std::clamp(s / L, -1.0, 1.0), u2 = u * u;
  return 0.5 + 15.0 / 16.0 * u * (1.0 - u2 * (2.0 / 3.0 - u2 / 5.0));
}

// 8-point Gauss-Legendre on [-1, 1] (nodes and weights to 16 digits).
constexpr std::array<double, 8> kGaussX{-0.9602898564975363, -0.7966664774136267, -0.5255324099163290,
                                        -0.1834346424956498, 0.1834346424956498,  0.5255324099163290,
                                        0.7966664774136267,  0.9602898564975363};
constexpr std::array<double, 8> kGaussW{0.1012285362903763, 0.2223810344533745, 0.3137066458778873,
                                        0.3626837833783620, 0.3626837833783620, 0.3137066458778873,
                                        0.2223810344533745, 0.1012285362903763};

// cos and sin of the Gauss nodes' offsets h x_g / 2 within a piece of width h.
struct NodeAngles {
  std::array<double, 8> cos, sin;
  explicit NodeAngles(double h) {
    for (std::size_t g = 0; g < kGaussX.size(); ++g) {
      cos[g] = std::cos(0.5 * h * kGaussX[g]);
      sin[g] = std::sin(0.5 * h * kGaussX[g]);
    }
  }
};

// Kernel mass of K_L(X - x) K_L(Y - y) over the disc X^2 + Y^2 < R^2: the
// chord integral in Y is exact (the cumulative distribution), the X integral
// runs in theta, X = R sin(theta), which keeps the chord R cos(theta) smooth
// at the disc's edge.
double DiscFraction(double x, double y, double R, double L) {
  if (std::hypot(x, y) + std::sqrt(2.0) * L <= R) return 1.0;
  const double a = std::max(x - L, -R), b = std::min(x + L, R);
  if (!(b > a)) return 0.0;
  const double ta = std::asin(std::clamp(a / R, -1.0, 1.0)), tb = std::asin(std::clamp(b / R, -1.0, 1.0));
  double sum = 0.0;
  constexpr int kPieces = 16;
  const double h = (tb - ta) / kPieces;
  const NodeAngles nodes(h);
  for (int k = 0; k < kPieces; ++k) {
    const double c = ta + (k + 0.5) * h, cc = std::cos(c), sc = std::sin(c);
    for (std::size_t g = 0; g < kGaussX.size(); ++g) {
      // t = c + h x_g / 2 by the angle-addition formulas (16 + 8 sines and
      // cosines per call instead of 2 x 128; the same to round-off)
      const double X = R * (sc * nodes.cos[g] + cc * nodes.sin[g]), half = R * (cc * nodes.cos[g] - sc * nodes.sin[g]);
      sum += 0.5 * h * kGaussW[g] * half * Biweight(X - x, L) * (BiweightCdf(half - y, L) - BiweightCdf(-half - y, L));
    }
  }
  return std::clamp(sum, 0.0, 1.0);
}

// Cell list of bin size L over the particles' bounding box (counting sort).
struct CellList {
  Eigen::Vector3d lo;
  double bin = 0.0;
  int n[3] = {1, 1, 1};
  std::vector<int> start, items;
  std::vector<dem::Vec3> position;  // position[t] = x[items[t]]: the bins' particles contiguous
  int BinOf(double v, int d) const {
    return std::clamp(static_cast<int>(std::floor((v - lo[d]) / bin)), 0, n[d] - 1);
  }
  std::size_t Index(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + static_cast<std::size_t>(n[0]) * (j + static_cast<std::size_t>(n[1]) * k);
  }
};

CellList BuildCellList(const std::vector<dem::Vec3>& x, double bin) {
  CellList cl;
  cl.bin = bin;
  Eigen::Vector3d lo = x.front(), hi = x.front();
  for (const auto& p : x) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  cl.lo = lo;
  for (int d = 0; d < 3; ++d) cl.n[d] = std::max(1, static_cast<int>(std::floor((hi[d] - lo[d]) / bin)) + 1);
  const std::size_t nb = static_cast<std::size_t>(cl.n[0]) * cl.n[1] * cl.n[2];
  std::vector<std::size_t> key(x.size());
  cl.start.assign(nb + 1, 0);
  for (std::size_t i = 0; i < x.size(); ++i) {
    key[i] = cl.Index(cl.BinOf(x[i].x(), 0), cl.BinOf(x[i].y(), 1), cl.BinOf(x[i].z(), 2));
    ++cl.start[key[i] + 1];
  }
  for (std::size_t b = 0; b < nb; ++b) cl.start[b + 1] += cl.start[b];
  cl.items.resize(x.size());
  std::vector<int> fill(cl.start.begin(), cl.start.end() - 1);
  for (std::size_t i = 0; i < x.size(); ++i) cl.items[fill[key[i]]++] = static_cast<int>(i);
  cl.position.resize(x.size());
  for (std::size_t t = 0; t < x.size(); ++t) cl.position[t] = x[static_cast<std::size_t>(cl.items[t])];
  return cl;
}

// Bins per kernel half-width L. With bins of L / m the bins that overlap the
// support [x - L, x + L] cover about (2 + 1/m) L per axis: 27 L^3 scanned for
// m = 1, 15.6 L^3 for m = 2 (the support is 8 L^3), so m = 2 tests 42 % fewer
// candidates. Every q with |x_q - x_p| < L on each axis is in the scanned
// bins, so the sum is the same up to its order.
constexpr int kBinsPerKernelLength = 2;

// sum_q term(q, u, a) over the neighbours q of p (p included) inside the
// product biweight's support, u_d = (x_q - x_p)_d / L and a_d = 1 - u_d^2 > 0,
// times the biweight's constant (15 / 16 L)^3; an early exit per axis.
template <class Term>
double KernelLoop(const CellList& cl, const dem::Vec3& xp, double L, Term&& term) {
  int b0[3], b1[3];
  for (int d = 0; d < 3; ++d) {
    b0[d] = cl.BinOf(xp[d] - L, d);
    b1[d] = cl.BinOf(xp[d] + L, d);
  }
  const double inv_l = 1.0 / L, c = 15.0 / (16.0 * L);
  double s = 0.0;
  for (int k = b0[2]; k <= b1[2]; ++k)
    for (int j = b0[1]; j <= b1[1]; ++j)
      for (int i = b0[0]; i <= b1[0]; ++i) {
        const std::size_t bin = cl.Index(i, j, k);
        for (int t = cl.start[bin]; t < cl.start[bin + 1]; ++t) {
          const dem::Vec3& xq = cl.position[t];
          const double ux = (xq.x() - xp.x()) * inv_l, ax = 1.0 - ux * ux;
          if (!(ax > 0.0)) continue;
          const double uy = (xq.y() - xp.y()) * inv_l, ay = 1.0 - uy * uy;
          if (!(ay > 0.0)) continue;
          const double uz = (xq.z() - xp.z()) * inv_l, az = 1.0 - uz * uz;
          if (!(az > 0.0)) continue;
          s += term(static_cast<std::size_t>(cl.items[t]), ux, uy, uz, ax, ay, az);
        }
      }
  return s * (c * c * c);
}

// sum_q f(q) K_L(x_q - x_p) over the neighbours q of p (p included): the
// product of the three 1-D biweights, (15 / 16 L)^3 prod (1 - u^2)^2.
template <class F>
double KernelSum(const CellList& cl, const std::vector<dem::Vec3>& x, std::size_t p, double L, F&& f) {
  return KernelLoop(cl, x[p], L, [&](std::size_t q, double, double, double, double ax, double ay, double az) {
    const double a = ax * ay * az;
    return f(q) * (a * a);
  });
}

// sum_q V_q <K_L>_ball(q) over the neighbours q of p (p included): the
// kernel's mean over q's sphere of radius r_q to second order,
// K + (r_q^2 / 10) Lap K, with Lap K = (15 / 16 L)^3 / L^2 sum_a (12 u_a^2 - 4)
// prod_{b != a} (1 - u_b^2)^2 for the product biweight (u = s / L) inside its
// support (ParticleVoidageOptions::spread_volume). *z_top_m gets the
// highest sphere top x_q.z + r_q among them, as the point sum's caller takes it.
double KernelBallSum(const CellList& cl, const std::vector<dem::Vec3>& x, const std::vector<double>& vol,
                     const std::vector<double>& radius, std::size_t p, double L, double* z_top_m) {
  const double inv_l = 1.0 / L;
  return KernelLoop(cl, x[p], L, [&](std::size_t q, double ux, double uy, double uz, double ax, double ay, double az) {
    *z_top_m = std::max(*z_top_m, x[q].z() + radius[q]);
    const double ax2 = ax * ax, ay2 = ay * ay, az2 = az * az;
    const double lap = (12.0 * ux * ux - 4.0) * ay2 * az2 + (12.0 * uy * uy - 4.0) * ax2 * az2 +
                       (12.0 * uz * uz - 4.0) * ax2 * ay2;
    const double rl = radius[q] * inv_l;
    return vol[q] * (ax2 * ay2 * az2 + 0.1 * rl * rl * lap);
  });
}

}  // namespace

LaguerreDomain LaguerreVesselDomain(const dem::ParticleArrays& p, const RevolutionProfile& vessel, double floor_m,
                                    double top_m) {
  if (!std::isfinite(floor_m))
    throw std::invalid_argument("Laguerre vessel domain: floor_m = " + fmt(floor_m) + "; must be finite");
  double top = top_m;
  if (std::isnan(top)) {
    // The plane through the highest centre (nudged up by 1e-9 of its
    // diameter, so that every centre lies inside): header.
    top = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < p.size(); ++i) top = std::max(top, p.position_m[i].z() + 2e-9 * p.radius_m[i]);
  }
  if (!(top > floor_m))
    throw std::invalid_argument("Laguerre vessel domain: top " + fmt(top) + " m is not above the floor " + fmt(floor_m) +
                                " m");
  // The vessel must be a straight cylinder over [floor, top] (the fixed bed's).
  const double R = vessel.RadiusAt(floor_m);
  std::vector<double> zs = vessel.VerticesBetween(floor_m, top);
  zs.push_back(top);
  for (double z : zs)
    if (!(std::abs(vessel.RadiusAt(z) - R) <= 1e-12 * R))
      throw std::invalid_argument("Laguerre vessel domain: the vessel's radius changes between the floor and the top (" +
                                  fmt(R) + " m at z " + fmt(floor_m) + ", " + fmt(vessel.RadiusAt(z)) + " m at z " +
                                  fmt(z) + "); the cells need a straight cylinder");
  LaguerreDomain d;
  d.lo = Eigen::Vector3d(-R, -R, floor_m);
  d.hi = Eigen::Vector3d(R, R, top);
  d.cylinder_radius_m = R;
  return d;
}

bool ParticleVoidageOptions::IsValid(std::string* error) const {
  auto bad = [error](const std::string& m) {
    if (error) *error = "particle voidage options: " + m;
    return false;
  };
  if (!(kernel_length_m > 0.0) || !std::isfinite(kernel_length_m))
    return bad("kernel_length_m = " + fmt(kernel_length_m) + "; must be finite and > 0");
  if (std::isinf(floor_m)) return bad("floor_m = " + fmt(floor_m) + "; must be finite (a plane z) or NaN (none)");
  if (shepard_steps < 0 || shepard_steps > 8)
    return bad("shepard_steps = " + std::to_string(shepard_steps) + "; must be in 0..8");
  if (!(min_fluid_fraction > 0.0 && min_fluid_fraction < 1.0))
    return bad("min_fluid_fraction = " + fmt(min_fluid_fraction) + "; must be in (0, 1)");
  if (std::isinf(top_m)) return bad("top_m = " + fmt(top_m) + "; must be finite (a plane z) or NaN (the highest sphere top)");
  if (laguerre_volume) {
    if (std::isnan(floor_m)) return bad("laguerre_volume: the cells need a floor plane: floor_m must be finite");
    if (spread_volume) return bad("laguerre_volume and spread_volume exclude each other (one volume rule)");
    if (shepard_steps != 0 || cut_at_packing_top)
      return bad("laguerre_volume: the cells bound the estimate; shepard_steps must be 0 and cut_at_packing_top off");
  }
  if (!(axial_length_m >= 0.0) || !std::isfinite(axial_length_m))
    return bad("axial_length_m = " + fmt(axial_length_m) + "; must be finite and >= 0 (0: kernel_length_m)");
  if (axial_length_m > 0.0 && !laguerre_volume)
    return bad("axial_length_m is the Laguerre estimate's axial half-width: needs laguerre_volume");
  if (!(ends_apart_m >= 0.0) || !std::isfinite(ends_apart_m))
    return bad("ends_apart_m = " + fmt(ends_apart_m) + "; must be finite and >= 0 (0: off)");
  if (ends_apart_m > 0.0 && !laguerre_volume)
    return bad("ends_apart_m keeps the Laguerre estimate's end layers apart: needs laguerre_volume");
  if (laguerre_top != "centre" && laguerre_top != "own" && laguerre_top != "own-centre" && laguerre_top != "local")
    return bad("laguerre_top = \"" + laguerre_top + "\"; must be centre or own (or own-centre or local: Session 17's exploration values)");
  if (laguerre_top != "centre" && !laguerre_volume)
    return bad("laguerre_top = \"" + laguerre_top + "\" bounds the Laguerre cells' top: needs laguerre_volume");
  if (laguerre_top != "centre" && !std::isnan(top_m))
    return bad("laguerre_top = \"" + laguerre_top + "\" sets the tessellation's top itself: top_m must be NaN");
  if (!(ends_slab_m >= 0.0) || !std::isfinite(ends_slab_m))
    return bad("ends_slab_m = " + fmt(ends_slab_m) + "; must be finite and >= 0 (0: off)");
  if (ends_slab_m > 0.0 && !laguerre_volume)
    return bad("ends_slab_m gives the Laguerre estimate's end layers their slab voidage: needs laguerre_volume");
  if (error) error->clear();
  return true;
}

double KernelDomainFraction(const Eigen::Vector3d& x, double L, const RevolutionProfile& vessel, double floor_m) {
  const double fz = std::isnan(floor_m) ? 1.0 : 1.0 - BiweightCdf(floor_m - x.z(), L);
  if (!(fz > 0.0)) return 0.0;
  return fz * DiscFraction(x.x(), x.y(), vessel.RadiusAt(x.z()), L);
}

double KernelWallSurface_1_m(const Eigen::Vector3d& x, double L, const RevolutionProfile& vessel, double floor_m) {
  (void)floor_m;  // reflected at the floor, the wall's z-integral is 1 (header)
  const double R = vessel.RadiusAt(x.z());
  const double rho = std::hypot(x.x(), x.y());
  if (rho + std::sqrt(2.0) * L <= R || !(R > 0.0)) return 0.0;
  // The arc of the circle inside the kernel's square support lies within
  // +-half of the particle's azimuth (chord up to 2 sqrt(2) L).
  const double theta_p = std::atan2(x.y(), x.x());
  const double half = std::min(std::numbers::pi, 2.0 * std::asin(std::min(1.0, std::sqrt(2.0) * L / R)) + 1e-9);
  constexpr int kPieces = 8;
  const double h = 2.0 * half / kPieces;
  const NodeAngles nodes(h);
  double sum = 0.0;
  for (int k = 0; k < kPieces; ++k) {
    const double c = theta_p - half + (k + 0.5) * h, cc = std::cos(c), sc = std::sin(c);
    for (std::size_t g = 0; g < kGaussX.size(); ++g) {
      const double cos_t = cc * nodes.cos[g] - sc * nodes.sin[g], sin_t = sc * nodes.cos[g] + cc * nodes.sin[g];
      sum += 0.5 * h * kGaussW[g] * R * Biweight(R * cos_t - x.x(), L) * Biweight(R * sin_t - x.y(), L);
    }
  }
  return 2.0 * sum;
}

std::vector<double> LaguerreKernelSolidFraction(const dem::ParticleArrays& p, const std::vector<double>& cells,
                                                double L, bool balanced, int* iterations) {
  const std::size_t np = p.size();
  if (iterations) *iterations = 0;
  if (cells.size() != np)
    throw std::invalid_argument("Laguerre kernel solid fraction: " + std::to_string(cells.size()) +
                                " cell volumes for " + std::to_string(np) + " particles");
  if (!(L > 0.0) || !std::isfinite(L))
    throw std::invalid_argument("Laguerre kernel solid fraction: kernel length " + fmt(L) + "; must be finite and > 0");
  for (std::size_t i = 0; i < np; ++i)
    if (!(cells[i] > 0.0))
      throw std::invalid_argument("Laguerre kernel solid fraction: cell " + std::to_string(i) + " has volume " +
                                  fmt(cells[i]) + " m3; must be > 0");
  std::vector<double> phi(np, 0.0);
  if (np == 0) return phi;
  const CellList cl = BuildCellList(p.position_m, L / kBinsPerKernelLength);
  std::vector<double> vol(np);
  for (std::size_t i = 0; i < np; ++i) vol[i] = dem::SphereVolume_m3(p.radius_m[i]);
  // The neighbours' weights s_q (header): 1 for the plain ratio; balanced,
  // the symmetric Sinkhorn-Knopp scaling s_p sum_q K_pq s_q = V_p, iterated
  // s <- sqrt(s V / (K s)) to a relative residual of 1e-12.
  std::vector<double> s(np, 1.0);
  if (balanced) {
    std::vector<double> ks(np);
    constexpr int kMaxIterations = 5000;
    for (int it = 0;; ++it) {
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
      for (std::size_t i = 0; i < np; ++i) ks[i] = KernelSum(cl, p.position_m, i, L, [&](std::size_t q) { return s[q]; });
      double res = 0.0;
      for (std::size_t i = 0; i < np; ++i) res = std::max(res, std::abs(s[i] * ks[i] / vol[i] - 1.0));
      if (iterations) *iterations = it;
      if (res < 1e-12) break;
      if (it == kMaxIterations)
        throw std::runtime_error("Laguerre kernel solid fraction: the Sinkhorn-Knopp balance did not converge in " +
                                 std::to_string(kMaxIterations) + " iterations (residual " + fmt(res) + ")");
      for (std::size_t i = 0; i < np; ++i) s[i] = std::sqrt(s[i] * vol[i] / ks[i]);
    }
  }
  // phi_p = sum_q K_pq a_q / sum_q K_pq b_q: plain a = V, b = W; balanced
  // a = s, b = s W / V (the scaled weights w_pq = K_pq s_q / V_q on V and W).
  std::vector<double> a(np), b(np);
  for (std::size_t i = 0; i < np; ++i) {
    a[i] = balanced ? s[i] : vol[i];
    b[i] = balanced ? s[i] * cells[i] / vol[i] : cells[i];
  }
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    double num = 0.0, den = 0.0;  // one pass: the two sums share the kernel weights
    KernelLoop(cl, p.position_m[i], L, [&](std::size_t q, double, double, double, double ax, double ay, double az) {
      const double w = ax * ay * az;
      num += a[q] * (w * w);
      den += b[q] * (w * w);
      return 0.0;
    });
    phi[i] = num / den;  // den > 0: p's own cell, K(0) > 0
  }
  return phi;
}

std::vector<double> CrossSectionSlabVoidage(const dem::ParticleArrays& p, const RevolutionProfile& vessel,
                                            double floor_m) {
  const std::size_t np = p.size();
  std::vector<double> eps(np, 0.0);
  if (np == 0) return eps;
  double top = -std::numeric_limits<double>::infinity(), rmax = 0.0;
  for (std::size_t i = 0; i < np; ++i) {
    top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
    rmax = std::max(rmax, p.radius_m[i]);
  }
  // Centres sorted by z: the spheres that reach a slab lie within r_p + rmax of z_p.
  std::vector<std::size_t> order(np);
  for (std::size_t i = 0; i < np; ++i) order[i] = i;
  std::sort(order.begin(), order.end(),
            [&](std::size_t a, std::size_t b) { return p.position_m[a].z() < p.position_m[b].z(); });
  std::vector<double> zs(np);
  for (std::size_t k = 0; k < np; ++k) zs[k] = p.position_m[order[k]].z();
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    const double zc = p.position_m[i].z(), r = p.radius_m[i];
    double z0 = zc - r, z1 = std::min(zc + r, top);
    if (!std::isnan(floor_m)) z0 = std::max(z0, floor_m);
    if (!(z1 > z0)) {
      eps[i] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    double v = 0.0;
    const auto lo = std::lower_bound(zs.begin(), zs.end(), z0 - rmax);
    const auto hi = std::upper_bound(zs.begin(), zs.end(), z1 + rmax);
    for (auto it = lo; it != hi; ++it) {
      const std::size_t q = order[static_cast<std::size_t>(it - zs.begin())];
      const double rq = p.radius_m[q], zq = p.position_m[q].z();
      const double a = std::max(z0, zq - rq) - zq, b = std::min(z1, zq + rq) - zq;
      if (b > a) v += std::numbers::pi * (rq * rq * (b - a) - (b * b * b - a * a * a) / 3.0);
    }
    const double R = vessel.RadiusAt(zc);
    eps[i] = 1.0 - v / (std::numbers::pi * R * R * (z1 - z0));
  }
  for (std::size_t i = 0; i < np; ++i)
    if (std::isnan(eps[i]))
      throw std::invalid_argument("cross-section slab voidage: particle " + std::to_string(i) + " at z = " +
                                  fmt(p.position_m[i].z()) + " m has an empty slab (below the floor " + fmt(floor_m) +
                                  " m)");
  return eps;
}

namespace {

// eps = 1 - phi, clamped to [min_fluid_fraction, 1].
std::vector<double> ClampedVoidage(const std::vector<double>& phi, double min_fluid_fraction) {
  std::vector<double> eps(phi.size());
  for (std::size_t i = 0; i < phi.size(); ++i) eps[i] = std::clamp(1.0 - phi[i], min_fluid_fraction, 1.0);
  return eps;
}

// The Laguerre cells of ParticleVoidageOptions::laguerre_volume, their top
// bounded as laguerre_top says (header).
std::vector<double> LaguerreTopBoundedCells_m3(const dem::ParticleArrays& p, const RevolutionProfile& vessel,
                                               const ParticleVoidageOptions& o, LaguerreCellReport* report = nullptr) {
  const std::size_t np = p.size();
  if (o.laguerre_top == "centre") return LaguerreCellVolumes_m3(p, LaguerreVesselDomain(p, vessel, o.floor_m, o.top_m), report);
  double top = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < np; ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
  LaguerreDomain dom =
      LaguerreVesselDomain(p, vessel, o.floor_m, o.laguerre_top == "own-centre" ? std::nan("") : top);
  dom.surface_top_m.resize(np);
  for (std::size_t i = 0; i < np; ++i) dom.surface_top_m[i] = p.position_m[i].z() + p.radius_m[i];
  if (o.laguerre_top == "local") {
    LaguerreCellReport first;
    LaguerreDomain plain = dom;
    plain.surface_top_m.clear();
    (void)LaguerreCellVolumes_m3(p, plain, &first);
    std::vector<std::size_t> surf;
    for (std::size_t i = 0; i < np; ++i)
      if (first.surface[i]) surf.push_back(i);
    for (std::size_t i : surf) {
      double sum = 0.0, n = 0.0;
      const double d = 2.0 * p.radius_m[i];
      for (std::size_t j : surf) {
        const double dx = p.position_m[j].x() - p.position_m[i].x(), dy = p.position_m[j].y() - p.position_m[i].y();
        if (dx * dx + dy * dy < d * d) sum += p.position_m[j].z() + p.radius_m[j], n += 1.0;
      }
      dom.surface_top_m[i] = std::max(sum / n, p.position_m[i].z() + 1e-3 * d);
    }
  }
  return LaguerreCellVolumes_m3(p, dom, report);
}

// ParticleVoidageOptions::laguerre_volume: phi on the neighbours' Laguerre cells
// (header); LaguerreKernelSolidFraction builds its own cell list.
std::vector<double> LaguerreSolidFraction(const dem::ParticleArrays& p, const RevolutionProfile& vessel,
                                          const ParticleVoidageOptions& o) {
  const std::size_t np = p.size();
  const double L = o.kernel_length_m;
  std::vector<double> phi;
  const std::vector<double> cells = LaguerreTopBoundedCells_m3(p, vessel, o);
  const bool stretch_z = o.axial_length_m > 0.0 && o.axial_length_m != L;
  const double ends = o.ends_slab_m > 0.0 ? o.ends_slab_m : o.ends_apart_m;
  if (stretch_z || ends > 0.0) {
    // K_L(dx) K_L(dy) K_Lz(dz) = (Lz / L) K_L(dx) K_L(dy) K_L(dz') with z'
    // = z L / Lz: the kernel of length L on the stretched centres, up to a
    // constant factor that the ratio and the balance cancel (s scales by
    // its inverse square root). The end groups (ends_apart_m) are moved
    // 4 L (stretched) away from the rest: beyond the kernel's support
    // (|dz| < L), so K_pq = 0 across groups and is unchanged within them.
    dem::ParticleArrays q = p;
    const double stretch = stretch_z ? L / o.axial_length_m : 1.0;
    double top = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < np; ++i) top = std::max(top, p.position_m[i].z() + p.radius_m[i]);
    double zmin = std::numeric_limits<double>::infinity(), zmax = -zmin;
    for (const auto& x : p.position_m) zmin = std::min(zmin, x.z()), zmax = std::max(zmax, x.z());
    const double gap = (zmax - zmin) * stretch + 4.0 * L;
    for (std::size_t i = 0; i < np; ++i) {
      const double z = p.position_m[i].z();
      double zz = z * stretch;
      if (ends > 0.0) {
        if (z < o.floor_m + ends) zz -= gap;
        else if (z > top - ends) zz += gap;
      }
      q.position_m[i].z() = zz;
    }
    phi = LaguerreKernelSolidFraction(q, cells, L, o.laguerre_balanced);
    if (o.ends_slab_m > 0.0) {
      const std::vector<double> slab = CrossSectionSlabVoidage(p, vessel, o.floor_m);
      for (std::size_t i = 0; i < np; ++i) {
        const double z = p.position_m[i].z();
        if (z < o.floor_m + ends || z > top - ends) phi[i] = 1.0 - slab[i];
      }
    }
  } else {
    phi = LaguerreKernelSolidFraction(p, cells, L, o.laguerre_balanced);
  }
  return phi;
}

}  // namespace

std::vector<double> ParticleCentredVoidage(const dem::ParticleArrays& p, const RevolutionProfile& vessel,
                                           const ParticleVoidageOptions& o) {
  std::string err;
  if (!o.IsValid(&err)) throw std::invalid_argument(err);
  const std::size_t np = p.size();
  std::vector<double> phi(np, 0.0);
  if (np == 0) return phi;
  const double L = o.kernel_length_m;
  // Laguerre: no Shepard passes (IsValid), its own cell list.
  if (o.laguerre_volume) return ClampedVoidage(LaguerreSolidFraction(p, vessel, o), o.min_fluid_fraction);
  const CellList cl = BuildCellList(p.position_m, L / kBinsPerKernelLength);
  std::vector<double> vol(np);
  for (std::size_t i = 0; i < np; ++i) vol[i] = dem::SphereVolume_m3(p.radius_m[i]);
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
  for (std::size_t i = 0; i < np; ++i) {
    double n = KernelDomainFraction(p.position_m[i], L, vessel, o.floor_m);
    double z_hi = -std::numeric_limits<double>::infinity();
    // One pass over the neighbours: the point or the ball sum, and the
    // highest sphere top for the packing-top cut.
    const double s = o.spread_volume ? KernelBallSum(cl, p.position_m, vol, p.radius_m, i, L, &z_hi)
                                     : KernelSum(cl, p.position_m, i, L, [&](std::size_t q) {
                                         z_hi = std::max(z_hi, p.position_m[q].z() + p.radius_m[q]);
                                         return vol[q];
                                       });
    if (o.cut_at_packing_top) {
      // The kernel's part above the highest particle top in its support is
      // not counted (free surface as a boundary of the packing).
      const double above = 1.0 - BiweightCdf(z_hi - p.position_m[i].z(), L);
      const double fz_floor = std::isnan(o.floor_m) ? 1.0 : 1.0 - BiweightCdf(o.floor_m - p.position_m[i].z(), L);
      if (fz_floor > 1e-12) n *= std::max(0.0, fz_floor - above) / fz_floor;
    }
    // n > 0 for a particle inside the domain; one outside it keeps its raw sum.
    phi[i] = n > 1e-12 ? s / n : s;
  }
  std::vector<double> next(np);
  for (int step = 0; step < o.shepard_steps; ++step) {
#pragma omp parallel for schedule(static) if (np > dem::kParallelMin)
    for (std::size_t i = 0; i < np; ++i) {
      const double num = KernelSum(cl, p.position_m, i, L, [&](std::size_t q) { return vol[q]; });
      const double den = KernelSum(cl, p.position_m, i, L, [&](std::size_t q) { return vol[q] / phi[q]; });
      next[i] = num / den;
    }
    phi.swap(next);
  }
  return ClampedVoidage(phi, o.min_fluid_fraction);
}

}  // namespace demcal::cfd
