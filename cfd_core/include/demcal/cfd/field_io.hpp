// Gas field output: HDF5 with an XDMF index so ParaView opens the series.
//
// FieldWriter(prefix) writes <prefix>.h5 (one group /t<NNNNNN> per Write,
// each with cell-centred datasets of shape (nz, ny, nx): `fluid_fraction`,
// `pressure_pa`, `open_fraction`, and `velocity_m_s` (nz, ny, nx, 3), the
// cell-centred mean of the staggered face velocities) and rewrites
// <prefix>.xmf after each Write: a temporal collection of 3DCoRectMesh grids
// (origin and spacing of the gas grid, cell data). Files are truncated at
// construction. Every dataset carries a string attribute `units` (SI:
// "1" for the fractions, "Pa", "m/s", "s"); the root group the attribute
// `units_convention` and the caller's root attributes (the spout driver
// gives the parameter set: its TOML text and path), written at construction.
#pragma once

#include <string>
#include <vector>

#include "demcal/cfd/solver.hpp"
#include "demcal/dem/io.hpp"

namespace demcal::cfd {

class FieldWriter {
 public:
  explicit FieldWriter(std::string prefix, const dem::FileAttributes& root_attributes = {});
  void Write(const FlowSolver& solver);
  int count() const { return static_cast<int>(times_.size()); }
  std::string h5_path() const { return prefix_ + ".h5"; }
  std::string xdmf_path() const { return prefix_ + ".xmf"; }

 private:
  void WriteXdmf(const Grid& g) const;
  std::string prefix_;
  std::vector<double> times_;
};

}  // namespace demcal::cfd
