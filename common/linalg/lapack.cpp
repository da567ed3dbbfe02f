#include "linalg/lapack.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "core/errors.h"

extern "C" {
typedef int (*dgees_select_t)(const double*, const double*);
void dgees_(const char* jobvs, const char* sort, dgees_select_t select, const int* n, double* a,
            const int* lda, int* sdim, double* wr, double* wi, double* vs, const int* ldvs,
            double* work, const int* lwork, int* bwork, int* info);
void dtrsyl3_(const char* trana, const char* tranb, const int* isgn, const int* m, const int* n,
              const double* a, const int* lda, const double* b, const int* ldb, double* c,
              const int* ldc, double* scale, int* iwork, const int* liwork, double* swork,
              const int* ldswork, int* info);
}

namespace ase::lapack {
namespace {

// DGEES takes a plain function pointer; the selector for the current call is
// kept per thread so concurrent jobs on a pool do not interfere.
thread_local const std::function<bool(std::complex<double>)>* t_select = nullptr;

int select_trampoline(const double* wr, const double* wi) {
  return (*t_select)(std::complex<double>(*wr, *wi)) ? 1 : 0;
}

void check_info(const char* routine, int info) {
  if (info < 0) {
    throw NumericalError(std::string(routine) + ": argument " + std::to_string(-info) +
                         " had an illegal value");
  }
}

}  // namespace

RealSchur real_schur(const Eigen::Ref<const Eigen::MatrixXd>& A,
                     const std::function<bool(std::complex<double>)>& select) {
  const int n = static_cast<int>(A.rows());
  if (A.cols() != n) throw InvalidInput("real_schur: A must be square");
  RealSchur s;
  s.T = A;
  s.U.resize(n, n);
  if (n == 0) return s;
  std::vector<double> wr(n), wi(n);
  std::vector<int> bwork(n);
  int sdim = 0, info = 0, lwork = -1;
  double work_query = 0;
  const char jobvs = 'V', sort = select ? 'S' : 'N';
  t_select = select ? &select : nullptr;
  dgees_(&jobvs, &sort, select ? select_trampoline : nullptr, &n, s.T.data(), &n, &sdim, wr.data(),
         wi.data(), s.U.data(), &n, &work_query, &lwork, bwork.data(), &info);
  check_info("DGEES", info);
  lwork = static_cast<int>(work_query);
  std::vector<double> work(std::max(1, lwork));
  dgees_(&jobvs, &sort, select ? select_trampoline : nullptr, &n, s.T.data(), &n, &sdim, wr.data(),
         wi.data(), s.U.data(), &n, work.data(), &lwork, bwork.data(), &info);
  t_select = nullptr;
  check_info("DGEES", info);
  if (info > 0 && info <= n) {
    throw NumericalError("real_schur: DGEES failed to converge (INFO = " + std::to_string(info) +
                         ")");
  }
  if (info == n + 1) {
    throw NumericalError(
        "real_schur: DGEES could not reorder the Schur form (eigenvalues too close; INFO = n+1)");
  }
  // INFO = n+2 (rounding changed which eigenvalues satisfy select) is benign:
  // sdim counts the ones that satisfy it after reordering.
  s.eigenvalues.resize(n);
  for (int i = 0; i < n; ++i) s.eigenvalues(i) = {wr[i], wi[i]};
  s.n_selected = sdim;
  return s;
}

double trsyl(char trans_a, char trans_b, int isgn, const Eigen::Ref<const Eigen::MatrixXd>& A,
             const Eigen::Ref<const Eigen::MatrixXd>& B, Eigen::Ref<Eigen::MatrixXd> C) {
  const int m = static_cast<int>(C.rows()), n = static_cast<int>(C.cols());
  if (m == 0 || n == 0) return 1.0;
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride());
  const int ldc = static_cast<int>(C.outerStride());
  double scale = 1.0;
  int info = 0;
  // Workspace query, as LAPACKE_dtrsyl3 does: IWORK(1) and SWORK(1:2).
  int iwork_query = 0, liwork = -1, ldswork = -1;
  double swork_query[2] = {0, 0};
  dtrsyl3_(&trans_a, &trans_b, &isgn, &m, &n, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
           &scale, &iwork_query, &liwork, swork_query, &ldswork, &info);
  check_info("DTRSYL3", info);
  liwork = std::max(1, iwork_query);
  ldswork = std::max(1, static_cast<int>(swork_query[0]));
  const int swork_cols = std::max(1, static_cast<int>(swork_query[1]));
  std::vector<int> iwork(liwork);
  std::vector<double> swork(static_cast<size_t>(ldswork) * swork_cols);
  dtrsyl3_(&trans_a, &trans_b, &isgn, &m, &n, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
           &scale, iwork.data(), &liwork, swork.data(), &ldswork, &info);
  check_info("DTRSYL3", info);
  if (info == 1) {
    throw NumericalError(
        "trsyl: DTRSYL3 reports (nearly) common eigenvalues of op(A) and -isgn*op(B): the "
        "Sylvester/Lyapunov equation is singular or nearly so (is A stable?)");
  }
  return scale;
}

}  // namespace ase::lapack

extern "C" void dgesdd_(const char* jobz, const int* m, const int* n, double* a, const int* lda,
                        double* s, double* u, const int* ldu, double* vt, const int* ldvt,
                        double* work, const int* lwork, int* iwork, int* info);

namespace ase::lapack {
namespace {
Svd gesdd(const Eigen::Ref<const Eigen::MatrixXd>& M, char jobz) {
  const int m = static_cast<int>(M.rows()), n = static_cast<int>(M.cols());
  const int k = std::min(m, n);
  Svd out;
  out.s.resize(k);
  if (k == 0) return out;
  Eigen::MatrixXd a = M;
  Eigen::MatrixXd u, vt;
  int ldu = 1, ldvt = 1;
  if (jobz == 'S') {
    u.resize(m, k);
    vt.resize(k, n);
    ldu = m;
    ldvt = k;
  }
  std::vector<int> iwork(8 * static_cast<size_t>(k));
  int info = 0, lwork = -1;
  double wq = 0, dummy = 0;
  dgesdd_(&jobz, &m, &n, a.data(), &m, out.s.data(), jobz == 'S' ? u.data() : &dummy, &ldu,
          jobz == 'S' ? vt.data() : &dummy, &ldvt, &wq, &lwork, iwork.data(), &info);
  check_info("DGESDD", info);
  lwork = static_cast<int>(wq) + 1;
  std::vector<double> work(lwork);
  dgesdd_(&jobz, &m, &n, a.data(), &m, out.s.data(), jobz == 'S' ? u.data() : &dummy, &ldu,
          jobz == 'S' ? vt.data() : &dummy, &ldvt, work.data(), &lwork, iwork.data(), &info);
  check_info("DGESDD", info);
  if (info > 0) throw NumericalError("svd: DGESDD did not converge (INFO = " + std::to_string(info) + ")");
  if (jobz == 'S') {
    out.U = std::move(u);
    out.V = vt.transpose();
  }
  return out;
}
}  // namespace

Eigen::VectorXd singular_values(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  return gesdd(M, 'N').s;
}
Svd svd(const Eigen::Ref<const Eigen::MatrixXd>& M) { return gesdd(M, 'S'); }

}  // namespace ase::lapack

extern "C" void dgeqrf_(const int* m, const int* n, double* a, const int* lda, double* tau,
                        double* work, const int* lwork, int* info);

namespace ase::lapack {

namespace {
/// DGEQRF in place: R in the upper triangle of a, the reflectors below it
/// with their factors in tau (min(m, n) of them). a must not be empty.
void geqrf(Eigen::MatrixXd& a, std::vector<double>& tau) {
  const int m = static_cast<int>(a.rows()), n = static_cast<int>(a.cols());
  tau.resize(std::min(m, n));
  int info = 0, lwork = -1;
  double wq = 0;
  dgeqrf_(&m, &n, a.data(), &m, tau.data(), &wq, &lwork, &info);
  check_info("DGEQRF", info);
  lwork = std::max(1, static_cast<int>(wq));
  std::vector<double> work(lwork);
  dgeqrf_(&m, &n, a.data(), &m, tau.data(), work.data(), &lwork, &info);
  check_info("DGEQRF", info);
}
}  // namespace

Eigen::MatrixXd qr_r(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int k = static_cast<int>(std::min(M.rows(), M.cols()));
  if (k == 0) return Eigen::MatrixXd::Zero(k, M.cols());
  Eigen::MatrixXd a = M;
  std::vector<double> tau;
  geqrf(a, tau);
  return a.topRows(k).triangularView<Eigen::Upper>();
}

}  // namespace ase::lapack

extern "C" void dtpqrt_(const int* m, const int* n, const int* l, const int* nb, double* a,
                        const int* lda, double* b, const int* ldb, double* t, const int* ldt,
                        double* work, int* info);

namespace ase::lapack {

void triangular_pair_qr(Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
  const int n = static_cast<int>(A.rows());
  if (A.cols() != n || B.rows() != n || B.cols() != n) {
    throw InvalidInput("triangular_pair_qr: A and B must be n x n");
  }
  if (n == 0) return;
  const int nb = std::min(n, 64);
  std::vector<double> t(static_cast<size_t>(nb) * n), work(static_cast<size_t>(nb) * n);
  int info = 0;
  dtpqrt_(&n, &n, &n, &nb, A.data(), &n, B.data(), &n, t.data(), &nb, work.data(), &info);
  check_info("DTPQRT", info);
  A = A.triangularView<Eigen::Upper>();
}

}  // namespace ase::lapack

extern "C" {
void dgetrf_(const int* m, const int* n, double* a, const int* lda, int* ipiv, int* info);
double dlange_(const char* norm, const int* m, const int* n, const double* a, const int* lda,
               double* work);
void dgecon_(const char* norm, const int* n, const double* a, const int* lda, const double* anorm,
             double* rcond, double* work, int* iwork, int* info);
void dgetrs_(const char* trans, const int* n, const int* nrhs, const double* a, const int* lda,
             const int* ipiv, double* b, const int* ldb, int* info);
}

namespace ase::lapack {

Lu lu_factor(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int n = static_cast<int>(M.rows());
  if (M.cols() != n) throw InvalidInput("lu_factor: M must be square");
  Lu out;
  out.LU = M;
  out.ipiv.assign(static_cast<size_t>(std::max(1, n)), 0);
  if (n == 0) {
    out.rcond = 1;
    return out;
  }
  const char norm = '1';
  std::vector<double> work(4 * static_cast<size_t>(n));
  std::vector<int> iwork(n);
  const double anorm = dlange_(&norm, &n, &n, out.LU.data(), &n, work.data());
  int info = 0;
  dgetrf_(&n, &n, out.LU.data(), &n, out.ipiv.data(), &info);
  check_info("DGETRF", info);
  if (info > 0) {
    out.singular = true;
    out.rcond = 0;
    return out;
  }
  dgecon_(&norm, &n, out.LU.data(), &n, &anorm, &out.rcond, work.data(), iwork.data(), &info);
  check_info("DGECON", info);
  return out;
}

Eigen::MatrixXd lu_solve(const Lu& lu, char trans, const Eigen::Ref<const Eigen::MatrixXd>& B) {
  const int n = static_cast<int>(lu.LU.rows());
  if (B.rows() != n) throw InvalidInput("lu_solve: B must have as many rows as the factored matrix");
  if (lu.singular) throw NumericalError("lu_solve: the factored matrix is exactly singular");
  Eigen::MatrixXd X = B;
  const int nrhs = static_cast<int>(X.cols());
  if (n == 0 || nrhs == 0) return X;
  int info = 0;
  dgetrs_(&trans, &n, &nrhs, lu.LU.data(), &n, lu.ipiv.data(), X.data(), &n, &info);
  check_info("DGETRS", info);
  return X;
}

}  // namespace ase::lapack

extern "C" {
void dorgqr_(const int* m, const int* n, const int* k, double* a, const int* lda, const double* tau,
             double* work, const int* lwork, int* info);
void dgeev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda, double* wr,
            double* wi, double* vl, const int* ldvl, double* vr, const int* ldvr, double* work,
            const int* lwork, int* info);
void dggev_(const char* jobvl, const char* jobvr, const int* n, double* a, const int* lda, double* b,
            const int* ldb, double* alphar, double* alphai, double* beta, double* vl, const int* ldvl,
            double* vr, const int* ldvr, double* work, const int* lwork, int* info);
void dgebal_(const char* job, const int* n, double* a, const int* lda, int* ilo, int* ihi, double* scale,
             int* info);
}

namespace ase::lapack {

double balanced_frobenius_norm(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int n = static_cast<int>(M.rows());
  if (n == 0) return 0;
  Eigen::MatrixXd a = M;
  std::vector<double> scale(n);
  int ilo = 0, ihi = 0, info = 0;
  dgebal_("S", &n, a.data(), &n, &ilo, &ihi, scale.data(), &info);
  check_info("DGEBAL", info);
  return a.norm();
}

Eigen::VectorXd balancing_scaling(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int n = static_cast<int>(M.rows());
  if (M.cols() != n) throw InvalidInput("balancing_scaling: M must be square");
  Eigen::VectorXd scale = Eigen::VectorXd::Ones(n);
  if (n == 0) return scale;
  Eigen::MatrixXd a = M;
  int ilo = 0, ihi = 0, info = 0;
  dgebal_("S", &n, a.data(), &n, &ilo, &ihi, scale.data(), &info);
  check_info("DGEBAL", info);
  return scale;
}

Eigen::MatrixXd qr_q(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int m = static_cast<int>(M.rows()), n = static_cast<int>(M.cols());
  const int k = std::min(m, n);
  if (k == 0) return Eigen::MatrixXd::Zero(m, k);
  Eigen::MatrixXd a = M;
  std::vector<double> tau;
  geqrf(a, tau);
  a.conservativeResize(m, k);
  int info = 0, lwork = -1;
  double wq = 0;
  dorgqr_(&m, &k, &k, a.data(), &m, tau.data(), &wq, &lwork, &info);
  check_info("DORGQR", info);
  lwork = std::max(1, static_cast<int>(wq));
  std::vector<double> work(lwork);
  dorgqr_(&m, &k, &k, a.data(), &m, tau.data(), work.data(), &lwork, &info);
  check_info("DORGQR", info);
  return a;
}

Eigen::VectorXcd eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& M) {
  const int n = static_cast<int>(M.rows());
  if (M.cols() != n) throw InvalidInput("eigenvalues: M must be square");
  if (n == 0) return Eigen::VectorXcd(0);
  Eigen::MatrixXd a = M;
  std::vector<double> wr(n), wi(n);
  const char no = 'N';
  const int one = 1;
  double dummy = 0, wq = 0;
  int info = 0, lwork = -1;
  dgeev_(&no, &no, &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one, &wq, &lwork, &info);
  check_info("DGEEV", info);
  lwork = std::max(1, static_cast<int>(wq));
  std::vector<double> work(lwork);
  dgeev_(&no, &no, &n, a.data(), &n, wr.data(), wi.data(), &dummy, &one, &dummy, &one, work.data(), &lwork,
         &info);
  check_info("DGEEV", info);
  if (info > 0) throw NumericalError("DGEEV: the QR algorithm did not converge (INFO = " + std::to_string(info) + ")");
  Eigen::VectorXcd out(n);
  for (int i = 0; i < n; ++i) out(i) = std::complex<double>(wr[i], wi[i]);
  return out;
}

GeneralizedEigenvalues generalized_eigenvalues(const Eigen::Ref<const Eigen::MatrixXd>& A,
                                               const Eigen::Ref<const Eigen::MatrixXd>& B) {
  const int n = static_cast<int>(A.rows());
  if (A.cols() != n || B.rows() != n || B.cols() != n) {
    throw InvalidInput("generalized_eigenvalues: A and B must be square and of the same size");
  }
  GeneralizedEigenvalues out;
  out.alpha.resize(n);
  out.beta.resize(n);
  if (n == 0) return out;
  Eigen::MatrixXd a = A, b = B;
  std::vector<double> ar(n), ai(n);
  const char no = 'N';
  const int one = 1;
  double dummy = 0, wq = 0;
  int info = 0, lwork = -1;
  dggev_(&no, &no, &n, a.data(), &n, b.data(), &n, ar.data(), ai.data(), out.beta.data(), &dummy, &one, &dummy,
         &one, &wq, &lwork, &info);
  check_info("DGGEV", info);
  lwork = std::max(1, static_cast<int>(wq));
  std::vector<double> work(lwork);
  dggev_(&no, &no, &n, a.data(), &n, b.data(), &n, ar.data(), ai.data(), out.beta.data(), &dummy, &one, &dummy,
         &one, work.data(), &lwork, &info);
  check_info("DGGEV", info);
  if (info > 0) throw NumericalError("DGGEV: the QZ algorithm did not converge (INFO = " + std::to_string(info) + ")");
  for (int i = 0; i < n; ++i) out.alpha(i) = std::complex<double>(ar[i], ai[i]);
  return out;
}

}  // namespace ase::lapack

extern "C" {
void dgebrd_(const int* m, const int* n, double* a, const int* lda, double* d, double* e, double* tauq,
             double* taup, double* work, const int* lwork, int* info);
void dbdsqr_(const char* uplo, const int* n, const int* ncvt, const int* nru, const int* ncc, double* d,
             double* e, double* vt, const int* ldvt, double* u, const int* ldu, double* c, const int* ldc,
             double* work, int* info);
void dbdsvdx_(const char* uplo, const char* jobz, const char* range, const int* n, const double* d,
              const double* e, const double* vl, const double* vu, const int* il, const int* iu, int* ns,
              double* s, double* z, const int* ldz, double* work, int* iwork, int* info);
void dbdsdc_(const char* uplo, const char* compq, const int* n, double* d, double* e, double* u, const int* ldu,
             double* vt, const int* ldvt, double* q, int* iq, double* work, int* iwork, int* info);
void dormbr_(const char* vect, const char* side, const char* trans, const int* m, const int* n, const int* k,
             const double* a, const int* lda, const double* tau, double* c, const int* ldc, double* work,
             const int* lwork, int* info);
}

namespace ase::lapack {

PartialSvd::PartialSvd(const Eigen::Ref<const Eigen::MatrixXd>& M) : a_(M) {
  const int m = static_cast<int>(M.rows()), n = static_cast<int>(M.cols());
  if (m < n) throw InvalidInput("PartialSvd: M is " + std::to_string(m) + " x " + std::to_string(n) + ", needs m >= n");
  s_.resize(n);
  if (n == 0) return;
  d_.resize(n);
  e_.assign(std::max(1, n - 1), 0.0);
  tauq_.resize(n);
  taup_.resize(n);
  int info = 0, lwork = -1;
  double wq = 0;
  dgebrd_(&m, &n, a_.data(), &m, d_.data(), e_.data(), tauq_.data(), taup_.data(), &wq, &lwork, &info);
  check_info("DGEBRD", info);
  lwork = std::max(1, static_cast<int>(wq));
  std::vector<double> work(lwork);
  dgebrd_(&m, &n, a_.data(), &m, d_.data(), e_.data(), tauq_.data(), taup_.data(), work.data(), &lwork, &info);
  check_info("DGEBRD", info);
  std::vector<double> d = d_, e = e_, w(4 * static_cast<size_t>(n));
  const char up = 'U';
  const int zero = 0, one = 1;
  double dummy = 0;
  dbdsqr_(&up, &n, &zero, &zero, &zero, d.data(), e.data(), &dummy, &one, &dummy, &one, &dummy, &one, w.data(),
          &info);
  check_info("DBDSQR", info);
  if (info > 0) throw NumericalError("PartialSvd: DBDSQR did not converge (INFO = " + std::to_string(info) + ")");
  for (int i = 0; i < n; ++i) s_(i) = d[i];  // DBDSQR sorts them descending
}

void PartialSvd::leading_vectors(int k, Eigen::MatrixXd* U, Eigen::MatrixXd* V, VectorMethod method) const {
  const int m = static_cast<int>(a_.rows()), n = static_cast<int>(a_.cols());
  if (k < 0 || k > n) throw InvalidInput("PartialSvd::leading_vectors: k = " + std::to_string(k) + " not in [0, " + std::to_string(n) + "]");
  *U = Eigen::MatrixXd::Zero(m, k);
  *V = Eigen::MatrixXd::Zero(n, k);
  if (k == 0) return;
  const bool divide = method == VectorMethod::kDivideAndConquer ||
                      (method == VectorMethod::kAuto && 16 * static_cast<long>(k) > n);
  int info = 0;
  if (divide) {
    // B = U_B S V_B^T, every vector (COMPQ = 'I'), descending.
    std::vector<double> d = d_, e = e_;
    Eigen::MatrixXd UB(n, n), VBt(n, n);
    std::vector<double> work(3 * static_cast<size_t>(n) * n + 4 * static_cast<size_t>(n));
    std::vector<int> iwork(8 * static_cast<size_t>(n));
    double q = 0;
    int iq = 0;
    const char up = 'U', compq = 'I';
    dbdsdc_(&up, &compq, &n, d.data(), e.data(), UB.data(), &n, VBt.data(), &n, &q, &iq, work.data(), iwork.data(),
            &info);
    check_info("DBDSDC", info);
    if (info > 0) throw NumericalError("PartialSvd: DBDSDC did not converge (INFO = " + std::to_string(info) + ")");
    U->topRows(n) = UB.leftCols(k);
    *V = VBt.topRows(k).transpose();
  } else {
    // DBDSVDX numbers the singular values from the largest: IL = 1, IU = k.
    const char up = 'U', jobz = 'V', range = 'I';
    const int il = 1, iu = k, ldz = 2 * n;
    int ns = 0;
    const double vl = 0, vu = 0;
    std::vector<double> s(n);
    // DBDSVDX asks for at least NS + 1 columns of Z; with splits of B its
    // DSTEVX calls may use more (k + 1 corrupted the heap for a 120-state
    // model whose graded bidiagonal splits), so Z
    // gets N + 1 columns, as DGESVDX gives it.
    Eigen::MatrixXd z(2 * n, n + 1);
    std::vector<double> work(14 * static_cast<size_t>(n));
    std::vector<int> iwork(12 * static_cast<size_t>(n));
    dbdsvdx_(&up, &jobz, &range, &n, d_.data(), e_.data(), &vl, &vu, &il, &iu, &ns, s.data(), z.data(), &ldz,
             work.data(), iwork.data(), &info);
    check_info("DBDSVDX", info);
    if (info > 0 || ns != k) {
      throw NumericalError("PartialSvd: DBDSVDX found " + std::to_string(ns) + " of " + std::to_string(k) +
                           " singular vectors (INFO = " + std::to_string(info) + ")");
    }
    // Z = [U_B; V_B]; order the pairs by descending value.
    std::vector<int> order(k);
    for (int j = 0; j < k; ++j) order[j] = j;
    std::sort(order.begin(), order.end(), [&s](int a, int b) { return s[a] > s[b]; });
    for (int j = 0; j < k; ++j) {
      U->col(j).head(n) = z.col(order[j]).head(n);
      V->col(j) = z.col(order[j]).segment(n, n);
    }
  }
  // U = Q [U_B; 0], V = P V_B.
  const char q = 'Q', p = 'P', left = 'L', notrans = 'N';
  int lwork = -1;
  double wq = 0, wq2 = 0;
  dormbr_(&q, &left, &notrans, &m, &k, &n, a_.data(), &m, tauq_.data(), U->data(), &m, &wq, &lwork, &info);
  check_info("DORMBR", info);
  dormbr_(&p, &left, &notrans, &n, &k, &n, a_.data(), &m, taup_.data(), V->data(), &n, &wq2, &lwork, &info);
  check_info("DORMBR", info);
  lwork = std::max({1, static_cast<int>(wq), static_cast<int>(wq2)});
  std::vector<double> w(lwork);
  dormbr_(&q, &left, &notrans, &m, &k, &n, a_.data(), &m, tauq_.data(), U->data(), &m, w.data(), &lwork, &info);
  check_info("DORMBR", info);
  dormbr_(&p, &left, &notrans, &n, &k, &n, a_.data(), &m, taup_.data(), V->data(), &n, w.data(), &lwork, &info);
  check_info("DORMBR", info);
}

}  // namespace ase::lapack

// DSYR2K and DSYRK are declared by Eigen's BLAS header (EIGEN_USE_BLAS).
namespace ase::lapack {

void syr2k_lower(double alpha, const Eigen::Ref<const Eigen::MatrixXd>& A, const Eigen::Ref<const Eigen::MatrixXd>& B,
                 double beta, Eigen::Ref<Eigen::MatrixXd> C) {
  const int n = static_cast<int>(A.rows()), k = static_cast<int>(A.cols());
  if (B.rows() != n || B.cols() != k || C.rows() != n || C.cols() != n) {
    throw InvalidInput("syr2k_lower: A and B must be n x k and C n x n");
  }
  if (n == 0) return;
  const char lo = 'L', no = 'N';
  const int lda = static_cast<int>(A.outerStride()), ldb = static_cast<int>(B.outerStride()),
            ldc = static_cast<int>(C.outerStride());
  dsyr2k_(&lo, &no, &n, &k, &alpha, A.data(), &lda, B.data(), &ldb, &beta, C.data(), &ldc);
}

void gram_lower(const Eigen::Ref<const Eigen::MatrixXd>& A, Eigen::Ref<Eigen::MatrixXd> C) {
  const int n = static_cast<int>(A.rows()), k = static_cast<int>(A.cols());
  if (C.rows() != k || C.cols() != k) throw InvalidInput("gram_lower: A must be n x k and C k x k");
  if (k == 0) return;
  const char lo = 'L', tr = 'T';
  const double one = 1.0, zero = 0.0;
  const int lda = static_cast<int>(A.outerStride()), ldc = static_cast<int>(C.outerStride());
  dsyrk_(&lo, &tr, &k, &n, &one, A.data(), &lda, &zero, C.data(), &ldc);
}

double symmetric_frobenius_norm_lower(const Eigen::Ref<const Eigen::MatrixXd>& S) {
  const Eigen::Index n = S.rows();
  double diag = 0, off = 0;
  for (Eigen::Index j = 0; j < n; ++j) {
    diag += S(j, j) * S(j, j);
    off += S.col(j).tail(n - j - 1).squaredNorm();
  }
  return std::sqrt(diag + 2 * off);
}

}  // namespace ase::lapack

namespace ase::lapack {

namespace {

void trmm(char side, bool upper, bool transpose, Eigen::Ref<Eigen::MatrixXd> B,
          const Eigen::Ref<const Eigen::MatrixXd>& T, const char* fn) {
  const int m = static_cast<int>(B.rows()), n = static_cast<int>(B.cols());
  const int t = side == 'R' ? n : m;
  if (T.rows() != t || T.cols() != t) {
    throw InvalidInput(std::string(fn) + ": T is " + std::to_string(T.rows()) + "x" + std::to_string(T.cols()) +
                       ", B " + std::to_string(m) + "x" + std::to_string(n));
  }
  if (m == 0 || n == 0) return;
  const char uplo = upper ? 'U' : 'L', op = transpose ? 'T' : 'N', diag = 'N';
  const double one = 1.0;
  const int ldt = static_cast<int>(T.outerStride()), ldb = static_cast<int>(B.outerStride());
  dtrmm_(&side, &uplo, &op, &diag, &m, &n, &one, T.data(), &ldt, B.data(), &ldb);
}

}  // namespace

void multiply_by_triangular_right(Eigen::Ref<Eigen::MatrixXd> B, const Eigen::Ref<const Eigen::MatrixXd>& T,
                                  bool upper) {
  trmm('R', upper, /*transpose=*/false, B, T, "multiply_by_triangular_right");
}

void multiply_by_triangular_left(Eigen::Ref<Eigen::MatrixXd> B, const Eigen::Ref<const Eigen::MatrixXd>& T,
                                 bool upper, bool transpose) {
  trmm('L', upper, transpose, B, T, "multiply_by_triangular_left");
}

}  // namespace ase::lapack
