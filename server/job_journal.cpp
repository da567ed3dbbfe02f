#include "job_journal.h"

#include <sqlite3.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

#include "asePubSubTypes.h"
#include "state_dir.h"
#include "wire/text.h"

namespace ase::server {

namespace fs = std::filesystem;

namespace {

// Version 2: the layout below. Version 1 (no handed_over_to, no models) is
// migrated in place; a journal of another version is refused.
constexpr int kSchemaVersion = 2;

double now_unix() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// One type support per thread: constructing one looks its TypeObject up in
// Fast DDS's factory.
template <class PubSub>
PubSub& type_support() {
  static thread_local PubSub type;
  return type;
}

// Serializes `value` into `payload`, which is sized to it. No copy of the
// value: TopicDataType::serialize takes a non-const pointer but only reads
// (a copy, and a vector copy of the CDR, cost a 4000-state model 256 MB on
// top of the journal's own; issue 29).
template <class PubSub, class T>
void to_cdr(const T& value, eprosima::fastrtps::rtps::SerializedPayload_t& payload) {
  PubSub& type = type_support<PubSub>();
  void* data = const_cast<T*>(&value);
  payload.reserve(type.getSerializedSizeProvider(data)());
  if (!type.serialize(data, &payload)) throw std::runtime_error("journal: CDR serialization failed");
}

template <class PubSub, class T>
bool from_cdr(const void* data, int bytes, T* out) {
  if (data == nullptr || bytes <= 0) return false;
  PubSub& type = type_support<PubSub>();
  eprosima::fastrtps::rtps::SerializedPayload_t payload(static_cast<uint32_t>(bytes));
  std::memcpy(payload.data, data, static_cast<size_t>(bytes));
  payload.length = static_cast<uint32_t>(bytes);
  try {
    return type.deserialize(&payload, out);
  } catch (const std::exception&) {
    return false;
  }
}

// A prepared statement, finalized on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw std::runtime_error(std::string("journal: ") + sqlite3_errmsg(db) + " in: " + sql);
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  Statement& text(int i, const std::string& s) {
    sqlite3_bind_text(stmt_, i, s.data(), static_cast<int>(s.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& real(int i, double v) {
    sqlite3_bind_double(stmt_, i, v);
    return *this;
  }
  Statement& integer(int i, int64_t v) {
    sqlite3_bind_int64(stmt_, i, v);
    return *this;
  }
  /// Binds the payload without a copy (SQLITE_STATIC): it must outlive run().
  Statement& blob(int i, const eprosima::fastrtps::rtps::SerializedPayload_t& b) {
    sqlite3_bind_blob64(stmt_, i, b.data, b.length, SQLITE_STATIC);
    return *this;
  }
  /// Runs a statement that returns no rows. @throws JournalError naming the file.
  void run() {
    const int rc = sqlite3_step(stmt_);
    if (rc != SQLITE_DONE) {
      const char* file = sqlite3_db_filename(db_, "main");
      throw JournalError(std::string("journal ") + (file ? file : "?") + ": write failed: " + sqlite3_errmsg(db_),
                         (rc & 0xff) == SQLITE_FULL);
    }
  }
  bool row() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc != SQLITE_DONE) throw std::runtime_error(std::string("journal: read failed: ") + sqlite3_errmsg(db_));
    return false;
  }
  sqlite3_stmt* get() { return stmt_; }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

std::string column_text(sqlite3_stmt* s, int i) {
  const unsigned char* t = sqlite3_column_text(s, i);
  return t ? std::string(reinterpret_cast<const char*>(t), static_cast<size_t>(sqlite3_column_bytes(s, i)))
           : std::string();
}

}  // namespace

JobJournal::JobJournal(const std::string& dir, bool reset) : dir_(dir), path_((fs::path(dir) / "asered.db").string()) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) throw StateDirUnusable("state directory " + dir_ + " cannot be created: " + ec.message());
  if (reset && fs::exists(path_)) {
    const std::string aside = path_ + ".reset-" + std::to_string(static_cast<long long>(now_unix()));
    fs::rename(path_, aside, ec);
    if (ec) throw std::runtime_error("--reset-state: cannot move " + path_ + " aside: " + ec.message());
    for (const char* suffix : {"-wal", "-shm"}) {
      if (fs::exists(path_ + suffix)) fs::rename(path_ + suffix, aside + suffix, ec);
    }
    reset_note_ = "--reset-state: the previous journal was moved to " + aside + "; starting empty";
  } else if (reset) {
    reset_note_ = "--reset-state: no journal at " + path_ + "; starting empty";
  }
  open_checked();
}

JobJournal::~JobJournal() {
  if (db_ != nullptr) sqlite3_close_v2(db_);
}

void JobJournal::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    const std::string why = err ? err : sqlite3_errmsg(db_);
    sqlite3_free(err);
    const int code = sqlite3_errcode(db_) & 0xff;
    if (code == SQLITE_FULL || code == SQLITE_READONLY || code == SQLITE_IOERR) {
      throw JournalError("journal " + path_ + ": " + why, code == SQLITE_FULL);
    }
    throw std::runtime_error(why);
  }
}

void JobJournal::open_checked() {
  std::error_code ec;
  const bool existed = fs::exists(path_, ec);
  // Not the journal's fault: said as it is, with no advice to set it aside.
  // sqlite3_close_v2: these run while a Statement of the caller's scope may
  // still be open, which sqlite3_close refuses (SQLITE_BUSY, the connection
  // leaked: found by LeakSanitizer); v2 closes once it is finalized.
  auto unusable = [&](const std::string& why) {
    if (db_ != nullptr) sqlite3_close_v2(db_);
    db_ = nullptr;
    throw StateDirUnusable("the job journal " + path_ + " " + why);
  };
  auto fail = [&](const std::string& why) {
    if (db_ != nullptr) sqlite3_close_v2(db_);
    db_ = nullptr;
    throw std::runtime_error("the job journal " + path_ + " is unreadable (" + why +
                             "); it still holds the previous jobs and results: move it aside, or start with "
                             "--reset-state to set it aside and begin empty");
  };
  if (existed) {
    if (access(path_.c_str(), R_OK | W_OK) != 0) {
      const int e = errno;
      unusable(std::string("cannot be opened for reading and writing: ") + std::strerror(e) +
               (e == EROFS ? " (a read-only mount)" : " (asered runs as uid " + std::to_string(getuid()) + ")"));
    }
    // SQLite takes an empty file for an empty database: 0 bytes here is a
    // journal that lost its contents (truncated, or copied wrongly).
    if (fs::file_size(path_, ec) == 0 && !ec) fail("the file is empty (0 bytes)");
  }
  if (sqlite3_open_v2(path_.c_str(), &db_, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX,
                      nullptr) != SQLITE_OK) {
    unusable(std::string("cannot be opened: ") + (db_ ? sqlite3_errmsg(db_) : "out of memory"));
  }
  sqlite3_busy_timeout(db_, 5000);
  try {
    // quick_check reads every page: a damaged file is found now, not when a
    // client asks for its result.
    if (existed) {
      Statement check(db_, "PRAGMA quick_check");
      if (!check.row() || column_text(check.get(), 0) != "ok") {
        fail("integrity check: " + column_text(check.get(), 0));
      }
    }
    exec("PRAGMA journal_mode = WAL");
    exec("PRAGMA synchronous = NORMAL");
    exec("CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)");
    Statement version(db_, "SELECT value FROM meta WHERE key = 'schema'");
    std::string v = version.row() ? column_text(version.get(), 0) : std::string();
    if (!v.empty() && v != "1" && v != std::to_string(kSchemaVersion)) {
      fail("journal version " + v + ", this asered reads version " + std::to_string(kSchemaVersion) + " (and 1)");
    }
    exec(
        "CREATE TABLE IF NOT EXISTS jobs ("
        " job_id TEXT NOT NULL, client_id TEXT NOT NULL, kind INTEGER NOT NULL, model TEXT NOT NULL,"
        " state INTEGER NOT NULL,"
        " received_unix REAL NOT NULL, updated_unix REAL NOT NULL, message TEXT NOT NULL DEFAULT '',"
        " request BLOB, result BLOB, bytes INTEGER NOT NULL DEFAULT 0,"
        " handed_over_to TEXT NOT NULL DEFAULT '',"
        " PRIMARY KEY (job_id, client_id))");
    if (v == "1") exec("ALTER TABLE jobs ADD COLUMN handed_over_to TEXT NOT NULL DEFAULT ''");
    exec(
        "CREATE TABLE IF NOT EXISTS models ("
        " client_id TEXT NOT NULL, model_id TEXT NOT NULL, updated_unix REAL NOT NULL, sample BLOB NOT NULL,"
        " PRIMARY KEY (client_id, model_id))");
    if (v != std::to_string(kSchemaVersion)) {
      Statement(db_, "INSERT OR REPLACE INTO meta (key, value) VALUES ('schema', ?1)")
          .text(1, std::to_string(kSchemaVersion))
          .run();
    }
  } catch (const JournalError& e) {
    if (db_ == nullptr) throw;
    // A write at open: the data may be fine, the disk or mount is not.
    unusable(std::string("cannot be written at start: ") + e.what() +
             (e.full() ? "; free space in " + dir_ + " and start again" : ""));
  } catch (const StateDirUnusable&) {
    throw;
  } catch (const std::runtime_error& e) {
    if (db_ == nullptr) throw;  // fail() already said it
    const int code = sqlite3_errcode(db_) & 0xff;
    if (code == SQLITE_READONLY || code == SQLITE_CANTOPEN || code == SQLITE_PERM || code == SQLITE_FULL ||
        code == SQLITE_IOERR) {
      unusable(std::string("cannot be used: ") + e.what() +
               (code == SQLITE_FULL ? "; free space in " + dir_ + " and start again" : ""));
    }
    fail(e.what());
  }
}

std::string JobJournal::server_id() {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "SELECT value FROM meta WHERE key = 'server_id'");
  return s.row() ? column_text(s.get(), 0) : std::string();
}

void JobJournal::set_server_id(const std::string& id) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_, "INSERT OR REPLACE INTO meta (key, value) VALUES ('server_id', ?1)").text(1, id).run();
}

void JobJournal::queued(const ase_wire::JobRequest& request, const std::string& model, double received_unix_s) {
  eprosima::fastrtps::rtps::SerializedPayload_t cdr;
  to_cdr<ase_wire::JobRequestPubSubType>(request, cdr);
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_,
            "INSERT OR REPLACE INTO jobs (job_id, client_id, kind, model, state, received_unix, updated_unix, request)"
            " VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)")
      .text(1, wire::text(request.job_id()))
      .text(2, wire::text(request.client_id()))
      .integer(3, request.kind())
      .text(4, model)
      .integer(5, ase_wire::JOB_QUEUED)
      .real(6, received_unix_s)
      .real(7, now_unix())
      .blob(8, cdr)
      .run();
}

void JobJournal::rejected(const ase_wire::JobRequest& request, const std::string& model, double received_unix_s,
                          const std::string& message) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_,
            "INSERT OR REPLACE INTO jobs (job_id, client_id, kind, model, state, received_unix, updated_unix,"
            " message, bytes) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9)")
      .text(1, wire::text(request.job_id()))
      .text(2, wire::text(request.client_id()))
      .integer(3, request.kind())
      .text(4, model)
      .integer(5, ase_wire::JOB_REJECTED)
      .real(6, received_unix_s)
      .real(7, now_unix())
      .text(8, message)
      .integer(9, static_cast<int64_t>(sizeof(ase_wire::JobStatus)))
      .run();
}

void JobJournal::running(const std::string& job_id, const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_, "UPDATE jobs SET state = ?3, updated_unix = ?4 WHERE job_id = ?1 AND client_id = ?2")
      .text(1, job_id)
      .text(2, client_id)
      .integer(3, ase_wire::JOB_RUNNING)
      .real(4, now_unix())
      .run();
}

void JobJournal::finished(const ase_wire::JobResult& result, uint64_t bytes) {
  eprosima::fastrtps::rtps::SerializedPayload_t cdr;
  to_cdr<ase_wire::JobResultPubSubType>(result, cdr);
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_,
            "UPDATE jobs SET state = ?3, updated_unix = ?4, message = ?5, result = ?6, request = NULL, bytes = ?7"
            " WHERE job_id = ?1 AND client_id = ?2")
      .text(1, wire::text(result.job_id()))
      .text(2, wire::text(result.client_id()))
      .integer(3, result.state())
      .real(4, now_unix())
      .text(5, wire::text(result.message()))
      .blob(6, cdr)
      .integer(7, static_cast<int64_t>(bytes))
      .run();
}

void JobJournal::forget(const std::string& job_id, const std::string& client_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_, "DELETE FROM jobs WHERE job_id = ?1 AND client_id = ?2").text(1, job_id).text(2, client_id).run();
}

std::vector<JobJournal::Entry> JobJournal::load() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<Entry> out;
  Statement s(db_,
              "SELECT job_id, client_id, state, received_unix, updated_unix, message, request, result, bytes,"
              " kind, model, handed_over_to"
              " FROM jobs ORDER BY received_unix, rowid");
  while (s.row()) {
    sqlite3_stmt* r = s.get();
    Entry e;
    e.job_id = column_text(r, 0);
    e.client_id = column_text(r, 1);
    const int64_t state = sqlite3_column_int64(r, 2);
    if (state < ase_wire::JOB_QUEUED || state > ase_wire::JOB_REJECTED) {
      throw std::runtime_error("the job journal " + path_ + " holds job " + e.job_id + " in unknown state " +
                               std::to_string(state));
    }
    e.state = static_cast<ase_wire::JobState>(state);
    e.received_unix_s = sqlite3_column_double(r, 3);
    e.updated_unix_s = sqlite3_column_double(r, 4);
    e.message = column_text(r, 5);
    if (sqlite3_column_type(r, 6) == SQLITE_BLOB) {
      e.has_request = from_cdr<ase_wire::JobRequestPubSubType>(sqlite3_column_blob(r, 6), sqlite3_column_bytes(r, 6),
                                                               &e.request);
      if (!e.has_request) {
        throw std::runtime_error("the job journal " + path_ + " holds an unreadable request of job " + e.job_id);
      }
    }
    if (sqlite3_column_type(r, 7) == SQLITE_BLOB) {
      e.has_result = from_cdr<ase_wire::JobResultPubSubType>(sqlite3_column_blob(r, 7), sqlite3_column_bytes(r, 7),
                                                             &e.result);
      if (!e.has_result) {
        throw std::runtime_error("the job journal " + path_ + " holds an unreadable result of job " + e.job_id);
      }
    }
    e.bytes = static_cast<uint64_t>(sqlite3_column_int64(r, 8));
    e.kind = static_cast<ase_wire::JobKind>(sqlite3_column_int64(r, 9));
    e.model = column_text(r, 10);
    e.handed_over_to = column_text(r, 11);
    out.push_back(std::move(e));
  }
  return out;
}

void JobJournal::handed_over(const std::string& job_id, const std::string& client_id, const std::string& to) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_,
            "UPDATE jobs SET state = ?3, updated_unix = ?4, message = ?5, request = NULL, handed_over_to = ?6"
            " WHERE job_id = ?1 AND client_id = ?2")
      .text(1, job_id)
      .text(2, client_id)
      .integer(3, ase_wire::JOB_CANCELLED)
      .real(4, now_unix())
      .text(5, "handed over to server " + to)
      .text(6, to)
      .run();
}

void JobJournal::put_model(const ase_wire::ModelSample& sample) {
  eprosima::fastrtps::rtps::SerializedPayload_t cdr;
  to_cdr<ase_wire::ModelSamplePubSubType>(sample, cdr);
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_, "INSERT OR REPLACE INTO models (client_id, model_id, updated_unix, sample) VALUES (?1, ?2, ?3, ?4)")
      .text(1, wire::text(sample.client_id()))
      .text(2, wire::text(sample.model_id()))
      .real(3, now_unix())
      .blob(4, cdr)
      .run();
}

void JobJournal::drop_model(const std::string& client_id, const std::string& model_id) {
  std::lock_guard<std::mutex> lock(mu_);
  Statement(db_, "DELETE FROM models WHERE client_id = ?1 AND model_id = ?2").text(1, client_id).text(2, model_id).run();
}

std::vector<JobJournal::StoredModel> JobJournal::load_models() {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<StoredModel> out;
  Statement s(db_, "SELECT client_id, model_id, sample FROM models ORDER BY updated_unix, rowid");
  while (s.row()) {
    sqlite3_stmt* r = s.get();
    StoredModel m;
    m.client_id = column_text(r, 0);
    m.model_id = column_text(r, 1);
    if (!from_cdr<ase_wire::ModelSamplePubSubType>(sqlite3_column_blob(r, 2), sqlite3_column_bytes(r, 2),
                                                   &m.sample)) {
      throw std::runtime_error("the job journal " + path_ + " holds an unreadable model '" + m.model_id +
                               "' of client " + m.client_id);
    }
    out.push_back(std::move(m));
  }
  return out;
}

size_t JobJournal::model_count() {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "SELECT COUNT(*) FROM models");
  return s.row() ? static_cast<size_t>(sqlite3_column_int64(s.get(), 0)) : 0;
}

size_t JobJournal::size() {
  std::lock_guard<std::mutex> lock(mu_);
  Statement s(db_, "SELECT COUNT(*) FROM jobs");
  return s.row() ? static_cast<size_t>(sqlite3_column_int64(s.get(), 0)) : 0;
}

uint64_t JobJournal::file_bytes() const {
  uint64_t bytes = 0;
  std::error_code ec;
  for (const std::string& f : {path_, path_ + "-wal"}) {
    const auto n = fs::file_size(f, ec);
    if (!ec) bytes += n;
  }
  return bytes;
}

}  // namespace ase::server
