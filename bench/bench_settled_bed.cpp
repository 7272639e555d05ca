// Settled-bed throughput benchmark, the demcal side of
// bench/compare_liggghts.sh. Reads the packing LIGGGHTS settled
// (a LAMMPS text dump: id x y z radius [vx vy vz [omegax omegay omegaz]]),
// sets up the same model as ../shared/bench/liggghts/bench.in and times
// `--steps` steps. Threads: OMP_NUM_THREADS.
//
// Model, matched to LIGGGHTS-PUBLIC 3.8.0 `hooke tangential history
// rolling_friction cdt` (src/normal_model_hooke.h, tangential_model_history.h,
// rolling_model_cdt.h):
//   K from Young's modulus at v_char = 2 m/s with R* = r_i r_j/(r_i+r_j),
//   m* = m_i m_j/(m_i+m_j) between particles and R* = r_i, m* = m_i at walls
//   (LIGGGHTS: reff = ri for walls, meff = particle mass); Y* from both
//   materials (the wall is LIGGGHTS atom type 1: same Y and nu);
//   k_t = k_n (ktToKnUser off by default), gamma_t = gamma_n
//   (tangential_damping on by default); e = 0.7, mu_s = 0.5, CDT mu_r = 0.05.
//
// Output: one JSON object on stdout; with --out FILE the final state as a
// LAMMPS-style dump (same columns as the input plus omega) for the
// physics check of the script.
#include <omp.h>

#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <algorithm>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

#include "demcal/dem/system.hpp"

using namespace demcal::dem;

namespace {

struct DumpAtom {
  long id;
  Vec3 x, v, w;
  double r;
};

std::vector<DumpAtom> ReadDump(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::vector<DumpAtom> atoms;
  long n_expected = -1;
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: NUMBER OF ATOMS", 0) == 0) {
      std::getline(in, line);
      n_expected = std::stol(line);
    } else if (line.rfind("ITEM: ATOMS", 0) == 0) {
      std::istringstream hs(line.substr(11));
      std::vector<std::string> cols;
      for (std::string c; hs >> c;) cols.push_back(c);
      auto col = [&](const std::string& name) {
        for (std::size_t k = 0; k < cols.size(); ++k)
          if (cols[k] == name) return static_cast<int>(k);
        return -1;
      };
      const int cid = col("id"), cx = col("x"), cy = col("y"), cz = col("z"), cr = col("radius");
      const int cvx = col("vx"), cvy = col("vy"), cvz = col("vz");
      const int cwx = col("omegax"), cwy = col("omegay"), cwz = col("omegaz");
      if (cid < 0 || cx < 0 || cy < 0 || cz < 0 || cr < 0)
        throw std::runtime_error(path + ": dump needs columns id x y z radius");
      std::vector<double> val(cols.size());
      for (long a = 0; a < n_expected && std::getline(in, line); ++a) {
        std::istringstream ls(line);
        for (auto& x : val) ls >> x;
        DumpAtom d;
        d.id = static_cast<long>(val[cid]);
        d.x = Vec3(val[cx], val[cy], val[cz]);
        d.r = val[cr];
        d.v = cvx >= 0 ? Vec3(val[cvx], val[cvy], val[cvz]) : Vec3::Zero();
        d.w = cwx >= 0 ? Vec3(val[cwx], val[cwy], val[cwz]) : Vec3::Zero();
        atoms.push_back(d);
      }
    }
  }
  if (atoms.empty() || static_cast<long>(atoms.size()) != n_expected)
    throw std::runtime_error(path + ": no atoms read or count mismatch");
  return atoms;
}

void WriteDump(const std::string& path, const ParticleArrays& p, long step) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (!f) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "ITEM: TIMESTEP\n%ld\nITEM: NUMBER OF ATOMS\n%zu\n", step, p.size());
  std::fprintf(f, "ITEM: ATOMS id x y z radius vx vy vz omegax omegay omegaz\n");
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 &x = p.position_m[i], &v = p.velocity_m_s[i], &w = p.angular_velocity_rad_s[i];
    std::fprintf(f, "%ld %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", static_cast<long>(p.id[i]), x.x(),
                 x.y(), x.z(), p.radius_m[i], v.x(), v.y(), v.z(), w.x(), w.y(), w.z());
  }
  std::fclose(f);
}

// Contact history exported by LIGGGHTS (compute pair/gran/local id history,
// one line per contact: id1 id2 periodic_flag s1 s2 s3, the Cundall-Strack
// shear displacement of id1 against id2, tangential_model_history.h) into
// demcal's list entries. demcal's spring is the integral of the tangential
// velocity of i relative to j, as LIGGGHTS' shear: the same vector for
// (i, j) = (id1, id2), the opposite one for the swapped pair. Walls: lines
// "id s1 s2 s3 facet" (bench/compare_liggghts.sh writes them).
struct ImportedHistory {
  long pairs_read = 0, pairs_matched = 0, walls_read = 0, walls_matched = 0;
};

ImportedHistory ImportHistory(DemSystem& sys, const std::string& pair_path, const std::string& wall_path) {
  ImportedHistory out;
  if (pair_path.empty() && wall_path.empty()) return out;
  const ParticleArrays& p = sys.particles();
  std::unordered_map<long, int> slot;
  for (std::size_t i = 0; i < p.size(); ++i) slot[static_cast<long>(p.id[i])] = static_cast<int>(i);
  NeighborList& nl = sys.mutable_neighbor_list();
  if (!pair_path.empty()) {
    std::ifstream in(pair_path);
    if (!in) throw std::runtime_error("cannot open " + pair_path);
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty() || line[0] == '#' || line.rfind("ITEM", 0) == 0) continue;
      std::istringstream ls(line);
      double a, b, per, s1, s2, s3;
      if (!(ls >> a >> b >> per >> s1 >> s2 >> s3)) continue;  // header lines of the dump
      ++out.pairs_read;
      const auto ia = slot.find(static_cast<long>(a)), ib = slot.find(static_cast<long>(b));
      if (ia == slot.end() || ib == slot.end()) continue;
      int i = ia->second, j = ib->second;
      Vec3 xi(s1, s2, s3);
      if (i > j) {
        std::swap(i, j);
        xi = -xi;
      }
      const auto first = nl.neighbor.begin() + nl.offset[i], last = nl.neighbor.begin() + nl.offset[i + 1];
      const auto it = std::lower_bound(first, last, j);
      if (it == last || *it != j) continue;
      nl.history[it - nl.neighbor.begin()].tangential_spring_m = xi;
      ++out.pairs_matched;
    }
  }
  nl.RefreshActive();
  if (!wall_path.empty()) {
    std::ifstream in(wall_path);
    if (!in) throw std::runtime_error("cannot open " + wall_path);
    std::vector<ContactHistory>& wh = sys.wall_history();
    const std::size_t nf = p.size() ? wh.size() / p.size() : 0;
    std::string line;
    while (std::getline(in, line)) {
      std::istringstream ls(line);
      double id, s1, s2, s3;
      int facet;
      if (!(ls >> id >> s1 >> s2 >> s3 >> facet)) continue;
      ++out.walls_read;
      const auto ia = slot.find(static_cast<long>(id));
      if (ia == slot.end() || facet < 0 || static_cast<std::size_t>(facet) >= nf) continue;
      wh[ia->second * nf + facet].tangential_spring_m = Vec3(s1, s2, s3);
      ++out.walls_matched;
    }
  }
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dump_path = "bench/work/settled.dump", out_path, contacts_path, wall_contacts_path;
  long steps = 5000;
  int replicate = 1;         // stacked copies of the bed (scaling table)
  long sort_every = 0;       // > 0: particles sorted by position at the start and every N steps (as LIGGGHTS' atom_modify sort)
  double core_radius_m = 0;  // > 0: keep only the spheres within this radius of the axis (scaling table)
  double density = 1053.0, young = 5.0e6, poisson = 0.35, restitution = 0.7, mu_s = 0.5, mu_r = 0.05;
  double dt = 5.0e-6, skin = 0.6e-3, cyl_radius = 0.09, v_char = 2.0;
  for (int a = 1; a < argc; ++a) {
    const std::string k = argv[a];
    auto next = [&]() -> std::string {
      if (a + 1 >= argc) {
        std::cerr << k << " needs a value\n";
        std::exit(2);
      }
      return argv[++a];
    };
    if (k == "--dump") dump_path = next();
    else if (k == "--steps") steps = std::stol(next());
    else if (k == "--out") out_path = next();
    else if (k == "--contacts") contacts_path = next();
    else if (k == "--wall-contacts") wall_contacts_path = next();
    else if (k == "--replicate") replicate = std::stoi(next());
    else if (k == "--core-radius-m") core_radius_m = std::stod(next());
    else if (k == "--cylinder-radius-m") cyl_radius = std::stod(next());  // a bed poured in another cylinder
    else if (k == "--sort-every") sort_every = std::stol(next());
    else {
      std::cerr << "usage: bench_settled_bed [--dump settled.dump] [--steps 5000] [--out final.dump]\n"
                   "         [--contacts pair_history.txt] [--wall-contacts wall_history.txt]\n"
                   "         [--replicate K] [--core-radius-m R] [--cylinder-radius-m R] [--sort-every N]\n";
      return 2;
    }
  }

  std::vector<DumpAtom> atoms = ReadDump(dump_path);
  // Scaling beds of the same kind: a core of the random bed (fewer spheres),
  // or K copies stacked in z with a 1 mm gap (more spheres, same packing).
  if (core_radius_m > 0) {
    std::vector<DumpAtom> core;
    for (const DumpAtom& a : atoms)
      if (std::hypot(a.x.x(), a.x.y()) + a.r <= core_radius_m) core.push_back(a);
    atoms = std::move(core);
    cyl_radius = core_radius_m;
  }
  if (replicate > 1) {
    double top = 0;
    for (const DumpAtom& a : atoms) top = std::max(top, a.x.z() + a.r);
    const std::size_t n0 = atoms.size();
    long max_id = 0;
    for (const DumpAtom& a : atoms) max_id = std::max(max_id, a.id);
    for (int c = 1; c < replicate; ++c)
      for (std::size_t k = 0; k < n0; ++k) {
        DumpAtom a = atoms[k];
        a.x.z() += c * (top + 1e-3);
        a.id += c * (max_id + 1);
        atoms.push_back(a);
      }
  }

  DemConfig cfg;
  cfg.time_step_s = dt;
  cfg.gravity_m_s2 = Vec3(0, 0, -9.81);
  cfg.skin_m = skin;
  cfg.law.normal = NormalModel::kLinear;
  cfg.law.rolling = RollingModel::kA;
  cfg.law.tangential_stiffness_ratio = 1.0;  // LIGGGHTS hooke: kt = kn
  cfg.law.tangential_damping_ratio = 1.0;    // LIGGGHTS hooke: gammat = gamman
  cfg.law.characteristic_velocity_m_s = v_char;
  DemSystem sys(cfg);
  const int abs = sys.materials().Add({"abs", density, young, poisson});
  const int wall = sys.materials().Add({"wall", density, young, poisson});
  PairCoefficients c;
  c.restitution = restitution;
  c.static_friction = mu_s;
  c.rolling_friction = mu_r;
  sys.materials().SetPair(abs, abs, c);
  sys.materials().SetPair(abs, wall, c);
  sys.AddWall(std::make_unique<PlaneWall>(wall, Vec3(0, 0, 0), Vec3(0, 0, 1), "floor"));
  // Cylinder ends far from the bed so no particle meets a profile end vertex.
  double bed_top_m = 0;
  for (const DumpAtom& a : atoms) bed_top_m = std::max(bed_top_m, a.x.z() + a.r);
  sys.AddWall(MakeCylinderWall(wall, cyl_radius, -0.1, std::max(0.5, bed_top_m + 0.1)));

  ParticleArrays& p = sys.particles();
  for (const DumpAtom& d : atoms) {
    const std::size_t s = p.AddSphere(d.x, d.r, density, abs, d.v);
    p.angular_velocity_rad_s[s] = d.w;
    p.id[s] = d.id;
  }

  const auto t_setup0 = std::chrono::steady_clock::now();
  const TimeStepReport rep = sys.Setup();
  const ImportedHistory imported = ImportHistory(sys, contacts_path, wall_contacts_path);
  const double ke0 = sys.KineticEnergy_j();
  const std::clock_t c0 = std::clock();
  const auto t0 = std::chrono::steady_clock::now();
  const int builds0 = sys.neighbor_list().builds();
  if (sort_every > 0) {
    for (long done = 0; done < steps; done += sort_every) {
      sys.SortSpatially();
      sys.Run(std::min(sort_every, steps - done));
    }
  } else {
    sys.Run(steps);
  }
  const auto t1 = std::chrono::steady_clock::now();
  const double loop_cpu_s = static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC;  // all threads
  const double loop_s = std::chrono::duration<double>(t1 - t0).count();
  const double setup_s = std::chrono::duration<double>(t0 - t_setup0).count();
  const double ke1 = sys.KineticEnergy_j();
  if (!out_path.empty()) WriteDump(out_path, p, sys.step_count());

  const PairConstants& pp = sys.law().Pair(abs, abs);
  const PairConstants& pw = sys.law().Pair(abs, wall);
  const double n = static_cast<double>(p.size());
  std::printf(
      "{\"code\": \"demcal\", \"threads\": %d, \"particles\": %zu, \"steps\": %ld, \"loop_s\": %.6f, "
      "\"loop_cpu_s\": %.6f, "
      "\"setup_s\": %.6f, \"ms_per_step\": %.6f, \"ns_per_particle_step\": %.3f, \"ke_start_j\": %.6e, "
      "\"ke_end_j\": %.6e, \"neighbor_builds\": %d, \"list_pairs\": %zu, \"k_n_pp_n_m\": %.6f, "
      "\"k_n_pw_n_m\": %.6f, \"percent_of_rayleigh\": %.3f, \"steps_per_collision\": %.3f, "
      "\"history_pairs_read\": %ld, \"history_pairs_matched\": %ld, \"history_walls_read\": %ld, "
      "\"history_walls_matched\": %ld, \"sort_every\": %ld}\n",
      omp_get_max_threads(), p.size(), steps, loop_s, loop_cpu_s, setup_s, 1e3 * loop_s / steps, 1e9 * loop_s / (steps * n), ke0,
      ke1, sys.neighbor_list().builds() - builds0, sys.neighbor_list().num_pairs(), pp.k_linear_n_m, pw.k_linear_n_m,
      rep.percent_of_rayleigh, rep.steps_per_collision, imported.pairs_read, imported.pairs_matched,
      imported.walls_read, imported.walls_matched, sort_every);
  return 0;
}
