#include "aeroelastic/ase_model.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "core/checks.h"

namespace ase {
namespace {

// Roots of a polynomial (descending coefficients) from its companion matrix.
Eigen::VectorXcd poly_roots(const std::vector<double>& den) {
  const int n = static_cast<int>(den.size()) - 1;
  if (n <= 0) return Eigen::VectorXcd();
  Eigen::MatrixXd Cm = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i < n; ++i) Cm(0, i) = -den[i + 1] / den[0];
  for (int i = 1; i < n; ++i) Cm(i, i - 1) = 1.0;
  return Eigen::EigenSolver<Eigen::MatrixXd>(Cm, false).eigenvalues();
}

void check_tf(const TransferFunction& tf, const std::string& context, bool require_stable) {
  if (tf.den.empty() || tf.den.front() == 0.0) {
    throw InvalidInput(context + ": the denominator is empty or its leading coefficient is 0");
  }
  if (tf.num.empty()) throw InvalidInput(context + ": the numerator is empty");
  for (double v : tf.num) {
    if (!std::isfinite(v)) throw InvalidInput(context + ": a numerator coefficient is not finite");
  }
  for (double v : tf.den) {
    if (!std::isfinite(v)) throw InvalidInput(context + ": a denominator coefficient is not finite");
  }
  // Leading zeros of the numerator do not count toward its degree.
  size_t lead = 0;
  while (lead + 1 < tf.num.size() && tf.num[lead] == 0.0) ++lead;
  if (tf.num.size() - lead > tf.den.size()) {
    throw InvalidInput(context + ": the transfer function is improper (numerator degree " +
                       std::to_string(tf.num.size() - lead - 1) + " > denominator degree " +
                       std::to_string(tf.den.size() - 1) + ")");
  }
  if (require_stable) {
    const Eigen::VectorXcd r = poly_roots(tf.den);
    for (int i = 0; i < r.size(); ++i) {
      if (!(r(i).real() < 0.0)) {
        throw InvalidInput(context + ": pole " + format_number(r(i).real()) + (r(i).imag() >= 0 ? "+" : "") +
                           format_number(r(i).imag()) + "i is not stable");
      }
    }
  }
}

}  // namespace

std::string to_string(AseForm form) { return form == AseForm::kHammerand ? "hammerand" : "nasa"; }

AseForm parse_ase_form(const std::string& text) {
  if (text == "hammerand") return AseForm::kHammerand;
  if (text == "nasa") return AseForm::kNasa;
  throw InvalidInput("unknown ASE form '" + text + "' (expected hammerand or nasa)");
}

FlightCondition FlightCondition::from_density(double velocity, double density) {
  return FlightCondition{velocity, 0.5 * density * velocity * velocity};
}

TransferFunction nasa_actuator() {
  // [N] eq 27: (214)(89 450) / ((s + 214)(s^2 + 179.45 s + 89 450)).
  const double a = 214.0, b = 179.45, c = 89450.0;
  return TransferFunction{{a * c}, {1.0, a + b, a * b + c, a * c}};
}

TransferFunction dryden_filter(double sigma, double l, double V) {
  if (!(sigma > 0.0) || !(l > 0.0) || !(V > 0.0)) {
    throw InvalidInput("dryden_filter: sigma, the scale length and V must be > 0 (got " +
                       format_number(sigma) + ", " + format_number(l) + ", " + format_number(V) + ")");
  }
  // [N] eq 28: sigma sqrt(3V/l) (s + V/(l sqrt 3)) / (s + V/l)^2.
  const double g = sigma * std::sqrt(3.0 * V / l);
  const double p = V / l;
  return TransferFunction{{g, g * p / std::sqrt(3.0)}, {1.0, 2.0 * p, p * p}};
}

FilterRealization realize_filter(const TransferFunction& tf, const std::string& context) {
  check_tf(tf, context, false);
  const int n = static_cast<int>(tf.den.size()) - 1;
  if (n < 1) throw InvalidInput(context + ": the denominator must have degree >= 1");
  // Monic denominator d(s) = s^n + a_{n-1} s^{n-1} + ... + a_0 (ascending a).
  std::vector<double> a(n);
  for (int i = 0; i < n; ++i) a[i] = tf.den[n - i] / tf.den[0];
  // Numerator ascending, padded to degree n.
  std::vector<double> b(n + 1, 0.0);
  for (size_t i = 0; i < tf.num.size(); ++i) {
    const int pw = static_cast<int>(tf.num.size() - 1 - i);
    if (pw > n) continue;  // leading zeros (checked above)
    b[pw] = tf.num[i] / tf.den[0];
  }
  FilterRealization f;
  f.A = Eigen::MatrixXd::Zero(n, n);
  for (int i = 0; i + 1 < n; ++i) f.A(i, i + 1) = 1.0;
  for (int i = 0; i < n; ++i) f.A(n - 1, i) = -a[i];
  f.B = Eigen::MatrixXd::Zero(n, 1);
  f.B(n - 1, 0) = 1.0;
  f.C = Eigen::MatrixXd::Zero(3, n);
  f.D = Eigen::MatrixXd::Zero(3, 1);
  // y^(j) = s^j b(s) v with d(s) v = u: reduce P(s) = s^j b(s) modulo d(s);
  // the quotient must be a constant (the feedthrough) or zero.
  std::vector<double> P = b;  // ascending, degree <= n + j
  for (int j = 0; j < 3; ++j) {
    if (j > 0) P.insert(P.begin(), 0.0);  // multiply by s
    std::vector<double> R = P;
    std::vector<double> quotient;
    for (int deg = static_cast<int>(R.size()) - 1; deg >= n; --deg) {
      const double q = R[deg];
      quotient.push_back(q);
      if (q == 0.0) continue;
      for (int i = 0; i < n; ++i) R[deg - n + i] -= q * a[i];
      R[deg] = 0.0;
    }
    // quotient holds coefficients from the highest power down to s^0.
    bool ok = true;
    double feed = 0.0;
    for (size_t i = 0; i < quotient.size(); ++i) {
      const bool constant_term = i + 1 == quotient.size();
      if (constant_term) {
        feed = quotient[i];
      } else if (quotient[i] != 0.0) {
        ok = false;
      }
    }
    if (!ok) {
      if (j < 2) {
        throw InvalidInput(context + ": derivative " + std::to_string(j) +
                           " of the output is not proper");
      }
      f.has_second_derivative = false;
      f.C.row(2).setConstant(std::numeric_limits<double>::quiet_NaN());
      f.D(2, 0) = std::numeric_limits<double>::quiet_NaN();
      break;
    }
    for (int i = 0; i < n; ++i) f.C(j, i) = R[i];
    f.D(j, 0) = feed;
  }
  // Scale the states x^ = t x so the output row of y is O(1): t = max |C(0,:)|
  // (for eq 27 the states become xi_C, xi_C', xi_C'').
  const double t = f.C.row(0).cwiseAbs().maxCoeff();
  if (t > 0.0 && std::isfinite(t)) {
    f.B *= t;
    if (f.has_second_derivative) {
      f.C /= t;
    } else {
      f.C.topRows(2) /= t;
    }
  }
  return f;
}

int AseModel::n_inputs() const {
  return static_cast<int>(controls.size()) + (gust.enabled ? 1 : 0);
}

void AseModel::validate(const std::string& ctx) const {
  const int n = n_modes();
  if (n <= 0) throw InvalidInput(ctx + ": the model has no modes (mass is empty)");
  if (mass.cols() != n) throw InvalidInput(ctx + ": mass is " + shape_string(mass) + ", not square");
  if (damping.rows() != n || damping.cols() != n) {
    throw InvalidInput(ctx + ": damping is " + shape_string(damping) + ", mass is " + shape_string(mass));
  }
  if (stiffness.rows() != n || stiffness.cols() != n) {
    throw InvalidInput(ctx + ": stiffness is " + shape_string(stiffness) + ", mass is " + shape_string(mass));
  }
  require_finite(ctx, "mass", mass);
  require_finite(ctx, "damping", damping);
  require_finite(ctx, "stiffness", stiffness);
  if ((mass - mass.transpose()).norm() > 1e-10 * mass.norm()) {
    throw InvalidInput(ctx + ": mass is not symmetric");
  }
  if (Eigen::LLT<Eigen::MatrixXd>(mass).info() != Eigen::Success) {
    throw InvalidInput(ctx + ": mass is not positive definite");
  }
  if (!mode_names.empty() && static_cast<int>(mode_names.size()) != n) {
    throw InvalidInput(ctx + ": " + std::to_string(mode_names.size()) + " mode names for " +
                       std::to_string(n) + " modes");
  }
  if (sensors.rows() <= 0 || sensors.cols() != n) {
    throw InvalidInput(ctx + ": sensors is " + shape_string(sensors) + ", expected outputs x " +
                       std::to_string(n) + " (one row of mode shapes per sensor)");
  }
  require_finite(ctx, "sensors", sensors);
  if (!sensor_names.empty() && static_cast<int>(sensor_names.size()) != sensors.rows()) {
    throw InvalidInput(ctx + ": " + std::to_string(sensor_names.size()) + " sensor names for " +
                       std::to_string(sensors.rows()) + " sensors");
  }
  if (output_kind == OutputKind::kUnspecified) {
    throw InvalidInput(ctx + ": output_kind must be displacement, velocity or acceleration");
  }
  aero.validate(ctx + ": aerodynamics");
  if (aero.n_modes != n) {
    throw InvalidInput(ctx + ": the aerodynamics has " + std::to_string(aero.n_modes) +
                       " mode rows, the structure " + std::to_string(n) + " modes");
  }
  if (!(reference_chord > 0.0) || !std::isfinite(reference_chord)) {
    throw InvalidInput(ctx + ": reference_chord " + format_number(reference_chord) + " is not > 0");
  }
  if (!(density > 0.0) || !std::isfinite(density)) {
    throw InvalidInput(ctx + ": density " + format_number(density) + " is not > 0");
  }
  const int nc = static_cast<int>(controls.size());
  if (form == AseForm::kHammerand) {
    if (aero.n_controls != 0) {
      throw InvalidInput(ctx + ": the hammerand form has its control surfaces among the modes " +
                         "(eq 18); the aerodynamics must have no control columns, it has " +
                         std::to_string(aero.n_controls));
    }
    for (int i = 0; i < nc; ++i) {
      const ControlSurface& s = controls[i];
      const std::string name = "control " + std::to_string(i) + " (" + s.name + ")";
      if (s.r.size() != n) {
        throw InvalidInput(ctx + ": " + name + ": r has " + std::to_string(s.r.size()) +
                           " entries, expected one per mode (" + std::to_string(n) + ")");
      }
      if (!s.r.allFinite()) throw InvalidInput(ctx + ": " + name + ": r is not finite");
      if (!(s.stiffness > 0.0) || !std::isfinite(s.stiffness)) {
        throw InvalidInput(ctx + ": " + name + ": actuator stiffness " + format_number(s.stiffness) +
                           " is not > 0");
      }
      if (!(s.rate_feedback >= 0.0) || !std::isfinite(s.rate_feedback)) {
        throw InvalidInput(ctx + ": " + name + ": rate feedback a = " + format_number(s.rate_feedback) +
                           " is not >= 0");
      }
    }
  } else {
    if (aero.n_controls != nc) {
      throw InvalidInput(ctx + ": " + std::to_string(nc) + " control surfaces but the " +
                         "aerodynamics has " + std::to_string(aero.n_controls) +
                         " control columns");
    }
    for (int i = 0; i < nc; ++i) {
      check_tf(controls[i].actuator,
               ctx + ": control " + std::to_string(i) + " (" + controls[i].name + ") actuator",
               true);
    }
  }
  if (aero.n_gusts != (gust.enabled ? 1 : 0)) {
    throw InvalidInput(ctx + ": the aerodynamics has " + std::to_string(aero.n_gusts) +
                       " gust columns; the gust model is " + (gust.enabled ? "on" : "off") +
                       " (expected " + (gust.enabled ? "1" : "0") + ")");
  }
  if (gust.enabled && (!(gust.sigma > 0.0) || !(gust.scale_length > 0.0))) {
    throw InvalidInput(ctx + ": gust sigma and scale_length must be > 0");
  }
  if (n_inputs() == 0) {
    throw InvalidInput(ctx + ": the model has no inputs (no control surface and no gust)");
  }
}

ModalReduction modal_reduction(const Eigen::MatrixXd& M, const Eigen::MatrixXd& C,
                               const Eigen::MatrixXd& K, int n_modes) {
  const std::string ctx = "modal_reduction";
  const int n = static_cast<int>(M.rows());
  if (M.cols() != n || K.rows() != n || K.cols() != n || C.rows() != n || C.cols() != n) {
    throw InvalidInput(ctx + ": M is " + shape_string(M) + ", C is " + shape_string(C) + ", K is " + shape_string(K) +
                       "; all must be the same square size");
  }
  if (n_modes <= 0 || n_modes > n) {
    throw InvalidInput(ctx + ": " + std::to_string(n_modes) + " modes requested of " +
                       std::to_string(n) + " degrees of freedom");
  }
  require_finite(ctx, "M", M);
  require_finite(ctx, "C", C);
  require_finite(ctx, "K", K);
  // [H] eq 5: K phi = omega^2 M phi (symmetric-definite pencil, Cholesky of M).
  Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(K, M);
  if (es.info() != Eigen::Success) {
    throw InvalidInput(ctx + ": the eigenproblem K phi = omega^2 M phi failed (M must be "
                       "symmetric positive definite)");
  }
  ModalReduction r;
  r.Phi = es.eigenvectors().leftCols(n_modes);  // M-orthonormal, ascending
  r.omega = es.eigenvalues().head(n_modes).cwiseMax(0.0).cwiseSqrt();
  r.mass = r.Phi.transpose() * M * r.Phi;       // eq 2
  r.damping = r.Phi.transpose() * C * r.Phi;    // eq 3
  r.stiffness = r.Phi.transpose() * K * r.Phi;  // eq 4
  return r;
}

StateSpace assemble(const AseModel& model, const FlightCondition& fc,
                    const AssembleOptions& options) {
  const std::string ctx = "assemble";
  model.validate(ctx);
  const double V = fc.velocity, q = fc.dynamic_pressure;
  if (!(V > 0.0) || !std::isfinite(V)) {
    throw InvalidInput(ctx + ": velocity " + format_number(V) + " m/s is not > 0");
  }
  if (!(q >= 0.0) || !std::isfinite(q)) {
    throw InvalidInput(ctx + ": dynamic pressure " + format_number(q) + " Pa is not >= 0");
  }
  const bool hammerand = model.form == AseForm::kHammerand;
  const int N = model.n_modes();
  const int L = static_cast<int>(model.aero.lags.size());
  const int nc = static_cast<int>(model.controls.size());
  const int ng = model.gust.enabled ? 1 : 0;
  const int n_in = nc + ng;
  const RogerRfa& rfa = model.aero;
  const int nX = rfa.n_controls + rfa.n_gusts;  // exogenous aerodynamic columns
  const double c = model.reference_chord;
  const double f = c / (2.0 * V);  // [H] eqs 15-16

  // --- Input filters: the [N] actuators (eq A10) and the Dryden gust (eq A11).
  // nu = [xi_C; xi_G / V] and its derivatives: nu^(j) = Cj x_f + Dj u.
  std::vector<FilterRealization> filters;
  std::vector<int> filter_input;  // input column of each filter
  if (!hammerand) {
    for (int i = 0; i < nc; ++i) {
      filters.push_back(realize_filter(model.controls[i].actuator,
                                       ctx + ": actuator of control " + std::to_string(i)));
      filter_input.push_back(i);
    }
  }
  if (ng == 1) {
    FilterRealization g = realize_filter(
        dryden_filter(model.gust.sigma, model.gust.scale_length, V), ctx + ": Dryden filter");
    // Gust columns of Q are per unit gust angle w_g / V ([N] eq A3: s xi_G / V).
    g.C /= V;
    g.D /= V;
    filters.push_back(g);
    filter_input.push_back(nc);
  }
  int nf = 0;
  for (const auto& fl : filters) nf += static_cast<int>(fl.A.rows());
  Eigen::MatrixXd Af = Eigen::MatrixXd::Zero(nf, nf), Bf = Eigen::MatrixXd::Zero(nf, n_in);
  Eigen::MatrixXd Cj[3], Dj[3];
  for (int j = 0; j < 3; ++j) {
    Cj[j] = Eigen::MatrixXd::Zero(nX, nf);
    Dj[j] = Eigen::MatrixXd::Zero(nX, n_in);
  }
  bool second_ok = true;
  for (size_t i = 0, off = 0; i < filters.size(); ++i) {
    const FilterRealization& fl = filters[i];
    const int k = static_cast<int>(fl.A.rows());
    Af.block(off, off, k, k) = fl.A;
    Bf.block(off, filter_input[i], k, 1) = fl.B;
    for (int j = 0; j < 3; ++j) {
      if (j == 2 && !fl.has_second_derivative) continue;
      Cj[j].block(static_cast<int>(i), off, 1, k) = fl.C.row(j);
      Dj[j](static_cast<int>(i), filter_input[i]) = fl.D(j, 0);
    }
    if (!fl.has_second_derivative && rfa.A2.col(N + static_cast<int>(i)).norm() > 0.0) {
      second_ok = false;
    }
    off += k;
  }
  if (!second_ok) {
    throw InvalidInput(ctx + ": an exogenous column has an A2 (acceleration) term but its " +
                       "filter has relative degree 1, so its second derivative does not exist; " +
                       "fit that column without A2");
  }

  // --- Structural matrices with aerodynamic stiffness, damping, mass: [H]
  // eqs 22-24 ([N] eq A4 with its sign).
  const Eigen::MatrixXd A0F = rfa.A0.leftCols(N), A1F = rfa.A1.leftCols(N),
                        A2F = rfa.A2.leftCols(N);
  Eigen::MatrixXd Mh = model.mass - q * f * f * A2F;
  Eigen::MatrixXd Ch = model.damping - q * f * A1F;
  Eigen::MatrixXd Kh = model.stiffness - q * A0F;
  Eigen::MatrixXd Fact = Eigen::MatrixXd::Zero(N, n_in);  // r^T k on delta_cmd, eq 19
  if (hammerand) {
    for (int i = 0; i < nc; ++i) {
      const ControlSurface& s = model.controls[i];
      const Eigen::VectorXd rt = s.r.transpose();
      Kh += s.stiffness * rt * s.r;                    // eq 24: + r^T k r
      Ch += s.stiffness * s.rate_feedback * rt * s.r;  // eq 23: + r^T k a r
      Fact.col(i) = s.stiffness * rt;
    }
  }
  const Eigen::PartialPivLU<Eigen::MatrixXd> Mlu(Mh);
  const double rcond = Mlu.rcond();
  if (!(rcond > 1e-14)) {
    throw InvalidInput(ctx + ": M^ = M - q (c/2V)^2 A2 (eq 22) is singular at V = " + format_number(V) +
                       " m/s, q = " + format_number(q) + " Pa (reciprocal condition " + format_number(rcond) + ")");
  }

  // --- State layout: [xi | xi' | lags | filters].
  const int lag_dim = hammerand ? N + nX : N;
  const int n = 2 * N + L * lag_dim + nf;
  const int i_xi = 0, i_v = N, i_lag = 2 * N, i_f = 2 * N + L * lag_dim;
  // Right-hand side of M^ xi'' = G x + H u.
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(N, n), H = Eigen::MatrixXd::Zero(N, n_in);
  G.block(0, i_xi, N, N) = -Kh;
  G.block(0, i_v, N, N) = -Ch;
  H += Fact;
  // Exogenous columns: q (A0X nu + f A1X nu' + f^2 A2X nu'') ([N] eq A7a, row 2).
  if (nX > 0) {
    const Eigen::MatrixXd A0X = rfa.A0.rightCols(nX), A1X = rfa.A1.rightCols(nX),
                          A2X = rfa.A2.rightCols(nX);
    Eigen::MatrixXd Gx = q * (A0X * Cj[0] + f * A1X * Cj[1]);
    Eigen::MatrixXd Hx = q * (A0X * Dj[0] + f * A1X * Dj[1]);
    if (A2X.norm() > 0.0) {
      Gx += q * f * f * A2X * Cj[2];
      Hx += q * f * f * A2X * Dj[2];
    }
    G.block(0, i_f, N, nf) += Gx;
    H += Hx;
  }
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(n, n), B = Eigen::MatrixXd::Zero(n, n_in);
  A.block(i_xi, i_v, N, N).setIdentity();
  for (int l = 0; l < L; ++l) {
    const int o = i_lag + l * lag_dim;
    const double pole = 2.0 * V / c * rfa.lags[l];  // eq 11: A_A = (2V/c) diag(-beta)
    A.block(o, o, lag_dim, lag_dim) = -pole * Eigen::MatrixXd::Identity(lag_dim, lag_dim);
    if (hammerand) {
      // eqs 9, 12: z_l' = A_A z_l + [xi'; nu'];  force q B^l z_l (eq 13, 20).
      A.block(o, i_v, N, N).setIdentity();
      if (nX > 0) {
        A.block(o + N, i_f, nX, nf) = Cj[1];
        B.block(o + N, 0, nX, n_in) = Dj[1];
      }
      G.block(0, o, N, lag_dim) += q * rfa.B[l];
    } else {
      // [N] eq A3: x_l' = -(2V/c) beta_l x_l + q B_l^F xi' + q B_l^X nu';
      // force sum_l x_l (eq A7a, row 2).
      A.block(o, i_v, N, N) = q * rfa.B[l].leftCols(N);
      if (nX > 0) {
        A.block(o, i_f, N, nf) = q * rfa.B[l].rightCols(nX) * Cj[1];
        B.block(o, 0, N, n_in) = q * rfa.B[l].rightCols(nX) * Dj[1];
      }
      G.block(0, o, N, N) += Eigen::MatrixXd::Identity(N, N);
    }
  }
  A.block(i_v, 0, N, n) = Mlu.solve(G);
  B.block(i_v, 0, N, n_in) = Mlu.solve(H);
  if (nf > 0) {
    A.block(i_f, i_f, nf, nf) = Af;
    B.block(i_f, 0, nf, n_in) = Bf;
  }

  // --- Outputs: [H] eqs 27 (displacement), 28 (velocity), 21 (acceleration).
  const OutputKind kind =
      options.output_kind == OutputKind::kUnspecified ? model.output_kind : options.output_kind;
  const Eigen::MatrixXd& Phi = model.sensors;
  const int p = static_cast<int>(Phi.rows());
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(p, n), D = Eigen::MatrixXd::Zero(p, n_in);
  switch (kind) {
    case OutputKind::kDisplacement: C.block(0, i_xi, p, N) = Phi; break;
    case OutputKind::kVelocity: C.block(0, i_v, p, N) = Phi; break;
    case OutputKind::kAcceleration:
      C = Phi * A.block(i_v, 0, N, n);
      D = Phi * B.block(i_v, 0, N, n_in);
      break;
    case OutputKind::kUnspecified:
      throw InvalidInput(ctx + ": output kind must be displacement, velocity or acceleration");
  }

  std::vector<StateKind> kinds(n, StateKind::kOther);
  for (int i = 0; i < N; ++i) {
    kinds[i_xi + i] = StateKind::kDisplacement;
    kinds[i_v + i] = StateKind::kVelocity;
  }
  for (int i = i_lag; i < i_f; ++i) kinds[i] = StateKind::kLag;
  {
    int off = i_f;
    for (size_t i = 0; i < filters.size(); ++i) {
      const bool is_gust = ng == 1 && i + 1 == filters.size();
      for (int j = 0; j < filters[i].A.rows(); ++j) {
        kinds[off++] = is_gust ? StateKind::kGust : StateKind::kActuator;
      }
    }
  }
  StateSpace sys = make_state_space(std::move(A), std::move(B), std::move(C), std::move(D),
                                    std::move(kinds), kind);
  sys.name = model.name;
  return sys;
}

StateSpace assemble_for_outputs(const AseModel& model, const std::vector<OutputKind>& kinds) {
  AssembleOptions o;
  for (OutputKind k : kinds) {
    if (k == OutputKind::kUnspecified) continue;
    if (o.output_kind == OutputKind::kUnspecified || static_cast<int>(k) < static_cast<int>(o.output_kind)) {
      o.output_kind = k;
    }
  }
  return assemble(model, model.flight, o);
}

}  // namespace ase
