#include "demcal/calib/export_liggghts.hpp"
#include "demcal/dem/durable_file.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "demcal/calib/dem_setup.hpp"
#include "demcal/calib/input_error.hpp"
#include "demcal/calib/number_format.hpp"
#include "demcal/calib/spouted_bed_run.hpp"
#include "demcal/calib/virtual_tests.hpp"

namespace demcal::calib {
namespace {

namespace fs = std::filesystem;
using dem::kPi;
using dem::Vec3;

constexpr double kDegToRad = kPi / 180.0;
// Steps per undamped contact of the virtual tests' default time step
// (virtual_tests.cpp: free fall 50, launch ramp 20).
constexpr double kFreeFallStepsPerContact = 50.0;
constexpr double kLaunchRampStepsPerContact = 20.0;
// Launch ramp: the virtual test's rest criterion (VirtualTestOptions).
constexpr double kRestSpeed_m_s = 1e-3;
constexpr double kMaxRollTimeFactor = 4.0;
// Model C dashpot ratio eta_r (dem::ContactLawConfig::epsd_damping_ratio, Ai et al. 2011).
constexpr double kEpsdDampingRatio = 0.3;
// Neighbour skin (m), as in the shared LIGGGHTS benchmark.
constexpr double kSkin_m = 0.6e-3;
// Vessel STL: facets per ring (chord error r (1 - cos(pi/N)) = 3e-5 m at the column).
constexpr int kVesselSegments = 128;

std::string Num(double v) { return FormatFull17(v); }
std::string Short(double v) { return FormatShort6(v); }

void WriteText(const fs::path& path, const std::string& text) {
  try {
    dem::WriteFileAtomically(path.string(), text);  // temporary name, fsync, rename
  } catch (const std::runtime_error& e) {
    throw InputError::File(path.string(), 0, std::string("cannot write this file: ") + e.what());
  }
}

double SphereMass_kg(double d, double rho) { return rho * kPi / 6.0 * d * d * d; }

// The bench particle (dataset sidecar overrides the set), as virtual_tests.cpp.
struct BenchParticle {
  double diameter_m, density_kg_m3;
};
BenchParticle ParticleOf(const ParameterSet& set, const DatasetConditions& c) {
  return {c.particle_diameter_m > 0 ? c.particle_diameter_m : set.particle.diameter_m,
          c.particle_density_kg_m3 > 0 ? c.particle_density_kg_m3 : set.particle.density_kg_m3};
}

double GrooveHalfAngle_deg(const DatasetConditions& c) {
  return (c.v_groove_half_angle_deg > 0 && c.v_groove_half_angle_deg < 90) ? c.v_groove_half_angle_deg : 90.0;
}

// The virtual tests' default time step: undamped (e = 1) contact time of the
// sphere on the pair's plate over the steps per contact (virtual_tests.cpp TimeStep).
double BenchTimeStep_s(const ParameterSet& set, Pair pair, const BenchParticle& p, double steps,
                       double impact_speed_m_s) {
  ParameterSet undamped = set;
  undamped.pp.restitution = 1.0;
  undamped.pw.restitution = 1.0;
  return SphereOnPlateCollisionTime_s(undamped, pair, p.diameter_m, p.density_kg_m3,
                                      std::max(impact_speed_m_s, 0.1)) /
         steps;
}

// ---- deck pieces ----

// Type 1 = particle material, type 2 = wall material. (1,1) = pp, (1,2) = (2,1) = pw;
// (2,2) never touches (wall-wall) and takes the pw values.
std::string PropertyMatrix(const char* name, double pp, double pw) {
  return "fix " + std::string(name) + " all property/global " + name + " peratomtypepair 2 " + Num(pp) + " " +
         Num(pw) + " " + Num(pw) + " " + Num(pw) + "\n";
}

std::string RollingStyle(const ParameterSet& set) { return set.contact.rolling_model == "C" ? "epsd" : "cdt"; }

bool IsHertz(const ParameterSet& set) { return set.contact.normal_model == "hertz_tsuji"; }

std::string ModelLine(const ParameterSet& set) {
  return std::string("model ") + (IsHertz(set) ? "hertz" : "hooke/stiffness") + " tangential history rolling_friction " +
         RollingStyle(set);
}
// Settings after the model (pair_style and every wall/gran): linear with
// absolute damping (no tensile clipping, as demcal's linear law); Hertz with
// the tensile force clipped to zero, as demcal's Hertz-Tsuji law.
std::string ModelSettings(const ParameterSet& set) { return IsHertz(set) ? "limitForce on" : "absolute_damping on"; }

// Per-type property (youngsModulus, poissonsRatio): type 1 particle, type 2 wall.
std::string PropertyVector(const char* name, double t1, double t2) {
  return "fix " + std::string(name) + " all property/global " + name + " peratomtype " + Num(t1) + " " + Num(t2) + "\n";
}

// rolling_from_variables: coefficientRollingFriction reads ${mu_r_pp} and
// ${mu_r_pw}, set per data row by the launch-ramp deck (fitted decks).
std::string MaterialBlock(const ParameterSet& set, const LiggghtsPairCoefficients& pp,
                          const LiggghtsPairCoefficients& pw, bool rolling_from_variables = false) {
  std::ostringstream o;
  const std::string rolling_line =
      rolling_from_variables
          ? "fix coefficientRollingFriction all property/global coefficientRollingFriction peratomtypepair 2 "
            "${mu_r_pp} ${mu_r_pw} ${mu_r_pw} ${mu_r_pw}\n"
          : PropertyMatrix("coefficientRollingFriction", pp.rolling_friction, pw.rolling_friction);
  // The lines after the coefficients, the same for every normal model.
  auto pair_lines = [&]() {
    o << rolling_line;
    if (set.contact.rolling_model == "C")
      o << PropertyMatrix("coefficientRollingViscousDamping", kEpsdDampingRatio, kEpsdDampingRatio);
    o << "pair_style gran " << ModelLine(set) << " " << ModelSettings(set) << "\n"
      << "pair_coeff * *\n";
    return o.str();
  };
  if (IsHertz(set)) {
    o << "# Contact model (docs/export.md): demcal Hertz with Tsuji damping + Cundall-Strack + rolling model "
      << set.contact.rolling_model << ".\n"
      << "# LIGGGHTS hertz damps with 2 sqrt(5/6) |beta(e_L)| sqrt(S_n m*), S_n = 2 Y* sqrt(R* delta) (normal_model_hertz.h),\n"
      << "# demcal with alpha(e) sqrt(m* k_H) delta^1/4, k_H = 4/3 Y* sqrt(R*) (Tsuji et al. 1992 Eq. 12): the same law\n"
      << "# when |beta(e_L)| = alpha(e) / sqrt(5). coefficientRestitution below is that e_L, not the set's e:\n"
      << "# pp e = " << Short(pp.restitution) << " (alpha " << Short(pp.tsuji_alpha) << ") -> e_L = "
      << Short(pp.liggghts_restitution) << "; pw e = " << Short(pw.restitution) << " (alpha " << Short(pw.tsuji_alpha)
      << ") -> e_L = " << Short(pw.liggghts_restitution) << ".\n";
    o << PropertyVector("youngsModulus", pp.young_modulus_pa, pw.young_modulus_pa)
      << PropertyVector("poissonsRatio", pp.poisson_ratio, pw.poisson_ratio)
      << PropertyMatrix("coefficientRestitution", pp.liggghts_restitution, pw.liggghts_restitution)
      << PropertyMatrix("coefficientFriction", pp.static_friction, pw.static_friction);
    return pair_lines();
  }
  o << "# Contact model (docs/export.md): demcal linear spring-dashpot + Cundall-Strack + rolling model "
    << set.contact.rolling_model << ".\n"
    << "# k_n, k_t (N/m) and the absolute dampings gamma_n = gamma_t = 2 beta sqrt(m_c k_n) (kg/s),\n"
    << "# beta = -ln e / sqrt(pi^2 + ln^2 e) (reference paper Eqs. 24-27), reproduce demcal's\n"
    << "# restitution exactly for the contact mass m_c: pp " << Short(pp.contact_mass_kg) << " kg (e = "
    << Short(pp.restitution) << "), pw " << Short(pw.contact_mass_kg) << " kg (e = " << Short(pw.restitution)
    << ").\n";
  o << PropertyMatrix("kn", pp.kn_n_m, pw.kn_n_m) << PropertyMatrix("kt", pp.kt_n_m, pw.kt_n_m)
    << PropertyMatrix("gamman_abs", pp.gamman_abs_kg_s, pw.gamman_abs_kg_s)
    << PropertyMatrix("gammat_abs", pp.gammat_abs_kg_s, pw.gammat_abs_kg_s)
    << PropertyMatrix("coefficientFriction", pp.static_friction, pw.static_friction);
  return pair_lines();
}

std::string Header(const ParameterSet& set, const std::string& what, const std::vector<std::string>& notes) {
  std::ostringstream o;
  o << "# " << what << "\n"
    << "# Written by `demcal export liggghts` from the parameter set '" << set.name << "'"
    << (set.source_path.empty() ? "" : " (" + set.source_path + ")") << ".\n"
    << "# Provenance of the set: " << set.provenance << "\n"
    << "# LIGGGHTS-PUBLIC 3.8.0. Units SI. Conventions: docs/export.md of demcal.\n";
  for (const auto& n : notes) o << "# - " << n << "\n";
  return o.str();
}

std::string CommonPreamble(bool processors_line) {
  std::ostringstream o;
  o << "atom_style granular\n"
    << "atom_modify map array\n"
    << "boundary f f f\n"
    << "newton off\n"
    << "communicate single vel yes\n"
    << "units si\n";
  if (processors_line) o << "processors * * 1\n";
  return o.str();
}

// The lines every bench-row deck shares after its domain region: the box
// with the particle and wall types, the neighbour list, the model, the step
// (set per row as ${dt_s}) and gravity.
std::string BenchRowModel(const ParameterSet& set, const LiggghtsPairCoefficients& pp,
                          const LiggghtsPairCoefficients& pw, double g, bool rolling_from_variables = false) {
  std::ostringstream o;
  o << "create_box 2 domain\n"
    << "neighbor " << Num(kSkin_m) << " bin\n"
    << "neigh_modify delay 0\n"
    << MaterialBlock(set, pp, pw, rolling_from_variables)
    << "timestep ${dt_s}\n"
    << "fix gravi all gravity " << Num(g) << " vector 0.0 0.0 -1.0\n";
  return o.str();
}

// ---- STL ----

struct Tri {
  Vec3 a, b, c;
};

std::string AsciiStl(const std::string& name, const std::vector<Tri>& tris) {
  std::ostringstream o;
  o.precision(17);
  o << "solid " << name << "\n";
  for (const Tri& t : tris) {
    Vec3 n = (t.b - t.a).cross(t.c - t.a);
    const double len = n.norm();
    if (len > 0) n /= len;
    o << "  facet normal " << n.x() << " " << n.y() << " " << n.z() << "\n    outer loop\n";
    for (const Vec3* v : {&t.a, &t.b, &t.c}) o << "      vertex " << v->x() << " " << v->y() << " " << v->z() << "\n";
    o << "    endloop\n  endfacet\n";
  }
  o << "endsolid " << name << "\n";
  return o.str();
}

// A planar strip {o + s u + c w : s in [s0, s1], c in [c0, c1]} cut into
// pieces no longer than max_piece along u (LIGGGHTS bins mesh elements; long
// slivers are avoided).
void AddStrip(std::vector<Tri>& tris, const Vec3& o, const Vec3& u, const Vec3& w, double s0, double s1, double c0,
              double c1, double max_piece) {
  const int n = std::max(1, static_cast<int>(std::ceil((s1 - s0) / max_piece)));
  for (int k = 0; k < n; ++k) {
    const double a = s0 + (s1 - s0) * k / n, b = s0 + (s1 - s0) * (k + 1) / n;
    const Vec3 p00 = o + a * u + c0 * w, p10 = o + b * u + c0 * w, p11 = o + b * u + c1 * w, p01 = o + a * u + c1 * w;
    tris.push_back({p00, p10, p11});
    tris.push_back({p00, p11, p01});
  }
}

// The launch ramp of dem::LaunchRampWall as triangles: incline (along t1 <= 0)
// and plate (x >= 0), each flat or a V-groove of half angle psi whose flanks
// have the normals s cos b +- e_y sin b, b = pi/2 - psi, through the joint line.
std::vector<Tri> LaunchRampTriangles(double ramp_angle_deg, double psi_deg, double incline_length_m,
                                     double plate_length_m, double flank_width_m) {
  const double th = ramp_angle_deg * kDegToRad, st = std::sin(th), ct = std::cos(th);
  const Vec3 s_part[2] = {Vec3(st, 0, ct), Vec3::UnitZ()};
  const Vec3 t_part[2] = {Vec3(ct, 0, -st), Vec3::UnitX()};
  const double range[2][2] = {{-incline_length_m, 0.0}, {0.0, plate_length_m}};
  const bool groove = psi_deg < 90.0 - 1e-9;
  const double b = 0.5 * kPi - psi_deg * kDegToRad;
  const double piece = std::max(4.0 * flank_width_m, 0.01);
  std::vector<Tri> tris;
  for (int part = 0; part < 2; ++part) {
    const Vec3& s = s_part[part];
    const Vec3& t = t_part[part];
    if (!groove) {
      AddStrip(tris, Vec3::Zero(), t, Vec3::UnitY(), range[part][0], range[part][1], -flank_width_m, flank_width_m,
               piece);
      continue;
    }
    for (int f = 0; f < 2; ++f) {
      const double sign = f == 0 ? 1.0 : -1.0;
      // Up-flank direction in the face: w = sin b s - sign cos b e_y (the
      // face with normal component +e_y lies at y < 0).
      const Vec3 w = std::sin(b) * s - sign * std::cos(b) * Vec3::UnitY();
      AddStrip(tris, Vec3::Zero(), t, w, range[part][0], range[part][1], 0.0, flank_width_m, piece);
    }
  }
  return tris;
}

// ---- bench decks ----

struct BenchDeckCommon {
  BenchParticle particle;
  LiggghtsPairCoefficients pp, pw;
};

BenchDeckCommon BenchCoefficients(const ParameterSet& set, const Dataset& d, double psi_deg) {
  BenchDeckCommon c;
  c.particle = ParticleOf(set, d.conditions);
  const double m = SphereMass_kg(c.particle.diameter_m, c.particle.density_kg_m3);
  // Sphere on a plate: the contact mass is the sphere's mass (wall: infinite mass).
  c.pp = LiggghtsPair(set, Pair::kPp, c.particle.diameter_m, c.particle.density_kg_m3, m, psi_deg);
  c.pw = LiggghtsPair(set, Pair::kPw, c.particle.diameter_m, c.particle.density_kg_m3, m, psi_deg);
  return c;
}

std::vector<std::string> CommonNotes(const ParameterSet& set, const BenchDeckCommon& c) {
  std::vector<std::string> n;
  if (IsHertz(set)) {
    n.push_back("Hertz-Tsuji -> model hertz with limitForce on (tensile force clipped, as demcal): youngsModulus " +
                Short(set.contact.young_modulus_pa) + " Pa and poissonsRatio " + Short(set.contact.poisson_ratio) +
                " for both types (Y* = 1/((1-nu_i^2)/Y_i + (1-nu_j^2)/Y_j), R* = r, m* = m at a wall in both codes); "
                "coefficientRestitution = e_L with |beta(e_L)| = alpha(e)/sqrt(5): pp e " + Short(c.pp.restitution) +
                " -> " + Short(c.pp.liggghts_restitution) + ", pw e " + Short(c.pw.restitution) + " -> " +
                Short(c.pw.liggghts_restitution) + " (the same damping law; typing the set's e into LIGGGHTS would "
                "give another rebound)");
    n.push_back("no air drag or buoyancy: LIGGGHTS has none; this deck reproduces `demcal virtual` without --air");
    n.push_back("the pp plate is a wall of atom type 1 (the particle material), the pw plate a wall of type 2 (" +
                set.wall_material + "), as in demcal's virtual tests");
    return n;
  }
  n.push_back("linear spring-dashpot -> hooke/stiffness with absolute_damping on: k_n is demcal's K of the pair (pp " +
              Short(c.pp.kn_n_m) + " N/m, pw " + Short(c.pw.kn_n_m) + " N/m" +
              (set.contact.normal_stiffness_n_m > 0 ? ", the set's normal_stiffness_n_m"
                                                    : ", from Young's modulus with the pair's reference geometry") +
              "), k_t = " + Short(set.contact.tangential_stiffness_ratio) + " k_n; `model hooke` would use the wall "
              "geometry (reff = r, meff = m) also for the pp bench plate");
  n.push_back("no air drag or buoyancy: LIGGGHTS has none; this deck reproduces `demcal virtual` without --air");
  n.push_back("the pp plate is a wall of atom type 1 (the particle material), the pw plate a wall of type 2 (" +
              set.wall_material + "), as in demcal's virtual tests");
  return n;
}

LiggghtsExportResult ExportFreeFall(const ParameterSet& set, const Dataset& d, const fs::path& dir, double g) {
  LiggghtsExportResult res;
  const BenchDeckCommon c = BenchCoefficients(set, d, 90.0);
  res.notes = CommonNotes(set, c);
  res.notes.push_back("observable: apex of the first rebound of the sphere's bottom above the plate, gap + vz^2/(2 g) "
                      "evaluated in flight after the rebound (exact for ballistic flight, as the virtual test)");
  const double r = 0.5 * c.particle.diameter_m;

  std::ostringstream row;
  row << "# One free-fall drop (included by in.free_fall once per data row; variables set there).\n"
      << "clear\n"
      << CommonPreamble(false)
      << "region domain block -0.01 0.01 -0.01 0.01 -0.005 ${z_top_m} units box\n"
      << BenchRowModel(set, c.pp, c.pw, g)
      << "fix plate all wall/gran " << ModelLine(set) << " primitive type ${plate_type} zplane 0.0 " << ModelSettings(set)
      << "\n"
      << "create_atoms 1 single 0.0 0.0 ${z0_m} units box\n"
      << "set atom 1 diameter " << Num(c.particle.diameter_m) << " density " << Num(c.particle.density_kg_m3) << "\n"
      << "fix integr all nve/sphere\n"
      << "thermo 1000000\n"
      << "run ${n_steps}\n"
      << "variable gap_m equal z[1]-" << Num(r) << "\n"
      << "variable vz_m_s equal vz[1]\n"
      << "variable apex_m equal v_gap_m+v_vz_m_s*v_vz_m_s/(2.0*" << Num(g) << ")\n"
      << "if \"${gap_m} > 0.0 && ${vz_m_s} > 0.0\" then \"print '${row},${apex_m}' append predicted.csv screen no\" "
         "else \"print '${row},nan' append predicted.csv screen no\" \"print 'row ${row}: not in rebound flight at the "
         "end of the run'\"\n";
  WriteText(dir / "free_fall_row.liggghts", row.str());
  res.files.push_back("free_fall_row.liggghts");

  std::ostringstream deck;
  deck << Header(set, "Free-fall drop test (demcal virtual --test free_fall), one drop per data row of " + d.csv_path,
                 res.notes)
       << "# Run from this folder: liggghts -in in.free_fall   (writes predicted.csv: row,predicted [m])\n"
       << "print \"row,predicted\" file predicted.csv screen no\n";
  for (std::size_t i = 0; i < d.free_fall.size(); ++i) {
    const FreeFallRow& fr = d.free_fall[i];
    if (!(fr.drop_height_m > 0))
      throw InputError::Column(d.csv_path, 0, "drop_height_m", Num(fr.drop_height_m), "must be > 0");
    const double v = std::sqrt(2.0 * g * fr.drop_height_m);
    const double dt = BenchTimeStep_s(set, fr.pair, c.particle, kFreeFallStepsPerContact, v);
    const double e = (fr.pair == Pair::kPp ? set.pp : set.pw).restitution;
    const double tc_s = dt * kFreeFallStepsPerContact;
    // End: after the fall, two contact times and a quarter of the rebound's rise.
    const double t_end = std::sqrt(2.0 * fr.drop_height_m / g) + 2.0 * tc_s + 0.25 * e * v / g;
    const long n_steps = static_cast<long>(std::ceil(t_end / dt));
    deck << "\n# row " << (i + 1) << ": " << ToString(fr.pair) << ", drop_height_m = " << Short(fr.drop_height_m) << "\n"
         << "variable row equal " << (i + 1) << "\n"
         << "variable plate_type equal " << (fr.pair == Pair::kPp ? 1 : 2) << "\n"
         << "variable z0_m equal " << Num(r + fr.drop_height_m) << "\n"
         << "variable z_top_m equal " << Num(r + fr.drop_height_m + 0.02) << "\n"
         << "variable dt_s equal " << Num(dt) << "\n"
         << "variable n_steps equal " << n_steps << "\n"
         << "include free_fall_row.liggghts\n";
  }
  WriteText(dir / "in.free_fall", deck.str());
  res.files.insert(res.files.begin(), "in.free_fall");
  return res;
}

// The launch-ramp deck's notes after the common ones: the V-groove mapping,
// the rolling model's mapping (or --match-demcal's notes), the observable.
void AddLaunchRampNotes(const ParameterSet& set, const LiggghtsExportOptions& o, double psi,
                        const BenchDeckCommon& c, std::vector<std::string>* notes) {
  if (psi < 90.0 && !o.match_demcal) {
    notes->push_back("V-groove of half angle " + Short(psi) + " deg: coefficientRollingFriction = mu_r / cos(90 deg - psi) = " +
                     "pp " + Short(c.pp.rolling_friction) + ", pw " + Short(c.pw.rolling_friction) +
                     " (set: pp " + Short(set.pp.rolling_friction) + ", pw " + Short(set.pw.rolling_friction) +
                     "): CDT removes the normal part of the torque mu_r |F_n| R, demcal the normal part of the "
                     "rolling velocity, so about the rolling axis CDT gives cos^2 b where demcal gives cos b");
    notes->push_back("WARNING: on a V-groove this deck is NOT verified to reproduce demcal's rolling distance "
                     "within 2 % (measured: LIGGGHTS rolls 1-15 % further, docs/export.md): the tangential "
                     "history springs of the two flank contacts carry part of the weight (a friction wedge) and "
                     "the two codes leave different spring states after the impact at the joint (LIGGGHTS tests "
                     "the Coulomb limit on the spring force alone and drops the damping while sliding, demcal "
                     "tests spring + damping); no single coefficient removes it. A flat track "
                     "(v_groove_half_angle_deg = 90) is verified; `demcal export liggghts --match-demcal` fits "
                     "the deck's coefficientRollingFriction in LIGGGHTS instead");
  }
  if (o.match_demcal) {
    for (const auto& n : o.extra_notes) notes->push_back(n);
  } else if (set.contact.rolling_model == "A")
    notes->push_back("rolling model A -> cdt; CDT uses the elastic force k_n delta (demcal the full normal force) and "
                     "does not clip the torque at rest");
  else
    notes->push_back("WARNING: rolling model C -> epsd (coefficientRollingViscousDamping 0.3) is NOT verified within "
                     "2 %: measured on a flat track LIGGGHTS rolls 1-3 % shorter (docs/export.md); "
                     "`--match-demcal` fits the deck's coefficientRollingFriction in LIGGGHTS instead");
  notes->push_back("observable: x of the sphere's centre (= its contact point) when at rest on the plate (speed < " +
                   Short(kRestSpeed_m_s) + " m/s, x > 0), checked every 100 steps");
}

// launch_ramp_row.liggghts: one roll, included once per data row.
std::string LaunchRampRowScript(const ParameterSet& set, const BenchDeckCommon& c, double g) {
  std::ostringstream row;
  row << "# One launch-ramp roll (included by in.launch_ramp once per data row; variables set there).\n"
      << "clear\n"
      << CommonPreamble(false)
      << "region domain block ${xlo_m} ${xhi_m} -0.02 0.02 ${zlo_m} ${zhi_m} units box\n"
      << BenchRowModel(set, c.pp, c.pw, g, /*rolling_from_variables=*/true)
      << "fix ramp all mesh/surface file ${ramp_stl} type ${plate_type}\n"
      << "fix walls all wall/gran " << ModelLine(set) << " mesh n_meshes 1 meshes ramp " << ModelSettings(set) << "\n"
      << "create_atoms 1 single ${x0_m} 0.0 ${z0_m} units box\n"
      << "set atom 1 diameter " << Num(c.particle.diameter_m) << " density " << Num(c.particle.density_kg_m3) << "\n"
      << "fix integr all nve/sphere\n"
      << "thermo 1000000\n"
      << "variable x_m equal x[1]\n"
      << "variable speed_m_s equal sqrt(vx[1]*vx[1]+vy[1]*vy[1]+vz[1]*vz[1])\n"
      << "variable chunk equal 0\n"
      << "label roll\n"
      << "run 100 post no\n"
      << "variable chunk equal ${chunk}+1\n"
      << "if \"${chunk} < ${max_chunks} && (${x_m} <= 0.0 || ${speed_m_s} >= " << Num(kRestSpeed_m_s)
      << ")\" then \"jump SELF roll\"\n"
      << "if \"${x_m} > 0.0 && ${speed_m_s} < " << Num(kRestSpeed_m_s)
      << "\" then \"print '${row},${x_m}' append predicted.csv screen no\" else \"print '${row},nan' append "
         "predicted.csv screen no\" \"print 'row ${row}: not at rest within the time limit'\"\n";
  return row.str();
}

// Row i of in.launch_ramp: its mesh (written to dir, added to res->files),
// release point, box, time step, time limit and rolling coefficients.
void AddLaunchRampRow(const ParameterSet& set, const LiggghtsExportOptions& o, const BenchDeckCommon& c, double psi,
                      std::size_t i, const fs::path& dir, std::ostringstream& deck, LiggghtsExportResult* res) {
  const Dataset& d = *o.dataset;
  const double g = o.gravity_m_s2;
  const bool fitted = !o.launch_ramp_rolling_friction.empty();
  const double r = 0.5 * c.particle.diameter_m;
  const double lift = psi < 90.0 ? r / std::cos((90.0 - psi) * kDegToRad) : r;
  const LaunchRampRow& lr = d.launch_ramp[i];
  if (!(lr.ramp_angle_deg > 0 && lr.ramp_angle_deg < 90))
    throw InputError::Column(d.csv_path, 0, "ramp_angle_deg", Num(lr.ramp_angle_deg), "must be in (0, 90)");
  if (!(lr.release_height_m > 0))
    throw InputError::Column(d.csv_path, 0, "release_height_m", Num(lr.release_height_m), "must be > 0");
  const double th = lr.ramp_angle_deg * kDegToRad, st = std::sin(th), ct = std::cos(th);
  const double v0 = std::sqrt(10.0 / 7.0 * g * lr.release_height_m);
  const double dt = BenchTimeStep_s(set, lr.pair, c.particle, kLaunchRampStepsPerContact, v0 * st);
  // Release: dem::LaunchRampWall::RestingPositionOnIncline(h + lift, r).
  const double a0 = (lift * ct - (lr.release_height_m + lift)) / st;
  const Vec3 x0 = a0 * Vec3(ct, 0, -st) + lift * Vec3(st, 0, ct);
  const PairCoefficients& pc = lr.pair == Pair::kPp ? set.pp : set.pw;
  const double mu_r = std::max(pc.rolling_friction, 1e-3);
  // Time limit as the virtual test: 4 x (ramp + plate estimates) + 2 s, at most 600 s.
  const double t_ramp = 2.0 * lr.release_height_m / st / v0;
  const double t_plate = 2.0 * (lr.release_height_m / mu_r) / v0;
  const double t_max = std::min(kMaxRollTimeFactor * (t_ramp + t_plate) + 2.0, 600.0);
  const long max_chunks = static_cast<long>(std::ceil(t_max / dt / 100.0));
  // Plate long enough for 3x the energy estimate d ~ h / mu_r (design.md section 2).
  const double plate_len = 3.0 * lr.release_height_m / mu_r + 0.05;
  const double incline_len = -a0 + 10.0 * r;
  const std::string stl = "meshes/launch_ramp_row" + std::to_string(i + 1) + ".stl";
  WriteText(dir / stl, AsciiStl("launch_ramp_row" + std::to_string(i + 1),
                                LaunchRampTriangles(lr.ramp_angle_deg, psi, incline_len, plate_len, 4.0 * r)));
  res->files.push_back(stl);
  deck << "\n# row " << (i + 1) << ": " << ToString(lr.pair) << ", ramp_angle_deg = " << Short(lr.ramp_angle_deg)
       << ", release_height_m = " << Short(lr.release_height_m) << "\n"
       << "variable row equal " << (i + 1) << "\n"
       << "variable plate_type equal " << (lr.pair == Pair::kPp ? 1 : 2) << "\n"
       << "variable ramp_stl string " << stl << "\n"
       << "variable x0_m equal " << Num(x0.x()) << "\n"
       << "variable z0_m equal " << Num(x0.z()) << "\n"
       << "variable xlo_m equal " << Num(-incline_len * ct - 0.01) << "\n"
       << "variable xhi_m equal " << Num(plate_len + 0.01) << "\n"
       << "variable zlo_m equal " << Num(-0.01) << "\n"
       << "variable zhi_m equal " << Num(incline_len * st + 0.02) << "\n"
       << "variable dt_s equal " << Num(dt) << "\n"
       << "variable max_chunks equal " << max_chunks << "\n";
  // coefficientRollingFriction of this row: the mapping, or the fitted value for the row's pair.
  double mu_pp = c.pp.rolling_friction, mu_pw = c.pw.rolling_friction;
  if (fitted) (lr.pair == Pair::kPp ? mu_pp : mu_pw) = o.launch_ramp_rolling_friction[i];
  if (fitted)
    deck << "# coefficientRollingFriction of this row's pair (" << ToString(lr.pair)
         << ") fitted by --match-demcal (mapping: "
         << Short(lr.pair == Pair::kPp ? c.pp.rolling_friction : c.pw.rolling_friction) << ")\n";
  deck << "variable mu_r_pp equal " << Num(mu_pp) << "\n"
       << "variable mu_r_pw equal " << Num(mu_pw) << "\n"
       << "include launch_ramp_row.liggghts\n";
}

LiggghtsExportResult ExportLaunchRamp(const ParameterSet& set, const LiggghtsExportOptions& o, const fs::path& dir) {
  const Dataset& d = *o.dataset;
  const double g = o.gravity_m_s2;
  const bool fitted = !o.launch_ramp_rolling_friction.empty();
  if (fitted && o.launch_ramp_rolling_friction.size() != d.launch_ramp.size())
    throw std::invalid_argument("ExportLaunchRamp: one fitted rolling friction per data row expected");
  LiggghtsExportResult res;
  const double psi = GrooveHalfAngle_deg(d.conditions);
  const BenchDeckCommon c = BenchCoefficients(set, d, psi);
  res.notes = CommonNotes(set, c);
  AddLaunchRampNotes(set, o, psi, c, &res.notes);
  WriteText(dir / "launch_ramp_row.liggghts", LaunchRampRowScript(set, c, g));
  res.files.push_back("launch_ramp_row.liggghts");
  fs::create_directories(dir / "meshes");

  std::ostringstream deck;
  deck << Header(set, "ASTM G194 launch-ramp test (demcal virtual --test launch_ramp), one roll per data row of " +
                          d.csv_path,
                 res.notes)
       << "# Run from this folder: liggghts -in in.launch_ramp   (writes predicted.csv: row,predicted [m])\n"
       << "# Geometry per row: meshes/launch_ramp_rowN.stl (incline x < 0 and plate x > 0 meeting at the joint line "
          "x = z = 0 along y" << (psi < 90 ? ", V-groove of half angle " + Short(psi) + " deg" : ", flat") << ").\n"
       << "print \"row,predicted\" file predicted.csv screen no\n";
  for (std::size_t i = 0; i < d.launch_ramp.size(); ++i) AddLaunchRampRow(set, o, c, psi, i, dir, deck, &res);
  WriteText(dir / "in.launch_ramp", deck.str());
  res.files.insert(res.files.begin(), "in.launch_ramp");
  return res;
}

// ---- spouted bed ----

// The fill deck's notes: contact mapping, rolling model, vessel, particles.
std::vector<std::string> FillNotes(const ParameterSet& set, const std::string& geometry_path, const FillOptions& fo,
                                   const LiggghtsPairCoefficients& pp, const LiggghtsPairCoefficients& pw) {
  std::vector<std::string> notes;
  notes.push_back("linear spring-dashpot -> hooke/stiffness with absolute_damping on: pp k_n " + Short(pp.kn_n_m) +
                  " N/m with m_c = m/2 (two equal spheres), pw k_n " + Short(pw.kn_n_m) +
                  " N/m with m_c = m (sphere on the wall): demcal's K and damping for this monodisperse bed");
  notes.push_back(std::string("rolling model ") + set.contact.rolling_model + " -> " + RollingStyle(set) +
                  (set.contact.rolling_model == "A"
                       ? " (CDT: elastic force k_n delta, torque normal part removed after scaling, no clipping; "
                         "demcal: full normal force, rolling-velocity normal part removed first)"
                       : " (coefficientRollingViscousDamping 0.3 = demcal's eta_r)"));
  notes.push_back("vessel: meshes/vessel.stl (the profile of " + geometry_path +
                  " above the screen, revolved), type 2 (wall material, pw); retention screen: zplane at the cone "
                  "bottom, type 2, as demcal fill");
  notes.push_back("particles: the seeded jittered lattice of `demcal fill` (seed " + std::to_string(fo.seed) +
                  ", pitch " + Short(fo.lattice_pitch_factor) + " d), read from bed_particles.data; an "
                  "insert/pack alternative is in the deck, commented");
  return notes;
}

// bed_particles.data: the initial lattice of demcal fill (its seed and pitch).
std::string LatticeDataFile(const dem::ParticleArrays& P, double rho, double rmax, double zlo, double zhi) {
  std::ostringstream data;
  data.precision(17);
  data << "LIGGGHTS data file: initial lattice of demcal fill (" << P.size() << " particles)\n\n"
       << P.size() << " atoms\n2 atom types\n\n"
       << -rmax - 0.005 << " " << rmax + 0.005 << " xlo xhi\n"
       << -rmax - 0.005 << " " << rmax + 0.005 << " ylo yhi\n"
       << zlo << " " << zhi << " zlo zhi\n\nAtoms\n\n";
  for (std::size_t i = 0; i < P.size(); ++i) {
    const Vec3& x = P.position_m[i];
    // atom_style granular: atom-ID atom-type diameter density x y z
    data << (i + 1) << " 1 " << 2.0 * P.radius_m[i] << " " << rho << " " << x.x() << " " << x.y() << " " << x.z()
         << "\n";
  }
  return data.str();
}

// The settling part of in.spouted_bed_fill: demcal fill's rest criterion
// checked between runs, the latest state dumped at every check.
std::string FillSettleBlock(const FillOptions& fo, double mgd) {
  const long check_steps = std::max(1L, std::lround(fo.check_interval_s / fo.time_step_s));
  const long min_steps = std::lround(fo.min_time_s / fo.time_step_s);
  const long max_checks = static_cast<long>(std::ceil((fo.max_time_s - fo.min_time_s) / fo.check_interval_s));
  std::ostringstream deck;
  deck << "fix integr all nve/sphere\n"
       << "variable vmag atom sqrt(vx*vx+vy*vy+vz*vz)\n"
       << "compute vmax all reduce max v_vmag\n"
       << "compute ke_all all ke\n"
       << "compute erot_all all erotate/sphere\n"
       << "# translational + rotational, as dem::DemSystem::KineticEnergy_j\n"
       << "variable ke_per_particle_j equal (c_ke_all+c_erot_all)/atoms\n"
       << "variable max_speed_m_s equal c_vmax\n"
       << "variable t_s equal time\n"
       << "# the computes appear in thermo, so they are current at the end of each run (read between runs)\n"
       << "thermo_style custom step atoms c_ke_all c_erot_all c_vmax cpu\n"
       << "thermo " << check_steps * 10 << "\n"
       << "# demcal fill's rest criterion: after " << Num(fo.min_time_s) << " s, every " << Num(fo.check_interval_s)
       << " s: kinetic energy per particle < " << Num(fo.ke_per_particle_factor) << " m g d = "
       << Num(fo.ke_per_particle_factor * mgd) << " J and largest speed < " << Num(fo.max_speed_m_s) << " m/s\n"
       << "print \"time_s,ke_per_particle_j,max_speed_m_s\" file bed_log.txt screen no\n"
       << "run " << min_steps << "\n"
       << "variable check equal 0\n"
       << "label settle\n"
       << "run " << check_steps << " post no\n"
       << "print \"${t_s},${ke_per_particle_j},${max_speed_m_s}\" append bed_log.txt screen no\n"
       << "# the latest state at every check (a run stopped early still leaves a bed to measure)\n"
       << "write_dump all custom bed_final.dump id x y z radius modify format \"%d %.17g %.17g %.17g %.17g\"\n"
       << "variable check equal ${check}+1\n"
       << "if \"${check} < " << max_checks << " && (${ke_per_particle_j} >= " << Num(fo.ke_per_particle_factor * mgd)
       << " || ${max_speed_m_s} >= " << Num(fo.max_speed_m_s) << ")\" then \"jump SELF settle\"\n"
       << "print \"settled at ${t_s} s: ke per particle ${ke_per_particle_j} J, largest speed ${max_speed_m_s} m/s\"\n"
       << "write_dump all custom bed_final.dump id x y z radius modify format \"%d %.17g %.17g %.17g %.17g\"\n";
  return deck.str();
}

LiggghtsExportResult ExportSpoutedBedFill(const ParameterSet& set, const LiggghtsExportOptions& o,
                                          const fs::path& dir) {
  LiggghtsExportResult res;
  const std::string geometry_path = o.geometry_path.empty() ? DefaultSpoutedBedGeometryPath() : o.geometry_path;
  const SpoutedBedGeometry geo = LoadSpoutedBedGeometry(geometry_path);
  const int n = o.n_particles > 0 ? o.n_particles : ReferenceParticleCount(o.load_g);
  FillOptions fo = o.fill;
  const double d = fo.particle_diameter_m > 0 ? fo.particle_diameter_m : set.particle.diameter_m;
  const double rho = fo.particle_density_kg_m3 > 0 ? fo.particle_density_kg_m3 : set.particle.density_kg_m3;
  const double m = SphereMass_kg(d, rho);
  const LiggghtsPairCoefficients pp = LiggghtsPair(set, Pair::kPp, d, rho, 0.5 * m, 90.0);
  const LiggghtsPairCoefficients pw = LiggghtsPair(set, Pair::kPw, d, rho, m, 90.0);
  res.notes = FillNotes(set, geometry_path, fo, pp, pw);

  fs::create_directories(dir / "meshes");
  const int ntri = WriteVesselStl(geo, kVesselSegments, (dir / "meshes/vessel.stl").string());
  res.files.push_back("meshes/vessel.stl");

  // Initial particles: the lattice of demcal fill.
  FillOptions lattice = fo;
  lattice.checkpoint_path.clear();
  lattice.snapshot_prefix.clear();
  DemScene scene = MakeSpoutedBedScene(set, geo, n, lattice);
  const auto& P = scene.system->particles();
  const double rmax = geo.column_radius_m;
  const double zlo = geo.bed_bottom_z_m - 0.005, zhi = geo.top_z_m + 0.005;
  WriteText(dir / "bed_particles.data", LatticeDataFile(P, rho, rmax, zlo, zhi));
  res.files.push_back("bed_particles.data");
  const double mgd = m * o.gravity_m_s2 * d;
  std::ostringstream deck;
  deck << Header(set,
                 "Spouted-bed fill: " + std::to_string(n) + " spheres poured into the vessel of " + geometry_path +
                     " (demcal fill --load-g " + std::to_string(o.load_g) + ")",
                 res.notes)
       << "# Run from this folder on N cores: mpirun -np N liggghts -in in.spouted_bed_fill\n"
       << "# Writes bed_final.dump (id x y z radius; at every rest check and at the end) and bed_log.txt.\n"
       << CommonPreamble(true)
       << "read_data bed_particles.data\n"
       << "neighbor " << Num(kSkin_m) << " bin\n"
       << "neigh_modify delay 0\n"
       << MaterialBlock(set, pp, pw)
       << "timestep " << Num(fo.time_step_s) << "\n"
       << "fix gravi all gravity " << Num(o.gravity_m_s2) << " vector 0.0 0.0 -1.0\n"
       << "fix vessel all mesh/surface file meshes/vessel.stl type 2 curvature 1e-5\n"
       << "fix walls all wall/gran " << ModelLine(set) << " mesh n_meshes 1 meshes vessel absolute_damping on\n"
       << "fix screen all wall/gran " << ModelLine(set) << " primitive type 2 zplane " << Num(geo.bed_bottom_z_m)
       << " absolute_damping on\n"
       << "# Alternative to read_data (a poured, not lattice, start): create_box 2 with the box above, then e.g.\n"
       << "#   fix pts all particletemplate/sphere 15485863 atom_type 1 density constant " << Num(rho)
       << " radius constant " << Num(0.5 * d) << "\n"
       << "#   fix pdd all particledistribution/discrete 32452843 1 pts 1.0\n"
       << "#   region fillreg cone z 0 0 " << Short(geo.RadiusAt_m(0.02) - d) << " " << Short(geo.cone_top_z_m > 0 ? geo.RadiusAt_m(geo.cone_top_z_m) - d : rmax - d)
       << " 0.02 " << Short(geo.cone_top_z_m) << " units box\n"
       << "#   fix ins all insert/pack seed 49979693 distributiontemplate pdd insert_every once overlapcheck yes "
          "all_in yes particles_in_region " << n << " region fillreg\n"
       << FillSettleBlock(fo, mgd);
  WriteText(dir / "in.spouted_bed_fill", deck.str());
  res.files.insert(res.files.begin(), "in.spouted_bed_fill");
  res.notes.push_back("vessel mesh: " + std::to_string(ntri) + " triangles, " + std::to_string(kVesselSegments) + " per ring, rings <= 1 cm apart");
  return res;
}

std::string Readme(const ParameterSet& set, LiggghtsCase which, const LiggghtsExportResult& r) {
  const std::string in = std::string("in.") + ToString(which);
  std::ostringstream o;
  o << "# LIGGGHTS deck: " << ToString(which) << " with the parameter set '" << set.name << "'\n\n"
    << "Written by `demcal export liggghts`. LIGGGHTS-PUBLIC 3.8.0 (Debian package `liggghts`).\n\n"
    << "## Run\n\n"
    << "From this folder:\n\n"
    << "    liggghts -in " << in << "                          # one process\n"
    << "    mpirun -np N liggghts -in " << in << "             # N processes\n\n";
  if (which == LiggghtsCase::kSpoutedBedFill) {
    o << "The deck has `processors * * 1`: LIGGGHTS splits the box over N processes in x and y\n"
      << "(N = 2 gives `2 1 1` or `1 2 1`). For a taller domain (the column, a fountain) use\n"
      << "`processors 1 1 N` or `processors * * N` instead: edit that one line. As root, Open MPI needs\n"
      << "`mpirun --allow-run-as-root`. Output: bed_final.dump (id x y z radius) and bed_log.txt.\n"
      << "demcal's bed height of the result: `build/measure_liggghts_bed bed_final.dump SET.toml` (docs/export.md).\n\n";
  } else {
    o << "The bench decks hold one sphere: run them on one process (`processors` is not needed).\n"
      << "Output: predicted.csv, `row,predicted` (the 1-based data row and the rebound height or rolling\n"
      << "distance in m, as `demcal virtual --json`).\n\n";
  }
  o << "## Conventions applied\n\n";
  for (const auto& n : r.notes) o << "- " << n << "\n";
  o << "\n## Files\n\n";
  for (const auto& f : r.files) o << "- " << f << "\n";
  o << "\nNot covered (CFD-DEM coupling with CFDEMcoupling): see docs/export.md of demcal.\n";
  return o.str();
}

}  // namespace

LiggghtsCase ParseLiggghtsCase(const std::string& name) {
  if (name == "free_fall") return LiggghtsCase::kFreeFall;
  if (name == "launch_ramp") return LiggghtsCase::kLaunchRamp;
  if (name == "spouted_bed_fill") return LiggghtsCase::kSpoutedBedFill;
  throw InputError("command line", 0, InputError::FieldKind::kKey, "--case", "\"" + name + "\"",
                   "must be free_fall, launch_ramp or spouted_bed_fill");
}

const char* ToString(LiggghtsCase c) {
  switch (c) {
    case LiggghtsCase::kFreeFall: return "free_fall";
    case LiggghtsCase::kLaunchRamp: return "launch_ramp";
    case LiggghtsCase::kSpoutedBedFill:
    default: return "spouted_bed_fill";
  }
}

void CheckLiggghtsCompatible(const ParameterSet& set, LiggghtsCase which) {
  const std::string& path = set.source_path;
  auto refuse = [&](const std::string& key, const std::string& value, const std::string& why) {
    throw ExportUnsupportedError(path, 0, InputError::FieldKind::kKey, key, value,
                                 "no LIGGGHTS counterpart, not exported: " + why);
  };
  if (set.contact.normal_model == "hertz_kuwabara_kono")
    refuse("contact.normal_model", "\"hertz_kuwabara_kono\"",
           "LIGGGHTS 3.8 has no viscoelastic Hertz damping F = k_H (delta^3/2 + 3/2 A delta^1/2 v_n) (Kuwabara & Kono "
           "1987); its hertz law keeps e constant");
  // Hertz-Tsuji: the normal law maps exactly onto LIGGGHTS `model hertz`
  // (LiggghtsHertzRestitution), the tangential spring does not: LIGGGHTS
  // hertz fixes k_t = 8 G* sqrt(R* delta) and gamma_t from S_t (no k_t/k_n
  // option), demcal k_t = ratio x 2 Y* sqrt(R* delta), gamma_t = gamma_n.
  // Exported where the tangential law does not act: the head-on drop.
  if (set.contact.normal_model == "hertz_tsuji" && which != LiggghtsCase::kFreeFall)
    refuse("contact.normal_model", "\"hertz_tsuji\"",
           "the normal law maps onto LIGGGHTS hertz (exported for --case free_fall), but LIGGGHTS hertz fixes the "
           "tangential spring at k_t = 8 G* sqrt(R* delta) with its own gamma_t, demcal uses k_t = "
           "tangential_stiffness_ratio x 2 Y* sqrt(R* delta) and gamma_t = gamma_n; rolling and sliding would differ");
  if (set.contact.rolling_model == "B")
    refuse("contact.rolling_model", "\"B\"",
           "LIGGGHTS 3.8 has no viscous rolling torque mu_v |F_n| R^2 |omega_r| (Ai et al. 2011 model B); cdt, epsd, "
           "epsd2 and epsd3 mean something else");
  if (!(set.contact.normal_model == "linear" || set.contact.normal_model == "hertz_tsuji"))
    refuse("contact.normal_model", "\"" + set.contact.normal_model + "\"", "only linear and hertz_tsuji are exported");
  if (set.contact.rolling_model == "C" && (set.pp.rolling_friction <= 0 || set.pw.rolling_friction <= 0))
    refuse("contact.rolling_model", "\"C\"", "EPSD needs rolling_friction > 0 for pp and pw");
  const auto n = set.mechanisms.find(kMechLoadFrictionExponent);
  if (which == LiggghtsCase::kSpoutedBedFill && n != set.mechanisms.end() && n->second != 0.0)
    refuse("mechanisms." + std::string(kMechLoadFrictionExponent), FormatNumberForMessage(n->second),
           "LIGGGHTS 3.8 has only a constant Coulomb coefficient; load-dependent friction mu_0 (|F_n|/F_ref)^(-n) "
           "cannot be written");
}

LiggghtsPairCoefficients LiggghtsPair(const ParameterSet& set, Pair pair, double diameter_m, double density_kg_m3,
                                      double contact_mass_kg, double groove_half_angle_deg) {
  // demcal's K of the pair: built by the same code as the virtual tests (a
  // scene with one sphere, so the particle material has its reference radius).
  DemSceneOptions so;
  so.time_step_s = 1e-9;  // probe only
  so.particle_diameter_m = diameter_m;
  so.particle_density_kg_m3 = density_kg_m3;
  DemScene s = MakeDemScene(set, so);
  s.system->particles().AddSphere(Vec3(0, 0, 1.0), 0.5 * diameter_m, density_kg_m3, s.particle_material);
  s.system->AddWall(std::make_unique<dem::PlaneWall>(s.wall_material, Vec3::Zero(), Vec3::UnitZ()));
  s.system->Setup();
  const dem::PairConstants& pc = s.system->law().Pair(s.particle_material, s.PlateMaterial(pair));
  const PairCoefficients& c = pair == Pair::kPp ? set.pp : set.pw;
  LiggghtsPairCoefficients out;
  out.kn_n_m = pc.k_linear_n_m;
  out.kt_n_m = set.contact.tangential_stiffness_ratio * pc.k_linear_n_m;
  // gamma_n = 2 beta sqrt(m_c K): dem_core contact_law.hpp, reference paper Eqs. 24-27.
  out.gamman_abs_kg_s = 2.0 * pc.beta * std::sqrt(contact_mass_kg * pc.k_linear_n_m);
  out.gammat_abs_kg_s = s.system->law().config().tangential_damping_ratio * out.gamman_abs_kg_s;
  out.static_friction = c.static_friction;
  const bool groove = groove_half_angle_deg > 0 && groove_half_angle_deg < 90.0;
  const double b = groove ? (90.0 - groove_half_angle_deg) * kDegToRad : 0.0;
  // CDT about the rolling axis: mu_r |F_n| R cos^2 b; demcal model A: mu_r |F_n| R cos b.
  out.rolling_friction = (set.contact.rolling_model == "A" ? c.rolling_friction / std::cos(b) : c.rolling_friction);
  out.contact_mass_kg = contact_mass_kg;
  out.restitution = c.restitution;
  if (set.contact.normal_model == "hertz_tsuji") {
    out.young_modulus_pa = set.contact.young_modulus_pa;
    out.poisson_ratio = set.contact.poisson_ratio;
    out.tsuji_alpha = pc.tsuji_alpha;
    try {
      out.liggghts_restitution = LiggghtsHertzRestitution(pc.tsuji_alpha);
    } catch (const std::invalid_argument& e) {
      throw ExportUnsupportedError(set.source_path, 0, InputError::FieldKind::kKey,
                                   std::string(pair == Pair::kPp ? "pp" : "pw") + ".restitution",
                                   FormatNumberForMessage(c.restitution),
                                   std::string("no LIGGGHTS counterpart, not exported: ") + e.what());
    }
  }
  return out;
}

double LiggghtsHertzRestitution(double tsuji_alpha) {
  const double b = tsuji_alpha / std::sqrt(5.0);
  if (!(b >= 0.0 && b < 1.0))
    throw std::invalid_argument("Tsuji alpha = " + Short(tsuji_alpha) +
                                " needs |beta| = alpha/sqrt(5) >= 1 in LIGGGHTS hertz (restitution too low)");
  return std::exp(-kPi * b / std::sqrt(1.0 - b * b));
}

LiggghtsExportResult ExportLiggghts(const ParameterSet& set, const LiggghtsExportOptions& o) {
  CheckLiggghtsCompatible(set, o.which);
  if (o.out_dir.empty()) throw InputError("command line", 0, InputError::FieldKind::kKey, "--out", "", "required");
  const bool bench = o.which != LiggghtsCase::kSpoutedBedFill;
  if (bench) {
    if (!o.dataset)
      throw InputError("command line", 0, InputError::FieldKind::kKey, "--data", "",
                       std::string("required for --case ") + ToString(o.which));
    const BenchTest want = o.which == LiggghtsCase::kFreeFall ? BenchTest::kFreeFall : BenchTest::kLaunchRamp;
    if (o.dataset->test != want)
      throw InputError::File(o.dataset->csv_path, 0, "not a " + std::string(ToString(want)) + " dataset");
    if (o.which == LiggghtsCase::kFreeFall && o.dataset->free_fall.empty())
      throw InputError::File(o.dataset->csv_path, 0, "no drop-height rows (the bounce-train form is not exported)");
    if (o.which == LiggghtsCase::kLaunchRamp && set.contact.rolling_model == "C" && !o.match_demcal &&
        GrooveHalfAngle_deg(o.dataset->conditions) < 90.0)
      throw ExportUnsupportedError(set.source_path, 0, InputError::FieldKind::kKey, "contact.rolling_model", "\"C\"",
                                   "no LIGGGHTS counterpart verified for EPSD on a V-groove launch ramp, not exported (--match-demcal "
                                   "fits the deck's rolling coefficient in LIGGGHTS instead)");
  }
  std::error_code ec;
  fs::create_directories(o.out_dir, ec);
  if (ec || !fs::is_directory(o.out_dir))
    throw InputError::File(o.out_dir, 0, "cannot create the output folder (" + ec.message() + ")");
  const fs::path dir(o.out_dir);
  LiggghtsExportResult res;
  switch (o.which) {
    case LiggghtsCase::kFreeFall: res = ExportFreeFall(set, *o.dataset, dir, o.gravity_m_s2); break;
    case LiggghtsCase::kLaunchRamp: res = ExportLaunchRamp(set, o, dir); break;
    case LiggghtsCase::kSpoutedBedFill: res = ExportSpoutedBedFill(set, o, dir); break;
  }
  WriteText(dir / "README.md", Readme(set, o.which, res));
  res.files.push_back("README.md");
  return res;
}

int WriteVesselStl(const SpoutedBedGeometry& g, int segments, const std::string& path) {
  std::vector<double> zs, rs;
  for (std::size_t i = 0; i < g.z_m.size(); ++i) {
    if (g.z_m[i] < g.bed_bottom_z_m - 1e-12) continue;
    zs.push_back(g.z_m[i]);
    rs.push_back(g.r_m[i]);
  }
  if (zs.empty() || zs.front() > g.bed_bottom_z_m + 1e-12) {
    zs.insert(zs.begin(), g.bed_bottom_z_m);
    rs.insert(rs.begin(), g.RadiusAt_m(g.bed_bottom_z_m));
  }
  // Vertices on the true circle (the polygon lies inside by r (1 - cos(pi/N))).
  // Rings at most kVesselRingStep_m apart, so that no triangle is a sliver
  // (LIGGGHTS rejects elements whose smallest angle is below its curvature).
  constexpr double kVesselRingStep_m = 0.01;
  std::vector<double> zr, rr;
  for (std::size_t k = 0; k + 1 < zs.size(); ++k) {
    const int n = std::max(1, static_cast<int>(std::ceil((zs[k + 1] - zs[k]) / kVesselRingStep_m)));
    for (int i = 0; i < n; ++i) {
      const double f = static_cast<double>(i) / n;
      zr.push_back(zs[k] + f * (zs[k + 1] - zs[k]));
      rr.push_back(rs[k] + f * (rs[k + 1] - rs[k]));
    }
  }
  zr.push_back(zs.back());
  rr.push_back(rs.back());
  std::vector<Tri> tris;
  for (std::size_t k = 0; k + 1 < zr.size(); ++k) {
    for (int j = 0; j < segments; ++j) {
      const double a0 = 2.0 * kPi * j / segments, a1 = 2.0 * kPi * (j + 1) / segments;
      const Vec3 p00(rr[k] * std::cos(a0), rr[k] * std::sin(a0), zr[k]);
      const Vec3 p01(rr[k] * std::cos(a1), rr[k] * std::sin(a1), zr[k]);
      const Vec3 p10(rr[k + 1] * std::cos(a0), rr[k + 1] * std::sin(a0), zr[k + 1]);
      const Vec3 p11(rr[k + 1] * std::cos(a1), rr[k + 1] * std::sin(a1), zr[k + 1]);
      tris.push_back({p00, p01, p11});
      tris.push_back({p00, p11, p10});
    }
  }
  WriteText(path, AsciiStl("vessel", tris));
  return static_cast<int>(tris.size());
}

BedMeasurement MeasureLiggghtsDumpBed(const std::string& dump_path, const ParameterSet& set,
                                      const SpoutedBedGeometry& geometry, int* n_particles) {
  std::ifstream in(dump_path);
  if (!in) throw InputError::File(dump_path, 0, "cannot open LIGGGHTS dump");
  std::string line;
  std::size_t lineno = 0;
  long n = -1;
  std::vector<std::string> cols;
  while (std::getline(in, line)) {
    ++lineno;
    if (line.rfind("ITEM: NUMBER OF ATOMS", 0) == 0) {
      std::getline(in, line);
      ++lineno;
      n = std::stol(line);
    } else if (line.rfind("ITEM: ATOMS", 0) == 0) {
      std::istringstream hs(line.substr(11));
      for (std::string c; hs >> c;) cols.push_back(c);
      break;
    }
  }
  if (n <= 0 || cols.empty()) throw InputError::File(dump_path, lineno, "no ITEM: ATOMS section with atoms");
  auto col = [&](const char* name) {
    const auto it = std::find(cols.begin(), cols.end(), name);
    if (it == cols.end()) throw InputError::File(dump_path, lineno, std::string("dump lacks the column ") + name);
    return static_cast<std::size_t>(it - cols.begin());
  };
  const std::size_t cx = col("x"), cy = col("y"), cz = col("z"), cr = col("radius");
  FillOptions fo;
  DemScene scene = MakeSpoutedBedScene(set, geometry, static_cast<int>(n), fo);
  auto& P = scene.system->particles();
  if (static_cast<long>(P.size()) != n) throw InputError::File(dump_path, 0, "particle count mismatch");
  std::vector<double> v(cols.size());
  for (long i = 0; i < n; ++i) {
    if (!std::getline(in, line)) throw InputError::File(dump_path, lineno, "fewer atom lines than NUMBER OF ATOMS");
    ++lineno;
    std::istringstream ls(line);
    for (auto& x : v)
      if (!(ls >> x)) throw InputError::File(dump_path, lineno, "malformed atom line");
    P.position_m[i] = Vec3(v[cx], v[cy], v[cz]);
    P.radius_m[i] = v[cr];
  }
  if (n_particles) *n_particles = static_cast<int>(n);
  return MeasureBed(*scene.system, geometry);
}

}  // namespace demcal::calib
