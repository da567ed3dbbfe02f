#include "intake.h"

#include <chrono>
#include <iostream>
#include <sstream>

#include "core/errors.h"
#include <algorithm>
#include "job_execution.h"
#include "wire/text.h"

namespace ase::server {

namespace fdds = eprosima::fastdds::dds;

namespace {
double unix_now() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}
std::string writer_of(const fdds::SampleInfo& info) {
  std::ostringstream guid;
  guid << info.sample_identity.writer_guid();
  return guid.str();
}
std::string prefix_of(const fdds::SampleInfo& info) {
  std::ostringstream prefix;
  prefix << info.sample_identity.writer_guid().guidPrefix;
  return prefix.str();
}
}  // namespace

Intake::Intake(Context context, dds::Participant& participant, WriterPartitions& writers, JobTable& table,
               Publisher& publisher, Peers& peers, ModelCache& models, FairQueue<JobTable::Key>& queue)
    : ctx_(std::move(context)),
      participant_(participant),
      writers_(writers),
      table_(table),
      publisher_(publisher),
      peers_(peers),
      models_(models),
      queue_(queue) {
  request_listener_ = std::make_unique<RequestListener>([this](ase_wire::JobRequest&& r, const fdds::SampleInfo& info) {
    if (!from_its_client(writer_of(info), wire::text(r.client_id()), "request", wire::text(r.job_id()))) return;
    Incoming in;
    in.request = std::move(r);
    in.writer_prefix = prefix_of(info);
    enqueue(std::move(in));
  });
  cancel_listener_ = std::make_unique<CancelListener>([this](ase_wire::CancelRequest&& c, const fdds::SampleInfo& info) {
    if (!from_its_client(writer_of(info), wire::text(c.client_id()), "cancel", wire::text(c.job_id()))) return;
    Incoming in;
    in.is_cancel = true;
    in.cancel = std::move(c);
    enqueue(std::move(in));
  });
  model_listener_ = std::make_unique<ModelListener>([this](ase_wire::ModelSample&& m, const fdds::SampleInfo& info) {
    if (!from_its_client(writer_of(info), wire::text(m.client_id()), "model", wire::text(m.model_id()))) return;
    models_.offer(std::move(m));
  });
}

Intake::~Intake() { stop(); }

void Intake::start() {
  thread_ = std::thread([this] { loop(); });
  // Clients write requests, cancels and models in their own partitions.
  participant_.reader(dds::kTopicModel, model_listener_.get(), dds::kAllClientsPartition);
  participant_.reader(dds::kTopicCancel, cancel_listener_.get(), dds::kAllClientsPartition);
  participant_.reader(dds::kTopicRequest, request_listener_.get(), dds::kAllClientsPartition);
}

void Intake::stop() {
  accepting_ = false;  // requests still in intake are answered "shutting down"
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WriterPartitions::on_writer(const std::string& guid, const std::string& topic,
                                 const std::vector<std::string>& partitions, bool alive) {
  if (topic != dds::kTopicRequest && topic != dds::kTopicCancel && topic != dds::kTopicModel) return;
  std::lock_guard<std::mutex> lock(mu_);
  if (alive) partitions_[guid] = partitions;
  else partitions_.erase(guid);
}

bool WriterPartitions::only_in(const std::string& writer_guid, const std::string& partition) {
  std::lock_guard<std::mutex> lock(mu_);
  const auto it = partitions_.find(writer_guid);
  return it != partitions_.end() && it->second.size() == 1 && it->second.front() == partition;
}

bool Intake::from_its_client(const std::string& writer_guid, const std::string& client_id, const char* what,
                             const std::string& job_or_model) {
  const std::string own = dds::client_partition(client_id);
  // Exactly the client's partition: a writer in several could speak for several clients.
  if (writers_.only_in(writer_guid, own)) return true;
  ++foreign_samples_;
  std::cerr << "asered " << ctx_.server_id << ": dropped a " << what << " ('" << job_or_model
            << "') that names client '" << client_id << "' from writer " << writer_guid
            << ", which is not in that client's partition " << own << "\n";
  return false;
}

const Budget& Intake::budget_of(const std::string& client_id) const {
  return (ctx_.budgets != nullptr ? *ctx_.budgets : default_budgets_).of(client_id);
}

void Intake::enqueue(Incoming&& in) {
  const std::string client =
      in.is_cancel ? wire::text(in.cancel.client_id()) : wire::text(in.request.client_id());
  const size_t cap = budget_of(client).intake_backlog;
  size_t dropped = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    Lane& lane = lanes_[client];
    if (!in.is_cancel && lane.full >= cap) {
      if (lane.stubs >= kStubsPerBacklog * std::max<size_t>(cap, 1)) {
        dropped = ++dropped_;
      } else {
        // Its ids alone: the payload goes now, the answer comes in turn.
        Incoming stub;
        stub.request.job_id(in.request.job_id());
        stub.request.client_id(in.request.client_id());
        stub.request.target_server(in.request.target_server());
        stub.request.model_id(in.request.model_id());
        stub.request.kind(in.request.kind());
        stub.writer_prefix = std::move(in.writer_prefix);
        stub.refused = client + ": " + std::to_string(cap) + " requests were already waiting for intake on " +
                       ctx_.server_id + " (the analyst's intake backlog); refused unread, submit again later";
        in = std::move(stub);
        ++lane.stubs;
      }
    } else if (!in.is_cancel) {
      ++lane.full;
    }
    if (dropped == 0) {
      if (lane.items.empty()) turns_.push_back(client);
      lane.items.push_back(std::move(in));
    } else if (lane.items.empty()) {
      lanes_.erase(client);
    }
  }
  if (dropped == 0) {
    cv_.notify_one();
  } else if (dropped == 1 || dropped % 1000 == 0) {
    // From a DDS thread: nothing is answered, nothing is kept (the flood's
    // own analyst loses its excess, nobody else waits behind it).
    std::cerr << "asered " << ctx_.server_id << ": " << client << ": " << cap << " requests and "
              << kStubsPerBacklog * cap << " more as ids already wait for intake; dropped unanswered (" << dropped
              << " so far)\n";
  }
}

std::string Intake::over_rate(const std::string& client_id) {
  const Budget& b = budget_of(client_id);
  if (!(b.requests_per_s > 0)) return "";
  const auto now = std::chrono::steady_clock::now();
  Bucket& k = buckets_[client_id];
  if (!k.primed) {
    k = {b.request_burst, now, true};
  } else {
    k.tokens = std::min(b.request_burst, k.tokens + b.requests_per_s * std::chrono::duration<double>(now - k.at).count());
    k.at = now;
  }
  if (k.tokens >= 1) {
    k.tokens -= 1;
    return "";
  }
  std::ostringstream why;
  why << client_id << ": more than " << b.requests_per_s << " requests/s (bursts of " << b.request_burst
      << ") on " << ctx_.server_id << " (the analyst's request-rate budget); submit again later";
  return why.str();
}

void Intake::loop() {
  std::unique_lock<std::mutex> lock(mu_);
  for (;;) {
    cv_.wait(lock, [this] { return stop_ || !turns_.empty(); });
    if (turns_.empty() && stop_) return;
    const std::string client = std::move(turns_.front());
    turns_.pop_front();
    Lane& lane = lanes_[client];
    Incoming in = std::move(lane.items.front());
    lane.items.pop_front();
    if (!in.is_cancel) --(in.refused.empty() ? lane.full : lane.stubs);
    if (lane.items.empty()) lanes_.erase(client);
    else turns_.push_back(client);
    lock.unlock();
    try {
      if (in.is_cancel) on_cancel(in.cancel);
      else on_request(std::move(in.request), in.writer_prefix, in.refused);
    } catch (const std::exception& e) {
      std::cerr << "asered " << ctx_.server_id << ": intake: " << e.what() << "\n";
    }
    lock.lock();
  }
}

void Intake::reject(const ase_wire::JobRequest& r, const std::string& message, double received_unix) {
  publisher_.publish(table_.reject_new(r, message, received_unix));
}

void Intake::on_request(ase_wire::JobRequest&& r, const std::string& writer, const std::string& refused) {
  // Every check before the request is keyed, queued or echoed. The ids are
  // within MAX_ID_LENGTH here: longer ones never deserialize (guarded_type.h).
  const std::string& id = ctx_.server_id;
  const std::string to = wire::text(r.target_server());
  const std::string jid = wire::text(r.job_id()), cid = wire::text(r.client_id());
  if (!to.empty() && to != id) {
    // A job of ours that its client has moved to another server (--failover
    // while this one was gone): our copy ends, once, so it does not run twice.
    if (auto p = table_.hand_over(jid, cid, to)) publisher_.publish(*p);
    return;
  }
  if (!peers_.should_take(r)) return;
  if (cid.empty()) {
    std::cerr << "asered " << id << ": ignored a request without client_id (job id '" << jid << "')\n";
    return;  // nobody to answer: a status keyed by an empty client id would reach no filtered reader
  }
  const double received_unix = unix_now();
  if (jid.empty()) return reject(r, "request without job_id", received_unix);
  switch (table_.known(jid, cid, writer)) {
    case JobTable::Known::kSame:
      return;  // the same request again (transient-local replay, as after a restart)
    case JobTable::Known::kOtherClient:
      // Answered on this client's own status instance (job_id, client_id):
      // the owner's job, statuses and result are untouched.
      return reject(r, "job id '" + jid + "' is in use by another client on server " + id + "; choose another id",
                    received_unix);
    case JobTable::Known::kNew:
      break;
  }
  if (!accepting_) return reject(r, "server " + id + " shutting down", received_unix);
  if (!refused.empty()) return reject(r, refused, received_unix);
  // The analyst's budgets before the server's: one analyst's flood is
  // refused at that analyst's share, and the others' jobs still fit.
  if (std::string why = over_rate(cid); !why.empty()) return reject(r, why, received_unix);
  if (std::string why = table_.over_queue_budget(cid); !why.empty()) return reject(r, why, received_unix);
  try {
    check_admissible(r, ctx_.limits);
  } catch (const InvalidInput& e) {
    return reject(r, std::string(e.what()) + " (server " + id + ")", received_unix);
  }
  // Only this thread pushes (the recovery's pushes happen before it
  // starts), so a queue with room now still has room at the push.
  if (queue_.size() >= queue_.capacity()) {
    return reject(r, "queue full (" + std::to_string(queue_.capacity()) + " jobs waiting on " + id + ")",
                  received_unix);
  }
  auto request = std::make_shared<const ase_wire::JobRequest>(std::move(r));
  // In the journal before anyone hears QUEUED: a job once acknowledged
  // survives a crash of this process. One that cannot be journalled is
  // refused rather than held in memory only.
  std::string journal_error;
  auto queued = table_.queue(request, writer, received_unix, std::chrono::steady_clock::now(), &journal_error);
  if (!queued) return reject(*request, "server " + id + " cannot journal the job: " + journal_error, received_unix);
  // QUEUED goes out before the job can start, so the states stay in order.
  publisher_.publish(*queued);
  if (!queue_.push(cid, {jid, cid})) {  // closed: the server is stopping
    if (auto p = table_.cancel({jid, cid}, {CancelReason::Kind::kShutdown, "server " + id + " shutting down", ""})) {
      publisher_.publish(*p);
    }
  }
}

void Intake::on_cancel(const ase_wire::CancelRequest& c) {
  const std::string jid = wire::text(c.job_id()), cid = wire::text(c.client_id());
  // Only the job's client cancels it: the table's key is (job_id, client_id).
  if (auto p = table_.cancel({jid, cid}, {CancelReason::Kind::kClient, "cancelled by " + cid, ""})) {
    publisher_.publish(*p);
  }
}

}  // namespace ase::server
