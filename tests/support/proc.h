#pragma once
// Process facts the service test programs read from /proc (header only: the
// hostile client links nothing of the project).

#include <sys/types.h>

#include <fstream>
#include <string>

namespace ase::test {

/// Resident set size of a process in KiB (VmRSS), -1 when it cannot be read.
inline long rss_kib(pid_t pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return -1;
}

}  // namespace ase::test
