// Spouted-bed geometry and filling (issue 6, DEM part): the geometry file,
// the cone fit to the published load/height pairs, the loader's checks, and
// a reduced pour whose static height must match the geometric prediction.
// The full fills (29,399 / 20,743 / 13,857 particles) run through
// scripts/fill_spouted_bed.sh runs the full-size fills through `demcal fill`.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"
#include "demcal/calib/reference_case.hpp"
#include "demcal/calib/spouted_bed_fill.hpp"
#include "demcal/calib/spouted_bed_geometry.hpp"
#include "demcal/dem/io.hpp"

namespace demcal::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;

std::string SourcePath(const std::string& rel) { return std::string(DEMCAL_SOURCE_DIR) + "/" + rel; }
std::string GeometryPath() { return SourcePath("experiments_data/spouted_bed/geometry.toml"); }
std::string MeasuredPath() { return SourcePath("experiments_data/parameter_sets/measured.toml"); }

std::string ReadText(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// The paper text lives beside the source tree (../shared/reference), as in a
// fresh clone with ../shared next to it; it is not part of the repository.
std::string PaperPath() { return SourcePath("../shared/reference/paper_abs_spouted_bed.txt"); }

// Published loads, heights, counts (reference_case.toml) and the particle.
struct Published {
  std::vector<double> mass_kg, height_m, count;
  double d = 0, rho = 0;
};
Published LoadPublished() {
  const ReferenceCase ref = LoadReferenceCase(SourcePath("experiments_data/reference_case.toml"));
  Published p;
  p.mass_kg = ref.Array("bed.solid_load");
  p.height_m = ref.Array("bed.static_height");
  p.count = ref.Array("bed.particle_count");
  p.d = ref.Number("particle.diameter");
  p.rho = ref.Number("particle.density");
  return p;
}

TEST(SpoutedBedGeometry, ShippedFileLoadsWithProvenanceAndConsistentProfile) {
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(GeometryPath());
  ASSERT_EQ(g.z_m.size(), g.r_m.size());
  EXPECT_LT(g.inlet_z_m, g.bed_bottom_z_m);
  EXPECT_DOUBLE_EQ(g.pressure_section_z_m, g.bed_bottom_z_m);
  EXPECT_LT(g.venturi_throat_radius_m, g.venturi_inlet_radius_m);
  EXPECT_LT(g.venturi_throat_radius_m, g.cone_bottom_radius_m);
  EXPECT_GT(g.column_radius_m, g.cone_bottom_radius_m);
  for (const auto& [k, d] : g.dimensions) {
    EXPECT_TRUE(d.status == "published" || d.status == "reconstructed" || d.status == "assumed") << k;
    if (d.status != "published") {
      EXPECT_FALSE(d.why.empty()) << k;
    }
  }
  EXPECT_EQ(g.Dimension("cone_half_angle").status, "reconstructed");
  EXPECT_EQ(g.Dimension("venturi_throat_diameter").status, "assumed");
  // The DEM wall and cfd_core's profile take the same vectors.
  auto wall = MakeVesselWall(g, 1);
  EXPECT_NEAR(wall->RadiusAt_m(g.bed_bottom_z_m), g.cone_bottom_radius_m, 1e-12);
  EXPECT_NEAR(wall->RadiusAt_m(g.top_z_m), g.column_radius_m, 1e-12);
  EXPECT_NEAR(g.RadiusAt_m(0.5 * (g.bed_bottom_z_m + g.cone_top_z_m)),
              g.cone_bottom_radius_m + 0.5 * (g.cone_top_z_m - g.bed_bottom_z_m) *
                                           std::tan(g.cone_half_angle_deg * kPi / 180.0),
              1e-9);
  // Vessel volume above the screen equals the frustum formula inside the cone.
  const double t = std::tan(g.cone_half_angle_deg * kPi / 180.0);
  EXPECT_NEAR(g.VolumeAboveScreen_m3(0.08), FrustumVolume_m3(g.cone_bottom_radius_m, t, 0.08), 1e-12);
  EXPECT_NEAR(g.HeightForVolume_m(g.VolumeAboveScreen_m3(0.2)), 0.2, 1e-9);
}

// Every published `source` sentence of the geometry file occurs literally in
// the paper text. The text sits in ../shared beside the source tree; without
// it the test is reported as skipped (visible in ctest), never passed.
TEST(SpoutedBedGeometry, PublishedSourceSentencesOccurInThePaperText) {
  const std::string path = PaperPath();
  if (!std::filesystem::exists(path))
    GTEST_SKIP() << "paper text not found at " << path
                 << " (it lives in ../shared/reference beside the source tree)";
  const std::string paper = ReadText(path);
  ASSERT_FALSE(paper.empty()) << path << " exists but could not be read or is empty";
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(GeometryPath());
  int n_sources = 0;
  for (const auto& [k, d] : g.dimensions) {
    for (const std::string& s : d.sources) {
      ++n_sources;
      EXPECT_NE(paper.find(s), std::string::npos) << k << ": \"" << s << "\" not in " << path;
    }
  }
  EXPECT_GT(n_sources, 0) << "no published source sentences in " << GeometryPath();
}

// The geometry in the file reproduces the three published heights within
// 0.3 cm, both with the published loads and with the published particle
// counts (what the DEM holds). Fails if the cone were mis-fitted.
TEST(SpoutedBedGeometry, FittedConeReproducesThePublishedStaticBedHeights) {
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(GeometryPath());
  const Published p = LoadPublished();
  const double vp = kPi / 6 * p.d * p.d * p.d;
  for (std::size_t i = 0; i < p.mass_kg.size(); ++i) {
    const double h_mass = g.StaticBedHeight_m(p.mass_kg[i] / p.rho, g.bed_voidage);
    const double h_count = g.StaticBedHeight_m(p.count[i] * vp, g.bed_voidage);
    std::printf("load %.0f g: published %.2f cm, from load %.3f cm, from count %.3f cm\n", 1e3 * p.mass_kg[i],
                1e2 * p.height_m[i], 1e2 * h_mass, 1e2 * h_count);
    EXPECT_NEAR(h_mass, p.height_m[i], 0.003);
    EXPECT_NEAR(h_count, p.height_m[i], 0.003);
  }
}

TEST(SpoutedBedGeometry, FitOfThePublishedPairsGivesTheFileValuesAndShowsTheVoidageIsNotIdentifiable) {
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(GeometryPath());
  const Published p = LoadPublished();
  ConeFitInput in;
  for (double m : p.mass_kg) in.solid_volume_m3.push_back(m / p.rho);
  in.height_m = p.height_m;
  in.voidage = g.bed_voidage;
  const ConeFitResult f = FitConeToLoads(in);
  EXPECT_NEAR(2 * f.r0_m, 2 * g.cone_bottom_radius_m, 1e-4);
  EXPECT_NEAR(f.gamma_deg, g.cone_half_angle_deg, 0.05);
  for (double r : f.height_residual_m) EXPECT_LT(std::abs(r), 1.5e-3);
  EXPECT_EQ(f.dof, 1);
  ASSERT_EQ(f.singular_values_3.size(), 3u);
  EXPECT_LT(f.singular_values_3[2], 1e-5 * f.singular_values_3[0]) << "voidage must come out non-identifiable";
  EXPECT_GT(f.sd_r0_m, 0);
  EXPECT_GT(f.sd_gamma_deg, 0);
  // Scale invariance: another voidage gives a cone scaled by sqrt((1-e1)/(1-e2)), same residuals.
  ConeFitInput in2 = in;
  in2.voidage = 0.36;
  const ConeFitResult f2 = FitConeToLoads(in2);
  const double s = std::sqrt((1 - in.voidage) / (1 - 0.36));
  EXPECT_NEAR(f2.r0_m, s * f.r0_m, 1e-7);
  EXPECT_NEAR(f2.tan_gamma, s * f.tan_gamma, 1e-6);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(f2.height_residual_m[i], f.height_residual_m[i], 1e-7);
}

TEST(SpoutedBedGeometry, FitRecoversAKnownConeExactly) {
  const double r0 = 0.021, t = std::tan(35.0 * kPi / 180.0), eps = 0.38;
  ConeFitInput in;
  in.voidage = eps;
  for (double h : {0.05, 0.07, 0.09, 0.11}) {
    in.height_m.push_back(h);
    in.solid_volume_m3.push_back(FrustumVolume_m3(r0, t, h) * (1 - eps));
  }
  const ConeFitResult f = FitConeToLoads(in);
  EXPECT_NEAR(f.r0_m, r0, 1e-8);
  EXPECT_NEAR(f.gamma_deg, 35.0, 1e-6);
  EXPECT_LT(f.rms_residual_m, 1e-9);
}

void ExpectRejected(const std::string& from, const std::string& to, const std::string& expected_part) {
  std::string text = ReadText(GeometryPath());
  const std::size_t at = text.find(from);
  ASSERT_NE(at, std::string::npos) << from;
  text.replace(at, from.size(), to);
  try {
    ParseSpoutedBedGeometry(text, "geometry.toml");
    FAIL() << "accepted: " << to;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(expected_part), std::string::npos) << e.what();
    EXPECT_EQ(e.file, "geometry.toml");
  }
}

TEST(SpoutedBedGeometry, LoaderRejectsBrokenFilesNamingFileKeyAndRule) {
  EXPECT_THROW(LoadSpoutedBedGeometry("/nonexistent/geometry.toml"), InputError);
  ExpectRejected("z_m = [", "z_m = [0.5, ", "profile.z_m");                                  // not increasing
  ExpectRejected("[dimensions.cone_half_angle]\nvalue = ", "[dimensions.cone_half_angle]\nvalue = 1", "must agree");
  ExpectRejected("[dimensions.column_height]\nvalue = ", "[dimensions.column_height]\nvalue = 9", "column_height");
  ExpectRejected("status = \"assumed\"\nwhy = \"Figure 1 not recovered. 0.15 m",
                 "status = \"guessed\"\nwhy = \"Figure 1 not recovered. 0.15 m", "must be one of");
  ExpectRejected("[dimensions.bed_voidage]\nvalue = ", "[dimensions.bed_voidage]\nvalue = 0.9 #", "bed_voidage");
  ExpectRejected("bed_bottom_z_m = 0.0", "bed_bottom_z_m = 0.01", "bed_bottom_z_m");
  ExpectRejected("status = \"reconstructed\"\nwhy = \"Piecewise", "status = \"reconstructed\"\nwhx = \"Piecewise",
                 "profile.why");
}

// Reduced fill (< 60 s on one core): the 400 g bed coarse-grained, particles
// of 2 d and 1/8 of the published count (same solid volume), poured into the
// reconstructed vessel. Its static height must lie within 0.3 cm of the
// geometric prediction at the file's voidage; a checkpoint and a snapshot are
// written and the checkpoint reads back into the rebuilt scene.
TEST(SpoutedBedFill, CoarseGrained400gBedSettlesToThePredictedHeight) {
  const SpoutedBedGeometry g = LoadSpoutedBedGeometry(GeometryPath());
  const ParameterSet set = LoadParameterSet(MeasuredPath());
  const Published p = LoadPublished();
  const int n = static_cast<int>(std::lround(p.count[0] / 8.0));
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "demcal_spouted_fill";
  std::filesystem::create_directories(dir);
  FillOptions o;
  o.particle_diameter_m = 2 * set.particle.diameter_m;
  o.time_step_s = 2e-5;
  o.checkpoint_path = (dir / "cg400.h5").string();
  o.snapshot_prefix = (dir / "cg400_bed").string();
  const FillResult r = FillSpoutedBed(set, g, n, o);
  std::printf("%s\n", FillResultJson(r).c_str());
  EXPECT_TRUE(r.settled);
  EXPECT_NEAR(r.bed_height_m, r.predicted_height_m, 0.003);
  EXPECT_GT(r.bed_voidage, 0.30);
  EXPECT_LT(r.bed_voidage, 0.50);
  // Restart: rebuild the same scene and read the checkpoint back.
  DemScene s = MakeSpoutedBedScene(set, g, n, o);
  dem::ReadCheckpoint(*s.system, o.checkpoint_path);
  const BedMeasurement m = MeasureBed(*s.system, g);
  EXPECT_NEAR(m.height_m, r.bed_height_m, 1e-9);
  EXPECT_TRUE(std::filesystem::exists(o.snapshot_prefix + ".xmf"));
}


}  // namespace
}  // namespace demcal::calib
