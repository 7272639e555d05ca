// Gas fields (FieldWriter, HDF5 + XDMF) carry their units and the caller's
// root attributes (issue 15): read back with the HDF5 C API. Expected values
// are the SI units of the dataset names (fluid_fraction and open_fraction
// "1" = dimensionless, pressure_pa "Pa", velocity_m_s "m/s", time_s "s") and
// the attribute text given to the writer, byte for byte.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <filesystem>
#include <string>

#include "demcal/cfd/field_io.hpp"
#include "demcal/cfd/packed_bed.hpp"

namespace {

using namespace demcal::cfd;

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

TEST(FieldUnits, EveryDatasetHasItsSiUnitAndTheRootHasTheGivenAttributes) {
  SolverOptions so;
  so.density_kg_m3 = ReferenceAir::density_kg_m3;
  so.viscosity_pa_s = ReferenceAir::viscosity_pa_s;
  so.inlet_velocity_m_s = 1.0;
  const FlowSolver solver(CylinderBedGrid(0.03, 0.0, 0.03, 0.006), so);
  const auto dir = std::filesystem::temp_directory_path() / "demcal_test_field_units";
  std::filesystem::create_directories(dir);
  const std::string toml = "name = \"t\"\n[pw]\nrestitution = 0.7\n";
  {
    FieldWriter w((dir / "gas").string(), {{"parameter_set_toml", toml}, {"parameter_set_name", "t"}});
    w.Write(solver);
  }
  const hid_t f = H5Fopen((dir / "gas.h5").c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t root = H5Gopen2(f, "/", H5P_DEFAULT);
  EXPECT_EQ(ReadStringAttribute(root, "parameter_set_toml"), toml);
  EXPECT_EQ(ReadStringAttribute(root, "parameter_set_name"), "t");
  EXPECT_NE(ReadStringAttribute(root, "units_convention").find("SI"), std::string::npos);
  H5Gclose(root);
  const hid_t grp = H5Gopen2(f, "t000000", H5P_DEFAULT);
  ASSERT_GE(grp, 0);
  for (const auto& [name, units] : {std::pair<const char*, const char*>{"fluid_fraction", "1"},
                                    {"pressure_pa", "Pa"},
                                    {"open_fraction", "1"},
                                    {"velocity_m_s", "m/s"},
                                    {"time_s", "s"}}) {
    const hid_t d = H5Dopen2(grp, name, H5P_DEFAULT);
    ASSERT_GE(d, 0) << name;
    EXPECT_EQ(ReadStringAttribute(d, "units"), units) << name;
    H5Dclose(d);
  }
  H5Gclose(grp);
  H5Fclose(f);
  std::filesystem::remove_all(dir);
}

}  // namespace
