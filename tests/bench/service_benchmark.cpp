// Service benchmark (a program that prints a table; not a timed test):
//   service_benchmark ASERED_PATH [domain]
// Starts asered as a separate process on a loopback-only domain and measures
//  1. round trip submit -> result for the 3-state example through ase::Client
//     (median and 99th percentile over 200 jobs, sequential);
//  2. jobs per second with 4 concurrent clients on small models, for asered
//     --workers 1 and --workers 2 (scaling up to the 2 cores);
//  3. time to publish a 2000-state dense model until the server acknowledged it;
//  4. asered's resident memory with 50 cached 200-state models;
//  5. a one-job command as a user runs it: the whole `ase-client reduce`
//     process (examples/hammerand3.json, order 2) against a running server
//     (p50 / p99 / worst of 100), again once the server retains 300 results
//     of 10 other analysts (of 30), and with --embedded (of 30); ase-client
//     from the directory of ASERED_PATH, the example from ASE_SOURCE_DIR;
//  6. the job journal (--state-dir): a request's acknowledgment and jobs/s
//     without and with it, the start of a server that reads 1000 retained
//     results back, and the journal's size (run before 5, which drops the
//     profile file);
//  7. DDS Security (a keystore made by deploy/security/keystore.sh in a
//     temporary folder): the round trip of 1 and the publication of 3,
//     without and with security in the same run, and how long 1, 4 and 16
//     analysts starting at once take until each sees the server.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <thread>

#include "support/proc.h"
#include <vector>

#include "client.h"
#include "support/test_models.h"

extern char** environ;

namespace {

using Clock = std::chrono::steady_clock;
using namespace std::chrono_literals;

pid_t start_server(const std::string& path, int domain, int workers, const std::string& id,
                   const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args = {path, "--domain", std::to_string(domain), "--workers",
                                   std::to_string(workers), "--id", id, "--queue", "10000"};
  args.insert(args.end(), extra.begin(), extra.end());
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, path.c_str(), nullptr, nullptr, argv.data(), environ) != 0) {
    std::perror("posix_spawn");
    std::exit(1);
  }
  return pid;
}

void stop_server(pid_t pid) {
  kill(pid, SIGTERM);
  int status = 0;
  waitpid(pid, &status, 0);
}

using ase::test::rss_kib;

ase::JobSpec small_job() {
  ase::JobSpec s;
  s.kind = ase_wire::JOB_REDUCE;
  s.model = ase::test::hammerand3();
  s.reduce.options.order = 2;
  s.reduce.options.alpha = 1000;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: service_benchmark ASERED_PATH [domain]\n");
    return 2;
  }
  const std::string asered = argv[1];
  const int domain = argc > 2 ? std::atoi(argv[2]) : 178;
  std::printf("| measurement | value |\n|---|---|\n");

  // 1. Round trip.
  {
    const pid_t srv = start_server(asered, domain, 2, "bench-rt");
    ase::Client c({domain, "", "bench-rt-client", ""});
    c.servers(10s);
    const ase::JobSpec spec = small_job();
    for (int i = 0; i < 10; ++i) c.wait(c.submit(spec, 10s), 30s);  // warm up
    std::vector<double> ms;
    for (int i = 0; i < 200; ++i) {
      const auto t0 = Clock::now();
      const auto out = c.wait(c.submit(spec, 10s), 30s);
      ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      if (!out || !out->succeeded()) std::fprintf(stderr, "job failed\n");
    }
    std::sort(ms.begin(), ms.end());
    std::printf("| round trip, 3-state reduce, median of 200 | %.2f ms |\n", ms[ms.size() / 2]);
    std::printf("| round trip, 3-state reduce, 99th percentile | %.2f ms |\n",
                ms[static_cast<size_t>(0.99 * ms.size()) - 1]);

    // 3. A 2000-state model.
    const ase::StateSpace big = ase::test::random_stable_system(2000, 2, 2, 1);
    const auto t0 = Clock::now();
    c.publish_model(big, "bench-big");
    std::printf("| publish a 2000-state dense model (32 MB) until acknowledged | %.0f ms |\n",
                std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
    stop_server(srv);
  }
  // 2. Throughput with 4 clients.
  const ase::StateSpace tp_model = ase::test::random_stable_system(60, 2, 2, 3);
  const int per_client = 40;
  const auto jobs_per_s = [&] {
    std::vector<std::thread> threads;
    const auto t0 = Clock::now();
    for (int k = 0; k < 4; ++k) {
      threads.emplace_back([&, k] {
        ase::Client c({domain, "", "bench-tp-" + std::to_string(k), ""});
        c.servers(10s);
        ase::JobSpec spec;
        spec.kind = ase_wire::JOB_REDUCE;
        spec.model = tp_model;
        spec.reduce.options.order = 10;
        std::vector<std::string> jobs;
        for (int i = 0; i < per_client; ++i) jobs.push_back(c.submit(spec, 10s));
        for (const auto& j : jobs) c.wait(j, 120s);
      });
    }
    for (auto& t : threads) t.join();
    return 4 * per_client / std::chrono::duration<double>(Clock::now() - t0).count();
  };
  for (int workers : {1, 2}) {
    const pid_t srv = start_server(asered, domain, workers, "bench-tp");
    const double rate = jobs_per_s();
    std::printf("| jobs/s, 4 clients x %d jobs, 60-state reduce, --workers %d | %.1f |\n", per_client,
                workers, rate);
    stop_server(srv);
  }
  // 4. Memory with 50 cached models.
  {
    const pid_t srv = start_server(asered, domain, 2, "bench-mem");
    ase::Client c({domain, "", "bench-mem-client", ""});
    c.servers(10s);
    std::this_thread::sleep_for(500ms);
    const long before = rss_kib(srv);
    for (int i = 0; i < 50; ++i)
      c.publish_model(ase::test::random_stable_system(200, 2, 2, 100 + i), "m" + std::to_string(i));
    std::this_thread::sleep_for(500ms);
    std::printf("| asered RSS idle / with 50 cached 200-state models (16 MB of matrices) | %ld / %ld MiB |\n",
                before / 1024, rss_kib(srv) / 1024);
    stop_server(srv);
  }
  // 6. The job journal (--state-dir): how long a request takes to be
  //    acknowledged (its first status) and jobs/s, without and with it; a
  //    restart that reads 1000 retained results back; the journal's size.
  {
    char tmpl[] = "/tmp/ase-bench-journal-XXXXXX";
    const std::string state = mkdtemp(tmpl);
    for (bool journal : {false, true}) {
      const std::vector<std::string> extra =
          journal ? std::vector<std::string>{"--state-dir", state} : std::vector<std::string>{};
      const pid_t srv = start_server(asered, domain, 2, "bench-j", extra);
      std::vector<double> ms;
      {
        ase::Client c({domain, "", "bench-j-client", ""});
        c.servers(10s);
        const ase::JobSpec spec = small_job();
        for (int i = 0; i < 10; ++i) c.wait(c.submit(spec, 10s), 30s);
        for (int i = 0; i < 200; ++i) {
          const auto t0 = Clock::now();
          const std::string job = c.submit(spec, 10s);
          c.status(job, 10s);
          ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          c.wait(job, 30s);
        }
      }
      std::sort(ms.begin(), ms.end());
      const double rate = jobs_per_s();
      std::printf("| request to its first status, median of 200, journal %s | %.2f ms |\n", journal ? "on" : "off",
                  ms[ms.size() / 2]);
      std::printf("| jobs/s, 4 clients x %d jobs, --workers 2, journal %s | %.1f |\n", per_client,
                  journal ? "on" : "off", rate);
      stop_server(srv);
    }
    // 1000 more results of 10 clients; the server's retention keeps the
    // newest 1000 of the 1370 it has run on this journal.
    {
      const pid_t srv = start_server(asered, domain, 2, "bench-j", {"--state-dir", state});
      std::vector<std::thread> threads;
      for (int k = 0; k < 10; ++k) {
        threads.emplace_back([&, k] {
          ase::Client c({domain, "", "bench-r-" + std::to_string(k), ""});
          c.servers(10s);
          const ase::JobSpec spec = small_job();
          for (int i = 0; i < 100; ++i) c.wait(c.submit(spec, 10s), 30s);
        });
      }
      for (auto& t : threads) t.join();
      std::this_thread::sleep_for(300ms);  // the watchdog applies the retention every 100 ms
      stop_server(srv);
    }
    uint64_t bytes = 0;
    for (const char* f : {"/asered.db", "/asered.db-wal"}) {
      std::ifstream in(state + f, std::ios::binary | std::ios::ate);
      if (in) bytes += static_cast<uint64_t>(in.tellg());
    }
    for (bool journal : {false, true}) {
      std::vector<double> ms;
      for (int i = 0; i < 5; ++i) {
        const auto t0 = Clock::now();
        const pid_t srv = start_server(asered, domain, 2, "bench-j",
                                       journal ? std::vector<std::string>{"--state-dir", state}
                                               : std::vector<std::string>{});
        {
          ase::Client c({domain, "", "bench-j-probe", ""});
          c.servers(30s);
          ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        stop_server(srv);
      }
      std::sort(ms.begin(), ms.end());
      std::printf("| start until a client sees the server, %s, median / worst of 5 | %.0f / %.0f ms |\n",
                  journal ? "reading 1000 retained results back" : "no journal", ms[2], ms[4]);
    }
    std::printf("| journal on disk with 1000 retained 3-state reduce results | %.1f MiB (%.1f KiB each) |\n",
                bytes / 1048576.0, bytes / 1024.0 / 1000);
    std::error_code ec;
    std::filesystem::remove_all(state, ec);
  }
  // 5. The whole command line, as a user runs it: a fresh process per
  //    command, the built-in loopback configuration (no profile file), the
  //    same client id every time (history accumulates as for a real user).
  {
    const std::string dir = asered.substr(0, asered.find_last_of('/') + 1);
    const std::string client = dir + "ase-client";
    const std::string model = std::string(ASE_SOURCE_DIR) + "/examples/hammerand3.json";
    unsetenv("FASTRTPS_DEFAULT_PROFILES_FILE");
    const pid_t srv = start_server(asered, domain, 2, "bench-cli");
    std::this_thread::sleep_for(1s);
    struct Stats {
      double p50, p99, worst;
    };
    const auto run = [&](const std::vector<std::string>& extra, int count) {
      std::vector<double> s;
      for (int i = 0; i < count; ++i) {
        std::vector<std::string> args = {client, "--domain", std::to_string(domain), "--client-id", "bench-user"};
        args.insert(args.end(), extra.begin(), extra.end());
        for (const std::string& a : {std::string("reduce"), model, std::string("--order"), std::string("2")})
          args.push_back(a);
        std::vector<char*> argv;
        for (auto& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        posix_spawn_file_actions_t fa;
        posix_spawn_file_actions_init(&fa);
        posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
        const auto t0 = Clock::now();
        pid_t pid = 0;
        if (posix_spawn(&pid, client.c_str(), &fa, nullptr, argv.data(), environ) == 0) {
          int status = 0;
          waitpid(pid, &status, 0);
          if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) std::fprintf(stderr, "ase-client failed\n");
        }
        posix_spawn_file_actions_destroy(&fa);
        s.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
      }
      std::sort(s.begin(), s.end());
      const size_t p99 = std::min(s.size() - 1, static_cast<size_t>(std::ceil(0.99 * s.size())) - 1);
      return Stats{s[s.size() / 2], s[p99], s.back()};
    };
    const auto print = [](const char* what, const Stats& st) {
      std::printf("| %s | %.0f / %.0f / %.0f ms |\n", what, st.p50, st.p99, st.worst);
    };
    print("`ase-client reduce` process vs a running server, p50 / p99 / worst of 100", run({}, 100));
    // The server as a team leaves it: 300 results of 10 other analysts retained.
    {
      std::vector<std::unique_ptr<ase::Client>> others;
      for (int c = 0; c < 10; ++c) {
        ase::Client::Options o;
        o.domain = domain;
        o.client_id = "analyst" + std::to_string(c);
        others.push_back(std::make_unique<ase::Client>(o));
      }
      ase::JobSpec spec;
      spec.kind = ase_wire::JOB_REDUCE;
      spec.model = ase::test::random_stable_system(3, 1, 1, 3);
      spec.reduce.options.order = 2;
      for (int k = 0; k < 30; ++k)
        for (auto& c : others) {
          const std::string job = c->submit(spec, 10s);
          c->wait(job, 60s);
        }
    }
    print("the same with 300 results of 10 other analysts retained, of 30", run({}, 30));
    print("`ase-client --embedded reduce` process, p50 / p99 / worst of 30", run({"--embedded"}, 30));
    stop_server(srv);
  }
  // 7. DDS Security, side by side with the open domain.
  {
    const std::string ks = std::filesystem::temp_directory_path() / ("ase-bench-ks-" + std::to_string(getpid()));
    const std::string tool = std::string(ASE_SOURCE_DIR) + "/deploy/security/keystore.sh";
    std::string cmd = tool + " init " + ks + " >/dev/null && " + tool + " add " + ks + " bench-server --role server >/dev/null";
    for (int k = 0; k < 16; ++k) cmd += " && " + tool + " add " + ks + " analyst" + std::to_string(k) + " >/dev/null";
    if (std::system(cmd.c_str()) != 0) {
      std::fprintf(stderr, "cannot make the keystore in %s\n", ks.c_str());
      return 1;
    }
    struct Mode {
      const char* name;
      bool secure;
    };
    double rt[2] = {0, 0}, pub[2] = {0, 0};
    double disc_med[2][3] = {}, disc_max[2][3] = {};
    const int counts[3] = {1, 4, 16};
    for (const Mode& mode : {Mode{"open", false}, Mode{"secure", true}}) {
      const int d = domain + 1;
      std::vector<std::string> extra;
      if (mode.secure) extra = {"--security", ks + "/bench-server"};
      const pid_t srv = start_server(asered, d, 2, "bench-sec", extra);
      auto options = [&](int k) {
        ase::Client::Options o;
        o.domain = d;
        if (mode.secure) o.security = ks + "/analyst" + std::to_string(k);
        else o.client_id = "analyst" + std::to_string(k);
        return o;
      };
      {
        ase::Client c(options(0));
        c.servers(10s);
        const ase::JobSpec spec = small_job();
        for (int i = 0; i < 10; ++i) c.wait(c.submit(spec, 10s), 30s);
        std::vector<double> ms;
        for (int i = 0; i < 100; ++i) {
          const auto t0 = Clock::now();
          c.wait(c.submit(spec, 10s), 30s);
          ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
        }
        std::sort(ms.begin(), ms.end());
        rt[mode.secure] = ms[ms.size() / 2];
        const ase::StateSpace big = ase::test::random_stable_system(2000, 2, 2, 1);
        const auto t0 = Clock::now();
        c.publish_model(big, "bench-big");
        pub[mode.secure] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
      }
      for (int ci = 0; ci < 3; ++ci) {
        std::vector<double> ms(counts[ci]);
        std::vector<std::thread> threads;
        const auto t0 = Clock::now();
        for (int k = 0; k < counts[ci]; ++k) {
          threads.emplace_back([&, k] {
            ase::Client c(options(k));
            c.servers(30s);
            ms[k] = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
          });
        }
        for (auto& t : threads) t.join();
        std::sort(ms.begin(), ms.end());
        disc_med[mode.secure][ci] = ms[ms.size() / 2];
        disc_max[mode.secure][ci] = ms.back();
      }
      stop_server(srv);
    }
    std::printf("\n| DDS Security | open domain | with security |\n|---|---|---|\n");
    std::printf("| round trip, 3-state reduce, median of 100 | %.2f ms | %.2f ms |\n", rt[0], rt[1]);
    std::printf("| publish a 2000-state dense model (32 MB) until acknowledged | %.0f ms | %.0f ms |\n", pub[0], pub[1]);
    for (int ci = 0; ci < 3; ++ci)
      std::printf("| analysts starting at once: %d; until each sees the server, median / worst | %.0f / %.0f ms | %.0f / %.0f ms |\n",
                  counts[ci], disc_med[0][ci], disc_max[0][ci], disc_med[1][ci], disc_max[1][ci]);
    std::error_code ec;
    std::filesystem::remove_all(ks, ec);
  }
  return 0;
}
