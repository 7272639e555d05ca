// Standard k-epsilon turbulence model: constants, log-law wall functions and
// inlet values (used by FlowSolver when SolverOptions::turbulence_model is
// "k_epsilon"; see solver.hpp for the discretised equations).
//
// Model: Launder & Spalding (1974), "The numerical computation of turbulent
// flows", Comput. Methods Appl. Mech. Eng. 3, 269-289:
//   mu_t = rho C_mu k^2 / epsilon
//   volume-averaged ("model A" gas phase, eps_f = fluid fraction), as used in
//   CFD-DEM with a k-epsilon gas (e.g. Chu & Yu 2008, Powder Technol. 179,
//   104; averaging of Zhou et al. 2010, J. Fluid Mech. 661, 482):
//   d(eps_f rho k)/dt + div(eps_f rho u k) = div(eps_f (mu + mu_t/sigma_k) grad k)
//                                            + eps_f (P_k - rho epsilon)
//   d(eps_f rho e)/dt + div(eps_f rho u e) = div(eps_f (mu + mu_t/sigma_e) grad e)
//                                            + eps_f (e/k) (C1 P_k - C2 rho e)
//   P_k = mu_t |S|^2, |S|^2 = 2 S:S, S = (grad u + grad u^T)/2.
//   No particle source terms (turbulence modulation by the particles is
//   not modelled).
// Constants: C_mu 0.09, C1 1.44, C2 1.92, sigma_k 1.0, sigma_e 1.3 (Launder &
// Spalding 1974).
//
// Wall functions (Launder & Spalding 1974): log law
//   U / u* = ln(E y*) / kappa,  u* = C_mu^1/4 k_P^1/2,  y* = rho u* y / mu,
//   kappa 0.41, E 9.8, so the wall shear stress is
//   tau_w = rho C_mu^1/4 k_P^1/2 kappa U_P / ln(E y*),
//   and in the wall cell  P_k = tau_w C_mu^1/4 k_P^1/2 / (kappa y_P),
//   epsilon_P = C_mu^3/4 k_P^3/2 / (kappa y_P).
// With cut cells a node can sit arbitrarily close to the wall; y* is
// therefore limited from below by y*_lam = 11.225 (the log-law / sublayer
// intersection), the "scalable wall function" limiter of Grotjans & Menter
// (1998, Proc. 4th ECCOMAS CFD Conf., 1112-1117): a node closer than that is
// treated as lying at the edge of the viscous sublayer.
//
// Inlet (common engineering practice, e.g. the ANSYS Fluent user's guide,
// "turbulence intensity and length scale"): k = 3/2 (I U)^2,
// epsilon = C_mu^3/4 k^3/2 / l.
#pragma once

#include <algorithm>
#include <cmath>

namespace demcal::cfd::turbulence {

// Launder & Spalding (1974): model and wall-function constants.
inline constexpr double kCmu = 0.09;
inline constexpr double kC1 = 1.44;
inline constexpr double kC2 = 1.92;
inline constexpr double kSigmaK = 1.0;
inline constexpr double kSigmaEps = 1.3;
inline constexpr double kKappa = 0.41;
inline constexpr double kE = 9.8;
inline constexpr double kYStarLam = 11.225;  // solution of y* = ln(E y*)/kappa
// Floors (m2/s2, m2/s3): keep k and epsilon strictly positive where the flow
// brings none (zero inlet velocity); far below any resolved value.
inline constexpr double kMinK = 1e-12;
inline constexpr double kMinEpsilon = 1e-14;

// Friction-velocity scale u* = C_mu^1/4 k^1/2 [m/s].
inline double WallVelocityScale(double k_m2_s2) { return std::pow(kCmu, 0.25) * std::sqrt(std::max(k_m2_s2, 0.0)); }
// y* = rho u* y / mu, limited below by y*_lam (scalable wall function).
inline double WallYStar(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m) {
  return std::max(rho_kg_m3 * WallVelocityScale(k_m2_s2) * y_m / mu_pa_s, kYStarLam);
}
// Effective wall distance y_e = y*_e mu / (rho u*) >= y [m] (y itself when y* >= y*_lam).
inline double WallEffectiveDistance(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m) {
  const double us = WallVelocityScale(k_m2_s2);
  return us > 0.0 ? std::max(y_m, kYStarLam * mu_pa_s / (rho_kg_m3 * us)) : y_m;
}
// tau_w / U_P = rho u* kappa / ln(E y*) [Pa s/m] (log law, Launder & Spalding 1974).
inline double WallShearPerVelocity(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m) {
  return rho_kg_m3 * WallVelocityScale(k_m2_s2) * kKappa / std::log(kE * WallYStar(rho_kg_m3, mu_pa_s, k_m2_s2, y_m));
}
// Wall viscosity mu_w [Pa s] such that mu_w U_P / y = tau_w; equals
// mu y* kappa / ln(E y*) for y* >= y*_lam.
inline double WallViscosity_pa_s(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m) {
  return WallShearPerVelocity(rho_kg_m3, mu_pa_s, k_m2_s2, y_m) * y_m;
}
// epsilon in a wall cell: C_mu^3/4 k^3/2 / (kappa y_e) [m2/s3].
inline double WallDissipation(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m) {
  const double k = std::max(k_m2_s2, 0.0);
  return std::pow(kCmu, 0.75) * k * std::sqrt(k) / (kKappa * WallEffectiveDistance(rho_kg_m3, mu_pa_s, k, y_m));
}
// k production in a wall cell: tau_w u* / (kappa y_e) [W/m3].
inline double WallProduction(double rho_kg_m3, double mu_pa_s, double k_m2_s2, double y_m, double u_tangential_m_s) {
  const double tau = WallShearPerVelocity(rho_kg_m3, mu_pa_s, k_m2_s2, y_m) * std::abs(u_tangential_m_s);
  return tau * WallVelocityScale(k_m2_s2) / (kKappa * WallEffectiveDistance(rho_kg_m3, mu_pa_s, k_m2_s2, y_m));
}
// Inlet values from intensity I and length scale l.
inline double InletK(double intensity, double speed_m_s) {
  const double k = 1.5 * intensity * intensity * speed_m_s * speed_m_s;
  return std::max(k, kMinK);
}
inline double InletEpsilon(double k_m2_s2, double length_m) {
  return std::max(std::pow(kCmu, 0.75) * k_m2_s2 * std::sqrt(k_m2_s2) / length_m, kMinEpsilon);
}

// Exact decay of homogeneous turbulence under the model (no mean strain):
// dk/dt = -e, de/dt = -C2 e^2/k  =>  k = k0 (1 + t/tau)^-n, e = e0 (1 + t/tau)^-(n+1),
// n = 1/(C2 - 1), tau = n k0/e0.
struct DecaySolution {
  double k_m2_s2, epsilon_m2_s3;
};
inline DecaySolution HomogeneousDecay(double k0, double e0, double t_s) {
  const double n = 1.0 / (kC2 - 1.0), tau = n * k0 / e0;
  return {k0 * std::pow(1.0 + t_s / tau, -n), e0 * std::pow(1.0 + t_s / tau, -n - 1.0)};
}

}  // namespace demcal::cfd::turbulence
