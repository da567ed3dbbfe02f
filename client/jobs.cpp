// Looking jobs up and cancelling them: one job's last status, the list of
// this client's (or every client's) jobs on the live servers once their
// retained statuses have arrived, and a cancel that is written once matched
// and acknowledged. State under mu_; calls dds/ (readers, write_checked) and
// wire/.
#include "wire/text.h"
#include "client.h"
#include "client_internal.h"

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <algorithm>
#include <stdexcept>
#include <thread>

#include "dds/dds_support.h"
#include "wire/convert.h"

namespace ase {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;
using client_detail::keep_newest;

void Client::cancel(const std::string& job_id) {
  require_writer("cancel");
  wait_matched(cancel_writer_, std::chrono::seconds(2));
  ase_wire::CancelRequest c;
  c.job_id(job_id);
  c.client_id(options_.client_id);
  if (!dds::write_checked(cancel_writer_, &c, "cancel " + job_id, dds::WriteImportance::kMustArrive)) {
    throw std::runtime_error("cancel: the DDS write for job " + job_id + " failed");
  }
  cancel_writer_->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
}

Client::CancelOutcome Client::cancel_and_wait(const std::string& job_id, std::chrono::milliseconds wait) {
  CancelOutcome out;
  out.status = status(job_id, wait);
  if (!out.status) return out;  // kUnknown
  const auto ended = [](const ase_wire::JobStatus& st) {
    return st.state() == ase_wire::JOB_CANCELLED ? CancelOutcome::Kind::kCancelled
                                                 : CancelOutcome::Kind::kAlreadyEnded;
  };
  if (wire::is_terminal(out.status->state())) {
    out.kind = ended(*out.status);
    return out;
  }
  cancel(job_id);
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, wait, [&] { return wire::is_terminal(status_[job_id].state()); });
  out.status = status_[job_id];
  out.kind = wire::is_terminal(out.status->state()) ? ended(*out.status) : CancelOutcome::Kind::kStillRunning;
  return out;
}

void Client::settle_history(fdds::DataReader* reader, std::chrono::milliseconds wait) {
  // The retained statuses arrive after the reader has matched each server's
  // status writer; done when it has matched every live server and no status
  // came for 150 ms (bounded by `wait`).
  const auto start = Clock::now();
  const auto quiet = std::chrono::milliseconds(150);
  for (;;) {
    fdds::SubscriptionMatchedStatus matched;
    reader->get_subscription_matched_status(matched);
    const auto now = Clock::now();
    size_t live = 0;
    Clock::time_point last;
    {
      std::lock_guard<std::mutex> lock(mu_);
      live = live_servers_locked().size();
      last = last_status_at_;
    }
    const bool all_matched = static_cast<size_t>(matched.current_count) >= live;
    if ((all_matched && now - start >= quiet && now - last >= quiet) || now - start >= wait) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

std::vector<ase_wire::JobStatus> Client::jobs(bool all, std::chrono::milliseconds wait) {
  if (all && !all_status_listener_) {
    all_status_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
        [this](ase_wire::JobStatus&& s, const fdds::SampleInfo&) {
          std::lock_guard<std::mutex> lock(mu_);
          keep_newest(all_status_, wire::text(s.job_id()) + '\x1f' + wire::text(s.client_id()), s);
          last_status_at_ = Clock::now();
        });
    fdds::DataReader* all_reader =
        participant_->reader(dds::kTopicStatus, all_status_listener_.get(), dds::kAllClientsPartition);
    settle_history(all_reader, wait);
  } else if (!all && !own_history_settled_ && status_reader_ != nullptr) {
    own_history_settled_ = true;
    settle_history(status_reader_, wait);
  }
  std::lock_guard<std::mutex> lock(mu_);
  const std::vector<ServerInfo> live = live_servers_locked();
  std::vector<ase_wire::JobStatus> out;
  const auto on_live = [&](const ase_wire::JobStatus& s) {
    return std::any_of(live.begin(), live.end(),
                       [&](const ServerInfo& i) { return i.id == wire::text(s.server_id()); });
  };
  if (all) {
    for (const auto& [key, s] : all_status_)
      if (on_live(s)) out.push_back(s);
  } else {
    for (const auto& [job, s] : status_)
      if (on_live(s)) out.push_back(s);
  }
  std::sort(out.begin(), out.end(), [](const ase_wire::JobStatus& a, const ase_wire::JobStatus& b) {
    return a.received_unix_s() < b.received_unix_s();
  });
  return out;
}

std::optional<ase_wire::JobStatus> Client::status(const std::string& job_id,
                                                  std::chrono::milliseconds wait) {
  std::unique_lock<std::mutex> lock(mu_);
  cv_.wait_for(lock, wait, [&] { return status_.count(job_id) > 0; });
  auto it = status_.find(job_id);
  if (it == status_.end()) return std::nullopt;
  return it->second;
}

}  // namespace ase
