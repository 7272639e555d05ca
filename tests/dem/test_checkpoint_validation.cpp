// A damaged checkpoint ends in a SimulationError naming what is wrong, never
// in an out-of-range index, a huge allocation or undefined behaviour (issue
// 15; the rules of dem::ReadCheckpoint, fuzz/fuzz_dem_checkpoint.cpp). Each
// case writes a real checkpoint of a small resting pile (pairs within the skin, so the
// neighbour list has pairs), damages one thing with the HDF5 C API and
// expects the reader to refuse it; the undamaged file reads and steps on.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "demcal/dem/io.hpp"
#include "scene.hpp"

namespace demcal::dem::test {
namespace {

std::unique_ptr<DemSystem> MakePile() {
  DemConfig cfg;
  cfg.time_step_s = 1e-5;
  Scene s = MakeScene(cfg, Coeffs(0.5, 0.5), Coeffs(0.5, 0.5));
  s.sys->AddWall(std::make_unique<PlaneWall>(s.wall, Vec3::Zero(), Vec3::UnitZ(), "floor"));
  for (int i = 0; i < 3; ++i) s.sys->particles().AddSphere(Vec3(2.05 * kRadius_m * i, 0, 0.99 * kRadius_m), kRadius_m,
                                                          kDensity_kg_m3, s.abs);
  s.sys->Setup();
  return std::move(s.sys);
}

std::string WriteDamaged(const std::string& name, const std::function<void(hid_t)>& damage) {
  const std::string path = (std::filesystem::temp_directory_path() / ("demcal_ckpt_damaged_" + name + ".h5")).string();
  auto s = MakePile();
  s->Run(100);
  WriteCheckpoint(*s, path);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT);
  damage(f);
  H5Fclose(f);
  return path;
}

void ReplaceDataset(hid_t f, const char* name, const std::vector<hsize_t>& dims, hid_t type, const void* data) {
  H5Ldelete(f, name, H5P_DEFAULT);
  const hid_t space = H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr);
  const hid_t set = H5Dcreate2(f, name, type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
  if (data) H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data);
  H5Dclose(set);
  H5Sclose(space);
}

void SetDoubleAttr(hid_t f, const char* name, double v) {
  const hid_t a = H5Aopen(f, name, H5P_DEFAULT);
  H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
  H5Aclose(a);
}

void ExpectRefused(const std::string& path, const std::string& words) {
  auto s = MakePile();
  try {
    ReadCheckpoint(*s, path);
    ADD_FAILURE() << path << " was read";
  } catch (const SimulationError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
  }
}

TEST(CheckpointValidation, TheUndamagedFileReadsAndSteps) {
  const std::string path = WriteDamaged("none", [](hid_t) {});
  auto s = MakePile();
  ReadCheckpoint(*s, path);
  EXPECT_EQ(s->step_count(), 100);
  ASSERT_EQ(s->neighbor_list().num_pairs(), 2u);  // (0, 1) and (1, 2): the damaged cases below assume it
  s->Run(10);
}

TEST(CheckpointValidation, NeighbourOutOfRangeIsRefused) {
  ExpectRefused(WriteDamaged("neighbor",
                             [](hid_t f) {
                               const long long nb[2] = {1000, 2};
                               ReplaceDataset(f, "nl_neighbor", {2}, H5T_NATIVE_LLONG, nb);
                             }),
                "names particle 1000 as a partner of 0");
}

TEST(CheckpointValidation, DecreasingOffsetsAreRefused) {
  ExpectRefused(WriteDamaged("offset",
                             [](hid_t f) {
                               const long long off[4] = {0, 2, 1, 2};
                               ReplaceDataset(f, "nl_offset", {4}, H5T_NATIVE_LLONG, off);
                             }),
                "offsets decrease at particle 1");
}

TEST(CheckpointValidation, AnOffsetPastThePairsIsRefusedBeforeThePairsAreRead) {
  // off[1] = 1000 > the 2 pairs; it decreases after, so only a check of all
  // offsets before the partners avoids reading nb[2 .. 999].
  ExpectRefused(WriteDamaged("offset_past",
                             [](hid_t f) {
                               const long long off[4] = {0, 1000, 1, 2};
                               ReplaceDataset(f, "nl_offset", {4}, H5T_NATIVE_LLONG, off);
                             }),
                "offsets decrease at particle 1");
}

TEST(CheckpointValidation, NonFinitePositionIsRefused) {
  ExpectRefused(WriteDamaged("nan",
                             [](hid_t f) {
                               std::vector<double> x(9, 0.001);
                               x[4] = std::numeric_limits<double>::quiet_NaN();
                               ReplaceDataset(f, "position_m", {3, 3}, H5T_NATIVE_DOUBLE, x.data());
                             }),
                "'position_m' row 1 is not finite");
}

TEST(CheckpointValidation, AStepCountBeyondLongIsRefused) {
  ExpectRefused(WriteDamaged("step", [](hid_t f) { SetDoubleAttr(f, "step", 1e30); }), "is not a step count");
}

TEST(CheckpointValidation, ADatasetLargerThanTheFileIsRefused) {
  // A billion rows declared, none stored (HDF5 allocates late): the reader
  // must not allocate 48 GB to read fill values.
  ExpectRefused(WriteDamaged("huge", [](hid_t f) { ReplaceDataset(f, "nl_history", {1000000000, 6}, H5T_NATIVE_DOUBLE, nullptr); }),
                "more than the file holds");
}

TEST(CheckpointValidation, WrongShapeIsRefused) {
  ExpectRefused(WriteDamaged("rank",
                             [](hid_t f) {
                               const std::vector<double> x(9, 0.001);
                               ReplaceDataset(f, "position_m", {9}, H5T_NATIVE_DOUBLE, x.data());
                             }),
                "'position_m' has rank 1");
}

TEST(CheckpointValidation, IntegersWhereDoublesBelongAreRefused) {
  ExpectRefused(WriteDamaged("type",
                             [](hid_t f) {
                               const std::vector<int> x(9, 1);
                               ReplaceDataset(f, "velocity_m_s", {3, 3}, H5T_NATIVE_INT, x.data());
                             }),
                "'velocity_m_s' is not stored as doubles");
}

TEST(CheckpointValidation, ANumberWhereTheSignatureStringBelongsIsRefused) {
  ExpectRefused(WriteDamaged("signature",
                             [](hid_t f) {
                               H5Adelete(f, "model_signature");
                               const hid_t space = H5Screate(H5S_SCALAR);
                               const hid_t a = H5Acreate2(f, "model_signature", H5T_NATIVE_DOUBLE, space, H5P_DEFAULT,
                                                          H5P_DEFAULT);
                               const double v = 3;
                               H5Awrite(a, H5T_NATIVE_DOUBLE, &v);
                               H5Aclose(a);
                               H5Sclose(space);
                             }),
                "not one fixed-length string");
}

// The file format: a checkpoint starts with the HDF5 signature and a
// superblock of version 2 or later, the first with metadata checksums (HDF5
// File Format Specification 3.0, section II.A), so libhdf5 verifies every
// header it decodes.
TEST(CheckpointValidation, TheCheckpointIsWrittenInTheFormatWithMetadataChecksums) {
  const std::string path = WriteDamaged("format", [](hid_t) {});
  std::FILE* f = std::fopen(path.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  unsigned char head[9] = {};
  ASSERT_EQ(std::fread(head, 1, 9, f), 9u);
  std::fclose(f);
  EXPECT_EQ(head[0], 0x89);
  EXPECT_EQ(head[1], 'H');
  EXPECT_GE(head[8], 2) << "superblock version";
}

// An HDF5 file in the format without checksums (superblock 0: what
// H5Fcreate writes by default, and what demcal wrote before) is refused
// before libhdf5 decodes it, with the way to convert it.
TEST(CheckpointValidation, AFileWithoutMetadataChecksumsIsRefusedBeforeLibhdf5DecodesIt) {
  const std::string path = (std::filesystem::temp_directory_path() / "demcal_ckpt_superblock0.h5").string();
  const hid_t f = H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  H5Fclose(f);
  ExpectRefused(path, "superblock version 0 has no metadata checksums");
  ExpectRefused(path, "h5repack --low=2 --high=2");
  const std::string text = (std::filesystem::temp_directory_path() / "demcal_ckpt_text.h5").string();
  std::FILE* t = std::fopen(text.c_str(), "wb");
  std::fputs("position_m,1,2,3\n", t);
  std::fclose(t);
  ExpectRefused(text, "not an HDF5 file");
}

// One flipped byte anywhere in the file's metadata (the first 2 KiB: the
// superblock, the root group's header with its attributes and links, the
// first dataset headers) ends in a SimulationError or, where the byte lies
// in unused space or in data the reader accepts, in a file that reads; never
// in a crash, a hang or another exception (the checksums' job).
TEST(CheckpointValidation, AFlippedByteInTheMetadataNeverCrashesTheReader) {
  const std::string path = WriteDamaged("flip_source", [](hid_t) {});
  std::FILE* f = std::fopen(path.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  std::vector<unsigned char> bytes(1 << 16);
  bytes.resize(std::fread(bytes.data(), 1, bytes.size(), f));
  std::fclose(f);
  ASSERT_GT(bytes.size(), 2048u);
  const std::string flipped = (std::filesystem::temp_directory_path() / "demcal_ckpt_flipped.h5").string();
  int refused = 0, read = 0;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // libhdf5's own error stack printing, once per flip, is noise here
  for (std::size_t at = 0; at < 2048; at += 7) {
    std::vector<unsigned char> b = bytes;
    b[at] ^= 0x5a;
    std::FILE* o = std::fopen(flipped.c_str(), "wb");
    std::fwrite(b.data(), 1, b.size(), o);
    std::fclose(o);
    auto s = MakePile();
    try {
      ReadCheckpoint(*s, flipped);
      ++read;
    } catch (const SimulationError&) {
      ++refused;
    } catch (const SetupError&) {
      ++refused;  // the model signature attribute damaged: "a different model"
    }
  }
  EXPECT_GT(refused, 0);
  std::printf("[checkpoint] flipped bytes: %d refused, %d read\n", refused, read);
}

}  // namespace
}  // namespace demcal::dem::test
