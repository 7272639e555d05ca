// Particle storage: structure of arrays. Each per-particle quantity is one
// contiguous std::vector, indexed by the particle's slot (0..size()-1), so
// the hot loops stream through memory and a later MPI domain decomposition
// can migrate slots. Positions in m, velocities in m/s, angular velocities
// in rad/s, forces in N, torques in N m.
#pragma once
#include <cstdint>
#include <vector>

#include "demcal/dem/types.hpp"

namespace demcal::dem {

// Below this many particles the loops run serially (thread start-up costs more).
inline constexpr std::size_t kParallelMin = 2048;

// Runs fn(i) for i in [0, n): OpenMP static schedule above kParallelMin,
// plain loop below (an OpenMP region costs microseconds even when disabled,
// which dominates the single-particle bench tests).
template <class F>
inline void ParallelFor(std::size_t n, F&& fn) {
  if (n > kParallelMin) {
#pragma omp parallel for schedule(static)
    for (std::size_t i = 0; i < n; ++i) fn(i);
  } else {
    for (std::size_t i = 0; i < n; ++i) fn(i);
  }
}

struct ParticleArrays {
  // State integrated in time.
  std::vector<Vec3> position_m;
  std::vector<Vec3> velocity_m_s;
  std::vector<Vec3> angular_velocity_rad_s;
  // Accumulated each step by contacts and body forces.
  std::vector<Vec3> force_n;
  std::vector<Vec3> torque_n_m;
  // Set by couplings (gas drag, user hooks); added to force/torque each step
  // and left untouched by the DEM core.
  std::vector<Vec3> external_force_n;
  std::vector<Vec3> external_torque_n_m;
  // Constant properties.
  std::vector<double> radius_m;
  std::vector<double> mass_kg;
  std::vector<double> inertia_kg_m2;   // moment of inertia of the sphere about its centre
  std::vector<double> contact_mass_kg; // mass used in the contact damping (clump mass for clump members)
  std::vector<int32_t> material;       // index into the material table
  std::vector<int32_t> clump;          // -1: free sphere; else the clump it belongs to
  std::vector<uint8_t> frozen;         // 1: not integrated (fixed beds, supports)
  std::vector<int64_t> id;             // stable identity across reorderings

  std::size_t size() const { return position_m.size(); }

  // Adds a free sphere at rest; returns its slot.
  std::size_t AddSphere(const Vec3& position, double radius_m_, double density_kg_m3, int32_t material_id,
                        const Vec3& velocity = Vec3::Zero()) {
    if (!(radius_m_ > 0.0)) throw SetupError("particle radius_m = " + std::to_string(radius_m_) + ": must be > 0");
    if (!(density_kg_m3 > 0.0))
      throw SetupError("particle density_kg_m3 = " + std::to_string(density_kg_m3) + ": must be > 0");
    const double m = density_kg_m3 * SphereVolume_m3(radius_m_);
    position_m.push_back(position);
    velocity_m_s.push_back(velocity);
    angular_velocity_rad_s.push_back(Vec3::Zero());
    force_n.push_back(Vec3::Zero());
    torque_n_m.push_back(Vec3::Zero());
    external_force_n.push_back(Vec3::Zero());
    external_torque_n_m.push_back(Vec3::Zero());
    radius_m.push_back(radius_m_);
    mass_kg.push_back(m);
    inertia_kg_m2.push_back(SphereInertia_kg_m2(m, radius_m_));
    contact_mass_kg.push_back(m);
    material.push_back(material_id);
    clump.push_back(-1);
    frozen.push_back(0);
    id.push_back(static_cast<int64_t>(id.size()));
    return position_m.size() - 1;
  }

  double MaxRadius_m() const {
    double r = 0;
    for (double x : radius_m) r = std::max(r, x);
    return r;
  }

  // Bounding box of the centres (the neighbour list's cell grid, the
  // spatial sort). False, with *first_bad the slot, at the first position
  // that is not finite: cwiseMin/Max would pass a NaN over silently.
  bool CentreBox(Vec3& lo, Vec3& hi, std::size_t* first_bad = nullptr) const {
    if (position_m.empty()) return false;
    lo = hi = position_m[0];
    for (std::size_t i = 0; i < position_m.size(); ++i) {
      const Vec3& x = position_m[i];
      if (!x.allFinite()) {
        if (first_bad) *first_bad = i;
        return false;
      }
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
    return true;
  }

  // Reorders every per-particle array: slot k takes what slot order[k] held
  // (order is a permutation of 0..size()-1; DemSystem::Reorder checks it).
  // A field added to this struct must be added here too.
  void Permute(const std::vector<std::size_t>& order) {
    auto apply = [&order](auto& v) {
      auto old = v;
      for (std::size_t k = 0; k < order.size(); ++k) v[k] = old[order[k]];
    };
    apply(position_m);
    apply(velocity_m_s);
    apply(angular_velocity_rad_s);
    apply(force_n);
    apply(torque_n_m);
    apply(external_force_n);
    apply(external_torque_n_m);
    apply(radius_m);
    apply(mass_kg);
    apply(inertia_kg_m2);
    apply(contact_mass_kg);
    apply(material);
    apply(clump);
    apply(frozen);
    apply(id);
  }
};

}  // namespace demcal::dem
