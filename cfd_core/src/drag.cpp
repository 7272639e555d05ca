// Drag laws: see drag.hpp for the contract and the references of each form.
#include "demcal/cfd/drag.hpp"
#include "demcal/dem/contact_math.hpp"
#include "demcal/dem/types.hpp"
#include "format_number.hpp"

#include <cmath>
#include <numbers>
#include <sstream>
#include <stdexcept>

namespace demcal::cfd {
namespace {

using dem::kPi;
// Ergun (1952) constants.
constexpr double kErgunViscous = 150.0;
constexpr double kErgunInertial = 1.75;
// Gidaspow (1994) switch between Ergun and Wen-Yu.
constexpr double kGidaspowSwitchFluidFraction = 0.8;
// Wen-Yu (1966) voidage exponent.
constexpr double kWenYuExponent = -2.65;

using internal::fmt;

[[noreturn]] void fail(const std::string& field, double value, const std::string& rule) {
  throw std::invalid_argument("drag input: " + field + " = " + fmt(value) + "; " + rule);
}

double particle_volume(double d) { return kPi * d * d * d / 6.0; }

// Cd Re of Schiller-Naumann / Newton (finite at Re = 0): the one copy in
// dem/contact_math.hpp, shared with the DEM's ambient air.
double cd_re_schiller_naumann(double re) { return dem::StandardDragCoefficientTimesRe(re); }

}  // namespace

void Validate(const DragInput& in) {
  if (!(in.fluid_fraction > 0.0 && in.fluid_fraction <= 1.0))
    fail("fluid_fraction", in.fluid_fraction, "must be in (0, 1]");
  if (!(in.diameter_m > 0.0) || !std::isfinite(in.diameter_m))
    fail("diameter_m", in.diameter_m, "must be finite and > 0");
  if (!(in.fluid_density_kg_m3 > 0.0) || !std::isfinite(in.fluid_density_kg_m3))
    fail("fluid_density_kg_m3", in.fluid_density_kg_m3, "must be finite and > 0");
  if (!(in.fluid_viscosity_pa_s > 0.0) || !std::isfinite(in.fluid_viscosity_pa_s))
    fail("fluid_viscosity_pa_s", in.fluid_viscosity_pa_s, "must be finite and > 0");
  if (!(in.slip_speed_m_s >= 0.0) || !std::isfinite(in.slip_speed_m_s))
    fail("slip_speed_m_s", in.slip_speed_m_s, "must be finite and >= 0");
}

double ParticleReynolds(const DragInput& in) {
  return in.fluid_fraction * in.fluid_density_kg_m3 * in.diameter_m * in.slip_speed_m_s /
         in.fluid_viscosity_pa_s;
}

double StandardDragCoefficient(double reynolds) {
  if (!(reynolds > 0.0) || !std::isfinite(reynolds))
    fail("reynolds", reynolds, "must be finite and > 0");
  return cd_re_schiller_naumann(reynolds) / reynolds;
}

double StandardDragCoefficientTimesRe(double reynolds) {
  if (!(reynolds >= 0.0) || !std::isfinite(reynolds))
    fail("reynolds", reynolds, "must be finite and >= 0");
  return cd_re_schiller_naumann(reynolds);
}

double TerminalSpeed_m_s(double d, double rho_p, double rho, double mu, double g) {
  if (!(d > 0.0)) fail("diameter_m", d, "must be > 0");
  if (!(rho > 0.0)) fail("fluid_density_kg_m3", rho, "must be > 0");
  if (!(mu > 0.0)) fail("fluid_viscosity_pa_s", mu, "must be > 0");
  if (!(g > 0.0)) fail("gravity_m_s2", g, "must be > 0");
  if (!(rho_p > rho))
    fail("particle_density_kg_m3", rho_p, "must exceed the fluid density " + fmt(rho));
  // Net weight minus drag as a function of w; increasing drag in w.
  const double net_weight = (rho_p - rho) * particle_volume(d) * g;
  auto residual = [&](double w) {
    const double re = rho * d * w / mu;
    // Drag = Cd rho/2 (pi d^2/4) w^2 = (Cd Re) mu/(rho d) rho/2 (pi d^2/4) w.
    const double drag = cd_re_schiller_naumann(re) * mu * kPi * d * w / 8.0;
    return net_weight - drag;
  };
  double lo = 0.0;
  double hi = net_weight / (3.0 * kPi * mu * d);  // Stokes speed: an upper bound
  while (residual(hi) > 0.0) hi *= 2.0;
  for (int it = 0; it < 200 && (hi - lo) > 1e-14 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (residual(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

double BetaPErgun(const DragInput& in) {
  Validate(in);
  const double eps = in.fluid_fraction;
  const double phi = 1.0 - eps;
  const double d = in.diameter_m;
  // beta V_p / phi with beta = 150 phi^2 mu/(eps d^2) + 1.75 phi rho |u-v|/d.
  const double per_solid = kErgunViscous * phi * in.fluid_viscosity_pa_s / (eps * d * d) +
                           kErgunInertial * in.fluid_density_kg_m3 * in.slip_speed_m_s / d;
  return per_solid * particle_volume(d);
}

double BetaPWenYu(const DragInput& in) {
  Validate(in);
  const double eps = in.fluid_fraction;
  const double d = in.diameter_m;
  const double re = ParticleReynolds(in);
  // 3/4 Cd eps rho |u-v| / d eps^-2.65 V_p, with rho |u-v| = Re mu / (eps d).
  const double cd_re = cd_re_schiller_naumann(re);
  return 0.75 * cd_re * in.fluid_viscosity_pa_s / (d * d) * std::pow(eps, kWenYuExponent) *
         particle_volume(d);
}

double BetaPGidaspow(const DragInput& in) {
  Validate(in);
  return in.fluid_fraction <= kGidaspowSwitchFluidFraction ? BetaPErgun(in) : BetaPWenYu(in);
}

double BetaPDiFelice(const DragInput& in) {
  Validate(in);
  const double eps = in.fluid_fraction;
  const double d = in.diameter_m;
  const double mu = in.fluid_viscosity_pa_s;
  const double re = ParticleReynolds(in);
  // chi -> 3.7 as Re -> 0 (exp(-inf) = 0).
  const double chi =
      re > 0.0 ? 3.7 - 0.65 * std::exp(-0.5 * std::pow(1.5 - std::log10(re), 2)) : 3.7;
  // Cd Re = (0.63 sqrt(Re) + 4.8)^2 (Dallavalle).
  const double cd_re = std::pow(0.63 * std::sqrt(re) + 4.8, 2);
  // Cd rho/2 pi d^2/4 eps^(2-chi) |u-v| with rho |u-v| = Re mu/(eps d).
  return cd_re * mu / (eps * d) * 0.5 * kPi * d * d / 4.0 * std::pow(eps, 2.0 - chi);
}

double BetaPBeetstra(const DragInput& in) {
  Validate(in);
  const double eps = in.fluid_fraction;
  const double phi = 1.0 - eps;
  const double re = ParticleReynolds(in);
  const double eps2 = eps * eps;
  double f = 10.0 * phi / eps2 + eps2 * (1.0 + 1.5 * std::sqrt(phi));
  if (re > 0.0) {
    const double num = 1.0 / eps + 3.0 * eps * phi + 8.4 * std::pow(re, -0.343);
    const double den = 1.0 + std::pow(10.0, 3.0 * phi) * std::pow(re, -0.5 * (1.0 + 4.0 * phi));
    f += 0.413 * re / (24.0 * eps2) * num / den;
  }
  return 3.0 * kPi * in.fluid_viscosity_pa_s * in.diameter_m * eps * f;
}

double BetaPKochHill(const DragInput& in) {
  Validate(in);
  const double eps = in.fluid_fraction;
  const double phi = 1.0 - eps;
  const double re = ParticleReynolds(in);
  double f0 = 0.0;
  if (phi < 0.4) {
    const double phi_ln_phi = phi > 0.0 ? phi * std::log(phi) : 0.0;
    f0 = (1.0 + 3.0 * std::sqrt(phi / 2.0) + 135.0 / 64.0 * phi_ln_phi + 16.14 * phi) /
         (1.0 + 0.681 * phi - 8.48 * phi * phi + 8.16 * phi * phi * phi);
  } else {
    f0 = 10.0 * phi / (eps * eps * eps);
  }
  const double f3 = 0.0673 + 0.212 * phi + 0.0232 / std::pow(eps, 5);
  const double f_total = f0 + 0.5 * f3 * re;
  return 3.0 * kPi * in.fluid_viscosity_pa_s * in.diameter_m * eps * eps * f_total;
}

double DimensionlessDrag(double beta_p, const DragInput& in) {
  return beta_p / (3.0 * kPi * in.fluid_viscosity_pa_s * in.diameter_m * in.fluid_fraction);
}

double DragLaw::Dimensionless(const DragInput& in) const {
  return DimensionlessDrag(CoefficientPerParticle(in), in);
}

double DragLaw::CoefficientPerVolume(const DragInput& in) const {
  return CoefficientPerParticle(in) * (1.0 - in.fluid_fraction) / particle_volume(in.diameter_m);
}


// The drag-law registry: one row per law feeds make_drag_law, the name list
// (help texts, messages) and the reference printed in result files. Adding
// a law: its BetaP* function above (cited) and one row here.
const std::vector<DragLawInfo>& DragLawTable() {
  static const std::vector<DragLawInfo> table{
      {"gidaspow", "Gidaspow (1994), Multiphase Flow and Fluidization: Ergun (eps <= 0.8) + Wen-Yu", BetaPGidaspow},
      {"wen_yu", "Wen & Yu (1966), Chem. Eng. Prog. Symp. Ser. 62:100", BetaPWenYu},
      {"ergun", "Ergun (1952), Chem. Eng. Prog. 48:89", BetaPErgun},
      {"di_felice", "Di Felice (1994), Int. J. Multiphase Flow 20:153", BetaPDiFelice},
      {"beetstra", "Beetstra, van der Hoef & Kuipers (2007), AIChE J. 53:489", BetaPBeetstra},
      {"koch_hill", "Koch & Hill (2001), Annu. Rev. Fluid Mech. 33:619", BetaPKochHill},
  };
  return table;
}

namespace {
class TableLaw final : public DragLaw {
 public:
  explicit TableLaw(const DragLawInfo& info) : info_(info) {}
  std::string_view name() const override { return info_.name; }
  std::string_view reference() const override { return info_.reference; }
  double CoefficientPerParticle(const DragInput& in) const override { return info_.beta_p(in); }

 private:
  const DragLawInfo& info_;
};
}  // namespace

std::vector<std::string> DragLawNames() {
  std::vector<std::string> names;
  for (const auto& d : DragLawTable()) names.emplace_back(d.name);
  return names;
}

std::unique_ptr<DragLaw> MakeDragLaw(std::string_view name) {
  for (const auto& d : DragLawTable())
    if (d.name == name) return std::make_unique<TableLaw>(d);
  std::string valid;
  for (const auto& n : DragLawNames()) valid += (valid.empty() ? "" : ", ") + n;
  throw std::invalid_argument("drag law: name = \"" + std::string(name) +
                              "\"; must be one of: " + valid);
}

}  // namespace demcal::cfd
