// libFuzzer target: a JSON file handed to the model readers, as
// `ase-client` reads a user's file (and as the server never sees it: the
// client converts it to the wire types first).
//
// The input is written to a scratch .json file and read by each reader:
// read_model_file ("ase-model/1", and "ase-aeroelastic/1" assembled at its
// nominal condition), read_sparse_model_file ("ase-sparse/1"),
// read_ase_model_file and read_gaf_file ("ase-gaf/1"). Each promises
// ase::InvalidInput naming the problem for any bad file; any other exception
// escapes and libFuzzer reports it.

#include <cstdint>
#include <string>

#include "aeroelastic/ase_model.h"
#include "fuzz_support.h"
#include "io/ase_json.h"
#include "io/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = ase::fuzz::scratch_path(".json");
  if (!ase::fuzz::write_input(path, data, size)) return 0;
  ase::fuzz::run_entry_point([&] { (void)ase::read_model_file(path); });
  ase::fuzz::run_entry_point([&] { (void)ase::read_sparse_model_file(path); });
  ase::fuzz::run_entry_point([&] { (void)ase::read_ase_model_file(path); });
  ase::fuzz::run_entry_point([&] { (void)ase::read_gaf_file(path); });
  return 0;
}
