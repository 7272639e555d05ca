// Aggregation-AMG preconditioned CG (pressure_amg.hpp) against a direct
// sparse Cholesky solve, and the flow solver with either pressure solver.
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <cmath>
#include <cstdio>

#include "demcal/cfd/pressure_amg.hpp"
#include "demcal/cfd/solver.hpp"

namespace {
using namespace demcal::cfd;

// 3D 7-point Laplacian with variable coefficients (a factor 100 contrast, as
// a packed bed against a freeboard) on an irregular set of cells (a ball), a
// Dirichlet row at the top: symmetric positive definite. The AMG-CG solution
// must match SimplicialLDLT to the CG tolerance, in far fewer iterations than
// the unknowns' count would need without multigrid.
TEST(PressureAmg, MatchesADirectSolveOnAVariableCoefficientBall) {
  const int n = 24;
  std::vector<int> id(n * n * n, -1);
  std::vector<std::array<int, 3>> ijk;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const double x = i - 11.5, y = j - 11.5, z = k - 11.5;
        if (x * x + y * y + z * z < 12.0 * 12.0) {
          id[i + n * (j + n * k)] = static_cast<int>(ijk.size());
          ijk.push_back({i, j, k});
        }
      }
  const int m = static_cast<int>(ijk.size());
  auto coef = [](int k) { return k < 10 ? 0.01 : 1.0; };
  std::vector<Eigen::Triplet<double>> t;
  Eigen::VectorXd diag = Eigen::VectorXd::Zero(m);
  for (int u = 0; u < m; ++u) {
    const auto [i, j, k] = ijk[u];
    const int nb[3][3] = {{i + 1, j, k}, {i, j + 1, k}, {i, j, k + 1}};
    for (const auto& q : nb) {
      if (q[0] >= n || q[1] >= n || q[2] >= n) continue;
      const int v = id[q[0] + n * (q[1] + n * q[2])];
      if (v < 0) continue;
      const double c = std::sqrt(coef(k) * coef(q[2]));
      t.emplace_back(u, v, -c);
      t.emplace_back(v, u, -c);
      diag[u] += c;
      diag[v] += c;
    }
    if (k >= 21) diag[u] += 2.0;  // Dirichlet contact near the top
  }
  for (int u = 0; u < m; ++u) t.emplace_back(u, u, diag[u]);
  Eigen::SparseMatrix<double> a(m, m);
  a.setFromTriplets(t.begin(), t.end());
  Eigen::VectorXd b(m);
  for (int u = 0; u < m; ++u) b[u] = std::sin(0.3 * ijk[u][0]) + 0.1 * ijk[u][2];
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(a);
  ASSERT_EQ(ldlt.info(), Eigen::Success);
  const Eigen::VectorXd exact = ldlt.solve(b);

  AggregationAmg amg;
  amg.Setup(a, ijk);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(m);
  const PcgReport r = amg.Solve(a, b, x, 1e-10, 500);
  const double err = (x - exact).norm() / exact.norm();
  std::printf("[ measured ] AMG-CG on %d unknowns, %d levels: %d iterations, residual %.2e, error vs LDLT %.2e\n", m,
              amg.levels(), r.iterations, r.relative_residual, err);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.relative_residual, 1e-10);
  EXPECT_LT(err, 1e-7);
  EXPECT_LT(r.iterations, 40);
  EXPECT_GE(amg.levels(), 3);

  // A stale hierarchy (built for another matrix) still converges to the new
  // matrix's solution.
  Eigen::SparseMatrix<double> a2 = a;
  for (int u = 0; u < m; ++u) a2.coeffRef(u, u) *= 1.3;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt2(a2);
  const Eigen::VectorXd exact2 = ldlt2.solve(b);
  Eigen::VectorXd x2 = Eigen::VectorXd::Zero(m);
  const PcgReport r2 = amg.Solve(a2, b, x2, 1e-10, 500);
  EXPECT_TRUE(r2.converged);
  EXPECT_LT((x2 - exact2).norm() / exact2.norm(), 1e-7);
}

// The same single-phase flow (a cylinder with an inlet) solved with ic_cg
// and amg_cg to 1e-10: the pressure and velocity fields agree to 1e-7 of
// their ranges, i.e. the choice of pressure solver does not change results.
TEST(PressureAmg, FlowSolverGivesTheSameFieldWithEitherPressureSolver) {
  auto run = [](const char* ps) {
    SolverOptions so;
    so.density_kg_m3 = 1.2;
    so.viscosity_pa_s = 1.8e-5;
    so.inlet_velocity_m_s = 0.5;
    so.pressure_solver = ps;
    FlowSolver s(Grid::Covering(RevolutionProfile::Cylinder(0.02, 0.0, 0.12), 0.004), so);
    for (int i = 0; i < 30; ++i) s.Step(2e-4);
    return s;
  };
  const FlowSolver a = run("ic_cg"), b = run("amg_cg");
  double pr = 0, dp = 0, wr = 0, dw = 0;
  for (std::size_t c = 0; c < a.pressure().size(); ++c) {
    pr = std::max(pr, std::abs(a.pressure()[c]));
    dp = std::max(dp, std::abs(a.pressure()[c] - b.pressure()[c]));
  }
  const auto& wa = a.velocity(Axis::kZ);
  const auto& wb = b.velocity(Axis::kZ);
  for (std::size_t f = 0; f < wa.size(); ++f) {
    wr = std::max(wr, std::abs(wa[f]));
    dw = std::max(dw, std::abs(wa[f] - wb[f]));
  }
  std::printf("[ measured ] ic_cg vs amg_cg: max |dp| / max|p| = %.2e, max |dw| / max|w| = %.2e\n", dp / pr, dw / wr);
  EXPECT_LT(dp / pr, 1e-7);
  EXPECT_LT(dw / wr, 1e-7);
  SolverOptions bad;
  bad.density_kg_m3 = 1.2;
  bad.viscosity_pa_s = 1.8e-5;
  bad.pressure_solver = "multigrid";
  std::string err;
  EXPECT_FALSE(bad.IsValid(&err));
  EXPECT_NE(err.find("pressure_solver"), std::string::npos) << err;
}

}  // namespace
