// LIGGGHTS export (issue 17): the coefficients in LIGGGHTS' conventions
// checked against formulas written out here (not taken from the code under
// test), the refusals, the vessel mesh against the profile, and the dump
// reader. The cross-code runs are tests/cli/export_liggghts.sh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "demcal/calib/export_liggghts.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/dem/contact_law.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;

ParameterSet Measured() {
  return LoadParameterSet(std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/parameter_sets/measured.toml");
}

double SphereMass(double d, double rho) { return rho * kPi / 6.0 * d * d * d; }

// LIGGGHTS-PUBLIC normal_model_hooke.h: kn = 16/15 sqrt(reff) Yeff (15 meff v^2 / (16 sqrt(reff) Yeff))^(1/5),
// Yeff = 1 / ((1 - nu1^2)/Y1 + (1 - nu2^2)/Y2).
double HookeKn(double y, double nu, double reff, double meff, double v) {
  const double yeff = 1.0 / (2.0 * (1.0 - nu * nu) / y);
  const double s = std::sqrt(reff);
  return 16.0 / 15.0 * s * yeff * std::pow(15.0 * meff * v * v / (16.0 * s * yeff), 0.2);
}

// Restitution of a linear spring-dashpot (mass m, spring k, dashpot c) that
// separates when the overlap returns to zero: e = exp(-zeta pi / sqrt(1 - zeta^2)),
// zeta = c / (2 sqrt(m k)) (damped harmonic oscillator, half period).
double LinearRestitution(double m, double k, double c) {
  const double zeta = c / (2.0 * std::sqrt(m * k));
  return std::exp(-zeta * kPi / std::sqrt(1.0 - zeta * zeta));
}

TEST(ExportLiggghts, StiffnessIsDemcalsPairStiffnessInTheHookeConvention) {
  const ParameterSet s = Measured();
  const double d = s.particle.diameter_m, rho = s.particle.density_kg_m3, m = SphereMass(d, rho);
  const double y = s.contact.young_modulus_pa, nu = s.contact.poisson_ratio, v = s.contact.characteristic_velocity_m_s;
  const LiggghtsPairCoefficients pp = LiggghtsPair(s, Pair::kPp, d, rho, m, 90.0);
  const LiggghtsPairCoefficients pw = LiggghtsPair(s, Pair::kPw, d, rho, m, 90.0);
  // pp: two spheres (reff = r/2, meff = m/2); pw: sphere on a wall (reff = r, meff = m).
  EXPECT_NEAR(pp.kn_n_m, HookeKn(y, nu, d / 4, m / 2, v), 1e-9 * pp.kn_n_m);
  EXPECT_NEAR(pw.kn_n_m, HookeKn(y, nu, d / 2, m, v), 1e-9 * pw.kn_n_m);
  EXPECT_NEAR(pp.kt_n_m / pp.kn_n_m, s.contact.tangential_stiffness_ratio, 1e-12);
}

TEST(ExportLiggghts, GivenStiffnessIsExportedAsIs) {
  ParameterSet s = Measured();
  s.contact.normal_stiffness_n_m = 2500.0;
  const double m = SphereMass(s.particle.diameter_m, s.particle.density_kg_m3);
  const auto pw = LiggghtsPair(s, Pair::kPw, s.particle.diameter_m, s.particle.density_kg_m3, m, 90.0);
  EXPECT_DOUBLE_EQ(pw.kn_n_m, 2500.0);
}

TEST(ExportLiggghts, AbsoluteDampingGivesTheSetsRestitutionForTheContactMass) {
  const ParameterSet s = Measured();
  const double d = s.particle.diameter_m, rho = s.particle.density_kg_m3, m = SphereMass(d, rho);
  for (double mc : {m, 0.5 * m}) {
    const auto pp = LiggghtsPair(s, Pair::kPp, d, rho, mc, 90.0);
    const auto pw = LiggghtsPair(s, Pair::kPw, d, rho, mc, 90.0);
    EXPECT_NEAR(LinearRestitution(mc, pp.kn_n_m, pp.gamman_abs_kg_s), s.pp.restitution, 1e-12);
    EXPECT_NEAR(LinearRestitution(mc, pw.kn_n_m, pw.gamman_abs_kg_s), s.pw.restitution, 1e-12);
    EXPECT_DOUBLE_EQ(pp.gammat_abs_kg_s, pp.gamman_abs_kg_s);  // demcal tangential_damping_ratio = 1
  }
}

TEST(ExportLiggghts, CdtCoefficientOnAVGrooveIsDividedByCosineOfTheFlankTilt) {
  const ParameterSet s = Measured();
  const double d = s.particle.diameter_m, rho = s.particle.density_kg_m3, m = SphereMass(d, rho);
  // Flank tilt b = 90 - psi: demcal's torque about the rolling axis is mu |F_n| R cos b, CDT's mu |F_n| R cos^2 b.
  EXPECT_NEAR(LiggghtsPair(s, Pair::kPp, d, rho, m, 45.0).rolling_friction, s.pp.rolling_friction / std::cos(kPi / 4),
              1e-15);
  EXPECT_NEAR(LiggghtsPair(s, Pair::kPw, d, rho, m, 60.0).rolling_friction, s.pw.rolling_friction / std::cos(kPi / 6),
              1e-15);
  EXPECT_DOUBLE_EQ(LiggghtsPair(s, Pair::kPw, d, rho, m, 90.0).rolling_friction, s.pw.rolling_friction);
}

std::string RefusalOf(ParameterSet s) {
  try {
    CheckLiggghtsCompatible(s, LiggghtsCase::kFreeFall);
  } catch (const ExportUnsupportedError& e) {
    return e.what();
  }
  return "";
}

// LIGGGHTS `model hertz` (normal_model_hertz.h) with restitution e_L:
// m x'' = -4/3 Y* sqrt(R) x^3/2 - 2 sqrt(5/6) |beta(e_L)| sqrt(2 Y* sqrt(R x) m) x',
// force clipped at zero (limitForce on). In units m = 1, 4/3 Y* sqrt(R) = 1 and
// impact speed 1 (e does not depend on it for this form):
// s'' = -s^3/2 - sqrt(5) |beta| s^1/4 s'. Integrated here (RK4) until the
// sphere leaves (s back to 0): the rebound speed is the restitution.
double LiggghtsHertzCollisionRestitution(double e_l) {
  const double le = std::log(e_l);
  const double c = std::sqrt(5.0) * std::abs(le / std::sqrt(le * le + kPi * kPi));
  auto acc = [c](double x, double v) {
    if (x <= 0) return 0.0;
    return std::min(0.0, -std::pow(x, 1.5) - c * std::pow(x, 0.25) * v);
  };
  double x = 0, v = 1, h = 1e-5;
  for (int i = 0; i < 10000000; ++i) {
    const double k1x = v, k1v = acc(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = acc(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = acc(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = acc(x + h * k3x, v + h * k3v);
    x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    v += h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (x <= 0 && i > 10) return -v;
  }
  return -1;
}

TEST(ExportLiggghts, HertzTsujiRestitutionMapsSoThatLiggghtsHertzReboundsWithTheSetsE) {
  // demcal's Tsuji alpha(e) for the set's e; the exported e_L in LIGGGHTS'
  // own law must give back e (integrated above, independently of demcal).
  for (double e : {0.5, 0.75, 0.8, 0.95}) {
    const double alpha = dem::TsujiAlphaForRestitution(e);
    const double e_l = LiggghtsHertzRestitution(alpha);
    EXPECT_NEAR(LiggghtsHertzCollisionRestitution(e_l), e, 2e-3) << "e = " << e << ", e_L = " << e_l;
    EXPECT_NE(e_l, e);  // the two codes' "e" differ: typing e into LIGGGHTS would be wrong
  }
  // Too dissipative for LIGGGHTS' form: alpha >= sqrt(5).
  EXPECT_THROW(LiggghtsHertzRestitution(2.3), std::invalid_argument);
}

TEST(ExportLiggghts, HertzTsujiIsExportedForTheDropOnly) {
  ParameterSet s = Measured();
  s.contact.normal_model = "hertz_tsuji";
  EXPECT_NO_THROW(CheckLiggghtsCompatible(s, LiggghtsCase::kFreeFall));
  for (LiggghtsCase c : {LiggghtsCase::kLaunchRamp, LiggghtsCase::kSpoutedBedFill}) {
    try {
      CheckLiggghtsCompatible(s, c);
      ADD_FAILURE() << "hertz_tsuji exported for " << ToString(c);
    } catch (const ExportUnsupportedError& e) {
      EXPECT_NE(std::string(e.what()).find("tangential"), std::string::npos) << e.what();
    }
  }
}

TEST(ExportLiggghts, ModelsWithoutCounterpartAreRefusedNamingTheKey) {
  ParameterSet s = Measured();
  EXPECT_EQ(RefusalOf(s), "");
  s.contact.normal_model = "hertz_kuwabara_kono";
  EXPECT_NE(RefusalOf(s).find("contact.normal_model"), std::string::npos);
  s = Measured();
  s.contact.rolling_model = "B";
  EXPECT_NE(RefusalOf(s).find("contact.rolling_model"), std::string::npos);
  s.contact.rolling_model = "C";
  EXPECT_EQ(RefusalOf(s), "");
  // Load-dependent friction: no constant Coulomb coefficient to write for the bed.
  s = Measured();
  s.mechanisms["load_friction_exponent"] = 0.33;
  try {
    CheckLiggghtsCompatible(s, LiggghtsCase::kSpoutedBedFill);
    ADD_FAILURE() << "load-dependent friction exported";
  } catch (const ExportUnsupportedError& e) {
    EXPECT_NE(std::string(e.what()).find("mechanisms.load_friction_exponent"), std::string::npos);
  }
}

TEST(ExportLiggghts, VesselMeshLiesOnTheProfileAboveTheScreen) {
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(DefaultSpoutedBedGeometryPath());
  const fs::path dir = fs::temp_directory_path() / "demcal_test_export_vessel";
  fs::create_directories(dir);
  const std::string path = (dir / "vessel.stl").string();
  const int n = WriteVesselStl(g, 64, path);
  EXPECT_GT(n, 0);
  std::ifstream in(path);
  std::string word;
  int vertices = 0;
  double zmin = 1e9, zmax = -1e9, worst = 0;
  while (in >> word) {
    if (word != "vertex") continue;
    double x, y, z;
    in >> x >> y >> z;
    ++vertices;
    zmin = std::min(zmin, z);
    zmax = std::max(zmax, z);
    worst = std::max(worst, std::abs(std::hypot(x, y) - g.RadiusAt_m(z)));
  }
  EXPECT_EQ(vertices, 3 * n);
  EXPECT_NEAR(zmin, g.bed_bottom_z_m, 1e-12);
  EXPECT_NEAR(zmax, g.top_z_m, 1e-12);
  EXPECT_LT(worst, 1e-9);  // vertices on the profile r(z) (piecewise linear in z)
  fs::remove_all(dir);
}

TEST(ExportLiggghts, DumpWithoutAtomsIsAnInputError) {
  const fs::path dir = fs::temp_directory_path() / "demcal_test_export_dump";
  fs::create_directories(dir);
  const std::string path = (dir / "bad.dump").string();
  std::ofstream(path) << "ITEM: TIMESTEP\n0\n";
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(DefaultSpoutedBedGeometryPath());
  EXPECT_THROW(MeasureLiggghtsDumpBed(path, Measured(), g), InputError);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace demcal::calib
