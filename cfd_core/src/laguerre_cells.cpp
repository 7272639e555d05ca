// Radical-Voronoi (Laguerre) cells of a sphere packing. See laguerre_cells.hpp.
#include "demcal/cfd/laguerre_cells.hpp"
#include "format_number.hpp"

#include <voro++/voro++.hh>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <string>

namespace demcal::cfd {
namespace {

using internal::fmt;

inline double Cross(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// The volume of the convex polyhedron (voro++ cell, vertices v in absolute
// coordinates, faces as voro++'s face_vertices list) inside the infinite
// cylinder x^2 + y^2 < R^2: sum over the faces of n_z x int z dA over the
// face's part inside the cylinder (FaceDiscIntegral; header). `orient` is +1
// when the faces' vertex order is counter-clockwise seen from outside, -1
// otherwise.
double CellVolumeInCylinder(const std::vector<double>& v, const std::vector<int>& faces, double R, double orient) {
  double vol = 0.0;
  std::vector<Eigen::Vector3d> face;
  for (std::size_t k = 0; k < faces.size();) {
    const int n = faces[k];
    const int* idx = &faces[k + 1];
    k += static_cast<std::size_t>(n) + 1;
    if (n < 3) continue;
    face.clear();
    if (orient > 0)
      for (int a = 0; a < n; ++a) face.emplace_back(v[3 * idx[a]], v[3 * idx[a] + 1], v[3 * idx[a] + 2]);
    else
      for (int a = n - 1; a >= 0; --a) face.emplace_back(v[3 * idx[a]], v[3 * idx[a] + 1], v[3 * idx[a] + 2]);
    vol += FaceDiscIntegral(face, R);
  }
  return vol;
}

// A voro++ cell's volume inside the cylinder of radius Rs (0: none), the cell
// centred at (x, y, z) (all in voro++'s units): its own volume when no vertex
// lies outside the cylinder, else CellVolumeInCylinder. v and faces are
// scratch.
double CellVolumeInCylinderOf(voro::voronoicell& cell, double x, double y, double z, double Rs, std::vector<double>& v,
                              std::vector<int>& faces) {
  double vol = cell.volume();
  if (Rs > 0.0 && cell.max_radius_squared() > 0.0) {
    cell.vertices(x, y, z, v);
    double rmax2 = 0.0;
    for (std::size_t k = 0; k < v.size(); k += 3) rmax2 = std::max(rmax2, v[k] * v[k] + v[k + 1] * v[k + 1]);
    if (rmax2 > Rs * Rs) {
      cell.face_vertices(faces);
      // orientation of voro++'s face order: the unclipped cell's volume
      // by the same formula with a radius that holds the whole cell
      const double big = 2.0 * std::sqrt(rmax2) + 1.0;
      const double ref = CellVolumeInCylinder(v, faces, big, 1.0);
      const double orient = ref < 0.0 ? -1.0 : 1.0;
      vol = CellVolumeInCylinder(v, faces, Rs, orient);
    }
  }
  return vol;
}

}  // namespace

double FaceDiscIntegral(const std::vector<Eigen::Vector3d>& f, double R) {
  const std::size_t n = f.size();
  if (n < 3) return 0.0;
  // Newell's normal: its z component is twice the projection's signed area.
  Eigen::Vector3d nrm = Eigen::Vector3d::Zero();
  for (std::size_t a = 0; a < n; ++a) {
    const Eigen::Vector3d p = f[a] - f[0], q = f[(a + 1) % n] - f[0];  // relative: no large terms
    nrm += Eigen::Vector3d((p.y() - q.y()) * (p.z() + q.z()), (p.z() - q.z()) * (p.x() + q.x()),
                           (p.x() - q.x()) * (p.y() + q.y()));
  }
  const double len = nrm.norm();
  if (!(len > 0.0) || !(std::abs(nrm.z()) > 1e-14 * len)) return 0.0;  // vertical: z n_z = 0 on it
  const double sigma = nrm.z() > 0.0 ? 1.0 : -1.0;  // the projection's orientation
  // z on the face's plane: z(x, y) = z_a + g . ((x, y) - (x_a, y_a)).
  const Eigen::Vector2d g(-nrm.x() / nrm.z(), -nrm.y() / nrm.z());
  const double r2 = R * R, tiny = 1e-12 * R;
  // The projected edges' pieces inside the disc, in order, with z
  // interpolated along the 3-D edge (end points exact at the vertices).
  struct Point {
    Eigen::Vector2d x;
    double z;
  };
  std::vector<std::pair<Point, Point>> pieces;
  for (std::size_t e = 0; e < n; ++e) {
    const Eigen::Vector3d &A3 = f[e], &B3 = f[(e + 1) % n];
    const Eigen::Vector2d a(A3.x(), A3.y()), b(B3.x(), B3.y()), d = b - a;
    double ts[4];
    int nt = 0;
    ts[nt++] = 0.0;
    const double qa = d.squaredNorm(), qb = a.dot(d), qc = a.squaredNorm() - r2;
    if (qa > 0.0) {
      const double disc = qb * qb - qa * qc;
      if (disc > 0.0) {
        const double sq = std::sqrt(disc), q = -(qb + std::copysign(sq, qb));
        double t1 = q / qa, t2 = q != 0.0 ? qc / q : t1;
        if (t1 > t2) std::swap(t1, t2);
        if ((t2 - t1) * std::sqrt(qa) >= tiny) {  // a (numerically) tangent edge crosses nowhere
          if (t1 > 0.0 && t1 < 1.0) ts[nt++] = t1;
          if (t2 > 0.0 && t2 < 1.0) ts[nt++] = t2;
        }
      }
    }
    ts[nt++] = 1.0;
    auto at = [&](double t) {
      if (t == 0.0) return Point{a, A3.z()};
      if (t == 1.0) return Point{b, B3.z()};
      return Point{a + t * d, A3.z() + t * (B3.z() - A3.z())};
    };
    for (int i = 0; i + 1 < nt; ++i)
      if ((a + 0.5 * (ts[i] + ts[i + 1]) * d).squaredNorm() < r2) pieces.emplace_back(at(ts[i]), at(ts[i + 1]));
  }
  if (pieces.empty()) {
    // No piece inside: the disc lies inside the (convex) projection or outside it.
    for (std::size_t a = 0; a < n; ++a) {
      const Eigen::Vector2d p(f[a].x(), f[a].y()), q(f[(a + 1) % n].x(), f[(a + 1) % n].y());
      if (sigma * Cross(p, q) < 0.0) return 0.0;
    }
    const double z0 = f[0].z() - g.dot(Eigen::Vector2d(f[0].x(), f[0].y()));
    return sigma * std::numbers::pi * r2 * z0;
  }
  // int z dA (signed) over the clipped region: the polygon of the pieces' end
  // points (a fan from the first point: local terms only) plus, where the
  // boundary leaves the disc between one piece's end E and the next piece's
  // start F, the circular segment between the arc E -> F (in the sense sigma)
  // and its chord.
  const std::size_t m = pieces.size();
  const Point& o = pieces[0].first;
  double integral = 0.0;
  auto fan = [&](const Point& p, const Point& q) {
    integral += 0.5 * Cross(p.x - o.x, q.x - o.x) * (o.z + p.z + q.z) / 3.0;
  };
  for (std::size_t k = 0; k < m; ++k) {
    const Point &p0 = pieces[k].first, &p1 = pieces[k].second, &next = pieces[(k + 1) % m].first;
    fan(p0, p1);
    if ((p1.x - next.x).norm() < 0.5 * tiny) continue;  // the boundary goes on inside the disc
    fan(p1, next);                                      // the chord
    double th = std::atan2(Cross(p1.x, next.x), p1.x.dot(next.x));
    if (sigma > 0.0 && th < 0.0) th += 2.0 * std::numbers::pi;
    if (sigma < 0.0 && th > 0.0) th -= 2.0 * std::numbers::pi;
    const double seg = 0.5 * r2 * (std::abs(th) < 1e-3 ? th * th * th / 6.0 * (1.0 - th * th / 20.0) : th - std::sin(th));
    // the segment's first moment about the origin: (2/3) R^3 sin^3(th/2) along the arc's bisector
    const double ang = std::atan2(p1.x.y(), p1.x.x()) + 0.5 * th, sh = std::sin(0.5 * th);
    const Eigen::Vector2d mom = (2.0 / 3.0) * r2 * R * sh * sh * sh * Eigen::Vector2d(std::cos(ang), std::sin(ang));
    const Eigen::Vector2d mid = 0.5 * (p1.x + next.x);
    integral += seg * 0.5 * (p1.z + next.z) + g.dot(mom - seg * mid);
  }
  return integral;
}

std::vector<double> LaguerreCellVolumes_m3(const dem::ParticleArrays& p, const LaguerreDomain& dom,
                                           LaguerreCellReport* report) {
  const std::size_t np = p.size();
  std::vector<double> w(np, 0.0);
  if (report) {
    report->surface.assign(np, 0);
    report->cut_m3 = 0.0;
  }
  const bool cut_top = !dom.surface_top_m.empty();
  if (cut_top && dom.surface_top_m.size() != np)
    throw std::invalid_argument("Laguerre cells: " + std::to_string(dom.surface_top_m.size()) + " surface tops for " +
                                std::to_string(np) + " particles");
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(dom.lo[a]) || !std::isfinite(dom.hi[a]) || !(dom.hi[a] > dom.lo[a]))
      throw std::invalid_argument("Laguerre cells: the domain box [" + fmt(dom.lo[a]) + ", " + fmt(dom.hi[a]) +
                                  "] on axis " + std::to_string(a) + " is empty or not finite");
  const double R = dom.cylinder_radius_m;
  if (!(R >= 0.0) || !std::isfinite(R))
    throw std::invalid_argument("Laguerre cells: cylinder_radius_m = " + fmt(R) + "; must be finite and >= 0");
  if (np == 0) return w;
  double dmax = 0.0;
  for (std::size_t i = 0; i < np; ++i) {
    const auto& x = p.position_m[i];
    for (int a = 0; a < 3; ++a)
      if (!(x[a] > dom.lo[a] && x[a] < dom.hi[a]))
        throw std::invalid_argument("Laguerre cells: particle " + std::to_string(i) + " at (" + fmt(x.x()) + ", " +
                                    fmt(x.y()) + ", " + fmt(x.z()) + ") m lies outside the domain box");
    if (R > 0.0 && !(x.x() * x.x() + x.y() * x.y() < R * R))
      throw std::invalid_argument("Laguerre cells: particle " + std::to_string(i) + " at radius " +
                                  fmt(std::hypot(x.x(), x.y())) + " m lies outside the cylinder of radius " + fmt(R) +
                                  " m");
    if (cut_top && !(std::isnan(dom.surface_top_m[i]) || dom.surface_top_m[i] > x.z()))
      throw std::invalid_argument("Laguerre cells: surface top " + fmt(dom.surface_top_m[i]) + " m of particle " +
                                  std::to_string(i) + " is not above its centre (z " + fmt(x.z()) + " m)");
    dmax = std::max(dmax, 2.0 * p.radius_m[i]);
  }
  // voro++ in units of the largest diameter (its tolerance is absolute).
  const double unit = dmax > 0.0 ? dmax : (dom.hi - dom.lo).maxCoeff();
  const double s = 1.0 / unit;
  const Eigen::Vector3d lo = dom.lo * s, hi = dom.hi * s, ext = hi - lo;
  // blocks of about 5 particles each
  const double block = std::cbrt(ext.prod() / std::max<double>(1.0, static_cast<double>(np) / 5.0));
  int nb[3];
  for (int a = 0; a < 3; ++a) nb[a] = std::clamp(static_cast<int>(std::ceil(ext[a] / block)), 1, 1024);
  voro::container_poly con(lo.x(), hi.x(), lo.y(), hi.y(), lo.z(), hi.z(), nb[0], nb[1], nb[2], false, false, false, 8);
  for (std::size_t i = 0; i < np; ++i) {
    const auto& x = p.position_m[i];
    con.put(static_cast<int>(i), x.x() * s, x.y() * s, x.z() * s, p.radius_m[i] * s);
  }
  std::vector<char> done(np, 0);
  voro::c_loop_all loop(con);
  voro::voronoicell cell;
  std::vector<double> v;
  std::vector<int> faces;
  const double Rs = R * s, unit3 = unit * unit * unit;
  if (loop.start()) do {
      const int id = loop.pid();
      if (!con.compute_cell(cell, loop)) continue;
      double x, y, z;
      loop.pos(x, y, z);
      const std::size_t uid = static_cast<std::size_t>(id);
      double cut = 0.0;  // the volume inside the cylinder the top cut removed (cut cells only)
      double vol = 0.0;  // the cell's volume inside the cylinder, after any cut
      bool was_cut = false;
      if (cut_top || report) {
        cell.vertices(x, y, z, v);
        double zmax = -std::numeric_limits<double>::infinity();
        for (std::size_t k = 2; k < v.size(); k += 3) zmax = std::max(zmax, v[k]);
        const bool surface = zmax >= hi.z() - 1e-9;  // units of the largest diameter
        if (report) report->surface[uid] = surface ? 1 : 0;
        const double t = cut_top ? dom.surface_top_m[uid] * s : std::numeric_limits<double>::quiet_NaN();
        if (surface && !std::isnan(t) && t < zmax) {
          const double before = CellVolumeInCylinderOf(cell, x, y, z, Rs, v, faces);
          // voro++'s plane(nx, ny, nz, rsq) keeps the points q (relative to
          // the centre) with q . n < rsq / 2: here q_z < t - z (> 0, checked).
          if (!cell.plane(0.0, 0.0, 1.0, 2.0 * (t - z)))
            throw std::runtime_error("Laguerre cells: the surface cut of particle " + std::to_string(id) +
                                     " removed its whole cell");
          vol = CellVolumeInCylinderOf(cell, x, y, z, Rs, v, faces);
          cut = before - vol;
          was_cut = true;
        }
      }
      if (!was_cut) vol = CellVolumeInCylinderOf(cell, x, y, z, Rs, v, faces);
      w[uid] = vol * unit3;
      if (report) report->cut_m3 += cut * unit3;
      done[uid] = 1;
    } while (loop.inc());
  for (std::size_t i = 0; i < np; ++i)
    if (!done[i])
      throw std::runtime_error("Laguerre cells: voro++ returned no cell for particle " + std::to_string(i) +
                               " (radius " + fmt(p.radius_m[i]) + " m): strongly overlapping spheres?");
  return w;
}

}  // namespace demcal::cfd
