// Aggregation multigrid preconditioned CG: see pressure_amg.hpp.
#include "demcal/cfd/pressure_amg.hpp"

#include <Eigen/SparseCholesky>
#include <cmath>
#include <stdexcept>
#include <string>
#include <unordered_map>

namespace demcal::cfd {

using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

struct AggregationAmg::Impl {
  struct Level {
    RowMatrix a;
    Eigen::VectorXd inv_diag;
    std::vector<int> agg;  // unknown -> coarse unknown (empty on the coarsest level)
    int n_coarse = 0;
  };
  std::vector<Level> levels;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct;
  AmgOptions opt;

  static Eigen::VectorXd InverseDiagonal(const RowMatrix& a) {
    Eigen::VectorXd d = Eigen::VectorXd::Zero(a.rows());
    for (int i = 0; i < a.outerSize(); ++i)
      for (RowMatrix::InnerIterator it(a, i); it; ++it)
        if (it.col() == i) d[i] = it.value();
    for (int i = 0; i < d.size(); ++i) {
      if (!(d[i] > 0.0))
        throw std::runtime_error("AMG: diagonal entry " + std::to_string(i) + " is not positive");
      d[i] = 1.0 / d[i];
    }
    return d;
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

  void FactorCoarsest() {
    const Eigen::SparseMatrix<double> c = levels.back().a;
    direct.compute(c);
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
    x.setZero(n);
    auto sweep = [&](bool forward) {
      for (int q = 0; q < n; ++q) {
        const int i = forward ? q : n - 1 - q;
        double s = r[i];
        double d = 0.0;
        for (RowMatrix::InnerIterator it(a, i); it; ++it) {
          if (it.col() == i) d = it.value();
          else s -= it.value() * x[it.col()];
        }
        x[i] = s / d;
      }
    };
    for (int s = 0; s < opt.sweeps; ++s) sweep(true);
    Eigen::VectorXd res = r - a * x;
    Eigen::VectorXd rc = Eigen::VectorXd::Zero(L.n_coarse);
    for (int i = 0; i < n; ++i) rc[L.agg[i]] += res[i];
    Eigen::VectorXd xc;
    VCycle(l + 1, rc, xc);
    for (int i = 0; i < n; ++i) x[i] += opt.coarse_scale * xc[L.agg[i]];
    for (int s = 0; s < opt.sweeps; ++s) sweep(false);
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
    L.inv_diag = Impl::InverseDiagonal(L.a);
    const int n = static_cast<int>(L.a.rows());
    if (n <= options.coarsest_size) break;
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
  m.FactorCoarsest();
}

void AggregationAmg::Refresh(const Eigen::SparseMatrix<double>& a) {
  Impl& m = *impl_;
  if (m.levels.empty()) throw std::logic_error("AMG: Refresh before Setup");
  if (a.rows() != m.levels.front().a.rows()) throw std::invalid_argument("AMG: Refresh with a different size");
  m.levels.front().a = a;
  for (std::size_t l = 0; l < m.levels.size(); ++l) {
    Impl::Level& L = m.levels[l];
    L.inv_diag = Impl::InverseDiagonal(L.a);
    if (l + 1 < m.levels.size()) m.levels[l + 1].a = Impl::Galerkin(L.a, L.agg, L.n_coarse);
  }
  m.FactorCoarsest();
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
  Eigen::VectorXd r = b - a * x;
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
    ap = a * p;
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
