#include "study_points.h"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <iomanip>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>

#include "core/errors.h"
#include "wire/convert.h"
#include "wire/text.h"

namespace ase::server {

namespace fdds = eprosima::fastdds::dds;
using Clock = std::chrono::steady_clock;

std::string study_point_id(const std::string& study_id, int index, char tag) {
  const std::string id = study_id + "." + tag + std::to_string(index);
  if (id.size() > MAX_ID_LENGTH) {
    throw InvalidInput("study " + study_id + ": its point ids would exceed " + std::to_string(MAX_ID_LENGTH) +
                       " characters; use a shorter job id");
  }
  return id;
}

namespace {

// Whether a job id is a study's point, check, sweep or design
// ("<study id>.<p|c|a|s><k>", study_point_id): the ids the hub remembers.
bool is_study_job_id(const std::string& id) {
  const size_t dot = id.rfind('.');
  if (dot == std::string::npos || dot == 0 || dot + 2 >= id.size()) return false;
  const char tag = id[dot + 1];
  if (tag != 'p' && tag != 'c' && tag != 'a' && tag != 's') return false;
  return std::all_of(id.begin() + static_cast<std::ptrdiff_t>(dot + 2), id.end(),
                     [](char c) { return c >= '0' && c <= '9'; });
}

// Samples taken by StudyHub::poll on this thread (not by a listener).
thread_local size_t* t_poll_counter = nullptr;

struct Point {
  enum class Phase { kPending, kInFlight, kDone };
  Phase phase = Phase::kPending;
  std::string server;                 ///< where it is (in flight) or ran (done)
  std::set<std::string> tried;        ///< servers it was taken off (left, refused, cancelled, silent)
  int attempts = 0;
  /// Its server has said QUEUED (and not RUNNING since): it waits its turn
  /// there, behind any analyst's jobs, and is not heard of meanwhile.
  bool queued = false;
  Clock::time_point submitted{}, not_before{};
  double elapsed_s = -1;              ///< done: from its request to its end
};

}  // namespace

struct StudyHub::Channel {
  std::unique_ptr<dds::TakeAllListener<ase_wire::JobStatus>> status_listener;
  std::unique_ptr<dds::TakeAllListener<ase_wire::JobResult>> result_listener;
  fdds::DataReader* statuses = nullptr;
  fdds::DataReader* results = nullptr;
  fdds::DataWriter* requests = nullptr;
  fdds::DataWriter* cancels = nullptr;
};

StudyHub::StudyHub(dds::Participant& participant) : participant_(participant) {}

StudyHub::~StudyHub() {
  // After the participant's shutdown (ReductionServer::stop) these are
  // gone already and delete_* does nothing; otherwise the readers go before
  // their listeners.
  for (auto& [owner, c] : channels_) {
    if (c->statuses) participant_.delete_reader(c->statuses);
    if (c->results) participant_.delete_reader(c->results);
    if (c->requests) participant_.delete_writer(c->requests);
    if (c->cancels) participant_.delete_writer(c->cancels);
  }
}

StudyHub::Channel& StudyHub::channel(const std::string& owner) {
  // Made with make_mu_ held, not mu_: creating a reader matches this
  // server's own writers, whose writes hold their locks while delivering to
  // the hub's listeners (which take mu_).
  std::lock_guard<std::mutex> make(make_mu_);
  {
    std::lock_guard<std::mutex> lock(mu_);
    const auto it = channels_.find(owner);
    if (it != channels_.end()) return *it->second;
  }
  auto c = std::make_unique<Channel>();
  c->status_listener = std::make_unique<dds::TakeAllListener<ase_wire::JobStatus>>(
      [this, owner](ase_wire::JobStatus&& st, const fdds::SampleInfo&) {
        if (t_poll_counter) ++*t_poll_counter;
        if (wire::text(st.client_id()) != owner) return;
        dispatch(owner, StudyEvent{wire::text(st.job_id()), wire::text(st.server_id()), st.state(),
                                   wire::text(st.message()), nullptr});
      });
  c->result_listener = std::make_unique<dds::TakeAllListener<ase_wire::JobResult>>(
      [this, owner](ase_wire::JobResult&& r, const fdds::SampleInfo&) {
        if (t_poll_counter) ++*t_poll_counter;
        if (wire::text(r.client_id()) != owner) return;
        const std::string jid = wire::text(r.job_id());
        if (!is_study_job_id(jid)) return;  // not a study's: not copied
        StudyEvent e{jid, wire::text(r.server_id()), r.state(), wire::text(r.message()), nullptr};
        e.result = std::make_shared<const ase_wire::JobResult>(std::move(r));
        dispatch(owner, std::move(e));
      });
  const std::string partition = dds::client_partition(owner);
  c->requests = participant_.writer(dds::kTopicRequest, nullptr, 1, partition);
  c->cancels = participant_.writer(dds::kTopicCancel, nullptr, 1, partition);
  c->statuses = participant_.reader(dds::kTopicStatus, c->status_listener.get(), partition);
  c->results = participant_.reader(dds::kTopicResult, c->result_listener.get(), partition);
  std::lock_guard<std::mutex> lock(mu_);
  return *channels_.emplace(owner, std::move(c)).first->second;
}

std::unique_ptr<StudyHub::Subscription> StudyHub::subscribe(const std::string& owner,
                                                            const std::vector<std::string>& ids, Sink sink) {
  std::unique_ptr<Subscription> sub(new Subscription(*this, owner, ids));
  {
    std::lock_guard<std::mutex> lock(mu_);
    for (const std::string& id : ids) sinks_[{owner, id}] = sink;
    for (const std::string& id : ids) {
      const auto it = remembered_.find({owner, id});
      if (it == remembered_.end()) continue;
      for (StudyEvent& e : it->second) sink(std::move(e));
      remembered_.erase(it);
    }
  }
  // After the sinks: a sample that comes as the readers are made finds its sink.
  channel(owner);
  return sub;
}

StudyHub::Subscription::~Subscription() { hub_.unsubscribe(owner_, ids_); }

void StudyHub::unsubscribe(const std::string& owner, const std::vector<std::string>& ids) {
  std::lock_guard<std::mutex> lock(mu_);
  for (const std::string& id : ids) sinks_.erase({owner, id});
}

fdds::DataWriter* StudyHub::requests(const std::string& owner) { return channel(owner).requests; }

fdds::DataWriter* StudyHub::cancels(const std::string& owner) { return channel(owner).cancels; }

size_t StudyHub::poll(const std::string& owner) {
  // With no lock of the hub held (the listeners dispatch under mu_, from
  // DDS threads too); a channel lives as long as the hub.
  Channel& c = channel(owner);
  size_t taken = 0;
  t_poll_counter = &taken;
  c.status_listener->on_data_available(c.statuses);
  c.result_listener->on_data_available(c.results);
  t_poll_counter = nullptr;
  return taken;
}

void StudyHub::local(const ase_wire::JobStatus& status, const std::shared_ptr<const ase_wire::JobResult>& result) {
  const std::string owner = wire::text(status.client_id()), jid = wire::text(status.job_id());
  if (!is_study_job_id(jid)) return;
  if (result) {
    dispatch(owner, StudyEvent{jid, wire::text(result->server_id()), result->state(), wire::text(result->message()),
                               result});
  }
  dispatch(owner, StudyEvent{jid, wire::text(status.server_id()), status.state(), wire::text(status.message()),
                             nullptr});
}

void StudyHub::dispatch(const std::string& owner, StudyEvent&& e) {
  std::lock_guard<std::mutex> lock(mu_);
  const std::pair<std::string, std::string> key{owner, e.job_id};
  const auto it = sinks_.find(key);
  if (it != sinks_.end()) {
    it->second(std::move(e));
    return;
  }
  if (!is_study_job_id(e.job_id)) return;
  if (ours_ && !ours_(owner, e.job_id.substr(0, e.job_id.rfind('.')))) return;
  // Remembered: the last status and the last result of the id.
  auto [r, fresh] = remembered_.try_emplace(key);
  if (fresh) {
    remembered_order_.push_back(key);
    while (remembered_order_.size() > kRemembered) {
      remembered_.erase(remembered_order_.front());
      remembered_order_.pop_front();
    }
  }
  std::vector<StudyEvent>& held = remembered_[key];
  const bool is_result = e.result != nullptr;
  held.erase(std::remove_if(held.begin(), held.end(),
                            [&](const StudyEvent& x) { return (x.result != nullptr) == is_result; }),
             held.end());
  held.push_back(std::move(e));
}

size_t StudyHub::remembered() const {
  std::lock_guard<std::mutex> lock(mu_);
  return remembered_.size();
}

struct StudyPoints::State {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<StudyEvent> events;
};

StudyPoints::StudyPoints(StudyHub& hub, Peers& peers, std::string server_id, const ase_wire::JobRequest& study,
                         bool recovered, double recovered_hold_s)
    : hub_(hub),
      peers_(peers),
      server_id_(std::move(server_id)),
      study_(study),
      recovered_(recovered),
      recovered_hold_s_(recovered_hold_s) {}

StudyPoints::~StudyPoints() = default;

std::vector<StudyPointResult> StudyPoints::run_points(const AseModel& /*model: inline in the request*/,
                                                      const StudyJob& job, const JobControl* ctl) {
  const std::string study_id = wire::text(study_.job_id());
  const size_t Nv = job.values.size(), N = Nv * (job.mach_models.size() + 1);
  std::vector<std::string> ids, names;
  for (size_t k = 0; k < N; ++k) {
    ids.push_back(study_point_id(study_id, static_cast<int>(k)));
    names.push_back("point " + std::to_string(k + 1) + " (" +
                    (job.mach.size() > 1 ? "Mach " + std::to_string(job.mach.at(k / Nv)) + ", " : std::string()) +
                    to_string(job.variable) + " = " + std::to_string(job.values[k % Nv]) + ")");
  }
  std::vector<StudyPointResult> out(N);
  run_wave(
      "points", ids, names,
      [&](size_t k) {
        return wire::study_point_request(study_, ids[k], static_cast<int>(k), job.values[k % Nv], static_cast<int>(k / Nv));
      },
      [&](size_t k, const ase_wire::JobResult& w, int attempts) {
        StudyPointResult r = wire::study_point_from_wire(w);
        if (r.index != static_cast<int>(k)) throw NumericalError("study: " + ids[k] + " answered for point " + std::to_string(r.index));
        r.attempts = attempts;
        out[k] = std::move(r);
        return out[k].elapsed_s;
      },
      ctl, 0.0, 0.6);
  return out;
}

namespace {

// The result of an analyze or synthesize point: its document, with where it
// ran. @throws NumericalError when it is not a `kind` document.
nlohmann::json point_document(const ase_wire::JobResult& w, const std::string& id, const char* kind, int attempts) {
  nlohmann::json doc = nlohmann::json::parse(w.document(), nullptr, false);
  if (doc.is_discarded() || doc.value("job", "") != kind) {
    throw NumericalError("study: " + id + " did not answer with a document of kind " + std::string(kind));
  }
  doc["server"] = wire::text(w.server_id());
  doc["job_id"] = id;
  doc["attempts"] = attempts;
  return doc;
}

}  // namespace

std::vector<nlohmann::json> StudyPoints::run_analyses(const std::vector<const AseModel*>& models,
                                                      const StudyJob& job, const FlutterOptions& sweep,
                                                      const JobControl* ctl) {
  const std::string study_id = wire::text(study_.job_id());
  std::vector<std::string> ids, names;
  for (size_t k = 0; k < models.size(); ++k) {
    // ".a<k>": apart from the points of the family such a study may also have
    ids.push_back(study_point_id(study_id, static_cast<int>(k), 'a'));
    names.push_back("the flutter sweep at Mach " + std::to_string(job.mach.at(k)));
  }
  std::vector<nlohmann::json> out(models.size());
  run_wave(
      "points", ids, names,
      [&](size_t k) { return wire::study_analyze_request(study_, ids[k], static_cast<int>(k), sweep); },
      [&](size_t k, const ase_wire::JobResult& w, int attempts) {
        out[k] = point_document(w, ids[k], "analyze", attempts);
        return w.elapsed_s();
      },
      ctl, 0.0, 0.95);
  return out;
}

std::vector<nlohmann::json> StudyPoints::run_syntheses(const AseModel& /*model: inline in the request*/,
                                                       const StudyJob& job, const JobControl* ctl) {
  const std::string study_id = wire::text(study_.job_id());
  std::vector<std::string> ids, names;
  for (size_t k = 0; k < job.values.size(); ++k) {
    ids.push_back(study_point_id(study_id, static_cast<int>(k), 's'));
    names.push_back("the synthesis at q = " + std::to_string(job.values[k]));
  }
  std::vector<nlohmann::json> out(job.values.size());
  run_wave(
      "points", ids, names,
      [&](size_t k) { return wire::study_synthesize_request(study_, ids[k], static_cast<int>(k), job.values[k]); },
      [&](size_t k, const ase_wire::JobResult& w, int attempts) {
        out[k] = point_document(w, ids[k], "synthesize", attempts);
        return w.elapsed_s();
      },
      ctl, 0.0, 0.95);
  return out;
}

std::vector<StudyCheckResult> StudyPoints::run_checks(const AseModel& /*model*/, const StudyJob& job,
                                                      const std::vector<StudyCheckTask>& tasks,
                                                      const JobControl* ctl) {
  const std::string study_id = wire::text(study_.job_id());
  std::vector<std::string> ids, names;
  for (const StudyCheckTask& t : tasks) {
    ids.push_back(study_point_id(study_id, t.index, 'c'));
    names.push_back("check " + std::to_string(t.index + 1) + " (" +
                    (job.mach.size() > 1 ? "Mach " + std::to_string(job.mach.at(static_cast<size_t>(t.mach_index))) + ", "
                                         : std::string()) +
                    to_string(job.variable) + " = " + std::to_string(t.value) + ")");
  }
  std::vector<StudyCheckResult> out(tasks.size());
  run_wave(
      "checks", ids, names, [&](size_t k) { return wire::study_check_request(study_, ids[k], tasks[k]); },
      [&](size_t k, const ase_wire::JobResult& w, int attempts) {
        StudyCheckResult r = wire::study_check_from_wire(w);
        if (r.index != tasks[k].index) throw NumericalError("study: " + ids[k] + " answered for check " + std::to_string(r.index));
        r.attempts = attempts;
        out[k] = std::move(r);
        return out[k].elapsed_s;
      },
      ctl, 0.6, 0.95);
  return out;
}

void StudyPoints::run_wave(const std::string& what, const std::vector<std::string>& ids,
                           const std::vector<std::string>& names,
                           const std::function<ase_wire::JobRequest(size_t)>& request,
                           const std::function<double(size_t, const ase_wire::JobResult&, int)>& accept,
                           const JobControl* ctl, double progress_from, double progress_to) {
  const std::string study_id = wire::text(study_.job_id());
  const std::string owner = wire::text(study_.client_id());
  const size_t N = ids.size();
  std::map<std::string, int> index;
  for (size_t k = 0; k < N; ++k) index[ids[k]] = static_cast<int>(k);
  auto index_of = [&](const std::string& job_id) -> int {
    const auto it = index.find(job_id);
    return it == index.end() ? -1 : it->second;
  };

  State state;
  std::vector<Clock::time_point> last_heard(N);
  double longest_s = 0;
  size_t polled = 0, silences = 0;
  auto push = [&](StudyEvent&& e) {
    {
      std::lock_guard<std::mutex> lock(state.mu);
      state.events.push_back(std::move(e));
    }
    state.cv.notify_one();
  };
  // Events for the wave's ids until it ends (on every way out: the
  // subscription's destructor). The owner's readers and writers are the
  // hub's, shared with every other wave of the owner's studies.
  const std::unique_ptr<StudyHub::Subscription> subscription = hub_.subscribe(owner, ids, push);
  fdds::DataWriter* const requests = hub_.requests(owner);
  fdds::DataWriter* const cancels = hub_.cancels(owner);
  // A request this wave wrote and has not unregistered: unregistered when
  // the point ends or the wave does (as a client does at a terminal state;
  // a wave's own writer used to do it by its deletion).
  std::vector<bool> registered(N, false);
  auto unregister = [&](size_t k) {
    if (!registered[k]) return;
    registered[k] = false;
    ase_wire::JobRequest key;
    key.job_id(ids[k]);
    key.client_id(owner);
    requests->unregister_instance(&key, fdds::HANDLE_NIL);
  };
  struct UnregisterAll {
    std::function<void()> f;
    ~UnregisterAll() { f(); }
  } unregister_all{[&] {
    for (size_t k = 0; k < N; ++k) unregister(k);
  }};

  std::vector<Point> points(N);
  size_t done = 0;
  std::map<std::string, int> in_flight;  // server -> this study's points there
  std::string failure;
  auto release = [&](Point& p) {
    if (p.phase == Point::Phase::kInFlight && in_flight[p.server] > 0) --in_flight[p.server];
  };
  auto requeue = [&](Point& p, const std::string& why_server, Clock::duration delay) {
    release(p);
    p.tried.insert(why_server);
    p.phase = Point::Phase::kPending;
    p.not_before = Clock::now() + delay;
    if (p.attempts >= kMaxAttempts && failure.empty()) {
      failure = "study " + study_id + ": " + names[&p - points.data()] + " was tried " + std::to_string(p.attempts) +
                " times without a result";
    }
  };
  auto handle = [&](StudyEvent& e) {
    const int at = index_of(e.job_id);
    if (at < 0) return;
    Point& p = points[at];
    if (p.phase == Point::Phase::kDone) return;  // its first result is the one kept
    last_heard[at] = Clock::now();
    if (e.result && e.state == ase_wire::JOB_SUCCEEDED) {
      release(p);
      p.elapsed_s = accept(at, *e.result, std::max(p.attempts, 1));
      longest_s = std::max(longest_s, p.elapsed_s);
      p.server = e.server;
      p.phase = Point::Phase::kDone;
      ++done;
      unregister(at);  // its request is answered
      return;
    }
    if (p.phase == Point::Phase::kPending && !recovered_) return;  // an old word from a server it left
    if (p.phase == Point::Phase::kInFlight && e.server != p.server) return;
    switch (e.state) {
      case ase_wire::JOB_QUEUED:
      case ase_wire::JOB_RUNNING:
        p.queued = e.state == ase_wire::JOB_QUEUED;
        if (p.phase == Point::Phase::kPending) {
          // Heard while listening after a recovery: it is there already.
          p.phase = Point::Phase::kInFlight;
          p.server = e.server;
          p.attempts = std::max(p.attempts, 1);
          ++in_flight[p.server];
        }
        break;
      case ase_wire::JOB_FAILED:
        if (failure.empty()) {
          failure = "study " + study_id + ": " + names[at] + " failed on " + e.server + ": " + e.message;
        }
        break;
      case ase_wire::JOB_REJECTED:
      case ase_wire::JOB_CANCELLED:
        if (p.phase == Point::Phase::kInFlight) requeue(p, e.server, std::chrono::milliseconds(200));
        break;
      default:
        break;
    }
  };
  auto drain = [&](Clock::time_point until) {
    std::deque<StudyEvent> batch;
    {
      std::unique_lock<std::mutex> lock(state.mu);
      state.cv.wait_until(lock, until, [&] { return !state.events.empty(); });
      batch.swap(state.events);
    }
    for (StudyEvent& e : batch) handle(e);
  };
  auto cancel_in_flight = [&] {
    for (size_t k = 0; k < N; ++k) {
      if (points[k].phase != Point::Phase::kInFlight) continue;
      ase_wire::CancelRequest c;
      c.job_id(ids[k]);
      c.client_id(owner);
      dds::write_checked(cancels, &c, "study " + study_id + ": cancel " + ids[k],
                         dds::WriteImportance::kMustArrive);
    }
  };

  if (recovered_) {
    // What the other servers still hold of this study's points.
    const auto until = Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(recovered_hold_s_));
    while (Clock::now() < until) drain(until);
  }
  auto last_report = Clock::now() - std::chrono::seconds(1);
  auto last_poll = Clock::now();
  try {
    while (done < N) {
      if (ctl) ctl->check(what == "points" ? "study: points" : "study: checks");
      if (!failure.empty()) throw InvalidInput(failure);
      const std::vector<Peers::Live> live = peers_.live();
      std::map<std::string, const Peers::Live*> by_id;
      for (const Peers::Live& l : live) by_id[l.id] = &l;
      // A point whose server left goes elsewhere.
      for (Point& p : points) {
        if (p.phase == Point::Phase::kInFlight && by_id.count(p.server) == 0) requeue(p, p.server, Clock::duration::zero());
      }
      if (!failure.empty()) throw InvalidInput(failure);
      // Submit pending points to the servers with free slots.
      const auto now = Clock::now();
      for (size_t k = 0; k < N; ++k) {
        Point& p = points[k];
        if (p.phase != Point::Phase::kPending || p.not_before > now) continue;
        const Peers::Live* best = nullptr;
        int best_free = 0;
        for (const Peers::Live& l : live) {
          if (!l.accepting || !l.study_points) continue;
          const int free = static_cast<int>(std::max<uint32_t>(l.workers, 1)) + 1 - in_flight[l.id];
          if (free <= 0) continue;
          // Servers the point was taken off come last.
          const bool tried = p.tried.count(l.id) > 0;
          const bool best_tried = best && p.tried.count(best->id) > 0;
          if (!best || (best_tried && !tried) ||
              (tried == best_tried && (free > best_free || (free == best_free && l.queue_depth < best->queue_depth)))) {
            best = &l;
            best_free = free;
          }
        }
        if (!best) break;  // every slot taken: wait for an answer
        ase_wire::JobRequest r = request(k);
        r.target_server(best->id);
        if (!dds::write_checked(requests, &r, "study " + study_id + ": point " + ids[k],
                                dds::WriteImportance::kMustArrive)) {
          p.not_before = now + std::chrono::milliseconds(200);
          continue;
        }
        registered[k] = true;
        p.queued = false;
        p.phase = Point::Phase::kInFlight;
        p.server = best->id;
        p.submitted = now;
        last_heard[k] = now;
        ++p.attempts;
        ++in_flight[best->id];
      }
      if (ctl && Clock::now() - last_report > std::chrono::milliseconds(200)) {
        last_report = Clock::now();
        std::set<std::string> servers;
        const Point* slowest = nullptr;
        for (const Point& p : points) {
          if (p.phase != Point::Phase::kPending) servers.insert(p.server);
          if (p.phase == Point::Phase::kDone && (!slowest || p.elapsed_s > slowest->elapsed_s)) slowest = &p;
        }
        std::ostringstream stage;
        stage << what << " " << done << " / " << N << " done on " << servers.size() << " server"
              << (servers.size() == 1 ? "" : "s");
        if (slowest) {
          stage << "; slowest " << names[slowest - points.data()] << ": " << std::fixed << std::setprecision(2)
                << slowest->elapsed_s << " s on " << slowest->server;
        }
        ctl->report(progress_from + (progress_to - progress_from) * done / N, stage.str());
      }
      drain(Clock::now() + std::chrono::milliseconds(50));
      const auto now2 = Clock::now();
      if (now2 - last_poll > std::chrono::milliseconds(500)) {
        last_poll = now2;
        polled += hub_.poll(owner);
        // A point in flight that is running, or was never acknowledged,
        // and is silent for longer than a running job ever is (its server
        // republishes a running job's status every 0.5 s; the bound: 5 s
        // plus 3 x the longest point so far) goes to another server as if
        // its server had left: its server, if it still has it, hands it
        // over when it hears the new target (intake.cpp), so it runs to one
        // result. A point its server has queued is left there (it waits for
        // its turn behind any analyst's jobs, and its server's death is
        // seen by its announcement). A point that ran here is heard in
        // process (StudyHub::local); with no other server to take it, it
        // waits.
        const auto silence = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(5.0 + 3 * longest_s));
        for (size_t k = 0; k < N; ++k) {
          Point& p = points[k];
          if (p.phase != Point::Phase::kInFlight || p.queued || now2 - last_heard[k] <= silence) continue;
          last_heard[k] = now2;
          const bool elsewhere = std::any_of(live.begin(), live.end(), [&](const Peers::Live& l) {
            return l.accepting && l.study_points && l.id != p.server && p.tried.count(l.id) == 0;
          });
          ++silences;
          std::cerr << "asered " << server_id_ << ": study " << study_id << ": " << ids[k] << " on " << p.server
                    << " not heard of for " << std::chrono::duration<double>(silence).count() << " s; "
                    << (elsewhere ? "submitted to another server" : "no other server to take it: waiting") << "\n";
          if (elsewhere) requeue(p, p.server, Clock::duration::zero());
        }
      }
    }
    if (polled > 0 || silences > 0) {
      std::cerr << "asered " << server_id_ << ": study " << study_id << ": " << what << ": " << polled
                << " sample(s) taken by the poll, not the listener; " << silences << " silent point(s)\n";
    }
  } catch (...) {
    cancel_in_flight();
    throw;
  }
}

}  // namespace ase::server
