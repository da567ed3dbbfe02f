// Waiting for a job's terminal state (wait): progress callbacks, the fallback
// reader of the retained results, and the watch over the job's server (gone,
// back, failover to another server, or given up: watch_server). Then the
// request's instance is unregistered (forget_request). State under mu_, which
// is released around every callback and write; calls dds/ and wire/.
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <algorithm>
#include <sstream>

#include "dds/dds_support.h"
#include "wire/convert.h"

namespace ase {

using Clock = std::chrono::steady_clock;
using client_detail::trace;

std::optional<JobOutcome> Client::watch_server(const std::string& job_id, std::unique_lock<std::mutex>& lock,
                                               std::optional<std::string>& gone_notice) {
  const auto assigned = job_server_.find(job_id);
  if (assigned == job_server_.end()) return std::nullopt;
  const std::string server = assigned->second;
  const auto st = status_.find(job_id);
  if (st != status_.end() && wire::is_terminal(st->second.state())) return std::nullopt;
  auto say = [&](const std::string& what) {
    if (!options_.notice) return;
    lock.unlock();
    options_.notice(what);
    lock.lock();
  };
  const auto gone = gone_.find(server);
  if (gone == gone_.end()) {
    if (gone_notice) {
      gone_notice.reset();
      say("asered " + server + " is back; waiting for job " + job_id);
    }
    return std::nullopt;
  }
  const auto since = gone->second;
  if (!gone_notice) {
    std::string where = "not yet started";
    if (st != status_.end()) {
      std::ostringstream w;
      w << wire::to_string(st->second.state());
      if (st->second.state() == ase_wire::JOB_RUNNING) w << " at " << int(100 * st->second.progress() + 0.5) << "%";
      where = w.str();
    }
    gone_notice = "asered " + server + " is gone; job " + job_id + " was " + where;
    const auto wait_s = std::chrono::duration<double>(options_.wait_for_restart).count();
    std::ostringstream what;
    what << *gone_notice
         << (options_.failover ? "; moving it to another server"
                               : "; waiting up to " + std::to_string(int(wait_s + 0.5)) +
                                     " s for it to restart (--wait-for-restart; --failover moves the job)");
    say(what.str());
  }
  if (options_.failover) {
    const auto req = submitted_.find(job_id);
    const std::string kind = req != submitted_.end() ? wire::to_string(req->second.kind()) : "";
    const std::string next = kind.empty() ? "" : least_loaded_locked(kind, server);
    if (!next.empty()) {
      // Same id: a server that already knows it answers with its state.
      ase_wire::JobRequest r = req->second;
      r.target_server(next);
      req->second = r;
      job_server_[job_id] = next;
      status_.erase(job_id);
      gone_notice.reset();
      lock.unlock();
      const bool written = dds::write_checked(request_writer_, &r, "failover " + job_id, dds::WriteImportance::kMustArrive);
      if (options_.notice) {
        options_.notice(written ? "job " + job_id + " submitted again to asered " + next
                                : "job " + job_id + ": the DDS write to asered " + next + " failed");
      }
      lock.lock();
      return std::nullopt;
    }
  }
  if (Clock::now() - since >= options_.wait_for_restart) {
    JobOutcome o;
    o.job_id = job_id;
    o.server_id = server;
    o.state = st != status_.end() ? st->second.state() : ase_wire::JOB_QUEUED;
    o.server_lost = true;
    const auto wait_s = std::chrono::duration<double>(options_.wait_for_restart).count();
    std::ostringstream m;
    m << *gone_notice << ", and it did not come back within " << wait_s << " s"
      << (options_.failover ? " (and no other live server takes the job)" : "")
      << "; if it restarts with its journal the job still ends there: ase-client result " << job_id;
    o.message = m.str();
    return o;
  }
  return std::nullopt;
}

std::optional<JobOutcome> Client::wait(const std::string& job_id, std::chrono::milliseconds timeout,
                                       const std::function<void(double, const std::string&)>& progress) {
  const auto until = Clock::now() + timeout;
  std::unique_lock<std::mutex> lock(mu_);
  uint64_t seen_seq = 0;
  std::optional<Clock::time_point> terminal_since;  // a terminal status, no result yet
  std::optional<std::string> gone_notice;           // the job's server is gone (what was said)
  for (;;) {
    // forget_request writes (an unregister): never under mu_, since a
    // same-process server's listener may run on this thread and a status
    // for this client would then wait for mu_ (a deadlock, seen with four
    // clients and a server in one process).
    auto r = results_.find(job_id);
    if (r != results_.end()) {
      JobOutcome out = r->second;
      lock.unlock();
      forget_request(job_id);
      return out;
    }
    auto s = status_.find(job_id);
    if (s != status_.end()) {
      const ase_wire::JobStatus st = s->second;
      if (st.state() == ase_wire::JOB_REJECTED) {
        JobOutcome o;
        o.job_id = job_id;
        o.server_id = wire::text(st.server_id());
        o.state = st.state();
        o.message = wire::text(st.message());
        lock.unlock();
        forget_request(job_id);
        return o;
      }
      if (wire::is_terminal(st.state()) && !history_reader_) {
        if (!terminal_since) terminal_since = Clock::now();
        if (Clock::now() - *terminal_since >= std::chrono::milliseconds(300)) {
          // The result was written before the volatile reader matched: read
          // the retained history once (made with mu_ released, as above).
          history_reader_ = true;
          lock.unlock();
          participant_->reader(dds::kTopicResult, result_listener_.get(), dds::client_partition(options_.client_id));
          trace("result fetched from the retained history");
          lock.lock();
          continue;
        }
      }
      if (progress && st.sequence_number() != seen_seq && st.state() == ase_wire::JOB_RUNNING) {
        seen_seq = st.sequence_number();
        lock.unlock();
        progress(st.progress(), wire::text(st.stage()));
        lock.lock();
        continue;
      }
    }
    if (auto lost = watch_server(job_id, lock, gone_notice)) {
      lock.unlock();
      forget_request(job_id);
      return lost;
    }
    auto wake = terminal_since && !history_reader_
                    ? std::min(until, *terminal_since + std::chrono::milliseconds(300))
                    : until;
    if (job_server_.count(job_id)) wake = std::min(wake, Clock::now() + std::chrono::milliseconds(250));
    if (cv_.wait_until(lock, wake) == std::cv_status::timeout && Clock::now() >= until) {
      auto r2 = results_.find(job_id);
      if (r2 != results_.end()) return r2->second;
      return std::nullopt;
    }
  }
}

void Client::follow(const std::string& job_id, const std::string& server_id) {
  std::lock_guard<std::mutex> lock(mu_);
  job_server_.emplace(job_id, server_id);
}

void Client::forget_request(const std::string& job_id) {
  if (request_writer_ == nullptr) return;
  ase_wire::JobRequest key;
  key.job_id(job_id);
  key.client_id(options_.client_id);
  // Unregistered by key: DataWriter::lookup_instance is a stub in Fast DDS
  // 2.9 (always HANDLE_NIL). PRECONDITION_NOT_MET: already unregistered.
  request_writer_->unregister_instance(&key, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
}

}  // namespace ase
