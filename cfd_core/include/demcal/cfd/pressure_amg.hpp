// Aggregation multigrid preconditioned conjugate gradients for the pressure
// equation of FlowSolver (symmetric positive definite, 7-point, cut cells).
//
// Why: in a CFD-DEM run the pressure matrix changes every fluid step (the
// fluid fraction and the implicit drag enter it), so an incomplete Cholesky
// preconditioner is refactorised (and reordered) every step, and it still
// needs 70-110 CG iterations on the spouted-bed grid (docs/performance.md).
// A multigrid preconditioner needs a number of iterations that hardly grows
// with the grid size.
//
// Method: unsmoothed aggregation on the grid's geometry. Level 0 is the
// matrix A; the unknowns of level l+1 are the 2 x 2 x 2 blocks of level l's
// (i, j, k) cell coordinates (only blocks that hold an unknown exist), P_l is
// the piecewise-constant prolongation (P(u, block(u)) = 1), and
// A_{l+1} = P_l^T A_l P_l (Galerkin). Coarsening stops below
// `coarsest_size` unknowns, where a sparse Cholesky (Eigen SimplicialLDLT)
// solves exactly. One preconditioner application is a V-cycle with
// `sweeps` forward Gauss-Seidel sweeps before and as many backward sweeps
// after the coarse correction (so the preconditioner is symmetric, as CG
// needs), and the coarse correction multiplied by `coarse_scale`
// (over-correction, which compensates the energy lost by piecewise-constant
// prolongation; Braess 1995, "Towards algebraic multigrid for elliptic
// problems of second order", Computing 55, 379; Notay's AGMG uses the same
// idea).
//
// References: Vanek, Mandel & Brezina (1996), Computing 56, 179 (aggregation
// multigrid); Saad (2003), Iterative Methods for Sparse Linear Systems,
// ch. 6.7 (preconditioned CG) and ch. 13 (multigrid).
//
// The preconditioner may be older than the matrix: CG converges to the
// solution of the matrix passed to Solve() whatever preconditioner it uses
// (only the iteration count depends on how close it is).
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <array>
#include <memory>
#include <vector>

namespace demcal::cfd {

struct AmgOptions {
  int coarsest_size = 400;    // direct solve below this many unknowns
  int sweeps = 1;             // Gauss-Seidel sweeps before and after
  double coarse_scale = 1.6;  // over-correction factor of the coarse correction (1: none)
};

struct PcgReport {
  int iterations = 0;
  double relative_residual = 0.0;  // |b - A x| / |b|
  bool converged = false;
};

class AggregationAmg {
 public:
  AggregationAmg();
  ~AggregationAmg();
  AggregationAmg(AggregationAmg&&) noexcept;
  AggregationAmg& operator=(AggregationAmg&&) noexcept;

  // Builds the hierarchy of `a` (symmetric positive definite; both triangles
  // stored). `ijk[u]` are the integer grid coordinates of unknown u. Throws
  // std::invalid_argument on size mismatch, std::runtime_error if the coarse
  // factorisation fails.
  void Setup(const Eigen::SparseMatrix<double>& a, const std::vector<std::array<int, 3>>& ijk,
             AmgOptions options = {});
  // Recomputes the Galerkin operators of a new matrix with the same sparsity
  // pattern and unknowns (the aggregates are kept).
  void Refresh(const Eigen::SparseMatrix<double>& a);
  bool ready() const;
  int levels() const;
  int size(int level) const;

  // z = M^-1 r (one V-cycle).
  void Apply(const Eigen::VectorXd& r, Eigen::VectorXd& z) const;

  // Preconditioned CG on `a` (the matrix to solve, which may differ from the
  // one the hierarchy was built for) from the guess in x; stops when
  // |b - A x| <= tolerance |b| or after max_iterations.
  PcgReport Solve(const Eigen::SparseMatrix<double>& a, const Eigen::VectorXd& b, Eigen::VectorXd& x,
                  double tolerance, int max_iterations) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace demcal::cfd
