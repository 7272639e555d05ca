// Neighbour search: linked cells build a Verlet list (pairs i < j closer
// than r_i + r_j + skin), rebuilt when any particle has moved more than half
// the skin (DemSystem::Step tests that in its drift pass against
// position_at_build_m). The list is CSR (offsets per i, sorted j), and each entry carries
// the pair's contact history, which is transferred across rebuilds by
// matching (i, j). Built from positions only, deterministically: the same
// positions give the same list in the same order.
#pragma once
#include <vector>

#include "demcal/dem/contact_law.hpp"
#include "demcal/dem/particles.hpp"

namespace demcal::dem {

class NeighborList {
 public:
  void Build(const ParticleArrays& p, double skin_m);
  std::size_t num_pairs() const { return neighbor.size(); }
  int builds() const { return builds_; }

  std::vector<int> offset;             // size N + 1
  std::vector<int> neighbor;           // j of each pair
  std::vector<ContactHistory> history; // per pair
  // Per pair: 1 while the history may be non-zero (the pair touched since it
  // was last reset). Kept by the force pass and by Build; RefreshActive()
  // derives it from the histories (after a checkpoint restore or an import).
  std::vector<uint8_t> active;
  void RefreshActive();
  // The same pairs after the particles were reordered (slot k now holds the
  // particle of old slot order[k]; new_of_old is the inverse): rows and
  // histories carried over, a pair whose ends swap order stored in the lower
  // row with its history reversed (the tangential spring and the rolling
  // spring torque are of i relative to j). No search: the list stays as
  // current as it was.
  void Permute(const std::vector<std::size_t>& order, const std::vector<std::size_t>& new_of_old);
  std::vector<Vec3> position_at_build_m;
  double skin_m = 0;

 private:
  static constexpr int kScratch = 32;  // candidate slots per row in the first search
  void BinParticles(const ParticleArrays& p, double skin_m);
  template <class Fn>
  void ForEachCandidate(const ParticleArrays& p, double skin_m, std::size_t i, Fn&& fn) const;
  void CountCandidates(const ParticleArrays& p, double skin_m);
  void FillRows(const ParticleArrays& p, double skin_m, bool carry);
  int builds_ = 0;
  Eigen::Vector3i cells_per_axis_ = Eigen::Vector3i::Ones();  // linked-cell grid of the last build
  // Work buffers kept between builds (no allocation per rebuild).
  std::vector<int> old_offset_, old_neighbor_;
  std::vector<ContactHistory> old_history_;
  std::vector<uint8_t> old_active_;
  std::vector<int> cell_of_, cell_start_, cell_particles_, scratch_;
};

}  // namespace demcal::dem
