// Closed-loop frequency-weighted balanced truncation of a controller
// (control/closed_loop.h, balanced_controller).
#include <sstream>

#include "control/closed_loop.h"
#include "core/errors.h"
#include "linalg/lapack.h"
#include "linalg/lyapunov.h"
#include "reduction/gramians.h"
#include "reduction/square_root.h"

namespace ase {

Controller balanced_controller(const SynthesisPlant& plant, const Controller& full, int order,
                               Eigen::VectorXd* sigma) {
  const int n = plant.n(), nc = full.order();
  if (order < 1 || order > nc) {
    throw InvalidInput("balanced_controller: order " + std::to_string(order) + " is not in [1, " +
                       std::to_string(nc) + "]");
  }
  const Eigen::MatrixXd D = full.D.size() ? full.D : Eigen::MatrixXd::Zero(plant.Gu.cols(), plant.H.rows());
  const Eigen::MatrixXd Acl = closed_loop(plant, full);
  const lapack::RealSchur schur = lapack::real_schur(Acl);
  double abscissa = -1e300;
  for (Eigen::Index i = 0; i < schur.eigenvalues.size(); ++i) abscissa = std::max(abscissa, schur.eigenvalues(i).real());
  if (!(abscissa < 0)) {
    std::ostringstream os;
    os << "balanced_controller: the closed loop with the full controller is unstable (spectral abscissa " << abscissa
       << "): its Gramians do not exist";
    throw InvalidInput(os.str());
  }
  // Injected at the controller's input: x' gets G_u D r, x_c' gets B r.
  Eigen::MatrixXd Br(n + nc, plant.H.rows());
  Br << plant.Gu * D, full.B;
  // Observed at the controller's output: u = D H x + C x_c.
  Eigen::MatrixXd Cu(plant.Gu.cols(), n + nc);
  Cu << D * plant.H, full.C;
  const Eigen::MatrixXd P = solve_lyapunov(schur, Br * Br.transpose(), LyapunovForm::kControllability);
  const Eigen::MatrixXd Q = solve_lyapunov(schur, Cu.transpose() * Cu, LyapunovForm::kObservability);
  const Eigen::MatrixXd Lc = psd_factor(P.bottomRightCorner(nc, nc));
  const Eigen::MatrixXd Lo = psd_factor(Q.bottomRightCorner(nc, nc));
  const Eigen::BDCSVD<Eigen::MatrixXd> svd(Lo.transpose() * Lc, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const Eigen::VectorXd s = svd.singularValues();
  if (sigma) *sigma = s;
  const int rank = numerical_rank(s);
  if (order > rank) {
    throw InvalidInput("balanced_controller: order " + std::to_string(order) +
                       " is above the rank of the weighted Gramians (" + std::to_string(rank) + ")");
  }
  const SquareRootBases b = square_root_bases(Lc, Lo, svd.matrixU(), svd.matrixV(), s, order);
  Controller k;
  k.A = b.T_l.transpose() * full.A * b.T_r;
  k.B = b.T_l.transpose() * full.B;
  k.C = full.C * b.T_r;
  k.D = D;
  return k;
}

}  // namespace ase
