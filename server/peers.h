#pragma once
// The other servers: this server's announcement on ase/server, the live
// servers it hears, and which of them takes a request that names none.
//
// Owns: the announcement writer and the peers' last announcements.
// Calls: dds::Participant. The load it announces is handed in (Load).
//
// Liveliness: the announcement's writer and readers use MANUAL_BY_TOPIC
// liveliness with the 4 s lease (dds_support.cpp, writer_qos): every
// announcement asserts its own writer only. With AUTOMATIC liveliness Fast
// DDS 2.9 asserts every automatic remote writer on any participant's WLP
// message (WLPListener::onNewCacheChangeAdded calls
// sub_liveliness_manager_->assert_liveliness(AUTOMATIC) for all of them),
// so a killed server stayed "alive" as long as any other participant lived,
// until its 20 s participant lease ran out.

#include <chrono>
#include <condition_variable>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ase.h"
#include "dds/dds_support.h"

namespace ase::server {

class Peers {
 public:
  using Clock = std::chrono::steady_clock;
  Peers(dds::Participant& participant, std::string server_id, double announce_period_s);
  ~Peers();

  struct Load {
    uint32_t workers = 0, queue_depth = 0, queue_capacity = 0, running = 0;
    uint64_t jobs_done = 0;
    bool accepting = true;
    ase_wire::AnalystBudget budget;
  };
  void announce(const Load& load);
  /// Announces `load()` every period on a thread of its own (nothing else
  /// runs there, so the 4 s lease never waits for a journal write or a
  /// publication), until stop(); stop() announces once more (not accepting).
  void start(std::function<Load()> load);
  void stop();
  /// An announcement heard (alive: its instance is alive and accepting).
  void heard(const ase_wire::ServerAnnouncement& a, bool alive);
  /// A request naming a target is taken by that server alone; one naming
  /// none by the live server with the smallest id.
  bool should_take(const ase_wire::JobRequest& r);
  /// Live servers other than this one (heard within the freshness window).
  size_t others_alive();
  /// A live server as its last announcement described it.
  struct Live {
    std::string id;
    uint32_t workers = 0, queue_depth = 0, running = 0;
    bool accepting = true;
    bool study_points = false;  ///< announces the "study-point" capability
  };
  /// Every live server (this one included), by id.
  std::vector<Live> live();
  void flush();

 private:
  dds::Participant& participant_;
  const std::string id_;
  const double period_s_;
  dds::fdds::DataWriter* writer_ = nullptr;
  std::mutex mu_;
  std::map<std::string, Clock::time_point> peers_;  // live servers, this one included
  std::map<std::string, Live> loads_;               // their last announcements
  std::function<Load()> load_;
  std::mutex thread_mu_;
  std::condition_variable thread_cv_;
  bool stop_ = false;
  std::thread thread_;
};

}  // namespace ase::server
