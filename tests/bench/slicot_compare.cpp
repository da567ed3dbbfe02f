// Side-by-side timing of the dense reduce job against SLICOT, like for like
// (the same method on both sides), and LAPACK DGEES, on the same matrices, in
// one process (issue 32's table).
//
//   build/tests/slicot_compare [n ...]        (default: 500 1000 2000)
//
// For each n (the benchmarks' random stable model, tests/bench/random_model.h:
// m = p = 2, order 20, alpha = 1):
//   DGEES    ase::lapack::real_schur(A) alone (the floor: the Schur form);
//   SLICOT   the routine of the same method, DICO = 'C', EQUIL = 'N',
//            ORDSEL = 'F', NR = 20, TOL = 0 (its defaults): the reduced
//            model and the HSVs, nothing else:
//              --method sqrt    AB09AD JOB = 'B' (square root)
//              --method bfsqrt  AB09AD JOB = 'N' (balancing-free square root)
//              --method spa     AB09ND JOB = 'B' (square-root SPA; ALPHA = 0)
//   job      run_reduce_job as the server runs it, with what a user gets:
//            time scaling, the Schur form and split, cond(A~), both
//            Hammarling factors, the SVD, [H] eqs 76-77 residuals, the
//            projection, the certified H-infinity error, the plot samples;
//   process  `ase-client --embedded --json reduce M.mat --order 20 --method X
//            --alpha 1` as a user runs it (reading the .mat, starting an
//            in-process server, printing the document), wall time.
// The process takes the server's malloc settings (core/allocator.h);
// compare_peers.sh runs it with the service unit's GLIBC_TUNABLES.
// Each timing is the minimum of `repeats` runs (2 up to n = 1000, 1 above).
// The HSVs of the job and of SLICOT are compared (relative to sigma_1).
// The job's time includes its certified ||G - G_r||inf, which SLICOT does
// not give: a second table times that certificate against SLICOT AB13DD on
// the same error realization, so that the SLICOT side's user can add it.
// Prints Markdown tables (tests/bench/compare_peers.sh puts them in docs/benchmarks.md).

#include <Eigen/Dense>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include <unistd.h>

#include <filesystem>

#include "bench/random_model.h"
#include "io/mat.h"
#include "core/allocator.h"
#include "core/blas_threads.h"
#include "core/job_control.h"
#include "jobs/jobs.h"
#include "linalg/lapack.h"
#include "reduction/hinf_norm.h"
#include "support/slicot_ab13dd.h"

extern "C" void ab09ad_(const char* dico, const char* job, const char* equil, const char* ordsel,
                        const int* n, const int* m, const int* p, int* nr, double* a, const int* lda,
                        double* b, const int* ldb, double* c, const int* ldc, double* hsv,
                        const double* tol, int* iwork, double* dwork, const int* ldwork,
                        int* iwarn, int* info, std::size_t, std::size_t, std::size_t, std::size_t);
extern "C" void ab09nd_(const char* dico, const char* job, const char* equil, const char* ordsel,
                        const int* n, const int* m, const int* p, int* nr, const double* alpha, double* a,
                        const int* lda, double* b, const int* ldb, double* c, const int* ldc, double* d,
                        const int* ldd, int* ns, double* hsv, const double* tol1, const double* tol2,
                        int* iwork, double* dwork, const int* ldwork, int* iwarn, int* info, std::size_t,
                        std::size_t, std::size_t, std::size_t);

namespace {

constexpr int kOrder = 20;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Ab09 {
  double seconds = 0;
  Eigen::VectorXd hsv;
  int nr = 0;
};

struct Pair {
  ase::BalanceMethod method;
  const char* name;     // --method
  const char* routine;  // the SLICOT call it is compared with
  char job;             // its JOB
  bool spa;             // AB09ND instead of AB09AD
};
constexpr Pair kPairs[] = {{ase::BalanceMethod::kSqrt, "sqrt", "AB09AD JOB = 'B'", 'B', false},
                           {ase::BalanceMethod::kBfSqrt, "bfsqrt", "AB09AD JOB = 'N'", 'N', false},
                           {ase::BalanceMethod::kSpa, "spa", "AB09ND JOB = 'B'", 'B', true}};

Ab09 run_slicot(const ase::StateSpace& s, const Pair& pair) {
  const int n = static_cast<int>(s.n()), m = static_cast<int>(s.m()), p = static_cast<int>(s.p());
  Eigen::MatrixXd A = s.A, B = s.B, C = s.C, D = s.D;
  if (D.size() == 0) D = Eigen::MatrixXd::Zero(p, m);
  Ab09 out;
  out.hsv.resize(n);
  int nr = kOrder, iwarn = 0, info = 0, ns = 0;
  const double tol = 0.0, alpha = 0.0;
  const int mx = std::max({n, m, p});
  const int ldwork = std::max(1, n * (2 * n + mx + 5) + n * (n + 1) / 2);
  std::vector<double> dwork(static_cast<std::size_t>(ldwork));
  std::vector<int> iwork(static_cast<std::size_t>(std::max(1, 2 * n)));
  const int lda = std::max(1, n), ldb = std::max(1, n), ldc = std::max(1, p), ldd = std::max(1, p);
  const char job[2] = {pair.job, 0};
  const auto t0 = std::chrono::steady_clock::now();
  if (pair.spa) {
    ab09nd_("C", job, "N", "F", &n, &m, &p, &nr, &alpha, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
            D.data(), &ldd, &ns, out.hsv.data(), &tol, &tol, iwork.data(), dwork.data(), &ldwork, &iwarn,
            &info, 1, 1, 1, 1);
  } else {
    ab09ad_("C", job, "N", "F", &n, &m, &p, &nr, A.data(), &lda, B.data(), &ldb, C.data(), &ldc,
            out.hsv.data(), &tol, iwork.data(), dwork.data(), &ldwork, &iwarn, &info, 1, 1, 1, 1);
  }
  out.seconds = seconds_since(t0);
  if (info != 0) {
    std::fprintf(stderr, "%s failed: INFO = %d\n", pair.routine, info);
    std::exit(1);
  }
  out.nr = nr;
  return out;
}

// The ase-client next to this program's directory (build/tests/.. ).
std::string ase_client_path() {
  return (std::filesystem::canonical("/proc/self/exe").parent_path().parent_path() / "ase-client").string();
}

// Wall seconds of `ase-client --embedded --json reduce file --order 20
// --method X --alpha 1`, its output discarded; < 0 when it failed.
double run_process(const std::string& client, const std::string& mat, const char* method) {
  const std::string cmd = client + " --embedded --json reduce " + mat + " --order " + std::to_string(kOrder) +
                          " --method " + method + " --alpha 1 > /dev/null";
  const auto t0 = std::chrono::steady_clock::now();
  const int rc = std::system(cmd.c_str());
  const double t = seconds_since(t0);
  return rc == 0 ? t : -1;
}

}  // namespace

int main(int argc, char** argv) {
  // The server's allocator settings (server/main.cpp), for both peers.
  ase::tune_allocator_for_dense_jobs();
  std::vector<int> sizes;
  for (int i = 1; i < argc; ++i) sizes.push_back(std::atoi(argv[i]));
  if (sizes.empty()) sizes = {500, 1000, 2000};
  ase::lapack::set_blas_threads(2);

  const std::string client = ase_client_path();
  const bool have_client = std::filesystem::exists(client);
  if (!have_client) std::fprintf(stderr, "slicot_compare: %s not found: no process column\n", client.c_str());
  std::printf("| n | DGEES | method | SLICOT call | SLICOT | job (diagnostics included) | SLICOT / job | job / DGEES "
              "| process | max HSV difference / sigma_1 |\n");
  std::printf("|---:|---:|---|---|---:|---:|---:|---:|---:|---:|\n");
  std::vector<std::string> breakdowns;
  for (int n : sizes) {
    const ase::StateSpace sys = ase::bench::make_random_stable_model(n);
    const std::string mat = (std::filesystem::temp_directory_path() /
                             ("slicot-compare-" + std::to_string(getpid()) + "-" + std::to_string(n) + ".mat"))
                                .string();
    ase::write_mat_variables(mat, {{"A", sys.A}, {"B", sys.B}, {"C", sys.C}});
    const int repeats = n <= 1000 ? 2 : 1;
    double t_gees = 1e300;
    for (int r = 0; r < repeats; ++r) {
      const auto t0 = std::chrono::steady_clock::now();
      const ase::lapack::RealSchur schur = ase::lapack::real_schur(sys.A);
      t_gees = std::min(t_gees, seconds_since(t0));
      if (schur.T.rows() != n) return 1;
    }
    for (const Pair& pair : kPairs) {
      double t_ab = 1e300, t_job = 1e300, t_process = 1e300;
      Ab09 ab;
      ase::ReduceJobResult job_result;
      std::vector<ase::StageTimings::Entry> best_stages;
      for (int r = 0; r < repeats; ++r) {
        {
          Ab09 a = run_slicot(sys, pair);
          if (a.seconds < t_ab) {
            t_ab = a.seconds;
            ab = std::move(a);
          }
        }
        {
          ase::ReduceJob job;
          job.options.order = kOrder;
          job.options.method = pair.method;
          job.options.alpha = 1.0;
          ase::StageTimings stages;
          ase::JobControl ctl;
          ctl.timings = &stages;
          const auto t0 = std::chrono::steady_clock::now();
          ase::ReduceJobResult res = ase::run_reduce_job(sys, job, nullptr, &ctl);
          const double t = seconds_since(t0);
          if (t < t_job) {
            t_job = t;
            job_result = std::move(res);
            best_stages = stages.entries();
          }
        }
        if (have_client) {
          const double t = run_process(client, mat, pair.name);
          if (t < 0) {
            std::fprintf(stderr, "slicot_compare: ase-client failed on %s\n", mat.c_str());
            return 1;
          }
          t_process = std::min(t_process, t);
        }
      }
      double worst = 0;
      const Eigen::VectorXd& h = job_result.hsv;
      for (int i = 0; i < std::min<int>(kOrder + 10, n); ++i)
        worst = std::max(worst, std::abs(h(i) - ab.hsv(i)) / ab.hsv(0));
      char process[32] = "-";
      if (have_client) std::snprintf(process, sizeof process, "%.2f s", t_process);
      std::printf("| %d | %.2f s | `%s` | %s | %.2f s | %.2f s | %.2fx | %.2fx | %s | %.1e |\n", n, t_gees, pair.name,
                  pair.routine, t_ab, t_job, t_ab / t_job, t_job / t_gees, process, worst);
      if (pair.method != ase::BalanceMethod::kSqrt) continue;
      std::string b = "n = " + std::to_string(n) + ", sqrt (minimal order " +
                      std::to_string(job_result.document.value("minimal_order", 0)) + ", error realization " +
                      std::to_string(job_result.document.value("balanced_order", 0)) + "):";
      char buf[96];
      for (const auto& e : best_stages) {
        std::snprintf(buf, sizeof buf, " %s %.3f s;", e.stage.c_str(), e.seconds);
        b += buf;
      }
      breakdowns.push_back(b);
    }
    std::filesystem::remove(mat);
  }
  std::printf("\nStages of the reduce job (the timings it reports):\n\n");
  for (const auto& b : breakdowns) std::printf("- %s\n", b.c_str());

  // The certified error on both sides: the job's certificate stage
  // (certified_hinf_norm, relative tolerance 1e-7) against SLICOT AB13DD
  // (TOL = 1e-7) on the same error realization, the balanced realization of
  // the stable part at balanced_order states against the reduced model (what
  // the job certifies), neither given a start frequency.
  std::printf("\nCertified ||G - G_r||inf on the job's error realization (same matrices, tolerance 1e-7 on both "
              "sides; time of that call alone):\n\n");
  std::printf("| n | realization states | ours: [lower, upper] | ours | AB13DD value | AB13DD | AB13DD / ours |\n");
  std::printf("|---:|---:|---|---:|---:|---:|---:|\n");
  for (int n : sizes) {
    const ase::StateSpace sys = ase::bench::make_random_stable_model(n);
    ase::BalancedTruncationOptions o;
    o.order = kOrder;
    const ase::BalancedTruncationResult bt = ase::balanced_truncation(sys, o);
    const ase::StateSpace e = ase::error_system(bt.balanced_stable, bt.reduced_stable_part);
    const auto t0 = std::chrono::steady_clock::now();
    const ase::CertifiedHinf c = ase::certified_hinf_norm(e, 1e-7);
    const double t_ours = seconds_since(t0);
    const ase::test::Ab13dd ab = ase::test::slicot_ab13dd(e, 1e-7);
    std::printf("| %d | %d | [%.9g, %.9g] | %.3f s | %.9g | %.3f s | %.2fx |\n", n, e.n(), c.lower, c.upper, t_ours,
                ab.value, ab.seconds, ab.seconds / t_ours);
  }
  return 0;
}
