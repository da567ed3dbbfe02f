#include "core/blas_threads.h"

#include <cstdlib>

#include <algorithm>
#include <mutex>

extern "C" {
void openblas_set_num_threads(int);
int openblas_get_num_threads(void);
char* openblas_get_config(void);
char* openblas_get_corename(void);
}

namespace ase::lapack {

namespace {
std::mutex scope_mutex;
int open_scopes = 0;
int saved_threads = 1;
}  // namespace

void set_blas_threads(int threads) { openblas_set_num_threads(std::max(1, threads)); }
int blas_threads() { return openblas_get_num_threads(); }
int set_blas_threads_by_policy(int threads) {
  const char* chosen = std::getenv("OPENBLAS_NUM_THREADS");
  if (chosen == nullptr || *chosen == '\0') set_blas_threads(threads);
  return blas_threads();
}
std::string blas_config() { return openblas_get_config(); }
std::string blas_core() { return openblas_get_corename(); }

SingleThreadedBlas::SingleThreadedBlas() {
  std::lock_guard<std::mutex> lock(scope_mutex);
  if (open_scopes++ == 0) {
    saved_threads = blas_threads();
    set_blas_threads(1);
  }
}

SingleThreadedBlas::~SingleThreadedBlas() {
  std::lock_guard<std::mutex> lock(scope_mutex);
  if (--open_scopes == 0) set_blas_threads(saved_threads);
}

}  // namespace ase::lapack
