// DemSystem: particles, rigid clumps, walls, the contact law and the time
// integrator (velocity Verlet for translation; for spheres the same for
// rotation; clumps carry angular momentum and a quaternion). One Step()
// advances dt. Forces from outside (gas drag) enter through
// particles().external_force_n / external_torque_n_m or a body-force hook.
#pragma once
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "demcal/dem/contact_law.hpp"
#include "demcal/dem/materials.hpp"
#include "demcal/dem/neighbor_list.hpp"
#include "demcal/dem/contact_math.hpp"
#include "demcal/dem/particles.hpp"
#include "demcal/dem/walls.hpp"

namespace demcal::dem {

// Ambient still air acting on free particles: drag from the standard sphere
// drag curve (Schiller & Naumann 1933 for Re < 1000, C_d = 0.44 above) and
// buoyancy. Off by default: the bench-test baseline is "no air".
struct AmbientAir {
  bool enabled = false;
  double density_kg_m3 = 1.205;       // dry air at 20 C, 1 atm
  double viscosity_pa_s = 1.81e-5;
  double drag_multiplier = 1.0;       // 1 = standard curve
};

struct DemConfig {
  double time_step_s = 0;  // required
  Vec3 gravity_m_s2 = Vec3(0, 0, -9.81);
  double skin_m = 0;       // 0: 0.1 x the largest diameter
  ContactLawConfig law;
  AmbientAir air;
  // Time-step rules: error above these, warning above half of them.
  double max_fraction_of_rayleigh = 0.3;
  double min_steps_per_collision = 10;
  double check_impact_speed_m_s = 2.0;  // for Hertz collision times
  // Divergence guard (docs/dem.md "Divergence guard"): every guard_every_steps
  // steps (0: never) Step() throws DivergenceError when a particle's position
  // or velocity is not finite or its speed exceeds max_speed_m_s. 0 = the
  // contact-resolution bound r_min / dt: a particle that moves its own radius
  // in one step can pass into or through a neighbour or a wall before any
  // contact force acts, so nothing after it is a resolved DEM solution.
  double max_speed_m_s = 0;
  int guard_every_steps = 50;
};

struct TimeStepReport {
  double rayleigh_time_s = 0;      // smallest over particle materials
  double collision_time_s = 0;     // smallest over pairs in use
  double percent_of_rayleigh = 0;
  double steps_per_collision = 0;
  std::vector<std::string> warnings;
};

// Rayleigh time of a sphere (Li, Xu & Thornton, Powder Technol. 160 (2005)
// 219, Eq. 18): t_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766), G = Y/(2(1+nu)).
double RayleighTime_s(double radius_m, double density_kg_m3, double young_modulus_pa, double poisson_ratio);

struct Clump {
  Vec3 position_m = Vec3::Zero();      // centre of mass
  Vec3 velocity_m_s = Vec3::Zero();
  Quat orientation = Quat::Identity();
  Vec3 angular_momentum = Vec3::Zero();  // world frame, kg m^2/s
  double mass_kg = 0;
  Vec3 inertia_body_kg_m2 = Vec3::Zero();  // principal moments (body frame is principal)
  std::vector<int> members;
  std::vector<Vec3> offsets_body_m;
  Vec3 force_n = Vec3::Zero(), torque_n_m = Vec3::Zero();
  Vec3 AngularVelocity() const {
    const Mat3 r = orientation.toRotationMatrix();
    return r * (r.transpose() * angular_momentum).cwiseQuotient(inertia_body_kg_m2);
  }
};

class DemSystem {
 public:
  explicit DemSystem(DemConfig cfg);

  MaterialTable& materials() { return materials_; }
  const MaterialTable& materials() const { return materials_; }
  ParticleArrays& particles() { return p_; }
  const ParticleArrays& particles() const { return p_; }
  const std::vector<Clump>& clumps() const { return clumps_; }
  std::vector<Clump>& clumps() { return clumps_; }
  const DemConfig& config() const { return cfg_; }
  // The divergence guard's bound (no effect on the physics); 0: r_min / dt.
  void set_max_speed_m_s(double v) { cfg_.max_speed_m_s = v; }
  const ContactLaw& law() const { return law_; }
  const NeighborList& neighbor_list() const { return nl_; }

  int AddWall(std::unique_ptr<Wall> wall);
  Wall& wall(int i) { return *walls_[i]; }
  int num_walls() const { return static_cast<int>(walls_.size()); }

  // Rigid clump of touching or separate spheres, given by centres and radii
  // relative to any origin; placed with its centre of mass at `position`.
  int AddClump(const std::vector<Vec3>& sphere_centres_m, const std::vector<double>& radii_m, double density_kg_m3,
               int material, const Vec3& position_m, const Quat& orientation = Quat::Identity());

  void SetBodyForceHook(std::function<void(ParticleArrays&, double time_s)> hook) { hook_ = std::move(hook); }

  // Checks materials and coefficients, derives the contact constants, checks
  // the time step (throws TimeStepError with the percentage and the fix),
  // builds the neighbour list and computes the initial forces. Call after
  // adding particles, walls and materials; again after changing them.
  TimeStepReport Setup();
  void Step();
  void Run(long steps) {
    for (long s = 0; s < steps; ++s) Step();
  }

  // Reorders the particles: slot k takes the particle of slot order[k]
  // (a permutation of 0..N-1; throws std::invalid_argument otherwise). The
  // particle arrays, the neighbour list with its contact histories, the wall
  // contact histories and the clump members follow, so the dynamics are the
  // same up to the order of floating-point sums. Anything a caller keeps by
  // slot must be remapped (ParticleArrays::id is the stable identity).
  void Reorder(const std::vector<std::size_t>& order);
  // Reorders the particles by the cell of the neighbour-list size they lie
  // in (cells numbered x fastest, then y, then z), so that particles close
  // in space are close in memory: the pair loop reads its neighbours' data.
  // Ties keep their order: deterministic. Returns false (nothing done) when
  // the order is already that one. Measured on the full-scale spouted bed
  // (docs/performance.md): a random order costs 1.7x the DEM time of a
  // sorted one, and a spouting bed drifts towards it as it mixes.
  bool SortSpatially();

  double time_s() const { return time_s_; }
  long step_count() const { return step_; }
  double KineticEnergy_j() const;
  double ElasticEnergy_j() const;  // normal and tangential springs of all pair and wall contacts
  double PotentialEnergy_j() const; // gravity
  Vec3 LinearMomentum() const;
  Vec3 AngularMomentum() const;     // about the origin
  double MaxSpeed_m_s() const;
  // The divergence guard's speed bound (m/s): max_speed_m_s or r_min / dt.
  double SpeedBound_m_s() const;
  // Throws DivergenceError (particle, step, time, likely cause) when a
  // particle is not finite or faster than SpeedBound_m_s(). Step() calls it
  // every guard_every_steps steps.
  void CheckDivergence() const;

  // Checkpoint access (io.cpp).
  NeighborList& mutable_neighbor_list() { return nl_; }
  std::vector<ContactHistory>& wall_history() { return wall_history_; }
  void RestoreTime(double t, long step) {
    time_s_ = t;
    step_ = step;
  }
  void RebuildFromCheckpoint();  // recomputes forces after a restore, keeping the list

 private:
  // Contact and body forces; with kick, also the closing half kick of the
  // free particles (fused into the same pass over the particles).
  void ComputeForces(bool kick);
  template <NormalModel kNormal, RollingModel kRolling>
  void ForcePass(bool kick);
  void UpdateWallCandidates();
  void UpdatePartition();
  int ForceParts() const;
  void UpdateClumpMembers();
  void KickHalf();
  void KickHalfClumps();
  std::vector<double> ReferenceRadii() const;
  // Setup()'s time-step check: the critical times, then the limits.
  TimeStepReport CriticalTimes(const std::vector<double>& ref_r, std::string& worst_pair) const;
  void CheckTimeStep(TimeStepReport& rep, const std::string& worst_pair) const;

  DemConfig cfg_;
  MaterialTable materials_;
  ContactLaw law_;
  ParticleArrays p_;
  std::vector<Clump> clumps_;
  std::vector<std::unique_ptr<Wall>> walls_;
  std::vector<int> wall_facet_offset_;
  int total_wall_facets_ = 0;
  std::vector<ContactHistory> wall_history_;  // N x total_wall_facets_
  std::vector<uint8_t> near_static_wall_;     // per particle, from the last list rebuild
  bool any_moving_wall_ = false;
  NeighborList nl_;
  // Force pass split into contiguous row ranges, one per thread (UpdatePartition).
  std::vector<std::size_t> part_begin_;          // parts + 1 row boundaries
  std::vector<std::size_t> spill_lo_, spill_hi_; // j range a part writes into its spill buffers
  std::vector<std::vector<Vec3>> spill_force_, spill_torque_;
  std::vector<std::vector<int>> touching_;  // per part: list entries of the current row that touch
  std::function<void(ParticleArrays&, double)> hook_;
  double time_s_ = 0;
  long step_ = 0;
  bool ready_ = false;
  TimeStepReport time_step_report_;  // from Setup(), for the divergence guard's message
};

}  // namespace demcal::dem
