#pragma once
// RAII around the Fast DDS entities of one DomainParticipant, and the QoS of
// each ase/* topic (DESIGN.md, "The wire"). ReturnCode_t and nullptr results
// are turned into ase::DdsError here, once.
//
// Transport policy (never leave loopback unless asked to):
//   --profile FILE.xml given      -> the file's default participant profile;
//   FASTRTPS_DEFAULT_PROFILES_FILE -> Fast DDS's default profile from it;
//   neither                       -> a loopback-only configuration built in code:
//                                    UDPv4 restricted to 127.0.0.1, shared memory,
//                                    initial peers 127.0.0.1 (32 participants).

#include <fastdds/dds/core/LoanableSequence.hpp>
#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/ContentFilteredTopic.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>

#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace ase::dds {

namespace fdds = eprosima::fastdds::dds;
using ReturnCode_t = eprosima::fastrtps::types::ReturnCode_t;

class DdsError : public std::runtime_error {
 public:
  explicit DdsError(const std::string& what) : std::runtime_error(what) {}
};

inline constexpr const char* kTopicServer = "ase/server";
inline constexpr const char* kTopicModel = "ase/model";
inline constexpr const char* kTopicRequest = "ase/job/request";
inline constexpr const char* kTopicStatus = "ase/job/status";
inline constexpr const char* kTopicResult = "ase/job/result";
inline constexpr const char* kTopicCancel = "ase/job/cancel";
/// The type support of a topic (kTopic*): the generated type wrapped in a
/// GuardedType (guarded_type.h), as every reader and writer registers it.
/// @throws DdsError for an unknown topic name.
fdds::TypeSupport topic_type(const std::string& topic);

/// The SPDP user_data of an asered participant.
inline constexpr const char* kServerUserData = "ase-server";
/// Liveliness lease of ase/server (automatic), s.
inline constexpr int kServerLeaseSeconds = 4;

/// Throws DdsError("<what>: <return code>") unless rc is RETCODE_OK.
void check(const ReturnCode_t& rc, const std::string& what);

/// How hard write_checked tries.
enum class WriteImportance {
  kBestEffort,  ///< one try (announcements, progress, heartbeats: the next one follows)
  kMustArrive,  ///< up to 5 tries 50 ms apart (results, terminal statuses, requests)
};

/// Writes one sample; every DDS write of the programs goes through here.
/// A refused write is logged on stderr ("<what>: DDS write failed ...") and
/// retried per `importance`. Returns false when it never went out; callers of
/// kMustArrive writes turn that into an error the user sees.
bool write_checked(fdds::DataWriter* writer, void* sample, const std::string& what,
                   WriteImportance importance);

/// The loopback-only participant QoS built in code: UDPv4 restricted to
/// 127.0.0.1 (4 MB socket buffers), SHM with a 64 MB segment (0: no SHM), unicast
/// initial peers on 127.0.0.1 (32 participants), no built-in transports.
/// deploy/fastdds-loopback.xml says the same in XML (checked by a test).
fdds::DomainParticipantQos loopback_qos(uint32_t shm_segment_bytes = 64u << 20);

/// The QoS a participant runs with, and where it came from.
struct ParticipantConfig {
  fdds::DomainParticipantQos qos;
  std::string source;  ///< "profile file F", "FASTRTPS_DEFAULT_PROFILES_FILE=F", or built-in
};

/// Resolves the transport policy above. Loads Fast DDS's XML profiles first,
/// so a profile is really in effect (the factory's default QoS ignores the XML
/// until then).
/// @throws DdsError naming the file when it cannot be loaded, or when no
///   default participant profile took effect (which would leave the built-in
///   transports announcing on every interface).
ParticipantConfig participant_config(const std::string& profile_file);

/// One line naming the transports, interfaces, buffer and segment sizes and
/// initial peers of a QoS, e.g. "SHM[segment 67108864 B] + UDPv4[127.0.0.1;
/// buffers 4194304/4194304 B]; initial peers 127.0.0.1".
std::string describe_transports(const fdds::DomainParticipantQos& qos);

/// QoS per topic (DESIGN.md): reliable everywhere; transient-local and keep
/// last 1 per instance for server, status and result (so late joiners see the
/// last state of every job); keep all for requests, models and cancels;
/// 100 ms heartbeats; no instance limits.
fdds::DataWriterQos writer_qos(const std::string& topic, int result_depth = 1);
fdds::DataReaderQos reader_qos(const std::string& topic);

/// A listener that takes every available sample of type Sample and hands it
/// to `on_sample(sample, info)`; no work of its own on the DDS thread.
template <class Sample>
class TakeAllListener : public fdds::DataReaderListener {
 public:
  using Handler = std::function<void(Sample&&, const fdds::SampleInfo&)>;
  /// A matched writer (info.publication_handle of its samples) lost its
  /// liveliness or its match (alive = false), or regained liveliness. Fast
  /// DDS 2.9 marks the writer's instances NOT_ALIVE_NO_WRITERS then but
  /// queues no sample saying so (DataReaderHistory::writer_not_alive), so a
  /// reader learns it here or not at all.
  using WriterHandler = std::function<void(const fdds::InstanceHandle_t& writer, bool alive)>;
  explicit TakeAllListener(Handler on_sample, WriterHandler on_writer = nullptr)
      : on_sample_(std::move(on_sample)), on_writer_(std::move(on_writer)) {}
  void on_data_available(fdds::DataReader* reader) override {
    // Taken in batches on loan, not with take_next_sample: in Fast DDS 2.9
    // every take_next_sample walks the reader's history from its start
    // (ReadTakeCommand, one WriterProxy::available_changes_max per change
    // held), so a burst of N samples cost O(N^2): 10 000 requests held the
    // server's receive thread for minutes. A batch walks it once.
    for (;;) {
      fdds::LoanableSequence<Sample> data;
      fdds::SampleInfoSeq infos;
      if (reader->take(data, infos) != ReturnCode_t::RETCODE_OK) return;
      struct Loan {
        fdds::DataReader* reader;
        fdds::LoanableSequence<Sample>& data;
        fdds::SampleInfoSeq& infos;
        ~Loan() { reader->return_loan(data, infos); }
      } loan{reader, data, infos};
      for (fdds::LoanableCollection::size_type i = 0; i < data.length(); ++i) {
        if (infos[i].valid_data) on_sample_(std::move(data[i]), infos[i]);
      }
    }
  }
  void on_liveliness_changed(fdds::DataReader*, const fdds::LivelinessChangedStatus& s) override {
    if (!on_writer_) return;
    if (s.not_alive_count_change > 0) on_writer_(s.last_publication_handle, false);
    else if (s.alive_count_change > 0) on_writer_(s.last_publication_handle, true);
  }
  void on_subscription_matched(fdds::DataReader*, const fdds::SubscriptionMatchedStatus& s) override {
    if (on_writer_ && s.current_count_change < 0) on_writer_(s.last_publication_handle, false);
  }

 private:
  Handler on_sample_;
  WriterHandler on_writer_;
};

/// What became of another participant.
enum class PeerEvent {
  kDiscovered,
  kLeft,  ///< said goodbye (deleted its participant)
  kLost,  ///< its lease ran out: killed, crashed or cut off
};

/// How a participant departs from the transport policy's QoS.
struct ParticipantOptions {
  /// Servers: hold the answer to a newly discovered participant 10 ms, so
  /// that it arrives after the newcomer listens, and announce every 1 s (see
  /// NewcomerHold in dds_support.cpp for the Fast DDS 2.9 race this closes).
  /// Off, a newcomer that lost the race hears of this participant only at its
  /// next periodic announcement, up to 3 s later.
  bool answer_newcomers = false;
  /// The built-in loopback configuration's shared memory: nullopt, a 64 MiB
  /// segment; 0, none (UDPv4 on 127.0.0.1 only); else a segment of this many
  /// bytes. A participant writes only its own samples into its segment, and
  /// Fast DDS touches all of it at creation (64 MiB: 0.28 s here), so a
  /// client that sends little asks for little. Profiles keep their own.
  std::optional<uint32_t> shm_segment_bytes;
  /// This participant's user_data (SPDP), fixed at creation; servers say
  /// kServerUserData so that clients count them before their announcements.
  std::string user_data;
  /// Called for every other participant discovered or gone, with its GUID
  /// prefix and user_data, on a DDS thread: no blocking.
  std::function<void(const std::string& guid_prefix, const std::string& user_data, PeerEvent event)> on_peer;
  /// This participant's SPDP lease and announcement period, s (0: Fast DDS's
  /// 20 s and 3 s). Peers drop it (PeerEvent::kLost) a lease after it dies.
  double lease_s = 0, announce_s = 0;
  /// Called for every remote DataWriter discovered (alive = true, also when
  /// its QoS changed) or gone, with its GUID (as SampleInfo's
  /// sample_identity.writer_guid() prints), topic and partitions, on a DDS
  /// thread: no blocking. Fast DDS reports a writer here before it matches
  /// any local reader (PDP::addWriterProxyData), so before its first sample.
  std::function<void(const std::string& writer_guid, const std::string& topic,
                     const std::vector<std::string>& partitions, bool alive)>
      on_writer;
  /// DDS Security: the enclave directory (see enclave.h); empty: none.
  std::string security;
};

/// The partition of one client's results on ase/job/result:
/// "ase/client/" + the client id in hex (a partition name is matched as an
/// fnmatch pattern, so an id with '*' or '?' must not be used as it is).
/// A reader sees only the results of the partitions it joins, and a newcomer
/// receives the retained results of its own client id alone.
std::string client_partition(const std::string& client_id);
/// Every client's partition, as a reader's partition pattern (servers read
/// requests, cancels and models in it; `ase-client jobs --all` reads statuses).
inline constexpr const char* kAllClientsPartition = "ase/client/*";

class NewcomerHold;

class Participant {
 public:
  /// @throws DdsError when the participant cannot be created (bad profile...).
  Participant(int domain, const std::string& profile_file, const std::string& name,
              const ParticipantOptions& options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;

  fdds::DomainParticipant* get() const { return participant_; }
  /// describe_transports() of the QoS in effect, with its source.
  const std::string& transports() const { return transports_; }
  fdds::Topic* topic(const std::string& name);
  /// A writer on `topic`; with a partition, in a publisher of that partition
  /// (one per partition, created on first use).
  fdds::DataWriter* writer(const std::string& topic, fdds::DataWriterListener* listener = nullptr,
                           int result_depth = 1, const std::string& partition = "");
  /// Deletes a writer made by writer() (its instances go with it).
  void delete_writer(fdds::DataWriter* writer);
  /// A reader on `topic` (in a subscriber of `partition`, if given). With
  /// history = false it is volatile: it receives only samples written after
  /// it matched, none of the writer's retained history.
  fdds::DataReader* reader(fdds::TopicDescription* topic, fdds::DataReaderListener* listener,
                           const std::string& partition = "", bool history = true);
  fdds::DataReader* reader(const std::string& topic, fdds::DataReaderListener* listener,
                           const std::string& partition = "", bool history = true) {
    return reader(this->topic(topic), listener, partition, history);
  }
  /// Deletes a reader made by reader(); its listener is not called again.
  void delete_reader(fdds::DataReader* reader);
  /// The DataReaders made by reader() and not deleted (tests).
  size_t reader_count() const;
  /// Newcomers whose answer ParticipantOptions::answer_newcomers held.
  uint64_t newcomer_holds() const;
  /// Deletes every entity (readers first so no listener runs afterwards).
  void shutdown();

 private:
  fdds::DomainParticipant* participant_ = nullptr;
  std::unique_ptr<NewcomerHold> hold_;
  std::string transports_;
  std::string security_enclave_;  ///< empty: no DDS Security
  /// Why an entity in `partition` was refused, when security may be why.
  std::string denied_by(const std::string& partition) const;
  fdds::Publisher* publisher(const std::string& partition);
  fdds::Subscriber* subscriber(const std::string& partition);

  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
  // Guards the entity lists below: a server makes and deletes result
  // writers from its worker and watchdog threads. Never taken by a listener.
  mutable std::recursive_mutex entities_mu_;
  std::map<std::string, fdds::Publisher*> partition_publishers_;
  std::map<std::string, fdds::Subscriber*> partition_subscribers_;
  std::map<std::string, fdds::Topic*> topics_;
  std::vector<fdds::DataReader*> readers_;
  std::vector<fdds::DataWriter*> writers_;
};

}  // namespace ase::dds
