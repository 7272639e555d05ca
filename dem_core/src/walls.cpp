#include "demcal/dem/walls.hpp"

#include <algorithm>
#include <sstream>

namespace demcal::dem {

PlaneWall::PlaneWall(int material, const Vec3& point_m, const Vec3& normal, std::string name)
    : Wall(material, std::move(name)), p0_(point_m), n0_(normal.normalized()), p_(point_m), n_(n0_) {
  if (!(normal.norm() > 0)) throw SetupError("plane wall '" + this->name() + "': normal is zero");
}

void PlaneWall::SetExtent(const Vec3& u_axis, double half_u, double half_v) {
  Vec3 u = u_axis - u_axis.dot(n0_) * n0_;
  if (!(u.norm() > 0) || !(half_u > 0) || !(half_v > 0))
    throw SetupError("plane wall '" + name() + "': extent needs an in-plane axis and positive half lengths");
  u0_ = u.normalized();
  half_u_ = half_u;
  half_v_ = half_v;
  Update(0.0);
}

void PlaneWall::SetTilt(const Vec3& pivot_m, const Vec3& axis, double rate_rad_s, double start_time_s) {
  pivot_ = pivot_m;
  axis_ = axis.normalized();
  rate_rad_s_ = rate_rad_s;
  start_time_s_ = start_time_s;
  Update(time_s_);
}

void PlaneWall::Update(double time_s) {
  time_s_ = time_s;
  angle_rad_ = rate_rad_s_ * std::max(0.0, time_s - start_time_s_);
  const Eigen::AngleAxisd rot(angle_rad_, axis_);
  n_ = rot * n0_;
  p_ = pivot_ + rot * (p0_ - pivot_);
  if (half_u_ > 0) {
    u_ = rot * u0_;
    v_ = n_.cross(u_);
  }
}

int PlaneWall::Contacts(const Vec3& x, double radius_m, WallContact* out) const {
  const double d = (x - p_).dot(n_);
  if (d >= radius_m || d < -radius_m) return 0;  // beyond, or fully behind the plane
  const Vec3 c = x - d * n_;
  if (half_u_ > 0) {
    const Vec3 rel = c - p_;
    if (std::abs(rel.dot(u_)) > half_u_ || std::abs(rel.dot(v_)) > half_v_) return 0;
  }
  WallContact& w = out[0];
  w.n = -n_;
  w.overlap_m = radius_m - d;
  w.point_m = c;
  w.wall_velocity_m_s = AngularVelocity_rad_s().cross(c - pivot_);
  w.facet = 0;
  return 1;
}

RevolutionWall::RevolutionWall(int material, std::vector<double> z_m, std::vector<double> r_m, std::string name)
    : Wall(material, std::move(name)), z_(std::move(z_m)), r_(std::move(r_m)) {
  if (z_.size() < 2 || z_.size() != r_.size())
    throw SetupError("wall '" + this->name() + "': profile needs >= 2 (z, r) points of equal count");
  for (std::size_t i = 0; i < z_.size(); ++i) {
    if (!(r_[i] > 0)) {
      std::ostringstream os;
      os << "wall '" << this->name() << "': profile point " << i << " r_m = " << r_[i] << ": must be > 0";
      throw SetupError(os.str());
    }
    if (i > 0 && !(z_[i] > z_[i - 1])) {
      std::ostringstream os;
      os << "wall '" << this->name() << "': profile point " << i << " z_m = " << z_[i]
         << ": must be greater than the previous z";
      throw SetupError(os.str());
    }
  }
  for (std::size_t i = 0; i + 1 < z_.size(); ++i)
    min_cos_ = std::min(min_cos_, (z_[i + 1] - z_[i]) / std::hypot(z_[i + 1] - z_[i], r_[i + 1] - r_[i]));
}

double RevolutionWall::RadiusAt_m(double z) const {
  if (z <= z_.front()) return r_.front();
  if (z >= z_.back()) return r_.back();
  const auto it = std::upper_bound(z_.begin(), z_.end(), z);
  const std::size_t i = static_cast<std::size_t>(it - z_.begin()) - 1;
  const double t = (z - z_[i]) / (z_[i + 1] - z_[i]);
  return r_[i] + t * (r_[i + 1] - r_[i]);
}

int RevolutionWall::Contacts(const Vec3& x, double radius_m, WallContact* out) const {
  const double z = x.z();
  if (z + radius_m < z_.front() || z - radius_m > z_.back()) return 0;
  const double rho = std::sqrt(x.x() * x.x() + x.y() * x.y());
  // Quick reject: any wall point within one radius of the centre lies at a
  // height in [z - R, z + R], where the vessel is at least r_min wide (the
  // smallest of the radii at both ends and at the profile points between);
  // its distance is then at least (r_min - rho) x the smallest cosine of a
  // segment's inclination from the vertical.
  // Only segments whose z range meets [z - R, z + R] can come within R of
  // the centre (any other point is more than R away in z alone).
  const auto first_above = std::upper_bound(z_.begin(), z_.end(), z - radius_m);
  {
    double r_min = std::min(RadiusAt_m(z - radius_m), RadiusAt_m(z + radius_m));
    for (auto it = first_above; it != z_.end() && *it < z + radius_m; ++it) r_min = std::min(r_min, r_[it - z_.begin()]);
    if ((r_min - rho) * min_cos_ > radius_m) return 0;
  }
  const Vec3 e_rho = rho > 1e-14 ? Vec3(x.x() / rho, x.y() / rho, 0.0) : Vec3::UnitX();
  // Segment s spans [z_s, z_{s+1}]: from the one ending at or above z - R
  // to the last one starting at or below z + R.
  const int s_first = std::max(0, static_cast<int>(first_above - z_.begin()) - 1);
  const int s_last = std::min(NumFacets(),
                              static_cast<int>(std::upper_bound(z_.begin(), z_.end(), z + radius_m) - z_.begin()));
  struct Cand {
    double d, dr, dz, t;
    int seg;
  };
  Cand interior[kMaxWallContacts];
  int n_int = 0;
  Cand vertex_best{1e300, 0, 0, 0, -1};
  for (int s = s_first; s < s_last; ++s) {
    const double z0 = z_[s], r0 = r_[s], z1 = z_[s + 1], r1 = r_[s + 1];
    const double sz = z1 - z0, sr = r1 - r0;
    const double len2 = sz * sz + sr * sr;
    double t = ((rho - r0) * sr + (z - z0) * sz) / len2;
    // Inside test: the sphere centre must be on the inner side of this segment.
    const double cross = sz * (r0 - rho) + sr * (z - z0);  // > 0 inside (towards the axis)
    const double side = cross / std::sqrt(len2);
    if (side < -radius_m) continue;  // beyond the wall: not contained
    const bool clamped = t < 0.0 || t > 1.0;
    t = std::clamp(t, 0.0, 1.0);
    const double pr = r0 + t * sr, pz = z0 + t * sz;
    const double dr = pr - rho, dz = pz - z;
    const double d = std::sqrt(dr * dr + dz * dz);
    if (clamped) {
      if (d < radius_m && d < vertex_best.d) vertex_best = {d, dr, dz, t, s};
      continue;
    }
    // Signed distance from centre to the wall (negative when the centre is outside).
    const double dist = side;
    if (dist < radius_m && n_int < kMaxWallContacts) interior[n_int++] = {dist, dr, dz, t, s};
  }
  int n_out = 0;
  auto emit = [&](const Cand& c, double overlap, Vec3 normal) {
    WallContact& w = out[n_out++];
    w.n = normal;
    w.overlap_m = overlap;
    w.point_m = x + (radius_m - overlap) * normal;
    w.wall_velocity_m_s = Vec3::Zero();
    w.facet = c.seg;
  };
  for (int k = 0; k < n_int; ++k) {
    const Cand& c = interior[k];
    const int s = c.seg;
    // Outward normal of segment s in the (rho, z) half plane.
    const double sz = z_[s + 1] - z_[s], sr = r_[s + 1] - r_[s];
    const double len = std::hypot(sz, sr);
    const Vec3 normal = (sz / len) * e_rho + (-sr / len) * Vec3::UnitZ();
    emit(c, radius_m - c.d, normal);
  }
  if (n_int == 0 && vertex_best.seg >= 0 && vertex_best.d > 1e-14) {
    const Vec3 normal = (vertex_best.dr * e_rho + vertex_best.dz * Vec3::UnitZ()) / vertex_best.d;
    emit(vertex_best, radius_m - vertex_best.d, normal);
  }
  return n_out;
}

std::unique_ptr<RevolutionWall> MakeCylinderWall(int material, double radius_m, double z_min_m, double z_max_m) {
  return std::make_unique<RevolutionWall>(material, std::vector<double>{z_min_m, z_max_m},
                                          std::vector<double>{radius_m, radius_m}, "cylinder");
}

std::unique_ptr<RevolutionWall> MakeConeWall(int material, double z_bottom_m, double r_bottom_m, double z_top_m,
                                             double r_top_m) {
  return std::make_unique<RevolutionWall>(material, std::vector<double>{z_bottom_m, z_top_m},
                                          std::vector<double>{r_bottom_m, r_top_m}, "cone");
}

LaunchRampWall::LaunchRampWall(int material, double ramp_angle_deg, double groove_half_angle_deg, std::string name)
    : Wall(material, std::move(name)), theta_(ramp_angle_deg * kPi / 180.0), psi_(groove_half_angle_deg * kPi / 180.0) {
  if (!(ramp_angle_deg > 0 && ramp_angle_deg < 90)) {
    std::ostringstream os;
    os << "launch ramp: ramp_angle_deg = " << ramp_angle_deg << ": must be in (0, 90)";
    throw SetupError(os.str());
  }
  if (!(groove_half_angle_deg > 0 && groove_half_angle_deg <= 90)) {
    std::ostringstream os;
    os << "launch ramp: groove_half_angle_deg = " << groove_half_angle_deg << ": must be in (0, 90]";
    throw SetupError(os.str());
  }
}

int LaunchRampWall::Contacts(const Vec3& x, double radius_m, WallContact* out) const {
  // Two parts: incline (x < 0 side), surface normal s1 = (sin th, 0, cos th),
  // travel direction t1 = (cos th, 0, -sin th); plate (x >= 0), s2 = e_z.
  // Both pass through the joint line (origin, along y). Each part is one face
  // (flat) or two faces (V-groove) whose normals are s cos b +- e_y sin b,
  // b = pi/2 - psi, meeting at the groove bottom line through the joint.
  const double st = std::sin(theta_), ct = std::cos(theta_);
  const Vec3 s_part[2] = {Vec3(st, 0, ct), Vec3::UnitZ()};
  const Vec3 t_part[2] = {Vec3(ct, 0, -st), Vec3::UnitX()};
  const bool groove = psi_ < 0.5 * kPi - 1e-12;
  const double b = 0.5 * kPi - psi_;
  int n_out = 0;
  for (int part = 0; part < 2; ++part) {
    const double along = x.dot(t_part[part]);
    // Incline covers along <= 0 (up-slope of the joint), plate along >= 0.
    if ((part == 0 && along > 0.0) || (part == 1 && along < 0.0)) continue;
    const int n_faces = groove ? 2 : 1;
    for (int f = 0; f < n_faces; ++f) {
      const Vec3 nf = groove ? Vec3(std::cos(b) * s_part[part] + (f == 0 ? 1.0 : -1.0) * std::sin(b) * Vec3::UnitY())
                             : s_part[part];
      const double d = x.dot(nf);  // faces pass through the origin
      if (d >= radius_m || d < -radius_m) continue;
      WallContact& w = out[n_out++];
      w.n = -nf;
      w.overlap_m = radius_m - d;
      w.point_m = x - d * nf;
      w.wall_velocity_m_s = Vec3::Zero();
      w.facet = part * 2 + f;
    }
  }
  return n_out;
}

Vec3 LaunchRampWall::RestingPositionOnIncline(double centre_height_m, double radius_m) const {
  // Distance of the centre from the groove bottom line along s: r / cos(b) for a groove, r for flat.
  const bool groove = psi_ < 0.5 * kPi - 1e-12;
  const double lift = groove ? radius_m / std::cos(0.5 * kPi - psi_) : radius_m;
  const double st = std::sin(theta_), ct = std::cos(theta_);
  // Centre = a t1 + lift s1, with height z = -a st + lift ct = h  =>  a = (lift ct - h)/st (<0 up-slope).
  const double a = (lift * ct - centre_height_m) / st;
  return a * Vec3(ct, 0, -st) + lift * Vec3(st, 0, ct);
}

}  // namespace demcal::dem
