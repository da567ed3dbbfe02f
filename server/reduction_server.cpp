#include "wire/text.h"
#include "reduction_server.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <sstream>

#include "core/allocator.h"
#include "core/errors.h"
#include "job_handle.h"
#include "jobs/job.h"
#include "linalg/lapack.h"
#include "core/thread_pool.h"
#include "wire/convert.h"

namespace ase::server {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

namespace {
constexpr const char* kVersion = "0.2.0";

std::string default_id() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string("asered-") + host + "-" + std::to_string(getpid());
}
}  // namespace

// --- lifecycle ----------------------------------------------------------------

ReductionServer::ReductionServer(ServerOptions options)
    : options_(std::move(options)), queue_(options_.queue_capacity) {
  if (!options_.state_dir.empty()) {
    journal_ = std::make_unique<JobJournal>(options_.state_dir, options_.reset_state);
    if (!journal_->reset_note().empty()) journal_notes_.push_back(journal_->reset_note());
  }
  id_ = options_.id;
  if (id_.empty() && journal_) id_ = journal_->server_id();
  if (id_.empty()) id_ = default_id();
  if (journal_) journal_->set_server_id(id_);
  const int workers = options_.workers > 0 ? options_.workers : ThreadPool::hardware_cores();
  // Workers x BLAS threads <= cores (see thread_pool.h): each job runs serially.
  lapack::set_blas_threads(std::max(1, ThreadPool::hardware_cores() / workers));
  // A new client hears of this server at once, not at the next periodic
  // announcement (the Fast DDS 2.9 enable race, dds_support.cpp).
  dds::ParticipantOptions po;
  po.answer_newcomers = true;
  po.user_data = dds::kServerUserData;
  po.on_peer = [this](const std::string& guid, const std::string&, dds::PeerEvent event) { on_peer(guid, event); };
  po.on_writer = [this](const std::string& guid, const std::string& topic, const std::vector<std::string>& partitions,
                        bool alive) { on_writer(guid, topic, partitions, alive); };
  po.security = options_.security;
  participant_ = std::make_unique<dds::Participant>(options_.domain, options_.profile, id_, po);
  server_writer_ = participant_->writer(dds::kTopicServer);
  // Listeners only check who wrote a sample and hand it over (no numerics,
  // no DDS entities made on DDS threads).
  auto writer_of = [](const fdds::SampleInfo& info) {
    std::ostringstream guid;
    guid << info.sample_identity.writer_guid();
    return guid.str();
  };
  auto prefix_of = [](const fdds::SampleInfo& info) {
    std::ostringstream prefix;
    prefix << info.sample_identity.writer_guid().guidPrefix;
    return prefix.str();
  };
  request_listener_ = std::make_unique<RequestListener>(
      [this, writer_of, prefix_of](ase_wire::JobRequest&& r, const fdds::SampleInfo& info) {
        if (!from_its_client(writer_of(info), wire::text(r.client_id()), "request", wire::text(r.job_id()))) return;
        Incoming in;
        in.request = std::move(r);
        in.writer_prefix = prefix_of(info);
        enqueue(std::move(in));
      });
  cancel_listener_ = std::make_unique<CancelListener>(
      [this, writer_of](ase_wire::CancelRequest&& c, const fdds::SampleInfo& info) {
        if (!from_its_client(writer_of(info), wire::text(c.client_id()), "cancel", wire::text(c.job_id()))) return;
        Incoming in;
        in.is_cancel = true;
        in.cancel = std::move(c);
        enqueue(std::move(in));
      });
  model_listener_ = std::make_unique<ModelListener>(
      [this, writer_of](ase_wire::ModelSample&& m, const fdds::SampleInfo& info) {
        if (!from_its_client(writer_of(info), wire::text(m.client_id()), "model", wire::text(m.model_id()))) return;
        on_model(std::move(m));
      });
  server_listener_ = std::make_unique<ServerListener>(
      [this](ase_wire::ServerAnnouncement&& a, const fdds::SampleInfo& info) {
        on_announcement(a, info.instance_state == fdds::ALIVE_INSTANCE_STATE && a.accepting());
      });
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    peers_[id_] = Clock::now();
  }
  if (journal_) replay_journal();
  participant_->reader(dds::kTopicServer, server_listener_.get());
  intake_thread_ = std::thread([this] { intake_loop(); });
  // Clients write requests, cancels and models in their own partitions.
  participant_->reader(dds::kTopicModel, model_listener_.get(), dds::kAllClientsPartition);
  participant_->reader(dds::kTopicCancel, cancel_listener_.get(), dds::kAllClientsPartition);
  participant_->reader(dds::kTopicRequest, request_listener_.get(), dds::kAllClientsPartition);
  for (int i = 0; i < workers; ++i) workers_.emplace_back([this] { worker_loop(); });
  watchdog_ = std::thread([this] { watchdog_loop(); });
  model_thread_ = std::thread([this] { model_loop(); });
  announce();
}

ReductionServer::~ReductionServer() { stop(); }

void ReductionServer::stop() {
  if (stopped_.exchange(true)) return;
  accepting_ = false;
  {
    // Requests still in intake are answered "shutting down" (accepting_).
    std::lock_guard<std::mutex> lock(intake_mu_);
    intake_stop_ = true;
  }
  intake_cv_.notify_all();
  if (intake_thread_.joinable()) intake_thread_.join();
  for (Job& j : queue_.drain()) {
    publish_status(j.request, ase_wire::JOB_REJECTED, 0, "", "server " + id_ + " shutting down");
  }
  if (!options_.finish_running_on_stop) {
    std::lock_guard<std::mutex> lock(state_mu_);
    for (auto& [job, flag] : cancel_flags_) {
      cancel_reason_[job] = {CancelReason::Kind::kShutdown, "server " + id_ + " shutting down"};
      flag->store(true);
    }
  }
  queue_.close();
  for (auto& t : workers_) t.join();
  workers_.clear();
  watchdog_stop_ = true;
  watchdog_cv_.notify_all();
  if (watchdog_.joinable()) watchdog_.join();
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    model_stop_ = true;
  }
  model_cv_.notify_all();
  if (model_thread_.joinable()) model_thread_.join();
  announce();  // accepting = false
  // Let the final statuses and results reach their readers before teardown.
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    for (auto& [client, w] : client_writers_) {
      if (w.status != nullptr) w.status->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
      if (w.result != nullptr) w.result->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
    }
  }
  server_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(1, 0));
  participant_->shutdown();
}

size_t ReductionServer::result_writers() const {
  std::lock_guard<std::mutex> lock(write_mu_);
  return static_cast<size_t>(std::count_if(client_writers_.begin(), client_writers_.end(),
                                           [](const auto& c) { return c.second.result != nullptr; }));
}

size_t ReductionServer::cached_models() const {
  std::lock_guard<std::mutex> lock(state_mu_);
  return models_.size();
}

// --- incoming samples -----------------------------------------------------------

void ReductionServer::on_writer(const std::string& guid, const std::string& topic,
                                const std::vector<std::string>& partitions, bool alive) {
  if (topic != dds::kTopicRequest && topic != dds::kTopicCancel && topic != dds::kTopicModel) return;
  std::lock_guard<std::mutex> lock(writers_mu_);
  if (alive) writer_partitions_[guid] = partitions;
  else writer_partitions_.erase(guid);
}

bool ReductionServer::from_its_client(const std::string& writer_guid, const std::string& client_id, const char* what,
                                      const std::string& job_or_model) {
  const std::string own = dds::client_partition(client_id);
  {
    std::lock_guard<std::mutex> lock(writers_mu_);
    const auto it = writer_partitions_.find(writer_guid);
    // Exactly the client's partition: a writer in several could speak for
    // several clients.
    if (it != writer_partitions_.end() && it->second.size() == 1 && it->second.front() == own) return true;
  }
  ++foreign_samples_;
  std::cerr << "asered " << id_ << ": dropped a " << what << " ('" << job_or_model << "') that names client '"
            << client_id << "' from writer " << writer_guid << ", which is not in that client's partition " << own
            << "\n";
  return false;
}

void ReductionServer::enqueue(Incoming&& in) {
  {
    std::lock_guard<std::mutex> lock(intake_mu_);
    intake_.push_back(std::move(in));
  }
  intake_cv_.notify_one();
}

void ReductionServer::intake_loop() {
  std::unique_lock<std::mutex> lock(intake_mu_);
  for (;;) {
    intake_cv_.wait(lock, [this] { return intake_stop_ || !intake_.empty(); });
    if (intake_.empty() && intake_stop_) return;
    Incoming in = std::move(intake_.front());
    intake_.pop_front();
    lock.unlock();
    try {
      if (in.is_cancel) on_cancel(in.cancel);
      else on_request(std::move(in.request), in.writer_prefix);
    } catch (const std::exception& e) {
      std::cerr << "asered " << id_ << ": intake: " << e.what() << "\n";
    }
    lock.lock();
  }
}

bool ReductionServer::should_take(const ase_wire::JobRequest& r) {
  const std::string target = wire::text(r.target_server());
  // A named target alone takes a request: servers may see each other's
  // announcements late, and two answers to one job would collide. The
  // client checks that its target is live before it submits.
  if (!target.empty()) return target == id_;
  std::lock_guard<std::mutex> lock(state_mu_);
  const auto now = Clock::now();
  const auto fresh = std::chrono::duration<double>(3 * options_.announce_period_s + 1.0);
  for (const auto& [peer, seen] : peers_) {
    if (peer < id_ && now - seen < fresh) return false;  // the smallest live id takes it
  }
  return true;
}

namespace {
// What a job's statuses name as its model.
std::string status_model(const ase_wire::JobRequest& r) {
  return !wire::text(r.model_id()).empty() ? wire::text(r.model_id())
         : r.has_inline_ase()              ? wire::text(r.inline_ase().name())
         : r.has_inline_model()            ? wire::text(r.inline_model().name())
                                           : std::string();
}

double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
}  // namespace

template <class F>
bool ReductionServer::journal(const char* what, F&& write) {
  if (!journal_) return true;
  try {
    write(*journal_);
    return true;
  } catch (const std::exception& e) {
    std::cerr << "asered " << id_ << ": journal (" << what << "): " << e.what() << "\n";
    return false;
  }
}

void ReductionServer::replay_journal() {
  const auto now = Clock::now();
  const double now_unix = unix_now();
  const auto started = Clock::now();
  auto age_of = [&](double unix_s) {
    return std::chrono::duration_cast<Clock::duration>(
        std::chrono::duration<double>(std::max(0.0, now_unix - unix_s)));
  };
  size_t terminal = 0, queued = 0, rerun = 0;
  std::vector<JobJournal::Entry> entries = journal_->load();
  const auto loaded = Clock::now();
  for (JobJournal::Entry& e : entries) {
    {
      std::lock_guard<std::mutex> lock(state_mu_);
      job_owner_.emplace(e.job_id, e.client_id);
      owner_order_.push_back(e.job_id);
    }
    {
      std::lock_guard<std::mutex> lock(received_mu_);
      received_unix_[status_key(e.job_id, e.client_id)] = e.received_unix_s;
    }
    if (wire::is_terminal(e.state)) {
      // Published again as it was: the result in its client's partition,
      // then the terminal status; the retention clock runs on from the
      // job's end.
      ++terminal;
      ase_wire::JobRequest stub;
      stub.job_id(e.job_id);
      stub.client_id(e.client_id);
      stub.kind(e.kind);
      stub.model_id(e.model);
      if (e.has_result) {
        open_results(e.client_id);
        publish_result(e.result);
      }
      publish_status(stub, e.state, e.state == ase_wire::JOB_SUCCEEDED ? 1.0 : 0.0,
                     e.state == ase_wire::JOB_SUCCEEDED ? "done" : "", e.message);
      retain(e.job_id, e.client_id, e.bytes, e.has_result, age_of(e.updated_unix_s));
      continue;
    }
    // Queued or running when the server stopped: queued again. A running job
    // runs again from the start: every job kind here is a pure function of
    // its request (no side effects outside its result), so a second run
    // gives the result the first would have.
    if (!e.has_request) continue;  // not written by this version
    e.state == ase_wire::JOB_RUNNING ? ++rerun : ++queued;
    Job job;
    job.cancel = std::make_shared<std::atomic<bool>>(false);
    job.received = now - age_of(e.received_unix_s);
    job.request = std::move(e.request);
    {
      std::lock_guard<std::mutex> lock(state_mu_);
      cancel_flags_[e.job_id] = job.cancel;
    }
    publish_status(job.request, ase_wire::JOB_QUEUED, 0, "queued",
                   e.state == ase_wire::JOB_RUNNING
                       ? "server " + id_ + " restarted during the job; it runs again from the start"
                       : "");
    if (e.state == ase_wire::JOB_RUNNING) journal("requeue", [&](JobJournal& j) {
      j.queued(job.request, e.model, e.received_unix_s);
    });
    ase_wire::JobRequest copy = job.request;
    if (!queue_.push(e.client_id, std::move(job))) {
      {
        std::lock_guard<std::mutex> lock(state_mu_);
        cancel_flags_.erase(e.job_id);
      }
      reject(copy, "queue full (" + std::to_string(queue_.capacity()) + " jobs waiting on " + id_ +
                       ") when the journal was read back");
    }
  }
  std::ostringstream note;
  note << "journal " << journal_->path() << ": " << terminal << " finished jobs published again, " << queued
       << " queued jobs queued again, " << rerun << " interrupted jobs to run again (read in "
       << static_cast<long>(std::chrono::duration<double, std::milli>(loaded - started).count())
       << " ms, published in "
       << static_cast<long>(std::chrono::duration<double, std::milli>(Clock::now() - loaded).count()) << " ms)";
  journal_notes_.push_back(note.str());
}

void ReductionServer::reject(const ase_wire::JobRequest& r, const std::string& message) {
  journal("rejected", [&](JobJournal& j) {
    double received = unix_now();
    {
      std::lock_guard<std::mutex> lock(received_mu_);
      const auto it = received_unix_.find(status_key(wire::text(r.job_id()), wire::text(r.client_id())));
      if (it != received_unix_.end()) received = it->second;
    }
    j.rejected(r, status_model(r), received, message);
  });
  publish_status(r, ase_wire::JOB_REJECTED, 0, "", message);
  retain(wire::text(r.job_id()), wire::text(r.client_id()), sizeof(ase_wire::JobStatus), false);
}

void ReductionServer::on_peer(const std::string& guid_prefix, dds::PeerEvent event) {
  if (event == dds::PeerEvent::kLeft) return;  // a clean exit (--detach): its jobs go on
  std::lock_guard<std::mutex> lock(state_mu_);
  size_t jobs = 0;
  for (const auto& [job, writer] : request_writer_) {
    if (writer != guid_prefix) continue;
    ++jobs;
    if (event == dds::PeerEvent::kLost) orphan_since_.emplace(job, Clock::now());
    else orphan_since_.erase(job);  // back within the grace
  }
  if (jobs > 0 && event == dds::PeerEvent::kLost) {
    std::cerr << "asered " << id_ << ": lost the client participant " << guid_prefix << " with " << jobs
              << " jobs in flight"
              << (options_.orphan_grace_s > 0
                      ? "; they are cancelled in " + std::to_string(options_.orphan_grace_s) + " s unless it returns"
                      : "")
              << "\n";
  }
}

void ReductionServer::on_request(ase_wire::JobRequest&& r, const std::string& writer) {
  // Every check before the request is keyed, queued or echoed. The ids are
  // within MAX_ID_LENGTH here: longer ones never deserialize (guarded_type.h).
  const std::string to = wire::text(r.target_server());
  if (!to.empty() && to != id_) {
    // A job of ours whose client has moved it to another server (--failover
    // while this one was gone): our copy ends, so it does not run twice.
    std::lock_guard<std::mutex> lock(state_mu_);
    const std::string jid = wire::text(r.job_id());
    const auto owner = job_owner_.find(jid);
    const auto flag = cancel_flags_.find(jid);
    if (owner != job_owner_.end() && owner->second == wire::text(r.client_id()) && flag != cancel_flags_.end()) {
      cancel_reason_[jid] = {CancelReason::Kind::kClient, "handed over to server " + to};
      flag->second->store(true);
    }
    return;
  }
  if (!should_take(r)) return;
  const std::string jid = wire::text(r.job_id()), cid = wire::text(r.client_id());
  if (cid.empty()) {
    std::cerr << "asered " << id_ << ": ignored a request without client_id (job id '" << jid << "')\n";
    return;  // nobody to answer: a status keyed by an empty client id would reach no filtered reader
  }
  const double received_unix = unix_now();
  {
    std::lock_guard<std::mutex> lock(received_mu_);
    received_unix_.emplace(status_key(jid, cid), received_unix);
  }
  if (jid.empty()) {
    reject(r, "request without job_id");
    return;
  }
  bool taken_by_another = false;
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    const auto owner = job_owner_.find(jid);
    if (owner != job_owner_.end()) {
      if (owner->second == cid) {
        // The same request again (transient-local replay, as after a
        // restart from the journal): its writer is the job's client.
        if (!writer.empty() && cancel_flags_.count(jid)) request_writer_[jid] = writer;
        return;
      }
      taken_by_another = true;
    } else {
      job_owner_.emplace(jid, cid);
      owner_order_.push_back(jid);
      while (owner_order_.size() > 10 * std::max<size_t>(1, options_.result_retention_count)) {
        job_owner_.erase(owner_order_.front());
        owner_order_.pop_front();
      }
    }
  }
  if (taken_by_another) {
    // Answered on this client's own status instance (job_id, client_id): the
    // owner's job, statuses and result are untouched.
    reject(r, "job id '" + jid + "' is in use by another client on server " + id_ + "; choose another id");
    return;
  }
  if (!accepting_) {
    reject(r, "server " + id_ + " shutting down");
    return;
  }
  try {
    check_admissible(r, options_.limits);
  } catch (const InvalidInput& e) {
    reject(r, std::string(e.what()) + " (server " + id_ + ")");
    return;
  }
  Job job;
  job.cancel = std::make_shared<std::atomic<bool>>(false);
  job.received = Clock::now();
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    cancel_flags_[jid] = job.cancel;
    if (!writer.empty()) request_writer_[jid] = writer;
  }
  job.request = std::move(r);
  const ase_wire::JobRequest& req = job.request;
  // In the journal before anyone hears QUEUED: a job once acknowledged
  // survives a crash of this process. One that cannot be journaled is
  // refused rather than held in memory only.
  std::string journal_error;
  if (journal_) {
    try {
      journal_->queued(req, status_model(req), received_unix);
    } catch (const std::exception& e) {
      journal_error = e.what();
    }
  }
  if (!journal_error.empty()) {
    {
      std::lock_guard<std::mutex> lock(state_mu_);
      cancel_flags_.erase(jid);
    }
    publish_status(req, ase_wire::JOB_REJECTED, 0, "", "server " + id_ + " cannot journal the job: " + journal_error);
    retain(jid, cid, sizeof(ase_wire::JobStatus), false);
    return;
  }
  // Publish QUEUED before the job can start so the states stay in order.
  publish_status(req, ase_wire::JOB_QUEUED, 0, "queued", "");
  ase_wire::JobRequest copy_for_reject = req;
  if (!queue_.push(cid, std::move(job))) {
    {
      std::lock_guard<std::mutex> lock(state_mu_);
      cancel_flags_.erase(jid);
    }
    reject(copy_for_reject, "queue full (" + std::to_string(queue_.capacity()) + " jobs waiting on " + id_ + ")");
  }
}

void ReductionServer::on_cancel(const ase_wire::CancelRequest& c) {
  const std::string jid = wire::text(c.job_id()), cid = wire::text(c.client_id());
  std::lock_guard<std::mutex> lock(state_mu_);
  auto it = cancel_flags_.find(jid);
  if (it == cancel_flags_.end()) return;  // not ours, or already finished
  const auto owner = job_owner_.find(jid);
  if (owner == job_owner_.end() || owner->second != cid) return;  // only the job's client cancels it
  cancel_reason_[jid] = {CancelReason::Kind::kClient, "cancelled by " + cid};
  it->second->store(true);
}

void ReductionServer::on_model(ase_wire::ModelSample&& m) {
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    incoming_models_.push_back(std::move(m));
  }
  model_cv_.notify_one();
}

void ReductionServer::model_loop() {
  std::unique_lock<std::mutex> lock(state_mu_);
  for (;;) {
    model_cv_.wait(lock, [this] { return model_stop_ || !incoming_models_.empty(); });
    if (model_stop_) return;
    ase_wire::ModelSample m = std::move(incoming_models_.front());
    incoming_models_.pop_front();
    ++models_in_conversion_;
    lock.unlock();
    cache_model(std::move(m));
    lock.lock();
    --models_in_conversion_;
    watchdog_cv_.notify_all();  // wakes workers waiting for this model
  }
}

void ReductionServer::cache_model(ase_wire::ModelSample&& m) {
  const std::string model_id = wire::text(m.model_id());
  const std::string key = model_key(wire::text(m.client_id()), model_id);
  try {
    // Shapes and sizes first, before anything is allocated.
    if (m.is_ase()) wire::check_model(m.ase(), options_.limits, "model '" + model_id + "'");
    else wire::check_model(m.model(), options_.limits, "model '" + model_id + "'");
    std::shared_ptr<const AseModel> ase;
    std::shared_ptr<const StateSpace> sys;
    std::shared_ptr<const SparseDescriptorModel> sparse;
    std::string hash;
    size_t bytes = 0;
    if (!m.is_ase() && wire::is_sparse(m.model())) {
      sparse = std::make_shared<const SparseDescriptorModel>(
          wire::sparse_from_wire(m.model(), "model '" + wire::text(m.model_id()) + "'", options_.limits.max_sparse_states));
      hash = wire::content_hash(*sparse);
      bytes = 16 * static_cast<size_t>(sparse->A.nonZeros() + sparse->E.nonZeros()) +
              sizeof(double) * (sparse->B.size() + sparse->C.size() + sparse->D.size());
    } else if (m.is_ase()) {
      ase = std::make_shared<const AseModel>(
          wire::from_wire(m.ase(), "model '" + wire::text(m.model_id()) + "'", options_.limits.max_states));
      sys = std::make_shared<const StateSpace>(assemble(*ase));
      hash = wire::content_hash(*ase);
    } else {
      sys = std::make_shared<const StateSpace>(
          wire::from_wire(m.model(), "model '" + wire::text(m.model_id()) + "'", options_.limits.max_states));
      hash = wire::content_hash(*sys);
    }
    if (sys) bytes = sizeof(double) * (sys->A.size() + sys->B.size() + sys->C.size() + sys->D.size());
    std::lock_guard<std::mutex> lock(state_mu_);
    auto old = models_.find(key);
    if (old != models_.end()) {
      model_bytes_ -= old->second.bytes;
      models_.erase(old);
    }
    models_[key] = CachedModel{hash, sys, ase, sparse, bytes, ++lru_clock_};
    model_errors_.erase(key);
    model_bytes_ += bytes;
    while (model_bytes_ > options_.model_cache_bytes && models_.size() > 1) {
      auto lru = models_.begin();
      for (auto it = models_.begin(); it != models_.end(); ++it)
        if (it->second.last_used < lru->second.last_used) lru = it;
      model_bytes_ -= lru->second.bytes;
      models_.erase(lru);
    }
  } catch (const std::exception& e) {
    std::cerr << id_ << ": ignored model '" << model_id << "': " << e.what() << "\n";
    // A job that names this model fails with the reason, not "unknown model_id".
    std::lock_guard<std::mutex> lock(state_mu_);
    if (model_errors_.size() >= 1000) model_errors_.erase(model_errors_.begin());
    model_errors_[key] = e.what();
  }
}

void ReductionServer::on_announcement(const ase_wire::ServerAnnouncement& a, bool alive) {
  std::lock_guard<std::mutex> lock(state_mu_);
  if (alive) peers_[wire::text(a.server_id())] = Clock::now();
  else if (wire::text(a.server_id()) != id_) peers_.erase(wire::text(a.server_id()));
}

// --- workers --------------------------------------------------------------------

ModelRef ReductionServer::model_for(const ase_wire::JobRequest& r) {
  if (auto inline_ref = inline_model(r, options_.limits)) return *inline_ref;
  std::unique_lock<std::mutex> lock(state_mu_);
  // The model sample may still be in flight on its own topic: wait briefly,
  // and as long as models are being converted (a large one takes a while).
  auto until = Clock::now() + std::chrono::seconds(5);
  const auto hard_limit = Clock::now() + std::chrono::seconds(120);
  for (;;) {
    auto it = models_.find(model_key(wire::text(r.client_id()), wire::text(r.model_id())));
    if (it != models_.end()) {
      it->second.last_used = ++lru_clock_;
      return ModelRef{it->second.sys, it->second.ase, it->second.sparse, it->second.hash};
    }
    if ((models_in_conversion_ > 0 || !incoming_models_.empty()) && until < hard_limit) {
      until = std::min(hard_limit, Clock::now() + std::chrono::seconds(5));
    }
    if (watchdog_cv_.wait_until(lock, until) == std::cv_status::timeout) break;
  }
  const auto refused = model_errors_.find(model_key(wire::text(r.client_id()), wire::text(r.model_id())));
  if (refused != model_errors_.end()) throw InvalidInput("the published " + refused->second);
  throw InvalidInput("unknown model_id '" + wire::text(r.model_id()) + "' for client '" + wire::text(r.client_id()) +
                     "' (a published model belongs to the client id that published it; publish it on ase/model "
                     "first: ase-client publish MODEL)");
}

void ReductionServer::worker_loop() {
  while (auto job = queue_.pop()) {
    run_job(*job);
    // Idle now: the freed n x n blocks that the allocator settings keep for
    // the next job go back to the kernel (after the result is out, so no
    // client waits for it; tests/core/allocator_test.cpp measures it).
    if (running_.load() == 0 && queue_.size() == 0) release_free_heap();
  }
}

void ReductionServer::run_job(Job& job) {
  const ase_wire::JobRequest& r = job.request;
  const std::string jid = wire::text(r.job_id());
  // Its result writer exists before the job can end, and its client has
  // usually matched it by then (on a worker, not a DDS listener thread).
  open_results(wire::text(r.client_id()));
  bool started = false;
  JobHandle handle(jid, [&](ase_wire::JobState state, const std::string& message, ase_wire::JobResult* res) {
    if (started) --running_;
    ase_wire::JobResult empty;
    ase_wire::JobResult& out = res ? *res : empty;
    out.job_id(jid);
    out.client_id(wire::text(r.client_id()));
    out.server_id(id_);
    out.kind(r.kind());
    out.state(state);
    out.message(message);
    out.elapsed_s(std::chrono::duration<double>(Clock::now() - job.received).count());
    {
      // Book-keeping first, so anyone who has seen the result sees it counted.
      std::lock_guard<std::mutex> lock(state_mu_);
      cancel_flags_.erase(jid);
      deadlines_.erase(jid);
      cancel_reason_.erase(jid);
      request_writer_.erase(jid);
      orphan_since_.erase(jid);
      ++jobs_done_;
    }
    const size_t bytes = sizeof(ase_wire::JobStatus) + sizeof(ase_wire::JobResult) + out.document().size() +
                         sizeof(double) * (out.reduced().a().values().size() + out.reduced().b().values().size() +
                                           out.reduced().c().values().size() + out.reduced().d().values().size() +
                                           out.hsv().size() + 8 * out.sweep_points().size());
    // Journaled before it is published: whoever has seen the result can read
    // it again after a restart.
    journal("finished", [&](JobJournal& j) { j.finished(out, bytes); });
    publish_result(out);
    retain(jid, wire::text(r.client_id()), bytes, true);
    publish_status(r, state, state == ase_wire::JOB_SUCCEEDED ? 1.0 : 0.0,
                   state == ase_wire::JOB_SUCCEEDED ? "done" : "", message);
  });
  auto cancel_reason = [&] {
    std::lock_guard<std::mutex> lock(state_mu_);
    return cancel_reason_[jid];
  };
  if (job.cancel->load()) {
    const std::string why = cancel_reason().text;
    handle.cancel(why.empty() ? "cancelled before it started" : why + " before it started");
    return;
  }
  // The server's limit is a cap: a request may ask for less, never for more;
  // 0, negative and non-finite values mean the server's limit.
  const double requested = r.time_limit_s();
  const bool lowered = std::isfinite(requested) && requested > 0 && requested < options_.time_limit_s;
  const double limit = lowered ? requested : options_.time_limit_s;
  {
    std::lock_guard<std::mutex> lock(state_mu_);
    // Clamped to 100 years before the cast (a larger double overflows the
    // clock's 64-bit nanoseconds and would land in the past).
    const double seconds = std::min(limit, 100.0 * 365 * 24 * 3600);
    std::ostringstream why;
    why << "time limit of " << limit << " s exceeded ("
        << (lowered ? "the request's time_limit_s" : "the server's --time-limit") << ")";
    deadlines_[jid] = {Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds)),
                       why.str()};
  }
  ++running_;
  started = true;
  const auto start = Clock::now();
  journal("running", [&](JobJournal& j) { j.running(jid, wire::text(r.client_id())); });
  publish_status(r, ase_wire::JOB_RUNNING, 0.0, "starting", "");
  JobControl ctl;
  ctl.cancel = job.cancel.get();
  auto last = Clock::now() - std::chrono::seconds(1);
  std::string last_stage;
  ctl.progress = [&](double f, const std::string& stage) {
    const auto now = Clock::now();
    if (stage != last_stage || now - last >= std::chrono::milliseconds(200)) {
      last = now;
      last_stage = stage;
      publish_status(r, ase_wire::JOB_RUNNING, std::min(1.0, std::max(0.0, f)), stage, "");
    }
  };
  try {
    const ModelRef model = model_for(r);
    RunContext context;
    context.server_id = id_;
    context.workers = options_.workers > 0 ? options_.workers : ThreadPool::hardware_cores();
    context.received = job.received;
    context.start = start;
    context.model_conversion_s = std::chrono::duration<double>(Clock::now() - start).count();
    JobResult result = execute(r, model, &ctl, options_.limits, context);
    ase_wire::JobResult res = wire::to_wire(result);
    handle.succeed(res);
  } catch (const Cancelled&) {
    const CancelReason why = cancel_reason();
    if (why.kind == CancelReason::Kind::kTimeLimit) handle.fail(why.text);
    else handle.cancel(why.text.empty() ? "cancelled" : why.text);
  } catch (const std::exception& e) {
    if (!handle.done()) handle.fail(e.what());
  }
}

void ReductionServer::watchdog_loop() {
  auto next_announce = Clock::now();
  std::unique_lock<std::mutex> lock(state_mu_);
  while (!watchdog_stop_) {
    watchdog_cv_.wait_for(lock, std::chrono::milliseconds(100));
    if (watchdog_stop_) break;
    const auto now = Clock::now();
    for (const auto& [job, deadline] : deadlines_) {
      if (now > deadline.at && cancel_flags_.count(job) && !cancel_flags_[job]->load()) {
        cancel_reason_[job] = {CancelReason::Kind::kTimeLimit, deadline.why};
        cancel_flags_[job]->store(true);
      }
    }
    // Orphans: their client's participant lost for longer than the grace.
    if (options_.orphan_grace_s > 0) {
      const auto grace = std::chrono::duration<double>(options_.orphan_grace_s);
      for (auto it = orphan_since_.begin(); it != orphan_since_.end();) {
        const auto flag = cancel_flags_.find(it->first);
        if (flag == cancel_flags_.end()) {
          it = orphan_since_.erase(it);
        } else if (now - it->second >= grace) {
          const auto owner = job_owner_.find(it->first);
          std::ostringstream why;
          why << "its client " << (owner != job_owner_.end() ? owner->second : std::string("?"))
              << " was lost (killed or cut off) and did not come back within --orphan-grace "
              << options_.orphan_grace_s << " s";
          cancel_reason_[it->first] = {CancelReason::Kind::kClient, why.str()};
          flag->second->store(true);
          it = orphan_since_.erase(it);
        } else {
          ++it;
        }
      }
    }
    // Heartbeat: a running job's status is republished at least every 0.5 s,
    // even while its numerics sit in one long LAPACK call.
    lock.unlock();
    std::vector<LastStatus> beats;
    {
      std::lock_guard<std::mutex> w(write_mu_);
      for (auto& [job, ls] : last_running_)
        if (now - ls.at >= std::chrono::milliseconds(450)) beats.push_back(ls);
    }
    for (const LastStatus& b : beats)
      publish_status(b.request, ase_wire::JOB_RUNNING, b.progress, b.stage, "", /*heartbeat=*/true);
    lock.lock();
    // Retention: forget the oldest terminal jobs beyond the count, the bytes
    // or the age (their status and result instances are unregistered).
    std::vector<Retained> expire;
    while (!finished_.empty() &&
           (finished_.size() > options_.result_retention_count ||
            finished_bytes_ > options_.result_retention_bytes ||
            std::chrono::duration<double>(now - finished_.front().at).count() > options_.result_retention_s)) {
      finished_bytes_ -= finished_.front().bytes;
      expire.push_back(std::move(finished_.front()));
      finished_.pop_front();
    }
    if (now >= next_announce || !expire.empty()) {
      lock.unlock();
      std::vector<dds::fdds::DataWriter*> idle_writers;
      for (const Retained& job : expire) {
        std::lock_guard<std::mutex> w(write_mu_);
        const auto writers = client_writers_.find(job.client_id);
        if (writers != client_writers_.end()) {
          ClientWriters& cw = writers->second;
          if (job.has_result && cw.result != nullptr) {
            ase_wire::JobResult key;
            key.job_id(job.job_id);
            key.client_id(job.client_id);
            // DataWriter::lookup_instance is a stub in Fast DDS 2.9 (always
            // HANDLE_NIL): unregister by key, the handle computed from it.
            cw.result->unregister_instance(&key, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
            if (cw.retained > 0) --cw.retained;
          }
          if (cw.status != nullptr) {
            ase_wire::JobStatus skey;
            skey.job_id(job.job_id);
            skey.client_id(job.client_id);
            cw.status->unregister_instance(&skey, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
          }
          cw.jobs.erase(job.job_id);
          if (cw.jobs.empty() && cw.retained == 0 && cw.in_flight == 0) {
            // Deleted below, with no lock held.
            if (cw.status != nullptr) idle_writers.push_back(cw.status);
            if (cw.result != nullptr) idle_writers.push_back(cw.result);
            client_writers_.erase(writers);
          }
        }
        std::lock_guard<std::mutex> r(received_mu_);
        received_unix_.erase(status_key(job.job_id, job.client_id));
      }
      for (const Retained& job : expire) {
        journal("retention", [&](JobJournal& j) { j.forget(job.job_id, job.client_id); });
      }
      for (dds::fdds::DataWriter* w : idle_writers) participant_->delete_writer(w);
      if (now >= next_announce) {
        announce();
        next_announce = now + std::chrono::duration_cast<Clock::duration>(
                                  std::chrono::duration<double>(options_.announce_period_s));
      }
      lock.lock();
    }
  }
}

void ReductionServer::retain(const std::string& job_id, const std::string& client_id, size_t bytes,
                             bool has_result, Clock::duration age) {
  std::lock_guard<std::mutex> lock(state_mu_);
  finished_.push_back(Retained{job_id, client_id, Clock::now() - age, bytes, has_result});
  finished_bytes_ += bytes;
}

void ReductionServer::announce() {
  ase_wire::ServerAnnouncement a;
  a.server_id(id_);
  a.version(kVersion);
  a.workers(static_cast<uint32_t>(options_.workers > 0 ? options_.workers : ThreadPool::hardware_cores()));
  a.queue_depth(static_cast<uint32_t>(queue_.size()));
  a.queue_capacity(static_cast<uint32_t>(queue_.capacity()));
  a.running(static_cast<uint32_t>(std::max(0, running_.load())));
  a.jobs_done(jobs_done_.load());
  a.capabilities({"sweep", "reduce", "analyze", "synthesize", "sparse"});
  a.accepting(accepting_.load());
  std::lock_guard<std::mutex> lock(write_mu_);
  dds::write_checked(server_writer_, &a, "asered " + id_ + ": announcement", dds::WriteImportance::kBestEffort);
}

void ReductionServer::publish_status(const ase_wire::JobRequest& r, ase_wire::JobState state,
                                     double progress, const std::string& stage,
                                     const std::string& message, bool heartbeat) {
  ase_wire::JobStatus s;
  s.job_id(wire::text(r.job_id()));
  s.client_id(wire::text(r.client_id()));
  s.server_id(id_);
  s.state(state);
  s.progress(progress);
  s.stage(stage);
  s.message(message);
  s.kind(r.kind());
  s.model(status_model(r));
  {
    std::lock_guard<std::mutex> lock(received_mu_);
    const auto it = received_unix_.find(status_key(wire::text(r.job_id()), wire::text(r.client_id())));
    s.received_unix_s(it != received_unix_.end() ? it->second : 0.0);
  }
  // write_mu_ also guards last_running_, so a heartbeat can never be written
  // after the job's terminal status.
  const std::string cid = wire::text(r.client_id());
  std::unique_lock<std::mutex> lock(write_mu_);
  while (client_writers_[cid].status == nullptr) {
    lock.unlock();
    // Made with no lock held; the retention may delete it again meanwhile.
    client_writer(cid, &ClientWriters::status, dds::kTopicStatus);
    lock.lock();
  }
  ClientWriters& cw = client_writers_[cid];
  dds::fdds::DataWriter* writer = cw.status;
  cw.jobs.insert(wire::text(r.job_id()));
  if (state == ase_wire::JOB_RUNNING) {
    auto it = last_running_.find(wire::text(r.job_id()));
    if (heartbeat && it == last_running_.end()) return;  // finished meanwhile
    if (it == last_running_.end()) it = last_running_.emplace(wire::text(r.job_id()), LastStatus{r, 0, "", {}}).first;
    it->second.progress = progress;
    it->second.stage = stage;
    it->second.at = Clock::now();
  } else {
    last_running_.erase(wire::text(r.job_id()));
  }
  s.sequence_number(++sequence_);
  const bool terminal = wire::is_terminal(state);
  if (!dds::write_checked(writer, &s, "asered " + id_ + ": status of job " + wire::text(r.job_id()),
                          terminal ? dds::WriteImportance::kMustArrive : dds::WriteImportance::kBestEffort) &&
      terminal) {
    std::cerr << "asered " << id_ << ": the terminal status of job " << wire::text(r.job_id()) << " ("
              << wire::to_string(state) << ") never went out\n";
  }
}

dds::fdds::DataWriter* ReductionServer::client_writer(const std::string& client_id,
                                                     dds::fdds::DataWriter* ClientWriters::*slot, const char* topic) {
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    const auto it = client_writers_.find(client_id);
    if (it != client_writers_.end() && it->second.*slot != nullptr) return it->second.*slot;
  }
  // Made with no lock of ours held: creating (or deleting) a DataWriter
  // takes Fast DDS's locks, and DDS threads that hold those call our
  // listeners, which take write_mu_ (publish_status).
  dds::fdds::DataWriter* made = participant_->writer(topic, nullptr, 1, dds::client_partition(client_id));
  dds::fdds::DataWriter* spare = nullptr;
  dds::fdds::DataWriter* out = nullptr;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    dds::fdds::DataWriter*& w = client_writers_[client_id].*slot;
    if (w == nullptr) w = made;
    else spare = made;  // another thread made one meanwhile
    out = w;
  }
  if (spare != nullptr) participant_->delete_writer(spare);
  return out;
}

void ReductionServer::open_results(const std::string& client_id) {
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    ++client_writers_[client_id].in_flight;
  }
  client_writer(client_id, &ClientWriters::result, dds::kTopicResult);
}

void ReductionServer::publish_result(ase_wire::JobResult& result) {
  std::lock_guard<std::mutex> lock(write_mu_);
  const std::string client_id = wire::text(result.client_id());
  const auto it = client_writers_.find(client_id);
  if (it == client_writers_.end() || it->second.result == nullptr) {
    std::cerr << "asered " << id_ << ": no result writer for client " << client_id << "\n";
    return;
  }
  ClientWriters& results = it->second;
  --results.in_flight;
  // Counted as retained either way: its Retained record (has_result) will
  // unregister it, and only then may the writer go.
  ++results.retained;
  if (!dds::write_checked(results.result, &result, "asered " + id_ + ": result of job " + wire::text(result.job_id()),
                          dds::WriteImportance::kMustArrive)) {
    std::cerr << "asered " << id_ << ": the result of job " << wire::text(result.job_id()) << " never went out\n";
  }
}

}  // namespace ase::server
