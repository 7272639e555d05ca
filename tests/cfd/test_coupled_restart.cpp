// Coupled checkpoint / restart: a small free bed blown at 1.3 x its
// minimum-fluidization velocity; a run restarted from a mid-run coupled
// checkpoint (DEM checkpoint + gas fields) ends in the same state as the
// uninterrupted run (particle positions and gas pressure bit for bit). Also
// writes the gas fields (HDF5 + XDMF) and the probe CSV.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/field_io.hpp"
#include "demcal/cfd/packed_bed.hpp"
#include "demcal/dem/io.hpp"

namespace {

using namespace demcal::cfd;
namespace dem = demcal::dem;

struct Bed {
  std::unique_ptr<dem::DemSystem> sys;
  std::unique_ptr<CfdDemCoupling> coupling;
};

Bed MakeBed() {
  const double d = ReferenceSpheres::diameter_m, diameter = 0.03;
  PackingOptions po;
  po.column_diameter_m = diameter;
  po.particle_count = 300;
  po.max_settle_time_s = 0.05;  // a loose, still moving bed is fine here
  Bed b;
  b.sys = PackCylinderBed(RevolutionProfile::Cylinder(0.5 * diameter, 0.0, 1.0), po);
  SolverOptions so;
  so.density_kg_m3 = ReferenceAir::density_kg_m3;
  so.viscosity_pa_s = ReferenceAir::viscosity_pa_s;
  so.inlet_velocity_m_s = 1.2;
  CouplingOptions co;
  co.coupling_interval = 5;
  co.probe_heights_m = {0.0, 0.03};
  co.drop_low_m = -0.004;
  co.drop_high_m = 0.06;
  b.coupling = std::make_unique<CfdDemCoupling>(FlowSolver(CylinderBedGrid(diameter, 0.0, 0.08, 3 * d), so), *b.sys, co);
  return b;
}

TEST(CoupledRestart, RestartFromCheckpointReproducesTheUninterruptedRun) {
  const auto dir = std::filesystem::temp_directory_path() / "demcal_test_coupled_restart";
  std::filesystem::create_directories(dir);
  const std::string ckpt = (dir / "mid").string();
  Bed a = MakeBed();
  a.coupling->Run(40);
  a.coupling->WriteCheckpoint(ckpt);
  a.coupling->Run(40);

  Bed b = MakeBed();  // same construction, then the checkpoint's state
  b.coupling->ReadCheckpoint(ckpt);
  EXPECT_EQ(b.coupling->coupling_steps(), 40);
  b.coupling->Run(40);

  const auto& pa = a.sys->particles();
  const auto& pb = b.sys->particles();
  ASSERT_EQ(pa.size(), pb.size());
  double max_dx = 0, max_move = 0;
  for (std::size_t i = 0; i < pa.size(); ++i) {
    max_dx = std::max(max_dx, (pa.position_m[i] - pb.position_m[i]).norm());
    max_move = std::max(max_move, pa.velocity_m_s[i].norm());
  }
  EXPECT_GT(max_move, 1e-3) << "the bed should be moving";
  EXPECT_EQ(max_dx, 0.0);
  EXPECT_EQ(a.coupling->solver().pressure(), b.coupling->solver().pressure());
  EXPECT_EQ(a.coupling->solver().time_s(), b.coupling->solver().time_s());

  // Field output and probes.
  FieldWriter w((dir / "fields").string());
  w.Write(a.coupling->solver());
  w.Write(b.coupling->solver());
  EXPECT_EQ(w.count(), 2);
  std::ifstream x(w.xdmf_path());
  const std::string xml((std::istreambuf_iterator<char>(x)), std::istreambuf_iterator<char>());
  EXPECT_NE(xml.find("3DCoRectMesh"), std::string::npos);
  EXPECT_NE(xml.find("fluid_fraction"), std::string::npos);
  EXPECT_GT(std::filesystem::file_size(w.h5_path()), 1000u);
  const std::string csv = (dir / "probes.csv").string();
  a.coupling->WriteProbesCsv(csv);
  std::ifstream c(csv);
  std::string line;
  int rows = 0;
  bool header = false;
  while (std::getline(c, line)) {
    if (line.rfind("time_s,", 0) == 0) header = true;
    else if (header) ++rows;
  }
  EXPECT_TRUE(header);
  EXPECT_EQ(rows, 80);
  std::ifstream c2(csv);
  std::getline(c2, line);
  EXPECT_NE(line.find("turbulence model laminar"), std::string::npos) << line;
}

}  // namespace
