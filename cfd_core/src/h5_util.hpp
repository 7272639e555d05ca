// Private HDF5 helpers of cfd_core (field output, coupled checkpoint).
#pragma once

#include <hdf5.h>

#include <stdexcept>
#include <string>
#include <vector>

#include "demcal/dem/h5_handle.hpp"

namespace demcal::cfd::h5 {

using dem::h5::Handle;

inline void Check(hid_t id, const std::string& what) {
  if (id < 0) throw std::runtime_error("HDF5: " + what + " failed");
}

// Writes a dataset of doubles with the given dimensions (row-major).
inline void WriteDoubles(hid_t loc, const std::string& name, const double* data, const std::vector<hsize_t>& dims) {
  Handle space(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose);
  Handle set(H5Dcreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  Check(set, "create dataset " + name);
  hsize_t n = 1;
  for (hsize_t d : dims) n *= d;
  if (n > 0 && H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw std::runtime_error("HDF5: write " + name + " failed");
}

// No dataset or string of a checkpoint holds more bytes than its file.
inline hsize_t FileSize(hid_t obj) { return dem::h5::FileSizeOf(obj); }

inline std::vector<double> ReadDoubles(hid_t loc, const std::string& name, const std::string& file) {
  Handle set(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set < 0) throw std::runtime_error(file + ": dataset '" + name + "' missing");
  Handle space(H5Dget_space(set), H5Sclose);
  const hssize_t n = space < 0 ? -1 : H5Sget_simple_extent_npoints(space);
  // A damaged file may declare any size (and store none): check before allocating.
  if (n < 0 || static_cast<hsize_t>(n) > FileSize(set) / sizeof(double))
    throw std::runtime_error(file + ": dataset '" + name + "' declares more values than the file holds");
  std::vector<double> v(static_cast<std::size_t>(n));
  if (!v.empty() && H5Dread(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw std::runtime_error(file + ": read '" + name + "' failed");
  return v;
}

inline void WriteString(hid_t loc, const std::string& name, const std::string& value) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, value.size() + 1);
  Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  Handle set(H5Dcreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Dclose);
  Check(set, "create dataset " + name);
  if (H5Dwrite(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, value.c_str()) < 0)
    throw std::runtime_error("HDF5: write " + name + " failed");
}

inline std::string ReadString(hid_t loc, const std::string& name, const std::string& file) {
  Handle set(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set < 0) throw std::runtime_error(file + ": dataset '" + name + "' missing");
  Handle type(H5Dget_type(set), H5Tclose);
  Handle space(H5Dget_space(set), H5Sclose);
  const std::size_t n = type < 0 ? 0 : H5Tget_size(type);
  if (type < 0 || H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) != 0 || n == 0 || n > FileSize(set) ||
      space < 0 || H5Sget_simple_extent_npoints(space) != 1)
    throw std::runtime_error(file + ": '" + name + "' is not one fixed-length string");
  std::string s(n, '\0');
  if (H5Dread(set, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, s.data()) < 0)
    throw std::runtime_error(file + ": read '" + name + "' failed");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

}  // namespace demcal::cfd::h5
