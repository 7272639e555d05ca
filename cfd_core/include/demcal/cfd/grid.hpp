// Uniform Cartesian gas grid covering an axisymmetric vessel.
//
// The vessel is a surface of revolution about the z axis (x = y = 0): the
// wall radius r(z) is piecewise linear between profile points (z_m, r_m),
// held constant beyond the first and last points. The grid is nx * ny * nz
// cubic cells of edge dx with its lower corner at `origin_m`.
//
// Geometry carried per cell and per face (cut-cell apertures):
//  - cell open fraction kappa in [0, 1]: the fraction of the cell volume
//    inside the vessel, integrated exactly in x-y (area of circle cut by the
//    square, closed form) and by Gauss-Legendre quadrature in z (split at
//    profile vertices), so a cone's open volume is exact to quadrature error;
//  - face open fraction a in [0, 1] for x-, y- and z-faces: the fraction of the
//    face area inside the vessel (z-faces: exact circle-square area at the
//    face height; x/y faces: exact chord length integrated in z).
//
// Memory layout: cell (i, j, k) -> i + nx (j + ny k). Face arrays: x-faces
// (i = 0..nx, j, k) -> i + (nx+1)(j + ny k); y-faces (i, j = 0..ny, k) ->
// i + nx (j + (ny+1) k); z-faces (i, j, k = 0..nz) -> i + nx (j + ny k).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

namespace demcal::cfd {

class RevolutionProfile {
 public:
  // Points (z_m, r_m): z strictly increasing, r >= 0, at least two points.
  explicit RevolutionProfile(std::vector<std::pair<double, double>> z_r_m);
  // A straight cylinder of radius r between z0 and z1.
  static RevolutionProfile Cylinder(double radius_m, double z0_m, double z1_m);
  // CSV with header columns `z_m,r_m` (other columns ignored, `#` comment
  // lines allowed at the top). Throws std::runtime_error naming file and line.
  static RevolutionProfile FromCsv(const std::string& path);

  double RadiusAt(double z_m) const;
  double z_min_m() const { return z_.front(); }
  double z_max_m() const { return z_.back(); }
  double MaxRadius_m() const;
  // Profile vertex heights strictly inside (z0, z1).
  std::vector<double> VerticesBetween(double z0_m, double z1_m) const;
  bool Contains(const Eigen::Vector3d& p) const;
  // The profile points (z strictly increasing, r >= 0).
  const std::vector<double>& z_points_m() const { return z_; }
  const std::vector<double>& r_points_m() const { return r_; }

 private:
  std::vector<double> z_;
  std::vector<double> r_;
};

struct GridSpec {
  int nx = 0;
  int ny = 0;
  int nz = 0;
  double cell_size_m = 0.0;
  Eigen::Vector3d origin_m = Eigen::Vector3d::Zero();
};

enum class Axis { kX = 0, kY = 1, kZ = 2 };

class Grid {
 public:
  Grid(const GridSpec& spec, RevolutionProfile vessel);
  // Grid whose x-y extent covers the largest radius plus `margin_cells` and
  // whose z extent is the profile's [z_min, z_max] rounded up to whole cells.
  static Grid Covering(RevolutionProfile vessel, double cell_size_m, int margin_cells = 1);

  int nx() const { return spec_.nx; }
  int ny() const { return spec_.ny; }
  int nz() const { return spec_.nz; }
  double dx() const { return spec_.cell_size_m; }
  const Eigen::Vector3d& origin() const { return spec_.origin_m; }
  const RevolutionProfile& vessel() const { return vessel_; }
  std::size_t cell_count() const { return static_cast<std::size_t>(spec_.nx) * spec_.ny * spec_.nz; }
  double cell_volume_m3() const { return dx() * dx() * dx(); }

  std::size_t cell(int i, int j, int k) const {
    return static_cast<std::size_t>(i) + static_cast<std::size_t>(spec_.nx) * (j + static_cast<std::size_t>(spec_.ny) * k);
  }
  Eigen::Vector3d CellCentre(int i, int j, int k) const;
  // Number of faces normal to `a` and the face index of face (i, j, k), the
  // face on the low side of cell (i, j, k) (index along `a` runs to n_a).
  std::size_t FaceCount(Axis a) const;
  // Inline: the solver's face loops call it several times per face.
  std::size_t face(Axis a, int i, int j, int k) const {
    const std::size_t nx = spec_.nx, ny = spec_.ny;
    switch (a) {
      case Axis::kX: return i + (nx + 1) * (j + ny * static_cast<std::size_t>(k));
      case Axis::kY: return i + nx * (j + (ny + 1) * static_cast<std::size_t>(k));
      case Axis::kZ: break;
    }
    return i + nx * (j + ny * static_cast<std::size_t>(k));
  }
  Eigen::Vector3d FaceCentre(Axis a, int i, int j, int k) const;

  const std::vector<double>& cell_open_fraction() const { return kappa_; }
  const std::vector<double>& face_open_fraction(Axis a) const { return aperture_[static_cast<int>(a)]; }
  double cell_open_fraction(int i, int j, int k) const { return kappa_[cell(i, j, k)]; }
  double face_open_fraction(Axis a, int i, int j, int k) const {
    return aperture_[static_cast<int>(a)][face(a, i, j, k)];
  }

  // Sum of open area [m2] of the z-faces of layer k (k = 0: bottom boundary,
  // k = nz: top boundary).
  double OpenAreaZFaces_m2(int k) const;
  // Sum of cell open volumes [m3].
  double OpenVolume_m3() const;

 private:
  void ComputeOpenFractions();

  GridSpec spec_;
  RevolutionProfile vessel_;
  std::vector<double> kappa_;
  std::array<std::vector<double>, 3> aperture_;
};

// Exact area of the intersection of the disc of radius r (centre 0,0) with
// the rectangle [x0, x1] x [y0, y1].
double DiscRectangleArea(double r, double x0, double x1, double y0, double y1);
// Length of the intersection of the chord of the disc at abscissa x with the
// interval [y0, y1].
double DiscChordOverlap(double r, double x, double y0, double y1);

}  // namespace demcal::cfd
