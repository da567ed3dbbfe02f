#include "aeroelastic/wing_generator.h"

#include <algorithm>
#include <cmath>

#include "aeroelastic/aero_strip.h"
#include "core/errors.h"

namespace ase {
namespace {

// Gauss-Legendre nodes and weights on [0, 1], 6 points (exact to degree 11).
constexpr int kGauss = 6;
constexpr double kGx[kGauss] = {0.033765242898423975, 0.16939530676686776, 0.38069040695840156,
                                0.6193095930415985,   0.8306046932331322,  0.966234757101576};
constexpr double kGw[kGauss] = {0.08566224618958517, 0.1803807865240693, 0.23395696728634552,
                                0.23395696728634552, 0.1803807865240693, 0.08566224618958517};

// The local fields at station y: rows w, dw/dy, d2w/dy2, alpha, dalpha/dy,
// beta (flap rotation), each as a row over the free DOFs.
struct Fields {
  Eigen::RowVectorXd w, w1, w2, a, a1, beta;
};

class Beam {
 public:
  Beam(const WingParameters& p, bool flaps_as_dofs)
      : p_(p), ne_(p.elements), flaps_as_dofs_(flaps_as_dofs) {
    le_ = p.semi_span / ne_;
    ndof_ = 3 * ne_ + (flaps_as_dofs ? static_cast<int>(p.flaps.size()) : 0);
  }
  int ndof() const { return ndof_; }
  double element_length() const { return le_; }

  // Index of a DOF of node i (1..ne; node 0 is clamped): -1 when clamped.
  int dof(int node, int which) const { return node == 0 ? -1 : 3 * (node - 1) + which; }

  int flap_at(double y) const {
    for (size_t f = 0; f < p_.flaps.size(); ++f) {
      const double y0 = p_.flaps[f].span_start * p_.semi_span;
      const double y1 = p_.flaps[f].span_end * p_.semi_span;
      if (y >= y0 && y <= y1) return static_cast<int>(f);
    }
    return -1;
  }

  Fields fields(double y, int flap) const {
    const int e = std::min(ne_ - 1, std::max(0, static_cast<int>(std::floor(y / le_))));
    const double l = le_, s = (y - e * l) / l;
    Fields F;
    F.w = F.w1 = F.w2 = F.a = F.a1 = F.beta = Eigen::RowVectorXd::Zero(ndof_);
    // Hermite cubics for w: (w_e, th_e, w_e+1, th_e+1).
    const double H[4] = {1 - 3 * s * s + 2 * s * s * s, l * (s - 2 * s * s + s * s * s),
                         3 * s * s - 2 * s * s * s, l * (-s * s + s * s * s)};
    const double H1[4] = {(-6 * s + 6 * s * s) / l, 1 - 4 * s + 3 * s * s, (6 * s - 6 * s * s) / l,
                          -2 * s + 3 * s * s};
    const double H2[4] = {(-6 + 12 * s) / (l * l), (-4 + 6 * s) / l, (6 - 12 * s) / (l * l),
                          (-2 + 6 * s) / l};
    const int wd[4] = {dof(e, 0), dof(e, 1), dof(e + 1, 0), dof(e + 1, 1)};
    for (int i = 0; i < 4; ++i) {
      if (wd[i] < 0) continue;
      F.w(wd[i]) += H[i];
      F.w1(wd[i]) += H1[i];
      F.w2(wd[i]) += H2[i];
    }
    const int ad[2] = {dof(e, 2), dof(e + 1, 2)};
    const double La[2] = {1 - s, s}, La1[2] = {-1 / l, 1 / l};
    for (int i = 0; i < 2; ++i) {
      if (ad[i] < 0) continue;
      F.a(ad[i]) += La[i];
      F.a1(ad[i]) += La1[i];
    }
    if (flaps_as_dofs_ && flap >= 0) F.beta(3 * ne_ + flap) = 1.0;
    return F;
  }

  // Integration stations: Gauss points of every element, split at the flap
  // ends so the flap indicator is constant on each piece.
  struct Station {
    double y, weight;
    int flap;
  };
  std::vector<Station> stations() const {
    std::vector<double> cuts;
    for (int e = 0; e <= ne_; ++e) cuts.push_back(e * le_);
    for (const auto& f : p_.flaps) {
      cuts.push_back(f.span_start * p_.semi_span);
      cuts.push_back(f.span_end * p_.semi_span);
    }
    std::sort(cuts.begin(), cuts.end());
    std::vector<Station> st;
    for (size_t i = 0; i + 1 < cuts.size(); ++i) {
      const double a = cuts[i], b = cuts[i + 1];
      if (b - a < 1e-12 * p_.semi_span) continue;
      const int flap = flap_at(0.5 * (a + b));
      for (int g = 0; g < kGauss; ++g) st.push_back({a + (b - a) * kGx[g], (b - a) * kGw[g], flap});
    }
    return st;
  }

 private:
  const WingParameters& p_;
  int ne_;
  bool flaps_as_dofs_;
  double le_ = 0.0;
  int ndof_ = 0;
};

double b_semi(const WingParameters& p) { return 0.5 * p.chord; }
double a_ea(const WingParameters& p) { return 2.0 * p.elastic_axis - 1.0; }

}  // namespace

void WingParameters::validate() const {
  const std::string ctx = "wing parameters";
  if (!(mach >= 0.0 && mach < 0.95)) {
    throw InvalidInput(ctx + ": mach = " + format_number(mach) + " must be in [0, 0.95) (Prandtl-Glauert)");
  }
  auto positive = [&](double v, const char* what) {
    if (!(v > 0.0) || !std::isfinite(v)) {
      throw InvalidInput(ctx + ": " + what + " = " + format_number(v) + " must be a finite value > 0");
    }
  };
  positive(semi_span, "semi_span");
  positive(chord, "chord");
  positive(mass_per_length, "mass_per_length");
  positive(inertia_ea, "inertia_ea");
  positive(EI, "EI");
  positive(GJ, "GJ");
  positive(rho, "rho");
  positive(velocity, "velocity");
  positive(gust_sigma, "gust_sigma");
  positive(gust_scale_length, "gust_scale_length");
  if (!(elastic_axis > 0.0 && elastic_axis < 1.0)) {
    throw InvalidInput(ctx + ": elastic_axis = " + format_number(elastic_axis) + " must be in (0, 1)");
  }
  if (!(cg > 0.0 && cg < 1.0)) throw InvalidInput(ctx + ": cg = " + format_number(cg) + " must be in (0, 1)");
  const double S = mass_per_length * (cg - elastic_axis) * chord;
  if (!(inertia_ea > S * S / mass_per_length)) {
    throw InvalidInput(ctx + ": inertia_ea = " + format_number(inertia_ea) +
                       " is below m x_cg^2: the section inertia about its centre of gravity "
                       "would be negative");
  }
  if (!(damping_ratio >= 0.0 && damping_ratio < 1.0)) {
    throw InvalidInput(ctx + ": damping_ratio = " + format_number(damping_ratio) + " must be in [0, 1)");
  }
  if (elements < 2 || elements > 400) {
    throw InvalidInput(ctx + ": elements = " + std::to_string(elements) + " must be in [2, 400]");
  }
  if (lags < 0 || lags > 12) throw InvalidInput(ctx + ": lags must be in [0, 12]");
  for (size_t i = 0; i < flaps.size(); ++i) {
    const FlapParameters& f = flaps[i];
    const std::string n = ctx + ": flap " + std::to_string(i);
    if (!(f.chord_fraction > 0.0 && f.chord_fraction < 1.0 - elastic_axis)) {
      throw InvalidInput(n + ": chord fraction " + format_number(f.chord_fraction) +
                         " must be in (0, 1 - elastic_axis): the hinge must lie aft of the "
                         "elastic axis");
    }
    if (!(f.span_start >= 0.0 && f.span_end <= 1.0 && f.span_end > f.span_start)) {
      throw InvalidInput(n + ": span [" + format_number(f.span_start) + ", " + format_number(f.span_end) +
                         "] must satisfy 0 <= start < end <= 1");
    }
    positive(f.inertia, "flap inertia");
    positive(f.actuator_stiffness, "actuator_stiffness");
    if (!(f.rate_feedback >= 0.0)) throw InvalidInput(n + ": rate_feedback must be >= 0");
    for (size_t j = 0; j < i; ++j) {
      if (f.span_start < flaps[j].span_end && flaps[j].span_start < f.span_end) {
        throw InvalidInput(n + " overlaps flap " + std::to_string(j));
      }
    }
  }
  if (sensors.empty()) throw InvalidInput(ctx + ": at least one sensor is needed");
  for (const auto& s : sensors) {
    if (!(s.span_fraction >= 0.0 && s.span_fraction <= 1.0 && s.chord_fraction >= 0.0 &&
          s.chord_fraction <= 1.0)) {
      throw InvalidInput(ctx + ": sensor '" + s.name + "' lies outside the wing");
    }
  }
  const int n_flap_modes = form == AseForm::kHammerand ? static_cast<int>(flaps.size()) : 0;
  if (modes < 1 + n_flap_modes || modes > 3 * elements + n_flap_modes) {
    throw InvalidInput(ctx + ": modes = " + std::to_string(modes) + " must be in [" +
                       std::to_string(1 + n_flap_modes) + ", " +
                       std::to_string(3 * elements + n_flap_modes) + "] for " +
                       std::to_string(elements) + " elements");
  }
  if (form == AseForm::kNasa && flaps.empty() && !gust) {
    throw InvalidInput(ctx + ": the model has no inputs (no flap and no gust)");
  }
  if (form == AseForm::kHammerand && flaps.empty() && !gust) {
    throw InvalidInput(ctx + ": the model has no inputs (no flap and no gust)");
  }
  if (reduced_frequencies.size() < 3) {
    throw InvalidInput(ctx + ": at least 3 reduced frequencies are needed");
  }
}

WingParameters wing_preset(const std::string& kind) {
  WingParameters p;
  if (kind == "goland") return p;
  if (kind == "wing40") {
    p.name = "wing40";
    p.modes = 8;
    p.lags = 3;
    return p;
  }
  if (kind == "s4t120") {
    p.name = "s4t120";
    p.modes = 30;
    p.lags = 2;
    p.elements = 24;
    p.flaps = {FlapParameters{0.2, 0.15, 0.4}, FlapParameters{0.2, 0.45, 0.7},
               FlapParameters{0.25, 0.75, 0.95}};
    p.sensors.clear();
    const double spans[4] = {0.25, 0.5, 0.75, 1.0};
    for (double s : spans) {
      p.sensors.push_back({"le_" + format_number(s), s, 0.1});
      p.sensors.push_back({"te_" + format_number(s), s, 0.9});
    }
    return p;
  }
  throw InvalidInput("unknown example model '" + kind +
                     "' (expected hammerand3, goland, wing40 or s4t120)");
}

void apply_wing_overrides(WingParameters& p, const nlohmann::json& o) {
  const std::string ctx = "wing parameters";
  if (!o.is_object()) throw InvalidInput(ctx + ": the overrides must be a JSON object");
  for (auto it = o.begin(); it != o.end(); ++it) {
    const std::string& key = it.key();
    const nlohmann::json& v = it.value();
    auto number = [&]() {
      if (!v.is_number()) throw InvalidInput(ctx + ": '" + key + "' must be a number");
      return v.get<double>();
    };
    if (key == "semi_span") p.semi_span = number();
    else if (key == "chord") p.chord = number();
    else if (key == "elastic_axis") p.elastic_axis = number();
    else if (key == "cg") p.cg = number();
    else if (key == "mass_per_length") p.mass_per_length = number();
    else if (key == "inertia_ea") p.inertia_ea = number();
    else if (key == "EI") p.EI = number();
    else if (key == "GJ") p.GJ = number();
    else if (key == "rho") p.rho = number();
    else if (key == "damping_ratio") p.damping_ratio = number();
    else if (key == "velocity") p.velocity = number();
    else if (key == "mach") p.mach = number();
    else if (key == "gust_sigma") p.gust_sigma = number();
    else if (key == "gust_scale_length") p.gust_scale_length = number();
    else if (key == "elements") {
      if (!v.is_number_integer()) throw InvalidInput(ctx + ": 'elements' must be an integer");
      p.elements = v.get<int>();
    } else if (key == "flap_chord_fraction") {
      const double x = number();
      for (auto& f : p.flaps) f.chord_fraction = x;
    } else if (key == "flap_inertia") {
      const double x = number();
      for (auto& f : p.flaps) f.inertia = x;
    } else if (key == "actuator_stiffness") {
      const double x = number();
      for (auto& f : p.flaps) f.actuator_stiffness = x;
    } else if (key == "rate_feedback") {
      const double x = number();
      for (auto& f : p.flaps) f.rate_feedback = x;
    } else if (key == "flap_span") {
      if (!v.is_array() || v.size() != 2 || !v[0].is_number() || !v[1].is_number()) {
        throw InvalidInput(ctx + ": 'flap_span' must be [start, end] (fractions of the semi-span)");
      }
      if (p.flaps.size() != 1) {
        throw InvalidInput(ctx + ": 'flap_span' applies to a model with one flap; this one has " +
                           std::to_string(p.flaps.size()));
      }
      p.flaps[0].span_start = v[0].get<double>();
      p.flaps[0].span_end = v[1].get<double>();
    } else {
      throw InvalidInput(ctx + ": unknown parameter '" + key + "' (see ase-client generate --help)");
    }
  }
}

std::string wing_override_help() {
  return "  --params FILE.json overrides the wing's physical parameters by name:\n"
         "    semi_span (m, 6.096)   chord (m, 1.8288)   elastic_axis (fraction of chord\n"
         "    from the leading edge, 0.33)   cg (fraction of chord, 0.43)\n"
         "    mass_per_length (kg/m, 35.71)   inertia_ea (kg m^2/m about the elastic\n"
         "    axis, 8.64)   EI (N m^2, 9.77e6)   GJ (N m^2, 0.987e6)   rho (kg/m^3, 1.225)\n"
         "    flap_chord_fraction (0.2)   flap_span ([start, end] fractions of the\n"
         "    semi-span, [0.5, 0.8])   flap_inertia (kg m^2/m about the hinge, 0.05)\n"
         "    actuator_stiffness (N m/rad, 2e5; [H] eq 17 k)   rate_feedback (s, 0.002;\n"
         "    [H] eq 17 a)   damping_ratio (modal, 0)   elements (beam elements, 20)\n"
         "    velocity (nominal, m/s, 100)   gust_sigma (m/s, 1)   gust_scale_length (m, 30.48)\n"
         "    mach (0: the strip theory's circulatory terms times 1/sqrt(1 - M^2), Prandtl-Glauert)\n"
         "  Defaults are the Goland wing (flutter 137.2 m/s, 70.7 rad/s).\n";
}

WingStructure wing_structure(const WingParameters& p, bool flaps_as_dofs) {
  p.validate();
  const Beam beam(p, flaps_as_dofs);
  const int nd = beam.ndof();
  WingStructure s;
  s.M = Eigen::MatrixXd::Zero(nd, nd);
  s.K = Eigen::MatrixXd::Zero(nd, nd);
  s.n_nodes_free = p.elements;
  s.n_flap_dofs = flaps_as_dofs ? static_cast<int>(p.flaps.size()) : 0;
  const double m = p.mass_per_length;
  const double S = m * (p.cg - p.elastic_axis) * p.chord;  // static imbalance, cg aft of EA
  for (const auto& st : beam.stations()) {
    const Fields F = beam.fields(st.y, st.flap);
    // Kinetic energy density: 1/2 [m w'^2 - 2 S w' alpha' + I_ea alpha'^2]
    // (the cg aft of the elastic axis moves by w - x_cg alpha), plus the flap
    // about its hinge: I_f ((alpha' + beta')^2 - alpha'^2), its own inertia
    // counted in I_ea (mass-balanced flap: no static moment about the hinge).
    Eigen::MatrixXd Me = m * F.w.transpose() * F.w -
                         S * (F.w.transpose() * F.a + F.a.transpose() * F.w) +
                         p.inertia_ea * F.a.transpose() * F.a;
    if (flaps_as_dofs && st.flap >= 0) {
      const double If = p.flaps[st.flap].inertia;
      Me += If * (F.a.transpose() * F.beta + F.beta.transpose() * F.a +
                  F.beta.transpose() * F.beta);
    }
    s.M += st.weight * Me;
    s.K += st.weight * (p.EI * F.w2.transpose() * F.w2 + p.GJ * F.a1.transpose() * F.a1);
  }
  s.M = 0.5 * (s.M + s.M.transpose());
  s.K = 0.5 * (s.K + s.K.transpose());
  return s;
}

GafTable wing_gaf_table(const WingParameters& p, const Eigen::MatrixXd& Phi, bool flaps_as_dofs,
                        bool gust) {
  const Beam beam(p, flaps_as_dofs);
  const int nm = static_cast<int>(Phi.cols());
  const int nfl = static_cast<int>(p.flaps.size());
  const int nc = flaps_as_dofs ? 0 : nfl;
  const int ng = gust ? 1 : 0;
  GafTable t;
  t.k = p.reduced_frequencies;
  t.n_modes = nm;
  t.n_controls = nc;
  t.n_gusts = ng;
  const auto stations = beam.stations();
  // Modal fields at the stations (w, alpha, beta rows, each 1 x nm).
  struct ModalStation {
    Eigen::Matrix<double, 3, Eigen::Dynamic> psi;  // rows w, alpha, beta
    double weight;
    int flap;
  };
  std::vector<ModalStation> ms;
  for (const auto& st : stations) {
    const Fields F = beam.fields(st.y, st.flap);
    ModalStation m;
    m.psi.resize(3, nm);
    m.psi.row(0) = F.w * Phi;
    m.psi.row(1) = F.a * Phi;
    m.psi.row(2) = F.beta * Phi;
    m.weight = st.weight;
    m.flap = st.flap;
    ms.push_back(std::move(m));
  }
  for (double k : t.k) {
    Eigen::MatrixXcd Q = Eigen::MatrixXcd::Zero(nm, nm + nc + ng);
    for (const auto& m : ms) {
      AirfoilSection sec{b_semi(p), a_ea(p), 1.0, prandtl_glauert_factor(p.mach)};
      if (m.flap >= 0) sec.hinge = 1.0 - 2.0 * p.flaps[m.flap].chord_fraction;
      const Eigen::Matrix<cdouble, 3, 4> Sx = section_loads(sec, k);
      const Eigen::MatrixXcd psi = m.psi.cast<cdouble>();
      // Generalized forces: virtual work of (L, M_alpha, M_beta) on each mode.
      Q.leftCols(nm) += m.weight * psi.transpose() * Sx.leftCols(3) * psi;
      if (!flaps_as_dofs && m.flap >= 0) Q.col(nm + m.flap) += m.weight * psi.transpose() * Sx.col(2);
      if (gust) Q.col(nm + nc) += m.weight * psi.transpose() * Sx.col(3);
    }
    t.Q.push_back(Q);
  }
  return t;
}

GeneratedWing generate_wing(const WingParameters& p) {
  p.validate();
  const bool hammerand = p.form == AseForm::kHammerand;
  const bool gust = p.gust || !hammerand;
  const int nfl = static_cast<int>(p.flaps.size());
  const WingStructure s = wing_structure(p, hammerand);
  // [H] eq 5 on the FE matrices. With the flaps as free-hinge DOFs the
  // lowest modes are their rigid rotations (omega = 0); the actuator
  // stiffness enters later by eq 24.
  const Eigen::MatrixXd Cfe = Eigen::MatrixXd::Zero(s.M.rows(), s.M.cols());
  ModalReduction red = modal_reduction(s.M, Cfe, s.K, p.modes);
  if (p.damping_ratio > 0.0) {
    red.damping = (2.0 * p.damping_ratio * red.omega).asDiagonal();
  }
  GeneratedWing g;
  g.natural_frequencies = red.omega;
  g.table = wing_gaf_table(p, red.Phi, hammerand, gust);
  RfaFitOptions fo;
  fo.n_lags = p.lags;
  fo.lags = p.lag_values;
  fo.optimize_lags = p.lag_values.empty();
  RfaFit fit = fit_roger(g.table, fo);
  g.fit = fit.report;

  AseModel& m = g.model;
  m.name = p.name + (hammerand ? "" : "_nasa");
  m.form = p.form;
  m.mass = red.mass;
  m.damping = red.damping;
  m.stiffness = red.stiffness;
  for (int i = 0; i < p.modes; ++i) m.mode_names.push_back("mode" + std::to_string(i + 1));
  m.aero = fit.rfa;
  m.reference_chord = p.chord;
  m.density = p.rho;
  m.flight = FlightCondition::from_density(p.velocity, p.rho);
  m.output_kind = p.output_kind;
  m.gust.enabled = gust;
  m.gust.sigma = p.gust_sigma;
  m.gust.scale_length = p.gust_scale_length;
  // Sensors: vertical displacement (up) at chord position x: w - (x - x_ea) alpha
  // (- (x - x_hinge) beta on a flap modelled as a DOF).
  const Beam beam(p, hammerand);
  m.sensors.resize(static_cast<int>(p.sensors.size()), p.modes);
  for (size_t i = 0; i < p.sensors.size(); ++i) {
    const SensorPoint& sp = p.sensors[i];
    const double y = sp.span_fraction * p.semi_span;
    const int flap = beam.flap_at(y);
    const Fields F = beam.fields(y, flap);
    const double dx = (sp.chord_fraction - p.elastic_axis) * p.chord;
    Eigen::RowVectorXd row = F.w - dx * F.a;
    if (hammerand && flap >= 0) {
      const double xh = (1.0 - p.flaps[flap].chord_fraction) * p.chord;
      const double dh = sp.chord_fraction * p.chord - xh;
      if (dh > 0) row -= dh * F.beta;
    }
    m.sensors.row(static_cast<int>(i)) = row * red.Phi;
    m.sensor_names.push_back(sp.name);
  }
  for (int f = 0; f < nfl; ++f) {
    ControlSurface cs;
    cs.name = "flap" + std::to_string(f + 1);
    if (hammerand) {
      // eq 18: delta = r xi, r = the flap DOF's row of Phi.
      cs.r = red.Phi.row(3 * p.elements + f);
      cs.stiffness = p.flaps[f].actuator_stiffness;
      cs.rate_feedback = p.flaps[f].rate_feedback;
    } else {
      cs.actuator = nasa_actuator();
    }
    m.controls.push_back(cs);
  }
  std::vector<double> w(red.omega.data(), red.omega.data() + red.omega.size());
  m.metadata = {
      {"generator", "ase-client generate"},
      {"kind", p.name},
      {"form", to_string(p.form)},
      {"natural_frequencies_rad_s", w},
      {"rfa_fit_error", {{"modes", g.fit.modes}, {"controls", g.fit.controls},
                         {"gusts", g.fit.gusts}, {"overall", g.fit.overall}}},
      {"lags", m.aero.lags},
      {"lags_optimized", fo.optimize_lags},
      {"elements", p.elements},
      {"mach", p.mach},
  };
  m.validate("generate_wing");
  return g;
}

StateSpace hammerand_three_state() {
  Eigen::MatrixXd A(3, 3), B(3, 1), C(1, 3);
  A << 0, 1, 0, -5.9409e7, -13233.2, -1.1526e6, 0, 1, -6821.76;  // [H] eq 79
  B << 0, -1.4939e9, 0;                                          // eq 80
  C << 1, 0, 0;                                                  // eq 83 (displacement)
  StateSpace sys = make_state_space(A, B, C, Eigen::MatrixXd(),
                                    {StateKind::kDisplacement, StateKind::kVelocity, StateKind::kLag},
                                    OutputKind::kDisplacement);
  sys.name = "hammerand3";
  return sys;
}

}  // namespace ase
