#include "demcal/cfd/grid.hpp"
#include "format_number.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace demcal::cfd {
namespace {

using internal::fmt;

// 5-point Gauss-Legendre on [-1, 1].
constexpr std::array<double, 5> kGaussX = {-0.9061798459386640, -0.5384693101056831, 0.0,
                                           0.5384693101056831, 0.9061798459386640};
constexpr std::array<double, 5> kGaussW = {0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                                           0.4786286704993665, 0.2369268850561891};
// Sub-intervals per cell height: the integrands have kinks where the wall
// crosses a cell corner or edge, so a composite rule is used.
constexpr int kZSubintervals = 8;

// Integrate f(z) over [z0, z1], split at profile vertices and into
// kZSubintervals pieces.
template <class F>
double integrate_z(const RevolutionProfile& p, double z0, double z1, F&& f) {
  std::vector<double> cuts = p.VerticesBetween(z0, z1);
  cuts.insert(cuts.begin(), z0);
  cuts.push_back(z1);
  double sum = 0.0;
  for (std::size_t s = 0; s + 1 < cuts.size(); ++s) {
    const double a = cuts[s], b = cuts[s + 1];
    const double h = (b - a) / kZSubintervals;
    for (int m = 0; m < kZSubintervals; ++m) {
      const double lo = a + m * h;
      for (std::size_t g = 0; g < kGaussX.size(); ++g)
        sum += 0.5 * h * kGaussW[g] * f(lo + 0.5 * h * (kGaussX[g] + 1.0));
    }
  }
  return sum;
}

}  // namespace

// ---- RevolutionProfile ---------------------------------------------------------

RevolutionProfile::RevolutionProfile(std::vector<std::pair<double, double>> z_r) {
  if (z_r.size() < 2)
    throw std::invalid_argument("vessel profile: points = " + std::to_string(z_r.size()) +
                                "; need at least 2 (z_m, r_m) points");
  for (std::size_t n = 0; n < z_r.size(); ++n) {
    const auto [z, r] = z_r[n];
    if (!std::isfinite(z) || !std::isfinite(r) || r < 0.0)
      throw std::invalid_argument("vessel profile: point " + std::to_string(n) + " r_m = " + fmt(r) +
                                  "; must be finite and >= 0");
    if (n > 0 && !(z > z_.back()))
      throw std::invalid_argument("vessel profile: point " + std::to_string(n) + " z_m = " + fmt(z) +
                                  "; z must increase strictly (previous " + fmt(z_.back()) + ")");
    z_.push_back(z);
    r_.push_back(r);
  }
}

RevolutionProfile RevolutionProfile::Cylinder(double radius_m, double z0_m, double z1_m) {
  return RevolutionProfile({{z0_m, radius_m}, {z1_m, radius_m}});
}

RevolutionProfile RevolutionProfile::FromCsv(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("vessel profile: cannot open file " + path);
  std::string line;
  int line_no = 0;
  int col_z = -1, col_r = -1;
  std::vector<std::pair<double, double>> pts;
  auto split = [](const std::string& s) {
    std::vector<std::string> out;
    std::stringstream ss(s);
    std::string tok;
    while (std::getline(ss, tok, ',')) {
      const auto b = tok.find_first_not_of(" \t\r");
      const auto e = tok.find_last_not_of(" \t\r");
      out.push_back(b == std::string::npos ? "" : tok.substr(b, e - b + 1));
    }
    return out;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (line.empty() || line[0] == '#' || line.find_first_not_of(" \t\r") == std::string::npos) continue;
    const auto cols = split(line);
    if (col_z < 0) {
      for (std::size_t c = 0; c < cols.size(); ++c) {
        if (cols[c] == "z_m") col_z = static_cast<int>(c);
        if (cols[c] == "r_m") col_r = static_cast<int>(c);
      }
      if (col_z < 0 || col_r < 0)
        throw std::runtime_error(path + ":" + std::to_string(line_no) +
                                 ": header must contain columns z_m and r_m");
      continue;
    }
    const int need = std::max(col_z, col_r);
    if (static_cast<int>(cols.size()) <= need)
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": expected at least " +
                               std::to_string(need + 1) + " columns");
    try {
      std::size_t used = 0;
      const double z = std::stod(cols[col_z], &used);
      if (used != cols[col_z].size()) throw std::invalid_argument("trailing");
      const double r = std::stod(cols[col_r], &used);
      if (used != cols[col_r].size()) throw std::invalid_argument("trailing");
      pts.emplace_back(z, r);
    } catch (const std::exception&) {
      throw std::runtime_error(path + ":" + std::to_string(line_no) + ": z_m/r_m is not a number: " + line);
    }
  }
  try {
    return RevolutionProfile(std::move(pts));
  } catch (const std::invalid_argument& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
}

double RevolutionProfile::RadiusAt(double z) const {
  if (z <= z_.front()) return r_.front();
  if (z >= z_.back()) return r_.back();
  const auto it = std::upper_bound(z_.begin(), z_.end(), z);
  const std::size_t n = static_cast<std::size_t>(it - z_.begin());
  const double t = (z - z_[n - 1]) / (z_[n] - z_[n - 1]);
  return r_[n - 1] + t * (r_[n] - r_[n - 1]);
}

double RevolutionProfile::MaxRadius_m() const { return *std::max_element(r_.begin(), r_.end()); }

std::vector<double> RevolutionProfile::VerticesBetween(double z0, double z1) const {
  std::vector<double> out;
  for (double z : z_)
    if (z > z0 && z < z1) out.push_back(z);
  return out;
}

bool RevolutionProfile::Contains(const Eigen::Vector3d& p) const {
  const double r = RadiusAt(p.z());
  return p.x() * p.x() + p.y() * p.y() < r * r;
}

// ---- disc geometry ---------------------------------------------------------------

double DiscChordOverlap(double r, double x, double y0, double y1) {
  if (!(std::abs(x) < r)) return 0.0;
  const double s = std::sqrt(r * r - x * x);
  return std::max(0.0, std::min(y1, s) - std::max(y0, -s));
}

double DiscRectangleArea(double r, double x0, double x1, double y0, double y1) {
  if (r <= 0.0) return 0.0;
  const double a = std::max(x0, -r), b = std::min(x1, r);
  if (!(b > a) || !(y1 > y0)) return 0.0;
  // Primitive of sqrt(r^2 - x^2).
  auto prim = [r](double x) {
    const double xc = std::clamp(x, -r, r);
    return 0.5 * (xc * std::sqrt(std::max(0.0, r * r - xc * xc)) + r * r * std::asin(xc / r));
  };
  std::vector<double> cuts = {a, b};
  // Cut where the wall crosses y0 or y1 (|y| = r included: the tangent point
  // splits the interval where the wall is the top/bottom on both sides).
  for (double y : {y0, y1})
    if (std::abs(y) <= r) {
      const double xs = std::sqrt(std::max(0.0, r * r - y * y));
      for (double c : {-xs, xs})
        if (c > a && c < b) cuts.push_back(c);
    }
  std::sort(cuts.begin(), cuts.end());
  double area = 0.0;
  for (std::size_t n = 0; n + 1 < cuts.size(); ++n) {
    const double lo = cuts[n], hi = cuts[n + 1];
    if (!(hi > lo)) continue;
    const double m = 0.5 * (lo + hi);
    const double s = std::sqrt(std::max(0.0, r * r - m * m));
    // On [lo, hi] the top of the overlap is y1 or +s(x), the bottom y0 or -s(x).
    const bool top_is_wall = s < y1, bottom_is_wall = -s > y0;
    if (std::min(y1, s) <= std::max(y0, -s)) continue;
    const double int_s = prim(hi) - prim(lo);
    const double top = top_is_wall ? int_s : y1 * (hi - lo);
    const double bottom = bottom_is_wall ? -int_s : y0 * (hi - lo);
    area += top - bottom;
  }
  return area;
}

// ---- Grid -------------------------------------------------------------------------

Grid::Grid(const GridSpec& spec, RevolutionProfile vessel) : spec_(spec), vessel_(std::move(vessel)) {
  if (spec.nx < 1) throw std::invalid_argument("grid: nx = " + std::to_string(spec.nx) + "; must be >= 1");
  if (spec.ny < 1) throw std::invalid_argument("grid: ny = " + std::to_string(spec.ny) + "; must be >= 1");
  if (spec.nz < 1) throw std::invalid_argument("grid: nz = " + std::to_string(spec.nz) + "; must be >= 1");
  if (!(spec.cell_size_m > 0.0) || !std::isfinite(spec.cell_size_m))
    throw std::invalid_argument("grid: cell_size_m = " + fmt(spec.cell_size_m) + "; must be finite and > 0");
  ComputeOpenFractions();
}

Grid Grid::Covering(RevolutionProfile vessel, double dx, int margin_cells) {
  if (!(dx > 0.0)) throw std::invalid_argument("grid: cell_size_m = " + fmt(dx) + "; must be > 0");
  if (margin_cells < 0)
    throw std::invalid_argument("grid: margin_cells = " + std::to_string(margin_cells) + "; must be >= 0");
  const double r = vessel.MaxRadius_m();
  const int half = static_cast<int>(std::ceil(r / dx - 1e-9)) + margin_cells;
  GridSpec s;
  s.nx = s.ny = 2 * half;
  s.nz = static_cast<int>(std::ceil((vessel.z_max_m() - vessel.z_min_m()) / dx - 1e-9));
  s.cell_size_m = dx;
  s.origin_m = Eigen::Vector3d(-half * dx, -half * dx, vessel.z_min_m());
  return Grid(s, std::move(vessel));
}

Eigen::Vector3d Grid::CellCentre(int i, int j, int k) const {
  return origin() + dx() * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
}

std::size_t Grid::FaceCount(Axis a) const {
  const std::size_t nx = spec_.nx, ny = spec_.ny, nz = spec_.nz;
  switch (a) {
    case Axis::kX: return (nx + 1) * ny * nz;
    case Axis::kY: return nx * (ny + 1) * nz;
    case Axis::kZ: return nx * ny * (nz + 1);
  }
  return 0;
}

Eigen::Vector3d Grid::FaceCentre(Axis a, int i, int j, int k) const {
  Eigen::Vector3d c = CellCentre(i, j, k);
  c[static_cast<int>(a)] -= 0.5 * dx();
  return c;
}

namespace {
// Largest and smallest wall radius over a z interval (profile is piecewise
// linear: extremes at the ends or at vertices).
std::pair<double, double> RadiusRange(const RevolutionProfile& v, double z0, double z1) {
  double lo = std::min(v.RadiusAt(z0), v.RadiusAt(z1));
  double hi = std::max(v.RadiusAt(z0), v.RadiusAt(z1));
  for (double z : v.VerticesBetween(z0, z1)) {
    lo = std::min(lo, v.RadiusAt(z));
    hi = std::max(hi, v.RadiusAt(z));
  }
  return std::pair{lo, hi};
}

// Distance from the axis to the nearest and farthest point of a rectangle.
std::pair<double, double> NearFar(double x0, double x1, double y0, double y1) {
  const double nxp = (x0 > 0) ? x0 : (x1 < 0 ? -x1 : 0.0);
  const double nyp = (y0 > 0) ? y0 : (y1 < 0 ? -y1 : 0.0);
  const double fx = std::max(std::abs(x0), std::abs(x1)), fy = std::max(std::abs(y0), std::abs(y1));
  return std::pair{std::hypot(nxp, nyp), std::hypot(fx, fy)};
}

// Open fraction of a side face (x- or y-normal) of height h over [z0, z1]:
// the chord overlap at c (the face's coordinate along its normal) over
// [s0, s1] (its span along the other horizontal axis), integrated over the
// height; r_range from RadiusRange, near_far from NearFar of the face.
double SideFaceAperture(const RevolutionProfile& v, double z0, double z1, double h, std::pair<double, double> r_range,
                        std::pair<double, double> near_far, double c, double s0, double s1) {
  const auto [rlo, rhi] = r_range;
  const auto [dn, df] = near_far;
  double a = 0.0;
  if (df <= rlo) a = 1.0;
  else if (dn < rhi)
    a = integrate_z(v, z0, z1, [&](double z) { return DiscChordOverlap(v.RadiusAt(z), c, s0, s1); }) / (h * h);
  return std::clamp(a, 0.0, 1.0);
}
}  // namespace

void Grid::ComputeOpenFractions() {
  const int nx = spec_.nx, ny = spec_.ny, nz = spec_.nz;
  const double h = dx();
  kappa_.assign(cell_count(), 0.0);
  for (auto& ap : aperture_) ap.clear();
  aperture_[0].assign(FaceCount(Axis::kX), 0.0);
  aperture_[1].assign(FaceCount(Axis::kY), 0.0);
  aperture_[2].assign(FaceCount(Axis::kZ), 0.0);
  const RevolutionProfile& v = vessel_;
  for (int k = 0; k < nz; ++k) {
    const double z0 = origin().z() + k * h, z1 = z0 + h;
    const auto [rlo, rhi] = RadiusRange(v, z0, z1);
    for (int j = 0; j < ny; ++j) {
      const double y0 = origin().y() + j * h, y1 = y0 + h;
      for (int i = 0; i < nx; ++i) {
        const double x0 = origin().x() + i * h, x1 = x0 + h;
        const auto [dn, df] = NearFar(x0, x1, y0, y1);
        double kap = 0.0;
        if (df <= rlo) {
          kap = 1.0;
        } else if (dn < rhi) {
          kap = integrate_z(v, z0, z1, [&](double z) {
                  return DiscRectangleArea(v.RadiusAt(z), x0, x1, y0, y1);
                }) / (h * h * h);
        }
        kappa_[cell(i, j, k)] = std::clamp(kap, 0.0, 1.0);
      }
    }
  }
  // z-faces: exact area at the face height.
  for (int k = 0; k <= nz; ++k) {
    const double z = origin().z() + k * h;
    const double r = v.RadiusAt(z);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double x0 = origin().x() + i * h, y0 = origin().y() + j * h;
        aperture_[2][face(Axis::kZ, i, j, k)] =
            std::clamp(DiscRectangleArea(r, x0, x0 + h, y0, y0 + h) / (h * h), 0.0, 1.0);
      }
  }
  // x- and y-faces: chord overlap integrated over the face height.
  for (int k = 0; k < nz; ++k) {
    const double z0 = origin().z() + k * h, z1 = z0 + h;
    const std::pair<double, double> rr = RadiusRange(v, z0, z1);
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const double x = origin().x() + i * h, y0 = origin().y() + j * h, y1 = y0 + h;
        aperture_[0][face(Axis::kX, i, j, k)] = SideFaceAperture(v, z0, z1, h, rr, NearFar(x, x, y0, y1), x, y0, y1);
      }
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i < nx; ++i) {
        const double y = origin().y() + j * h, x0 = origin().x() + i * h, x1 = x0 + h;
        aperture_[1][face(Axis::kY, i, j, k)] = SideFaceAperture(v, z0, z1, h, rr, NearFar(x0, x1, y, y), y, x0, x1);
      }
  }
}

double Grid::OpenAreaZFaces_m2(int k) const {
  if (k < 0 || k > nz()) throw std::out_of_range("grid: z-face layer k = " + std::to_string(k) + " outside [0, nz]");
  double sum = 0.0;
  for (int j = 0; j < ny(); ++j)
    for (int i = 0; i < nx(); ++i) sum += aperture_[2][face(Axis::kZ, i, j, k)];
  return sum * dx() * dx();
}

double Grid::OpenVolume_m3() const {
  double sum = 0.0;
  for (double k : kappa_) sum += k;
  return sum * cell_volume_m3();
}

}  // namespace demcal::cfd
