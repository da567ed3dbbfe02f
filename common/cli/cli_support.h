#pragma once
// What asered and ase-client share on the command line (CLI11): exit codes,
// the parse-error report with a "did you mean" for a mistyped option or
// command, and the Usage exception for checks CLI11 cannot express.
//
// Exit codes: 0 success (and --help), 1 a job failed or no server answered,
// 2 a usage error.

#include <CLI/CLI.hpp>

#include <stdexcept>
#include <string>

namespace ase::cli {

inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;
/// `ase-client result JOB --no-wait`: the job is still queued or running.
inline constexpr int kExitPending = 3;

/// A usage error found after parsing (a missing choice among options...).
struct Usage : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The core's messages name option fields (SynthesizeJob::order); this adds
/// the command-line flag after each one it knows: "SynthesizeJob::order
/// (--order) must be >= 1".
std::string with_flags(const std::string& message);

/// The closest of `candidates` to `word` by edit distance, or "" when none is
/// within max(2, |word| / 3) edits.
std::string closest(const std::string& word, const std::vector<std::string>& candidates);

/// Reports a CLI11 parse error the way both programs do: --help prints the
/// (sub)command's help on stdout and returns 0; anything else prints
/// "<program>[ <command>]: <message>" with a suggestion for a mistyped option
/// or command, then "run '<program> [command] --help'" on stderr, and returns 2.
int report_parse_error(const CLI::App& app, const CLI::ParseError& e);

}  // namespace ase::cli
