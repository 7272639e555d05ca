// The impact-speed restitution law (impact_restitution.hpp: 1 - e(v) =
// (1 - e_ref) (v / v_ref)^alpha, the damping fixed at a contact's first step)
// must hold for every impact, not only the first: a contact's cached damping
// belongs to that contact and is cleared when it ends, also when its
// tangential spring never moved (a head-on bounce), and it survives a
// checkpoint written in the middle of a contact.
#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

#include "demcal/dem/impact_restitution.hpp"
#include "demcal/dem/io.hpp"
#include "scene.hpp"

namespace demcal::dem::test {
namespace {

constexpr double kEref = 0.8, kAlpha = 0.2, kVref_m_s = 1.0;

// A sphere dropped head-on (no tangential motion) on a floor, H = 0.5 m, dt
// 1e-6 s, restitution exponent alpha = 0.2 against the floor.
Scene MakeDrop() {
  DemConfig cfg;
  cfg.time_step_s = 1e-6;
  cfg.law.rolling = RollingModel::kNone;
  PairCoefficients pw = Coeffs(kEref, 0.4);
  pw.restitution_exponent = kAlpha;
  pw.restitution_reference_speed_m_s = kVref_m_s;
  Scene s = MakeScene(cfg, Coeffs(kEref, 0.4), pw);
  s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, Vec3::Zero(), Vec3::UnitZ(), "floor"));
  s.sys->particles().AddSphere(Vec3(0, 0, kRadius_m + 0.5), kRadius_m, kDensity_kg_m3, s.abs);
  s.sys->Setup();
  return s;
}

struct Bounce {
  double v_in_m_s, v_out_m_s;
};

// Steps until `count` bounces have ended (or `max_steps`); for each, the
// normal speed on the last step before the overlap and on the first after it.
std::vector<Bounce> Bounces(DemSystem& sys, int count, long max_steps, bool* in_contact_at_stop = nullptr,
                            long stop_at_step = -1) {
  std::vector<Bounce> out;
  auto& p = sys.particles();
  bool touching = false;
  double v_before = 0;
  for (long k = 0; k < max_steps && static_cast<int>(out.size()) < count; ++k) {
    if (stop_at_step >= 0 && sys.step_count() == stop_at_step) {
      if (in_contact_at_stop) *in_contact_at_stop = touching;
      return out;
    }
    const double v_prev = p.velocity_m_s[0].z();
    sys.Step();
    const bool now = p.position_m[0].z() < kRadius_m;
    if (now && !touching) v_before = -v_prev;
    if (!now && touching) out.push_back({v_before, p.velocity_m_s[0].z()});
    touching = now;
  }
  return out;
}

// Linear law: e(v) of each bounce from beta(e(v)) exactly (the spring-dashpot's
// restitution does not depend on the speed once beta is fixed); gravity over
// a 0.3 ms contact and the step change it by far less than the 0.3 % allowed.
// With the damping kept from the first bounce (the bug this guards), the
// second bounce came out at e(v1) = 0.749 instead of e(v2) = 0.764.
TEST(ImpactRestitution, EveryHeadOnBounceOnAWallHasTheRestitutionOfItsOwnImpactSpeed) {
  Scene s = MakeDrop();
  const std::vector<Bounce> b = Bounces(*s.sys, 3, 3'000'000);
  ASSERT_EQ(b.size(), 3u);
  for (std::size_t k = 0; k < b.size(); ++k) {
    const double expected = ImpactSpeedRestitution(kEref, kAlpha, kVref_m_s, b[k].v_in_m_s);
    EXPECT_NEAR(b[k].v_out_m_s / b[k].v_in_m_s, expected, 0.003 * expected)
        << "bounce " << k + 1 << " at " << b[k].v_in_m_s << " m/s";
  }
  // The bounces are distinguishable: slower impacts are less damped.
  EXPECT_GT(b[1].v_out_m_s / b[1].v_in_m_s, b[0].v_out_m_s / b[0].v_in_m_s + 0.01);
}

// A checkpoint written while the sphere is on the floor: the restarted run
// must finish the bounce (and the next) bit for bit as the uninterrupted one.
TEST(ImpactRestitution, ACheckpointInTheMiddleOfAnImpactKeepsItsDamping) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demcal_test_impact_beta";
  std::filesystem::create_directories(dir);
  const std::string ckpt = (dir / "mid_contact.h5").string();
  // First impact at about sqrt(2 H / g) = 0.3193 s; the contact lasts ~0.3 ms.
  const long stop = 319'400;
  Scene a = MakeDrop();
  bool in_contact = false;
  ASSERT_TRUE(Bounces(*a.sys, 1, stop + 10, &in_contact, stop).empty());
  ASSERT_TRUE(in_contact) << "the checkpoint must fall inside the first contact";
  WriteCheckpoint(*a.sys, ckpt);
  const std::vector<Bounce> straight = Bounces(*a.sys, 2, 2'000'000);

  Scene b = MakeDrop();
  ReadCheckpoint(*b.sys, ckpt);
  // Both runs start their bounce record inside the contact (its v_in is not
  // read): the first record is the bounce in progress, the second the next.
  const std::vector<Bounce> resumed = Bounces(*b.sys, 2, 2'000'000);
  ASSERT_EQ(resumed.size(), 2u);
  ASSERT_EQ(straight.size(), 2u);
  EXPECT_EQ(resumed[0].v_out_m_s, straight[0].v_out_m_s) << "the bounce in progress at the checkpoint";
  EXPECT_EQ(resumed[1].v_out_m_s, straight[1].v_out_m_s) << "the next bounce";
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace demcal::dem::test
