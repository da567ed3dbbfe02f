#pragma once
// Controllability and observability Gramians of a stable system
//   A W_c + W_c A^T + B B^T = 0,   A^T W_o + W_o A + C^T C = 0   ([H] eqs 51-54)
// from ONE real Schur form of A, with residual diagnostics ([H] eqs 76-77) and
// the Hankel singular values sigma_i = sqrt(lambda_i(W_c W_o)).

#include <Eigen/Dense>

#include <memory>

#include "core/job_control.h"
#include <string>

#include "linalg/lapack.h"
#include "linalg/lyapunov.h"

namespace ase {

enum class LyapunovMethod {
  kHammarling,      ///< Cholesky factors directly (SLICOT SB03OD); default
  kBartelsStewart,  ///< full Gramians (DGEES + DTRSYL3), factors by eigendecomposition
};
/// "hammarling", "bartels-stewart".
std::string to_string(LyapunovMethod m);
/// "hammarling", "bartels-stewart" (or "bs"). @throws InvalidInput naming the text.
LyapunovMethod parse_lyapunov_method(const std::string& text);

struct GramianResult {
  Eigen::MatrixXd L_c, L_o;  ///< W_c = L_c L_c^T, W_o = L_o L_o^T
  /// The Gramians themselves: formed (two n^3 products) only when residuals
  /// are asked for or the method is Bartels-Stewart; empty otherwise.
  Eigen::MatrixXd W_c, W_o;
  LyapunovResidual residual_c, residual_o;
  /// Hankel singular values, descending: the singular values of L_o^T L_c
  /// (square-root approach: relative accuracy is kept far below sigma_1,
  /// unlike forming eig(W_c W_o)).
  Eigen::VectorXd hsv;
  /// Thin SVD of L_o^T L_c = U_h diag(hsv) V_h^T (for square-root balancing):
  /// every column, or only the leading ones (see leading_singular_vectors).
  Eigen::MatrixXd U_h, V_h;
  /// With compute_gramians(..., all_singular_vectors = false): the bidiagonal
  /// form of L_o^T L_c, kept for leading_singular_vectors.
  std::shared_ptr<const lapack::PartialSvd> hsv_svd;
  /// Sets U_h and V_h to the k leading singular vector pairs (DBDSVDX on the
  /// kept bidiagonal form, then DORMBR); a no-op when they already have k or
  /// more columns. @throws InvalidInput when there is no kept form and fewer
  /// than k columns, or k > n.
  void leading_singular_vectors(int k);
};

/// compute_gramians runs the two Hammarling factors on two threads, each
/// with a single-threaded BLAS (lapack::SingleThreadedBlas), when the order
/// is at least this, no residuals are asked for and the process has two BLAS
/// threads or more (a server whose workers share the cores has one). The
/// job's timings then have one stage, kConcurrentGramiansStage, in place of
/// "controllability Gramian" and "observability Gramian".
inline constexpr int kConcurrentGramianOrder = 200;
inline constexpr const char* kConcurrentGramiansStage = "Gramians (both, on two threads)";

/// @pre schur is the real Schur form of A (A = U T U^T) and A is Hurwitz.
/// @throws InvalidInput on shape mismatch or unstable A; Cancelled via ctl.
/// Cost: O(n^3): two Lyapunov solves on the shared Schur form, two residual
/// evaluations (4 GEMMs) and one n x n SVD.
/// all_singular_vectors = false: the Hankel singular values only (the
/// bidiagonal reduction and dqds, PartialSvd; 0.9 s instead of 2.0 s for
/// DGESDD with vectors at n = 2000), the vectors on request by
/// GramianResult::leading_singular_vectors.
GramianResult compute_gramians(const lapack::RealSchur& schur,
                               const Eigen::Ref<const Eigen::MatrixXd>& A,
                               const Eigen::Ref<const Eigen::MatrixXd>& B,
                               const Eigen::Ref<const Eigen::MatrixXd>& C,
                               LyapunovMethod method = LyapunovMethod::kHammarling,
                               const JobControl* ctl = nullptr, bool residuals = true,
                               bool all_singular_vectors = true);

/// One Gramian: W = L L^T with its residual (both left empty/zero for the
/// Hammarling method when `residual` is false, e.g. when the caller evaluates
/// it in other coordinates).
struct GramianFactor {
  Eigen::MatrixXd L, W;
  LyapunovResidual residual;
};
/// Controllability Gramian of (A, B): A W + W A^T + B B^T = 0. Same
/// preconditions and errors as compute_gramians. O(n^3) given the Schur form.
GramianFactor controllability_gramian(const lapack::RealSchur& schur,
                                      const Eigen::Ref<const Eigen::MatrixXd>& A,
                                      const Eigen::Ref<const Eigen::MatrixXd>& B,
                                      LyapunovMethod method = LyapunovMethod::kHammarling,
                                      bool residual = true, const JobControl* ctl = nullptr);
/// Observability Gramian of (A, C): A^T W + W A + C^T C = 0.
GramianFactor observability_gramian(const lapack::RealSchur& schur,
                                    const Eigen::Ref<const Eigen::MatrixXd>& A,
                                    const Eigen::Ref<const Eigen::MatrixXd>& C,
                                    LyapunovMethod method = LyapunovMethod::kHammarling,
                                    bool residual = true, const JobControl* ctl = nullptr);

/// How residual_in_original_coordinates evaluates ||R||_F and ||W||_F.
enum class ResidualEvaluation {
  kExact,     ///< formed on the lower triangle: 5-6 n^3 flops
  kEstimate,  ///< Gaussian probes: O(n^2) flops per probe
  kAuto,      ///< exact up to kExactResidualLimit states, estimated above
};
/// Order above which kAuto estimates the residual (the exact one took 1.6 s
/// for both Gramians at n = 2000, against 2.0 s for the Schur form).
constexpr int kExactResidualLimit = 500;
/// Probes of the estimate (see residual_in_original_coordinates).
constexpr int kResidualProbes = 32;

/// Residual of a Gramian W_s = L_s L_s^T computed in Schur coordinates
/// (A = U T U^T), evaluated in the ORIGINAL coordinates of A, as the paper's
/// eps of eqs 76-77 is: W = (U L_s)(U L_s)^T and Q = G G^T (controllability,
/// G n x m) or G^T G (observability, G p x n), never forming W.
///  - kExact: U L_s (a DTRMM when L_s is triangular), one GEMM, one DSYR2K
///    and one DSYRK (5 n^3 flops for a triangular L_s).
///  - kEstimate: ||R||_F^2 = E ||R w||^2 for w ~ N(0, I) (the Gaussian trace
///    estimator of tr(R^T R), Hutchinson 1990; Avron and Toledo 2011), with
///    k = kResidualProbes probes in one block Omega, R Omega applied as
///    op(A) (W Omega) + W (op(A)^T Omega) + G (G^T Omega) in O(k n^2) flops;
///    ||W||_F from the same W Omega; ||A||_F and ||Q||_F = ||G^T G||_F exact.
///    For symmetric R with eigenvalues l_i the squared estimate has relative
///    standard deviation sqrt(2 sum l^4 / (sum l^2)^2 / k) <= 0.25; its worst
///    case, rank one, is chi^2_k / k, below 1/4 (the norm below half) with
///    probability 4.9e-6. The probes come from a fixed seed: the same input
///    gives the same estimate.
/// `probes` of the result is 0 when exact, else k.
LyapunovResidual residual_in_original_coordinates(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& U,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& L_s,
                                                  const Eigen::Ref<const Eigen::MatrixXd>& G,
                                                  LyapunovForm form,
                                                  ResidualEvaluation how = ResidualEvaluation::kAuto);

/// Factor L with X = L L^T of a symmetric positive semidefinite X, by the
/// symmetric eigendecomposition with negative (rounding) eigenvalues set to 0.
Eigen::MatrixXd psd_factor(const Eigen::Ref<const Eigen::MatrixXd>& X);

}  // namespace ase
