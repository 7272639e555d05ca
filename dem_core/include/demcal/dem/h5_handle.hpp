// RAII around HDF5 handles and the file-size bound, shared by the DEM
// checkpoint (dem_core/src/io.cpp) and the gas checkpoint
// (cfd_core/src/h5_util.hpp). The readers and writers stay with their
// formats: each names its own file and throws its own error type.
#pragma once
#include <hdf5.h>

namespace demcal::dem::h5 {

// Closes the handle with `close` when it goes out of scope (ids < 0, the
// failure value of libhdf5, are not closed).
struct Handle {
  hid_t id;
  herr_t (*close)(hid_t);
  Handle(hid_t i, herr_t (*c)(hid_t)) : id(i), close(c) {}
  ~Handle() {
    if (id >= 0) close(id);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  operator hid_t() const { return id; }
};

// The size in bytes of the file that holds obj (0 when libhdf5 cannot say):
// no dataset or string of a checkpoint (contiguous, uncompressed) holds more.
inline hsize_t FileSizeOf(hid_t obj) {
  const hid_t file = H5Iget_file_id(obj);
  hsize_t size = 0;
  if (file >= 0) {
    if (H5Fget_filesize(file, &size) < 0) size = 0;
    H5Fclose(file);
  }
  return size;
}

}  // namespace demcal::dem::h5
