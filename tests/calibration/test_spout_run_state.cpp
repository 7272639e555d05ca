// The spouted bed's resume readers: the run-state file of a run's checkpoint
// (ParseSpoutRunState) and the developed-spouting start record
// (SpoutStartFromJson). A good file is read as written; each damaged one is
// an InputError naming the file, the field and the rule (the app's exit 2).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/spout_run_state.hpp"
#include "demcal/calib/spouted_bed_run.hpp"

namespace demcal::calib {
namespace {

constexpr std::size_t kCells = 6;  // nx * nz of the test's grid
const char* const kStatePath = "out/spout_checkpoint.state.json";

std::string State(const std::string& bin_phi = "[0.1,0.5,0.6,0,0.3,0.58]", const std::string& extra = "") {
  return R"({"time_s":0.003,"steps":1200,"series":[[0.001,8.25,3000.0],[0.002,12.5,11000.0]],)"
         R"("checkpoint_files":"spout_checkpoint.g1200",)" + extra +
         R"("bins":[{"branch":1,"index":4,"u_sum":12.5,"dp_sum":11000.0,"dp_sq":1.21e8,"n":1,"phi_n":1,"phi_sum":)" +
         bin_phi + R"(},{"branch":0,"index":0,"u_sum":8.25,"dp_sum":3000.0,"dp_sq":9e6,"n":1,"phi_n":0,"phi_sum":[]}]})";
}

// The InputError of `text`, or a test failure.
InputError StateError(const std::string& text) {
  try {
    ParseSpoutRunState(text, kStatePath, kCells);
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for " << text;
  return InputError::File("", 0, "");
}

TEST(SpoutRunState, ReadsWhatTheRunWrites) {
  const SpoutRunStateRecord r = ParseSpoutRunState(State(), kStatePath, kCells);
  EXPECT_EQ(r.steps, 1200);
  EXPECT_DOUBLE_EQ(r.time_s, 0.003);
  ASSERT_EQ(r.series.size(), 2u);
  EXPECT_DOUBLE_EQ(r.series[1][2], 11000.0);
  ASSERT_EQ(r.bins.size(), 2u);
  EXPECT_EQ(r.bins[0].branch, 1);
  EXPECT_EQ(r.bins[0].phi_sum.size(), kCells);
  EXPECT_TRUE(r.bins[1].phi_sum.empty());
  EXPECT_EQ(r.checkpoint_files, "spout_checkpoint.g1200");
}

TEST(SpoutRunState, APlaneShorterThanTheGridIsAnInputError) {
  const InputError e = StateError(State("[0.1,0.5]"));
  EXPECT_EQ(e.file, kStatePath);
  EXPECT_EQ(e.field, "bins[0].phi_sum");
  EXPECT_NE(e.rule.find("nx * nz = 6"), std::string::npos) << e.what();
}

TEST(SpoutRunState, DamagedFieldsAreInputErrors) {
  EXPECT_EQ(StateError("{\"time_s\": 1").field, "");  // not JSON
  EXPECT_EQ(StateError("[1, 2]").field, "");          // not an object
  EXPECT_EQ(StateError(R"({"steps":1,"series":[],"bins":[]})").field, "time_s");
  EXPECT_EQ(StateError(R"({"time_s":"x","steps":1,"series":[],"bins":[]})").field, "time_s");
  EXPECT_EQ(StateError(R"({"time_s":-1,"steps":1,"series":[],"bins":[]})").field, "time_s");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1.5,"series":[],"bins":[]})").field, "steps");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":18446744073709551615,"series":[],"bins":[]})").field, "steps");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1,"series":[[1,2]],"bins":[]})").field, "series[0]");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1,"series":[[1,2,null]],"bins":[]})").field, "series[0][2]");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1,"series":[],"bins":{}})").field, "bins");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1,"series":[],"bins":[{"branch":7,"index":0,"u_sum":1,"dp_sum":1,)"
                       R"("dp_sq":1,"n":1,"phi_n":0,"phi_sum":[]}]})")
                .field,
            "bins[0].branch");
  EXPECT_EQ(StateError(R"({"time_s":1,"steps":1,"series":[],"bins":[{"branch":1,"index":0,"u_sum":1,"dp_sum":1,)"
                       R"("dp_sq":1,"n":1,"phi_n":2,"phi_sum":[]}]})")
                .field,
            "bins[0].phi_n");
  EXPECT_EQ(StateError(State("[0.1,0.5,0.6,0,0.3,\"a\"]")).field, "bins[0].phi_sum[5]");
  EXPECT_EQ(StateError(State("[]", R"("x":0,)")).field, "bins[0].phi_sum");  // planes counted but none stored
  const std::string twice = State();
  EXPECT_EQ(StateError(twice.substr(0, twice.size() - 2) +
                       R"(,{"branch":1,"index":4,"u_sum":1,"dp_sum":1,"dp_sq":1,"n":1,"phi_n":0,"phi_sum":[]}]})")
                .field,
            "bins[2]");
}

TEST(SpoutRunState, TheGenerationIsAFileNameBesideTheState) {
  std::string s = State();
  const std::string gen = "spout_checkpoint.g1200";
  s.replace(s.find(gen), gen.size(), "../../etc/x");
  EXPECT_EQ(StateError(s).field, "checkpoint_files");
}

const char* const kStart =
    R"({"bed_mass_kg":0.4,"checkpoints":["out/start/start_0","out/start/start_1"],"courant_max":0.41,)"
    R"("dp_reference_pa":2650.5,"dp_reference_sd_pa":310.2,"dp_reference_stationary":true,"simulated_time_s":0.35,)"
    R"("static_surface_z_m":0.118,"times_s":[0.3,0.35],"u_develop_m_s":19.0,"wall_time_s":95.2})";

std::string StartWith(const std::string& key, const std::string& value) {
  std::string s = kStart;
  const std::size_t k = s.find("\"" + key + "\":");
  const std::size_t v = k + key.size() + 3;
  std::size_t end = v;
  int depth = 0;
  for (; end < s.size(); ++end) {
    if (s[end] == '[') ++depth;
    if (s[end] == ']') --depth;
    if (depth == 0 && (s[end] == ',' || s[end] == '}')) break;
  }
  return s.replace(v, end - v, value);
}

std::string StartErrorField(const std::string& text) {
  try {
    SpoutStartFromJson(text, "out/start/start.json");
  } catch (const InputError& e) {
    EXPECT_EQ(e.file, "out/start/start.json");
    return e.field.empty() ? "(file)" : e.field;
  }
  return "(no error)";
}

TEST(SpoutStartRecord, ReadsWhatTheStartWrites) {
  const SpoutStart s = SpoutStartFromJson(kStart, "start.json");
  ASSERT_EQ(s.checkpoints.size(), 2u);
  EXPECT_EQ(s.checkpoints[1], "out/start/start_1");
  EXPECT_DOUBLE_EQ(s.times_s[1], 0.35);
  EXPECT_DOUBLE_EQ(s.courant_max, 0.41);
  EXPECT_TRUE(s.dp_reference_stationary);
  EXPECT_TRUE(std::isnan(SpoutStartFromJson(StartWith("courant_max", "null"), "start.json").courant_max));
}

TEST(SpoutStartRecord, DamagedFieldsAreInputErrors) {
  EXPECT_EQ(StartErrorField("{"), "(file)");
  EXPECT_EQ(StartErrorField("3"), "(file)");
  EXPECT_EQ(StartErrorField(StartWith("checkpoints", "[]")), "checkpoints");
  EXPECT_EQ(StartErrorField(StartWith("checkpoints", "[\"a\",7]")), "checkpoints[1]");
  EXPECT_EQ(StartErrorField(StartWith("times_s", "[0.3]")), "times_s");
  EXPECT_EQ(StartErrorField(StartWith("times_s", "[0.3,\"x\"]")), "times_s[1]");
  EXPECT_EQ(StartErrorField(StartWith("bed_mass_kg", "0")), "bed_mass_kg");
  EXPECT_EQ(StartErrorField(StartWith("u_develop_m_s", "-19")), "u_develop_m_s");
  EXPECT_EQ(StartErrorField(StartWith("dp_reference_sd_pa", "-1")), "dp_reference_sd_pa");
  EXPECT_EQ(StartErrorField(StartWith("dp_reference_pa", "\"big\"")), "dp_reference_pa");
  EXPECT_EQ(StartErrorField(StartWith("dp_reference_stationary", "1")), "dp_reference_stationary");
  EXPECT_EQ(StartErrorField(StartWith("courant_max", "-0.5")), "courant_max");
}

}  // namespace
}  // namespace demcal::calib
