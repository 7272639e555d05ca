// libFuzzer target: the gas half of the coupled CFD-DEM checkpoint
// (cfd::CfdDemCoupling::ReadCheckpoint, the reader `demcal spout --resume`
// goes through for `<prefix>.gas.h5`). The bytes are written as the gas
// file next to a valid DEM checkpoint of the same bed, and read into a
// freshly built coupling of a tiny column (a few spheres on a floor, a gas
// grid of 3 d cells); after a successful read the coupling takes one fluid
// step, so a file that passes the reader but leaves an inconsistent state is
// a finding too. Accepted: std::runtime_error (a damaged or foreign file;
// dem::SimulationError and SetupError are runtime errors) and
// std::invalid_argument (a checkpoint of another coupling, turbulence model
// or grid). Anything else (std::bad_alloc, std::out_of_range, another
// exception, a crash, a sanitizer report) is a finding.
//
// DEMCAL_FUZZ_VERBOSE=1: print how each input ended.
// Seed: DEMCAL_FUZZ_WRITE_SEED=PATH writes a real gas checkpoint of that
// coupling after 4 fluid steps to PATH and exits
// (fuzz/corpus/fuzz_gas_checkpoint/seed_tiny_column was made so).
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <stdexcept>
#include <string>

#include "demcal/cfd/coupling.hpp"
#include "demcal/cfd/packed_bed.hpp"
#include "demcal/dem/io.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/dem/walls.hpp"

namespace {
using namespace demcal;

constexpr double kColumnDiameter_m = 0.02;  // 6.8 sphere diameters across
constexpr double kColumnHeight_m = 0.03;

struct Column {
  std::unique_ptr<dem::DemSystem> sys;
  std::unique_ptr<cfd::CfdDemCoupling> coupling;
};

Column MakeColumn() {
  const double d = cfd::ReferenceSpheres::diameter_m;
  dem::DemConfig cfg;
  cfg.time_step_s = 1e-5;
  Column c;
  c.sys = std::make_unique<dem::DemSystem>(cfg);
  const int abs = c.sys->materials().Add({"abs", 1053.0, 5.0e6, 0.35});
  const int wall = c.sys->materials().Add({"wall", 1190.0, 5.0e6, 0.35});
  dem::PairCoefficients pc;
  pc.restitution = 0.5;
  pc.static_friction = 0.5;
  c.sys->materials().SetPair(abs, abs, pc);
  c.sys->materials().SetPair(abs, wall, pc);
  c.sys->AddWall(std::make_unique<dem::PlaneWall>(wall, dem::Vec3::Zero(), dem::Vec3::UnitZ(), "floor"));
  for (int i = 0; i < 4; ++i)
    c.sys->particles().AddSphere(dem::Vec3(1.05 * d * (i % 2) - 0.5 * d, 1.05 * d * (i / 2) - 0.5 * d, 0.5 * d), 0.5 * d,
                                 1053.0, abs);
  c.sys->Setup();
  cfd::SolverOptions so;
  so.density_kg_m3 = cfd::ReferenceAir::density_kg_m3;
  so.viscosity_pa_s = cfd::ReferenceAir::viscosity_pa_s;
  so.inlet_velocity_m_s = 0.5;
  cfd::CouplingOptions co;
  co.coupling_interval = 5;
  c.coupling = std::make_unique<cfd::CfdDemCoupling>(
      cfd::FlowSolver(cfd::CylinderBedGrid(kColumnDiameter_m, 0.0, kColumnHeight_m, 3 * d), so), *c.sys, co);
  return c;
}

std::string Prefix() {
  return (std::filesystem::temp_directory_path() / ("demcal_fuzz_gas." + std::to_string(getpid()))).string();
}
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // libhdf5's error stack printout: noise here
  Column c = MakeColumn();
  c.coupling->Run(4);
  if (const char* seed = std::getenv("DEMCAL_FUZZ_WRITE_SEED")) {
    c.coupling->WriteCheckpoint(Prefix() + ".seed");
    std::filesystem::copy_file(Prefix() + ".seed.gas.h5", seed, std::filesystem::copy_options::overwrite_existing);
    std::printf("wrote %s (%zu cells)\n", seed, c.coupling->solver().grid().cell_count());
    std::exit(0);
  }
  // The DEM half every input is read with: valid, the same bed.
  dem::WriteCheckpoint(*c.sys, Prefix() + ".dem.h5");
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string prefix = Prefix();
  {
    std::ofstream f(prefix + ".gas.h5", std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  static const bool verbose = std::getenv("DEMCAL_FUZZ_VERBOSE") != nullptr;
  try {
    Column c = MakeColumn();
    c.coupling->ReadCheckpoint(prefix);
    c.coupling->Run(1);
    if (verbose) std::fprintf(stderr, "read and stepped (t = %g s)\n", c.coupling->solver().time_s());
  } catch (const std::invalid_argument& e) {
    if (verbose) std::fprintf(stderr, "invalid_argument: %s\n", e.what());
  } catch (const std::runtime_error& e) {
    if (verbose) std::fprintf(stderr, "runtime_error: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: the gas checkpoint reader threw something other than runtime_error/invalid_argument: %s\n",
                 e.what());
    std::abort();
  }
  return 0;
}
