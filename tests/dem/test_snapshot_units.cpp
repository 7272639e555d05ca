// Particle snapshots (SnapshotWriter, HDF5 + XDMF) carry their units and
// the caller's root attributes (issue 15): read back with the HDF5 C API.
// Expected values are the SI units of the dataset names (position_m: "m",
// velocity_m_s: "m/s", angular_velocity_rad_s: "rad/s", radius_m: "m", the
// integer id "1" = dimensionless) and the attribute text given to the writer,
// byte for byte; the stored radius equals the one put in.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <string>

#include "demcal/dem/io.hpp"
#include "scene.hpp"

namespace demcal::dem::test {
namespace {

std::string ReadStringAttribute(hid_t loc, const std::string& name) {
  const hid_t a = H5Aopen(loc, name.c_str(), H5P_DEFAULT);
  if (a < 0) return "<missing>";
  const hid_t type = H5Aget_type(a);
  std::string s(H5Tget_size(type), '\0');
  const hid_t mem = H5Tcopy(H5T_C_S1);
  H5Tset_size(mem, s.size());
  H5Aread(a, mem, s.data());
  H5Tclose(mem);
  H5Tclose(type);
  H5Aclose(a);
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

TEST(SnapshotUnits, EveryDatasetHasItsSiUnitAndTheRootHasTheGivenAttributes) {
  DemConfig cfg;
  cfg.time_step_s = 1e-5;
  Scene s = MakeScene(cfg, Coeffs(0.8, 0.4), Coeffs(0.7, 0.3));
  s.sys->particles().AddSphere(Vec3(0, 0, 0.01), kRadius_m, kDensity_kg_m3, s.abs, Vec3(0.1, 0, 0));
  s.sys->particles().AddSphere(Vec3(0.01, 0, 0.01), kRadius_m, kDensity_kg_m3, s.abs);
  s.sys->Setup();
  const auto dir = std::filesystem::temp_directory_path() / "demcal_test_snapshot_units";
  std::filesystem::create_directories(dir);
  const std::string toml = "name = \"t\"\n[pp]\nrestitution = 0.8\n";  // any text: stored as given
  {
    SnapshotWriter w((dir / "p").string(), {{"parameter_set_toml", toml}, {"parameter_set_path", "/x/set.toml"}});
    w.Write(*s.sys);
    s.sys->Step();
    w.Write(*s.sys);
  }
  const hid_t f = H5Fopen((dir / "p.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
  EXPECT_EQ(ReadStringAttribute(root, "parameter_set_toml"), toml);
  EXPECT_EQ(ReadStringAttribute(root, "parameter_set_path"), "/x/set.toml");
  EXPECT_NE(ReadStringAttribute(root, "units_convention").find("SI"), std::string::npos);
  H5Gclose(root);
  for (const char* g : {"snapshot_000000", "snapshot_000001"}) {
    const hid_t grp = H5Gopen2(f, g, H5P_DEFAULT);
    ASSERT_GE(grp, 0) << g;
    EXPECT_EQ(ReadStringAttribute(grp, "time_units"), "s");
    for (const auto& [name, units] : {std::pair<const char*, const char*>{"position_m", "m"},
                                      {"velocity_m_s", "m/s"},
                                      {"angular_velocity_rad_s", "rad/s"},
                                      {"radius_m", "m"},
                                      {"id", "1"}}) {
      const hid_t d = H5Dopen2(grp, name, H5P_DEFAULT);
      ASSERT_GE(d, 0) << g << "/" << name;
      EXPECT_EQ(ReadStringAttribute(d, "units"), units) << g << "/" << name;
      if (std::string(name) == "radius_m") {
        double r[2] = {0, 0};
        H5Dread(d, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, r);
        EXPECT_EQ(r[0], kRadius_m);
        EXPECT_EQ(r[1], kRadius_m);
      }
      H5Dclose(d);
    }
    H5Gclose(grp);
  }
  H5Fclose(f);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace demcal::dem::test
