// Aggregation multigrid preconditioned CG: see pressure_amg.hpp.
#include "demcal/cfd/pressure_amg.hpp"

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace demcal::cfd {

using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

namespace {

// Levels with at least this many unknowns run their sweeps and products on
// all threads; below it an OpenMP region costs more than the rows.
constexpr int kParallelRows = 8000;

// y = A x over compressed rows (outer/inner/values of a row-major matrix,
// or of a column-major one when A is symmetric); each row's sum in storage
// order, as Eigen's serial product.
void RowProduct(int n, const int* outer, const int* inner, const double* values, const double* x, double* y) {
#pragma omp parallel for schedule(static) if (n >= kParallelRows)
  for (int i = 0; i < n; ++i) {
    double s = 0.0;
    for (int k = outer[i]; k < outer[i + 1]; ++k) s += values[k] * x[inner[k]];
    y[i] = s;
  }
}

}  // namespace

struct AggregationAmg::Impl {
  struct Level {
    RowMatrix a;
    std::vector<int> agg;  // unknown -> coarse unknown (empty on the coarsest level)
    int n_coarse = 0;
    // Value slot of the next level's matrix that each stored entry of this
    // level's matrix adds to (the Galerkin sum as a scatter; same entries,
    // same order as Galerkin()'s triplets, so the same sums bit for bit).
    std::vector<int> galerkin_slot;
    // Red-black order of the unknowns: colour (i + j + k) mod 2 of the
    // level's grid coordinates, colour 0 first. A 7-point matrix couples
    // only unknowns of different colours, and the Galerkin operator of
    // 2 x 2 x 2 aggregates of a 7-point matrix is 7-point on the aggregate
    // grid, so the unknowns of one colour are independent on every level.
    std::vector<int> order;
    int colour0_count = 0;
  };
  std::vector<Level> levels;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct;
  AmgOptions opt;
  // The column-major pattern Setup was given, and for each of its value
  // slots the slot of the same entry in level 0's row-major storage: Refresh
  // with the same pattern copies values instead of converting and sorting.
  std::vector<int> setup_outer, setup_inner;
  std::vector<int> row_slot;

  // Throws unless every diagonal entry is positive (the smoother divides by it).
  static void CheckDiagonal(const RowMatrix& a) {
    for (int i = 0; i < a.outerSize(); ++i) {
      double d = 0.0;
      for (RowMatrix::InnerIterator it(a, i); it; ++it)
        if (it.col() == i) d = it.value();
      if (!(d > 0.0)) throw std::runtime_error("AMG: diagonal entry " + std::to_string(i) + " is not positive");
    }
  }

  static RowMatrix Galerkin(const RowMatrix& a, const std::vector<int>& agg, int nc) {
    std::vector<Eigen::Triplet<double>> t;
    t.reserve(static_cast<std::size_t>(a.nonZeros()));
    for (int i = 0; i < a.outerSize(); ++i)
      for (RowMatrix::InnerIterator it(a, i); it; ++it) t.emplace_back(agg[i], agg[it.col()], it.value());
    RowMatrix c(nc, nc);
    c.setFromTriplets(t.begin(), t.end());
    return c;
  }

  // Slot of entry (row, col) in a compressed row-major matrix.
  static int RowSlot(const RowMatrix& a, int row, int col) {
    const int* inner = a.innerIndexPtr();
    const int* outer = a.outerIndexPtr();
    const int* hit = std::lower_bound(inner + outer[row], inner + outer[row + 1], col);
    if (hit == inner + outer[row + 1] || *hit != col) throw std::logic_error("AMG: pattern lookup failed");
    return static_cast<int>(hit - inner);
  }

  // The scatter maps of Refresh (after the levels are built).
  void BuildRefreshMaps(const Eigen::SparseMatrix<double>& a) {
    setup_outer.assign(a.outerIndexPtr(), a.outerIndexPtr() + a.outerSize() + 1);
    setup_inner.assign(a.innerIndexPtr(), a.innerIndexPtr() + a.nonZeros());
    row_slot.resize(static_cast<std::size_t>(a.nonZeros()));
    for (int col = 0; col < a.outerSize(); ++col)
      for (int k = setup_outer[col]; k < setup_outer[col + 1]; ++k)
        row_slot[static_cast<std::size_t>(k)] = RowSlot(levels.front().a, setup_inner[k], col);
    for (std::size_t l = 0; l + 1 < levels.size(); ++l) {
      Level& L = levels[l];
      const RowMatrix& c = levels[l + 1].a;
      L.galerkin_slot.resize(static_cast<std::size_t>(L.a.nonZeros()));
      for (int i = 0; i < L.a.outerSize(); ++i)
        for (RowMatrix::InnerIterator it(L.a, i); it; ++it)
          L.galerkin_slot[static_cast<std::size_t>(&it.value() - L.a.valuePtr())] =
              RowSlot(c, L.agg[i], L.agg[it.col()]);
    }
  }

  bool SamePattern(const Eigen::SparseMatrix<double>& a) const {
    return a.isCompressed() && a.outerSize() + 1 == static_cast<Eigen::Index>(setup_outer.size()) &&
           a.nonZeros() == static_cast<Eigen::Index>(setup_inner.size()) &&
           std::equal(setup_outer.begin(), setup_outer.end(), a.outerIndexPtr()) &&
           std::equal(setup_inner.begin(), setup_inner.end(), a.innerIndexPtr());
  }

  void FactorCoarsest(bool analyse) {
    const Eigen::SparseMatrix<double> c = levels.back().a;
    if (analyse) direct.analyzePattern(c);
    direct.factorize(c);
    if (direct.info() != Eigen::Success) throw std::runtime_error("AMG: coarsest-level factorisation failed");
  }

  void VCycle(std::size_t l, const Eigen::VectorXd& r, Eigen::VectorXd& x) const {
    const Level& L = levels[l];
    if (l + 1 == levels.size()) {
      x = direct.solve(r);
      return;
    }
    const RowMatrix& a = L.a;
    const int n = static_cast<int>(a.rows());
    const int* outer = a.outerIndexPtr();
    const int* inner = a.innerIndexPtr();
    const double* values = a.valuePtr();
    x.setZero(n);
    double* const xv = x.data();
    // Gauss-Seidel over the unknowns of one colour (independent of each other).
    auto colour_sweep = [&](int begin, int end) {
#pragma omp parallel for schedule(static) if (n >= kParallelRows)
      for (int q = begin; q < end; ++q) {
        const int i = L.order[q];
        double s = r[i];
        double d = 0.0;
        for (int k = outer[i]; k < outer[i + 1]; ++k) {
          if (inner[k] == i) d = values[k];
          else s -= values[k] * xv[inner[k]];
        }
        xv[i] = s / d;
      }
    };
    // Red then black before the coarse correction, black then red after:
    // the V-cycle stays a symmetric preconditioner.
    for (int s = 0; s < opt.sweeps; ++s) {
      colour_sweep(0, L.colour0_count);
      colour_sweep(L.colour0_count, n);
    }
    Eigen::VectorXd res(n);
    RowProduct(n, outer, inner, values, xv, res.data());
    res = r - res;
    Eigen::VectorXd rc = Eigen::VectorXd::Zero(L.n_coarse);
    for (int i = 0; i < n; ++i) rc[L.agg[i]] += res[i];
    Eigen::VectorXd xc;
    VCycle(l + 1, rc, xc);
#pragma omp parallel for schedule(static) if (n >= kParallelRows)
    for (int i = 0; i < n; ++i) xv[i] += opt.coarse_scale * xc[L.agg[i]];
    for (int s = 0; s < opt.sweeps; ++s) {
      colour_sweep(L.colour0_count, n);
      colour_sweep(0, L.colour0_count);
    }
  }
};

AggregationAmg::AggregationAmg() : impl_(std::make_unique<Impl>()) {}
AggregationAmg::~AggregationAmg() = default;
AggregationAmg::AggregationAmg(AggregationAmg&&) noexcept = default;
AggregationAmg& AggregationAmg::operator=(AggregationAmg&&) noexcept = default;

void AggregationAmg::Setup(const Eigen::SparseMatrix<double>& a, const std::vector<std::array<int, 3>>& ijk,
                           AmgOptions options) {
  if (a.rows() != a.cols() || static_cast<std::size_t>(a.rows()) != ijk.size())
    throw std::invalid_argument("AMG: matrix of " + std::to_string(a.rows()) + " x " + std::to_string(a.cols()) +
                                " with " + std::to_string(ijk.size()) + " coordinates");
  if (options.coarsest_size < 1 || options.sweeps < 1 || !(options.coarse_scale > 0.0 && options.coarse_scale < 2.0))
    throw std::invalid_argument("AMG options: coarsest_size >= 1, sweeps >= 1, coarse_scale in (0, 2)");
  Impl& m = *impl_;
  m.opt = options;
  m.levels.clear();
  m.levels.push_back({});
  m.levels.back().a = a;
  std::vector<std::array<int, 3>> coords = ijk;
  while (true) {
    Impl::Level& L = m.levels.back();
    Impl::CheckDiagonal(L.a);
    const int n = static_cast<int>(L.a.rows());
    if (n <= options.coarsest_size) break;
    L.order.clear();
    for (int colour = 0; colour < 2; ++colour) {
      for (int u = 0; u < n; ++u)
        if (((coords[u][0] + coords[u][1] + coords[u][2]) & 1) == colour) L.order.push_back(u);
      if (colour == 0) L.colour0_count = static_cast<int>(L.order.size());
    }
    std::unordered_map<long long, int> index;
    index.reserve(static_cast<std::size_t>(n));
    L.agg.resize(static_cast<std::size_t>(n));
    std::vector<std::array<int, 3>> next;
    for (int u = 0; u < n; ++u) {
      const std::array<int, 3> c = {coords[u][0] >> 1, coords[u][1] >> 1, coords[u][2] >> 1};
      const long long key = (static_cast<long long>(c[2]) << 42) ^ (static_cast<long long>(c[1]) << 21) ^ c[0];
      auto [it, inserted] = index.emplace(key, static_cast<int>(next.size()));
      if (inserted) next.push_back(c);
      L.agg[u] = it->second;
    }
    L.n_coarse = static_cast<int>(next.size());
    if (L.n_coarse == n) {  // no coarsening possible: solve here directly
      L.agg.clear();
      break;
    }
    RowMatrix c = Impl::Galerkin(L.a, L.agg, L.n_coarse);
    m.levels.push_back({});
    m.levels.back().a = std::move(c);
    coords = std::move(next);
  }
  m.FactorCoarsest(true);
  m.BuildRefreshMaps(a);
}

void AggregationAmg::Refresh(const Eigen::SparseMatrix<double>& a) {
  Impl& m = *impl_;
  if (m.levels.empty()) throw std::logic_error("AMG: Refresh before Setup");
  if (a.rows() != m.levels.front().a.rows()) throw std::invalid_argument("AMG: Refresh with a different size");
  if (!m.SamePattern(a)) {  // a new pattern: convert, sum by triplets, analyse again
    m.levels.front().a = a;
    for (std::size_t l = 0; l < m.levels.size(); ++l) {
      Impl::Level& L = m.levels[l];
      Impl::CheckDiagonal(L.a);
      if (l + 1 < m.levels.size()) m.levels[l + 1].a = Impl::Galerkin(L.a, L.agg, L.n_coarse);
    }
    m.FactorCoarsest(true);
    m.BuildRefreshMaps(a);
    return;
  }
  {
    double* v0 = m.levels.front().a.valuePtr();
    const double* va = a.valuePtr();
    for (std::size_t k = 0; k < m.row_slot.size(); ++k) v0[m.row_slot[k]] = va[k];
  }
  for (std::size_t l = 0; l < m.levels.size(); ++l) {
    Impl::Level& L = m.levels[l];
    Impl::CheckDiagonal(L.a);
    if (l + 1 == m.levels.size()) break;
    RowMatrix& c = m.levels[l + 1].a;
    double* vc = c.valuePtr();
    std::fill(vc, vc + c.nonZeros(), 0.0);
    const double* vf = L.a.valuePtr();
    for (std::size_t k = 0; k < L.galerkin_slot.size(); ++k) vc[L.galerkin_slot[k]] += vf[k];
  }
  m.FactorCoarsest(false);
}

bool AggregationAmg::ready() const { return !impl_->levels.empty(); }
int AggregationAmg::levels() const { return static_cast<int>(impl_->levels.size()); }
int AggregationAmg::size(int level) const { return static_cast<int>(impl_->levels.at(level).a.rows()); }

void AggregationAmg::Apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const { impl_->VCycle(0, r, z); }

PcgReport AggregationAmg::Solve(const Eigen::SparseMatrix<double>& a, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                                double tolerance, int max_iterations) const {
  PcgReport rep;
  const double bnorm = b.norm();
  if (x.size() != b.size()) x = Eigen::VectorXd::Zero(b.size());
  if (bnorm == 0.0) {
    x.setZero();
    rep.converged = true;
    return rep;
  }
  // Products over the column-major storage read as rows: A is symmetric.
  const int n = static_cast<int>(a.rows());
  auto product = [&](const Eigen::VectorXd& v, Eigen::VectorXd& out) {
    out.resize(n);
    RowProduct(n, a.outerIndexPtr(), a.innerIndexPtr(), a.valuePtr(), v.data(), out.data());
  };
  if (!a.isCompressed()) throw std::invalid_argument("AMG: Solve needs a compressed matrix");
  Eigen::VectorXd r;
  product(x, r);
  r = b - r;
  double rnorm = r.norm();
  if (rnorm <= tolerance * bnorm) {
    rep.relative_residual = rnorm / bnorm;
    rep.converged = true;
    return rep;
  }
  Eigen::VectorXd z, p, ap;
  Apply(r, z);
  p = z;
  double rz = r.dot(z);
  for (int it = 1; it <= max_iterations; ++it) {
    product(p, ap);
    const double pap = p.dot(ap);
    if (!(pap > 0.0)) break;  // breakdown: not positive definite
    const double alpha = rz / pap;
    x += alpha * p;
    r -= alpha * ap;
    rnorm = r.norm();
    rep.iterations = it;
    if (rnorm <= tolerance * bnorm) {
      rep.converged = true;
      break;
    }
    Apply(r, z);
    const double rz_new = r.dot(z);
    p = z + (rz_new / rz) * p;
    rz = rz_new;
  }
  rep.relative_residual = rnorm / bnorm;
  return rep;
}

}  // namespace demcal::cfd
