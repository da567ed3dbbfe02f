#include "reduction_server.h"

#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <unistd.h>

#include <algorithm>
#include <iostream>

#include "core/thread_pool.h"
#include "intake.h"
#include "job_journal.h"
#include "linalg/lapack.h"
#include "model_cache.h"
#include "peers.h"
#include "publisher.h"
#include "recovery.h"
#include "state_dir.h"
#include "workers.h"

namespace ase::server {

namespace fdds = eprosima::fastdds::dds;

namespace {
std::string default_id() {
  char host[256] = {0};
  gethostname(host, sizeof host - 1);
  return std::string("asered-") + host + "-" + std::to_string(getpid());
}
}  // namespace

ReductionServer::ReductionServer(ServerOptions options) : options_(std::move(options)) {
  // The state directory first: a second server on it stops here, before it
  // reads (or migrates) the journal or says anything on the domain.
  if (!options_.state_dir.empty()) {
    lock_ = std::make_unique<StateDirLock>(options_.state_dir);
    journal_ = std::make_unique<JobJournal>(options_.state_dir, options_.reset_state);
    if (!journal_->reset_note().empty()) journal_notes_.push_back(journal_->reset_note());
    reserve_ = std::make_unique<SpaceReserve>(options_.state_dir, options_.journal_reserve_bytes);
    if (!reserve_->held()) {
      journal_notes_.push_back("no space for the journal's reserve " + reserve_->path() +
                               ": a full disk may leave a job's end unrecorded until space returns");
    }
  }
  budgets_ = Budgets(options_.budget);
  std::string budgets_file = options_.budgets_file;
  if (budgets_file.empty() && !options_.state_dir.empty()) {
    const std::string beside = options_.state_dir + "/budgets.json";
    if (access(beside.c_str(), F_OK) == 0) budgets_file = beside;
  }
  if (!budgets_file.empty()) {
    budgets_ = Budgets::load(budgets_file, options_.budget);
    journal_notes_.push_back("budgets " + budgets_file + ": " + std::to_string(budgets_.overrides()) +
                             " analysts with their own budget");
  }
  id_ = options_.id;
  if (id_.empty() && journal_) id_ = journal_->server_id();
  if (id_.empty()) id_ = default_id();
  if (journal_) {
    journal_->set_server_id(id_);
    lock_->set_holder(id_);
  }
  workers_count_ = options_.workers > 0 ? options_.workers : ThreadPool::hardware_cores();
  // Workers x BLAS threads <= cores (see thread_pool.h): each job runs
  // serially; an OPENBLAS_NUM_THREADS in the environment is kept.
  lapack::set_blas_threads_by_policy(std::max(1, ThreadPool::hardware_cores() / workers_count_));

  JobTable::Limits limits;
  limits.retention_count = options_.result_retention_count;
  limits.retention_bytes = options_.result_retention_bytes;
  limits.retention_s = options_.result_retention_s;
  limits.id_memory = 10 * std::max<size_t>(1, options_.result_retention_count);
  table_ = std::make_unique<JobTable>(id_, journal_.get(), reserve_.get(), limits, &budgets_);
  queue_ = std::make_unique<FairQueue<JobTable::Key>>(options_.queue_capacity);

  // Discovery events reach the table and the writer registry, both made
  // before the participant so that none is missed.
  auto writers = std::make_shared<WriterPartitions>();
  dds::ParticipantOptions po;
  // A new client hears of this server at once, not at the next periodic
  // announcement (the Fast DDS 2.9 enable race, dds_support.cpp).
  po.answer_newcomers = true;
  po.user_data = dds::kServerUserData;
  JobTable* table = table_.get();
  const std::string id = id_;
  const double grace = options_.orphan_grace_s;
  po.on_peer = [table, id, grace](const std::string& guid, const std::string&, dds::PeerEvent event) {
    if (event == dds::PeerEvent::kLeft) return;  // a clean exit (--detach): its jobs go on
    const bool lost = event == dds::PeerEvent::kLost;
    const size_t jobs = table->writer_lost(guid, lost, std::chrono::steady_clock::now());
    if (jobs > 0 && lost) {
      std::cerr << "asered " << id << ": lost the client participant " << guid << " with " << jobs
                << " jobs in flight"
                << (grace > 0 ? "; they are cancelled in " + std::to_string(grace) + " s unless it returns" : "")
                << "\n";
    }
  };
  po.on_writer = [writers](const std::string& guid, const std::string& topic,
                           const std::vector<std::string>& partitions,
                           bool alive) { writers->on_writer(guid, topic, partitions, alive); };
  po.security = options_.security;
  participant_ = std::make_unique<dds::Participant>(options_.domain, options_.profile, id_, po);

  publisher_ = std::make_unique<Publisher>(*participant_, *table_, id_);
  peers_ = std::make_unique<Peers>(*participant_, id_, options_.announce_period_s);
  models_ = std::make_unique<ModelCache>(id_, options_.limits, options_.model_cache_bytes, journal_.get(), &budgets_);
  Intake::Context ic{id_, options_.limits, options_.orphan_grace_s, &budgets_};
  writers_registry_ = writers;
  intake_ = std::make_unique<Intake>(ic, *participant_, *writers, *table_, *publisher_, *peers_, *models_, *queue_);
  recovery_ = std::make_unique<Recovery>(id_, *participant_, *table_, *publisher_, *queue_);
  // Terminal jobs published again, the rest held, before any reader exists.
  if (journal_) journal_notes_.push_back(recovery_->replay(*journal_, *models_));

  server_listener_ = std::make_unique<dds::TakeAllListener<ase_wire::ServerAnnouncement>>(
      [this](ase_wire::ServerAnnouncement&& a, const fdds::SampleInfo& info) {
        peers_->heard(a, a.accepting());  // a sample with data: its writer is alive (client.cpp)
      });
  participant_->reader(dds::kTopicServer, server_listener_.get());
  intake_->start();
  Workers::Context wc{id_, workers_count_, options_.limits, options_.time_limit_s, options_.orphan_grace_s,
                      participant_.get(), peers_.get()};
  workers_ = std::make_unique<Workers>(wc, *table_, *publisher_, *models_, *queue_);
  workers_->start();
  recovery_->start(options_.recovery_hold_s);
  peers_->start([this] {
    Peers::Load load;
    load.workers = static_cast<uint32_t>(workers_count_);
    load.queue_depth = static_cast<uint32_t>(queue_->size());
    load.queue_capacity = static_cast<uint32_t>(queue_->capacity());
    load.running = static_cast<uint32_t>(table_->running());
    load.jobs_done = table_->ended();
    load.accepting = !stopped_.load();
    const Budget& b = budgets_.defaults();
    load.budget.queued(static_cast<uint32_t>(b.queued));
    load.budget.running(static_cast<uint32_t>(b.running));
    load.budget.model_bytes(b.model_bytes);
    load.budget.models(static_cast<uint32_t>(b.models));
    load.budget.results(static_cast<uint32_t>(b.results));
    load.budget.result_bytes(b.result_bytes);
    load.budget.rejections(static_cast<uint32_t>(b.rejections));
    load.budget.requests_per_s(b.requests_per_s);
    return load;
  });
}

ReductionServer::~ReductionServer() { stop(); }

void ReductionServer::stop() {
  if (stopped_.exchange(true)) return;
  // Intake first: later requests are answered "shutting down".
  intake_->stop();
  recovery_->stop();
  // Queued jobs end REJECTED, journalled; running ones are cancelled (or,
  // with --finish-on-stop, left to finish).
  publisher_->publish(table_->stop("server " + id_ + " shutting down", options_.finish_running_on_stop));
  queue_->drain();
  queue_->close();
  workers_->stop();
  models_->stop();
  peers_->stop();  // a last announcement: accepting = false
  // Let the final statuses and results reach their readers before teardown.
  publisher_->flush();
  peers_->flush();
  participant_->shutdown();
}

size_t ReductionServer::result_writers() const { return publisher_->result_writers(); }
size_t ReductionServer::cached_models() const { return models_->size(); }
uint64_t ReductionServer::foreign_samples() const { return intake_->foreign_samples(); }

}  // namespace ase::server
