// libFuzzer target: the hold record reader of a holds study
// (calib::HoldRecordFromJson: holds/hold_NNNN.json, which `demcal spout
// --protocol holds` reads back to resume a study and skip the finished
// holds). Seeds: two hold records of the quick 400 g study of session 7.
#include "demcal/calib/spout_holds.hpp"
#include "fuzz_common.hpp"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return demcal::fuzz::Run(data, size, [](std::string_view t) {
    demcal::calib::HoldRecordFromJson(std::string(t), "holds/hold_0000.json");
  });
}
