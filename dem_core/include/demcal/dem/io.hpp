// Output and restart.
//  - SnapshotWriter: particle snapshots into one HDF5 file (one group per
//    snapshot) plus an XDMF file that ParaView opens as a time series.
//    Every dataset carries a string attribute `units` (SI: "m", "m/s",
//    "rad/s", "1" for the dimensionless id); each group an attribute
//    `time_s` (double) and `time_units` = "s"; the root group an attribute
//    `units_convention` and the caller's root attributes (the spout driver
//    and `demcal fill` give the parameter set: its TOML text and path).
//  - WriteCheckpoint / ReadCheckpoint: the complete dynamic state (particles,
//    clumps, forces, neighbour list with contact histories, wall histories,
//    time) so that a restarted run continues bit for bit. The checkpoint
//    stores the contact model names and pair constants; reading rejects a
//    system configured differently.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "demcal/dem/system.hpp"

namespace demcal::dem {

// Text attributes written on the root group of an output HDF5 file
// (name, value), e.g. {"parameter_set_toml", "<the set's TOML>"}.
using FileAttributes = std::vector<std::pair<std::string, std::string>>;

// Writes `units` = "<si>" on dataset `name` of `loc` and the root attributes
// on `file` (shared by the particle and gas writers; `loc` and `file` are HDF5
// hid_t ids, a 64-bit integer in HDF5 1.10).
void WriteDatasetUnits(std::int64_t loc, const std::string& name, const std::string& units);
void WriteRootAttributes(std::int64_t file, const FileAttributes& attributes);

class SnapshotWriter {
 public:
  // Writes <prefix>.h5 and <prefix>.xmf; truncates existing files. The
  // root attributes are written once, at construction.
  explicit SnapshotWriter(std::string prefix, const FileAttributes& root_attributes = {});
  void Write(const DemSystem& system);
  int count() const { return static_cast<int>(times_.size()); }
  std::string h5_path() const { return prefix_ + ".h5"; }
  std::string xdmf_path() const { return prefix_ + ".xmf"; }

 private:
  void WriteXdmf() const;
  std::string prefix_;
  std::vector<double> times_;
  std::vector<std::size_t> sizes_;
};

void WriteCheckpoint(const DemSystem& system, const std::string& path);
// `system` must have been built the same way (particles, walls, materials)
// and Setup() called; its dynamic state is replaced by the checkpoint's.
void ReadCheckpoint(DemSystem& system, const std::string& path);

// A text signature of the model: names and per-pair constants.
std::string ModelSignature(const DemSystem& system);

}  // namespace demcal::dem
