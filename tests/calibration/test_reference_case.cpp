// The reference case: every entry has a provenance; published entries quote
// a sentence that occurs literally in the reference paper's text.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/reference_case.hpp"

namespace demcal::calib {
namespace {

const std::string kReferenceToml =
    std::string(DEMCAL_SOURCE_DIR) + "/experiments_data/reference_case.toml";
const std::string kPaperText =
    std::string(DEMCAL_SOURCE_DIR) + "/../shared/reference/paper_abs_spouted_bed.txt";

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buf;
  buf << in.rdbuf();
  return buf.str();
}

TEST(ReferenceCase, ShippedFileLoadsWithAllRequiredEntries) {
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  for (const auto& key : RequiredReferenceEntries()) EXPECT_TRUE(ref.Has(key)) << key;
  EXPECT_GT(ref.entries().size(), 40u);
}

TEST(ReferenceCase, EveryEntryHasAProvenance) {
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  for (const auto& e : ref.entries()) {
    SCOPED_TRACE(e.key);
    const std::string status(ToString(e.status));
    EXPECT_TRUE(status == "published" || status == "reconstructed" || status == "assumed");
    if (e.status == Provenance::kPublished) {
      ASSERT_FALSE(e.sources.empty());
      for (const auto& s : e.sources) EXPECT_FALSE(s.empty());
    } else {
      EXPECT_FALSE(e.why.empty());
      EXPECT_TRUE(e.sources.empty());
    }
    if (e.kind != ReferenceEntry::Kind::kText) {
      EXPECT_FALSE(e.unit.empty());
    }
  }
}

TEST(ReferenceCase, PublishedSourcesOccurLiterallyInThePaperText) {
  if (!std::filesystem::exists(kPaperText)) GTEST_SKIP() << "paper text not found: " << kPaperText;
  const std::string paper = ReadAll(kPaperText);
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  int checked = 0;
  for (const auto& e : ref.entries()) {
    if (e.status != Provenance::kPublished) continue;
    for (const auto& s : e.sources) {
      EXPECT_NE(paper.find(s), std::string::npos) << e.key << ": sentence not in paper:\n" << s;
      ++checked;
    }
  }
  EXPECT_GT(checked, 30);
}

TEST(ReferenceCase, KeyNumbersOfThePaper) {
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  EXPECT_DOUBLE_EQ(ref.Number("particle.diameter"), 2.93e-3);
  EXPECT_DOUBLE_EQ(ref.Number("particle.density"), 1053.0);
  EXPECT_EQ(ref.Array("bed.solid_load"), (std::vector<double>{0.4, 0.3, 0.2}));
  EXPECT_EQ(ref.Array("bed.static_height"), (std::vector<double>{0.085, 0.075, 0.060}));
  EXPECT_EQ(ref.Array("bed.particle_count"), (std::vector<double>{29399, 20743, 13857}));
  EXPECT_EQ(ref.Array("spouting.u_ms_measured"), (std::vector<double>{14.83, 13.21, 11.83}));
  EXPECT_EQ(ref.Array("spouting.u_ms_simulated_paper"), (std::vector<double>{14.7, 12.3, 9.4}));
  EXPECT_DOUBLE_EQ(ref.Number("spouting.u_ms_simulated_xiao_400g"), 15.3);
  EXPECT_DOUBLE_EQ(ref.Number("numerics.fluid_dt_over_solid_dt"), 5.0);
  EXPECT_EQ(ref.Text("models.drag"), "gidaspow");
  EXPECT_EQ(ref.Status("geometry.cone_half_angle"), Provenance::kReconstructed);
  EXPECT_EQ(ref.Status("particle.bulk_voidage"), Provenance::kAssumed);
}

// The published deviations follow from the published velocities.
TEST(ReferenceCase, PublishedDeviationsAreConsistentWithVelocities) {
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  const auto& meas = ref.Array("spouting.u_ms_measured");
  const auto& sim = ref.Array("spouting.u_ms_simulated_paper");
  const auto& dev = ref.Array("spouting.u_ms_deviation_paper");
  for (std::size_t i = 0; i < meas.size(); ++i) {
    EXPECT_NEAR(100.0 * (meas[i] - sim[i]) / meas[i], dev[i], 0.05) << i;
  }
}

TEST(ReferenceCase, WrongKindAndMissingEntryAreInputErrors) {
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  EXPECT_THROW(ref.Number("bed.solid_load"), InputError);
  EXPECT_THROW(ref.Text("particle.diameter"), InputError);
  try {
    ref.Entry("particle.colour");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'particle.colour'"), std::string::npos);
  }
}

TEST(ReferenceCase, MissingRequiredEntryIsNamed) {
  std::string text = ReadAll(kReferenceToml);
  const std::string header = "[particle.density]";
  auto pos = text.find(header);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, header.size(), "[particle.density_typo]");
  try {
    ParseReferenceCase(text, "ref.toml");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("ref.toml"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("'particle.density'"), std::string::npos) << e.what();
  }
}

TEST(ReferenceCase, MalformedEntriesAreRejected) {
  auto error_of = [](const std::string& text) -> std::string {
    try {
      ParseReferenceCase(text, "r.toml");
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_NE(error_of("[a.b]\nvalue = 1\nunit = \"m\"\nstatus = \"guessed\"\nwhy = \"x\"\n")
                .find("r.toml:4: key 'a.b.status' = \"guessed\": must be one of published"),
            std::string::npos);
  EXPECT_NE(error_of("[a.b]\nvalue = 1\nunit = \"m\"\nstatus = \"published\"\n").find("'a.b.source'"),
            std::string::npos);
  EXPECT_NE(error_of("[a.b]\nvalue = 1\nunit = \"m\"\nstatus = \"assumed\"\n").find("'a.b.why'"),
            std::string::npos);
  EXPECT_NE(error_of("[a.b]\nvalue = 1\nunit = \"m\"\nstatus = \"assumed\"\nwhy = \"x\"\nsorce = \"y\"\n")
                .find("'a.b.sorce'"),
            std::string::npos);
}

TEST(ReferenceCase, DefaultPathFindsTheShippedFile) {
  EXPECT_TRUE(std::filesystem::exists(DefaultReferenceCasePath())) << DefaultReferenceCasePath();
  EXPECT_NO_THROW(DefaultReferenceCase());
}

}  // namespace
}  // namespace demcal::calib

namespace demcal::calib {
namespace {

// docs/data.md carries the provenance table; it must not fall behind the file.
TEST(ReferenceCase, DocsProvenanceTableListsEveryEntry) {
  const std::string docs = ReadAll(std::string(DEMCAL_SOURCE_DIR) + "/docs/data.md");
  ASSERT_FALSE(docs.empty());
  ReferenceCase ref = LoadReferenceCase(kReferenceToml);
  for (const auto& e : ref.entries()) {
    EXPECT_NE(docs.find("| `" + e.key + "` |"), std::string::npos) << e.key;
  }
}

}  // namespace
}  // namespace demcal::calib
