// Bench-test datasets: the three CSV contracts, sidecar fallback, writers,
// and bad input giving an InputError with file, line and column.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/calib/dataset.hpp"
#include "demcal/calib/input_error.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;

const std::string kExamples =
    std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/examples/bench_illustrative";

const ReferenceCase& Ref() {
  static const ReferenceCase ref =
      LoadReferenceCase(std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/reference_case.toml");
  return ref;
}

std::string ErrorOf(BenchTest test, const std::string& csv, const std::string& path = "drops.csv") {
  try {
    ParseDatasetCsv(test, csv, path);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << csv;
  return "";
}

// A fresh temporary folder per test.
class TempDir {
 public:
  TempDir() {
    path_ = fs::temp_directory_path() /
            ("demcal_dataset_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
             "_" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path_);
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  std::string File(const std::string& name, const std::string& text) const {
    const std::string p = (path_ / name).string();
    std::ofstream(p) << text;
    return p;
  }
  std::string str() const { return path_.string(); }

 private:
  fs::path path_;
};

TEST(BenchTestNames, ParseAndPrint) {
  for (BenchTest t : {BenchTest::kFreeFall, BenchTest::kInclinedPlane, BenchTest::kLaunchRamp}) {
    EXPECT_EQ(ParseBenchTest(ToString(t)), t);
    EXPECT_EQ(std::string(CsvFileName(t)), std::string(ToString(t)) + ".csv");
  }
  EXPECT_FALSE(TryParseBenchTest("freefall"));
  try {
    ParseBenchTest("freefall");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("free_fall, inclined_plane, launch_ramp"), std::string::npos);
  }
  EXPECT_EQ(TryParsePair("pw"), Pair::kPw);
  EXPECT_FALSE(TryParsePair("wp"));
}

TEST(Dataset, EveryShippedExampleDatasetLoads) {
  for (BenchTest t : {BenchTest::kFreeFall, BenchTest::kInclinedPlane, BenchTest::kLaunchRamp}) {
    SCOPED_TRACE(std::string(ToString(t)));
    Dataset d = LoadDataset(t, kExamples, Ref());
    EXPECT_GT(d.RowCount(), 0u);
    EXPECT_TRUE(d.has_measured);
    EXPECT_FALSE(d.comments.empty());
    EXPECT_FALSE(d.sidecar_path.empty());
  }
}

TEST(Dataset, ReadsFreeFallRowsCommentsAndTrial) {
  Dataset d = ParseDatasetCsv(BenchTest::kFreeFall,
                              "# synth --seed 3\n#second\npair,drop_height_m,rebound_height_m,trial\n"
                              "pp,0.5,0.32,1\r\n\npw, 0.25 ,0.12,2\n",
                              "x.csv");
  ASSERT_EQ(d.free_fall.size(), 2u);
  EXPECT_EQ(d.comments, (std::vector<std::string>{" synth --seed 3", "second"}));
  EXPECT_EQ(d.free_fall[1].pair, Pair::kPw);
  EXPECT_DOUBLE_EQ(d.free_fall[1].drop_height_m, 0.25);
  EXPECT_DOUBLE_EQ(d.free_fall[1].rebound_height_m, 0.12);
  EXPECT_EQ(d.free_fall[1].trial, 2);
  EXPECT_EQ(d.free_fall[1].source_line, 6u);
  EXPECT_TRUE(d.has_trial);
}

TEST(Dataset, MeasuredColumnMayBeAbsentForVirtualPredictions) {
  Dataset d = ParseDatasetCsv(BenchTest::kLaunchRamp,
                              "ramp_angle_deg,pair,release_height_m\n20,pw,0.01\n", "x.csv");
  EXPECT_FALSE(d.has_measured);
  ASSERT_EQ(d.launch_ramp.size(), 1u);
  EXPECT_FALSE(d.launch_ramp[0].HasMeasurement());
  EXPECT_DOUBLE_EQ(d.launch_ramp[0].ramp_angle_deg, 20.0);
  EXPECT_FALSE(d.launch_ramp[0].trial);
}

TEST(Dataset, ReadsInclinedPlaneRows) {
  Dataset d = ParseDatasetCsv(
      BenchTest::kInclinedPlane,
      "pair,body_spheres,added_mass_kg,tilt_rate_deg_per_s,slide_angle_deg\npw,4,0.002,0.5,18.5\n",
      "x.csv");
  ASSERT_EQ(d.inclined_plane.size(), 1u);
  EXPECT_EQ(d.inclined_plane[0].body_spheres, 4);
  EXPECT_DOUBLE_EQ(d.inclined_plane[0].added_mass_kg, 0.002);
  EXPECT_DOUBLE_EQ(d.inclined_plane[0].slide_angle_deg, 18.5);
}

TEST(Dataset, TextInANumberNamesFileLineColumnAndCell) {
  const std::string msg = ErrorOf(BenchTest::kFreeFall,
                                  "# c\npair,drop_height_m,rebound_height_m\npp,0.5,0.3\npp,0.5,abc\n");
  EXPECT_EQ(msg, "drops.csv:4: column 'rebound_height_m' = \"abc\": not a number");
}

TEST(Dataset, MissingColumnNamesFileHeaderLineAndColumn) {
  const std::string msg = ErrorOf(BenchTest::kFreeFall, "#c\n#c\npair,rebound_height_m\npp,0.3\n");
  EXPECT_NE(msg.find("drops.csv:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 'drop_height_m'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing required column"), std::string::npos) << msg;
}

TEST(Dataset, NegativeHeightIsRejected) {
  const std::string msg =
      ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m,rebound_height_m\npp,-0.5,0.3\n");
  EXPECT_NE(msg.find("drops.csv:2:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 'drop_height_m' = \"-0.5\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("must be > 0"), std::string::npos) << msg;
  EXPECT_NE(ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m,rebound_height_m\npp,0.5,0\n")
                .find("column 'rebound_height_m' = \"0\": must be > 0"),
            std::string::npos);
}

TEST(Dataset, ReboundAboveDropHeightIsRejected) {
  const std::string msg =
      ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m,rebound_height_m\npp,0.5,0.3\npw,0.2,0.25\n");
  EXPECT_NE(msg.find("drops.csv:3:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("column 'rebound_height_m' = \"0.25\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("rebound above drop height"), std::string::npos) << msg;
}

TEST(Dataset, EmptyFileIsRejected) {
  const std::string header_only =
      ErrorOf(BenchTest::kFreeFall, "# nothing yet\npair,drop_height_m,rebound_height_m\n");
  EXPECT_NE(header_only.find("drops.csv:2:"), std::string::npos) << header_only;
  EXPECT_NE(header_only.find("no data rows"), std::string::npos) << header_only;
  const std::string empty = ErrorOf(BenchTest::kFreeFall, "");
  EXPECT_NE(empty.find("drops.csv"), std::string::npos) << empty;
  EXPECT_NE(empty.find("empty file"), std::string::npos) << empty;
}

TEST(Dataset, UnknownPairWrongFieldCountUnknownColumnAndAngles) {
  EXPECT_EQ(ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m\npx,0.5\n"),
            "drops.csv:2: column 'pair' = \"px\": unknown pair (valid: pp, pw)");
  const std::string fields = ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m\npp,0.5,0.3\n");
  EXPECT_NE(fields.find("drops.csv:2: wrong number of fields: expected 2"), std::string::npos)
      << fields;
  const std::string typo =
      ErrorOf(BenchTest::kFreeFall, "pair,drop_height_m,rebound_heigth_m\npp,0.5,0.3\n");
  EXPECT_NE(typo.find("drops.csv:1: column 'rebound_heigth_m'"), std::string::npos) << typo;
  EXPECT_NE(typo.find("unknown column"), std::string::npos) << typo;
  const std::string angle =
      ErrorOf(BenchTest::kLaunchRamp,
              "pair,ramp_angle_deg,release_height_m,rolling_distance_m\npw,90,0.01,0.5\n");
  EXPECT_NE(angle.find("column 'ramp_angle_deg' = \"90\": must be in (0, 90) deg"),
            std::string::npos)
      << angle;
  const std::string slide = ErrorOf(
      BenchTest::kInclinedPlane,
      "pair,body_spheres,added_mass_kg,tilt_rate_deg_per_s,slide_angle_deg\npp,4,0,1,0\n");
  EXPECT_NE(slide.find("column 'slide_angle_deg' = \"0\""), std::string::npos) << slide;
  const std::string spheres = ErrorOf(
      BenchTest::kInclinedPlane,
      "pair,body_spheres,added_mass_kg,tilt_rate_deg_per_s\npp,4.5,0,1\n");
  EXPECT_NE(spheres.find("column 'body_spheres' = \"4.5\": not an integer"), std::string::npos)
      << spheres;
}

TEST(Dataset, FolderWithoutSidecarRecordsEveryDefaultTheTestUses) {
  TempDir dir;
  dir.File("free_fall.csv", "pair,drop_height_m,rebound_height_m\npp,0.5,0.3\n");
  Dataset d = LoadDataset(BenchTest::kFreeFall, dir.str(), Ref());
  EXPECT_TRUE(d.sidecar_path.empty());
  EXPECT_DOUBLE_EQ(d.conditions.particle_diameter_m, Ref().Number("particle.diameter"));
  EXPECT_DOUBLE_EQ(d.conditions.air_density_kg_m3, Ref().Number("air.density"));
  EXPECT_EQ(d.conditions.wall_plate_material, "acrylic");
  // particle (2) + air (2) + plate (1); the ramp is not used by free fall.
  EXPECT_EQ(d.defaulted.size(), 5u);
  bool found = false;
  for (const auto& s : d.defaulted)
    found = found || s.find("air.density_kg_m3 = 1.159 (reference case 'air.density', assumed)") == 0;
  EXPECT_TRUE(found);
}

TEST(Dataset, SidecarValuesOverrideAndOnlyMissingOnesAreRecorded) {
  TempDir dir;
  const std::string csv = dir.File(
      "ramp.csv", "pair,ramp_angle_deg,release_height_m,rolling_distance_m\npw,20,0.01,0.8\n");
  dir.File("dataset.toml",
           "[particle]\ndiameter_m = 4.0e-3\ndensity_kg_m3 = 1100\n[ramp]\nlength_m = 0.2\n");
  Dataset d = LoadDataset(BenchTest::kLaunchRamp, csv, Ref());
  EXPECT_FALSE(d.sidecar_path.empty());
  EXPECT_DOUBLE_EQ(d.conditions.particle_diameter_m, 4.0e-3);
  EXPECT_DOUBLE_EQ(d.conditions.particle_density_kg_m3, 1100.0);
  EXPECT_DOUBLE_EQ(d.conditions.ramp_length_m, 0.2);
  EXPECT_DOUBLE_EQ(d.conditions.v_groove_half_angle_deg, Ref().Number("bench.v_groove_half_angle"));
  // air (2) + plate (1) + v-groove (1)
  ASSERT_EQ(d.defaulted.size(), 4u);
  for (const auto& s : d.defaulted) EXPECT_EQ(s.find("particle."), std::string::npos) << s;
}

TEST(Dataset, BadSidecarNamesFileLineAndKey) {
  TempDir dir;
  dir.File("free_fall.csv", "pair,drop_height_m\npp,0.5\n");
  const std::string sidecar = dir.File("dataset.toml", "[air]\ndensity_kg_m3 = 1.2\nviscosity = 1e-5\n");
  try {
    LoadDataset(BenchTest::kFreeFall, dir.str(), Ref());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(sidecar + ":3: key 'air.viscosity'"), std::string::npos)
        << e.what();
  }
  dir.File("dataset.toml", "[particle]\ndiameter_m = -1\n");
  EXPECT_THROW(LoadDataset(BenchTest::kFreeFall, dir.str(), Ref()), InputError);
}

TEST(Dataset, FolderWithoutTheTestsCsvIsAnInputError) {
  TempDir dir;
  try {
    LoadDataset(BenchTest::kLaunchRamp, dir.str(), Ref());
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("launch_ramp.csv"), std::string::npos);
  }
}

TEST(Dataset, WritersRoundTrip) {
  TempDir dir;
  Dataset d;
  d.test = BenchTest::kInclinedPlane;
  d.comments = {" demcal synth --test inclined_plane --seed 7 --noise 0.5", " hidden: tilt_rate_lag"};
  d.has_measured = true;
  d.has_trial = true;
  for (int i = 0; i < 3; ++i) {
    InclinedPlaneRow r;
    r.pair = i % 2 ? Pair::kPp : Pair::kPw;
    r.body_spheres = 4;
    r.added_mass_kg = 0.001 * i;
    r.tilt_rate_deg_per_s = 0.1 + 0.2;  // needs 17 significant digits
    r.slide_angle_deg = 20.0 + i / 3.0;
    r.trial = i + 1;
    d.inclined_plane.push_back(r);
  }
  d.conditions = DefaultConditions(d.test, Ref(), nullptr);
  d.conditions.description = "synthetic";
  const std::string csv = WriteDatasetCsv(d, dir.str());
  EXPECT_EQ(fs::path(csv).filename(), "inclined_plane.csv");
  WriteSidecar(d.conditions, dir.str() + "/dataset.toml");

  Dataset back = LoadDataset(BenchTest::kInclinedPlane, dir.str(), Ref());
  EXPECT_EQ(back.comments, d.comments);
  EXPECT_TRUE(back.defaulted.empty());
  EXPECT_EQ(back.conditions.description, "synthetic");
  ASSERT_EQ(back.inclined_plane.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(back.inclined_plane[i].pair, d.inclined_plane[i].pair);
    EXPECT_EQ(back.inclined_plane[i].added_mass_kg, d.inclined_plane[i].added_mass_kg);
    EXPECT_EQ(back.inclined_plane[i].tilt_rate_deg_per_s, d.inclined_plane[i].tilt_rate_deg_per_s);
    EXPECT_EQ(back.inclined_plane[i].slide_angle_deg, d.inclined_plane[i].slide_angle_deg);
    EXPECT_EQ(back.inclined_plane[i].trial, d.inclined_plane[i].trial);
  }
  EXPECT_EQ(ToCsv(back), ToCsv(d));
}

TEST(Dataset, WriterOmitsAbsentMeasuredColumn) {
  Dataset d;
  d.test = BenchTest::kFreeFall;
  FreeFallRow r;
  r.drop_height_m = 0.3;
  d.free_fall.push_back(r);
  EXPECT_EQ(ToCsv(d), "pair,drop_height_m\npp,0.3\n");
}

}  // namespace
}  // namespace demcal::calib
