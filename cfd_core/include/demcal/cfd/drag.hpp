// Fluid-particle drag laws for unresolved (volume-averaged) CFD-DEM.
//
// Contract (all SI units):
//   input  DragInput: local fluid (void) fraction eps in (0, 1], particle
//          diameter d [m], fluid density rho [kg/m3], dynamic viscosity
//          mu [Pa s], slip speed |u - v| [m/s] where u is the INTERSTITIAL
//          fluid velocity and v the particle velocity.
//   output beta_p [N s/m]: momentum-exchange coefficient PER PARTICLE, so that
//          the drag force on one particle is F_drag = beta_p (u - v).
//          This is the "model A" drag: it excludes the pressure-gradient
//          (buoyancy) force -V_p grad p, which the coupling adds separately.
//          The two-fluid (per unit volume) coefficient is
//          beta = beta_p (1 - eps) / V_p, V_p = pi d^3 / 6.
//   dimensionless drag F = F_drag / (3 pi mu d eps |u - v|)
//                        = beta_p / (3 pi mu d eps),
//          i.e. the drag normalised by Stokes drag at the SUPERFICIAL slip
//          velocity eps |u - v| (the normalisation of van der Hoef et al.
//          2005 and Beetstra et al. 2007; F -> 1 for a single sphere as
//          Re -> 0). It is returned for every law.
//   particle Reynolds number Re = eps rho d |u - v| / mu (superficial), the
//          one used by every law here unless stated otherwise.
//
// Each law is a plain function (usable in templated hot loops, no runtime
// switch) and is also wrapped in a DragLaw object selected by name.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace demcal::cfd {

struct DragInput {
  double fluid_fraction = 1.0;         // eps, (0, 1]
  double diameter_m = 0.0;             // d > 0
  double fluid_density_kg_m3 = 0.0;    // rho > 0
  double fluid_viscosity_pa_s = 0.0;   // mu > 0
  double slip_speed_m_s = 0.0;         // |u - v| >= 0
};

// Throws std::invalid_argument naming the field, its value and the rule.
void Validate(const DragInput& in);

// Re = eps rho d |u - v| / mu.
double ParticleReynolds(const DragInput& in);

// Single-sphere standard drag curve, Schiller & Naumann (1933), VDI Z. 77:318:
//   Cd = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, Cd = 0.44 for Re >= 1000.
// Re = rho d |u - v| / mu (no fluid fraction). Throws for Re <= 0.
double StandardDragCoefficient(double reynolds);
// Cd * Re of the same curve, finite at Re = 0 (= 24). Re >= 0.
double StandardDragCoefficientTimesRe(double reynolds);

// Terminal settling speed [m/s] of a single sphere in an unbounded quiescent
// fluid under gravity g [m/s2], from the balance
//   (rho_p - rho) V_p g = Cd(Re) (rho / 2) (pi d^2 / 4) w^2
// with Cd from StandardDragCoefficient (Schiller-Naumann / 0.44), solved by
// bracketed bisection on w (the curve is continuous to 0.2 % at Re = 1000).
// Throws if rho_p <= rho or any input is non-positive.
double TerminalSpeed_m_s(double diameter_m, double particle_density_kg_m3,
                          double fluid_density_kg_m3, double fluid_viscosity_pa_s,
                          double gravity_m_s2 = 9.81);

// ---- Laws: each returns beta_p [N s/m]. -------------------------------------

// Ergun (1952), Chem. Eng. Prog. 48:89, as the two-fluid coefficient of
// Gidaspow (1994) "Multiphase Flow and Fluidization" (Academic Press), ch. 5:
//   beta = 150 (1-eps)^2 mu / (eps d^2) + 1.75 (1-eps) rho |u-v| / d
//   beta_p = beta V_p / (1-eps)
// With F_pf = beta u in a fixed bed and model A, eps dp/dz = -beta u gives
// Ergun's pressure drop in superficial velocity U = eps u.
double BetaPErgun(const DragInput& in);

// Wen & Yu (1966), Chem. Eng. Prog. Symp. Ser. 62:100, in the form of
// Gidaspow (1994):
//   beta = 3/4 Cd eps (1-eps) rho |u-v| / d * eps^-2.65,
//   Cd = 24/Re (1 + 0.15 Re^0.687) for Re < 1000, 0.44 for Re >= 1000,
//   Re = eps rho d |u-v| / mu;   beta_p = beta V_p / (1-eps).
double BetaPWenYu(const DragInput& in);

// Gidaspow (1994), as used by the reference paper (Gidaspow, Bezburuah &
// Ding 1992, Fluidization VII, pp. 75-82): Ergun for eps <= 0.8, Wen-Yu for
// eps > 0.8 (discontinuous at 0.8, as in the original).
double BetaPGidaspow(const DragInput& in);

// Di Felice (1994), Int. J. Multiphase Flow 20:153 (voidage function):
//   F_drag = Cd (rho/2) (pi d^2/4) eps^2 |u-v| (u-v) eps^-chi,
//   Cd = (0.63 + 4.8 / sqrt(Re))^2   (Dallavalle),
//   chi = 3.7 - 0.65 exp(-(1.5 - log10 Re)^2 / 2),  Re = eps rho d |u-v| / mu.
//   beta_p = Cd (rho/2) (pi d^2/4) eps^(2-chi) |u-v|.
// At Re -> 0, chi -> 3.7 and Cd Re -> 4.8^2 (finite beta_p).
double BetaPDiFelice(const DragInput& in);

// Beetstra, van der Hoef & Kuipers (2007), AIChE J. 53:489, Eq. (16)
// (monodisperse), phi = 1 - eps, Re = eps rho d |u-v| / mu:
//   F = 10 phi / eps^2 + eps^2 (1 + 1.5 sqrt(phi))
//     + 0.413 Re / (24 eps^2) * (1/eps + 3 eps phi + 8.4 Re^-0.343)
//                              / (1 + 10^(3 phi) Re^-(1 + 4 phi)/2)
//   beta_p = 3 pi mu d eps F    (F normalises the model-A drag by Stokes drag
//                                at the superficial velocity; as in
//                                CFDEMcoupling BeetstraDrag and OpenFOAM's
//                                Beetstra model, K = 18 mu eps phi F / d^2).
// At eps = 1 and Re -> 0, F = 1 (Stokes).
double BetaPBeetstra(const DragInput& in);

// Koch & Hill (2001), Annu. Rev. Fluid Mech. 33:619 (fits of Hill, Koch &
// Ladd 2001, J. Fluid Mech. 448:213 and 448:243), in the form used by van
// Buijtenen et al. (2011), Chem. Eng. Sci. 66:2368 and CFDEMcoupling
// KochHillDrag, phi = 1 - eps, Re = eps rho d |u-v| / mu (diameter based):
//   F0 = (1 + 3 sqrt(phi/2) + 135/64 phi ln phi + 16.14 phi)
//        / (1 + 0.681 phi - 8.48 phi^2 + 8.16 phi^3)     for phi < 0.4
//   F0 = 10 phi / eps^3                                   for phi >= 0.4
//   F3 = 0.0673 + 0.212 phi + 0.0232 / eps^5
//   F_KH = F0 + 0.5 F3 Re  (the 1/2: Koch & Hill's Re uses the radius)
// F_KH normalises the TOTAL fluid-particle force; the model-A drag is eps
// times it, so the dimensionless drag here is F = eps F_KH and
//   beta_p = 3 pi mu d eps^2 F_KH   (MFiX: beta = 18 mu eps^2 phi F_KH / d^2).
// Defined for phi > 0 (the phi ln phi term); at phi = 0 exactly the limit
// phi ln phi -> 0 is used (F0 = 1).
double BetaPKochHill(const DragInput& in);

// F = beta_p / (3 pi mu d eps).
double DimensionlessDrag(double beta_p, const DragInput& in);

// ---- Runtime selection --------------------------------------------------------

class DragLaw {
 public:
  virtual ~DragLaw() = default;
  virtual std::string_view name() const = 0;
  virtual std::string_view reference() const = 0;
  // beta_p [N s/m], F_drag = beta_p (u - v). Validates the input.
  virtual double CoefficientPerParticle(const DragInput& in) const = 0;
  // F = F_drag / (3 pi mu d eps |u - v|).
  double Dimensionless(const DragInput& in) const;
  // Two-fluid coefficient per unit volume beta = beta_p (1 - eps) / V_p
  // [N s/m4].
  double CoefficientPerVolume(const DragInput& in) const;
};

// The registry (drag.cpp): one row per law, in the order of the name list.
struct DragLawInfo {
  std::string_view name;
  std::string_view reference;
  double (*beta_p)(const DragInput&);  // N s/m, F_drag = beta_p (u - v)
};
const std::vector<DragLawInfo>& DragLawTable();
// Valid names: the table's ("gidaspow", "wen_yu", "ergun", "di_felice",
// "beetstra", "koch_hill"). Throws std::invalid_argument listing them on an
// unknown name.
std::unique_ptr<DragLaw> MakeDragLaw(std::string_view name);
std::vector<std::string> DragLawNames();

}  // namespace demcal::cfd
