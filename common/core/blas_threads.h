#pragma once

#include <string>
// The OpenBLAS thread count of the calling process (every caller shares it).
// The thread pool sets it so that workers x BLAS threads <= cores.

namespace ase::lapack {

void set_blas_threads(int threads);
/// The thread policy's count (workers x BLAS threads <= cores), unless the
/// environment names one (OPENBLAS_NUM_THREADS, read by OpenBLAS at load):
/// then that count stays, as the user chose it (several servers on one
/// machine, one BLAS thread each). Returns the count in effect.
int set_blas_threads_by_policy(int threads);
int blas_threads();
/// OpenBLAS's build configuration (openblas_get_config: version, DYNAMIC_ARCH,
/// ...) and the kernel it chose for this CPU (openblas_get_corename): with
/// the thread count, what a result's last bits depend on.
std::string blas_config();
std::string blas_core();

/// Single-threaded BLAS for the scope, for a computation that runs its own
/// threads (two BLAS thread teams on two cores are slower than one: see
/// compute_gramians and the low-rank balanced truncation). OpenBLAS 0.3.21
/// has one process-wide count, so the scopes are counted: the first to open
/// saves the count and sets 1, the last to close restores it, whatever
/// order the threads close them in. While one is open, every BLAS call of
/// the process runs on one thread.
class SingleThreadedBlas {
 public:
  SingleThreadedBlas();
  ~SingleThreadedBlas();
  SingleThreadedBlas(const SingleThreadedBlas&) = delete;
  SingleThreadedBlas& operator=(const SingleThreadedBlas&) = delete;
};

}  // namespace ase::lapack
