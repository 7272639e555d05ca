// GCI arithmetic (Celik et al. 2008, J. Fluids Eng. 130, 078001) on
// manufactured sequences whose order and limit are known exactly.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "demcal/cfd/grid_convergence.hpp"

namespace {
using demcal::cfd::CelikGci;

double Phi(double h, double p) { return 2.0 + 0.7 * std::pow(h, p); }  // phi0 = 2, C = 0.7

TEST(GridConvergence, RecoversKnownOrderAndLimitWithConstantRatio) {
  const double h1 = 0.004, h2 = 0.006, h3 = 0.009;  // r = 1.5 both pairs
  for (double p : {1.0, 1.5, 2.0}) {
    const auto g = CelikGci(h1, h2, h3, Phi(h1, p), Phi(h2, p), Phi(h3, p));
    EXPECT_EQ(g.convergence, "monotonic");
    EXPECT_TRUE(g.order_converged);
    EXPECT_NEAR(g.observed_order, p, 1e-9);
    EXPECT_NEAR(g.extrapolated, 2.0, 1e-12);
    EXPECT_NEAR(g.asymptotic_ratio, 1.0, 1e-9);
    // e_ext21 = |phi1 - phi0| / phi0 exactly; GCI = 1.25 e_a21/(r^p - 1) = 1.25 C h1^p / phi1.
    EXPECT_NEAR(g.extrapolated_relative_error, 0.7 * std::pow(h1, p) / 2.0, 1e-12);
    EXPECT_NEAR(g.gci_fine, 1.25 * 0.7 * std::pow(h1, p) / Phi(h1, p), 1e-12);
  }
}

TEST(GridConvergence, RecoversKnownOrderWithUnequalRatiosByFixedPointIteration) {
  const double h1 = 0.005, h2 = 0.0068, h3 = 0.0105;  // r21 = 1.36, r32 = 1.544
  const double p = 1.7;
  const auto g = CelikGci(h1, h2, h3, Phi(h1, p), Phi(h2, p), Phi(h3, p));
  EXPECT_TRUE(g.order_converged);
  EXPECT_GT(g.order_iterations, 2);  // q(p) != 0: the iteration is needed
  EXPECT_NEAR(g.observed_order, p, 1e-8);
  EXPECT_NEAR(g.extrapolated, 2.0, 1e-10);
  EXPECT_NEAR(g.asymptotic_ratio, 1.0, 1e-8);
}

TEST(GridConvergence, DecreasingSequenceAndNegativeValues) {
  // phi = -3 - 0.2 h^2: converging from below, negative response.
  const double h1 = 1, h2 = 1.4, h3 = 2;
  auto f = [](double h) { return -3.0 - 0.2 * h * h; };
  const auto g = CelikGci(h1, h2, h3, f(h1), f(h2), f(h3));
  EXPECT_EQ(g.convergence, "monotonic");
  EXPECT_NEAR(g.observed_order, 2.0, 1e-8);
  EXPECT_NEAR(g.extrapolated, -3.0, 1e-10);
}

TEST(GridConvergence, OscillatoryConvergenceIsReportedAsSuch) {
  // phi = 1 + C (-1)^k h^p alternates about the limit: eps32/eps21 < 0.
  const double h1 = 1, h2 = 1.5, h3 = 2.25, p = 2;
  const auto g = CelikGci(h1, h2, h3, 1 + 0.1 * std::pow(h1, p), 1 - 0.1 * std::pow(h2, p), 1 + 0.1 * std::pow(h3, p));
  EXPECT_EQ(g.convergence, "oscillatory");
  EXPECT_LT(g.convergence_ratio, 0.0);
  EXPECT_TRUE(std::isfinite(g.observed_order));  // Celik's s = -1 branch still gives a number
}

TEST(GridConvergence, DivergenceAndBadInput) {
  const auto g = CelikGci(1, 2, 4, 1.0, 1.5, 1.6);  // the fine pair differs more than the coarse pair
  EXPECT_EQ(g.convergence, "divergent");
  EXPECT_GE(g.convergence_ratio, 1.0);
  EXPECT_THROW(CelikGci(2, 1, 4, 1, 1, 1), std::invalid_argument);
  EXPECT_THROW(CelikGci(1, 2, 4, 1, NAN, 1), std::invalid_argument);
  const auto e = CelikGci(1, 2, 4, 5, 5, 5);
  EXPECT_EQ(e.convergence, "exact");
  EXPECT_DOUBLE_EQ(e.extrapolated, 5.0);
}

}  // namespace
