// Two-way CFD-DEM coupling (unresolved, volume-averaged, "model A").
//
// CfdDemCoupling owns a FlowSolver and refers to a dem::DemSystem (not owned;
// it must outlive the coupling). One coupling step:
//   1. map the particles onto the gas grid (VoidFractionMap): fluid fraction
//      eps per cell, and for every particle the drag coefficient beta_p of
//      the chosen law at the particle's eps and slip |u_f@p - v_p| (u_f from
//      the current gas field); the cell sums sum(w beta_p)/V_open and the
//      beta-weighted mean particle velocity go to the solver, which treats
//      the drag implicitly (semi-implicit coupling);
//   2. advance the gas one fluid step dt_f = N x dt_DEM (N = coupling_interval,
//      an integer >= 1);
//   3. force on each particle, held for the next N DEM steps, written into
//      particles().external_force_n:
//        F_p = beta_p (u_f@p - v_p) - V_p grad p@p
//      where u_f@p and grad p@p are interpolated from cell-centred values with
//      the particle's own mapping weights (the transpose of the mapping, so
//      the momentum the gas loses is what the particles gain, up to the time
//      level of u);
//   4. run N DEM steps; record the probes.
//
// Buoyancy: the gas pressure p includes the hydrostatic head (the solver
// carries eps rho g), so -V_p grad p contains the buoyancy -rho V_p g. The
// DEM core's AmbientAir (drag and buoyancy of still air) must therefore be
// off in a coupled run: the constructor throws if it is enabled.
//
// Units SI; positions in the DEM frame are the gas grid's frame.
#pragma once
#include <array>

#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "demcal/cfd/options.hpp"
#include "demcal/cfd/drag.hpp"
#include "demcal/cfd/grid.hpp"
#include "demcal/cfd/solver.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/dem/walls.hpp"

namespace demcal::cfd {

// ---- Void-fraction mapping ----------------------------------------------------

// divided: each particle's volume goes to the cells it overlaps, in
//   the proportion of its volume in each: per axis the exact spherical-cap
//   fraction on either side of the cell face, multiplied over the axes (exact
//   where one face cuts the sphere, a close approximation at cell edges and
//   corners; needs cells >= 1 particle diameter). Sharp: the bed's eps is not
//   smeared beyond the cells that hold it.
// trilinear (default): each particle's volume is distributed over the 8 cells
//   whose centres surround it with the cloud-in-cell weights
//   prod_d (1 - |x_d - x_c,d| / dx) (closed cells get nothing), normalised to
//   sum 1: smooths over one cell on each side.
// gaussian: weights exp(-|x - x_c|^2 / (2 sigma^2)) over the 27 cells
//   around the particle's cell, normalised to sum 1 (sigma: gaussian_sigma_m,
//   default dx / 2).
// Either way the solid volume mapped onto the grid equals the sum of the
// particle volumes to round-off. eps_c = 1 - V_solid,c / (kappa_c dx^3), then
// clamped to >= min_fluid_fraction (the clamp changes only the gas-side eps;
// VoidFractionMap reports how many cells were clamped). Cells should be >= 3
// particle diameters: the mapping smooths over about one cell, and with
// smaller cells single particles make eps jump between 0.3 and 1.
// All three: weights of closed cells are dropped and the rest renormalised.
// kernel: a smoothing kernel of its own length L
//   (kernel_length_m), independent of the cell: the product over the axes of
//   the 1-D biweight K(s) = 15/(16 L) (1 - (s/L)^2)^2, |s| < L (standard
//   deviation L/sqrt(7) per axis). A particle's weight in a cell is the
//   kernel's exact integral over the cell (closed-form antiderivative per
//   axis), times the cell's open fraction kappa for cut cells (the kernel
//   taken as uniform across one cell's open part), normalised to sum 1 over
//   the open cells. So the mapped solid volume is conserved to round-off,
//   and away from walls the mapped field is the cell average of one
//   continuous field sum_p V_p K(x - x_p) whatever the cell: refining the
//   grid changes the field's sampling, not the field (the grid independence
//   that Lethe's quadrature-centred method with its L2 smoothing length
//   gives; Geitani, Golshan & Blais 2023, Ind. Eng. Chem. Res. 62, 5394,
//   cited from memory). Cells may be smaller than a particle. Optional
//   reflection plane (kernel_reflect_below_m): kernel mass below it is
//   mirrored above it (method of images: the smoothed field does not leak
//   through a distributor plane the gas crosses but the particles do not).
enum class MappingMethod { kDivided, kTrilinear, kGaussian, kKernel };
// The registry of the mappings (options.hpp style): names feed the parser,
// the messages and the help texts.
inline constexpr std::array<NamedOption<MappingMethod>, 4> kMappingMethods{{
    {MappingMethod::kDivided, "divided", "each particle's volume to the cell of its centre"},
    {MappingMethod::kTrilinear, "trilinear", "volume shared among the 8 nearest cell centres (default)"},
    {MappingMethod::kGaussian, "gaussian", "Gaussian weights over the 27 cells around the particle (gaussian_sigma_m)"},
    {MappingMethod::kKernel, "kernel", "biweight kernel of its own half-width kernel_length_m (cells may be < d)"},
}};
// "divided", "trilinear", "gaussian" or "kernel"; throws std::invalid_argument.
MappingMethod ParseMappingMethod(std::string_view name);
std::string_view ToString(MappingMethod m);

struct MappingOptions {
  MappingMethod method = MappingMethod::kTrilinear;
  double gaussian_sigma_m = 0.0;    // 0: half a cell
  // kernel mapping: half-width L of the biweight kernel [m]; 0: 2 x the
  // largest particle diameter of the first Build.
  double kernel_length_m = 0.0;
  // kernel mapping: a horizontal plane (z [m]) the kernel is reflected at,
  // e.g. a fixed bed's floor; NaN: none.
  double kernel_reflect_below_m = std::numeric_limits<double>::quiet_NaN();
  // kernel mapping: a particle whose kernel reaches the vessel wall also
  // adds its radial image (r' = 2 R(z) - r) inside the vessel, so that the
  // kernel mass beyond the wall comes back next to the wall instead of being
  // spread over all the particle's cells by the renormalisation (off by
  // default).
  bool kernel_reflect_side_wall = false;
  // Clamp rule: eps below this (under-resolved clusters, tiny cut cells) is
  // raised to it. 0.3 lies below random close packing (0.36) so a resolved
  // packed bed is never clamped.
  double min_fluid_fraction = 0.3;
  // Particles above the top of the gas grid (thrown out of a spout into a
  // freeboard taller than the gas domain): false = error; true = they get no
  // stencil, no solid volume and no gas force until they fall back (the gas
  // above the domain is taken as still). Below or beside the grid is always
  // an error.
  bool ignore_above_top = false;
  bool IsValid(std::string* error) const;
};

class VoidFractionMap {
 public:
  static constexpr int kMaxStencil = 27;  // divided, trilinear, gaussian (kernel: stencil_capacity())
  // `open[c]` says whether cell c takes part (the solver's pressure cells).
  VoidFractionMap(const Grid& grid, std::vector<char> open, MappingOptions options);

  // Computes every particle's stencil and the cell solid volumes and eps.
  // Throws std::runtime_error naming the particle if it lies outside the grid
  // or has no open cell within its stencil.
  void Build(const dem::ParticleArrays& particles);

  // Cell fields (size grid.cell_count()).
  const std::vector<double>& solid_volume_m3() const { return solid_; }
  const std::vector<double>& fluid_fraction() const { return eps_; }  // clamped
  double MappedSolidVolume_m3() const;  // sum over cells (before clamping)
  double particle_volume_m3() const { return particle_volume_; }
  int clamped_cells() const { return clamped_; }

  // Stencil of particle i: cells and weights (sum 1).
  int stencil_size(std::size_t i) const { return count_[i]; }
  const std::size_t* stencil_cells(std::size_t i) const { return &cells_[i * stride_]; }
  const double* stencil_weights(std::size_t i) const { return &weights_[i * stride_]; }
  int stencil_capacity() const { return static_cast<int>(stride_); }
  double kernel_length_m() const { return kernel_length_; }
  // sum_c w_ic f_c for a cell-centred field.
  double Interpolate(std::size_t i, const std::vector<double>& f) const;
  Eigen::Vector3d Interpolate(std::size_t i, const std::vector<Eigen::Vector3d>& f) const;
  const Grid& grid() const { return *grid_; }
  const MappingOptions& options() const { return opt_; }

 private:
  void StencilOf(const Eigen::Vector3d& x, std::size_t i);
  const Grid* grid_;
  std::vector<char> open_;
  MappingOptions opt_;
  std::vector<std::size_t> cells_;
  std::vector<double> weights_;
  std::vector<int> count_;
  std::vector<double> radius_;
  std::size_t stride_ = kMaxStencil;  // stencil slots per particle
  double kernel_length_ = 0.0;       // kernel mapping: L in use
  std::vector<double> solid_, eps_;
  double particle_volume_ = 0.0;
  int clamped_ = 0;
};

// ---- Coupling ----------------------------------------------------------------

struct CouplingOptions {
  std::string drag_law = "gidaspow";  // MakeDragLaw names
  int coupling_interval = 5;          // N: dt_fluid = N x dt_DEM, integer >= 1 (reference paper: 5)
  MappingOptions mapping;
  bool pressure_gradient_force = true;  // -V_p grad p (contains buoyancy); off only for tests
  // Coarse graining (parcels of l^3 original particles, l = coarse_grain_ratio
  // >= 1, parcel diameter l d): the drag law is evaluated at the original
  // diameter d = d_parcel / l and multiplied by l^3, so the drag per unit
  // volume of bed is that of the original particles at the same fluid
  // fraction and slip (Sakai & Koshizuka 2009, Chem. Eng. Sci. 64, 533,
  // "coarse grain model"; Bierwisch et al. 2009, J. Mech. Phys. Solids 57, 10).
  // The pressure-gradient force -V_parcel grad p needs no factor. 1: none.
  double coarse_grain_ratio = 1.0;
  // How the particles' drag becomes the gas's cell drag field.
  // "particle" (default, as before): beta_p at the particle's interpolated
  // eps_p and slip u(x_p) - v_p, u from the cell (interstitial) velocities;
  // beta_c = sum w beta_p / (kappa V). "resistance": the slip from the
  // interpolated superficial velocity, U_s(x_p)/eps_p - v_p (the volume flux
  // kept at a bed's ends), and the cell field adds the particles' resistances
  // beta_p / eps_p^2 (pressure gradient per superficial velocity, what adds
  // up along a flow path): beta_c = eps_c^2 sum w beta_p / eps_p^2 / (kappa V),
  // so that a cell partly filled by a bed of voidage eps_b holds that bed's
  // resistance in proportion to its solid, not the far smaller drag of its
  // mean voidage (Ergun's gradient is convex in eps). Same as "particle"
  // where eps_p = eps_c and the flux is uniform. Reconstructed from the
  // model-A balance eps grad p = beta u (solver.hpp), no coefficient. The
  // particles' own drag force is beta_p (slip) in both.
  std::string drag_evaluation = "particle";
  // Wall-surface drag in the cut cells of a packed region (off by
  // default). Carman (1937) and Mehta & Hawley (1969; journal reference
  // Ind. Eng. Chem. Process Des. Dev. 8, 280 cited from memory, not re-read)
  // add the column wall's area to the bed's specific surface, S = 6 (1-eps)/d
  // + 4/D, which multiplies Ergun's viscous term by M^2 and its inertial term
  // by M, M = 1 + (4/D) d / (6 (1-eps)) = 1 + 2 d / (3 D (1-eps)): Eisfeld &
  // Schnitzlein's form (packed_bed.hpp) with A_w = M and B_w = 1.
  // Locally: a cut cell holding solid gets a_w = A_wall,c / (kappa V) (its
  // wall area per open volume, A_wall,c = dx^2 |sum of its faces' open-area
  // vectors|) in place of 4/D, M_c = 1 + a_w d / (6 (1-eps_c)), and beta_c
  // grows by Ergun's terms in Gidaspow's convention times (M_c^2 - 1) and
  // (M_c - 1): 150 mu (1-eps)^2 (M^2-1)/(eps d^2) + 1.75 rho (1-eps)(M-1)|u|/d,
  // |u| the cell's interstitial speed. Provenance: the S form is published
  // (Carman 1937 as tabulated in the nikitin-pro/whr-optimization-framework
  // wiki "PD Source Models"; Mehta & Hawley and Eisfeld & Schnitzlein's A_w
  // from the secondary sources of packed_bed.hpp), its cell-local use is our
  // reconstruction.
  bool wall_drag = false;
  // Where the wall-surface drag sits: "cell" (default, as above) or
  // "particle": each particle's kernel (particle_voidage_length_m) sees the
  // wall's area per domain volume a_w,p = KernelWallSurface_1_m
  // (particle_voidage.hpp; its cross-section mean is Carman's 4/D), M_p = 1 +
  // a_w,p d / (6 (1 - eps_p)), and the particle's resistance in the gas's
  // cell sum grows by the same Ergun terms x (M_p^2 - 1) and (M_p - 1) per
  // particle, V_p/(1-eps_p) x [150 mu (1-eps_p)^2 (M_p^2-1)/(eps_p d^2) + 1.75
  // rho (1-eps_p)(M_p-1)|u - v_p|/d], acting on the gas towards the wall at
  // rest (not a force on the particle); so the wall's friction follows the
  // particles next to it on any grid instead of the cut cells.
  std::string wall_drag_at = "cell";
  // The fluid fraction eps_p each particle's drag law sees (and, with
  // drag_evaluation "resistance", divides its resistance and slip by).
  // "interpolated" (default, as before): the cell field interpolated with the
  // particle's mapping weights. "centred": the particle's own packing,
  // ParticleCentredVoidage (particle_voidage.hpp): a biweight kernel of
  // half-width particle_voidage_length_m centred on the particle, over its
  // neighbours' volumes, divided by the kernel's mass inside the vessel (and
  // above particle_voidage_floor_m): independent of the gas cell, so that the
  // "resistance" sum of a bed is the sum of its particles' resistances at
  // their own packing on every grid.
  std::string particle_voidage = "interpolated";
  double particle_voidage_length_m = 0.0;  // 0: 2 x the largest particle diameter (first map)
  double particle_voidage_floor_m = std::numeric_limits<double>::quiet_NaN();
  bool particle_voidage_top_cut = false;   // ParticleVoidageOptions::cut_at_packing_top
  // "point" (default, as before): each neighbour's volume at its centre;
  // "sphere": spread over its sphere (ParticleVoidageOptions::spread_volume;
  // docs/cfd.md "Session 15"); "voronoi": each neighbour's sphere volume over
  // its radical-Voronoi (Laguerre) cell in the vessel, phi_p = sum K V / sum K W
  // (ParticleVoidageOptions::laguerre_volume, laguerre_cells.hpp; needs a
  // straight cylindrical vessel over the packing and particle_voidage_floor_m;
  // docs/cfd.md "Session 16"). Only with particle_voidage "centred".
  std::string particle_voidage_volume = "point";
  // docs/cfd.md "Session 16 (continued)", added. The voidage the wall term
  // of wall_drag_at "particle" is evaluated at: "particle" (default, as
  // before): the particle's eps_p; "slab": the column's cross-section mean
  // voidage over the slab of one particle diameter centred on the particle
  // (CrossSectionSlabVoidage, particle_voidage.hpp), the voidage Mehta &
  // Hawley's (1969) M = 1 + 2 d / (3 D (1 - eps)) and Eisfeld &
  // Schnitzlein's (2001) A_w, B_w are written with: M comes from the
  // hydraulic radius of the whole cross-section, eps d / (6 (1 - eps) M), the
  // wall's surface 4/D added to the particles' 6 (1 - eps) / d, both per bed
  // volume. The term is then V_p / (1 - eps_p) x [150 mu (1-e)^2 (M^2-1) /
  // (e d^2) + 1.75 rho (1-e)(M-1) |u - v_p| eps_p / (e d)] / e^2 with e the
  // slab voidage and M at it: the particle's share of the bed's volume stays
  // V_p / (1 - eps_p) (with "voronoi" its cell; the shares sum to the bed),
  // the slip the interstitial speed at e (the superficial speed / e). Needs
  // wall_drag, wall_drag_at "particle" and drag_evaluation "resistance".
  std::string wall_drag_voidage = "particle";
  // ParticleVoidageOptions::axial_length_m (the Laguerre estimate's
  // half-width along z; 0: particle_voidage_length_m). Only with
  // particle_voidage_volume "voronoi".
  double particle_voidage_axial_length_m = 0.0;
  // ParticleVoidageOptions::ends_apart_m (the floor and surface layers kept
  // apart from the rest, layer thickness in m; 0: off). Only with "voronoi".
  double particle_voidage_ends_m = 0.0;
  // ParticleVoidageOptions::laguerre_top (docs/cfd.md "Session 17"): the
  // surface cells' top, "centre" (default: the plane through the highest
  // centre) or "own" (each surface cell cut at its own sphere's top, under
  // the plane through the highest sphere top). Only with "voronoi".
  std::string particle_voidage_cell_top = "centre";
  // Probes, recorded after every coupling step: section-average pressure at
  // these heights, and the drop p(low) - p(high) between two sections (both
  // NaN: no drop recorded).
  std::vector<double> probe_heights_m;
  double drop_low_m = std::numeric_limits<double>::quiet_NaN();
  double drop_high_m = std::numeric_limits<double>::quiet_NaN();
  int probe_every = 1;  // record every this many coupling steps
  // Every this many coupling steps (at the start of the step, before the
  // mapping) the DEM particles are reordered by position
  // (dem::DemSystem::SortSpatially): a cost parameter (memory locality in a
  // bed that mixes); the physics is the same up to the order of sums. 0: never.
  int sort_every_steps = 0;
  bool IsValid(std::string* error) const;
};

struct ProbeSample {
  double time_s = 0.0;
  double inlet_velocity_m_s = 0.0;
  std::vector<double> section_pressure_pa;  // one per probe height
  double pressure_drop_pa = std::numeric_limits<double>::quiet_NaN();
};

// Wall-clock seconds spent per part (accumulated).
struct CouplingTimings {
  double mapping_s = 0.0;     // stencils, solid volume, eps
  double drag_s = 0.0;        // beta_p per particle, cell drag fields, particle forces
  double gas_solve_s = 0.0;   // FlowSolver::step, split below
  double gas_predictor_s = 0.0;       // of which: momentum predictor
  double gas_matrix_s = 0.0;          //   pressure matrix and multigrid refresh
  double gas_pressure_solve_s = 0.0;  //   pressure PCG
  double gas_projection_s = 0.0;      //   correction, divergence check, turbulence
  double dem_s = 0.0;         // N DEM steps
  long fluid_steps = 0;
  double total_s() const { return mapping_s + drag_s + gas_solve_s + dem_s; }
};

// The Carman / Mehta & Hawley wall term of one particle (CouplingOptions::
// wall_drag_at "particle"; Mehta & Hawley 1969, M = 1 + a_w d / (6 (1 - e)),
// a_w = 4/D over a column's cross-section, Carman 1937's specific surface;
// the Ergun terms (Ergun 1952, 150 and 1.75) x (M^2 - 1) and (M - 1)):
// V_p / (1 - eps_p) x [150 mu (1-e)^2 (M^2-1) / (e d^2) + 1.75 rho (1-e)(M-1)
// slip / d], e the voidage the term is evaluated at (eps_p, or the slab
// voidage with wall_drag_voidage "slab"), eps_p the particle's own (its
// volume share V_p / (1 - eps_p)), slip the interstitial speed at e. The
// resistance form divides it by e^2 (docs/cfd.md "Session 16 (continued)").
double CarmanWallResistance(double e, double eps_p, double a_w_1_m, double diameter_m, double particle_volume_m3,
                            double viscosity_pa_s, double density_kg_m3, double slip_m_s);

class CfdDemCoupling {
 public:
  // Throws std::invalid_argument on invalid options, an unknown drag law, or
  // AmbientAir enabled in the DEM system. The DEM system must be Setup().
  CfdDemCoupling(FlowSolver solver, dem::DemSystem& dem, CouplingOptions options);

  // One coupling step (see the file comment). Throws std::runtime_error if the
  // fluid step exceeds the convective limit (Courant number > 1).
  StepReport Step();
  void Run(int coupling_steps) {
    for (int s = 0; s < coupling_steps; ++s) Step();
  }
  // Gas only, particles held where they are (frozen or not): maps, steps the
  // gas at a fixed dt (solver's stable step at the start) re-evaluating beta_p
  // from the current slip each step, until max|du| <= tolerance max|u|.
  // Particle forces are computed at the end (not applied by any DEM step).
  SteadyReport SolveGasWithParticlesFixed(double tolerance, int max_steps);
  // One gas step of dt through particles held where they are (the frozen
  // bed of `demcal gci --bed`): beta_p re-evaluated from the current slip,
  // then the gas stepped; no DEM step, no particle force. Call MapParticles()
  // once before the first.
  StepReport StepGasWithParticlesFixed(double dt);

  // Steps 1 and 3 on their own.
  void MapParticles();
  void ComputeParticleForces();

  double fluid_time_step_s() const { return dem_->config().time_step_s * opt_.coupling_interval; }
  FlowSolver& solver() { return solver_; }
  const FlowSolver& solver() const { return solver_; }
  const VoidFractionMap& map() const { return map_; }
  const DragLaw& drag_law() const { return *law_; }
  const CouplingOptions& options() const { return opt_; }
  dem::DemSystem& dem() { return *dem_; }
  long coupling_steps() const { return steps_; }
  // The solver's turbulence model, "laminar" or "k_epsilon" (stated in every
  // output: probe CSV comment, demcal fixed-bed).
  std::string_view turbulence_model() const { return solver_.turbulence_model(); }

  // Per-particle results of the last ComputeParticleForces.
  const std::vector<double>& particle_beta_n_s_m() const { return beta_p_; }
  const std::vector<Eigen::Vector3d>& drag_force_n() const { return drag_f_; }
  const std::vector<Eigen::Vector3d>& pressure_force_n() const { return press_f_; }
  const std::vector<Eigen::Vector3d>& fluid_velocity_at_particles_m_s() const { return u_at_p_; }
  // particle_voidage "centred": each particle's voidage of the last map (else empty).
  const std::vector<double>& particle_centred_voidage() const { return eps_p_; }

  // Probes.
  void RecordProbes();
  const std::vector<ProbeSample>& probe_samples() const { return samples_; }
  // CSV: time_s,inlet_velocity_m_s,p_at_<z>m_pa...,pressure_drop_pa; a
  // comment line states the drag law, mapping, interval and turbulence model.
  void WriteProbesCsv(const std::string& path) const;
  // Frictional pressure drop: p(low) - p(high) - rho |g_z| (high - low), i.e.
  // without the gas's own hydrostatic head.
  double FrictionalPressureDrop(double z_low_m, double z_high_m) const;

  // Checkpoint of the coupled state: <prefix>.dem.h5 (dem::WriteCheckpoint)
  // and <prefix>.gas.h5 (gas fields, time, coupling step count, per-particle
  // drag coefficients; drag law, interval and mapping names, which reading
  // checks; with k-epsilon also k and epsilon, and the turbulence model name,
  // which reading checks too). ReadCheckpoint expects a coupling built the same way.
  void WriteCheckpoint(const std::string& prefix) const;
  void ReadCheckpoint(const std::string& prefix);

  const CouplingTimings& timings() const { return timings_; }

 private:
  void EvaluateDragCoefficients();
  void EvaluateParticleDrag(const std::vector<Eigen::Vector3d>& u_cell, const std::vector<double>& eps,
                            std::vector<double>& eps_at_p);
  void AddWallDrag(const std::vector<double>& eps, std::vector<double>& beta) const;
  FlowSolver solver_;
  dem::DemSystem* dem_;
  CouplingOptions opt_;
  bool resistance_drag_ = false;  // drag_evaluation == resistance (options.hpp), decided once
  bool centred_voidage_ = false;  // particle_voidage == centred, decided once
  std::vector<double> eps_p_;     // centred: every particle's own voidage (MapParticles)
  double eps_p_length_m_ = 0.0;   // centred: the kernel half-width in use
  std::vector<double> wall_aw_p_; // wall_drag_at particle: a_w,p [1/m] (MapParticles)
  std::vector<double> wall_eps_p_; // wall_drag_voidage slab: the slab voidage at each particle (MapParticles)
  std::unique_ptr<DragLaw> law_;
  VoidFractionMap map_;
  std::vector<double> beta_p_;
  std::vector<Eigen::Vector3d> drag_f_, press_f_, u_at_p_;
  std::vector<double> wall_area_m2_;  // per cell: wall area inside it (cut cells; wall_drag)
  std::vector<ProbeSample> samples_;
  CouplingTimings timings_;
  long steps_ = 0;
  bool fluid_fraction_initialized_ = false;  // first mapping: no d(eps)/dt
};

// DEM wall matching the gas vessel: a RevolutionWall with the same profile
// points, so particles and gas see the same geometry.
std::unique_ptr<dem::RevolutionWall> MakeRevolutionWall(int material, const RevolutionProfile& profile,
                                                        std::string name = "vessel");

}  // namespace demcal::cfd
