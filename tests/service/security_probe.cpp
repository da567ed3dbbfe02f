// A participant with a security enclave that tries to read one topic in one
// partition, the way an analyst who wants another's work would:
//
//   security_probe DOMAIN ENCLAVE TOPIC PARTITION SECONDS
//   security_probe DOMAIN ENCLAVE announce SERVER_ID SECONDS
//
// Prints "refused: <why>" and exits 3 when its own permissions do not let it
// create the reader (Fast DDS checks them locally, Permissions::
// check_create_datareader); else reads until its first sample or for SECONDS
// and prints "received N samples from M writers" (exit 0). The second form is a forged server: it
// announces SERVER_ID on ase/server (accepting every kind of job, idle) every
// 0.2 s for SECONDS, and prints "announced N times", or "refused: <why>"
// when its permissions do not let it write there (check_create_datawriter).
// ENCLAVE "-": no DDS Security (the open domain).
// tests/service/security_test.sh uses it.

#include <atomic>
#include <chrono>
#include <iostream>
#include <set>
#include <string>
#include <thread>

#include "ase.h"
#include "dds/dds_support.h"

namespace {

template <class Sample>
int probe(ase::dds::Participant& p, const std::string& topic, const std::string& partition, int seconds) {
  std::atomic<int> samples{0};
  std::mutex mu;
  std::set<std::string> writers;
  ase::dds::TakeAllListener<Sample> listener([&](Sample&&, const eprosima::fastdds::dds::SampleInfo& info) {
    ++samples;
    std::ostringstream w;
    w << info.sample_identity.writer_guid();
    std::lock_guard<std::mutex> lock(mu);
    writers.insert(w.str());
  });
  try {
    p.reader(topic, &listener, partition);
  } catch (const std::exception& e) {
    std::cout << "refused: " << e.what() << "\n";
    p.shutdown();
    return 3;
  }
  // Until the first sample or the end of the window: the secure handshakes
  // with every writer take longer on a loaded machine (a 2 s window saw no
  // writer once in CI beside the sanitizer builds), and a reader that must
  // receive nothing waits the whole window either way.
  for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
       samples.load() == 0 && std::chrono::steady_clock::now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  p.shutdown();
  std::cout << "received " << samples.load() << " samples from " << writers.size() << " writers\n";
  return 0;
}

int announce(ase::dds::Participant& p, const std::string& server_id, int seconds) {
  eprosima::fastdds::dds::DataWriter* w = nullptr;
  try {
    w = p.writer(ase::dds::kTopicServer);
  } catch (const std::exception& e) {
    std::cout << "refused: " << e.what() << "\n";
    p.shutdown();
    return 3;
  }
  ase_wire::ServerAnnouncement a;
  a.server_id(server_id);
  a.version("forged");
  a.workers(64);
  a.queue_capacity(1000);
  a.accepting(true);
  a.capabilities({"reduce", "sweep", "analyze", "synthesize", "study"});
  int n = 0;
  for (const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(seconds);
       std::chrono::steady_clock::now() < until; std::this_thread::sleep_for(std::chrono::milliseconds(200))) {
    n += ase::dds::write_checked(w, &a, "forged announcement", ase::dds::WriteImportance::kBestEffort);
  }
  p.shutdown();
  std::cout << "announced " << n << " times\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 6) {
    std::cerr << "usage: security_probe DOMAIN ENCLAVE TOPIC PARTITION SECONDS\n"
                 "       security_probe DOMAIN ENCLAVE announce SERVER_ID SECONDS\n";
    return 2;
  }
  const int domain = std::stoi(argv[1]);
  const std::string topic = argv[3], partition = argv[4];
  const int seconds = std::stoi(argv[5]);
  try {
    ase::dds::ParticipantOptions po;
    if (std::string(argv[2]) != "-") po.security = argv[2];
    // A server's user_data, as a forger would send.
    if (topic == "announce") {
      po.user_data = ase::dds::kServerUserData;
      po.answer_newcomers = true;  // as asered does
    }
    ase::dds::Participant p(domain, "", "security-probe", po);
    if (topic == "announce") return announce(p, partition, seconds);
    if (topic == ase::dds::kTopicStatus) return probe<ase_wire::JobStatus>(p, topic, partition, seconds);
    if (topic == ase::dds::kTopicResult) return probe<ase_wire::JobResult>(p, topic, partition, seconds);
    if (topic == ase::dds::kTopicServer) return probe<ase_wire::ServerAnnouncement>(p, topic, partition, seconds);
    std::cerr << "security_probe: topic " << topic << " is not probed\n";
    return 2;
  } catch (const std::exception& e) {
    std::cout << "refused: " << e.what() << "\n";
    return 3;
  }
}
