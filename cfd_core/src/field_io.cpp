// HDF5 + XDMF gas fields: see field_io.hpp.
#include "demcal/cfd/field_io.hpp"

#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "demcal/dem/durable_file.hpp"
#include "h5_util.hpp"

namespace demcal::cfd {

namespace {
std::string group_name(int n) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "t%06d", n);
  return buf;
}
}  // namespace

FieldWriter::FieldWriter(std::string prefix, const dem::FileAttributes& root_attributes) : prefix_(std::move(prefix)) {
  h5::Handle file(H5Fcreate(h5_path().c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), H5Fclose);
  h5::Check(file, "create " + h5_path());
  dem::WriteRootAttributes(file, root_attributes);
}

void FieldWriter::Write(const FlowSolver& s) {
  const Grid& g = s.grid();
  h5::Handle file(H5Fopen(h5_path().c_str(), H5F_ACC_RDWR, H5P_DEFAULT), H5Fclose);
  h5::Check(file, "open " + h5_path());
  const std::string name = group_name(count());
  h5::Handle grp(H5Gcreate2(file, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose);
  h5::Check(grp, "create group " + name);
  // Cell layout i + nx (j + ny k) is already (nz, ny, nx) row-major.
  const std::vector<hsize_t> dims = {static_cast<hsize_t>(g.nz()), static_cast<hsize_t>(g.ny()),
                                     static_cast<hsize_t>(g.nx())};
  h5::WriteDoubles(grp, "fluid_fraction", s.fluid_fraction().data(), dims);
  std::vector<double> p = s.pressure();
  for (std::size_t c = 0; c < p.size(); ++c)
    if (!s.IsOpenCell(c)) p[c] = 0.0;
  h5::WriteDoubles(grp, "pressure_pa", p.data(), dims);
  h5::WriteDoubles(grp, "open_fraction", g.cell_open_fraction().data(), dims);
  const std::vector<Eigen::Vector3d> u = s.CellVelocity();
  std::vector<double> flat(3 * u.size());
  for (std::size_t c = 0; c < u.size(); ++c)
    for (int d = 0; d < 3; ++d) flat[3 * c + d] = u[c][d];
  h5::WriteDoubles(grp, "velocity_m_s", flat.data(), {dims[0], dims[1], dims[2], 3});
  const double t = s.time_s();
  h5::WriteDoubles(grp, "time_s", &t, {1});
  for (const auto& [name, units] : {std::pair<const char*, const char*>{"fluid_fraction", "1"},
                                    {"pressure_pa", "Pa"},
                                    {"open_fraction", "1"},
                                    {"velocity_m_s", "m/s"},
                                    {"time_s", "s"}})
    dem::WriteDatasetUnits(grp, name, units);
  times_.push_back(t);
  WriteXdmf(g);
}

void FieldWriter::WriteXdmf(const Grid& g) const {
  std::ostringstream f;
  f.precision(12);
  std::string h5name = h5_path();
  const auto slash = h5name.find_last_of('/');
  if (slash != std::string::npos) h5name = h5name.substr(slash + 1);
  const int nx = g.nx(), ny = g.ny(), nz = g.nz();
  f << "<?xml version=\"1.0\" ?>\n<Xdmf Version=\"3.0\">\n <Domain>\n"
    << "  <Grid Name=\"gas\" GridType=\"Collection\" CollectionType=\"Temporal\">\n";
  for (int n = 0; n < count(); ++n) {
    const std::string grp = group_name(n);
    f << "   <Grid Name=\"" << grp << "\" GridType=\"Uniform\">\n"
      << "    <Time Value=\"" << times_[n] << "\"/>\n"
      << "    <Topology TopologyType=\"3DCoRectMesh\" Dimensions=\"" << nz + 1 << " " << ny + 1 << " " << nx + 1
      << "\"/>\n"
      << "    <Geometry GeometryType=\"ORIGIN_DXDYDZ\">\n"
      << "     <DataItem Dimensions=\"3\" Format=\"XML\">" << g.origin().z() << " " << g.origin().y() << " "
      << g.origin().x() << "</DataItem>\n"
      << "     <DataItem Dimensions=\"3\" Format=\"XML\">" << g.dx() << " " << g.dx() << " " << g.dx()
      << "</DataItem>\n    </Geometry>\n";
    for (const char* s : {"fluid_fraction", "pressure_pa", "open_fraction"})
      f << "    <Attribute Name=\"" << s << "\" AttributeType=\"Scalar\" Center=\"Cell\">\n"
        << "     <DataItem Dimensions=\"" << nz << " " << ny << " " << nx
        << "\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5name << ":/" << grp << "/" << s
        << "</DataItem>\n    </Attribute>\n";
    f << "    <Attribute Name=\"velocity_m_s\" AttributeType=\"Vector\" Center=\"Cell\">\n"
      << "     <DataItem Dimensions=\"" << nz << " " << ny << " " << nx
      << " 3\" NumberType=\"Float\" Precision=\"8\" Format=\"HDF\">" << h5name << ":/" << grp
      << "/velocity_m_s</DataItem>\n    </Attribute>\n   </Grid>\n";
  }
  f << "  </Grid>\n </Domain>\n</Xdmf>\n";
  dem::WriteFileAtomically(xdmf_path(), f.str());  // temporary name, fsync, rename
}

}  // namespace demcal::cfd
