// libFuzzer target: the developed-spouting start record of a holds study
// (calib::SpoutStartFromJson: <out>/start/start.json, which LoadSpoutStart
// reads back on `demcal spout --protocol holds --resume` and on every MPI
// rank but the first). Seeds: start records in the writer's format
// (StartToJson), with and without courant_max.
#include "demcal/calib/spouted_bed_run.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size, [](std::string_view t) {
    demcal::calib::SpoutStartFromJson(std::string(t), "start/start.json");
  });
}
