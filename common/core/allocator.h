#pragma once
// glibc malloc settings for processes that run dense jobs (asered,
// ase-client --embedded, the benchmarks that time jobs as the server runs
// them).
//
// A dense job allocates and frees dozens of n x n matrices. With glibc's
// defaults, blocks above the (adaptive) mmap threshold get fresh pages from
// the kernel at every allocation, and each 4 KiB page fault costs about as
// much as the flops it holds: on this 2-vCPU VM the reduce job at n = 1000
// took 1.24 s in a process that had run SLICOT first, 0.98 s with the
// settings below (tests/bench/slicot_compare.cpp).
//
// Huge pages (THP) for the heap are a glibc tunable only, read at start-up:
// GLIBC_TUNABLES=glibc.malloc.hugetlb=1 (deploy/asered.service sets it; at
// n = 2000 it took the job from 6.05 s to 5.17 s).

#include <cstddef>

namespace ase {

/// Blocks of up to kHeapBlockLimit come from the heap and are reused after
/// they are freed (M_MMAP_THRESHOLD at glibc's maximum, no longer adaptive),
/// and up to kRetainedHeap of free memory at the top of the heap is kept
/// (M_TRIM_THRESHOLD) instead of being returned and faulted in again.
/// Larger blocks (n > 2000) are still mapped and unmapped per allocation.
/// Call once, early in main(). Returns false when the C library refuses (a
/// non-glibc build: then nothing changes).
bool tune_allocator_for_dense_jobs();

/// Returns the heap's free memory to the kernel (glibc malloc_trim(0): the
/// top of every arena, and the whole free pages inside them). With the
/// settings above a server keeps up to kRetainedHeap per arena between jobs;
/// asered calls this when its last running job ends and none is queued, so
/// an idle server holds only what it uses. Returns true when memory was
/// released (false on a non-glibc build).
bool release_free_heap();

constexpr std::size_t kHeapBlockLimit = std::size_t{32} << 20;
constexpr std::size_t kRetainedHeap = std::size_t{256} << 20;

}  // namespace ase
