#include "core/blas_threads.h"

#include <algorithm>

extern "C" {
void openblas_set_num_threads(int);
int openblas_get_num_threads(void);
}

namespace ase::lapack {

void set_blas_threads(int threads) { openblas_set_num_threads(std::max(1, threads)); }
int blas_threads() { return openblas_get_num_threads(); }

}  // namespace ase::lapack
