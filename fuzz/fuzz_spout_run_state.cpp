// libFuzzer target: the run-state reader of a spouted-bed run's checkpoint
// (calib::ParseSpoutRunState: <checkpoint>.state.json, read by `demcal spout
// --resume`), for a grid of kPlaneCells = nx * nz central-plane cells.
// Seeds: state files in the writer's format (StateToJson) for that grid.
#include "demcal/calib/spout_run_state.hpp"
#include "fuzz_common.hpp"

namespace {
constexpr std::size_t kPlaneCells = 6;  // nx * nz of the seeds' grid (3 x 2)
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size, [](std::string_view t) {
    demcal::calib::ParseSpoutRunState(std::string(t), "spout_checkpoint.state.json", kPlaneCells);
  });
}
