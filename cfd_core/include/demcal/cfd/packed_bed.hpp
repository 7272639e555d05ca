// Packed beds in a cylinder: pouring with the DEM core, measuring voidage,
// Ergun's equation, and the whole `demcal fixed-bed` run.
//
// Reference spheres: the reference case's ABS (d = 2.93 mm, rho = 1053
// kg/m3); contact for the pour: linear spring-dashpot with K from Young's
// modulus 5 MPa (hooke convention, about 1,050 N/m, as the bench tests), e =
// 0.3 (strong damping so the bed settles fast), mu_s = 0.5 pp and pw, no
// rolling resistance. The pour only has to give a random packing: its
// voidage is measured and reported, never assumed.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/dem/system.hpp"

namespace demcal::cfd {

struct ReferenceSpheres {
  static constexpr double diameter_m = 2.93e-3;
  static constexpr double density_kg_m3 = 1053.0;
  static constexpr double young_modulus_pa = 5.0e6;
  static constexpr double poisson_ratio = 0.35;
};

// Air at 20 C, 1 atm (the reference case's values).
struct ReferenceAir {
  static constexpr double density_kg_m3 = 1.205;
  static constexpr double viscosity_pa_s = 1.81e-5;
};

struct PackingOptions {
  double column_diameter_m = 0.0;  // required, >= 4 particle diameters
  double floor_height_m = 0.0;     // z of the bed's supporting plane (a DEM wall only; gas passes)
  int particle_count = 0;          // required, >= 1
  double particle_diameter_m = ReferenceSpheres::diameter_m;
  double particle_density_kg_m3 = ReferenceSpheres::density_kg_m3;
  double young_modulus_pa = ReferenceSpheres::young_modulus_pa;
  double restitution = 0.3;
  double friction = 0.5;           // pp and pw sliding friction (poured, loose random packing)
  double time_step_s = 2.5e-5;     // 21 % of the Rayleigh time of the reference sphere (limit 30 %), 11 steps per contact
  double initial_fall_speed_m_s = 0.0;  // downward launch speed of the lattice
  double max_settle_time_s = 1.0;  // the pour stops earlier once at rest
  double rest_speed_m_s = 0.02;    // "at rest": every particle slower than this
  std::uint32_t seed = 2026;
  bool IsValid(std::string* error) const;
};

struct PackingReport {
  double settle_time_s = 0.0;
  double max_speed_m_s = 0.0;
  double bed_top_m = 0.0;  // highest particle top
};

// Builds a DemSystem (materials "particle" and "wall"; walls: the cylinder
// from `vessel` via MakeRevolutionWall and the floor plane), places the
// particles on a jittered lattice above the floor, lets them fall and settle
// under gravity. Particles are left free (callers freeze them if needed).
// Throws std::invalid_argument on bad options.
std::unique_ptr<dem::DemSystem> PackCylinderBed(const RevolutionProfile& vessel, const PackingOptions& options,
                                                PackingReport* report = nullptr);

// Volume of the particles inside the horizontal slab [z0, z1] (spheres cut
// exactly by the two planes) [m3].
double SolidVolumeInSlab_m3(const dem::ParticleArrays& particles, double z0_m, double z1_m);

// Voidage of a packed bed in a cylinder of radius R: measured in the core
// slab [floor + 2 d, top - 2 d] (top = highest particle top), away from the
// loose ends: eps = 1 - V_s(slab) / (pi R^2 (slab height)). Includes the
// wall region (the whole cross-section). The equivalent bed height is the
// height at this voidage holding all the solid: H = V_s,total / (pi R^2 (1 - eps)).
//
// The axial profile: the bed from the floor to its top cut into slabs of one
// particle diameter (the last one shorter), each slab's voidage measured
// exactly over the whole cross-section (SolidVolumeInSlab_m3). The end
// layers are looser than the core (a flat floor orders the first layer; the
// surface is rough by a diameter), and in a short bed they hold a good part
// of the solid, which a reference at the core voidage ignores.
struct AxialSlab {
  double z_low_m = 0.0, z_high_m = 0.0, voidage = 0.0;
};
struct BedVoidage {
  double voidage = 0.0;
  double bed_height_m = 0.0;      // equivalent height, above the floor
  double slab_low_m = 0.0, slab_high_m = 0.0;
  double solid_volume_m3 = 0.0;   // all particles
  std::vector<AxialSlab> axial;   // floor to top, slabs of one diameter
};
BedVoidage MeasureBedVoidage(const dem::ParticleArrays& particles, double column_radius_m, double floor_height_m);

// Exact solid volume of the particles in every cell of `grid` [m3]
// (the packing's true local voidage, against which a mapping is
// judged): a sphere's volume in a cell is the integral over z of the area of
// its cross-section disc cut by the cell's x-y square (closed form,
// disc_rectangle_area), by 12-point Gauss-Legendre quadrature in z on each
// of 4 sub-intervals of the sphere's z-range inside the cell; each sphere's
// cell volumes are then scaled so that they sum to its exact volume (the
// quadrature error, < 1e-4 relative, only redistributes). Spheres must lie
// inside the grid; the vessel wall is not used (particles inside a vessel are
// inside its open volume).
std::vector<double> CellSolidVolume_m3(const Grid& grid, const dem::ParticleArrays& particles);

// Ergun (1952): dp/L = 150 mu (1-eps)^2 U / (eps^3 d^2) + 1.75 rho (1-eps) U^2 / (eps^3 d) [Pa/m].
double ErgunPressureGradient_pa_m(double voidage, double diameter_m, double density_kg_m3, double viscosity_pa_s,
                                  double superficial_velocity_m_s);

// Eisfeld & Schnitzlein (2001), Chem. Eng. Sci. 56, 4321-4329: wall-corrected
// packed-bed pressure drop, fitted to about 2,300 measurements (D/d 1.6-250):
//   Psi = dp/L d eps^3 / (rho U^2 (1-eps)) = K1 A_w^2 (1-eps)/Re + A_w/B_w
//   A_w = 1 + 2 / (3 (D/d) (1-eps)),  B_w = [k1 (d/D)^2 + k2]^2,  Re = rho U d / mu
// with the sphere constants K1 = 154, k1 = 1.15, k2 = 0.87 [Pa/m]. Provenance:
// formula and constants as quoted by two independent secondary sources (an
// Ergun/Eisfeld comparison page that tabulates the paper's Tables 2-3, and a
// packed-bed calculator); the original paper was not read here, so the
// equation numbers are not given. Checked in tests against that page's
// figures (+46.0 % over Ergun at D/d = 5, eps = 0.40, Re/(1-eps) = 10).
double EisfeldSchnitzleinPressureGradient_pa_m(double voidage, double diameter_m, double column_diameter_m,
                                               double density_kg_m3, double viscosity_pa_s,
                                               double superficial_velocity_m_s);
// The wall's effect on the drop as Eisfeld & Schnitzlein correlated it: their
// gradient at D/d over their own infinite-bed gradient (A_w = 1, B_w = k2^2)
// at the same voidage and Re; multiplies Ergun's drop to give a
// wall-corrected Ergun reference (-> 1 as D/d -> infinity; 1.11 viscous and
// 1.05 inertial at D/d = 20, eps = 0.40).
double EisfeldSchnitzleinWallFactor(double voidage, double diameter_m, double column_diameter_m,
                                    double density_kg_m3, double viscosity_pa_s, double superficial_velocity_m_s);

// Ergun over the axial profile, the slabs taken as layers in series: the gas
// passes them one after the other, so their drops add, each at its own
// voidage (the resistance of a layered bed; Ergun's correlation itself is for
// a uniform bed, so applying it per slab of one diameter is an ASSUMED
// extension, stated wherever the figure is used). With wall_corrected each
// slab's gradient is multiplied by EisfeldSchnitzleinWallFactor at that
// slab's voidage. [Pa]
double AxialProfileErgun_pa(const std::vector<AxialSlab>& slabs, double diameter_m, double column_diameter_m,
                            double density_kg_m3, double viscosity_pa_s, double superficial_velocity_m_s,
                            bool wall_corrected);

// Gas grid for a bed in a cylinder: cubic cells of cell_size_m, nx = ny =
// ceil(D / dx) + 2, the floor on a cell face with 2 layers of plenum below it
// (the inlet is the grid bottom), and whole layers up to at least top_m.
Grid CylinderBedGrid(double column_diameter_m, double floor_height_m, double top_m, double cell_size_m);

// `demcal fixed-bed`.
struct FixedBedOptions {
  double column_diameter_m = 0.0;        // required
  double bed_height_m = 0.0;             // required: target height (particle count from voidage 0.40)
  double superficial_velocity_m_s = 0.0; // required, > 0
  double particle_diameter_m = ReferenceSpheres::diameter_m;
  double particle_density_kg_m3 = ReferenceSpheres::density_kg_m3;
  double gas_density_kg_m3 = ReferenceAir::density_kg_m3;
  double gas_viscosity_pa_s = ReferenceAir::viscosity_pa_s;
  std::string drag_law = "gidaspow";
  MappingMethod mapping = MappingMethod::kTrilinear;
  std::string turbulence_model = "laminar";  // SolverOptions::turbulence_model: laminar | k_epsilon
  double cell_size_m = 0.0;              // 0: 3 particle diameters; must be >= 3 d (kernel mapping: >= d / 2)
  // kernel mapping only: half-width of the smoothing kernel [m] (0: 2 d);
  // the kernel is reflected at the bed's floor.
  double kernel_length_m = 0.0;
  std::string cut_faces = "closed";      // SolverOptions::cut_faces: closed (default) | open
  std::string face_drag = "mean";        // SolverOptions::face_drag: mean (default) | series
  std::string drag_evaluation = "particle";  // CouplingOptions::drag_evaluation: particle (default) | resistance
  bool wall_drag = false;                    // CouplingOptions::wall_drag (Carman / Mehta & Hawley wall surface)
  // CouplingOptions::particle_voidage: interpolated (default) | centred (the
  // particle's own packing, kernel half-width particle_voidage_length_m, 0: 2 d;
  // the floor and the column wall bound it).
  std::string particle_voidage = "interpolated";
  double particle_voidage_length_m = 0.0;
  bool particle_voidage_top_cut = false;
  std::string particle_voidage_volume = "point";  // CouplingOptions::particle_voidage_volume: point | sphere | voronoi
  std::string wall_drag_at = "cell";         // CouplingOptions::wall_drag_at: cell (default) | particle
  std::string wall_drag_voidage = "particle";  // CouplingOptions::wall_drag_voidage: particle (default) | slab
  double particle_voidage_axial_length_m = 0.0;  // CouplingOptions::particle_voidage_axial_length_m (voronoi; 0: L)
  double particle_voidage_ends_m = 0.0;  // CouplingOptions::particle_voidage_ends_m (voronoi; 0: off)
  std::string particle_voidage_cell_top = "centre";  // CouplingOptions::particle_voidage_cell_top (voronoi): centre | own
  double min_fluid_fraction = 0.3;           // MappingOptions::min_fluid_fraction (the clamp of the mapped eps)
  bool kernel_reflect_side_wall = false;     // MappingOptions::kernel_reflect_side_wall
  std::uint32_t seed = 2026;
  double steady_tolerance = 1e-6;
  int max_gas_steps = 5000;
  std::string fields_prefix;             // non-empty: write <prefix>.h5/.xmf (HDF5 + XDMF)
  bool IsValid(std::string* error) const;
};

struct FixedBedResult {
  double pressure_drop_pa = 0.0;   // frictional drop across the bed (sections 1.5 cells outside it)
  double bed_voidage = 0.0;        // MeasureBedVoidage
  double ergun_pa = 0.0;           // Ergun gradient at bed_voidage x bed_height_m
  double wall_factor = 1.0;        // EisfeldSchnitzleinWallFactor at bed_voidage, D/d, U
  double ergun_wall_corrected_pa = 0.0;      // ergun_pa x wall_factor
  double eisfeld_schnitzlein_pa = 0.0;       // their correlation itself x bed_height_m
  // References over the bed's axial voidage profile (AxialProfileErgun_pa):
  // plain and wall-corrected. They differ from the two above by the loose
  // end layers, most in short beds.
  double ergun_axial_pa = 0.0;
  double ergun_axial_wall_corrected_pa = 0.0;
  std::vector<AxialSlab> axial_voidage;  // the profile they rest on (BedVoidage::axial)
  double particle_reynolds_number = 0.0;     // rho U d / mu (superficial)
  double bed_height_m = 0.0;
  double section_low_m = 0.0, section_high_m = 0.0;
  double cell_size_m = 0.0;
  int cells_across = 0;            // column diameter / cell size, rounded down
  double kernel_length_m = 0.0;    // kernel mapping: the L used (0 otherwise)
  // The particle kernel's half-width used by the centred voidage and the
  // wall drag at the particles (0 when neither is on).
  double particle_voidage_length_m = 0.0;
  // Open z-face area of the middle bed layer over the column's cross-section
  // (1 with open cut faces up to the sliver faces; < 1 with closed ones).
  double open_area_fraction = 0.0;
  int particle_count = 0;
  int clamped_cells = 0;
  double mapped_solid_volume_relative_error = 0.0;
  bool converged = false;
  int gas_steps = 0;
  double pack_time_s = 0.0, gas_time_s = 0.0;  // wall clock
  std::string drag_law, turbulence_model;
};

// Packs (PackCylinderBed), freezes the particles, solves the steady gas flow
// through them (CfdDemCoupling::SolveGasWithParticlesFixed; gravity on, the
// gas hydrostatic head removed from the reported drop). Throws
// std::invalid_argument on bad options.
FixedBedResult RunFixedBed(const FixedBedOptions& options);
// The same bed (packed once) at several superficial velocities, in order
// (each steady solve starts from the previous one); options'
// superficial_velocity_m_s is ignored. Fields (if asked) are written once per
// velocity into the same series.
std::vector<FixedBedResult> RunFixedBed(const FixedBedOptions& options, const std::vector<double>& velocities_m_s);

// The two halves of RunFixedBed, so that one packing serves several grids,
// mappings or solver options (bench/fixed_bed_table.cpp): PackFixedBed pours
// and freezes the bed of `options` (column, height, particles, seed);
// SolveFixedBed solves the gas through it with `options`' gas, grid and
// mapping (its column, particle and seed fields must be the packing's).
struct PackedFixedBed {
  std::unique_ptr<dem::DemSystem> system;
  PackingReport packing;
  BedVoidage voidage;
  double pack_time_s = 0.0;
  double column_diameter_m = 0.0, particle_diameter_m = 0.0;
};
PackedFixedBed PackFixedBed(const FixedBedOptions& options);
std::vector<FixedBedResult> SolveFixedBed(PackedFixedBed& bed, const FixedBedOptions& options,
                                          const std::vector<double>& velocities_m_s);

}  // namespace demcal::cfd
