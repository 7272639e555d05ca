// RAII around HDF5 handles and the file-size bound, shared by the DEM
// checkpoint (dem_core/src/io.cpp) and the gas checkpoint
// (cfd_core/src/h5_util.hpp). The readers and writers stay with their
// formats: each names its own file and throws its own error type.
#pragma once
#include <hdf5.h>

#include <cstdio>
#include <string>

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

// Checkpoints are written in the HDF5 1.10 file format (superblock version
// 3, version-2 object headers, links stored in the headers): all of its file
// metadata carry Jenkins lookup3 checksums, which libhdf5 verifies when it
// reads them (HDF5 File Format Specification 3.0, sections II.A, IV.A.1.b),
// so a damaged header ends in an error return instead of being decoded.
// The earlier formats (superblock 0 or 1) have no checksums, and libhdf5
// 1.10.8 decoding damaged ones segfaults, loops or allocates without bound
// (fuzz/corpus/fuzz_dem_checkpoint/regression_*); readers refuse them
// (CheckpointFormatProblem).
// The caller closes the returned property list (H5Pclose).
inline hid_t ChecksummedFileAccess() {
  const hid_t fapl = H5Pcreate(H5P_FILE_ACCESS);
  if (fapl >= 0 && H5Pset_libver_bounds(fapl, H5F_LIBVER_V110, H5F_LIBVER_LATEST) < 0) {
    H5Pclose(fapl);
    return -1;
  }
  return fapl;
}

// The first superblock version with checksums (format specification II.A).
inline constexpr int kFirstChecksummedSuperblock = 2;

// Why the file at `path` is not a checkpoint whose metadata libhdf5 can
// verify, or "" when it is: it must start with the HDF5 signature (a
// checkpoint has no user block) followed by a superblock of version 2 or
// later. Read with stdio before libhdf5 sees the file.
inline std::string CheckpointFormatProblem(const std::string& path) {
  static constexpr unsigned char kSignature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return "cannot open the file";
  unsigned char head[9] = {};
  const std::size_t got = std::fread(head, 1, sizeof head, f);
  std::fclose(f);
  for (int k = 0; k < 8; ++k)
    if (got < 9 || head[k] != kSignature[k]) return "not an HDF5 file (no HDF5 signature at byte 0)";
  if (head[8] < kFirstChecksummedSuperblock)
    return "HDF5 superblock version " + std::to_string(head[8]) +
           " has no metadata checksums, and demcal reads only checkpoints whose metadata libhdf5 can verify (version " +
           std::to_string(kFirstChecksummedSuperblock) +
           " or later; demcal writes 3); convert an older checkpoint with `h5repack --low=2 --high=2 OLD NEW` (Debian "
           "hdf5-tools) or write it again";
  return "";
}

}  // namespace demcal::dem::h5
