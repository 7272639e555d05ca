// Materials and pair coefficients. Every contact, particle-particle or
// particle-wall, looks up the coefficients of its two materials: a wall is
// just a body of its own material (acrylic, ABS plate, steel), so
// particle-wall physics is the same law with the pw coefficients.
#pragma once
#include <string>
#include <vector>

#include "demcal/dem/types.hpp"

namespace demcal::dem {

struct Material {
  std::string name;
  double density_kg_m3 = 0;     // required for particles; walls may leave 0
  double young_modulus_pa = 0;  // required by Hertz laws, the Rayleigh check and K from Young's modulus
  double poisson_ratio = 0.3;
};

// Coefficients measured for one pair of materials (the bench tests measure
// these). All dimensionless unless the name says otherwise.
struct PairCoefficients {
  double restitution = -1;           // e in (0, 1]; required
  double static_friction = -1;       // mu_s >= 0; required
  double rolling_friction = 0;       // mu_r >= 0 (models A and C: lever-arm fraction, see rolling models)
  double viscous_rolling_s_m = 0;    // model B coefficient, s/m (see contact_law.hpp)
  double normal_stiffness_n_m = 0;   // linear law K; 0: derive from Young's modulus (hooke convention)
  // Load-dependent Coulomb limit (polymers; Bowden & Tabor 1950, Archard
  // 1957): mu(F_n) = mu_s (|F_n| / F_ref)^(-n) per contact. n = 0: constant mu_s.
  double load_friction_exponent = 0;      // n, in [0, 1)
  double load_friction_reference_n = 0;   // F_ref per contact (N), > 0 when n > 0
  // Impact-speed dependent restitution (linear law only; impact_restitution.hpp):
  // 1 - e(v) = (1 - e) (v / v_ref)^alpha per contact. alpha = 0: constant e.
  double restitution_exponent = 0;              // alpha, in [0, 1]
  double restitution_reference_speed_m_s = 1;   // v_ref > 0
  bool set = false;
};

class MaterialTable {
 public:
  int Add(const Material& m) {
    if (m.name.empty()) throw SetupError("material name is empty");
    for (const auto& x : materials_)
      if (x.name == m.name) throw SetupError("material '" + m.name + "' defined twice");
    const std::size_t n_old = materials_.size(), n = n_old + 1;
    std::vector<PairCoefficients> grown(n * n);
    for (std::size_t a = 0; a < n_old; ++a)
      for (std::size_t b = 0; b < n_old; ++b) grown[a * n + b] = pairs_[a * n_old + b];
    pairs_ = std::move(grown);
    materials_.push_back(m);
    return static_cast<int>(n_old);
  }
  int Find(const std::string& name) const {
    for (std::size_t i = 0; i < materials_.size(); ++i)
      if (materials_[i].name == name) return static_cast<int>(i);
    throw SetupError("unknown material '" + name + "'");
  }
  void SetPair(int a, int b, PairCoefficients c) {
    Check(a);
    Check(b);
    c.set = true;
    pairs_[a * size() + b] = c;
    pairs_[b * size() + a] = c;
  }
  const PairCoefficients& Pair(int a, int b) const { return pairs_[a * size() + b]; }
  const Material& operator[](int i) const { return materials_[i]; }
  Material& operator[](int i) { return materials_[i]; }
  std::size_t size() const { return materials_.size(); }

 private:
  void Check(int a) const {
    if (a < 0 || static_cast<std::size_t>(a) >= materials_.size())
      throw SetupError("material index " + std::to_string(a) + " out of range");
  }
  std::vector<Material> materials_;
  std::vector<PairCoefficients> pairs_;  // n x n, symmetric
};

}  // namespace demcal::dem
