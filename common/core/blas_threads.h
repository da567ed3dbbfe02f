#pragma once
// The OpenBLAS thread count of the calling process (every caller shares it).
// The thread pool sets it so that workers x BLAS threads <= cores.

namespace ase::lapack {

void set_blas_threads(int threads);
int blas_threads();

}  // namespace ase::lapack
