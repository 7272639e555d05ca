// The divergence guard (issue 15): a run whose state becomes non-finite or
// whose particles move faster than the stated bound stops with
// DivergenceError naming the particle, the step and the time, and the likely
// cause; a sound run never trips it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "demcal/dem/system.hpp"
#include "scene.hpp"

namespace demcal::dem::test {
namespace {

std::string RunUntilDiverged(DemSystem& s, long max_steps, long* steps_done) {
  for (long k = 0; k < max_steps; ++k) {
    try {
      s.Step();
    } catch (const DivergenceError& e) {
      *steps_done = k + 1;
      return e.what();
    }
  }
  *steps_done = max_steps;
  return "";
}

// Absurd time step: two touching spheres, dt = 5 collision times (the time
// step rules loosened so Setup lets it through). The explicit scheme is
// unstable for omega dt > 2 (omega = pi / t_c): the overlap grows by a factor
// of about (omega dt)^2 per step and the speed passes r / dt within a few
// steps. The guard must stop it, name a particle, the step, the time and the
// time step against the collision time.
TEST(DivergenceGuard, AbsurdTimeStepStopsWithParticleStepAndCause) {
  DemConfig cfg;
  cfg.gravity_m_s2 = Vec3::Zero();
  cfg.law.normal = NormalModel::kLinear;
  cfg.law.rolling = RollingModel::kNone;
  cfg.max_fraction_of_rayleigh = 1e9;
  cfg.min_steps_per_collision = 0;
  cfg.time_step_s = 5 * 2.6e-4;  // linear contact: t_c about 2.6e-4 s (head-on test)
  cfg.guard_every_steps = 1;
  Scene sc = MakeScene(cfg, Coeffs(0.9, 0.5), Coeffs(0.9, 0.5));
  auto& p = sc.sys->particles();
  p.AddSphere(Vec3(-0.99 * kRadius_m, 0, 0), kRadius_m, kDensity_kg_m3, sc.abs, Vec3::Zero());
  p.AddSphere(Vec3(0.99 * kRadius_m, 0, 0), kRadius_m, kDensity_kg_m3, sc.abs, Vec3::Zero());
  sc.sys->Setup();
  long n = 0;
  const std::string msg = RunUntilDiverged(*sc.sys, 200, &n);
  ASSERT_FALSE(msg.empty()) << "no DivergenceError in 200 steps";
  EXPECT_LT(n, 50);
  EXPECT_NE(msg.find("particle "), std::string::npos) << msg;
  EXPECT_NE(msg.find("at step " + std::to_string(sc.sys->step_count())), std::string::npos) << msg;
  EXPECT_NE(msg.find("t = "), std::string::npos) << msg;
  EXPECT_NE(msg.find("steps per collision"), std::string::npos) << msg;
  EXPECT_NE(msg.find("Likely cause"), std::string::npos) << msg;
}

// A NaN put into one particle is found at the next check, by index.
TEST(DivergenceGuard, NaNNamesTheParticle) {
  DemConfig cfg;
  cfg.time_step_s = 1e-5;
  cfg.guard_every_steps = 10;
  Scene sc = MakeScene(cfg, Coeffs(0.9, 0.5), Coeffs(0.9, 0.5));
  auto& p = sc.sys->particles();
  for (int i = 0; i < 5; ++i)
    p.AddSphere(Vec3(4.0 * i * kRadius_m, 0, 0), kRadius_m, kDensity_kg_m3, sc.abs, Vec3::Zero());
  sc.sys->Setup();
  p.velocity_m_s[3].z() = std::numeric_limits<double>::quiet_NaN();
  long n = 0;
  const std::string msg = RunUntilDiverged(*sc.sys, 100, &n);
  ASSERT_FALSE(msg.empty());
  EXPECT_EQ(n, 10) << "checked every 10 steps";
  EXPECT_NE(msg.find("particle 3 "), std::string::npos) << msg;
  EXPECT_NE(msg.find("NaN"), std::string::npos) << msg;
}

// The bound: a sphere in free fall passes 1 m/s after t = 1 / 9.81 s; with
// max_speed_m_s = 1 the guard (every step) stops it at the first step past
// that time, and not before.
TEST(DivergenceGuard, SpeedBoundTripsAtTheKinematicTime) {
  DemConfig cfg;
  cfg.time_step_s = 2e-5;  // 17 % of the Rayleigh time (rule: <= 30 %)
  cfg.guard_every_steps = 1;
  cfg.max_speed_m_s = 1.0;
  Scene sc = MakeScene(cfg, Coeffs(0.9, 0.5), Coeffs(0.9, 0.5));
  sc.sys->particles().AddSphere(Vec3::Zero(), kRadius_m, kDensity_kg_m3, sc.abs, Vec3::Zero());
  sc.sys->Setup();
  long n = 0;
  const std::string msg = RunUntilDiverged(*sc.sys, 10000, &n);
  ASSERT_FALSE(msg.empty());
  // v(t) = g t exactly in the velocity-Verlet scheme without contacts.
  const double t_trip = n * cfg.time_step_s;
  EXPECT_GT(t_trip, 1.0 / 9.81);
  EXPECT_LE(t_trip, 1.0 / 9.81 + cfg.time_step_s * 1.0001);
  EXPECT_NE(msg.find("exceeds the bound 1 m/s (max_speed_m_s)"), std::string::npos) << msg;
}

// The default bound is r_min / dt, and a sound run (a bouncing sphere on a
// plane at the reference time step) never trips it.
TEST(DivergenceGuard, DefaultBoundIsRadiusPerStepAndASoundRunPasses) {
  DemConfig cfg;
  cfg.time_step_s = 1e-5;
  Scene sc = MakeScene(cfg, Coeffs(0.9, 0.5), Coeffs(0.9, 0.5));
  sc.sys->particles().AddSphere(Vec3(0, 0, 0.05), kRadius_m, kDensity_kg_m3, sc.abs, Vec3::Zero());
  sc.sys->AddWall(std::make_unique<PlaneWall>(sc.wall, Vec3::Zero(), Vec3(0, 0, 1), "floor"));
  sc.sys->Setup();
  EXPECT_DOUBLE_EQ(sc.sys->SpeedBound_m_s(), kRadius_m / 1e-5);
  EXPECT_NO_THROW(sc.sys->Run(30000));  // 0.3 s: falls 5 cm, bounces
  EXPECT_LT(sc.sys->MaxSpeed_m_s(), 1.5);
}

}  // namespace
}  // namespace demcal::dem::test
