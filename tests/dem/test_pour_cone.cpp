// Pour 5,000 spheres into a cone (issue 2, test 6): the bed comes to rest,
// the solid fraction of its core lies in 0.55-0.64 (random packings of
// frictional spheres: loose 0.55 to close 0.64), and a restart from a
// mid-run checkpoint reproduces the uninterrupted run.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "demcal/dem/io.hpp"
#include "scene.hpp"

namespace demcal::dem::test {
namespace {

constexpr double kConeBottomR = 0.02, kConeTan = 0.57735;  // 30 deg half angle
constexpr double kDt = 1e-5;

// Square lattice (pitch 3.5 mm) inside the cone, layer by layer, with a
// small seeded jitter so the packing is random (scene.hpp).
std::unique_ptr<DemSystem> MakeConeBed() { return MakeJitteredConeBed(kConeBottomR, kConeTan, 5000, 2026, kDt); }

double CoreSolidFraction(const DemSystem& sys, double z_lo, double z_hi, double r_core) {
  double v = 0;
  const auto& p = sys.particles();
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& x = p.position_m[i];
    if (x.z() > z_lo && x.z() < z_hi && std::hypot(x.x(), x.y()) < r_core) v += SphereVolume_m3(p.radius_m[i]);
  }
  return v / (kPi * r_core * r_core * (z_hi - z_lo));
}

TEST(PourIntoCone, BedComesToRestWithCoreSolidFractionInRandomPackingRangeAndRestartReproducesTheRun) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demcal_test_pour";
  std::filesystem::create_directories(dir);
  const std::string ckpt = (dir / "mid.h5").string();
  const long total_steps = 40000, mid_steps = 30000;  // 0.4 s, checkpoint at 0.3 s

  auto run = MakeConeBed();
  ASSERT_EQ(run->particles().size(), 5000u);
  run->Run(mid_steps);
  WriteCheckpoint(*run, ckpt);
  run->Run(total_steps - mid_steps);

  // At rest: kinetic energy per particle below 1e-4 of the energy of a fall
  // of one diameter, 99 % of the particles slower than 1 mm/s and none faster
  // than 5 cm/s (a few surface rattlers still creep at 0.4 s: measured max
  // 1-2 cm/s, 99th percentile 0.05 mm/s).
  const double m = run->particles().mass_kg[0];
  EXPECT_LT(run->KineticEnergy_j() / 5000.0, 1e-4 * m * 9.81 * kDiameter_m);
  std::vector<double> speeds;
  for (const Vec3& v : run->particles().velocity_m_s) speeds.push_back(v.norm());
  std::sort(speeds.begin(), speeds.end());
  EXPECT_LT(speeds[4950], 1e-3);
  EXPECT_LT(speeds.back(), 0.05);
  double top = 0;
  for (const Vec3& x : run->particles().position_m) top = std::max(top, x.z());
  ASSERT_GT(top, 0.03) << "bed unexpectedly shallow";
  // Core: 4 diameters clear of the floor, the cone wall and the heap's
  // surface (axis to 12 mm, z from 12 mm to 5 diameters below the top).
  const double phi = CoreSolidFraction(*run, 0.012, top - 5.0 * kDiameter_m, 0.012);
  std::printf("bed top %.4f m, core solid fraction %.4f\n", top, phi);
  EXPECT_GE(phi, 0.55);
  EXPECT_LE(phi, 0.64);

  // Restart: same set-up, state from the checkpoint, run the second half.
  auto restarted = MakeConeBed();
  ReadCheckpoint(*restarted, ckpt);
  EXPECT_EQ(restarted->step_count(), mid_steps);
  restarted->Run(total_steps - mid_steps);
  double max_dx = 0;
  for (std::size_t i = 0; i < 5000; ++i)
    max_dx = std::max(max_dx, (restarted->particles().position_m[i] - run->particles().position_m[i]).norm());
  EXPECT_EQ(max_dx, 0.0) << "restart must continue bit for bit (same thread count)";

  // Snapshot output that ParaView opens: HDF5 + XDMF naming the datasets.
  SnapshotWriter snaps((dir / "bed").string());
  snaps.Write(*run);
  std::ifstream xmf(snaps.xdmf_path());
  std::stringstream ss;
  ss << xmf.rdbuf();
  EXPECT_NE(ss.str().find("NumberOfElements=\"5000\""), std::string::npos);
  EXPECT_NE(ss.str().find("bed.h5:/snapshot_000000/position_m"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(snaps.h5_path()));
}

TEST(Checkpoint, ReadingIntoADifferentlyConfiguredSystemIsRejected) {
  const std::string ckpt = (std::filesystem::temp_directory_path() / "demcal_ckpt_mismatch.h5").string();
  DemConfig cfg;
  cfg.time_step_s = kDt;
  Scene a = MakeScene(cfg, Coeffs(0.5, 0.5), Coeffs(0.5, 0.5));
  a.sys->particles().AddSphere(Vec3::Zero(), kRadius_m, kDensity_kg_m3, a.abs);
  a.sys->Setup();
  WriteCheckpoint(*a.sys, ckpt);
  Scene b = MakeScene(cfg, Coeffs(0.7, 0.5), Coeffs(0.5, 0.5));
  b.sys->particles().AddSphere(Vec3::Zero(), kRadius_m, kDensity_kg_m3, b.abs);
  b.sys->Setup();
  EXPECT_THROW(ReadCheckpoint(*b.sys, ckpt), SetupError);
}

}  // namespace
}  // namespace demcal::dem::test
