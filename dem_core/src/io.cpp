#include "demcal/dem/io.hpp"
#include "demcal/dem/durable_file.hpp"
#include "demcal/dem/h5_handle.hpp"

#include <hdf5.h>

#include <cmath>
#include <cstdio>
#include <type_traits>
#include <fstream>
#include <sstream>

namespace demcal::dem {
namespace {

using H5Handle = h5::Handle;
using h5::FileSizeOf;

void Check(hid_t id, const std::string& what) {
  if (id < 0) throw SimulationError("HDF5: " + what + " failed");
}

void WriteDoubles(hid_t loc, const std::string& name, const double* data, hsize_t rows, hsize_t cols) {
  hsize_t dims[2] = {rows, cols};
  H5Handle space(H5Screate_simple(cols == 1 ? 1 : 2, dims, nullptr), H5Sclose);
  H5Handle set(H5Dcreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
               H5Dclose);
  Check(set, "create dataset " + name);
  if (rows * cols > 0 && H5Dwrite(set, H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT, data) < 0)
    throw SimulationError("HDF5: write " + name + " failed");
}

template <class T>
void WriteInts(hid_t loc, const std::string& name, const std::vector<T>& v) {
  std::vector<long long> buf(v.begin(), v.end());
  hsize_t dims[1] = {buf.size()};
  H5Handle space(H5Screate_simple(1, dims, nullptr), H5Sclose);
  H5Handle set(H5Dcreate2(loc, name.c_str(), H5T_NATIVE_LLONG, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
               H5Dclose);
  Check(set, "create dataset " + name);
  if (!buf.empty() && H5Dwrite(set, H5T_NATIVE_LLONG, H5S_ALL, H5S_ALL, H5P_DEFAULT, buf.data()) < 0)
    throw SimulationError("HDF5: write " + name + " failed");
}

// Readers of a checkpoint validate what libhdf5 returns before using it:
// a damaged or foreign file must end in a SimulationError naming the
// dataset, never in a huge allocation or an out-of-range index (tested by
// fuzz/fuzz_dem_checkpoint.cpp).

// The number of values of a dataset of the given width (1: a vector; else
// rows x cols); the values must fit in the file (checkpoints are written
// contiguous and uncompressed, so a valid one always holds its data).
hsize_t DatasetSize(hid_t set, const std::string& name, hsize_t cols) {
  H5Handle space(H5Dget_space(set), H5Sclose);
  if (space < 0) throw SimulationError("checkpoint: dataset '" + name + "' has no dataspace");
  const int rank = H5Sget_simple_extent_ndims(space);
  hsize_t dims[2] = {0, 0};
  if (rank != (cols == 1 ? 1 : 2) || H5Sget_simple_extent_dims(space, dims, nullptr) != rank ||
      (rank == 2 && dims[1] != cols))
    throw SimulationError("checkpoint: dataset '" + name + "' has rank " + std::to_string(rank) +
                          (rank == 2 ? " and " + std::to_string(dims[1]) + " columns" : std::string()) + "; want " +
                          (cols == 1 ? std::string("a vector") : "rows x " + std::to_string(cols)));
  const hsize_t n = rank == 1 ? dims[0] : dims[0] * cols;
  if (dims[0] > FileSizeOf(set) / (8 * cols))
    throw SimulationError("checkpoint: dataset '" + name + "' claims " + std::to_string(n) +
                          " values, more than the file holds");
  return n;
}

// Reads a dataset (missing, wrong shape or too large: SimulationError); every
// value must be finite (a diverged state is never checkpointed: the
// divergence guard stops the run first).
template <class T>
std::vector<T> ReadArray(hid_t loc, const std::string& name, hsize_t cols, hid_t mem_type) {
  H5Handle set(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  if (set < 0) throw SimulationError("checkpoint: dataset '" + name + "' missing");
  // The stored type must be what the writer stores (a float, an integer) of
  // at most 8 bytes: libhdf5 converts through a buffer of the stored size,
  // and a damaged header may declare a type of any size (fuzz_dem_checkpoint).
  H5Handle type(H5Dget_type(set), H5Tclose);
  const H5T_class_t want = std::is_floating_point_v<T> ? H5T_FLOAT : H5T_INTEGER;
  if (type < 0 || H5Tget_class(type) != want || H5Tget_size(type) > 8)
    throw SimulationError("checkpoint: dataset '" + name + "' is not stored as " +
                          (std::is_floating_point_v<T> ? "doubles" : "64-bit integers"));
  std::vector<T> v(DatasetSize(set, name, cols));
  // The writer stores every dataset contiguous and whole: a damaged header
  // whose data lie (partly) outside the file made libhdf5 1.10.8 crash in
  // H5Dread (SEGV in H5D__contig_read, fuzz_dem_checkpoint); check first.
  if (!v.empty()) {
    H5Handle plist(H5Dget_create_plist(set), H5Pclose);
    const haddr_t at = H5Dget_offset(set);
    const hsize_t stored = H5Dget_storage_size(set);
    if (plist < 0 || H5Pget_layout(plist) != H5D_CONTIGUOUS || at == HADDR_UNDEF ||
        stored != v.size() * H5Tget_size(type) || at > FileSizeOf(set) || stored > FileSizeOf(set) - at)
      throw SimulationError("checkpoint: dataset '" + name + "' is not stored whole inside the file");
  }
  if (!v.empty() && H5Dread(set, mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, v.data()) < 0)
    throw SimulationError("checkpoint: read " + name + " failed");
  if constexpr (std::is_floating_point_v<T>) {
    for (std::size_t k = 0; k < v.size(); ++k)
      if (!std::isfinite(v[k]))
        throw SimulationError("checkpoint: dataset '" + name + "' row " + std::to_string(k / cols) +
                              " is not finite");
  }
  return v;
}

std::vector<double> ReadDoubles(hid_t loc, const std::string& name, hsize_t cols) {
  return ReadArray<double>(loc, name, cols, H5T_NATIVE_DOUBLE);
}

std::vector<long long> ReadInts(hid_t loc, const std::string& name) {
  return ReadArray<long long>(loc, name, 1, H5T_NATIVE_LLONG);
}

void WriteStringAttr(hid_t loc, const std::string& name, const std::string& value) {
  H5Handle type(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(type, value.size() + 1);
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Handle attr(H5Acreate2(loc, name.c_str(), type, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  Check(attr, "create attribute " + name);
  H5Awrite(attr, type, value.c_str());
}

std::string ReadStringAttr(hid_t loc, const std::string& name) {
  H5Handle attr(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Aclose);
  if (attr < 0) throw SimulationError("checkpoint: attribute '" + name + "' missing");
  H5Handle type(H5Aget_type(attr), H5Tclose);
  H5Handle space(H5Aget_space(attr), H5Sclose);
  const std::size_t size = type < 0 ? 0 : H5Tget_size(type);
  if (type < 0 || H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) != 0 || size == 0 ||
      size > (1u << 20) || space < 0 || H5Sget_simple_extent_npoints(space) != 1)
    throw SimulationError("checkpoint: attribute '" + name + "' is not one fixed-length string");
  std::string s(size, '\0');
  H5Handle mem(H5Tcopy(H5T_C_S1), H5Tclose);
  H5Tset_size(mem, s.size());
  if (H5Aread(attr, mem, s.data()) < 0) throw SimulationError("checkpoint: read attribute '" + name + "' failed");
  while (!s.empty() && s.back() == '\0') s.pop_back();
  return s;
}

void WriteDoubleAttr(hid_t loc, const std::string& name, double value) {
  H5Handle space(H5Screate(H5S_SCALAR), H5Sclose);
  H5Handle attr(H5Acreate2(loc, name.c_str(), H5T_NATIVE_DOUBLE, space, H5P_DEFAULT, H5P_DEFAULT), H5Aclose);
  H5Awrite(attr, H5T_NATIVE_DOUBLE, &value);
}
double ReadDoubleAttr(hid_t loc, const std::string& name) {
  H5Handle attr(H5Aopen(loc, name.c_str(), H5P_DEFAULT), H5Aclose);
  if (attr < 0) throw SimulationError("checkpoint: attribute '" + name + "' missing");
  H5Handle space(H5Aget_space(attr), H5Sclose);
  H5Handle type(H5Aget_type(attr), H5Tclose);
  double v = 0;
  if (space < 0 || H5Sget_simple_extent_npoints(space) != 1 || type < 0 || H5Tget_class(type) != H5T_FLOAT ||
      H5Aread(attr, H5T_NATIVE_DOUBLE, &v) < 0 || !std::isfinite(v))
    throw SimulationError("checkpoint: attribute '" + name + "' is not one finite number");
  return v;
}
const double* Flat(const std::vector<Vec3>& v) { return v.empty() ? nullptr : v[0].data(); }
void Unflat(const std::vector<double>& src, std::vector<Vec3>& dst, const std::string& name) {
  if (src.size() != 3 * dst.size())
    throw SimulationError("checkpoint: '" + name + "' has " + std::to_string(src.size() / 3) + " rows, system has " +
                          std::to_string(dst.size()));
  for (std::size_t i = 0; i < dst.size(); ++i) dst[i] = Vec3(src[3 * i], src[3 * i + 1], src[3 * i + 2]);
}

// A contact history set: the springs in NAME (6 columns), and the damping a
// contact fixed at its first step (impact_restitution.hpp; -1 while unset)
// in NAME_impact_beta. Checkpoints written before the latter was stored have
// none: their contacts read as unset, as they did then.
void WriteHistory(hid_t loc, const std::string& name, const std::vector<ContactHistory>& h) {
  std::vector<double> buf(6 * h.size());
  for (std::size_t k = 0; k < h.size(); ++k) {
    for (int d = 0; d < 3; ++d) {
      buf[6 * k + d] = h[k].tangential_spring_m[d];
      buf[6 * k + 3 + d] = h[k].rolling_torque_n_m[d];
    }
  }
  WriteDoubles(loc, name, buf.data(), h.size(), 6);
  std::vector<double> beta(h.size());
  for (std::size_t k = 0; k < h.size(); ++k) beta[k] = h[k].impact_beta;
  WriteDoubles(loc, name + "_impact_beta", beta.data(), h.size(), 1);
}
std::vector<ContactHistory> ReadHistory(hid_t loc, const std::string& name) {
  const std::vector<double> buf = ReadDoubles(loc, name, 6);
  std::vector<ContactHistory> h(buf.size() / 6);
  for (std::size_t k = 0; k < h.size(); ++k)
    for (int d = 0; d < 3; ++d) {
      h[k].tangential_spring_m[d] = buf[6 * k + d];
      h[k].rolling_torque_n_m[d] = buf[6 * k + 3 + d];
    }
  const std::string beta_name = name + "_impact_beta";
  if (H5Lexists(loc, beta_name.c_str(), H5P_DEFAULT) > 0) {
    const std::vector<double> beta = ReadDoubles(loc, beta_name, 1);
    if (beta.size() != h.size())
      throw SimulationError("checkpoint: '" + beta_name + "' has " + std::to_string(beta.size()) + " rows, '" + name +
                            "' has " + std::to_string(h.size()));
    for (std::size_t k = 0; k < h.size(); ++k) {
      if (!(beta[k] == -1.0 || (beta[k] >= 0.0 && beta[k] < 1.0)))
        throw SimulationError("checkpoint: '" + beta_name + "' row " + std::to_string(k) + " is " +
                              std::to_string(beta[k]) + "; a contact's damping ratio is -1 (unset) or in [0, 1)");
      h[k].impact_beta = beta[k];
    }
  }
  return h;
}

// The neighbour list as NeighborList keeps it (CSR: offset[i] .. offset[i+1]
// index the partners j > i of particle i, one history per pair); anything
// else would index out of range at the next step.
void CheckNeighborList(const std::vector<long long>& off, const std::vector<long long>& nb, std::size_t histories,
                       std::size_t n, const std::string& path) {
  const auto bad = [&](const std::string& what) {
    throw SimulationError("checkpoint " + path + ": neighbour list " + what);
  };
  if (off.size() != n + 1) bad("has " + std::to_string(off.size()) + " offsets for " + std::to_string(n) + " particles");
  if (histories != nb.size())
    bad("has " + std::to_string(histories) + " contact histories for " + std::to_string(nb.size()) + " pairs");
  if (off[0] != 0 || off[n] != static_cast<long long>(nb.size()))
    bad("offsets do not span the " + std::to_string(nb.size()) + " pairs");
  // All offsets first: with them non-decreasing from 0 to the pair count,
  // every off[i] .. off[i + 1] lies inside the pairs (fuzz_dem_checkpoint
  // found the one-pass version reading past them).
  for (std::size_t i = 0; i < n; ++i)
    if (off[i + 1] < off[i]) bad("offsets decrease at particle " + std::to_string(i));
  for (std::size_t i = 0; i < n; ++i) {
    for (long long k = off[i]; k < off[i + 1]; ++k)
      if (nb[k] <= static_cast<long long>(i) || nb[k] >= static_cast<long long>(n))
        bad("pair " + std::to_string(k) + " names particle " + std::to_string(nb[k]) + " as a partner of " +
            std::to_string(i));
  }
}

}  // namespace

static_assert(sizeof(hid_t) == sizeof(std::int64_t), "io.hpp passes HDF5 ids as std::int64_t");

void WriteDatasetUnits(std::int64_t loc, const std::string& name, const std::string& units) {
  H5Handle set(H5Dopen2(loc, name.c_str(), H5P_DEFAULT), H5Dclose);
  Check(set, "open dataset " + name);
  WriteStringAttr(set, "units", units);
}

void WriteRootAttributes(std::int64_t file, const FileAttributes& attributes) {
  H5Handle root(H5Gopen2(file, "/", H5P_DEFAULT), H5Gclose);
  Check(root, "open the root group");
  WriteStringAttr(root, "units_convention",
                  "SI units; every dataset has a string attribute 'units' (\"1\" = dimensionless); "
                  "the dataset names end in their unit as well");
  for (const auto& [k, v] : attributes) WriteStringAttr(root, k, v);
}

std::string ModelSignature(const DemSystem& s) {
  std::ostringstream os;
  os.precision(17);
  const ContactLaw& law = s.law();
  os << "normal=" << Name(law.config().normal) << ";rolling=" << Name(law.config().rolling)
     << ";kt_ratio=" << law.config().tangential_stiffness_ratio << ";dt=" << s.config().time_step_s;
  for (std::size_t a = 0; a < s.materials().size(); ++a)
    for (std::size_t b = a; b < s.materials().size(); ++b) {
      const PairConstants& p = law.Pair(a, b);
      os << ";" << s.materials()[a].name << "-" << s.materials()[b].name << ":e=" << p.restitution
         << ",mu_s=" << p.mu_s << ",mu_r=" << p.mu_r << ",k=" << p.k_linear_n_m << ",Y=" << p.y_eff_pa
         << ",load_n=" << p.load_n << ",load_scale=" << p.load_scale;
    }
  return os.str();
}

SnapshotWriter::SnapshotWriter(std::string prefix, const FileAttributes& root_attributes) : prefix_(std::move(prefix)) {
  H5Handle f(H5Fcreate(h5_path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  if (f < 0) throw SimulationError("cannot create snapshot file " + h5_path());
  WriteRootAttributes(f, root_attributes);
}

void SnapshotWriter::Write(const DemSystem& s) {
  H5Handle f(H5Fopen(h5_path().c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  if (f < 0) throw SimulationError("cannot open snapshot file " + h5_path());
  char name[32];
  std::snprintf(name, sizeof name, "snapshot_%06d", count());
  H5Handle g(H5Gcreate2(f, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  Check(g, std::string("create group ") + name);
  const ParticleArrays& p = s.particles();
  WriteDoubleAttr(g, "time_s", s.time_s());
  WriteStringAttr(g, "time_units", "s");
  WriteDoubles(g, "position_m", Flat(p.position_m), p.size(), 3);
  WriteDoubles(g, "velocity_m_s", Flat(p.velocity_m_s), p.size(), 3);
  WriteDoubles(g, "angular_velocity_rad_s", Flat(p.angular_velocity_rad_s), p.size(), 3);
  WriteDoubles(g, "radius_m", p.radius_m.data(), p.size(), 1);
  WriteInts(g, "id", p.id);
  for (const auto& [name, units] : {std::pair<const char*, const char*>{"position_m", "m"},
                                    {"velocity_m_s", "m/s"},
                                    {"angular_velocity_rad_s", "rad/s"},
                                    {"radius_m", "m"},
                                    {"id", "1"}})
    WriteDatasetUnits(g, name, units);
  times_.push_back(s.time_s());
  sizes_.push_back(p.size());
  WriteXdmf();
}

void SnapshotWriter::WriteXdmf() const {
  std::ostringstream x;
  std::string h5 = h5_path();
  const auto slash = h5.find_last_of('/');
  if (slash != std::string::npos) h5 = h5.substr(slash + 1);
  x << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
    << "  <Grid Name=\"particles\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (std::size_t k = 0; k < times_.size(); ++k) {
    char g[32];
    std::snprintf(g, sizeof g, "snapshot_%06zu", k);
    const std::size_t n = sizes_[k];
    x << "   <Grid Name=\"" << g << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << times_[k] << "\"/>\n"
      << "    <Topology TopologyType=\"Polyvertex\" NumberOfElements=\"" << n << "\"/>\n"
      << "    <Geometry GeometryType=\"XYZ\"><DataItem Dimensions=\"" << n
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5 << ":/" << g
      << "/position_m</DataItem></Geometry>\n";
    for (const char* a : {"velocity_m_s", "angular_velocity_rad_s"})
      x << "    <Attribute Name=\"" << a << "\" AttributeType=\"Vector\" Center=\"Node\"><DataItem Dimensions=\"" << n
        << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5 << ":/" << g << "/" << a
        << "</DataItem></Attribute>\n";
    x << "    <Attribute Name=\"radius_m\" AttributeType=\"Scalar\" Center=\"Node\"><DataItem Dimensions=\"" << n
      << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5 << ":/" << g
      << "/radius_m</DataItem></Attribute>\n   </Grid>\n";
  }
  x << "  </Grid>\n </Domain>\n</Xdmf>\n";
  try {
    WriteFileAtomically(xdmf_path(), x.str());
  } catch (const std::runtime_error& e) {
    throw SimulationError(e.what());
  }
}

void WriteCheckpoint(const DemSystem& s, const std::string& path) {
  // Write to a temporary name, fsync, rename (durable_file.hpp), so a crash
  // never leaves a torn checkpoint.
  const std::string tmp = TemporaryPathFor(path);
  {
    H5Handle fapl(h5::ChecksummedFileAccess(), H5Pclose);
    H5Handle f(fapl < 0 ? -1 : H5Fcreate(tmp.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl), H5Fclose);
    if (f < 0) throw SimulationError("cannot create checkpoint " + tmp);
    WriteStringAttr(f, "model_signature", ModelSignature(s));
    WriteDoubleAttr(f, "time_s", s.time_s());
    WriteDoubleAttr(f, "step", static_cast<double>(s.step_count()));
    const ParticleArrays& p = s.particles();
    WriteDoubles(f, "position_m", Flat(p.position_m), p.size(), 3);
    WriteDoubles(f, "velocity_m_s", Flat(p.velocity_m_s), p.size(), 3);
    WriteDoubles(f, "angular_velocity_rad_s", Flat(p.angular_velocity_rad_s), p.size(), 3);
    WriteDoubles(f, "force_n", Flat(p.force_n), p.size(), 3);
    WriteDoubles(f, "torque_n_m", Flat(p.torque_n_m), p.size(), 3);
    WriteDoubles(f, "external_force_n", Flat(p.external_force_n), p.size(), 3);
    WriteDoubles(f, "external_torque_n_m", Flat(p.external_torque_n_m), p.size(), 3);
    WriteDoubles(f, "radius_m", p.radius_m.data(), p.size(), 1);
    WriteInts(f, "id", p.id);
    const auto& cl = s.clumps();
    std::vector<double> cbuf;
    for (const Clump& c : cl) {
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.position_m[d]);
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.velocity_m_s[d]);
      cbuf.push_back(c.orientation.w());
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.orientation.vec()[d]);
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.angular_momentum[d]);
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.force_n[d]);
      for (int d = 0; d < 3; ++d) cbuf.push_back(c.torque_n_m[d]);
    }
    WriteDoubles(f, "clumps", cbuf.data(), cl.size(), 19);
    const NeighborList& nl = s.neighbor_list();
    WriteInts(f, "nl_offset", nl.offset);
    WriteInts(f, "nl_neighbor", nl.neighbor);
    WriteHistory(f, "nl_history", nl.history);
    WriteDoubles(f, "nl_position_at_build_m", Flat(nl.position_at_build_m), nl.position_at_build_m.size(), 3);
    WriteDoubleAttr(f, "nl_skin_m", nl.skin_m);
    WriteHistory(f, "wall_history", const_cast<DemSystem&>(s).wall_history());
  }
  try {
    CommitFile(tmp, path);
  } catch (const std::runtime_error& e) {
    throw SimulationError(std::string("checkpoint: ") + e.what());
  }
}

void ReadCheckpoint(DemSystem& s, const std::string& path) {
  if (const std::string problem = h5::CheckpointFormatProblem(path); !problem.empty())
    throw SimulationError("checkpoint " + path + ": " + problem);
  H5Handle f(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose);
  if (f < 0) throw SimulationError("cannot open checkpoint " + path);
  const std::string sig = ReadStringAttr(f, "model_signature");
  std::string mine = ModelSignature(s);
  if (sig.find("load_n=") == std::string::npos) {
    // Checkpoints written before the load-dependent Coulomb limit existed
    // have no load_n/load_scale fields: they equal a system with the limit
    // off (load_n = 0, load_scale = 0), and only such a system reads them.
    const std::string off = ",load_n=0,load_scale=0";
    for (std::size_t k; (k = mine.find(off)) != std::string::npos;) mine.erase(k, off.size());
  }
  if (sig != mine)
    throw SetupError("checkpoint " + path + " was written with a different model or coefficients:\n  file:   " + sig +
                     "\n  system: " + mine);
  ParticleArrays& p = s.particles();
  const auto ids = ReadInts(f, "id");
  if (ids.size() != p.size())
    throw SetupError("checkpoint " + path + " holds " + std::to_string(ids.size()) + " particles, system has " +
                     std::to_string(p.size()));
  Unflat(ReadDoubles(f, "position_m", 3), p.position_m, "position_m");
  Unflat(ReadDoubles(f, "velocity_m_s", 3), p.velocity_m_s, "velocity_m_s");
  Unflat(ReadDoubles(f, "angular_velocity_rad_s", 3), p.angular_velocity_rad_s, "angular_velocity_rad_s");
  Unflat(ReadDoubles(f, "force_n", 3), p.force_n, "force_n");
  Unflat(ReadDoubles(f, "torque_n_m", 3), p.torque_n_m, "torque_n_m");
  Unflat(ReadDoubles(f, "external_force_n", 3), p.external_force_n, "external_force_n");
  Unflat(ReadDoubles(f, "external_torque_n_m", 3), p.external_torque_n_m, "external_torque_n_m");
  for (std::size_t i = 0; i < p.size(); ++i) p.id[i] = ids[i];
  const std::vector<double> cbuf = ReadDoubles(f, "clumps", 19);
  auto& cl = s.clumps();
  if (cbuf.size() != 19 * cl.size()) throw SetupError("checkpoint " + path + ": clump count differs");
  for (std::size_t k = 0; k < cl.size(); ++k) {
    const double* c = &cbuf[19 * k];
    cl[k].position_m = Vec3(c[0], c[1], c[2]);
    cl[k].velocity_m_s = Vec3(c[3], c[4], c[5]);
    cl[k].orientation = Quat(c[6], c[7], c[8], c[9]);
    cl[k].angular_momentum = Vec3(c[10], c[11], c[12]);
    cl[k].force_n = Vec3(c[13], c[14], c[15]);
    cl[k].torque_n_m = Vec3(c[16], c[17], c[18]);
  }
  NeighborList& nl = s.mutable_neighbor_list();
  const auto off = ReadInts(f, "nl_offset");
  const auto nb = ReadInts(f, "nl_neighbor");
  auto history = ReadHistory(f, "nl_history");
  CheckNeighborList(off, nb, history.size(), p.size(), path);
  nl.offset.assign(off.begin(), off.end());
  nl.neighbor.assign(nb.begin(), nb.end());
  nl.history = std::move(history);
  nl.position_at_build_m.assign(p.size(), Vec3::Zero());
  Unflat(ReadDoubles(f, "nl_position_at_build_m", 3), nl.position_at_build_m, "nl_position_at_build_m");
  nl.skin_m = ReadDoubleAttr(f, "nl_skin_m");
  if (nl.skin_m < 0) throw SimulationError("checkpoint " + path + ": nl_skin_m is negative");
  auto wh = ReadHistory(f, "wall_history");
  if (wh.size() != s.wall_history().size()) throw SetupError("checkpoint " + path + ": wall count differs");
  s.wall_history() = std::move(wh);
  const double step = ReadDoubleAttr(f, "step");  // a double since the first checkpoints: exact below 2^53
  if (step < 0 || step > 9007199254740992.0 || step != std::floor(step))
    throw SimulationError("checkpoint " + path + ": step " + std::to_string(step) + " is not a step count");
  s.RestoreTime(ReadDoubleAttr(f, "time_s"), static_cast<long>(step));
  s.RebuildFromCheckpoint();
}

}  // namespace demcal::dem
