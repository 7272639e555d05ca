// Radical-Voronoi (Laguerre, power) cells of a sphere packing in a bounded
// domain (issue 13 point 1; docs/cfd.md "Session 16").
//
// The Laguerre cell of sphere i (centre c_i, radius r_i) is the set of points
// x with |x - c_i|^2 - r_i^2 <= |x - c_j|^2 - r_j^2 for every j: its faces
// are the radical planes between neighbours, so for touching spheres the
// face is their common tangent plane, and for non-overlapping spheres every
// sphere lies in its own cell. The cells of a domain tile it. Computed with
// voro++ (C. H. Rycroft, "Voro++: A three-dimensional Voronoi cell library
// in C++", Chaos 19, 041111 (2009); Debian's voro++ 0.4.6,
// `voro::container_poly`, which computes the radical tessellation).
//
// The domain is the box [lo, hi], optionally intersected with the infinite
// cylinder x^2 + y^2 < R^2 (axis z through the origin). voro++'s own
// wall_cylinder cuts each cell by the cylinder's tangent plane at the point
// nearest the particle (a polyhedral approximation: the cells do not tile the
// cylinder); here each cell of the box is instead intersected with the
// cylinder exactly: by the divergence theorem with F = (0, 0, z) (tangent to
// the cylinder's side, div F = 1), vol(P n C) = sum over P's faces f of
// integral over f n C of z n_z dA (FaceDiscIntegral: the face's projection on
// the x-y plane, signed by its orientation, clipped by the disc in closed
// form). So the volumes are exact to round-off and sum to the domain's volume.
//
// Lengths are passed to voro++ in units of the largest diameter (its
// tolerance, 1e-11, is absolute). Cost: about 10 us per cell (voro++), plus
// the clip of the cells that reach beyond the cylinder.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "demcal/dem/particles.hpp"

namespace demcal::cfd {

struct LaguerreDomain {
  Eigen::Vector3d lo = Eigen::Vector3d::Zero();  // the box [m]
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  double cylinder_radius_m = 0.0;  // > 0: also inside x^2 + y^2 < R^2; 0: the box alone
  // Surface cells bounded (docs/cfd.md "Session 17"): when not empty (size
  // particles.size()), the cell of particle i, if it reaches the box's top
  // plane hi.z (a vertex within 1e-9 of the largest diameter of it: the
  // cell is open to the free surface), is cut by the horizontal plane z =
  // surface_top_m[i] (kept: below it); NaN or a value at or above hi.z: not
  // cut. Must be above the particle's centre. The cut parts hold no centre:
  // the cells then tile the domain less the region above the cuts
  // (LaguerreCellReport::cut_m3 its volume).
  std::vector<double> surface_top_m;
};

// What LaguerreCellVolumes_m3 did at the top (optional output).
struct LaguerreCellReport {
  std::vector<char> surface;  // per particle: its cell reached the top plane
  double cut_m3 = 0.0;        // the volume cut off by surface_top_m (inside the cylinder)
};

// The volume [m3] of each sphere's Laguerre cell inside the domain, in the
// particles' order. Throws std::invalid_argument when the domain is empty or
// not finite, or a centre lies outside it, or surface_top_m has the wrong
// size or a value not above its centre, and std::runtime_error when voro++
// returns no cell for a particle (a sphere entirely inside its neighbours'
// power cells: strongly overlapping spheres).
std::vector<double> LaguerreCellVolumes_m3(const dem::ParticleArrays& particles, const LaguerreDomain& domain,
                                           LaguerreCellReport* report = nullptr);

// int over the part of the planar convex polygon `face` (3-D vertices in
// order) inside the cylinder x^2 + y^2 < R^2 of z n_z dA, n the unit normal
// of the vertex order (right-hand rule): the face's share of a cell's volume
// inside the cylinder. Computed on the x-y projection (its signed area
// element is n_z dA), clipped by the disc exactly: a fan of the clipped
// polygon about its first point, with z interpolated along the 3-D edges,
// and the circular segments between the arcs and their chords (no term
// grows as n_z -> 0, so nearly vertical faces stay accurate). Exposed for
// the tests.
double FaceDiscIntegral(const std::vector<Eigen::Vector3d>& face, double radius);

}  // namespace demcal::cfd
