// libFuzzer target: a MATLAB .mat file handed to the model readers (matio,
// then the project's checks), as `ase-client` reads a NICONET-style file.
//
// The input is written to a scratch .mat file and read by read_model_file
// (A, B, C, D, E, hsv: any numeric class, dense or sparse) and
// read_sparse_model_file (E, or M and K). Each promises ase::InvalidInput for
// a bad file; any other exception escapes and libFuzzer reports it. matio
// itself (Debian libmatio 1.5) is in the instrumented process but not
// instrumented: what it reads out of bounds inside its own buffers is not
// seen, what it hands over is.

#include <cstdint>
#include <string>

#include "fuzz_support.h"
#include "io/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = ase::fuzz::scratch_path(".mat");
  if (!ase::fuzz::write_input(path, data, size)) return 0;
  ase::fuzz::run_entry_point([&] { (void)ase::read_model_file(path); });
  ase::fuzz::run_entry_point([&] { (void)ase::read_sparse_model_file(path); });
  return 0;
}
