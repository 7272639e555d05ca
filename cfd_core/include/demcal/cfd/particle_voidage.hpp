// Particle-centred voidage of a fixed length (issue 13 point 1).
//
// The fluid fraction a particle's drag law sees, estimated from the particle's
// own neighbourhood instead of being interpolated from the gas cells, so that
// it depends on the packing and a length L only, not on the cell:
//
//   phi_p = sum_q V_q K_L(x_q - x_p) / N_p,        eps_p = 1 - phi_p,
//
// (optionally with K_L replaced by its mean over q's sphere:
// ParticleVoidageOptions::spread_volume),
//
// K_L the product over the axes of the 1-D biweight of half-width L (the
// kernel of the `kernel` mapping, coupling.hpp: 15/(16 L) (1 - (s/L)^2)^2,
// |s| < L), q over all particles (p included), V_q the sphere volumes, and
// N_p = integral of K_L(y - x_p) over the gas domain: the part of the kernel
// inside the vessel (r < R(z_p), the vessel's radius at the particle's height)
// and above an optional floor plane (the distributor a fixed bed rests on).
// That denominator is the standard renormalisation of a kernel density
// estimate at a boundary (the estimate divided by the kernel mass inside the
// support; Jones 1993, "Simple boundary correction for kernel density
// estimation", Statistics and Computing 3, 135, cited from memory): a
// uniform packing gives its voidage right up to the side wall and the floor,
// and the real looser layer along a wall shows as the looser layer it is.
// With point particles the estimate is the kernel-weighted mean of the exact
// solid fraction inside the domain up to O((r/L)^2) (a sphere's volume put
// at its centre).
//
// A free surface (the top of a bed) is not a boundary of the domain: a
// particle there has half its kernel in empty gas and gets about twice its
// packing's voidage deficit. Optional Shepard passes (Shepard 1968, "A
// two-dimensional interpolation function for irregularly-spaced data",
// Proc. 23rd ACM National Conference, 517; as used to correct the density of
// SPH particles at free surfaces, e.g. Colagrossi & Landrini 2003, J. Comput.
// Phys. 191, 448, both cited from memory) divide instead by the kernel mass
// the neighbours' own volumes cover:
//
//   phi_p <- sum_q V_q K_L(x_q - x_p) / sum_q (V_q / phi_q) K_L(x_q - x_p),
//
// which leaves a uniform packing unchanged, takes out the empty gas above a
// surface (only particles' volumes count) and, a particle in a packing of
// any density getting that packing's fraction, keeps dilute regions dilute
// (an isolated particle keeps its first estimate). The pass is homogeneous
// of degree one in phi, so it is applied a fixed small number of times, not
// iterated to a fixed point (every multiple of a fixed point is one).
//
// Units SI. Cost: a cell list of bin L; each particle visits the 27 bins
// around it.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/laguerre_cells.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::cfd {

struct ParticleVoidageOptions {
  double kernel_length_m = 0.0;  // half-width L of the biweight, > 0
  // Horizontal plane (z [m]) below which the domain ends for the estimate
  // (a fixed bed's floor); NaN: none.
  double floor_m = std::numeric_limits<double>::quiet_NaN();
  // Free surface: the kernel's part above the top of the highest particle
  // within its support is left out of N_p.
  bool cut_at_packing_top = false;
  int shepard_steps = 0;            // Shepard passes (free surface), 0..8
  // Each neighbour's volume spread over its sphere instead of put at its
  // centre: K_L(x_q - x_p) is replaced by its mean over the ball of radius
  // r_q, to second order K + (r_q^2 / 10) Lap K (the ball-mean expansion,
  // Pizzetti's formula integrated over the radius; the 3-D mean over a
  // sphere of radius a is f + a^2 Lap f / 6 + ..., over the ball
  // f + a^2 Lap f / 10 + ...). The point estimate overweights the solid
  // within ~L/2 of the centre (the particle itself and its first shell) by
  // about 7 % at r / L = 1/4, and more where the wall or the floor cut the
  // kernel and the renormalisation divides by less than 1 (docs/cfd.md
  // "Session 15"). Inside the kernel's support only: the part of a ball
  // straddling the support's edge is left at the point value (O((r/L)^4)).
  bool spread_volume = false;
  // Radical-Voronoi (Laguerre) volumes instead of the kernel's mass N_p
  // (docs/cfd.md "Session 16"): each particle q owns its Laguerre cell W_q
  // (LaguerreCellVolumes_m3, laguerre_cells.hpp; Rycroft 2009, Chaos 19,
  // 041111, voro++), the cells bounded by the vessel (a straight cylinder
  // here), the floor plane floor_m (required) and the plane top_m, and phi_p
  // is the kernel-weighted solid fraction of the neighbours' cells,
  // LaguerreKernelSolidFraction (balanced, the default: the Sinkhorn-Knopp
  // weights make the particles' claimed volumes add up to the cells'; plain:
  // phi_p = sum_q K_L(x_q - x_p) V_q / sum_q K_L(x_q - x_p) W_q). The cells
  // tile the domain, so the void of a region that holds no particle centre
  // (the half-diameter gap between a wall and its wall layer's centres, the
  // loose floor layer) enters through the cells of the particles next to it
  // (a particle-centred kernel samples it with no particle: docs/cfd.md
  // "Session 15", item 2). No boundary renormalisation is needed (numerator
  // and denominator are sums over the same particles). Excludes
  // spread_volume, shepard_steps and cut_at_packing_top (the cells bound the
  // estimate; the top is top_m). Measured on the fixed beds (Session 16):
  // the bulk becomes volume-consistent, but the drops fall 2-17 % below the
  // axial reference (the wall term at the looser wall voidage, the ends
  // smoothed by the kernel): an option to study, not a repair.
  bool laguerre_volume = false;
  // With laguerre_volume: the neighbours weighted by the Sinkhorn-Knopp
  // balance (LaguerreKernelSolidFraction, balanced; the default and the
  // fixed bed's `voronoi`) or not (the plain ratio above).
  bool laguerre_balanced = true;
  // The tessellation's top plane z [m] (laguerre_volume); NaN: the plane
  // through the highest sphere centre (the lowest plane that holds every
  // centre). A free surface is no wall: the gas above the surface spheres is
  // the bed's exit, not void the packing holds, and the kernel would spread
  // the cells' share of it about 2 L down into the top layers (measured with
  // the plane at the highest sphere top, docs/cfd.md "Session 16": the 2 cm
  // fixed beds' drops 12-18 % below the axial reference).
  double top_m = std::numeric_limits<double>::quiet_NaN();
  // With laguerre_volume (docs/cfd.md "Session 17"): how the surface
  // layer's cells are bounded above. "centre" (default): by the plane top_m
  // alone (NaN: through the highest centre). "own": the tessellation's top
  // plane is the highest sphere top (the axial reference's bed top,
  // MeasureBedVoidage), and every cell that reaches it (open to the free
  // surface) is cut by the horizontal plane through its own sphere's top
  // z_p + r_p; the void above the cuts is the bed's exit, claimed by no
  // particle. Requires top_m NaN. Exploration values (Session 17, parts
  // only): "own-centre" (the same cut under the plane through the highest
  // centre), "local" (the cut at the mean top of the surface spheres whose
  // centre lies within one diameter horizontally, itself included).
  std::string laguerre_top = "centre";
  // With laguerre_volume (docs/cfd.md "Session 16 (continued)"): the
  // kernel's half-width along z, the flow direction, when > 0 (0: the same
  // as kernel_length_m). The product kernel K_L(dx) K_L(dy) K_Lz(dz) stays
  // symmetric, so the balance and its volume identity hold unchanged. Why:
  // along the flow the layers' resistances add in series, and Ergun's
  // (1 - eps)^2 / eps^3 is convex, so a voidage smoothed across the loose
  // floor and surface layers and the layers next to them sums lower than
  // the layers taken apart (the axial reference's slabs of one d); across
  // the flow no such series sum is made. Lz = d/2 keeps the estimate to the
  // particle's own layer axially (a neighbour counts only with |dz| < d/2).
  double axial_length_m = 0.0;
  // With laguerre_volume (docs/cfd.md "Session 16 (continued)"): when > 0,
  // the end layers kept apart: the particles whose centre lies below
  // floor_m + ends_apart_m (the floor layer) and those whose centre lies
  // above the highest sphere top - ends_apart_m (the surface layer) each form
  // a group of their own, and K_pq = 0 between groups (the kernel does not
  // cross into or out of an end layer; inside each group it is unchanged).
  // The matrix stays symmetric and block-diagonal, so the balance holds in
  // each group: sum_p V_p / phi_p = sum_q W_q over each group's particles.
  // Why: the same series argument as axial_length_m, applied only where the
  // voidage changes across one layer (the loose floor and surface layers,
  // the axial reference's first and last slab of one d), so the core keeps
  // the kernel's full smoothing (a shorter kernel everywhere raises the
  // bulk by its scatter, Session 16's L = d). 0: off.
  double ends_apart_m = 0.0;
  // With laguerre_volume: when > 0, the particles of the end layers (centre
  // below floor_m + ends_slab_m or above the highest sphere top -
  // ends_slab_m) take the cross-section slab voidage instead
  // (CrossSectionSlabVoidage: the exact voidage of the slab of one diameter
  // centred on them, the axial reference's layer voidage), and are kept
  // apart from the rest in the kernel as by ends_apart_m (which it implies,
  // at the same thickness). Why: at the free surface the top layer's cells
  // reach up to the plane through the highest centre and take in the
  // pockets between the surface spheres, which the axial reference puts in
  // its last, near-empty slab (measured, docs/cfd.md "Session 16
  // (continued)"); the layer's own slab voidage is what the reference's
  // series sum uses. 0: off.
  double ends_slab_m = 0.0;
  double min_fluid_fraction = 0.3;  // eps_p is clamped to [this, 1]
  bool IsValid(std::string* error) const;
};

// The fraction of the kernel K_L centred at x that lies inside the domain
// (vessel radius R(x_z), above floor_m if not NaN), in [0, 1]: exact in z,
// in x-y the exact chord integral in y, integrated over x
// (16 x 8-point Gauss-Legendre in theta, X = R sin(theta); error < 1e-5).
double KernelDomainFraction(const Eigen::Vector3d& x, double kernel_length_m, const RevolutionProfile& vessel,
                            double floor_m);

// The vessel wall's area per unit volume as the particle's kernel sees it
// [1/m]: a_w(x) = 2 x (integral of K_L(y - x) over the side wall r = R(x_z)),
// the wall's surface density smoothed by the kernel reflected at the wall
// (method of images: the factor 2), so that its integral over the domain is
// the wall's area (exact for a flat wall: the integral over the distance s
// of 2 K_1(s) from 0 to L is 1; O(L/R) for a curved one), i.e. its
// cross-section mean is the 4/D of Carman's (1937) S = 6 (1-eps)/d + 4/D.
// The kernel is also reflected at the floor (the wall's z-integral is then
// 1: floor_m is accepted for symmetry and not needed); the floor itself, a
// distributor the gas crosses, adds no surface. Arc integral: 8 x 8-point
// Gauss-Legendre over the part of the circle within the support.
double KernelWallSurface_1_m(const Eigen::Vector3d& x, double kernel_length_m, const RevolutionProfile& vessel,
                             double floor_m);

// The domain of ParticleVoidageOptions::laguerre_volume: the vessel (a
// straight cylinder about the z axis between floor_m and the top; throws
// std::invalid_argument where its radius changes there) from the floor plane
// to top_m (NaN: the plane through the highest sphere centre, nudged up by
// 1e-9 d).
LaguerreDomain LaguerreVesselDomain(const dem::ParticleArrays& particles, const RevolutionProfile& vessel,
                                    double floor_m, double top_m);

// The solid fraction phi_p of every particle on its neighbours' cells
// (ParticleVoidageOptions::laguerre_volume), W the cell volumes (size
// particles.size(), e.g. LaguerreCellVolumes_m3 over any domain), V the
// sphere volumes, K_pq = K_L(x_q - x_p); not clamped.
//   plain:    phi_p = sum_q K_pq V_q / sum_q K_pq W_q;
//   balanced: phi_p = sum_q K_pq s_q / sum_q K_pq s_q W_q / V_q, the weights
//             s > 0 solving s_p sum_q K_pq s_q = V_p (the symmetric
//             Sinkhorn-Knopp scaling of K to the marginals V: Sinkhorn &
//             Knopp 1967, "Concerning nonnegative matrices and doubly
//             stochastic matrices", Pacific J. Math. 21, 343, cited from
//             memory). With w_pq = s_p K_pq s_q / V_p, 1 / phi_p =
//             sum_q w_pq W_q / V_q: the w-average of the cells' specific
//             volumes, where sum_q w_pq = 1 (a proper average at each
//             particle) and sum_p V_p w_pq = V_q (each cell counted once,
//             in proportion to its solid). So a uniform packing gives its
//             fraction at every particle (as the plain ratio does), and the
//             particles' claimed volumes add up to the domain's exactly,
//             sum_p V_p / phi_p = sum_q W_q (the plain ratio misses it by a
//             few 1e-3 in phi where the cells are unequal, as at a wall:
//             tests/cfd/test_laguerre_cells.cpp).
// Both reproduce a uniform lattice exactly. *iterations (if given) gets the
// Sinkhorn-Knopp iterations (0 for plain). Throws std::invalid_argument on a
// size mismatch, L not > 0, or a W not > 0; std::runtime_error if the scaling
// does not converge (5000 iterations).
std::vector<double> LaguerreKernelSolidFraction(const dem::ParticleArrays& particles,
                                                const std::vector<double>& cell_volumes_m3, double kernel_length_m,
                                                bool balanced = true, int* iterations = nullptr);

// The column's cross-section mean voidage at each particle's height
// (docs/cfd.md "Session 16 (continued)"): 1 - (solid volume of all spheres in
// the slab |z - z_p| <= r_p, exact spherical segments) / (pi R(z_p)^2 x the
// slab's thickness), the slab clipped below at floor_m (NaN: not clipped)
// and above at the highest sphere top. The slab of one particle diameter is
// the axial reference's (MeasureBedVoidage's slabs of one d), centred on the
// particle instead of fixed: the voidage Eisfeld & Schnitzlein's (2001) wall
// factor and Mehta & Hawley's (1969) M are written with (the bed's
// cross-section mean, wall layer included). R is taken at z_p (a straight
// column is exact). Throws std::invalid_argument if a particle's slab is
// empty (centre below the floor).
std::vector<double> CrossSectionSlabVoidage(const dem::ParticleArrays& particles, const RevolutionProfile& vessel,
                                            double floor_m);

// eps_p of every particle (size particles.size()). Throws
// std::invalid_argument on invalid options.
std::vector<double> ParticleCentredVoidage(const dem::ParticleArrays& particles, const RevolutionProfile& vessel,
                                           const ParticleVoidageOptions& options);

}  // namespace demcal::cfd
