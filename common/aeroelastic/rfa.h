#pragma once
// Roger's rational function approximation of generalized aerodynamic forces
// ([H] Hammerand et al. 2011, eq 8; K. L. Roger, "Airplane math modeling
// methods for active control design", AGARD CP-228, 1977):
//
//   Q(p) ~= A0 + p A1 + p^2 A2 + sum_l  p B^l / (p + beta^l),   p = i k,
//
// fitted by linear least squares to a table Q(i k_j) for given lags beta^l,
// term by term (each entry of Q separately; the design matrix is the same for
// every entry, so one QR factorization serves all of them).
//
// The table's columns come in three classes, in this order: the structural
// modes (n_modes, square with the rows), the control surfaces (n_controls:
// forces due to a prescribed surface rotation, [N] eqs A5-A6) and the gusts
// (n_gusts: forces per unit gust angle w_g / V, [N] eq A3).
#include <Eigen/Dense>
#include <complex>
#include <string>
#include <vector>

namespace ase {

/// Generalized aerodynamic forces tabulated at reduced frequencies, as a
/// doublet-lattice code writes them: Q[j] is the (rows x cols) complex matrix
/// at k[j]; cols = n_modes + n_controls + n_gusts, rows = n_modes.
struct GafTable {
  std::vector<double> k;
  std::vector<Eigen::MatrixXcd> Q;
  int n_modes = 0, n_controls = 0, n_gusts = 0;
  /// Checks counts, shapes, k >= 0 strictly increasing, finite entries.
  /// @throws ase::InvalidInput naming the problem.
  void validate(const std::string& context = "GafTable") const;
};

/// The fitted coefficients of [H] eq 8.
struct RogerRfa {
  Eigen::MatrixXd A0, A1, A2;        ///< rows x cols
  std::vector<Eigen::MatrixXd> B;    ///< B^l, one per lag, rows x cols
  std::vector<double> lags;          ///< beta^l > 0, distinct
  int n_modes = 0, n_controls = 0, n_gusts = 0;
  int rows() const { return static_cast<int>(A0.rows()); }
  int cols() const { return static_cast<int>(A0.cols()); }
  /// Q(p) of eq 8 at complex p (p = i k on the imaginary axis).
  Eigen::MatrixXcd evaluate(std::complex<double> p) const;
  /// Shapes, positive distinct lags, finite entries.
  void validate(const std::string& context = "RogerRfa") const;
};

struct RfaFitOptions {
  /// Lags beta^l (> 0, distinct). Empty: default_lags(n_lags, k_max).
  std::vector<double> lags;
  int n_lags = 2;
  /// Match Q(0) exactly (A0 = Re Q(0) - sum B^l * 0 = Re Q(0)); needs k[0] = 0.
  bool match_steady = true;
  /// Fit A2 (apparent mass) for the gust columns. Off by default: a Dryden
  /// gust filter of relative degree one has no second derivative, so [N]'s
  /// A2 gust term cannot be realized (see ase_model.h).
  bool gust_acceleration_term = false;
  /// Choose the lags by minimizing the worst relative fit error over the
  /// column classes (Nelder-Mead on log beta, started from `lags` or
  /// default_lags): the fit stays linear least squares for every trial set
  /// (the approach of Tiffany and Adams, NASA TP-2776, for lag selection).
  /// Trial lags are confined to [1e-3 k_max, 2 k_max].
  bool optimize_lags = false;
  int optimize_evaluations = 400;
};

/// Lags spread over the tabulated range as Tiffany and Adams recommend
/// (NASA TP-2776, 1988): beta_l = 1.7 k_max (l / (n + 1))^2, l = 1..n.
std::vector<double> default_lags(int n_lags, double k_max);

/// Fit error per column class, relative to the largest |Q| entry of that
/// class over the whole table: max_{j,r,c in class} |Q_fit - Q| / max|Q|.
struct RfaFitReport {
  double modes = 0.0, controls = 0.0, gusts = 0.0;  ///< max relative error
  double modes_rms = 0.0, controls_rms = 0.0, gusts_rms = 0.0;
  double overall = 0.0;  ///< max relative error over all columns (relative to max |Q|)
  /// Per fitted term: Frobenius norm of A0, A1, A2, B^1.. (to spot
  /// ill-determined terms).
  std::vector<double> term_norms;
};

struct RfaFit {
  RogerRfa rfa;
  RfaFitReport report;
  /// The lags the fit started from (equal to rfa.lags unless optimized).
  std::vector<double> initial_lags;
  int lag_evaluations = 0;  ///< fits tried by the lag optimization
};

/// Least-squares fit of eq 8 to the table, entry by entry.
/// Real part at k: A0 - k^2 A2 + sum B^l k^2 / (k^2 + beta_l^2);
/// imaginary part: k A1 + sum B^l k beta_l / (k^2 + beta_l^2).
/// @throws ase::InvalidInput for a malformed table, bad lags, fewer
/// tabulated frequencies than unknowns, or match_steady without k = 0.
RfaFit fit_roger(const GafTable& table, const RfaFitOptions& options = {});

/// The error report of a given approximation against a table.
RfaFitReport rfa_fit_error(const GafTable& table, const RogerRfa& rfa);

}  // namespace ase
