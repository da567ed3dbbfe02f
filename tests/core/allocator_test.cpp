// The allocator settings for dense jobs keep freed heap blocks for the next
// job; release_free_heap gives them back when a server goes idle.
#include "core/allocator.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <vector>

namespace ase {
namespace {

// Resident set size of this process in bytes (/proc/self/statm, field 2).
long resident_bytes() {
  long pages_total = 0, pages_resident = 0;
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return -1;
  const int got = std::fscanf(f, "%ld %ld", &pages_total, &pages_resident);
  std::fclose(f);
  return got == 2 ? pages_resident * sysconf(_SC_PAGESIZE) : -1;
}

// Under AddressSanitizer or ThreadSanitizer malloc is the sanitizer's, not
// glibc's: mallopt and malloc_trim do not reach it, and its quarantine keeps
// freed blocks by design.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define ASE_SANITIZED_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define ASE_SANITIZED_MALLOC 1
#endif
#endif

TEST(Allocator, FreedJobMemoryIsKeptUntilReleasedThenReturnedToTheKernel) {
#ifdef ASE_SANITIZED_MALLOC
  GTEST_SKIP() << "a sanitizer's malloc: glibc's mallopt and malloc_trim do not apply";
#endif
  ASSERT_TRUE(tune_allocator_for_dense_jobs());
  // 40 blocks of 4 MiB (below kHeapBlockLimit: heap, not mmap), touched, then
  // freed in allocation order, as a job's matrices are.
  constexpr std::size_t kBlock = std::size_t{4} << 20;
  constexpr int kBlocks = 40;
  const long before = resident_bytes();
  ASSERT_GT(before, 0);
  std::vector<char*> blocks;
  for (int i = 0; i < kBlocks; ++i) {
    char* p = new char[kBlock];
    std::memset(p, 1, kBlock);
    blocks.push_back(p);
  }
  const long used = resident_bytes();
  EXPECT_GT(used - before, static_cast<long>(kBlocks * kBlock * 9 / 10));
  for (char* p : blocks) delete[] p;
  // Kept (160 MiB < kRetainedHeap): the next job reuses it without faults.
  const long kept = resident_bytes();
  EXPECT_GT(kept - before, static_cast<long>(kBlocks * kBlock * 9 / 10))
      << "the settings should keep freed blocks; resident " << before << " -> " << used << " -> " << kept;
  EXPECT_TRUE(release_free_heap());
  const long released = resident_bytes();
  EXPECT_LT(released - before, static_cast<long>(kBlocks * kBlock / 10))
      << "resident " << before << " -> " << used << " -> " << kept << " -> " << released;
}

}  // namespace
}  // namespace ase
