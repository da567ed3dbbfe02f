// libFuzzer target: a corrupted journal (the SQLite file asered.db in a
// state directory) replayed as a restarting server replays it.
//
// The input is the database file. It is opened as a server opens it
// (JobJournal: the schema version check, the v1 -> v2 migration), every job
// and model is read back (the CDR blobs through the generated types), the
// jobs go through JobTable::recover (the records, the held jobs, the
// publications of terminal ones) and every model through the model cache's
// conversion (convert_model_sample). A journal that cannot be used must be
// refused with an error naming the file (std::runtime_error, as asered exits
// with); a bad model inside a good journal with ase::InvalidInput, as the
// cache records it. Anything else escapes and libFuzzer reports it.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <stdexcept>
#include <string>

#include "core/errors.h"
#include "fuzz_support.h"
#include "job_journal.h"
#include "job_table.h"
#include "model_cache.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fs = std::filesystem;
  static const std::string dir = ase::fuzz::scratch_path(".state");
  static const ase::wire::RequestLimits limits = ase::fuzz::small_limits();
  fs::remove_all(dir);
  fs::create_directories(dir);
  if (!ase::fuzz::write_input(dir + "/asered.db", data, size)) return 0;
  try {
    ase::server::JobJournal journal(dir, false);
    std::vector<ase::server::JobJournal::Entry> entries = journal.load();
    std::vector<ase::server::JobJournal::StoredModel> models = journal.load_models();
    ase::server::JobTable table("fuzz", &journal, nullptr, ase::server::JobTable::Limits{});
    size_t held = 0, interrupted = 0, handed_over = 0;
    const double now_unix =
        std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    (void)table.recover(std::move(entries), std::chrono::steady_clock::now(), now_unix, &held, &interrupted,
                        &handed_over);
    (void)table.release_held();
    for (const auto& m : models) {
      ase::fuzz::run_entry_point([&] { (void)ase::server::convert_model_sample(m.sample, limits, 0); });
    }
  } catch (const std::runtime_error&) {
    // Refused, naming the file (asered exits with this message).
  }
  return 0;
}
