#pragma once
// SLICOT AB13DD (Debian libslicot, SLICOT 5.0): the L-infinity norm of a
// standard state-space system by the Bruinsma-Steinbuch level set, for the
// tests and benchmarks that compare the certified H-infinity norm
// (reduction/hinf_norm.h) with it on the same matrices. Link libslicot.

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <complex>
#include <vector>

#include "core/state_space.h"

extern "C" void ab13dd_(const char* dico, const char* jobe, const char* equil, const char* jobd, const int* n,
                        const int* m, const int* p, double* fpeak, double* a, const int* lda, double* e,
                        const int* lde, double* b, const int* ldb, double* c, const int* ldc, double* d,
                        const int* ldd, double* gpeak, const double* tol, int* iwork, double* dwork,
                        const int* ldwork, std::complex<double>* cwork, const int* lcwork, int* info, int, int,
                        int, int);

namespace ase::test {

struct Ab13dd {
  double value = 0;  // GPEAK(1) / GPEAK(2)
  double omega = 0;  // FPEAK(1) / FPEAK(2)
  int info = 0;
  double seconds = 0;
};

// AB13DD with DICO = 'C', JOBE = 'I' (E = I), EQUIL = 'N' (our side does not
// balance either), JOBD = 'D'; workspace as SLICOT-Reference TAB13DD.f.
inline Ab13dd slicot_ab13dd(const StateSpace& s, double tol) {
  const int n = s.n(), m = s.m(), p = s.p();
  Eigen::MatrixXd A = s.A, B = s.B, C = s.C, D = s.D, E = Eigen::MatrixXd::Identity(n, n);
  double fpeak[2] = {0, 1}, gpeak[2] = {0, 0};
  const int ldwork = 15 * n * n + p * p + m * m + (6 * n + 3) * (p + m) + 4 * p * m + n * m + 22 * n +
                     7 * std::min(p, m);
  const int lcwork = (n + m) * (n + p) + 2 * std::min(p, m) + std::max(p, m);
  std::vector<int> iwork(std::max(1, n));
  std::vector<double> dwork(ldwork);
  std::vector<std::complex<double>> cwork(lcwork);
  int info = 0;
  const int ld_n = std::max(1, n), ld_p = std::max(1, p);
  const auto t0 = std::chrono::steady_clock::now();
  ab13dd_("C", "I", "N", "D", &n, &m, &p, fpeak, A.data(), &ld_n, E.data(), &ld_n, B.data(), &ld_n, C.data(),
          &ld_p, D.data(), &ld_p, gpeak, &tol, iwork.data(), dwork.data(), &ldwork, cwork.data(), &lcwork, &info,
          1, 1, 1, 1);
  Ab13dd r;
  r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  r.info = info;
  r.value = gpeak[1] == 0 ? INFINITY : gpeak[0] / gpeak[1];
  r.omega = fpeak[1] == 0 ? INFINITY : fpeak[0] / fpeak[1];
  return r;
}

}  // namespace ase::test
