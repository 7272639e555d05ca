#include "demcal/calib/spouted_bed_geometry.hpp"

#include <toml++/toml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "demcal/calib/input_error.hpp"
#include "demcal/calib/toml_input.hpp"
#include "demcal/calib/text_file.hpp"

namespace demcal::calib {
namespace {

constexpr double kColumnExtensionAboveOutlet_m = 2.0;

using dem::kPi;
constexpr double kLenTol = 0.05e-3;   // m
constexpr double kAngleTol = 0.05;    // deg

std::size_t LineOf(const toml::node& n) { return n.source().begin.line; }

std::string Num(double v) { return FormatNumberForMessage(v); }

std::vector<double> ReadNumberArray(const toml::table& t, const std::string& key, const std::string& dotted,
                                    const std::string& path) {
  const toml::node* n = t.get(key);
  if (!n) throw InputError::Key(path, LineOf(t), dotted, "", "is required");
  const toml::array* a = n->as_array();
  if (!a) throw InputError::Key(path, LineOf(*n), dotted, "", "must be an array of numbers");
  std::vector<double> out;
  for (const toml::node& item : *a) {
    if (!item.is_number()) throw InputError::Key(path, LineOf(item), dotted, "[...]", "array items must be numbers");
    const double v = *item.value<double>();
    if (!std::isfinite(v)) throw InputError::Key(path, LineOf(item), dotted, "", "must be finite");
    out.push_back(v);
  }
  return out;
}

double ReadNumber(const toml::table& t, const std::string& key, const std::string& dotted, const std::string& path) {
  const toml::node* n = t.get(key);
  if (!n) throw InputError::Key(path, LineOf(t), dotted, "", "is required");
  if (!n->is_number()) throw InputError::Key(path, LineOf(*n), dotted, "", "must be a number");
  const double v = *n->value<double>();
  if (!std::isfinite(v)) throw InputError::Key(path, LineOf(*n), dotted, "", "must be finite");
  return v;
}

std::string ReadString(const toml::table& t, const std::string& key, const std::string& dotted,
                       const std::string& path, bool required) {
  const toml::node* n = t.get(key);
  if (!n) {
    if (required) throw InputError::Key(path, LineOf(t), dotted, "", "is required");
    return {};
  }
  if (!n->is_string()) throw InputError::Key(path, LineOf(*n), dotted, "", "must be a string");
  return *n->value<std::string>();
}

void CheckProvenance(const toml::table& t, const std::string& prefix, const std::string& path, std::string& status,
                     std::vector<std::string>& sources, std::string& why) {
  status = ReadString(t, "status", prefix + ".status", path, true);
  if (status != "published" && status != "reconstructed" && status != "assumed")
    throw InputError::Key(path, LineOf(*t.get("status")), prefix + ".status", "\"" + status + "\"",
                          "must be one of published, reconstructed, assumed");
  if (const toml::node* s = t.get("source")) {
    if (s->is_string()) {
      sources.push_back(*s->value<std::string>());
    } else if (const toml::array* a = s->as_array()) {
      for (const toml::node& i : *a) {
        if (!i.is_string()) throw InputError::Key(path, LineOf(i), prefix + ".source", "[...]", "items must be strings");
        sources.push_back(*i.value<std::string>());
      }
    } else {
      throw InputError::Key(path, LineOf(*s), prefix + ".source", "", "must be a sentence or array of sentences");
    }
  }
  why = ReadString(t, "why", prefix + ".why", path, false);
  if (status == "published" && sources.empty())
    throw InputError::Key(path, LineOf(t), prefix + ".source", "", "is required when status = \"published\"");
  if (status != "published" && why.empty())
    throw InputError::Key(path, LineOf(t), prefix + ".why", "", "is required when status = \"" + status + "\"");
}

double Interp(const std::vector<double>& z, const std::vector<double>& r, double x) {
  if (x <= z.front()) return r.front();
  if (x >= z.back()) return r.back();
  const auto it = std::upper_bound(z.begin(), z.end(), x);
  const std::size_t i = static_cast<std::size_t>(it - z.begin()) - 1;
  const double t = (x - z[i]) / (z[i + 1] - z[i]);
  return r[i] + t * (r[i + 1] - r[i]);
}

std::string ReadFile(const std::string& path) {
  std::optional<std::string> text = ReadWholeFile(path);
  if (!text) throw InputError::File(path, 0, "cannot open file");
  return *std::move(text);
}

}  // namespace

const GeometryDimension& SpoutedBedGeometry::Dimension(std::string_view key) const {
  const auto it = dimensions.find(std::string(key));
  if (it == dimensions.end())
    throw InputError::Key(source_path, 0, "dimensions." + std::string(key), "", "is required");
  return it->second;
}

double SpoutedBedGeometry::RadiusAt_m(double z) const { return Interp(z_m, r_m, z); }

double SpoutedBedGeometry::VolumeAboveScreen_m3(double h) const {
  if (h <= 0) return 0;
  const double z1 = bed_bottom_z_m + h;
  double v = 0, za = bed_bottom_z_m;
  // Integrate frustum by frustum between profile points.
  std::vector<double> knots{za};
  for (double z : z_m)
    if (z > za && z < z1) knots.push_back(z);
  knots.push_back(z1);
  for (std::size_t i = 0; i + 1 < knots.size(); ++i) {
    const double a = RadiusAt_m(knots[i]), b = RadiusAt_m(knots[i + 1]);
    v += kPi * (knots[i + 1] - knots[i]) * (a * a + a * b + b * b) / 3.0;
  }
  return v;
}

double SpoutedBedGeometry::HeightForVolume_m(double volume) const {
  if (volume <= 0) return 0;
  double lo = 0, hi = top_z_m - bed_bottom_z_m;
  if (VolumeAboveScreen_m3(hi) < volume) {
    // Above the outlet: extend the top radius.
    const double rt = r_m.back();
    return hi + (volume - VolumeAboveScreen_m3(hi)) / (kPi * rt * rt);
  }
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (VolumeAboveScreen_m3(mid) < volume ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

void SpoutedBedGeometry::BedProfile(std::vector<double>& z, std::vector<double>& r) const {
  z.clear();
  r.clear();
  for (std::size_t i = 0; i < z_m.size(); ++i) {
    if (z_m[i] < bed_bottom_z_m - 1e-12) continue;
    z.push_back(z_m[i]);
    r.push_back(r_m[i]);
  }
}

namespace {

// [profile]: the points (z increasing, r > 0) and their provenance; returns
// the table's line for later messages.
std::size_t ReadProfile(const toml::table& root, const std::string& path, SpoutedBedGeometry& g) {
  const toml::table* prof = root["profile"].as_table();
  if (!prof) throw InputError::Key(path, 0, "profile", "", "table [profile] is required");
  g.z_m = ReadNumberArray(*prof, "z_m", "profile.z_m", path);
  g.r_m = ReadNumberArray(*prof, "r_m", "profile.r_m", path);
  const std::size_t pline = LineOf(*prof);
  if (g.z_m.size() != g.r_m.size())
    throw InputError::Key(path, pline, "profile.r_m", "", "must have as many points as profile.z_m (" +
                                                              std::to_string(g.z_m.size()) + ")");
  if (g.z_m.size() < 3) throw InputError::Key(path, pline, "profile.z_m", "", "needs at least 3 points");
  for (std::size_t i = 0; i < g.z_m.size(); ++i) {
    if (i > 0 && !(g.z_m[i] > g.z_m[i - 1]))
      throw InputError::Key(path, pline, "profile.z_m", Num(g.z_m[i]),
                            "must increase strictly (point " + std::to_string(i) + ")");
    if (!(g.r_m[i] > 0))
      throw InputError::Key(path, pline, "profile.r_m", Num(g.r_m[i]), "must be > 0 (point " + std::to_string(i) + ")");
  }
  std::string st, why;
  std::vector<std::string> src;
  CheckProvenance(*prof, "profile", path, st, src, why);
  return pline;
}

// The levels on the profile (bed bottom and cone top at profile points, the
// pressure section within it), the radii and the cone angle derived from
// the profile, and the check that the cone is straight.
void DeriveFromProfile(const toml::table& root, const std::string& path, std::size_t pline, SpoutedBedGeometry& g) {
  auto is_knot = [&](double z) {
    for (double x : g.z_m)
      if (std::abs(x - z) < 1e-9) return true;
    return false;
  };
  if (!is_knot(g.bed_bottom_z_m) || g.bed_bottom_z_m <= g.z_m.front())
    throw InputError::Key(path, LineOf(*root.get("bed_bottom_z_m")), "bed_bottom_z_m", Num(g.bed_bottom_z_m),
                          "must be a profile point above the first one (the cone bottom)");
  if (!is_knot(g.cone_top_z_m) || !(g.cone_top_z_m > g.bed_bottom_z_m) || g.cone_top_z_m >= g.z_m.back())
    throw InputError::Key(path, LineOf(*root.get("cone_top_z_m")), "cone_top_z_m", Num(g.cone_top_z_m),
                          "must be a profile point between bed_bottom_z_m and the top");
  if (g.pressure_section_z_m < g.z_m.front() || g.pressure_section_z_m > g.z_m.back())
    throw InputError::Key(path, LineOf(*root.get("pressure_section_z_m")), "pressure_section_z_m",
                          Num(g.pressure_section_z_m), "must lie within the profile");
  g.inlet_z_m = g.z_m.front();
  g.top_z_m = g.z_m.back();
  g.cone_bottom_radius_m = g.RadiusAt_m(g.bed_bottom_z_m);
  g.column_radius_m = g.r_m.back();
  g.venturi_inlet_radius_m = g.r_m.front();
  g.venturi_throat_radius_m = g.r_m.front();
  for (std::size_t i = 0; i < g.z_m.size(); ++i)
    if (g.z_m[i] <= g.bed_bottom_z_m) g.venturi_throat_radius_m = std::min(g.venturi_throat_radius_m, g.r_m[i]);
  g.cone_half_angle_deg = std::atan((g.RadiusAt_m(g.cone_top_z_m) - g.cone_bottom_radius_m) /
                                    (g.cone_top_z_m - g.bed_bottom_z_m)) * 180.0 / kPi;
  // The cone must be straight: every profile segment in it has the same slope.
  for (std::size_t i = 0; i + 1 < g.z_m.size(); ++i) {
    if (g.z_m[i] < g.bed_bottom_z_m - 1e-12 || g.z_m[i + 1] > g.cone_top_z_m + 1e-12) continue;
    const double a = std::atan((g.r_m[i + 1] - g.r_m[i]) / (g.z_m[i + 1] - g.z_m[i])) * 180.0 / kPi;
    if (std::abs(a - g.cone_half_angle_deg) > kAngleTol)
      throw InputError::Key(path, pline, "profile.r_m", "", "the cone (bed_bottom_z_m to cone_top_z_m) must be straight");
  }
}

// [dimensions]: one table per dimension (value, unit, status, source|why, note).
void ReadDimensions(const toml::table& dims, const std::string& path, SpoutedBedGeometry& g) {
  for (auto&& [k, node] : dims) {
    const std::string key(k.str());
    const std::string prefix = "dimensions." + key;
    const toml::table* t = node.as_table();
    if (!t) throw InputError::Key(path, LineOf(node), prefix, "", "must be a table (value, unit, status, source|why)");
    GeometryDimension d;
    d.key = key;
    d.line = LineOf(*t);
    for (auto&& [fk, fn] : *t) {
      const std::string_view f = fk.str();
      if (f != "value" && f != "unit" && f != "status" && f != "source" && f != "why" && f != "note")
        throw InputError::Key(path, LineOf(fn), prefix + "." + std::string(f), "", "unknown key");
    }
    d.value = ReadNumber(*t, "value", prefix + ".value", path);
    d.unit = ReadString(*t, "unit", prefix + ".unit", path, true);
    d.note = ReadString(*t, "note", prefix + ".note", path, false);
    CheckProvenance(*t, prefix, path, d.status, d.sources, d.why);
    g.dimensions[key] = d;
  }
}

// Named dimensions that must agree with the profile, and the bed voidage.
void CheckDimensions(const toml::table& dims, const std::string& path, SpoutedBedGeometry& g) {
  struct Check {
    const char* key;
    double profile_value;
    double tol;
  };
  const std::vector<Check> checks = {
      {"venturi_inlet_diameter", 2 * g.venturi_inlet_radius_m, 2 * kLenTol},
      {"venturi_throat_diameter", 2 * g.venturi_throat_radius_m, 2 * kLenTol},
      {"venturi_length", g.bed_bottom_z_m - g.inlet_z_m, kLenTol},
      {"cone_bottom_diameter", 2 * g.cone_bottom_radius_m, 2 * kLenTol},
      {"cone_half_angle", g.cone_half_angle_deg, kAngleTol},
      {"cone_height", g.cone_top_z_m - g.bed_bottom_z_m, kLenTol},
      {"column_diameter", 2 * g.column_radius_m, 2 * kLenTol},
      {"column_height", g.top_z_m - g.cone_top_z_m, kLenTol},
  };
  for (const Check& c : checks) {
    const auto it = g.dimensions.find(c.key);
    if (it == g.dimensions.end())
      throw InputError::Key(path, LineOf(dims), std::string("dimensions.") + c.key, "", "is required");
    if (std::abs(it->second.value - c.profile_value) > c.tol)
      throw InputError::Key(path, it->second.line, std::string("dimensions.") + c.key + ".value",
                            Num(it->second.value),
                            "must agree with [profile], which gives " + Num(c.profile_value));
  }
  const auto ev = g.dimensions.find("bed_voidage");
  if (ev == g.dimensions.end())
    throw InputError::Key(path, LineOf(dims), "dimensions.bed_voidage", "", "is required");
  g.bed_voidage = ev->second.value;
  if (!(g.bed_voidage > 0.2 && g.bed_voidage < 0.7))
    throw InputError::Key(path, ev->second.line, "dimensions.bed_voidage.value", Num(g.bed_voidage),
                          "must be in (0.2, 0.7)");
}

}  // namespace

SpoutedBedGeometry ParseSpoutedBedGeometry(std::string_view text, const std::string& path) {
  const toml::table root = ParseTomlOrThrow(text, path);
  SpoutedBedGeometry g;
  g.source_path = path;
  const double schema = ReadNumber(root, "schema_version", "schema_version", path);
  if (schema != 1) throw InputError::Key(path, LineOf(*root.get("schema_version")), "schema_version", Num(schema), "must be 1");
  g.name = ReadString(root, "name", "name", path, true);
  g.provenance = ReadString(root, "provenance", "provenance", path, true);
  g.bed_bottom_z_m = ReadNumber(root, "bed_bottom_z_m", "bed_bottom_z_m", path);
  g.cone_top_z_m = ReadNumber(root, "cone_top_z_m", "cone_top_z_m", path);
  g.pressure_section_z_m = ReadNumber(root, "pressure_section_z_m", "pressure_section_z_m", path);
  const std::size_t pline = ReadProfile(root, path, g);
  DeriveFromProfile(root, path, pline, g);
  const toml::table* dims = root["dimensions"].as_table();
  if (!dims) throw InputError::Key(path, 0, "dimensions", "", "table [dimensions] is required");
  ReadDimensions(*dims, path, g);
  CheckDimensions(*dims, path, g);
  return g;
}

SpoutedBedGeometry LoadSpoutedBedGeometry(const std::string& path) {
  return ParseSpoutedBedGeometry(ReadFile(path), path);
}

std::string DefaultSpoutedBedGeometryPath() {
  if (const char* f = std::getenv("DEMCAL_SPOUTED_BED_GEOMETRY"); f && *f) return f;
  return (std::filesystem::path(DEMCAL_SOURCE_TREE) / "experiments_data" / "spouted_bed" / "geometry.toml").string();
}

std::unique_ptr<dem::RevolutionWall> MakeVesselWall(const SpoutedBedGeometry& g, int material) {
  std::vector<double> z, r;
  g.BedProfile(z, r);
  // The column continues above the gas outlet (its real height is not in
  // the paper's text; assumed): particles thrown out of the fountain above
  // the gas domain stay inside the column and fall back.
  // The last segment (the cylindrical column) is lengthened rather than a
  // segment added, so the wall keeps its facets (and fill checkpoints their
  // wall contact histories).
  if (r.size() >= 2 && std::abs(r.back() - r[r.size() - 2]) < 1e-12) z.back() += kColumnExtensionAboveOutlet_m;
  else {
    z.push_back(z.back() + kColumnExtensionAboveOutlet_m);
    r.push_back(r.back());
  }
  return std::make_unique<dem::RevolutionWall>(material, z, r, "spouted_bed_vessel");
}

std::unique_ptr<dem::PlaneWall> MakeRetentionScreen(const SpoutedBedGeometry& g, int material) {
  return std::make_unique<dem::PlaneWall>(material, dem::Vec3(0, 0, g.bed_bottom_z_m), dem::Vec3::UnitZ(),
                                          "retention_screen");
}

// ---------------------------------------------------------------- cone fit
double FrustumVolume_m3(double r0, double t, double h) {
  const double R = r0 + h * t;
  return kPi * h * (r0 * r0 + r0 * R + R * R) / 3.0;
}

double FrustumHeight_m(double r0, double t, double v) {
  if (v <= 0) return 0;
  double lo = 0, hi = 1e-3;
  while (FrustumVolume_m3(r0, t, hi) < v) hi *= 2;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (FrustumVolume_m3(r0, t, mid) < v ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

namespace {

// The cone fit's model and its Levenberg-Marquardt solve in the unknowns
// p = (ln r0, ln tan g), positive by construction; a third column of the
// Jacobian (ln (1 - eps)) gives the identifiability check.
class ConeFit {
 public:
  explicit ConeFit(const ConeFitInput& in) : in_(in), n_(in.height_m.size()), vb_(n_) {
    for (std::size_t i = 0; i < n_; ++i) vb_[i] = in.solid_volume_m3[i] / (1.0 - in.voidage);
  }

  void Predict(double lr0, double lt, double l1e, std::vector<double>& h) const {
    h.resize(n_);
    const double scale = std::exp(l1e) / (1.0 - in_.voidage);  // (1-eps')/(1-eps)
    for (std::size_t i = 0; i < n_; ++i) h[i] = FrustumHeight_m(std::exp(lr0), std::exp(lt), vb_[i] / scale);
  }

  double Ssr(double a, double b) {
    Predict(a, b, l1e0_, h_);
    double s = 0;
    for (std::size_t i = 0; i < n_; ++i) s += (in_.height_m[i] - h_[i]) * (in_.height_m[i] - h_[i]);
    return s;
  }

  // Central differences (step 1e-6 in the logs) in the first `cols` unknowns.
  Eigen::MatrixXd Jacobian(double a, double b, int cols) {
    Eigen::MatrixXd J(n_, cols);
    const double eps = 1e-6;
    const double p[3] = {a, b, l1e0_};
    for (int c = 0; c < cols; ++c) {
      double q[3] = {p[0], p[1], p[2]};
      q[c] += eps;
      Predict(q[0], q[1], q[2], hp_);
      double qm[3] = {p[0], p[1], p[2]};
      qm[c] -= eps;
      Predict(qm[0], qm[1], qm[2], h_);
      for (std::size_t i = 0; i < n_; ++i) J(i, c) = (hp_[i] - h_[i]) / (2 * eps);
    }
    return J;
  }

  // Levenberg-Marquardt from (p0, p1), at most 200 iterations; returns the
  // iterations done.
  int Solve(double& p0, double& p1) {
    double lambda = 1e-3, ssr = Ssr(p0, p1);
    int it = 0;
    for (; it < 200; ++it) {
      const Eigen::MatrixXd J = Jacobian(p0, p1, 2);
      Predict(p0, p1, l1e0_, h_);
      Eigen::VectorXd r(n_);
      for (std::size_t i = 0; i < n_; ++i) r(i) = in_.height_m[i] - h_[i];
      Eigen::Matrix2d A = J.transpose() * J;
      const Eigen::Vector2d g = J.transpose() * r;
      bool improved = false;
      for (int k = 0; k < 30 && !improved; ++k) {
        Eigen::Matrix2d Al = A;
        Al.diagonal() *= (1.0 + lambda);
        const Eigen::Vector2d d = Al.ldlt().solve(g);
        const double s = Ssr(p0 + d(0), p1 + d(1));
        if (s < ssr) {
          p0 += d(0);
          p1 += d(1);
          const double rel = (ssr - s) / std::max(ssr, 1e-30);
          ssr = s;
          lambda = std::max(lambda * 0.3, 1e-12);
          improved = true;
          if (rel < 1e-14 || d.norm() < 1e-13) it = 1000;
        } else {
          lambda *= 10;
        }
      }
      if (!improved) break;
    }
    return std::min(it, 200);
  }

  // Residuals in height and in volume at the fit; returns their sum of squares in height.
  double Residuals(double p0, double p1, ConeFitResult& res) const {
    Predict(p0, p1, l1e0_, res.height_pred_m);
    res.height_residual_m.resize(n_);
    res.volume_residual_rel.resize(n_);
    double s2 = 0;
    for (std::size_t i = 0; i < n_; ++i) {
      res.height_residual_m[i] = in_.height_m[i] - res.height_pred_m[i];
      res.volume_residual_rel[i] = (vb_[i] - FrustumVolume_m3(res.r0_m, res.tan_gamma, in_.height_m[i])) / vb_[i];
      s2 += res.height_residual_m[i] * res.height_residual_m[i];
    }
    return s2;
  }

  // Standard deviations of r0 and gamma (from the stated height sigma, and
  // from the residuals when there are degrees of freedom), the conditioning
  // of the 2- and 3-unknown Jacobians.
  void Uncertainty(double p0, double p1, double s2, ConeFitResult& res) {
    const Eigen::MatrixXd J2 = Jacobian(p0, p1, 2);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd2(J2);
    res.condition_2 = svd2.singularValues()(0) / svd2.singularValues()(1);
    const Eigen::Matrix2d cov_unit = (J2.transpose() * J2).inverse();  // per unit height variance, in log params
    auto fill_sd = [&](double var_h, double& sd_r0, double& sd_g) {
      const Eigen::Matrix2d c = cov_unit * var_h;
      sd_r0 = res.r0_m * std::sqrt(c(0, 0));
      // d gamma / d ln t = t / (1 + t^2)
      sd_g = res.tan_gamma / (1 + res.tan_gamma * res.tan_gamma) * std::sqrt(c(1, 1)) * 180.0 / kPi;
      res.corr_r0_gamma = c(0, 1) / std::sqrt(c(0, 0) * c(1, 1));
    };
    fill_sd(in_.height_sigma_m * in_.height_sigma_m, res.sd_r0_m, res.sd_gamma_deg);
    if (res.dof > 0) fill_sd(s2 / res.dof, res.sd_r0_resid_m, res.sd_gamma_resid_deg);
    const Eigen::MatrixXd J3 = Jacobian(p0, p1, 3);
    Eigen::JacobiSVD<Eigen::MatrixXd> svd3(J3);
    for (int i = 0; i < svd3.singularValues().size(); ++i) res.singular_values_3.push_back(svd3.singularValues()(i));
  }

 private:
  const ConeFitInput& in_;
  const std::size_t n_;
  std::vector<double> vb_;  // bulk volume of each load
  const double l1e0_ = std::log(1.0 - in_.voidage);
  std::vector<double> h_, hp_;
};

}  // namespace

ConeFitResult FitConeToLoads(const ConeFitInput& in) {
  const std::size_t n = in.height_m.size();
  if (n < 2 || in.solid_volume_m3.size() != n)
    throw std::invalid_argument("FitConeToLoads: needs >= 2 (volume, height) pairs of equal count");
  if (!(in.voidage > 0 && in.voidage < 1)) throw std::invalid_argument("FitConeToLoads: voidage must be in (0, 1)");
  ConeFit fit(in);
  // Start: a 30 deg cone whose mean radius fits the largest load.
  double p0 = std::log(0.02), p1 = std::log(std::tan(30.0 * kPi / 180.0));
  ConeFitResult res;
  res.iterations = fit.Solve(p0, p1);
  res.r0_m = std::exp(p0);
  res.tan_gamma = std::exp(p1);
  res.gamma_deg = std::atan(res.tan_gamma) * 180.0 / kPi;
  res.voidage = in.voidage;
  const double s2 = fit.Residuals(p0, p1, res);
  res.rms_residual_m = std::sqrt(s2 / n);
  res.dof = static_cast<int>(n) - 2;
  fit.Uncertainty(p0, p1, s2, res);
  return res;
}

}  // namespace demcal::calib
