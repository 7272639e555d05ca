// Reordering the particles (DemSystem::Reorder, SortSpatially): a cost
// measure only. The particle arrays, the neighbour list with its contact
// histories and the wall histories must follow the particles, so that
// (1) a permutation and its inverse give back the same state bit for bit,
// (2) the springs of every pair, looked up by the particles' ids, are the
//     same after a permutation (reversed when the pair's ends swap order),
// (3) a run with reorders follows the run without them to round-off: the
//     only change is the order of floating-point sums,
// (4) the spatial sort brings list neighbours close in memory.
#include <gtest/gtest.h>

#include <algorithm>
#include <map>
#include <numeric>
#include <random>

#include "scene.hpp"

namespace demcal::dem::test {
namespace {

constexpr double kDt = 1e-5;

// 1,500 spheres dropped from a jittered lattice into a cone with a floor,
// with rolling model A and friction: after the pour the list holds loaded
// tangential and wall springs.
std::unique_ptr<DemSystem> MakePouredCone() {
  auto sys = MakeJitteredConeBed(0.015, 0.57735, 1500, 7, kDt);
  sys->Run(4000);  // 0.04 s: the lower layers have landed and pressed together
  return sys;
}

std::vector<std::size_t> RandomOrder(std::size_t n, unsigned seed) {
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(seed));
  return order;
}

// Tangential spring of each listed pair, keyed by (lower id, higher id), as
// the spring of the lower id relative to the higher.
std::map<std::pair<int64_t, int64_t>, Vec3> SpringsById(const DemSystem& sys) {
  const auto& p = sys.particles();
  const NeighborList& nl = sys.neighbor_list();
  std::map<std::pair<int64_t, int64_t>, Vec3> out;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (int k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      const int64_t a = p.id[i], b = p.id[static_cast<std::size_t>(nl.neighbor[k])];
      const Vec3 s = nl.history[k].tangential_spring_m;
      out[{std::min(a, b), std::max(a, b)}] = a < b ? s : Vec3(-s);
    }
  return out;
}

TEST(Reorder, PermutationAndItsInverseGiveBackTheStateBitForBit) {
  auto sys = MakePouredCone();
  const ParticleArrays before = sys->particles();
  const NeighborList list_before = sys->neighbor_list();
  const std::vector<ContactHistory> walls_before = sys->wall_history();
  const std::vector<std::size_t> order = RandomOrder(before.size(), 1);
  std::vector<std::size_t> inverse(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) inverse[order[k]] = k;
  sys->Reorder(order);
  sys->Reorder(inverse);
  const ParticleArrays& after = sys->particles();
  EXPECT_EQ(after.position_m, before.position_m);
  EXPECT_EQ(after.velocity_m_s, before.velocity_m_s);
  EXPECT_EQ(after.angular_velocity_rad_s, before.angular_velocity_rad_s);
  EXPECT_EQ(after.force_n, before.force_n);
  EXPECT_EQ(after.id, before.id);
  const NeighborList& nl = sys->neighbor_list();
  EXPECT_EQ(nl.offset, list_before.offset);
  EXPECT_EQ(nl.neighbor, list_before.neighbor);
  EXPECT_EQ(nl.active, list_before.active);
  ASSERT_EQ(nl.history.size(), list_before.history.size());
  for (std::size_t k = 0; k < nl.history.size(); ++k)
    ASSERT_EQ(nl.history[k].tangential_spring_m, list_before.history[k].tangential_spring_m) << "pair entry " << k;
  ASSERT_EQ(sys->wall_history().size(), walls_before.size());
  for (std::size_t k = 0; k < walls_before.size(); ++k)
    ASSERT_EQ(sys->wall_history()[k].tangential_spring_m, walls_before[k].tangential_spring_m) << "wall entry " << k;
}

TEST(Reorder, SpringsFollowTheirPairsByIdAndReverseWhenTheEndsSwap) {
  auto sys = MakePouredCone();
  const auto springs = SpringsById(*sys);
  std::size_t loaded = 0;
  for (const auto& [key, s] : springs) loaded += s.squaredNorm() > 0.0;
  ASSERT_GT(loaded, 300u) << "the pour should leave loaded tangential springs";
  // Wall springs by id: the history rows move with their particle.
  const std::size_t nf = sys->wall_history().size() / sys->particles().size();
  std::map<int64_t, Vec3> wall_by_id;
  for (std::size_t i = 0; i < sys->particles().size(); ++i)
    wall_by_id[sys->particles().id[i]] = sys->wall_history()[i * nf].tangential_spring_m;
  sys->Reorder(RandomOrder(sys->particles().size(), 2));
  EXPECT_EQ(SpringsById(*sys), springs);
  for (std::size_t i = 0; i < sys->particles().size(); ++i)
    ASSERT_EQ(sys->wall_history()[i * nf].tangential_spring_m, wall_by_id[sys->particles().id[i]]);
  // Rows stay sorted by j > i, as the force pass expects.
  const NeighborList& nl = sys->neighbor_list();
  for (std::size_t i = 0; i + 1 < nl.offset.size(); ++i)
    for (int k = nl.offset[i]; k < nl.offset[i + 1]; ++k) {
      ASSERT_GT(nl.neighbor[k], static_cast<int>(i));
      if (k > nl.offset[i]) {
        ASSERT_LT(nl.neighbor[k - 1], nl.neighbor[k]);
      }
    }
}

TEST(Reorder, RunWithReordersFollowsTheRunWithoutThemToRoundOff) {
  auto plain = MakePouredCone();
  auto sorted = MakePouredCone();
  sorted->Reorder(RandomOrder(sorted->particles().size(), 3));
  for (int block = 0; block < 4; ++block) {
    plain->Run(500);
    sorted->Run(500);
    sorted->SortSpatially();
  }
  const auto& a = plain->particles();
  const auto& b = sorted->particles();
  std::vector<std::size_t> slot(a.size());
  for (std::size_t k = 0; k < b.size(); ++k) slot[static_cast<std::size_t>(b.id[k])] = k;
  double worst_x = 0.0, worst_v = 0.0, v_max = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::size_t k = slot[static_cast<std::size_t>(a.id[i])];
    worst_x = std::max(worst_x, (a.position_m[i] - b.position_m[k]).norm());
    worst_v = std::max(worst_v, (a.velocity_m_s[i] - b.velocity_m_s[k]).norm());
    v_max = std::max(v_max, a.velocity_m_s[i].norm());
  }
  // 2,000 steps of a bed still landing: round-off (1e-16 relative) grows
  // through the contacts; 1e-9 m is 3e-7 of a diameter, far below any
  // physical change (a wrong history or a lost pair moves spheres by
  // micrometres in a few hundred steps).
  EXPECT_LT(worst_x, 1e-9) << "largest position difference (m)";
  EXPECT_LT(worst_v, 1e-6 * std::max(v_max, 1e-3)) << "largest velocity difference (m/s)";
  EXPECT_NEAR(sorted->KineticEnergy_j(), plain->KineticEnergy_j(), 1e-6 * plain->KineticEnergy_j());
}

TEST(Reorder, SpatialSortBringsListNeighboursCloseInMemory) {
  auto sys = MakePouredCone();
  auto median_gap = [&] {
    const NeighborList& nl = sys->neighbor_list();
    std::vector<int> gap;
    for (std::size_t i = 0; i + 1 < nl.offset.size(); ++i)
      for (int k = nl.offset[i]; k < nl.offset[i + 1]; ++k) gap.push_back(nl.neighbor[k] - static_cast<int>(i));
    std::nth_element(gap.begin(), gap.begin() + gap.size() / 2, gap.end());
    return gap[gap.size() / 2];
  };
  const int filled = median_gap();  // the lattice's layer-by-layer order, spatial by construction
  sys->Reorder(RandomOrder(sys->particles().size(), 4));
  const int shuffled = median_gap();
  EXPECT_GT(shuffled, 300);  // a random order: about N / 3 = 500 apart
  EXPECT_TRUE(sys->SortSpatially());
  const int sorted = median_gap();
  // Cells in x-y-z order: the pairs across a z layer are a layer of cells
  // apart (about 100 spheres in this cone), the others a few.
  EXPECT_LT(sorted, shuffled / 3) << "median |j - i| of the listed pairs: shuffled " << shuffled;
  EXPECT_LT(sorted, 1.5 * filled) << "median |j - i|: the fill's own order " << filled;
  EXPECT_FALSE(sys->SortSpatially()) << "a second sort of the same positions changes nothing";
}

TEST(Reorder, RefusesAnOrderThatIsNotAPermutation) {
  auto sys = MakePouredCone();
  std::vector<std::size_t> order(sys->particles().size());
  std::iota(order.begin(), order.end(), 0);
  order[5] = 6;  // 6 twice, 5 never
  EXPECT_THROW(sys->Reorder(order), std::invalid_argument);
  order.pop_back();
  EXPECT_THROW(sys->Reorder(order), std::invalid_argument);
}

}  // namespace
}  // namespace demcal::dem::test
