#include "core/allocator.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace ase {

bool tune_allocator_for_dense_jobs() {
#if defined(__GLIBC__)
  // glibc's upper limit for M_MMAP_THRESHOLD on 64-bit systems is 32 MiB
  // (4 Mi * sizeof(long)); an n x n double matrix at n = 2000 is 30.5 MiB.
  const bool mmap_ok = mallopt(M_MMAP_THRESHOLD, static_cast<int>(kHeapBlockLimit)) == 1;
  const bool trim_ok = mallopt(M_TRIM_THRESHOLD, static_cast<int>(kRetainedHeap)) == 1;
  return mmap_ok && trim_ok;
#else
  return false;
#endif
}

bool release_free_heap() {
#if defined(__GLIBC__)
  return malloc_trim(0) == 1;
#else
  return false;
#endif
}

}  // namespace ase
