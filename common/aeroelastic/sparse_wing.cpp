#include "aeroelastic/sparse_wing.h"

#include <algorithm>
#include <cmath>

#include "aeroelastic/aero_strip.h"
#include "aeroelastic/ase_model.h"
#include "core/errors.h"

namespace ase {

namespace {

using Triplets = std::vector<Eigen::Triplet<double>>;

void add(Triplets& t, int r, int c, double v) {
  if (v != 0.0) t.emplace_back(r, c, v);
}

// The element matrices of one uniform element of length l, DOF order
// (w1, th1, a1, w2, th2, a2): a shear-deformable (Timoshenko) beam with
// linear shape functions and one-point (reduced) integration of the shear
// energy, which avoids shear locking (Hughes, "The Finite Element Method",
// 1987, sec. 5.3; Przemieniecki 1968 ch. 11 for the torsion element), and
// consistent mass. Energies per unit length:
//   strain  1/2 [EI th'^2 + kGA (w' - th)^2 + GJ a'^2],
//   kinetic 1/2 [m w'^2 - 2 S w' a' + I_ea a'^2 + rI th'^2],  S = m (x_cg - x_ea) c.
// Unlike the Hermite element, whose highest mesh frequency grows as N^2 and
// makes A + pE of a 10^5-state model singular to working precision once
// stiffness-proportional damping is added, these grow as N.
struct ElementMatrices {
  Eigen::Matrix<double, 6, 6> M, K;
};

ElementMatrices element_matrices(const WingParameters& p, double shear_stiffness, double rotary_inertia,
                                 double l) {
  ElementMatrices e;
  e.M.setZero();
  e.K.setZero();
  const double S = p.mass_per_length * (p.cg - p.elastic_axis) * p.chord;
  const double lin[2][2] = {{2, 1}, {1, 2}};  // int_0^1 N_i N_j ds * 6
  const int w[2] = {0, 3}, th[2] = {1, 4}, a[2] = {2, 5};
  for (int i = 0; i < 2; ++i) {
    for (int j = 0; j < 2; ++j) {
      const double mij = l / 6.0 * lin[i][j];
      const double sign = i == j ? 1.0 : -1.0;
      e.M(w[i], w[j]) = p.mass_per_length * mij;
      e.M(th[i], th[j]) = rotary_inertia * mij;
      e.M(a[i], a[j]) = p.inertia_ea * mij;
      e.M(w[i], a[j]) = e.M(a[j], w[i]) = -S * mij;
      e.K(th[i], th[j]) = p.EI / l * sign;
      e.K(a[i], a[j]) = p.GJ / l * sign;
    }
  }
  // Shear strain at the midpoint: (w2 - w1) / l - (th1 + th2) / 2.
  Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
  g(w[0]) = -1.0 / l;
  g(w[1]) = 1.0 / l;
  g(th[0]) = g(th[1]) = -0.5;
  e.K += shear_stiffness * l * g * g.transpose();
  return e;
}

// The section's GAF table: rows (L, M_alpha) / q per unit span, columns
// (w, alpha, flap, gust angle), at the wing's reduced frequencies.
GafTable section_table(const WingParameters& p) {
  AirfoilSection sec{0.5 * p.chord, 2.0 * p.elastic_axis - 1.0, 1.0 - 2.0 * p.flaps[0].chord_fraction};
  GafTable t;
  t.k = p.reduced_frequencies;
  t.n_modes = 2;
  t.n_controls = 1;
  t.n_gusts = 1;
  for (double k : t.k) {
    const Eigen::Matrix<cdouble, 3, 4> S = section_loads(sec, k);
    t.Q.push_back(S.topRows(2));
  }
  return t;
}

}  // namespace

void SparseWingParameters::validate() const {
  // The dense generator's element limit does not apply here.
  if (wing.elements < 2 || wing.elements > 10000000) {
    throw InvalidInput("SparseWingParameters: elements = " + std::to_string(wing.elements) +
                       " must be in [2, 1e7]");
  }
  if (wing.flaps.size() != 1) {
    throw InvalidInput("SparseWingParameters: the sparse wing needs exactly one flap (has " +
                       std::to_string(wing.flaps.size()) + ")");
  }
  WingParameters checked = wing;
  checked.elements = 2;
  checked.validate();
  if (wing.sensors.empty()) throw InvalidInput("SparseWingParameters: no sensor point");
  if (wing.lags < 1) throw InvalidInput("SparseWingParameters: lags must be >= 1");
  if (!(shear_stiffness > 0.0) || !std::isfinite(shear_stiffness)) {
    throw InvalidInput("SparseWingParameters: shear_stiffness " + format_number(shear_stiffness) + " is not > 0");
  }
  if (!(rotary_inertia > 0.0) || !std::isfinite(rotary_inertia)) {
    throw InvalidInput("SparseWingParameters: rotary_inertia " + format_number(rotary_inertia) + " is not > 0");
  }
  if (!(damping_ratio >= 0.0) || !std::isfinite(damping_ratio)) {
    throw InvalidInput("SparseWingParameters: damping_ratio " + format_number(damping_ratio) + " is not >= 0");
  }
  if (!(damping_frequency > 0.0) || !std::isfinite(damping_frequency)) {
    throw InvalidInput("SparseWingParameters: damping_frequency " + format_number(damping_frequency) +
                       " is not > 0");
  }
  if (output_kind != OutputKind::kDisplacement && output_kind != OutputKind::kVelocity) {
    throw InvalidInput("SparseWingParameters: output kind " + to_string(output_kind) +
                       " is not available (displacement or velocity)");
  }
}

long sparse_wing_states(int elements, int lags, bool gust) {
  const long N = elements, L = lags, g = gust ? 1 : 0;
  return 6 * N + 2 * N * L + L * (1 + g) + 3 + 2 * g;
}

int sparse_wing_elements_for(long n_states, int lags, bool gust) {
  const long fixed = sparse_wing_states(0, lags, gust);
  const long per = 6 + 2L * lags;
  return static_cast<int>(std::max(1L, (n_states - fixed + per / 2) / per));
}

SparseWing generate_sparse_wing(const SparseWingParameters& p) {
  p.validate();
  const WingParameters& w = p.wing;
  const int N = w.elements, L = w.lags, nq = 3 * N;
  const bool gust = p.gust;
  const double V = w.velocity, qd = 0.5 * w.rho * V * V, f = w.chord / (2.0 * V);  // [H] eqs 15-16

  // Section RFA (Roger, [H] eq 8), lags optimized as for the modal wing.
  RfaFitOptions fo;
  fo.n_lags = L;
  fo.lags = w.lag_values;
  fo.optimize_lags = w.lag_values.empty();
  const RfaFit fit = fit_roger(section_table(w), fo);
  const RogerRfa& R = fit.rfa;

  // Index offsets.
  const int iq = 0, iv = nq, iz = 2 * nq, izc = iz + 2 * N * L, izg = izc + L;
  const int ia = izg + (gust ? L : 0);
  const FilterRealization act = realize_filter(nasa_actuator(), "sparse wing actuator");
  const int na = static_cast<int>(act.A.rows());
  FilterRealization dry;
  int ng = 0;
  if (gust) {
    dry = realize_filter(dryden_filter(w.gust_sigma, w.gust_scale_length, V), "sparse wing Dryden filter");
    dry.C /= V;  // the gust columns are per unit gust angle w_g / V ([N] eq A3)
    dry.D /= V;
    ng = static_cast<int>(dry.A.rows());
  }
  const int ig = ia + na, n = ig + ng;
  if (n != sparse_wing_states(N, L, gust)) throw NumericalError("generate_sparse_wing: state count mismatch");
  const int m_in = gust ? 2 : 1;

  // Structure.
  const double l = w.semi_span / N;
  const ElementMatrices el = element_matrices(w, p.shear_stiffness, p.rotary_inertia, l);
  Triplets tm, tk;
  tm.reserve(36 * N);
  tk.reserve(36 * N);
  auto dof = [](int node, int which) { return node == 0 ? -1 : 3 * (node - 1) + which; };
  for (int e = 0; e < N; ++e) {
    int d[6];
    for (int k = 0; k < 3; ++k) {
      d[k] = dof(e, k);
      d[3 + k] = dof(e + 1, k);
    }
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) {
        if (d[i] < 0 || d[j] < 0) continue;
        add(tm, d[i], d[j], el.M(i, j));
        add(tk, d[i], d[j], el.K(i, j));
      }
    }
  }
  SparseWing out;
  out.elements = N;
  out.dynamic_pressure = qd;
  out.section_rfa = R;
  out.fit = fit.report;
  out.M.resize(nq, nq);
  out.M.setFromTriplets(tm.begin(), tm.end());
  out.K.resize(nq, nq);
  out.K.setFromTriplets(tk.begin(), tk.end());
  const double rayleigh = 2.0 * p.damping_ratio / p.damping_frequency;

  Triplets te, ta;
  te.reserve(n + 12 * N);
  ta.reserve(60 * N + 8 * N * L);
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(n, m_in);
  // q' = v; E = I on the q, lag and filter rows.
  for (int i = 0; i < nq; ++i) {
    add(te, iq + i, iq + i, 1.0);
    add(ta, iq + i, iv + i, 1.0);
  }
  for (int i = iz; i < n; ++i) add(te, i, i, 1.0);
  // v-rows: M v' = -K q - D v + structural parts, then the aerodynamics.
  for (int k = 0; k < out.M.outerSize(); ++k) {
    for (Eigen::SparseMatrix<double>::InnerIterator it(out.M, k); it; ++it)
      add(te, iv + static_cast<int>(it.row()), iv + static_cast<int>(it.col()), it.value());
    for (Eigen::SparseMatrix<double>::InnerIterator it(out.K, k); it; ++it) {
      add(ta, iv + static_cast<int>(it.row()), iq + static_cast<int>(it.col()), -it.value());
      add(ta, iv + static_cast<int>(it.row()), iv + static_cast<int>(it.col()), -rayleigh * it.value());
    }
  }
  const double y0 = w.flaps[0].span_start * w.semi_span, y1 = w.flaps[0].span_end * w.semi_span;
  for (int node = 1; node <= N; ++node) {
    const double dy = node == N ? 0.5 * l : l;  // trapezoidal strip width
    const double y = node * l;
    const bool on_flap = y >= y0 - 1e-12 * w.semi_span && y <= y1 + 1e-12 * w.semi_span;
    const int nd[2] = {dof(node, 0), dof(node, 2)};  // w, alpha of this node
    for (int r = 0; r < 2; ++r) {
      const int row = iv + nd[r];
      for (int c = 0; c < 2; ++c) {
        // Motion columns: A0 on q, A1 (c/2V) on v, A2 (c/2V)^2 on v' (moved to E).
        add(ta, row, iq + nd[c], qd * dy * R.A0(r, c));
        add(ta, row, iv + nd[c], qd * dy * f * R.A1(r, c));
        add(te, row, iv + nd[c], -qd * dy * f * f * R.A2(r, c));
        for (int lag = 0; lag < L; ++lag) {
          add(ta, row, iz + 2 * (N * lag + node - 1) + c, qd * dy * R.B[lag](r, c));
        }
      }
      if (on_flap) {
        // Control column 2: delta = C0 x_a, delta' = C1 x_a + D1 u, ... ([N] eq A10).
        for (int j = 0; j < na; ++j) {
          const double v = R.A0(r, 2) * act.C(0, j) + f * R.A1(r, 2) * act.C(1, j) +
                           f * f * R.A2(r, 2) * act.C(2, j);
          add(ta, row, ia + j, qd * dy * v);
        }
        B(row, 0) += qd * dy * (R.A0(r, 2) * act.D(0, 0) + f * R.A1(r, 2) * act.D(1, 0) +
                                f * f * R.A2(r, 2) * act.D(2, 0));
        for (int lag = 0; lag < L; ++lag) add(ta, row, izc + lag, qd * dy * R.B[lag](r, 2));
      }
      if (gust) {
        // Gust column 3: alpha_g and alpha_g' from the Dryden filter (no A2 term: rfa.h).
        for (int j = 0; j < ng; ++j) {
          add(ta, row, ig + j, qd * dy * (R.A0(r, 3) * dry.C(0, j) + f * R.A1(r, 3) * dry.C(1, j)));
        }
        B(row, 1) += qd * dy * (R.A0(r, 3) * dry.D(0, 0) + f * R.A1(r, 3) * dry.D(1, 0));
        for (int lag = 0; lag < L; ++lag) add(ta, row, izg + lag, qd * dy * R.B[lag](r, 3));
      }
    }
    // Motion lag states z_{l,node} = s / (s + gamma_l) [w; alpha] ([H] eqs 9-13).
    for (int lag = 0; lag < L; ++lag) {
      const double gamma = R.lags[lag] / f;
      for (int c = 0; c < 2; ++c) {
        const int zi = iz + 2 * (N * lag + node - 1) + c;
        add(ta, zi, zi, -gamma);
        add(ta, zi, iv + nd[c], 1.0);
      }
    }
  }
  for (int lag = 0; lag < L; ++lag) {
    const double gamma = R.lags[lag] / f;
    add(ta, izc + lag, izc + lag, -gamma);
    for (int j = 0; j < na; ++j) add(ta, izc + lag, ia + j, act.C(1, j));
    B(izc + lag, 0) += act.D(1, 0);
    if (gust) {
      add(ta, izg + lag, izg + lag, -gamma);
      for (int j = 0; j < ng; ++j) add(ta, izg + lag, ig + j, dry.C(1, j));
      B(izg + lag, 1) += dry.D(1, 0);
    }
  }
  for (int i = 0; i < na; ++i) {
    for (int j = 0; j < na; ++j) add(ta, ia + i, ia + j, act.A(i, j));
    B(ia + i, 0) = act.B(i, 0);
  }
  for (int i = 0; i < ng; ++i) {
    for (int j = 0; j < ng; ++j) add(ta, ig + i, ig + j, dry.A(i, j));
    B(ig + i, 1) = dry.B(i, 0);
  }

  SparseDescriptorModel& sm = out.model;
  sm.name = w.name + "_fe" + std::to_string(N);
  sm.E.resize(n, n);
  sm.E.setFromTriplets(te.begin(), te.end());
  sm.A.resize(n, n);
  sm.A.setFromTriplets(ta.begin(), ta.end());
  sm.E.prune(0.0);
  sm.A.prune(0.0);
  sm.B = B;
  // The sensor: vertical displacement (up) at chord position x of the station
  // nearest its span fraction: w - (x - x_ea) alpha (as generate_wing).
  const SensorPoint& sp = w.sensors[0];
  const int snode = std::max(1, std::min(N, static_cast<int>(std::lround(sp.span_fraction * N))));
  const double dx = (sp.chord_fraction - w.elastic_axis) * w.chord;
  const int off = p.output_kind == OutputKind::kVelocity ? iv : iq;
  sm.C = Eigen::MatrixXd::Zero(1, n);
  sm.C(0, off + dof(snode, 0)) = 1.0;
  sm.C(0, off + dof(snode, 2)) = -dx;
  sm.D = Eigen::MatrixXd::Zero(1, m_in);
  sm.output_kind = p.output_kind;
  sm.state_kinds.assign(n, StateKind::kLag);
  std::fill(sm.state_kinds.begin(), sm.state_kinds.begin() + nq, StateKind::kDisplacement);
  std::fill(sm.state_kinds.begin() + nq, sm.state_kinds.begin() + 2 * nq, StateKind::kVelocity);
  std::fill(sm.state_kinds.begin() + ia, sm.state_kinds.begin() + ig, StateKind::kActuator);
  std::fill(sm.state_kinds.begin() + ig, sm.state_kinds.end(), StateKind::kGust);
  sm.validate("generate_sparse_wing");
  return out;
}

}  // namespace ase
