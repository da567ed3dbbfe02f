#pragma once
// Shared by the libFuzzer targets (tests/fuzz/*.cpp, built with ASE_FUZZ in
// the address,undefined tree, deploy/sanitize.sh): the limits a fuzzed server
// would apply, and the input written to a file for the readers that take a
// path.
//
// What counts as a finding: a sanitizer report, a crash, a leak, an input
// that runs past libFuzzer's timeout or memory limit, and any exception other
// than ase::InvalidInput escaping an entry point that promises InvalidInput
// for bad input (each target says which).

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>

#include <unistd.h>

#include "core/errors.h"
#include "wire/request_limits.h"

namespace ase::fuzz {

/// The server's checks with limits small enough that one input runs in
/// milliseconds; the checks themselves are the same code at any limit.
inline wire::RequestLimits small_limits() {
  wire::RequestLimits l;
  l.max_states = 64;
  l.max_sparse_states = 4096;
  l.max_inputs_outputs = 16;
  l.max_nonzeros = 20000;
  l.max_lags = 4;
  l.max_sweep_points = 64;
  l.max_analyze_points = 64;
  l.max_iterations = 1000;
  l.max_synthesis_weights = 8;
  l.max_job_memory_bytes = 64.0 * (1 << 20);
  return l;
}

/// A per-process scratch path with the given extension (in /dev/shm when
/// it exists, so the file costs no disk writes).
inline std::string scratch_path(const std::string& extension) {
  const std::string dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
  return dir + "/ase-fuzz-" + std::to_string(getpid()) + extension;
}

/// Writes the input to `path` (replacing it). Returns false when it cannot.
inline bool write_input(const std::string& path, const uint8_t* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) return false;
  const bool ok = std::fwrite(data, 1, size, f) == size;
  return std::fclose(f) == 0 && ok;
}

/// Runs one entry point on the input: ase::InvalidInput, its promised answer
/// to bad input, ends it; any other exception escapes to libFuzzer.
template <class EntryPoint>
void run_entry_point(EntryPoint&& entry_point) {
  try {
    entry_point();
  } catch (const InvalidInput&) {
  }
}

}  // namespace ase::fuzz
