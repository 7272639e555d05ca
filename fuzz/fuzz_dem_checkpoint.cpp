// libFuzzer target: the DEM HDF5 checkpoint reader (dem::ReadCheckpoint, the
// reader `demcal spout --resume`, `spout --bed-checkpoint` and `fill --resume`
// go through). The bytes are written to a temporary file and read into a
// tiny system built the same way as the seed's writer (a clump and four
// spheres on a floor, rolling model A); after a successful read the system
// takes two steps, so a checkpoint that passes the reader but leaves an
// inconsistent state (a neighbour list that indexes out of range, say) is a
// finding too. Accepted: success, dem::SetupError (a checkpoint of another
// model or size: exit 2 in the app) or dem::SimulationError (a damaged or
// foreign file; DivergenceError from the two steps included). Anything else
// (another exception, a crash, a sanitizer report) is a finding.
//
// DEMCAL_FUZZ_VERBOSE=1: print how each input ended (replay: which rule).
// Seed: DEMCAL_FUZZ_WRITE_SEED=PATH ./fuzz_dem_checkpoint writes a real
// checkpoint of that system after 300 steps (histories non-zero) to PATH and
// exits (fuzz/corpus/fuzz_dem_checkpoint/seed_tiny_system was made so).
#include <hdf5.h>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <memory>
#include <string>

#include "demcal/dem/io.hpp"
#include "demcal/dem/system.hpp"
#include "demcal/dem/walls.hpp"

namespace {
using namespace demcal::dem;

std::unique_ptr<DemSystem> MakeSystem() {
  DemConfig cfg;
  cfg.time_step_s = 1e-5;
  cfg.law.rolling = RollingModel::kA;
  auto s = std::make_unique<DemSystem>(cfg);
  const int abs = s->materials().Add({"abs", 1053.0, 5.0e6, 0.35});
  const int wall = s->materials().Add({"wall", 1190.0, 5.0e6, 0.35});
  PairCoefficients c;
  c.restitution = 0.5;
  c.static_friction = 0.5;
  c.rolling_friction = 0.05;
  s->materials().SetPair(abs, abs, c);
  s->materials().SetPair(abs, wall, c);
  s->AddWall(std::make_unique<PlaneWall>(wall, Vec3::Zero(), Vec3::UnitZ(), "floor"));
  const double r = 1.465e-3;
  for (int i = 0; i < 4; ++i)
    s->particles().AddSphere(Vec3(2.05 * r * (i % 2), 2.05 * r * (i / 2), 0.99 * r + 0.3 * r * i), r, 1053.0, abs);
  s->AddClump({Vec3(-0.5 * r, 0, 0), Vec3(0.5 * r, 0, 0)}, {r, r}, 1053.0, abs, Vec3(0, 0, 3.2 * r));
  s->Setup();
  return s;
}

std::string TempPath() { return "/tmp/demcal_fuzz_ckpt." + std::to_string(getpid()) + ".h5"; }
}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);  // libhdf5's error stack printout: noise here
  if (const char* seed = std::getenv("DEMCAL_FUZZ_WRITE_SEED")) {
    auto s = MakeSystem();
    s->Run(300);
    WriteCheckpoint(*s, seed);
    std::printf("wrote %s (%zu particles, %zu pairs)\n", seed, s->particles().size(), s->neighbor_list().num_pairs());
    std::exit(0);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = TempPath();
  {
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  }
  static const bool verbose = std::getenv("DEMCAL_FUZZ_VERBOSE") != nullptr;  // say how each input ended
  try {
    auto s = MakeSystem();
    ReadCheckpoint(*s, path);
    s->Run(2);
    if (verbose) std::fprintf(stderr, "read and stepped (t = %g s, step %ld)\n", s->time_s(), s->step_count());
  } catch (const SetupError& e) {
    if (verbose) std::fprintf(stderr, "SetupError: %s\n", e.what());
  } catch (const SimulationError& e) {
    if (verbose) std::fprintf(stderr, "SimulationError: %s\n", e.what());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz finding: the checkpoint reader threw something other than SetupError/SimulationError: %s\n",
                 e.what());
    std::abort();
  }
  std::remove(path.c_str());
  return 0;
}
