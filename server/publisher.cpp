#include "publisher.h"

#include <algorithm>
#include <set>
#include <iostream>

#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

Publisher::Publisher(dds::Participant& participant, JobTable& table, std::string server_id)
    : participant_(participant), table_(table), id_(std::move(server_id)) {}

dds::fdds::DataWriter* Publisher::client_writer(const std::string& client_id,
                                                dds::fdds::DataWriter* ClientWriters::*slot, const char* topic) {
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    const auto it = clients_.find(client_id);
    if (it != clients_.end() && it->second.*slot != nullptr) return it->second.*slot;
  }
  dds::fdds::DataWriter* made = participant_.writer(topic, nullptr, 1, dds::client_partition(client_id));
  dds::fdds::DataWriter* spare = nullptr;
  dds::fdds::DataWriter* out = nullptr;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    dds::fdds::DataWriter*& w = clients_[client_id].*slot;
    if (w == nullptr) w = made;
    else spare = made;  // another thread made one meanwhile
    out = w;
  }
  if (spare != nullptr) participant_.delete_writer(spare);
  return out;
}

void Publisher::open_results(const std::string& client_id) {
  client_writer(client_id, &ClientWriters::result, dds::kTopicResult);
}

void Publisher::unregister_status(ClientWriters& cw, const std::string& job_id, const std::string& client_id) {
  if (cw.status == nullptr) return;
  ase_wire::JobStatus key;
  key.job_id(job_id);
  key.client_id(client_id);
  // DataWriter::lookup_instance is a stub in Fast DDS 2.9 (always
  // HANDLE_NIL): unregister by key, the handle computed from it.
  cw.status->unregister_instance(&key, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
}

void Publisher::publish(const Publication& p) {
  const std::string cid = wire::text(p.status.client_id()), jid = wire::text(p.status.job_id());
  const bool terminal = wire::is_terminal(p.status.state());
  std::unique_lock<std::mutex> lock(write_mu_);
  for (;;) {
    const ClientWriters& c = clients_[cid];
    const bool need_status = p.kind == Publication::Kind::kStatus && c.status == nullptr;
    const bool need_result = p.result && c.result == nullptr;
    if (!need_status && !need_result) break;
    lock.unlock();
    // Made with no lock held; the retention may delete them again meanwhile.
    if (need_result) client_writer(cid, &ClientWriters::result, dds::kTopicResult);
    if (need_status) client_writer(cid, &ClientWriters::status, dds::kTopicStatus);
    lock.lock();
  }
  ClientWriters& cw = clients_[cid];
  if (p.kind == Publication::Kind::kWithdraw) {
    unregister_status(cw, jid, cid);
    return;
  }
  // A progress, heartbeat or QUEUED status that a later transition has
  // outrun would go out after it: dropped.
  if (!terminal && !table_.current({jid, cid}, p.version)) return;
  if (p.result) {
    ase_wire::JobResult copy = *p.result;
    if (!dds::write_checked(cw.result, &copy, "asered " + id_ + ": result of job " + jid,
                            dds::WriteImportance::kMustArrive)) {
      std::cerr << "asered " << id_ << ": the result of job " << jid << " never went out\n";
    }
  }
  ase_wire::JobStatus s = p.status;
  s.sequence_number(++sequence_);
  if (!dds::write_checked(cw.status, &s, "asered " + id_ + ": status of job " + jid,
                          terminal ? dds::WriteImportance::kMustArrive : dds::WriteImportance::kBestEffort) &&
      terminal) {
    std::cerr << "asered " << id_ << ": the terminal status of job " << jid << " (" << wire::to_string(s.state())
              << ") never went out\n";
  }
  if (observer_) observer_(s, p.result);
}

void Publisher::set_observer(Observer observer) {
  std::lock_guard<std::mutex> lock(write_mu_);
  observer_ = std::move(observer);
}

Publisher::Readers Publisher::readers(const ClientWriters& cw, Clock::time_point now) {
  int32_t current = 0, total = 0;
  for (dds::fdds::DataWriter* w : {cw.status, cw.result}) {
    if (w == nullptr) continue;
    dds::fdds::PublicationMatchedStatus m;
    w->get_publication_matched_status(m);
    current += m.current_count;
    total += m.total_count;
  }
  if (current > 0) return Readers::kMatched;
  return total > 0 || now - cw.made >= kMatchGrace ? Readers::kGone : Readers::kComing;
}

bool Publisher::delivered(const ClientWriters& cw, const JobTable::Expired& job) {
  // Not waited for (0 s): OK once acknowledged, PRECONDITION_NOT_MET when
  // the instance was never written, TIMEOUT while a reader still lacks it.
  const eprosima::fastrtps::Duration_t now_only(0, 0);
  ase_wire::JobStatus status_key;
  status_key.job_id(job.job_id);
  status_key.client_id(job.client_id);
  if (cw.status != nullptr &&
      cw.status->wait_for_acknowledgments(&status_key, dds::fdds::HANDLE_NIL, now_only) == ReturnCode_t::RETCODE_TIMEOUT) {
    return false;
  }
  if (!job.has_result || cw.result == nullptr) return true;
  ase_wire::JobResult result_key;
  result_key.job_id(job.job_id);
  result_key.client_id(job.client_id);
  return cw.result->wait_for_acknowledgments(&result_key, dds::fdds::HANDLE_NIL, now_only) !=
         ReturnCode_t::RETCODE_TIMEOUT;
}

void Publisher::unregister(ClientWriters& cw, const JobTable::Expired& job) {
  if (job.has_result && cw.result != nullptr) {
    ase_wire::JobResult key;
    key.job_id(job.job_id);
    key.client_id(job.client_id);
    cw.result->unregister_instance(&key, eprosima::fastrtps::rtps::c_InstanceHandle_Unknown);
  }
  unregister_status(cw, job.job_id, job.client_id);
}

void Publisher::forget(const std::vector<JobTable::Expired>& expired) {
  std::vector<dds::fdds::DataWriter*> gone;
  {
    std::lock_guard<std::mutex> lock(write_mu_);
    const auto now = Clock::now();
    expiring_.insert(expiring_.end(), expired.begin(), expired.end());
    if (expiring_.empty()) return;
    // The readers of each client with expiring jobs, judged once per tick.
    std::map<std::string, Readers> judged;
    std::set<std::string> waiting, done;
    std::deque<JobTable::Expired> still;  // rebuilt, not erased from: a burst's thousands expire at once
    for (JobTable::Expired& e : expiring_) {
      const auto it = clients_.find(e.client_id);
      if (it == clients_.end()) continue;  // its writers (and instances) are gone
      auto j = judged.find(e.client_id);
      if (j == judged.end()) j = judged.emplace(e.client_id, readers(it->second, now)).first;
      if (j->second == Readers::kComing || (j->second == Readers::kMatched && !delivered(it->second, e))) {
        waiting.insert(e.client_id);
        still.push_back(std::move(e));
        continue;
      }
      unregister(it->second, e);
      done.insert(e.client_id);
    }
    expiring_.swap(still);
    // The expired records left the table before this call: a client with
    // none left and nothing waiting has nothing more to say.
    for (const std::string& id : done) {
      if (waiting.count(id) || table_.has_client(id)) continue;
      const auto it = clients_.find(id);
      for (dds::fdds::DataWriter* w : {it->second.status, it->second.result})
        if (w != nullptr) gone.push_back(w);
      clients_.erase(it);
    }
  }
  // Deleted with no lock held (see client_writer).
  for (dds::fdds::DataWriter* w : gone) participant_.delete_writer(w);
}

void Publisher::flush() {
  std::lock_guard<std::mutex> lock(write_mu_);
  for (auto& [client, w] : clients_) {
    if (w.status != nullptr) w.status->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
    if (w.result != nullptr) w.result->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
  }
}

size_t Publisher::result_writers() const {
  std::lock_guard<std::mutex> lock(write_mu_);
  return static_cast<size_t>(
      std::count_if(clients_.begin(), clients_.end(), [](const auto& c) { return c.second.result != nullptr; }));
}

}  // namespace ase::server
