// Drag laws against their published formulas, written out here a second time
// in a different shape: the expected drag FORCE on one particle is built from
// the drag coefficient / voidage function as printed in each paper, then
// divided by the slip speed and compared with beta_p to 1e-10 relative.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "demcal/cfd/drag.hpp"

namespace {

using demcal::cfd::DragInput;
constexpr double kPi = std::numbers::pi;
constexpr double kRel = 1e-10;

// Air-like fluid, 2.93 mm ABS spheres (the reference case).
constexpr double kD = 2.93e-3;
constexpr double kRho = 1.205;
constexpr double kMu = 1.81e-5;

// Input with the slip speed that gives particle Reynolds number
// Re = eps rho d |u-v| / mu.
DragInput at(double eps, double re) {
  DragInput in;
  in.fluid_fraction = eps;
  in.diameter_m = kD;
  in.fluid_density_kg_m3 = kRho;
  in.fluid_viscosity_pa_s = kMu;
  in.slip_speed_m_s = re * kMu / (eps * kRho * kD);
  return in;
}

double frontal_area() { return kPi * kD * kD / 4.0; }
double volume() { return kPi * kD * kD * kD / 6.0; }

void expect_rel(double actual, double expected) {
  EXPECT_NEAR(actual, expected, kRel * std::abs(expected)) << "expected " << expected;
}

// Expected beta_p from a force: beta_p = F_drag / |u-v|.
double beta_from_force(double force, const DragInput& in) { return force / in.slip_speed_m_s; }

// Ergun (1952): pressure drop per length of a fixed bed, superficial U:
//   dp/L = 150 mu (1-eps)^2 U/(eps^3 d^2) + 1.75 rho (1-eps) U^2/(eps^3 d).
// Model-A force per particle = eps dp/L / n, n = (1-eps)/V_p particles per m3.
double ergun_force(const DragInput& in) {
  const double eps = in.fluid_fraction;
  const double u_sup = eps * in.slip_speed_m_s;
  const double dp_per_l = 150.0 * kMu * std::pow(1 - eps, 2) * u_sup / (std::pow(eps, 3) * kD * kD) +
                          1.75 * kRho * (1 - eps) * u_sup * u_sup / (std::pow(eps, 3) * kD);
  return eps * dp_per_l * volume() / (1 - eps);
}

// Wen-Yu (1966): F = Cd (rho/2) A eps^2 ... written as F = 3/4 Cd rho |u-v|^2 V_p eps^-1.65 / d
// from the two-fluid beta = 3/4 Cd eps (1-eps) rho |u-v| eps^-2.65 / d.
double wen_yu_force(const DragInput& in) {
  const double re = in.fluid_fraction * kRho * kD * in.slip_speed_m_s / kMu;
  const double cd = re < 1000.0 ? 24.0 / re * (1.0 + 0.15 * std::pow(re, 0.687)) : 0.44;
  const double beta = 0.75 * cd * in.fluid_fraction * (1 - in.fluid_fraction) * kRho *
                      in.slip_speed_m_s / kD * std::pow(in.fluid_fraction, -2.65);
  // Force on one particle: beta |u-v| / n.
  return beta * in.slip_speed_m_s * volume() / (1 - in.fluid_fraction);
}

// Di Felice (1994): F = f0 eps^-chi, f0 = Cd rho/2 A U^2 at superficial U.
double di_felice_force(const DragInput& in) {
  const double u_sup = in.fluid_fraction * in.slip_speed_m_s;
  const double re = kRho * kD * u_sup / kMu;
  const double cd = std::pow(0.63 + 4.8 / std::sqrt(re), 2);
  const double chi = 3.7 - 0.65 * std::exp(-std::pow(1.5 - std::log10(re), 2) / 2.0);
  return cd * 0.5 * kRho * frontal_area() * u_sup * u_sup * std::pow(in.fluid_fraction, -chi);
}

// Beetstra et al. (2007) in solids fraction phi: F_drag = 3 pi mu d U F(phi, Re).
double beetstra_force(const DragInput& in) {
  const double phi = 1.0 - in.fluid_fraction;
  const double u_sup = in.fluid_fraction * in.slip_speed_m_s;
  const double re = kRho * kD * u_sup / kMu;
  const double f = 10 * phi / std::pow(1 - phi, 2) + std::pow(1 - phi, 2) * (1 + 1.5 * std::sqrt(phi)) +
                   0.413 * re / (24 * std::pow(1 - phi, 2)) *
                       ((1 / (1 - phi) + 3 * phi * (1 - phi) + 8.4 / std::pow(re, 0.343)) /
                        (1 + std::pow(10.0, 3 * phi) / std::pow(re, (1 + 4 * phi) / 2)));
  return 3 * kPi * kMu * kD * u_sup * f;
}

// Koch & Hill (2001): total force 3 pi mu d U (F0 + F3 Re_radius), model-A drag
// = eps times the total force; Re_radius = rho (d/2) U / mu.
double koch_hill_force(const DragInput& in) {
  const double phi = 1.0 - in.fluid_fraction;
  const double u_sup = in.fluid_fraction * in.slip_speed_m_s;
  const double re_radius = kRho * (kD / 2) * u_sup / kMu;
  const double f0 = phi < 0.4 ? (1 + 3 * std::sqrt(phi / 2) + 135.0 / 64.0 * phi * std::log(phi) + 16.14 * phi) /
                                    (1 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi * phi * phi)
                              : 10 * phi / std::pow(1 - phi, 3);
  const double f3 = 0.0673 + 0.212 * phi + 0.0232 / std::pow(1 - phi, 5);
  const double total = 3 * kPi * kMu * kD * u_sup * (f0 + f3 * re_radius);
  return (1 - phi) * total;
}

struct Point {
  double eps;
  double re;
};

void check_law(const std::string& name, double (*fn)(const DragInput&),
               double (*expected_force)(const DragInput&), std::initializer_list<Point> pts) {
  const auto law = demcal::cfd::MakeDragLaw(name);
  EXPECT_EQ(law->name(), name);
  for (const auto& p : pts) {
    SCOPED_TRACE(name + " eps=" + std::to_string(p.eps) + " Re=" + std::to_string(p.re));
    const DragInput in = at(p.eps, p.re);
    EXPECT_NEAR(demcal::cfd::ParticleReynolds(in), p.re, 1e-12 * p.re);
    const double expected = beta_from_force(expected_force(in), in);
    expect_rel(fn(in), expected);
    expect_rel(law->CoefficientPerParticle(in), expected);
    // Dimensionless drag F = F_drag / (3 pi mu d eps |u-v|).
    expect_rel(law->Dimensionless(in),
               expected_force(in) / (3 * kPi * kMu * kD * p.eps * in.slip_speed_m_s));
    // Per-volume coefficient beta = beta_p n, n = (1-eps)/V_p.
    expect_rel(law->CoefficientPerVolume(in), expected * (1 - p.eps) / volume());
  }
}

TEST(DragLaws, ErgunMatchesPackedBedPressureDrop) {
  check_law("ergun", demcal::cfd::BetaPErgun, ergun_force, {{0.40, 5.0}, {0.45, 150.0}, {0.7, 800.0}});
}

TEST(DragLaws, WenYuMatchesPublishedCdAndVoidageExponent) {
  check_law("wen_yu", demcal::cfd::BetaPWenYu, wen_yu_force, {{0.85, 0.5}, {0.95, 300.0}, {0.9, 2500.0}});
}

TEST(DragLaws, GidaspowIsErgunBelowPointEightAndWenYuAbove) {
  check_law("gidaspow", demcal::cfd::BetaPGidaspow, ergun_force, {{0.40, 2.0}, {0.6, 400.0}, {0.8, 50.0}});
  check_law("gidaspow", demcal::cfd::BetaPGidaspow, wen_yu_force,
            {{0.8000001, 50.0}, {0.9, 600.0}, {0.99, 1500.0}});
}

TEST(DragLaws, DiFeliceMatchesVoidageFunction) {
  check_law("di_felice", demcal::cfd::BetaPDiFelice, di_felice_force,
            {{0.45, 0.3}, {0.7, 31.6}, {0.95, 2000.0}});
}

TEST(DragLaws, BeetstraMatchesPublishedCorrelation) {
  check_law("beetstra", demcal::cfd::BetaPBeetstra, beetstra_force, {{0.4, 1.0}, {0.65, 100.0}, {0.9, 1000.0}});
}

TEST(DragLaws, KochHillMatchesPublishedCorrelation) {
  check_law("koch_hill", demcal::cfd::BetaPKochHill, koch_hill_force,
            {{0.45, 10.0}, {0.7, 100.0}, {0.95, 5.0}});
}

// Limits the papers state.
TEST(DragLaws, BeetstraAndKochHillReduceToStokesForASingleSphereAtZeroRe) {
  DragInput in = at(1.0, 1.0);
  in.slip_speed_m_s = 0.0;
  // Beetstra (2007): F(phi = 0, Re -> 0) = 1; Koch-Hill F0(phi -> 0) = 1.
  EXPECT_NEAR(demcal::cfd::MakeDragLaw("beetstra")->Dimensionless(in), 1.0, 1e-14);
  EXPECT_NEAR(demcal::cfd::MakeDragLaw("koch_hill")->Dimensionless(in), 1.0, 1e-14);
  // Wen-Yu and Ergun-free laws at Re -> 0 and eps = 1: Stokes drag 3 pi mu d.
  EXPECT_NEAR(demcal::cfd::BetaPWenYu(in), 3 * kPi * kMu * kD, 1e-12 * 3 * kPi * kMu * kD);
  // Beetstra's Re term vanishes as Re -> 0: continuity at small Re.
  DragInput small = at(0.6, 1e-9);
  DragInput zero = small;
  zero.slip_speed_m_s = 0.0;
  const double f_small = demcal::cfd::DimensionlessDrag(demcal::cfd::BetaPBeetstra(small), small);
  const double f_zero = demcal::cfd::DimensionlessDrag(demcal::cfd::BetaPBeetstra(zero), zero);
  EXPECT_NEAR(f_small, f_zero, 1e-6 * f_zero);
}

TEST(DragLaws, WenYuAtUnitFluidFractionIsTheStandardDragCurve) {
  for (double re : {0.1, 10.0, 999.0, 5000.0}) {
    const DragInput in = at(1.0, re);
    const double cd = demcal::cfd::StandardDragCoefficient(re);
    const double force = cd * 0.5 * kRho * frontal_area() * in.slip_speed_m_s * in.slip_speed_m_s;
    expect_rel(demcal::cfd::BetaPWenYu(in) * in.slip_speed_m_s, force);
  }
}

TEST(StandardDragCurve, SchillerNaumannBelowThousandAndNewtonAbove) {
  expect_rel(demcal::cfd::StandardDragCoefficient(1.0), 24.0 * 1.15);
  expect_rel(demcal::cfd::StandardDragCoefficient(100.0), 0.24 * (1 + 0.15 * std::pow(100.0, 0.687)));
  expect_rel(demcal::cfd::StandardDragCoefficient(2.0e4), 0.44);
  EXPECT_DOUBLE_EQ(demcal::cfd::StandardDragCoefficientTimesRe(0.0), 24.0);
  EXPECT_THROW(demcal::cfd::StandardDragCoefficient(0.0), std::invalid_argument);
}

TEST(StandardDragCurve, TerminalSpeedBalancesWeightAndDrag) {
  // ABS sphere, d = 2.93 mm, rho_p = 1053 kg/m3 in air: near 9 m/s (design note).
  const double rho_p = 1053.0;
  const double w = demcal::cfd::TerminalSpeed_m_s(kD, rho_p, kRho, kMu, 9.81);
  const double re = kRho * kD * w / kMu;
  const double drag = demcal::cfd::StandardDragCoefficient(re) * 0.5 * kRho * frontal_area() * w * w;
  const double net_weight = (rho_p - kRho) * volume() * 9.81;
  EXPECT_NEAR(drag, net_weight, 1e-10 * net_weight);
  EXPECT_GT(w, 8.0);
  EXPECT_LT(w, 10.0);
  EXPECT_THROW(demcal::cfd::TerminalSpeed_m_s(kD, 1.0, kRho, kMu), std::invalid_argument);
}

TEST(DragLawFactory, UnknownNameListsTheValidNames) {
  try {
    (void)demcal::cfd::MakeDragLaw("syamlal");
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("syamlal"), std::string::npos);
    for (const auto& n : demcal::cfd::DragLawNames()) EXPECT_NE(msg.find(n), std::string::npos) << n;
  }
  for (const auto& n : demcal::cfd::DragLawNames()) EXPECT_EQ(demcal::cfd::MakeDragLaw(n)->name(), n);
}

TEST(DragLawInput, BadInputThrowsNamingTheField) {
  DragInput in = at(0.5, 10.0);
  in.fluid_fraction = 1.3;
  try {
    (void)demcal::cfd::BetaPGidaspow(in);
    FAIL() << "no throw";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fluid_fraction = 1.3"), std::string::npos) << e.what();
  }
  in = at(0.5, 10.0);
  in.fluid_viscosity_pa_s = 0.0;
  EXPECT_THROW((void)demcal::cfd::BetaPBeetstra(in), std::invalid_argument);
  in = at(0.5, 10.0);
  in.slip_speed_m_s = -1.0;
  EXPECT_THROW((void)demcal::cfd::BetaPKochHill(in), std::invalid_argument);
}

}  // namespace
