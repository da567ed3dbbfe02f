#include "aeroelastic/aero_strip.h"

#include <cmath>
#include <stdexcept>

#include "core/errors.h"
#include "core/checks.h"

namespace ase {
namespace {
}  // namespace

cdouble theodorsen_function(double k) {
  if (!(k >= 0.0) || !std::isfinite(k)) {
    throw InvalidInput("theodorsen_function: reduced frequency " + std::to_string(k) +
                       " is not a finite value >= 0");
  }
  if (k < 1e-12) return 1.0;
  const double j0 = std::cyl_bessel_j(0.0, k), j1 = std::cyl_bessel_j(1.0, k);
  const double y0 = std::cyl_neumann(0.0, k), y1 = std::cyl_neumann(1.0, k);
  const cdouble i(0.0, 1.0);
  const cdouble h0 = j0 - i * y0;  // H_0^(2)
  const cdouble h1 = j1 - i * y1;  // H_1^(2)
  return h1 / (h1 + i * h0);
}

cdouble sears_function(double k) {
  const cdouble c = theodorsen_function(k);
  if (k < 1e-12) return 1.0;
  const double j0 = std::cyl_bessel_j(0.0, k), j1 = std::cyl_bessel_j(1.0, k);
  const cdouble i(0.0, 1.0);
  return (j0 - i * j1) * c + i * j1;
}

FlapFunctions flap_functions(double c, double a) {
  if (!(c >= -1.0 && c <= 1.0)) {
    throw InvalidInput("flap_functions: hinge position " + std::to_string(c) +
                       " semi-chords is outside [-1, 1]");
  }
  const double s = std::sqrt(std::max(0.0, 1.0 - c * c));
  const double ac = std::acos(c);
  FlapFunctions f{};
  double* T = f.t;
  T[1] = -s * (2.0 + c * c) / 3.0 + c * ac;
  T[2] = c * (1.0 - c * c) - s * (1.0 + c * c) * ac + c * ac * ac;
  T[3] = -(0.125 + c * c) * ac * ac + 0.25 * c * s * ac * (7.0 + 2.0 * c * c) -
         0.125 * (1.0 - c * c) * (5.0 * c * c + 4.0);
  T[4] = -ac + c * s;
  T[5] = -(1.0 - c * c) - ac * ac + 2.0 * c * s * ac;
  T[6] = T[2];
  T[7] = -(0.125 + c * c) * ac + 0.125 * c * s * (7.0 + 2.0 * c * c);
  T[8] = -s * (2.0 * c * c + 1.0) / 3.0 + c * ac;
  T[9] = 0.5 * (s * s * s / 3.0 + a * T[4]);
  T[10] = s + ac;
  T[11] = ac * (1.0 - 2.0 * c) + s * (2.0 - c);
  T[12] = s * (2.0 + c) - ac * (2.0 * c + 1.0);
  T[13] = 0.5 * (-T[7] - (c - a) * T[1]);
  T[14] = 1.0 / 16.0 + 0.5 * a * c;
  return f;
}

double prandtl_glauert_factor(double mach) {
  if (!(mach >= 0.0 && mach < 0.95)) {
    throw InvalidInput("Prandtl-Glauert factor: Mach " + std::to_string(mach) + " is not in [0, 0.95)");
  }
  return 1.0 / std::sqrt(1.0 - mach * mach);
}

Eigen::Matrix<cdouble, 3, 4> section_loads(const AirfoilSection& sec, double k) {
  const double b = sec.semi_chord, a = sec.a, c = sec.hinge;
  if (!(b > 0.0) || !std::isfinite(b)) {
    throw InvalidInput("section_loads: semi-chord " + std::to_string(b) + " is not > 0");
  }
  if (!(a > -1.0 && a < 1.0)) {
    throw InvalidInput("section_loads: elastic axis " + std::to_string(a) +
                       " semi-chords is not inside the chord");
  }
  const FlapFunctions T = flap_functions(c, a);
  const bool flap = c < 1.0;
  const cdouble p(0.0, k);
  const cdouble p2 = p * p;
  const cdouble C = sec.circulation_factor * theodorsen_function(k);
  // Gust referred to the leading edge: the gust front reaches the mid-chord
  // b/V later, a factor exp(-i k) on Sears' mid-chord function. (This also
  // makes the columns far easier to fit by a rational function: with two
  // lags the worst error drops from 5.6% to 2.1% on the Goland wing.)
  const cdouble S = sec.circulation_factor * sears_function(k) * std::exp(cdouble(0.0, -k));

  // Work in Theodorsen's variables H = h / b (h = -w positive down), alpha,
  // beta, with s = p V / b; every load is divided by q = rho V^2 / 2, so
  // rho b^2 V^2 -> 2 b^2 and rho V b -> 2 b / V.
  // Downwash bracket of the circulatory terms ([T] "Q" / V):
  //   alpha + p H + (1/2 - a) p alpha + (T10/pi) beta + (T11 / 2pi) p beta.
  // Coefficients on (H, alpha, beta):
  const cdouble wH = p;
  const cdouble wA = 1.0 + (0.5 - a) * p;
  const cdouble wB = flap ? cdouble(T[10] / kPi) + T[11] / (2.0 * kPi) * p : cdouble(0.0);

  Eigen::Matrix<cdouble, 3, 3> Sh;  // rows L, M_alpha, M_beta; cols H, alpha, beta
  // Lift, positive up: rho b^2 (V pi alpha' + pi h'' - pi b a alpha'' - V T4 beta'
  // - T1 b beta'') + 2 pi rho V b C (bracket).
  Sh(0, 0) = 2.0 * b * (kPi * p2 + 2.0 * kPi * C * wH);
  Sh(0, 1) = 2.0 * b * (kPi * p - kPi * a * p2 + 2.0 * kPi * C * wA);
  Sh(0, 2) = flap ? 2.0 * b * (-T[4] * p - T[1] * p2 + 2.0 * kPi * C * wB) : cdouble(0.0);
  // Moment about the elastic axis, nose up: -rho b^2 [pi (1/2 - a) V b alpha'
  // + pi b^2 (1/8 + a^2) alpha'' + (T4 + T10) V^2 beta + (T1 - T8 - (c - a) T4
  // + T11/2) V b beta' - (T7 + (c - a) T1) b^2 beta'' - a pi b h'']
  // + 2 pi rho V b^2 (a + 1/2) C (bracket).
  const cdouble circ_m = 2.0 * kPi * (a + 0.5) * C;
  Sh(1, 0) = 2.0 * b * b * (a * kPi * p2 + circ_m * wH);
  Sh(1, 1) = 2.0 * b * b * (-(kPi * (0.5 - a) * p + kPi * (0.125 + a * a) * p2) + circ_m * wA);
  Sh(1, 2) = flap ? 2.0 * b * b *
                        (-((T[4] + T[10]) + (T[1] - T[8] - (c - a) * T[4] + 0.5 * T[11]) * p -
                           (T[7] + (c - a) * T[1]) * p2) +
                         circ_m * wB)
                  : cdouble(0.0);
  // Hinge moment, trailing edge down: -rho b^2 [-(2 T9 + T1 - (a - 1/2) T4) V b
  // alpha' + 2 T13 b^2 alpha'' + (T5 - T4 T10) V^2 beta / pi - T4 T11 V b beta'
  // / (2 pi) - T3 b^2 beta'' / pi - T1 b h''] - rho V b^2 T12 C (bracket).
  if (flap) {
    const cdouble circ_h = -T[12] * C;
    Sh(2, 0) = 2.0 * b * b * (T[1] * p2 + circ_h * wH);
    Sh(2, 1) = 2.0 * b * b *
               (-(-(2.0 * T[9] + T[1] - (a - 0.5) * T[4]) * p + 2.0 * T[13] * p2) + circ_h * wA);
    Sh(2, 2) = 2.0 * b * b *
               (-((T[5] - T[4] * T[10]) / kPi - T[4] * T[11] / (2.0 * kPi) * p -
                  T[3] / kPi * p2) +
                circ_h * wB);
  } else {
    Sh.row(2).setZero();
  }

  Eigen::Matrix<cdouble, 3, 4> out;
  // w = -b H: the column for w is -(1/b) times the column for H.
  out.col(0) = -Sh.col(0) / b;
  out.col(1) = Sh.col(1);
  out.col(2) = Sh.col(2);
  // Gust of angle alpha_g = w_g / V acting like a uniform angle of attack on
  // the circulatory terms, with Sears' S(k) in place of C(k) ([BAH] 5-339).
  out(0, 3) = 2.0 * b * 2.0 * kPi * S;
  out(1, 3) = 2.0 * b * b * 2.0 * kPi * (a + 0.5) * S;
  out(2, 3) = flap ? 2.0 * b * b * (-T[12]) * S : cdouble(0.0);
  return out;
}

}  // namespace ase
