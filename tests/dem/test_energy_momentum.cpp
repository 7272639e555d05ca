// Conservation checks (issue 2, test 5).
#include <gtest/gtest.h>

#include <random>

#include "scene.hpp"

namespace demcal::dem::test {
namespace {

// 1,000 elastic (e = 1), frictionless spheres in a box of six plane walls,
// no gravity: kinetic + elastic energy drifts < 0.1 % over 100,000 steps.
TEST(Conservation, ElasticGasInABoxConservesEnergyWithinPointOnePercentOver100kSteps) {
  DemConfig cfg;
  cfg.time_step_s = 5e-6;  // linear K ~ 1,050 N/m: t_c = 2.6e-4 s, 52 steps
  cfg.gravity_m_s2 = Vec3::Zero();
  cfg.law.rolling = RollingModel::kNone;
  Scene s = MakeScene(cfg, Coeffs(1.0, 0.0), Coeffs(1.0, 0.0));
  const double box = 0.04;  // m; 1,000 spheres: solid fraction 0.2
  for (int a = 0; a < 3; ++a) {
    Vec3 n = Vec3::Zero();
    n[a] = 1.0;
    s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, Vec3::Zero(), n, "low"));
    s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, box * n, -n, "high"));
  }
  std::mt19937 rng(42);
  std::normal_distribution<double> vel(0.0, 0.3);
  const int per_side = 10;
  const double pitch = box / per_side;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j)
      for (int k = 0; k < per_side; ++k)
        s.sys->particles().AddSphere(Vec3((i + 0.5) * pitch, (j + 0.5) * pitch, (k + 0.5) * pitch), kRadius_m,
                                     kDensity_kg_m3, s.abs, Vec3(vel(rng), vel(rng), vel(rng)));
  s.sys->Setup();
  auto energy = [&] { return s.sys->KineticEnergy_j() + s.sys->ElasticEnergy_j(); };
  const double e0 = energy();
  double worst = 0;
  for (int block = 0; block < 100; ++block) {
    s.sys->Run(1000);
    worst = std::max(worst, std::abs(energy() - e0) / e0);
  }
  EXPECT_LT(worst, 1e-3);
  EXPECT_GT(s.sys->neighbor_list().builds(), 10) << "particles must have moved and collided";
}

// Without walls or gravity, contacts (with friction and rolling resistance)
// exchange equal and opposite forces and torques about the contact point:
// linear and angular momentum stay at their initial values to round-off.
TEST(Conservation, ContactsConserveLinearAndAngularMomentumToRoundOff) {
  DemConfig cfg;
  cfg.time_step_s = 5e-6;
  cfg.gravity_m_s2 = Vec3::Zero();
  cfg.law.rolling = RollingModel::kA;
  Scene s = MakeScene(cfg, Coeffs(0.6, 0.5, 0.05), Coeffs(0.6, 0.5, 0.05));
  std::mt19937 rng(7);
  std::normal_distribution<double> vel(0.0, 0.5);
  const int per_side = 10;
  const double pitch = 1.05 * kDiameter_m;
  for (int i = 0; i < per_side; ++i)
    for (int j = 0; j < per_side; ++j)
      for (int k = 0; k < per_side; ++k) {
        auto idx = s.sys->particles().AddSphere(Vec3(i * pitch, j * pitch, k * pitch), kRadius_m, kDensity_kg_m3,
                                                s.abs, Vec3(vel(rng), vel(rng), vel(rng)));
        s.sys->particles().angular_velocity_rad_s[idx] = Vec3(vel(rng), vel(rng), vel(rng)) * 300.0;
      }
  s.sys->Setup();
  const Vec3 p0 = s.sys->LinearMomentum();
  const Vec3 l0 = s.sys->AngularMomentum();
  double p_scale = 0, l_scale = 0;
  const auto& p = s.sys->particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    p_scale += p.mass_kg[i] * p.velocity_m_s[i].norm();
    l_scale += p.mass_kg[i] * p.position_m[i].norm() * p.velocity_m_s[i].norm() +
               p.inertia_kg_m2[i] * p.angular_velocity_rad_s[i].norm();
  }
  s.sys->Run(20000);
  EXPECT_LT((s.sys->LinearMomentum() - p0).norm(), 1e-12 * p_scale);
  EXPECT_LT((s.sys->AngularMomentum() - l0).norm(), 1e-11 * l_scale);
}


// ElasticEnergy_j of a Hertz pair of unequal spheres and of a sphere on a
// wall, each with a loaded tangential spring, against the formulas written
// out here: 2/5 k_H delta^{5/2} + 1/2 k_t |xi|^2 with k_H = 4/3 Y* sqrt(R*),
// Y* = Y / (2 (1 - nu^2)) for one material against itself, R* = R_1 R_2 /
// (R_1 + R_2) for the pair and R_1 for the wall, k_t = (k_t / k_n) x
// 3/2 k_H delta^{1/2} (Hertz's tangent stiffness). Catches a pair energy
// computed with one radius as R*, or wall springs left out.
TEST(Conservation, ElasticEnergyOfHertzPairAndWallContactWithSprings) {
  DemConfig cfg;
  cfg.time_step_s = 1e-6;
  cfg.gravity_m_s2 = Vec3::Zero();
  cfg.law.normal = NormalModel::kHertzTsuji;
  cfg.law.rolling = RollingModel::kNone;
  Scene s = MakeScene(cfg, Coeffs(0.8, 0.5), Coeffs(0.8, 0.5));
  const double r1 = kRadius_m, r2 = 0.6 * kRadius_m, d12 = 0.02 * r2, dw = 0.01 * r1;
  // sphere 1 touches the floor (z = 0) with overlap dw and sphere 2 with overlap d12
  s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, Vec3::Zero(), Vec3(0, 0, 1), "floor"));
  auto& p = s.sys->particles();
  p.AddSphere(Vec3(0, 0, r1 - dw), r1, kDensity_kg_m3, s.abs, Vec3::Zero());
  p.AddSphere(Vec3(r1 + r2 - d12, 0, r1 - dw), r2, kDensity_kg_m3, s.abs, Vec3::Zero());
  s.sys->Setup();
  const Vec3 xi_pair(0, 2e-6, 1e-6), xi_wall(3e-6, 0, 0);
  ASSERT_EQ(s.sys->neighbor_list().num_pairs(), 1u);
  s.sys->mutable_neighbor_list().history[0].tangential_spring_m = xi_pair;
  // the floor is wall 0 with one facet: sphere 0's slot is 0
  s.sys->wall_history()[0].tangential_spring_m = xi_wall;
  const double nu = 0.35, y_eff = kYoung_pa / (2.0 * (1.0 - nu * nu));
  const double ratio = cfg.law.tangential_stiffness_ratio;
  auto energy = [&](double r_eff, double delta, const Vec3& xi) {
    const double k_h = 4.0 / 3.0 * y_eff * std::sqrt(r_eff);
    const double k_t = ratio * 1.5 * k_h * std::sqrt(delta);
    return 0.4 * k_h * std::pow(delta, 2.5) + 0.5 * k_t * xi.squaredNorm();
  };
  // sphere 1 (index 0) and the floor; sphere 2 does not reach it
  const double expected = energy(r1 * r2 / (r1 + r2), d12, xi_pair) + energy(r1, dw, xi_wall);
  EXPECT_NEAR(s.sys->ElasticEnergy_j(), expected, 1e-9 * expected);
}

}  // namespace
}  // namespace demcal::dem::test
