// Small helpers to build test scenes: reference ABS spheres (d = 2.93 mm,
// rho = 1053 kg/m3) and a wall material, with the contact stiffness used in
// the later runs (linear K from Young's modulus 5e6 Pa, hooke convention,
// about 1,050 N/m particle-particle), unless a test says otherwise.
#pragma once
#include <memory>
#include <random>

#include "demcal/dem/system.hpp"
#include "demcal/dem/walls.hpp"

namespace demcal::dem::test {

inline constexpr double kDiameter_m = 2.93e-3;
inline constexpr double kRadius_m = 0.5 * kDiameter_m;
inline constexpr double kDensity_kg_m3 = 1053.0;
inline constexpr double kYoung_pa = 5.0e6;

struct Scene {
  std::unique_ptr<DemSystem> sys;
  int abs = 0, wall = 0;
};

inline Scene MakeScene(DemConfig cfg, PairCoefficients pp, PairCoefficients pw) {
  Scene s;
  s.sys = std::make_unique<DemSystem>(cfg);
  s.abs = s.sys->materials().Add({"abs", kDensity_kg_m3, kYoung_pa, 0.35});
  s.wall = s.sys->materials().Add({"wall", 1190.0, kYoung_pa, 0.35});
  s.sys->materials().SetPair(s.abs, s.abs, pp);
  s.sys->materials().SetPair(s.abs, s.wall, pw);
  return s;
}

inline PairCoefficients Coeffs(double e, double mu_s, double mu_r = 0.0) {
  PairCoefficients c;
  c.restitution = e;
  c.static_friction = mu_s;
  c.rolling_friction = mu_r;
  return c;
}

// `count` reference spheres in a cone (bottom radius, tan of the half
// angle, 0.2 m tall) with a floor: a square lattice of pitch 3.5 mm, layer by
// layer from z = 4 mm, each sphere jittered by up to 0.2 mm (seeded), so the
// poured packing is random; rolling model A, e = 0.5, mu_s = 0.5, mu_r =
// 0.05 against each other and the walls; Setup() done.
inline std::unique_ptr<DemSystem> MakeJitteredConeBed(double bottom_radius_m, double tan_half_angle, int count,
                                                      unsigned seed, double time_step_s) {
  DemConfig cfg;
  cfg.time_step_s = time_step_s;
  cfg.law.rolling = RollingModel::kA;
  Scene s = MakeScene(cfg, Coeffs(0.5, 0.5, 0.05), Coeffs(0.5, 0.5, 0.05));
  s.sys->AddWall(MakeConeWall(s.wall, 0.0, bottom_radius_m, 0.2, bottom_radius_m + 0.2 * tan_half_angle));
  s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, Vec3::Zero(), Vec3::UnitZ(), "floor"));
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-2e-4, 2e-4);
  const double pitch = 3.5e-3;
  int placed = 0;
  for (int layer = 0; placed < count; ++layer) {
    const double z = 0.004 + layer * pitch;
    const double r_max = bottom_radius_m + z * tan_half_angle - kRadius_m - 1e-3;
    const int n = static_cast<int>(r_max / pitch);
    for (int i = -n; i <= n && placed < count; ++i)
      for (int j = -n; j <= n && placed < count; ++j) {
        const double x = i * pitch, y = j * pitch;
        if (x * x + y * y > r_max * r_max) continue;
        s.sys->particles().AddSphere(Vec3(x + jitter(rng), y + jitter(rng), z + jitter(rng)), kRadius_m,
                                     kDensity_kg_m3, s.abs);
        ++placed;
      }
  }
  s.sys->Setup();
  return std::move(s.sys);
}

}  // namespace demcal::dem::test
