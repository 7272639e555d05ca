#include "demcal/dem/system.hpp"

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>

namespace demcal::dem {

double RayleighTime_s(double radius_m, double density_kg_m3, double young_modulus_pa, double poisson_ratio) {
  const double shear_modulus = young_modulus_pa / (2.0 * (1.0 + poisson_ratio));
  return kPi * radius_m * std::sqrt(density_kg_m3 / shear_modulus) / (0.1631 * poisson_ratio + 0.8766);
}

DemSystem::DemSystem(DemConfig cfg) : cfg_(cfg), law_(cfg.law) {}

int DemSystem::AddWall(std::unique_ptr<Wall> wall) {
  walls_.push_back(std::move(wall));
  ready_ = false;
  return static_cast<int>(walls_.size()) - 1;
}

int DemSystem::AddClump(const std::vector<Vec3>& centres, const std::vector<double>& radii, double density,
                        int material, const Vec3& position, const Quat& orientation) {
  if (centres.empty() || centres.size() != radii.size())
    throw SetupError("clump: needs >= 1 sphere and one radius per centre");
  Clump c;
  Vec3 com = Vec3::Zero();
  std::vector<double> masses;
  for (std::size_t k = 0; k < centres.size(); ++k) {
    if (!(radii[k] > 0)) throw SetupError("clump: sphere radius must be > 0");
    const double m = density * SphereVolume_m3(radii[k]);
    masses.push_back(m);
    c.mass_kg += m;
    com += m * centres[k];
  }
  com /= c.mass_kg;
  // Inertia tensor about the centre of mass: spheres' own plus parallel axis.
  // Exact for non-overlapping (glued, touching) spheres.
  Mat3 inertia = Mat3::Zero();
  for (std::size_t k = 0; k < centres.size(); ++k) {
    const Vec3 d = centres[k] - com;
    inertia += SphereInertia_kg_m2(masses[k], radii[k]) * Mat3::Identity();
    inertia += masses[k] * (d.squaredNorm() * Mat3::Identity() - d * d.transpose());
  }
  Eigen::SelfAdjointEigenSolver<Mat3> es(inertia);
  Mat3 axes = es.eigenvectors();
  if (axes.determinant() < 0) axes.col(2) *= -1.0;
  c.inertia_body_kg_m2 = es.eigenvalues();
  c.orientation = (orientation * Quat(axes)).normalized();
  c.position_m = position;
  const int clump_id = static_cast<int>(clumps_.size());
  const Mat3 rot = c.orientation.toRotationMatrix();
  for (std::size_t k = 0; k < centres.size(); ++k) {
    const Vec3 body = axes.transpose() * (centres[k] - com);
    c.offsets_body_m.push_back(body);
    const std::size_t slot = p_.AddSphere(position + rot * body, radii[k], density, material);
    p_.clump[slot] = clump_id;
    p_.contact_mass_kg[slot] = c.mass_kg;
    c.members.push_back(static_cast<int>(slot));
  }
  clumps_.push_back(std::move(c));
  ready_ = false;
  return clump_id;
}

std::vector<double> DemSystem::ReferenceRadii() const {
  std::vector<double> r(materials_.size(), 0.0);
  for (std::size_t i = 0; i < p_.size(); ++i) {
    const int m = p_.material[i];
    r[m] = std::max(r[m], p_.radius_m[i]);
  }
  return r;
}

TimeStepReport DemSystem::Setup() {
  if (!(cfg_.time_step_s > 0)) throw SetupError("time_step_s = " + std::to_string(cfg_.time_step_s) + ": must be > 0");
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.material[i] < 0 || static_cast<std::size_t>(p_.material[i]) >= materials_.size())
      throw SetupError("particle " + std::to_string(i) + ": material index " + std::to_string(p_.material[i]) +
                       " not defined");
  for (const auto& w : walls_)
    if (w->material() < 0 || static_cast<std::size_t>(w->material()) >= materials_.size())
      throw SetupError("wall '" + w->name() + "': material not defined");
  const std::vector<double> ref_r = ReferenceRadii();
  law_ = ContactLaw(cfg_.law);
  law_.Setup(materials_, ref_r);
  std::string worst_pair;
  TimeStepReport rep = CriticalTimes(ref_r, worst_pair);
  CheckTimeStep(rep, worst_pair);

  if (cfg_.skin_m <= 0) cfg_.skin_m = 0.2 * std::max(p_.MaxRadius_m(), 1e-6);
  wall_facet_offset_.clear();
  total_wall_facets_ = 0;
  for (const auto& w : walls_) {
    wall_facet_offset_.push_back(total_wall_facets_);
    total_wall_facets_ += w->NumFacets();
  }
  if (wall_history_.size() != p_.size() * total_wall_facets_)
    wall_history_.assign(p_.size() * total_wall_facets_, ContactHistory{});
  for (auto& w : walls_) w->Update(time_s_);
  UpdateClumpMembers();
  nl_.Build(p_, cfg_.skin_m);
  UpdateWallCandidates();
  UpdatePartition();
  ComputeForces(/*kick=*/false);
  ready_ = true;
  time_step_report_ = rep;
  return rep;
}

// The shortest Rayleigh time over the particles' materials and the shortest
// collision time over the pairs in use (worst_pair names that pair).
TimeStepReport DemSystem::CriticalTimes(const std::vector<double>& ref_r, std::string& worst_pair) const {
  TimeStepReport rep;
  rep.rayleigh_time_s = 1e300;
  rep.collision_time_s = 1e300;
  std::vector<uint8_t> used(materials_.size(), 0);
  for (int m : p_.material) used[m] = 1;
  for (const auto& w : walls_) used[w->material()] |= 2;
  for (std::size_t a = 0; a < materials_.size(); ++a) {
    if (!(used[a] & 1)) continue;
    const Material& ma = materials_[a];
    if (ma.young_modulus_pa > 0)
      rep.rayleigh_time_s = std::min(rep.rayleigh_time_s,
                                     RayleighTime_s(ref_r[a], ma.density_kg_m3, ma.young_modulus_pa, ma.poisson_ratio));
    for (std::size_t b = 0; b < materials_.size(); ++b) {
      if (!used[b]) continue;
      const PairConstants& pc = law_.Pair(a, b);
      const double tc = law_.CollisionTime_s(pc, pc.ref_r_eff_m, pc.ref_m_eff_kg, cfg_.check_impact_speed_m_s);
      if (tc < rep.collision_time_s) {
        rep.collision_time_s = tc;
        worst_pair = materials_[a].name + "-" + materials_[b].name;
      }
    }
  }
  return rep;
}

// The time step against the Rayleigh time and the collision time: throws
// TimeStepError past the limits, warns within a factor 2 of them.
void DemSystem::CheckTimeStep(TimeStepReport& rep, const std::string& worst_pair) const {
  const double dt = cfg_.time_step_s;
  std::ostringstream msg;
  if (rep.rayleigh_time_s < 1e299) {
    rep.percent_of_rayleigh = 100.0 * dt / rep.rayleigh_time_s;
    if (rep.percent_of_rayleigh > 100.0 * cfg_.max_fraction_of_rayleigh) {
      msg << "time step " << dt << " s is " << rep.percent_of_rayleigh << " % of the Rayleigh time "
          << rep.rayleigh_time_s << " s (limit " << 100.0 * cfg_.max_fraction_of_rayleigh
          << " %): reduce time_step_s to <= " << cfg_.max_fraction_of_rayleigh * rep.rayleigh_time_s << " s";
      throw TimeStepError(msg.str());
    }
    if (rep.percent_of_rayleigh > 50.0 * cfg_.max_fraction_of_rayleigh) {
      std::ostringstream w;
      w << "time step is " << rep.percent_of_rayleigh << " % of the Rayleigh time " << rep.rayleigh_time_s << " s";
      rep.warnings.push_back(w.str());
    }
  }
  if (rep.collision_time_s < 1e299) {
    rep.steps_per_collision = rep.collision_time_s / dt;
    if (rep.steps_per_collision < cfg_.min_steps_per_collision) {
      msg << "time step " << dt << " s resolves the " << worst_pair << " collision (" << rep.collision_time_s
          << " s) in only " << rep.steps_per_collision << " steps (" << 100.0 * dt / rep.collision_time_s
          << " % of it; need >= " << cfg_.min_steps_per_collision << " steps): reduce time_step_s to <= "
          << rep.collision_time_s / cfg_.min_steps_per_collision << " s or soften the contact";
      throw TimeStepError(msg.str());
    }
    if (rep.steps_per_collision < 2.0 * cfg_.min_steps_per_collision) {
      std::ostringstream w;
      w << "collision resolved in only " << rep.steps_per_collision << " steps";
      rep.warnings.push_back(w.str());
    }
  }
}

void DemSystem::RebuildFromCheckpoint() {
  // Walls and clump members from the restored state. Forces, the neighbour
  // list and the histories come from the checkpoint as they were: computing
  // forces again would advance the tangential springs a second time.
  for (auto& w : walls_) w->Update(time_s_);
  UpdateClumpMembers();
  UpdateWallCandidates();
  nl_.RefreshActive();
  UpdatePartition();
  ready_ = true;
}

void DemSystem::UpdateWallCandidates() {
  // Particles within r + skin of a static wall at the list build: a particle
  // moves less than skin/2 before the next build, so no contact is missed.
  // Uses the positions stored at the build so a restart gives the same set.
  const std::size_t n = p_.size();
  near_static_wall_.assign(n, 0);
  any_moving_wall_ = false;
  for (const auto& w : walls_) any_moving_wall_ = any_moving_wall_ || w->IsMoving();
  const std::vector<Vec3>& x = nl_.position_at_build_m.size() == n ? nl_.position_at_build_m : p_.position_m;
  ParallelFor(n, [&](std::size_t i) {
    WallContact wc[kMaxWallContacts];
    for (const auto& w : walls_)
      if (!w->IsMoving() && w->Contacts(x[i], p_.radius_m[i] + cfg_.skin_m, wc) > 0) {
        near_static_wall_[i] = 1;
        return;
      }
  });
}

void DemSystem::UpdateClumpMembers() {
  for (const Clump& c : clumps_) {
    const Mat3 rot = c.orientation.toRotationMatrix();
    const Vec3 w = c.AngularVelocity();
    for (std::size_t k = 0; k < c.members.size(); ++k) {
      const int i = c.members[k];
      const Vec3 off = rot * c.offsets_body_m[k];
      p_.position_m[i] = c.position_m + off;
      p_.velocity_m_s[i] = c.velocity_m_s + w.cross(off);
      p_.angular_velocity_rad_s[i] = w;
    }
  }
}

void DemSystem::KickHalf() {
  const double h = 0.5 * cfg_.time_step_s;
  const std::size_t n = p_.size();
  ParallelFor(n, [&](std::size_t i) {
    if (p_.frozen[i] || p_.clump[i] >= 0) return;
    p_.velocity_m_s[i] += (h / p_.mass_kg[i]) * p_.force_n[i];
    p_.angular_velocity_rad_s[i] += (h / p_.inertia_kg_m2[i]) * p_.torque_n_m[i];
  });
  KickHalfClumps();
}

void DemSystem::KickHalfClumps() {
  const double h = 0.5 * cfg_.time_step_s;
  for (Clump& c : clumps_) {
    c.velocity_m_s += (h / c.mass_kg) * c.force_n;
    c.angular_momentum += h * c.torque_n_m;
  }
}

int DemSystem::ForceParts() const {
  const int nt = omp_get_max_threads();
  return (nt > 1 && p_.size() > kParallelMin) ? nt : 1;
}

void DemSystem::Reorder(const std::vector<std::size_t>& order) {
  const std::size_t n = p_.size();
  std::vector<std::size_t> new_of_old(n, n);
  if (order.size() != n) throw std::invalid_argument("DemSystem::Reorder: order of " + std::to_string(order.size()) +
                                                     " slots for " + std::to_string(n) + " particles");
  for (std::size_t k = 0; k < n; ++k) {
    if (order[k] >= n || new_of_old[order[k]] != n)
      throw std::invalid_argument("DemSystem::Reorder: order is not a permutation (slot " + std::to_string(k) + ")");
    new_of_old[order[k]] = k;
  }
  p_.Permute(order);
  if (total_wall_facets_ > 0 && wall_history_.size() == n * static_cast<std::size_t>(total_wall_facets_)) {
    const std::vector<ContactHistory> old = wall_history_;
    const std::size_t nf = static_cast<std::size_t>(total_wall_facets_);
    for (std::size_t k = 0; k < n; ++k)
      std::copy_n(old.begin() + order[k] * nf, nf, wall_history_.begin() + k * nf);
  }
  if (near_static_wall_.size() == n) {
    const std::vector<uint8_t> old = near_static_wall_;
    for (std::size_t k = 0; k < n; ++k) near_static_wall_[k] = old[order[k]];
  }
  for (Clump& c : clumps_)
    for (int& m : c.members) m = static_cast<int>(new_of_old[static_cast<std::size_t>(m)]);
  nl_.Permute(order, new_of_old);
  UpdatePartition();
}

bool DemSystem::SortSpatially() {
  const std::size_t n = p_.size();
  if (n < 2) return false;
  Vec3 lo, hi;
  if (!p_.CentreBox(lo, hi)) return false;  // a position not finite: the divergence guard names it
  const double cell = 2.0 * p_.MaxRadius_m() + cfg_.skin_m;
  if (!(cell > 0.0)) return false;
  // Cells of the list's size, numbered x fastest, then y, then z (the order
  // a layer-by-layer fill leaves; measured faster in the pair loop than a
  // Morton curve, docs/performance.md). Capped per axis so the key fits.
  long long dims[3];
  for (int d = 0; d < 3; ++d) dims[d] = std::min<long long>(static_cast<long long>((hi[d] - lo[d]) / cell) + 1, 1 << 20);
  std::vector<std::pair<long long, std::size_t>> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    long long c[3];
    for (int d = 0; d < 3; ++d)
      c[d] = std::min(dims[d] - 1, static_cast<long long>((p_.position_m[i][d] - lo[d]) / cell));
    key[i] = {(c[2] * dims[1] + c[1]) * dims[0] + c[0], i};
  }
  std::sort(key.begin(), key.end());
  std::vector<std::size_t> order(n);
  bool identity = true;
  for (std::size_t k = 0; k < n; ++k) {
    order[k] = key[k].second;
    identity = identity && order[k] == k;
  }
  if (identity) return false;
  Reorder(order);
  return true;
}

void DemSystem::UpdatePartition() {
  // Rows of the half list split into contiguous parts of about equal work
  // (pairs + a fixed cost per particle + the wall checks), one per thread.
  // Part t writes the j side of its pairs directly while j lies in its own
  // rows and into a spill buffer for j beyond them (j > i always), summed in
  // part order after a barrier: deterministic for a fixed thread count, and
  // with one part the same arithmetic, in the same order, as a serial loop.
  const std::size_t n = p_.size();
  const int parts = ForceParts();
  part_begin_.assign(parts + 1, n);
  part_begin_[0] = 0;
  spill_lo_.assign(parts, n);
  spill_hi_.assign(parts, n);
  spill_force_.resize(parts);
  spill_torque_.resize(parts);
  touching_.resize(parts);
  if (parts == 1 || n == 0) {
    part_begin_[1] = n;
    return;
  }
  constexpr double kParticleCost = 3.0;  // integration + body forces, in units of one list pair
  constexpr double kWallCost = 4.0;      // wall checks of a particle near a static wall
  auto cost = [&](std::size_t i) {
    return (nl_.offset[i + 1] - nl_.offset[i]) + kParticleCost +
           (i < near_static_wall_.size() && near_static_wall_[i] ? kWallCost : 0.0);
  };
  double total = 0;
  for (std::size_t i = 0; i < n; ++i) total += cost(i);
  double acc = 0;
  int t = 1;
  for (std::size_t i = 0; i < n && t < parts; ++i) {
    acc += cost(i);
    while (t < parts && acc >= total * t / parts) part_begin_[t++] = i + 1;
  }
  for (int s = 0; s < parts; ++s) {
    const std::size_t e = part_begin_[s + 1];
    std::size_t hi = e;
    for (std::size_t i = part_begin_[s]; i < e; ++i)
      if (nl_.offset[i + 1] > nl_.offset[i]) hi = std::max(hi, static_cast<std::size_t>(nl_.neighbor[nl_.offset[i + 1] - 1]) + 1);
    spill_lo_[s] = e;
    spill_hi_[s] = hi;
    spill_force_[s].resize(hi - e);
    spill_torque_[s].resize(hi - e);
  }
}

void DemSystem::Step() {
  if (!ready_) throw SimulationError("DemSystem::Step called before Setup()");
  const double dt = cfg_.time_step_s;
  const double h = 0.5 * dt;
  const std::size_t n = p_.size();
  // Half kick, drift and the displacement since the list build in one pass.
  const bool list_current = nl_.position_at_build_m.size() == n;
  const double limit2 = 0.25 * nl_.skin_m * nl_.skin_m;
  int need_rebuild = list_current ? 0 : 1;
  auto kick_drift = [&](std::size_t i) -> int {
    if (!(p_.frozen[i] || p_.clump[i] >= 0)) {
      p_.velocity_m_s[i] += (h / p_.mass_kg[i]) * p_.force_n[i];
      p_.angular_velocity_rad_s[i] += (h / p_.inertia_kg_m2[i]) * p_.torque_n_m[i];
      p_.position_m[i] += dt * p_.velocity_m_s[i];
    }
    return list_current && (p_.position_m[i] - nl_.position_at_build_m[i]).squaredNorm() > limit2;
  };
  if (n > kParallelMin) {
#pragma omp parallel for reduction(| : need_rebuild) schedule(static)
    for (std::size_t i = 0; i < n; ++i) need_rebuild |= kick_drift(i);
  } else {
    for (std::size_t i = 0; i < n; ++i) need_rebuild |= kick_drift(i);
  }
  KickHalfClumps();
  for (Clump& c : clumps_) {
    c.position_m += dt * c.velocity_m_s;
    const Vec3 w = c.AngularVelocity();
    const double angle = w.norm() * dt;
    if (angle > 0) c.orientation = (Quat(Eigen::AngleAxisd(angle, w.normalized())) * c.orientation).normalized();
  }
  if (!clumps_.empty()) {
    UpdateClumpMembers();
    if (list_current)
      for (const Clump& c : clumps_)
        for (int i : c.members)
          if ((p_.position_m[i] - nl_.position_at_build_m[i]).squaredNorm() > limit2) need_rebuild = 1;
  }
  time_s_ += dt;
  ++step_;
  for (auto& w : walls_) w->Update(time_s_);
  if (need_rebuild) {
    nl_.Build(p_, cfg_.skin_m);
    UpdateWallCandidates();
    UpdatePartition();
  }
  // Forces, with the closing half kick of the free particles fused into the
  // force pass where no body-force hook has to see the forces first.
  const bool fused_kick = !hook_;
  ComputeForces(fused_kick);
  if (!fused_kick) KickHalf();
  else KickHalfClumps();
  UpdateClumpMembers();
  if (cfg_.guard_every_steps > 0 && step_ % cfg_.guard_every_steps == 0) CheckDivergence();
}

void DemSystem::ComputeForces(bool kick) {
  if (part_begin_.size() != static_cast<std::size_t>(ForceParts()) + 1 || part_begin_.back() != p_.size())
    UpdatePartition();
  const ContactLawConfig& lc = law_.config();
  DispatchContactModels(lc.normal, lc.rolling, [&]<NormalModel N, RollingModel R>() { ForcePass<N, R>(kick); });
  if (hook_) hook_(p_, time_s_);
  for (Clump& c : clumps_) {
    c.force_n.setZero();
    c.torque_n_m.setZero();
    for (int i : c.members) {
      c.force_n += p_.force_n[i];
      c.torque_n_m += (p_.position_m[i] - c.position_m).cross(p_.force_n[i]) + p_.torque_n_m[i];
    }
  }
}

// Longer than the project's 80-line guide on purpose: the two stages (pair
// rows; spills, walls, body forces and kick) are lambdas over the same
// hoisted array pointers and the same compile-time contact model, run inside
// one parallel region with one barrier between them.
template <NormalModel kNormal, RollingModel kRolling>
void DemSystem::ForcePass(bool kick) {
  const double dt = cfg_.time_step_s;
  const double h = 0.5 * dt;
  const ContactLawConfig& lc = law_.config();
  const int parts = static_cast<int>(part_begin_.size()) - 1;
  Vec3* const force = p_.force_n.data();
  Vec3* const torque = p_.torque_n_m.data();
  const Vec3* const x = p_.position_m.data();
  const Vec3* const v = p_.velocity_m_s.data();
  const Vec3* const w = p_.angular_velocity_rad_s.data();
  const double* const rad = p_.radius_m.data();
  const double* const cmass = p_.contact_mass_kg.data();
  const double* const mass = p_.mass_kg.data();
  const double* const inertia = p_.inertia_kg_m2.data();
  const int32_t* const mat = p_.material.data();
  const uint8_t* const frozen = p_.frozen.data();
  const int* const offset = nl_.offset.data();
  const int* const nbr = nl_.neighbor.data();
  ContactHistory* const hist = nl_.history.data();
  uint8_t* const active = nl_.active.data();

  // Particle-particle contacts of rows [b, e) over the half Verlet list.
  auto pair_rows = [&](int part) {
    const std::size_t b = part_begin_[part], e = part_begin_[part + 1];
    for (std::size_t i = b; i < e; ++i) {
      force[i] = p_.external_force_n[i];
      torque[i] = p_.external_torque_n_m[i];
    }
    Vec3* const sf = spill_force_[part].data();
    Vec3* const st = spill_torque_[part].data();
    const std::size_t lo = spill_lo_[part];
    std::fill(spill_force_[part].begin(), spill_force_[part].end(), Vec3::Zero());
    std::fill(spill_torque_[part].begin(), spill_torque_[part].end(), Vec3::Zero());
    std::vector<int>& touching = touching_[part];
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 xi = x[i];
      const double ri = rad[i];
      const int mi = mat[i];
      Vec3 fi = Vec3::Zero(), ti = Vec3::Zero();
      // Two passes over the row. First the touch test of every listed pair,
      // without a branch on its outcome: in a packed bed about half of the
      // listed pairs touch, in no pattern a branch predictor can learn, and a
      // mispredicted branch per pair cost more than the test itself. A pair
      // that separated has its history reset once (rare: predictable); the
      // flag spares reading the 48-byte history of every pair that does not
      // touch. NaN distances count as touching, as before (the divergence
      // guard names them). Then the contacts, in list order: the same
      // arithmetic in the same order as one pass.
      const int k_begin = offset[i], k_end = offset[i + 1];
      if (touching.size() < static_cast<std::size_t>(k_end - k_begin)) touching.resize(k_end - k_begin);
      int n_touching = 0;
      for (int k = k_begin; k < k_end; ++k) {
        const int j = nbr[k];
        const Vec3 d = x[j] - xi;
        const double rsum = ri + rad[j];
        const int touch = !(d.squaredNorm() >= rsum * rsum);
        touching[n_touching] = k;
        n_touching += touch;
        if (active[k] & (touch ^ 1)) {
          hist[k] = ContactHistory{};
          active[k] = 0;
        }
      }
      for (int q = 0; q < n_touching; ++q) {
        const int k = touching[q];
        const int j = nbr[k];
        const Vec3 d = x[j] - xi;
        const double rsum = ri + rad[j];
        const double r2 = d.squaredNorm();
        ContactHistory& hk = hist[k];
        active[k] = 1;
        const double dist = std::sqrt(r2);
        ContactKinematics kin;
        kin.n = d * (1.0 / dist);
        kin.overlap_m = rsum - dist;
        const double rj = rad[j];
        kin.arm_i_m = ri - 0.5 * kin.overlap_m;
        kin.arm_j_m = rj - 0.5 * kin.overlap_m;
        kin.r_eff_m = ri * rj / rsum;
        const double cmi = cmass[i], cmj = cmass[j];
        kin.m_eff_kg = frozen[j] ? cmi : (frozen[i] ? cmj : cmi * cmj / (cmi + cmj));
        if constexpr (kRolling != RollingModel::kNone) {
          const double ii = inertia[i] + mass[i] * kin.arm_i_m * kin.arm_i_m;
          const double ij = inertia[j] + mass[j] * kin.arm_j_m * kin.arm_j_m;
          kin.inertia_roll_kg_m2 = ii * ij / (ii + ij);
        } else {
          kin.inertia_roll_kg_m2 = 0;
        }
        const Vec3& wi = w[i];
        const Vec3& wj = w[j];
        kin.v_rel_m_s = v[i] - v[j] + wi.cross(kin.arm_i_m * kin.n) + wj.cross(kin.arm_j_m * kin.n);
        kin.omega_rel_rad_s = wi - wj;
        const ContactResult res = ComputeContact<kNormal, kRolling>(lc, law_.Pair(mi, mat[j]), kin, hk, dt);
        fi += res.force_on_i_n;
        ti += res.torque_on_i_n_m;
        if (static_cast<std::size_t>(j) < e) {
          force[j] -= res.force_on_i_n;
          torque[j] += res.torque_on_j_n_m;
        } else {
          sf[j - lo] -= res.force_on_i_n;
          st[j - lo] += res.torque_on_j_n_m;
        }
      }
      force[i] += fi;
      torque[i] += ti;
    }
  };

  // Spills of earlier parts, particle-wall contacts, body forces and the
  // closing half kick for rows [b, e) (each particle writes only itself).
  const int n_walls = static_cast<int>(walls_.size());
  const int nf = total_wall_facets_;
  const Vec3 g = cfg_.gravity_m_s2;
  const AmbientAir air = cfg_.air;
  const bool impact_damping = law_.any_impact_restitution();  // else no contact sets impact_beta: one test less per facet
  auto finish_rows = [&](int part) {
    const std::size_t b = part_begin_[part], e = part_begin_[part + 1];
    for (int s = 0; s < part; ++s) {
      const std::size_t lo = std::max(b, spill_lo_[s]), hi = std::min(e, spill_hi_[s]);
      for (std::size_t i = lo; i < hi; ++i) {
        force[i] += spill_force_[s][i - spill_lo_[s]];
        torque[i] += spill_torque_[s][i - spill_lo_[s]];
      }
    }
    for (std::size_t i = b; i < e; ++i) {
      if (frozen[i]) continue;
      const Vec3 xi = x[i];
      const double ri = rad[i];
      Vec3 f = Vec3::Zero(), tq = Vec3::Zero();
      if (n_walls > 0 && (any_moving_wall_ || near_static_wall_[i])) {
        uint64_t touched = 0;
        WallContact wc[kMaxWallContacts];
        for (int wi = 0; wi < n_walls; ++wi) {
          const Wall& wall = *walls_[wi];
          const int nc = wall.Contacts(xi, ri, wc);
          for (int c = 0; c < nc; ++c) {
            const int slot = wall_facet_offset_[wi] + wc[c].facet;
            if (slot < 64) touched |= uint64_t{1} << slot;
            ContactHistory& hw = wall_history_[i * nf + slot];
            ContactKinematics kin;
            kin.n = wc[c].n;
            kin.overlap_m = wc[c].overlap_m;
            kin.arm_i_m = ri - kin.overlap_m;
            kin.arm_j_m = 0.0;
            kin.r_eff_m = ri;
            kin.m_eff_kg = cmass[i];
            kin.inertia_roll_kg_m2 = inertia[i] + mass[i] * kin.arm_i_m * kin.arm_i_m;
            const Vec3& wp = w[i];
            kin.v_rel_m_s = v[i] + wp.cross(kin.arm_i_m * kin.n) - wc[c].wall_velocity_m_s;
            kin.omega_rel_rad_s = wp - wall.AngularVelocity_rad_s();
            const ContactResult res =
                ComputeContact<kNormal, kRolling>(lc, law_.Pair(mat[i], wall.material()), kin, hw, dt);
            f += res.force_on_i_n;
            tq += res.torque_on_i_n_m;
          }
        }
        // Histories of facets not touched this step are reset (only those
        // that hold a spring or a contact's fixed damping are written).
        ContactHistory* const row = wall_history_.data() + i * nf;
        for (int s = 0; s < std::min(nf, 64); ++s)
          if (!(touched >> s & 1u) && row[s].Holds(impact_damping)) row[s] = ContactHistory{};
      }
      // Gravity, and ambient air (drag on the standard curve, buoyancy).
      f += mass[i] * g;
      if (air.enabled) {
        const Vec3& vi = v[i];
        const double speed = vi.norm();
        const double diameter = 2.0 * ri;
        const double re = air.density_kg_m3 * speed * diameter / air.viscosity_pa_s;
        const double area = kPi * ri * ri;
        f -= air.drag_multiplier * 0.5 * air.density_kg_m3 * StandardSphereDragCoefficient(re) * area * speed * vi;
        f -= air.density_kg_m3 * SphereVolume_m3(ri) * g;
      }
      force[i] += f;
      torque[i] += tq;
      if (kick && p_.clump[i] < 0) {
        // Component by component: GCC left Eigen's `v += s * f` here as an
        // out-of-line call per particle (4 % of the pass); same arithmetic.
        const double a_v = h / mass[i], a_w = h / inertia[i];
        Vec3& vi = p_.velocity_m_s[i];
        Vec3& wi = p_.angular_velocity_rad_s[i];
        for (int c = 0; c < 3; ++c) {
          vi[c] += a_v * force[i][c];
          wi[c] += a_w * torque[i][c];
        }
      }
    }
  };

  if (parts == 1) {
    pair_rows(0);
    finish_rows(0);
    return;
  }
#pragma omp parallel num_threads(parts)
  {
    const int nth = omp_get_num_threads();
    const int t = omp_get_thread_num();
    for (int part = t; part < parts; part += nth) pair_rows(part);
#pragma omp barrier
    for (int part = t; part < parts; part += nth) finish_rows(part);
  }
}

double DemSystem::KineticEnergy_j() const {
  double e = 0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    if (p_.clump[i] >= 0) continue;
    e += 0.5 * p_.mass_kg[i] * p_.velocity_m_s[i].squaredNorm() +
         0.5 * p_.inertia_kg_m2[i] * p_.angular_velocity_rad_s[i].squaredNorm();
  }
  for (const Clump& c : clumps_)
    e += 0.5 * c.mass_kg * c.velocity_m_s.squaredNorm() + 0.5 * c.AngularVelocity().dot(c.angular_momentum);
  return e;
}

double DemSystem::ElasticEnergy_j() const {
  // Normal springs (linear 1/2 K delta^2; Hertz 2/5 k_H delta^{5/2} with the
  // pair's R*) and tangential springs (1/2 k_t |xi|^2, k_t the tangential
  // ratio times the normal stiffness at this overlap), particle pairs and
  // particle-wall contacts (wall: R* = R_i).
  const double kt_ratio = law_.config().tangential_stiffness_ratio;
  auto contact = [&](const PairConstants& pc, double r_eff, double delta, const Vec3& spring) {
    const double normal = law_.NormalElasticEnergy_j(pc, r_eff, delta);  // the normal law's own (contact/normal_*.hpp)
    return normal + 0.5 * kt_ratio * law_.NormalStiffness_n_m(pc, r_eff, delta) * spring.squaredNorm();
  };
  double e = 0;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    for (int k = nl_.offset[i]; k < nl_.offset[i + 1]; ++k) {
      const int j = nl_.neighbor[k];
      const double rsum = p_.radius_m[i] + p_.radius_m[j];
      const double dist = (p_.position_m[j] - p_.position_m[i]).norm();
      if (dist >= rsum) continue;
      const double r_eff = p_.radius_m[i] * p_.radius_m[j] / rsum;
      e += contact(law_.Pair(p_.material[i], p_.material[j]), r_eff, rsum - dist, nl_.history[k].tangential_spring_m);
    }
  }
  WallContact wc[kMaxWallContacts];
  const int nf = total_wall_facets_;
  for (std::size_t i = 0; i < p_.size(); ++i) {
    for (std::size_t wi = 0; wi < walls_.size(); ++wi) {
      const Wall& w = *walls_[wi];
      const int nc = w.Contacts(p_.position_m[i], p_.radius_m[i], wc);
      for (int c = 0; c < nc; ++c) {
        const std::size_t slot = static_cast<std::size_t>(wall_facet_offset_[wi] + wc[c].facet);
        const std::size_t h = i * static_cast<std::size_t>(nf) + slot;
        const Vec3 spring = h < wall_history_.size() ? wall_history_[h].tangential_spring_m : Vec3::Zero();
        e += contact(law_.Pair(p_.material[i], w.material()), p_.radius_m[i], wc[c].overlap_m, spring);
      }
    }
  }
  return e;
}

double DemSystem::PotentialEnergy_j() const {
  double e = 0;
  for (std::size_t i = 0; i < p_.size(); ++i) e -= p_.mass_kg[i] * cfg_.gravity_m_s2.dot(p_.position_m[i]);
  return e;
}

Vec3 DemSystem::LinearMomentum() const {
  Vec3 m = Vec3::Zero();
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.clump[i] < 0) m += p_.mass_kg[i] * p_.velocity_m_s[i];
  for (const Clump& c : clumps_) m += c.mass_kg * c.velocity_m_s;
  return m;
}

Vec3 DemSystem::AngularMomentum() const {
  Vec3 l = Vec3::Zero();
  for (std::size_t i = 0; i < p_.size(); ++i)
    if (p_.clump[i] < 0)
      l += p_.mass_kg[i] * p_.position_m[i].cross(p_.velocity_m_s[i]) +
           p_.inertia_kg_m2[i] * p_.angular_velocity_rad_s[i];
  for (const Clump& c : clumps_) l += c.mass_kg * c.position_m.cross(c.velocity_m_s) + c.angular_momentum;
  return l;
}

double DemSystem::SpeedBound_m_s() const {
  if (cfg_.max_speed_m_s > 0) return cfg_.max_speed_m_s;
  double r_min = 1e300;
  for (double r : p_.radius_m) r_min = std::min(r_min, r);
  return p_.size() ? r_min / cfg_.time_step_s : 1e300;
}

void DemSystem::CheckDivergence() const {
  const std::size_t n = p_.size();
  const double bound = SpeedBound_m_s(), bound2 = bound * bound;
  std::size_t bad = n;
  for (std::size_t i = 0; i < n && bad == n; ++i) {
    const double v2 = p_.velocity_m_s[i].squaredNorm();
    if (!(v2 <= bound2) || !p_.position_m[i].allFinite() || !p_.angular_velocity_rad_s[i].allFinite()) bad = i;
  }
  if (bad == n) return;
  const std::size_t i = bad;
  std::ostringstream m;
  m.precision(4);
  const Vec3& x = p_.position_m[i];
  const Vec3& v = p_.velocity_m_s[i];
  m << "particle " << i << " (id " << p_.id[i] << ") at step " << step_ << ", t = " << time_s_ << " s: ";
  if (!v.allFinite() || !x.allFinite() || !p_.angular_velocity_rad_s[i].allFinite())
    m << "NaN or infinite state (position " << x.transpose() << " m, velocity " << v.transpose() << " m/s)";
  else
    m << "speed " << v.norm() << " m/s at (" << x.transpose() << ") m exceeds the bound " << bound << " m/s"
      << (cfg_.max_speed_m_s > 0 ? " (max_speed_m_s)" : " (r_min / dt: beyond it a particle moves its own radius in one step)");
  m << " (guard every " << cfg_.guard_every_steps << " steps: the last check passed at step "
    << step_ - cfg_.guard_every_steps << "). Likely cause: ";
  // The time step against the Rayleigh and collision times, and the largest
  // overlap of this particle (an overlap at insertion releases its elastic
  // energy in a few steps).
  const TimeStepReport& r = time_step_report_;
  m << "time step " << cfg_.time_step_s << " s";
  if (r.percent_of_rayleigh > 0) m << " = " << r.percent_of_rayleigh << " % of the Rayleigh time " << r.rayleigh_time_s << " s";
  if (r.steps_per_collision > 0) m << ", " << r.steps_per_collision << " steps per collision";
  m << " (rules: <= " << 100 * cfg_.max_fraction_of_rayleigh << " %, >= " << cfg_.min_steps_per_collision << " steps)";
  double worst = 0;
  std::size_t worst_j = n;
  if (x.allFinite())
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i || !p_.position_m[j].allFinite()) continue;
      const double ov = p_.radius_m[i] + p_.radius_m[j] - (p_.position_m[j] - x).norm();
      if (ov > worst) {
        worst = ov;
        worst_j = j;
      }
    }
  if (worst_j < n)
    m << "; largest overlap with particle " << worst_j << ": " << 100 * worst / std::min(p_.radius_m[i], p_.radius_m[worst_j])
      << " % of the smaller radius (overlaps above a few % at insertion blow particles apart)";
  else
    m << "; no overlapping particle now";
  m << ". Reduce the time step, check the insertion for overlaps, or the forces a hook adds (drag).";
  throw DivergenceError(m.str());
}

double DemSystem::MaxSpeed_m_s() const {
  double v = 0;
  for (const Vec3& x : p_.velocity_m_s) v = std::max(v, x.norm());
  return v;
}

}  // namespace demcal::dem
