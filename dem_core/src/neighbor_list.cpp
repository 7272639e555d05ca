#include "demcal/dem/neighbor_list.hpp"

#include <algorithm>
#include <cmath>
#include <string>

namespace demcal::dem {

void NeighborList::RefreshActive() {
  active.resize(history.size());
  for (std::size_t k = 0; k < history.size(); ++k)
    active[k] = history[k].Holds();
}

namespace {
// Runs fn(i) for the list's rows: dynamic schedule above kParallelMin, a
// plain loop below. An `omp parallel for ... if (false)` still starts a team
// of one and ends it at a barrier with a futex call: the single-particle
// bench tests rebuild their list every few steps, and that cost a third of
// their CPU time in system calls (as ParallelFor in particles.hpp says).
template <class F>
void ForEachRow(std::size_t n, F&& fn) {
  if (n > kParallelMin) {
#pragma omp parallel for schedule(dynamic, 256)
    for (std::size_t i = 0; i < n; ++i) fn(i);
  } else {
    for (std::size_t i = 0; i < n; ++i) fn(i);
  }
}
}  // namespace

void NeighborList::Build(const ParticleArrays& p, double skin) {
  const std::size_t n = p.size();
  skin_m = skin;
  // The previous list is kept (its buffers reused at the next build) to
  // carry the contact histories over.
  std::swap(offset, old_offset_);
  std::swap(neighbor, old_neighbor_);
  std::swap(history, old_history_);
  std::swap(active, old_active_);
  const bool carry = old_offset_.size() == n + 1;
  offset.assign(n + 1, 0);
  position_at_build_m = p.position_m;
  ++builds_;
  if (n == 0) {
    neighbor.clear();
    history.clear();
    active.clear();
    return;
  }
  BinParticles(p, skin);
  CountCandidates(p, skin);
  FillRows(p, skin, carry);
}

// Cells of side >= largest cut-off; grid over the particles' bounding box,
// coarsened if it would have far more cells than particles. Fills cell_of_,
// cell_start_ (CSR offsets per cell) and cell_particles_.
void NeighborList::BinParticles(const ParticleArrays& p, double skin) {
  const std::size_t n = p.size();
  Vec3 lo, hi;
  std::size_t bad = 0;
  // A NaN position reached the int conversion below before the box checked
  // every centre (fuzz_dem_checkpoint).
  if (!p.CentreBox(lo, hi, &bad))
    throw SimulationError("neighbour list: the position of particle " + std::to_string(p.id[bad]) +
                          " is not finite (NaN or infinite)");
  double cell = 2.0 * p.MaxRadius_m() + skin;
  Vec3 extent = hi - lo;
  // A span that is not finite (a NaN, or positions so far apart that their
  // difference overflows) has no cell grid; Step's divergence guard names the
  // particle, but the list is built first (fuzz_dem_checkpoint found this).
  if (!extent.allFinite() || !(cell > 0))
    throw SimulationError("neighbour list: the particles' bounding box is not finite (a particle position is NaN or "
                          "beyond 1e300 m) or the cell size is not positive");
  // Cells per axis capped before the conversion to int (a far-flung particle
  // would overflow it); the loop below coarsens the grid until it fits.
  auto dims = [&](double c) {
    auto count = [c](double e) { return std::max(1, static_cast<int>(std::min(e / c, 1e6)) + 1); };
    return Eigen::Vector3i(count(extent.x()), count(extent.y()), count(extent.z()));
  };
  Eigen::Vector3i nc = dims(cell);
  while (static_cast<double>(nc.x()) * nc.y() * nc.z() > 8.0 * n + 4096.0) {
    cell *= 1.5;
    nc = dims(cell);
  }
  cells_per_axis_ = nc;
  const double inv_cell = 1.0 / cell;
  const std::size_t n_cells = static_cast<std::size_t>(nc.x()) * nc.y() * nc.z();
  cell_of_.resize(n);
  cell_start_.assign(n_cells + 1, 0);
  auto cell_coord = [&](const Vec3& x) {
    Eigen::Vector3i c;
    for (int d = 0; d < 3; ++d) c[d] = std::min(nc[d] - 1, std::max(0, static_cast<int>((x[d] - lo[d]) * inv_cell)));
    return c;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3i c = cell_coord(p.position_m[i]);
    cell_of_[i] = (c.z() * nc.y() + c.y()) * nc.x() + c.x();
    ++cell_start_[cell_of_[i] + 1];
  }
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  cell_particles_.resize(n);
  std::vector<int> fill(cell_start_.begin(), cell_start_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) cell_particles_[fill[cell_of_[i]]++] = static_cast<int>(i);
}

// Calls fn(j) for every j > i in the 27 cells around i's that lies within
// r_i + r_j + skin (members of one rigid body and frozen pairs excluded).
template <class Fn>
inline void NeighborList::ForEachCandidate(const ParticleArrays& p, double skin, std::size_t i, Fn&& fn) const {
  const Eigen::Vector3i& nc = cells_per_axis_;
  const Vec3& xi = p.position_m[i];
  const double ri = p.radius_m[i];
  const int ci = p.clump[i];
  const bool fi = p.frozen[i] != 0;
  const int ic = cell_of_[i];
  const int cx = ic % nc.x(), cy = (ic / nc.x()) % nc.y(), cz = ic / (nc.x() * nc.y());
  for (int z = std::max(0, cz - 1); z <= std::min(nc.z() - 1, cz + 1); ++z)
    for (int y = std::max(0, cy - 1); y <= std::min(nc.y() - 1, cy + 1); ++y) {
      const int row = (z * nc.y() + y) * nc.x();
      // the three cells x-1, x, x+1 of this row are contiguous in cell_particles_
      const int k0 = cell_start_[row + std::max(0, cx - 1)];
      const int k1 = cell_start_[row + std::min(nc.x() - 1, cx + 1) + 1];
      for (int k = k0; k < k1; ++k) {
        const int j = cell_particles_[k];
        if (j <= static_cast<int>(i)) continue;
        if (ci >= 0 && p.clump[j] == ci) continue;  // members of one rigid body
        if (fi && p.frozen[j]) continue;
        const double cut = ri + p.radius_m[j] + skin;
        if ((p.position_m[j] - xi).squaredNorm() < cut * cut) fn(j);
      }
    }
}

// One search: each row's candidates go into a fixed-width scratch row
// (kScratch entries; a row that overflows is searched again when filled).
// Leaves the row offsets in `offset`.
void NeighborList::CountCandidates(const ParticleArrays& p, double skin) {
  const std::size_t n = p.size();
  scratch_.resize(n * kScratch);
  ForEachRow(n, [&](std::size_t i) {
    int count = 0;
    int* row = scratch_.data() + i * kScratch;
    ForEachCandidate(p, skin, i, [&](int j) {
      if (count < kScratch) row[count] = j;
      ++count;
    });
    offset[i + 1] = count;
  });
  for (std::size_t i = 0; i < n; ++i) offset[i + 1] += offset[i];
}

// Fill and sort each row (deterministic order), and carry the history of
// pairs that were already listed; new pairs start with none.
void NeighborList::FillRows(const ParticleArrays& p, double skin, bool carry) {
  const std::size_t n = p.size();
  neighbor.resize(offset[n]);
  history.resize(offset[n]);
  active.resize(offset[n]);
  const bool carry_active = carry && old_active_.size() == old_history_.size();
  ForEachRow(n, [&](std::size_t i) {
    const int b0 = offset[i], count = offset[i + 1] - b0;
    if (count <= kScratch) {
      std::copy_n(scratch_.data() + i * kScratch, count, neighbor.begin() + b0);
    } else {
      int k = b0;
      ForEachCandidate(p, skin, i, [&](int j) { neighbor[k++] = j; });
    }
    std::sort(neighbor.begin() + b0, neighbor.begin() + offset[i + 1]);
    int a = carry ? old_offset_[i] : 0;
    const int a_end = carry ? old_offset_[i + 1] : 0;
    for (int b = b0; b < offset[i + 1]; ++b) {
      while (a < a_end && old_neighbor_[a] < neighbor[b]) ++a;
      const bool kept = a < a_end && old_neighbor_[a] == neighbor[b];
      history[b] = kept ? old_history_[a] : ContactHistory{};
      active[b] = kept && (carry_active ? old_active_[a] != 0 : true);
    }
  });
}

void NeighborList::Permute(const std::vector<std::size_t>& order, const std::vector<std::size_t>& new_of_old) {
  const std::size_t n = order.size();
  if (position_at_build_m.size() == n) {
    const std::vector<Vec3> old = position_at_build_m;
    for (std::size_t k = 0; k < n; ++k) position_at_build_m[k] = old[order[k]];
  }
  if (offset.size() != n + 1) return;  // no list built yet
  std::vector<int> new_offset(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = offset[i]; k < offset[i + 1]; ++k)
      ++new_offset[std::min(new_of_old[i], new_of_old[static_cast<std::size_t>(neighbor[k])]) + 1];
  for (std::size_t r = 0; r < n; ++r) new_offset[r + 1] += new_offset[r];
  std::vector<int> new_neighbor(neighbor.size());
  std::vector<ContactHistory> new_history(history.size());
  std::vector<uint8_t> new_active(active.size() == history.size() ? active.size() : 0);
  std::vector<int> fill(new_offset.begin(), new_offset.end() - 1);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = offset[i]; k < offset[i + 1]; ++k) {
      const std::size_t a = new_of_old[i], b = new_of_old[static_cast<std::size_t>(neighbor[k])];
      const int slot = fill[std::min(a, b)]++;
      new_neighbor[slot] = static_cast<int>(std::max(a, b));
      ContactHistory h = history[k];
      if (a > b) {  // the pair is now (j, i): the springs of i relative to j reverse
        h.tangential_spring_m = -h.tangential_spring_m;
        h.rolling_torque_n_m = -h.rolling_torque_n_m;
      }
      new_history[slot] = h;
      if (!new_active.empty()) new_active[slot] = active[k];
    }
  // Rows sorted by j, as Build leaves them (the force pass and the carry rely on it).
  std::vector<int> idx;
  for (std::size_t r = 0; r < n; ++r) {
    const int b0 = new_offset[r], b1 = new_offset[r + 1];
    if (std::is_sorted(new_neighbor.begin() + b0, new_neighbor.begin() + b1)) continue;
    idx.resize(b1 - b0);
    for (int q = 0; q < b1 - b0; ++q) idx[q] = b0 + q;
    std::sort(idx.begin(), idx.end(), [&](int x, int y) { return new_neighbor[x] < new_neighbor[y]; });
    std::vector<int> nb(b1 - b0);
    std::vector<ContactHistory> hs(b1 - b0);
    std::vector<uint8_t> ac(new_active.empty() ? 0 : b1 - b0);
    for (int q = 0; q < b1 - b0; ++q) {
      nb[q] = new_neighbor[idx[q]];
      hs[q] = new_history[idx[q]];
      if (!ac.empty()) ac[q] = new_active[idx[q]];
    }
    std::copy(nb.begin(), nb.end(), new_neighbor.begin() + b0);
    std::copy(hs.begin(), hs.end(), new_history.begin() + b0);
    if (!ac.empty()) std::copy(ac.begin(), ac.end(), new_active.begin() + b0);
  }
  offset = std::move(new_offset);
  neighbor = std::move(new_neighbor);
  history = std::move(new_history);
  if (!new_active.empty()) active = std::move(new_active);
  else RefreshActive();
}

}  // namespace demcal::dem
