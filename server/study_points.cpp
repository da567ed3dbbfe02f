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

// What the readers heard, handed from the DDS threads to the coordinator.
struct Event {
  int index = -1;
  std::string server;
  ase_wire::JobState state = ase_wire::JOB_QUEUED;
  std::string message;
  std::shared_ptr<ase_wire::JobResult> result;  ///< terminal, from the result topic
};

struct Point {
  enum class Phase { kPending, kInFlight, kDone };
  Phase phase = Phase::kPending;
  std::string server;                 ///< where it is (in flight) or ran (done)
  std::set<std::string> tried;        ///< servers it was taken off (left, refused, cancelled)
  int attempts = 0;
  Clock::time_point submitted{}, not_before{};
  double elapsed_s = -1;              ///< done: from its request to its end
};

}  // namespace

struct StudyPoints::State {
  std::mutex mu;
  std::condition_variable cv;
  std::deque<Event> events;
};

StudyPoints::StudyPoints(dds::Participant& participant, Peers& peers, std::string server_id,
                         const ase_wire::JobRequest& study, bool recovered, double recovered_hold_s)
    : participant_(participant),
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
  const std::string partition = dds::client_partition(owner);
  const size_t N = ids.size();
  std::map<std::string, int> index;
  for (size_t k = 0; k < N; ++k) index[ids[k]] = static_cast<int>(k);
  auto index_of = [&](const std::string& job_id) -> int {
    const auto it = index.find(job_id);
    return it == index.end() ? -1 : it->second;
  };

  State state;
  // Samples this thread took itself (poll below), not the listener.
  static thread_local bool polling = false;
  size_t polled = 0;
  auto push = [&](Event&& e) {
    {
      std::lock_guard<std::mutex> lock(state.mu);
      if (polling) ++polled;
      state.events.push_back(std::move(e));
    }
    state.cv.notify_one();
  };
  dds::TakeAllListener<ase_wire::JobStatus> status_listener([&](ase_wire::JobStatus&& s, const fdds::SampleInfo&) {
    const int k = index_of(wire::text(s.job_id()));
    if (k < 0 || wire::text(s.client_id()) != owner) return;
    push(Event{k, wire::text(s.server_id()), s.state(), wire::text(s.message()), nullptr});
  });
  dds::TakeAllListener<ase_wire::JobResult> result_listener([&](ase_wire::JobResult&& r, const fdds::SampleInfo&) {
    const int k = index_of(wire::text(r.job_id()));
    if (k < 0 || wire::text(r.client_id()) != owner) return;
    Event e{k, wire::text(r.server_id()), r.state(), wire::text(r.message()), nullptr};
    e.result = std::make_shared<ase_wire::JobResult>(std::move(r));
    push(std::move(e));
  });
  // The DDS entities of this study, deleted on every way out (readers
  // first: no listener runs on the stack's state afterwards).
  struct Entities {
    dds::Participant& p;
    fdds::DataWriter *requests = nullptr, *cancels = nullptr;
    fdds::DataReader *statuses = nullptr, *results = nullptr;
    ~Entities() {
      if (statuses) p.delete_reader(statuses);
      if (results) p.delete_reader(results);
      if (cancels) p.delete_writer(cancels);
      if (requests) p.delete_writer(requests);
    }
  } dds_entities{participant_};
  dds_entities.statuses = participant_.reader(dds::kTopicStatus, &status_listener, partition);
  dds_entities.results = participant_.reader(dds::kTopicResult, &result_listener, partition);
  dds_entities.requests = participant_.writer(dds::kTopicRequest, nullptr, 1, partition);
  dds_entities.cancels = participant_.writer(dds::kTopicCancel, nullptr, 1, partition);

  // Results the coordinator was not told of. Measured before this guard:
  // in 3 of 9 runs of study_processes the coordinator never heard one or
  // two points (of 120, and of 3) that had SUCCEEDED on their servers
  // (`jobs` listed them so), neither their status nor their result, and the
  // study waited for good; in the one case looked into, the point had run
  // on the coordinator's own server (the same participant). The cause is
  // not established; with the guard, 3 runs of 3 passed, one of them after
  // a re-read that brought the missing check back (the poll took nothing). So the readers are also taken from here every 500 ms
  // (a sample left in a reader without a data-available call), and when a
  // point in flight has been silent for longer than a running job ever is
  // (its server republishes a running job's status every 0.5 s; queued
  // behind one job at most: 5 s plus 3 x the longest point so far) the
  // statuses and results are read again by new readers (the servers'
  // transient-local writers send what they hold). Both are logged, with
  // counts, at the end of the wave.
  auto poll = [&] {
    polling = true;
    status_listener.on_data_available(dds_entities.statuses);
    result_listener.on_data_available(dds_entities.results);
    polling = false;
  };
  size_t rereads = 0;
  std::vector<Clock::time_point> last_heard(N);
  double longest_s = 0;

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
  auto handle = [&](Event& e) {
    Point& p = points[e.index];
    if (p.phase == Point::Phase::kDone) return;  // its first result is the one kept
    last_heard[e.index] = Clock::now();
    if (e.result && e.state == ase_wire::JOB_SUCCEEDED) {
      release(p);
      p.elapsed_s = accept(e.index, *e.result, std::max(p.attempts, 1));
      longest_s = std::max(longest_s, p.elapsed_s);
      p.server = e.server;
      p.phase = Point::Phase::kDone;
      ++done;
      // Its request is answered: unregistered, as a client does at a terminal state.
      ase_wire::JobRequest key;
      key.job_id(ids[e.index]);
      key.client_id(owner);
      dds_entities.requests->unregister_instance(&key, fdds::HANDLE_NIL);
      return;
    }
    if (p.phase == Point::Phase::kPending && !recovered_) return;  // an old word from a server it left
    if (p.phase == Point::Phase::kInFlight && e.server != p.server) return;
    switch (e.state) {
      case ase_wire::JOB_QUEUED:
      case ase_wire::JOB_RUNNING:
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
          failure = "study " + study_id + ": " + names[e.index] + " failed on " + e.server + ": " + e.message;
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
    std::deque<Event> batch;
    {
      std::unique_lock<std::mutex> lock(state.mu);
      state.cv.wait_until(lock, until, [&] { return !state.events.empty(); });
      batch.swap(state.events);
    }
    for (Event& e : batch) handle(e);
  };
  auto cancel_in_flight = [&] {
    for (size_t k = 0; k < N; ++k) {
      if (points[k].phase != Point::Phase::kInFlight) continue;
      ase_wire::CancelRequest c;
      c.job_id(ids[k]);
      c.client_id(owner);
      dds::write_checked(dds_entities.cancels, &c, "study " + study_id + ": cancel " + ids[k],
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
        if (!dds::write_checked(dds_entities.requests, &r, "study " + study_id + ": point " + ids[k],
                                dds::WriteImportance::kMustArrive)) {
          p.not_before = now + std::chrono::milliseconds(200);
          continue;
        }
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
        poll();
        const auto silence = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(5.0 + 3 * longest_s));
        std::vector<std::string> silent;
        for (size_t k = 0; k < N; ++k) {
          if (points[k].phase == Point::Phase::kInFlight && now2 - last_heard[k] > silence) silent.push_back(ids[k]);
        }
        if (!silent.empty()) {
          ++rereads;
          std::cerr << "asered " << server_id_ << ": study " << study_id << ": " << silent.size()
                    << " point(s) in flight not heard of for " << std::chrono::duration<double>(silence).count()
                    << " s (" << silent.front() << (silent.size() > 1 ? ", ..." : "")
                    << "); reading the statuses and results again\n";
          participant_.delete_reader(dds_entities.statuses);
          dds_entities.statuses = nullptr;
          participant_.delete_reader(dds_entities.results);
          dds_entities.results = nullptr;
          dds_entities.statuses = participant_.reader(dds::kTopicStatus, &status_listener, partition);
          dds_entities.results = participant_.reader(dds::kTopicResult, &result_listener, partition);
          for (size_t k = 0; k < N; ++k) {
            if (points[k].phase == Point::Phase::kInFlight) last_heard[k] = now2;
          }
        }
      }
    }
    if (polled > 0 || rereads > 0) {
      std::cerr << "asered " << server_id_ << ": study " << study_id << ": " << what << ": " << polled
                << " sample(s) taken by the poll, not the listener; statuses and results read again " << rereads
                << " time(s)\n";
    }
  } catch (...) {
    cancel_in_flight();
    throw;
  }
}

}  // namespace ase::server
