// Parameter sets: shipped files parse, ToToml round-trips, bad input gives an
// InputError that names file, line, key, value and rule.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/parameter_set.hpp"

namespace demcal::calib {
namespace {

const std::string kSetsDir = std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/parameter_sets";

const char* kValid = R"(name = "t"
provenance = "assumed: test"
[particle]
diameter_m = 2.93e-3
density_kg_m3 = 1053.0
[pp]
restitution = 0.80
static_friction = 0.40
rolling_friction = 0.010
[pw]
restitution = 0.70
static_friction = 0.30
rolling_friction = 0.010
)";

// Replaces the first occurrence of `from` in kValid by `to`.
std::string Edited(const std::string& from, const std::string& to) {
  std::string text = kValid;
  auto pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  text.replace(pos, from.size(), to);
  return text;
}

std::string ErrorOf(const std::string& text, const std::string& path = "params.toml") {
  try {
    ParseParameterSet(text, path);
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError for:\n" << text;
  return "";
}

TEST(ParameterSet, EveryShippedParameterSetParses) {
  int count = 0;
  for (const auto& entry : std::filesystem::directory_iterator(kSetsDir)) {
    if (entry.path().extension() != ".toml") continue;
    SCOPED_TRACE(entry.path().string());
    ParameterSet set;
    ASSERT_NO_THROW(set = LoadParameterSet(entry.path().string()));
    EXPECT_NO_THROW(ValidateParameterSet(set));
    EXPECT_FALSE(set.provenance.empty());
    ++count;
  }
  EXPECT_GE(count, 3);
}

TEST(ParameterSet, ShippedSetsHaveTheDesignExampleValues) {
  ParameterSet ill = LoadParameterSet(kSetsDir + "/illustrative.toml");
  EXPECT_EQ(ill.name, "illustrative");
  EXPECT_DOUBLE_EQ(ill.particle.diameter_m, 2.93e-3);
  EXPECT_DOUBLE_EQ(ill.particle.density_kg_m3, 1053.0);
  EXPECT_DOUBLE_EQ(ill.pp.restitution, 0.80);
  EXPECT_DOUBLE_EQ(ill.pw.static_friction, 0.30);
  EXPECT_EQ(ill.contact.normal_model, "linear");  // documented default
  EXPECT_FALSE(ill.uncertainty.has_value());

  ParameterSet measured = LoadParameterSet(kSetsDir + "/measured.toml");
  ASSERT_TRUE(measured.uncertainty.has_value());
  // The paper's text: pw restitution more dispersed than pp restitution.
  EXPECT_GT(measured.uncertainty->pw_std.restitution, measured.uncertainty->pp_std.restitution);
  EXPECT_EQ(measured.provenance.rfind("assumed", 0), 0u) << "Table 4 not recovered";
}

// The comment at the top of each file names the lines to edit; they must be
// exactly the lines marked "# <- Table 4".
TEST(ParameterSet, TableFourEditLinesNamedInTheHeaderAreTheMarkedLines) {
  for (const char* file : {"measured.toml", "literature_xiao2017.toml"}) {
    SCOPED_TRACE(file);
    std::ifstream in(kSetsDir + "/" + file);
    std::string line;
    std::vector<int> marked, named;
    const std::regex marker(R"(^\w+ = [^#]*# <- Table 4)");
    const std::regex header(R"(The lines are ([0-9, -]+))");
    const std::regex range(R"((\d+)-(\d+))");
    for (int n = 1; std::getline(in, line); ++n) {
      if (std::regex_search(line, marker)) marked.push_back(n);
      std::smatch m;
      if (std::regex_search(line, m, header)) {
        const std::string list = m[1];
        for (std::sregex_iterator it(list.begin(), list.end(), range), end; it != end; ++it)
          for (int k = std::stoi((*it)[1]); k <= std::stoi((*it)[2]); ++k) named.push_back(k);
      }
    }
    EXPECT_FALSE(marked.empty());
    EXPECT_EQ(marked, named);
  }
}

TEST(ParameterSet, ToTomlRoundTrips) {
  ParameterSet set = LoadParameterSet(kSetsDir + "/measured.toml");
  set.mechanisms["air_drag_scale"] = 1.25;
  set.mechanisms["velocity_dependent_restitution.a"] = 0.0123456789012345;
  set.notes["quote \"and\" backslash \\"] = "line\nbreak";
  set.contact.normal_model = "hertz_kuwabara_kono";
  set.contact.rolling_model = "B";
  set.contact.viscous_rolling_coefficient = 1e-5;
  set.contact.normal_stiffness_n_m = 1000;  // integral value must stay a float in TOML
  set.pp.restitution = 0.1 + 0.2;            // needs all 17 digits
  const std::string text = ToToml(set);
  ParameterSet back = ParseParameterSet(text, set.source_path);
  EXPECT_EQ(back, set) << text;
  EXPECT_EQ(ToToml(back), text);
}

TEST(ParameterSet, RoundTripOfMinimalSetWritesDocumentedDefaults) {
  ParameterSet set = ParseParameterSet(kValid, "mem.toml");
  ParameterSet back = ParseParameterSet(ToToml(set), "mem.toml");
  EXPECT_EQ(back, set);
  EXPECT_DOUBLE_EQ(back.contact.young_modulus_pa, 5.0e6);
  EXPECT_DOUBLE_EQ(back.contact.tangential_stiffness_ratio, 2.0 / 7.0);
  EXPECT_EQ(back.wall_material, "acrylic");
}

TEST(ParameterSet, RestitutionAboveOneNamesFileLineKeyValueAndRule) {
  const std::string msg = ErrorOf(Edited("restitution = 0.80", "restitution = 1.3"));
  EXPECT_EQ(msg, "params.toml:7: key 'pp.restitution' = 1.3: must be in (0, 1]");
}

TEST(ParameterSet, MissingRequiredKeyIsAnErrorNotADefault) {
  const std::string msg = ErrorOf(Edited("static_friction = 0.30\n", ""));
  EXPECT_NE(msg.find("params.toml"), std::string::npos) << msg;
  EXPECT_NE(msg.find(":10:"), std::string::npos) << msg;  // line of the [pw] header
  EXPECT_NE(msg.find("'pw.static_friction'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("missing"), std::string::npos) << msg;
}

TEST(ParameterSet, MissingRequiredTableAndTopLevelKeysAreNamed) {
  EXPECT_NE(ErrorOf(Edited("[particle]\ndiameter_m = 2.93e-3\ndensity_kg_m3 = 1053.0\n", ""))
                .find("'particle'"),
            std::string::npos);
  EXPECT_NE(ErrorOf(Edited("name = \"t\"\n", "")).find("'name'"), std::string::npos);
  EXPECT_NE(ErrorOf(Edited("provenance = \"assumed: test\"\n", "")).find("'provenance'"),
            std::string::npos);
}

TEST(ParameterSet, UnknownKeyIsRejectedAsTypo) {
  const std::string msg = ErrorOf(Edited("rolling_friction = 0.010\n[pw]", "rolling_fricton = 0.010\n[pw]"));
  EXPECT_NE(msg.find(":9:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'pp.rolling_fricton'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("unknown key"), std::string::npos) << msg;
  EXPECT_NE(ErrorOf(std::string(kValid) + "[contcat]\nnormal_model = \"linear\"\n").find("'contcat'"),
            std::string::npos);
}

TEST(ParameterSet, ValidationRulesNameTheRule) {
  struct Case { std::string from, to, key, rule; };
  const std::vector<Case> cases = {
      {"restitution = 0.80", "restitution = 0", "pp.restitution", "must be in (0, 1]"},
      {"static_friction = 0.40", "static_friction = -0.1", "pp.static_friction", "must be >= 0"},
      {"rolling_friction = 0.010", "rolling_friction = -1e-3", "pp.rolling_friction", "must be >= 0"},
      {"diameter_m = 2.93e-3", "diameter_m = 0.0", "particle.diameter_m", "must be in (0, 1) m"},
      {"diameter_m = 2.93e-3", "diameter_m = 2.93", "particle.diameter_m", "must be in (0, 1) m"},
      {"density_kg_m3 = 1053.0", "density_kg_m3 = -5", "particle.density_kg_m3", "must be > 0"},
      {"restitution = 0.80", "restitution = \"high\"", "pp.restitution", "must be a number"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.to);
    const std::string msg = ErrorOf(Edited(c.from, c.to));
    EXPECT_NE(msg.find("'" + c.key + "'"), std::string::npos) << msg;
    EXPECT_NE(msg.find(c.rule), std::string::npos) << msg;
  }
}

TEST(ParameterSet, UnknownNormalModelListsTheValidNames) {
  const std::string msg =
      ErrorOf(std::string(kValid) + "[contact]\nnormal_model = \"hertz\"\n");
  EXPECT_NE(msg.find(":15:"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'contact.normal_model' = \"hertz\""), std::string::npos) << msg;
  EXPECT_NE(msg.find("linear, hertz_tsuji, hertz_kuwabara_kono"), std::string::npos) << msg;
}

TEST(ParameterSet, ContactStdAndMechanismTablesAreRead) {
  ParameterSet set = ParseParameterSet(std::string(kValid) +
                                           "[contact]\nnormal_model = \"hertz_tsuji\"\n"
                                           "rolling_model = \"C\"\nyoung_modulus_pa = 1e8\n"
                                           "[std.pp]\nrestitution = 0.01\nstatic_friction = 0.02\n"
                                           "rolling_friction = 0.001\n"
                                           "[std.pw]\nrestitution = 0.03\nstatic_friction = 0.04\n"
                                           "rolling_friction = 0.002\n"
                                           "[mechanisms]\nanything_goes = 3\n",
                                       "x.toml");
  EXPECT_EQ(set.contact.normal_model, "hertz_tsuji");
  EXPECT_EQ(set.contact.rolling_model, "C");
  EXPECT_DOUBLE_EQ(set.contact.young_modulus_pa, 1e8);
  ASSERT_TRUE(set.uncertainty);
  EXPECT_TRUE(set.uncertainty->present);
  EXPECT_DOUBLE_EQ(set.uncertainty->pw_std.static_friction, 0.04);
  EXPECT_DOUBLE_EQ(set.mechanisms.at("anything_goes"), 3.0);
}

TEST(ParameterSet, TomlSyntaxErrorCarriesTheLine) {
  const std::string msg = ErrorOf("name = \"t\"\nprovenance = \n", "bad.toml");
  EXPECT_EQ(msg.rfind("bad.toml:2:", 0), 0u) << msg;
}

TEST(ParameterSet, MissingFileIsAnInputError) {
  EXPECT_THROW(LoadParameterSet("/nonexistent/params.toml"), InputError);
}

TEST(ParameterSet, ValidateCatchesBadSetBuiltInCode) {
  ParameterSet set = ParseParameterSet(kValid, "mem.toml");
  set.pw.restitution = 1.3;
  try {
    ValidateParameterSet(set);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), "mem.toml: key 'pw.restitution' = 1.3: must be in (0, 1]");
    EXPECT_EQ(e.field, "pw.restitution");
    EXPECT_EQ(e.rule, "must be in (0, 1]");
  }
}

TEST(InputErrorFormat, ColumnMessageQuotesTheCell) {
  InputError e = InputError::Column("data/drops.csv", 12, "rebound_height_m", "abc", "not a number");
  EXPECT_STREQ(e.what(), "data/drops.csv:12: column 'rebound_height_m' = \"abc\": not a number");
  EXPECT_EQ(e.line, 12u);
  EXPECT_EQ(e.kind, InputError::FieldKind::kColumn);
}

}  // namespace
}  // namespace demcal::calib
