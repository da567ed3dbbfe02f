#include "dds/dds_support.h"

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/log/Log.hpp>
#include <fastdds/dds/log/StdoutErrConsumer.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <fastdds/dds/domain/DomainParticipantListener.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <thread>
#include <mutex>
#include <random>
#include <sstream>

#include "asePubSubTypes.h"
#include "aseTypeObject.h"
#include "dds/guarded_type.h"
#include "dds/security.h"

namespace ase::dds {

namespace {
std::atomic<uint64_t> g_refused{0};
constexpr const char* kBuiltinSource = "built-in loopback configuration";
}  // namespace

uint64_t refused_samples() { return g_refused.load(); }
void count_refused_sample() { ++g_refused; }

bool leading_strings_within(const eprosima::fastrtps::rtps::SerializedPayload_t& payload, int count,
                            uint32_t bound) {
  // CDR: a 4-byte encapsulation header (byte 1: 0 big endian, 1 little
  // endian), then the members, each aligned to its size from offset 4. A
  // string is a uint32 length that counts its NUL, then the characters.
  const uint32_t n = payload.length;
  const unsigned char* d = payload.data;
  if (d == nullptr || n < 4) return false;
  const bool little = (d[1] & 1) != 0;
  uint32_t at = 4;
  for (int i = 0; i < count; ++i) {
    at = 4 + ((at - 4 + 3) / 4) * 4;
    if (at > n - 4) return false;
    const uint32_t len = little ? (uint32_t(d[at]) | uint32_t(d[at + 1]) << 8 | uint32_t(d[at + 2]) << 16 |
                                   uint32_t(d[at + 3]) << 24)
                                : (uint32_t(d[at]) << 24 | uint32_t(d[at + 1]) << 16 | uint32_t(d[at + 2]) << 8 |
                                   uint32_t(d[at + 3]));
    at += 4;
    if (len > bound + 1 || len > n - at) return false;
    at += len;
  }
  return true;
}

void check(const ReturnCode_t& rc, const std::string& what) {
  if (rc != ReturnCode_t::RETCODE_OK) {
    throw DdsError(what + ": DDS return code " + std::to_string(rc()));
  }
}

bool write_checked(fdds::DataWriter* writer, void* sample, const std::string& what,
                   WriteImportance importance) {
  const int attempts = importance == WriteImportance::kMustArrive ? 5 : 1;
  for (int i = 0; i < attempts; ++i) {
    if (writer->write(sample)) return true;
    std::cerr << what << ": DDS write on " << writer->get_topic()->get_name() << " failed (attempt " << (i + 1)
              << " of " << attempts << ")\n";
    if (i + 1 < attempts) std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

namespace {

void register_type_objects() {
  static std::once_flag once;
  std::call_once(once, [] { registeraseTypes(); });
}

template <class PubSub, class T>
fdds::TypeSupport guarded(int leading_ids) {
  return fdds::TypeSupport(new GuardedType<PubSub, T>(leading_ids, MAX_ID_LENGTH));
}

// Requests are transient-local too, keep last 1 per job: a request written
// before the server's reader has matched (see DESIGN.md, Fast DDS notes) is
// still delivered; the client unregisters it once the job has ended.
bool keep_last_one(const std::string& topic) {
  return topic == kTopicServer || topic == kTopicStatus || topic == kTopicResult ||
         topic == kTopicRequest;
}
bool transient_local(const std::string& topic) {
  return keep_last_one(topic) || topic == kTopicModel;
}

// Reliability, durability, history and resource limits, shared by the writer
// and reader QoS of a topic.
template <class Qos>
void set_common_qos(Qos& q, const std::string& topic, int depth) {
  q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  q.durability().kind =
      transient_local(topic) ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
  if (keep_last_one(topic)) {
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = depth;
  } else {
    q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
  }
  if (topic == kTopicServer) {
    // A dead server's announcement turns NOT_ALIVE within the lease, even if
    // it could not unregister (kill -9): clients tell a dead server from a
    // quiet one. Writer and reader use the same kind and lease (Fast DDS
    // tells a reader of a writer's liveliness only when both kinds are
    // equal, WLP::sub_liveliness_changed). MANUAL_BY_TOPIC, asserted by each
    // announcement (every 1 s), not AUTOMATIC: Fast DDS 2.9 renews every
    // remote AUTOMATIC writer whenever any participant's WLP message arrives
    // (WLPListener::onNewCacheChangeAdded), so with a second server or client
    // alive a killed server's writer stayed alive until its 20 s participant
    // lease ran out (measured: 19.8-20.0 s with two or three servers).
    q.liveliness().kind = fdds::MANUAL_BY_TOPIC_LIVELINESS_QOS;
    q.liveliness().lease_duration = eprosima::fastrtps::Duration_t(kServerLeaseSeconds, 0);
  }
  q.resource_limits().max_samples = 0;  // <= 0: unlimited
  q.resource_limits().max_instances = 0;
  q.resource_limits().max_samples_per_instance = 0;
  // Fast DDS's default allocates 100 samples up front, each payload at the
  // type's bound (PREALLOCATED_WITH_REALLOC): 20 MB for a JobResult reader
  // (204 KB bound), measured 25-45 ms to create one. One is enough: payloads
  // grow on demand. (DYNAMIC_REUSABLE_MEMORY_MODE instead made asered stop
  // answering after a refused oversize sample in the hostile suite.)
  q.resource_limits().allocated_samples = 1;
}

}  // namespace

// The second argument: how many identifier strings lead the type (ase.idl).
fdds::TypeSupport topic_type(const std::string& topic) {
  using namespace ase_wire;
  if (topic == kTopicServer) return guarded<ServerAnnouncementPubSubType, ServerAnnouncement>(1);
  if (topic == kTopicModel) return guarded<ModelSamplePubSubType, ModelSample>(2);
  if (topic == kTopicRequest) return guarded<JobRequestPubSubType, JobRequest>(4);
  if (topic == kTopicStatus) return guarded<JobStatusPubSubType, JobStatus>(3);
  if (topic == kTopicResult) return guarded<JobResultPubSubType, JobResult>(3);
  if (topic == kTopicCancel) return guarded<CancelRequestPubSubType, CancelRequest>(2);
  throw DdsError("unknown topic " + topic);
}

fdds::DomainParticipantQos loopback_qos(uint32_t shm_segment_bytes) {
  using namespace eprosima::fastdds::rtps;
  // Start from the built-in defaults, never from the factory's current
  // default QoS: that one reflects whatever XML the factory has loaded.
  fdds::DomainParticipantQos qos = fdds::PARTICIPANT_QOS_DEFAULT;
  auto udp = std::make_shared<UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  udp->maxInitialPeersRange = 32;
  udp->sendBufferSize = 4 * 1024 * 1024;
  udp->receiveBufferSize = 4 * 1024 * 1024;
  auto shm = std::make_shared<SharedMemTransportDescriptor>();
  shm->segment_size(shm_segment_bytes);
  qos.transport().user_transports.clear();
  if (shm_segment_bytes > 0) qos.transport().user_transports.push_back(shm);
  qos.transport().user_transports.push_back(udp);
  qos.transport().use_builtin_transports = false;
  eprosima::fastrtps::rtps::Locator_t peer;
  peer.kind = LOCATOR_KIND_UDPv4;
  eprosima::fastrtps::rtps::IPLocator::setIPv4(peer, 127, 0, 0, 1);
  qos.wire_protocol().builtin.initialPeersList.clear();
  qos.wire_protocol().builtin.initialPeersList.push_back(peer);
  return qos;
}

ParticipantConfig participant_config(const std::string& profile_file) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // The factory reads FASTRTPS_DEFAULT_PROFILES_FILE lazily, inside the first
  // create_participant; until then get_default_participant_qos() returns the
  // built-in defaults (multicast UDP on every interface + SHM), and a copy
  // taken before that ignores the XML. Load it first.
  check(factory->load_profiles(), "DomainParticipantFactory::load_profiles");
  const char* env = std::getenv("FASTRTPS_DEFAULT_PROFILES_FILE");
  ParticipantConfig config;
  if (!profile_file.empty()) {
    if (factory->load_XML_profiles_file(profile_file) != ReturnCode_t::RETCODE_OK) {
      throw DdsError("cannot load the Fast DDS profile file " + profile_file);
    }
    // load_XML_profiles_file records the file's default participant profile
    // but does not refresh the factory's default QoS; resetting it does.
    check(factory->set_default_participant_qos(fdds::PARTICIPANT_QOS_DEFAULT),
          "set_default_participant_qos");
    config.qos = factory->get_default_participant_qos();
    config.source = "profile file " + profile_file;
  } else if (env != nullptr && *env != '\0') {
    config.qos = factory->get_default_participant_qos();
    config.source = std::string("FASTRTPS_DEFAULT_PROFILES_FILE=") + env;
  } else {
    config.qos = loopback_qos();
    config.source = kBuiltinSource;
    return config;
  }
  // A profile that silently does not apply leaves the built-in transports
  // running (discovery multicast on every interface): refuse it.
  fdds::DomainParticipantQos unnamed = config.qos;
  unnamed.name(fdds::PARTICIPANT_QOS_DEFAULT.name());
  if (unnamed == fdds::PARTICIPANT_QOS_DEFAULT) {
    throw DdsError(config.source +
                   ": no default participant profile took effect (the file is missing or "
                   "unreadable, or has no <participant is_default_profile=\"true\">); refusing to "
                   "run Fast DDS's built-in transports, which announce on every interface");
  }
  return config;
}

std::string describe_transports(const fdds::DomainParticipantQos& qos) {
  using namespace eprosima::fastdds::rtps;
  std::ostringstream out;
  const char* sep = "";
  if (qos.transport().use_builtin_transports) {
    out << "built-in (UDPv4 on every interface + SHM)";
    sep = " + ";
  }
  for (const auto& t : qos.transport().user_transports) {
    out << sep;
    sep = " + ";
    if (const auto* udp = dynamic_cast<const UDPv4TransportDescriptor*>(t.get())) {
      out << "UDPv4[";
      if (udp->interfaceWhiteList.empty()) out << "every interface";
      for (size_t i = 0; i < udp->interfaceWhiteList.size(); ++i) {
        out << (i ? "," : "") << udp->interfaceWhiteList[i];
      }
      out << "; buffers " << udp->sendBufferSize << "/" << udp->receiveBufferSize << " B]";
    } else if (const auto* shm = dynamic_cast<const SharedMemTransportDescriptor*>(t.get())) {
      out << "SHM[segment " << shm->segment_size() << " B]";
    } else {
      out << "other transport";
    }
  }
  const auto& peers = qos.wire_protocol().builtin.initialPeersList;
  out << "; initial peers ";
  if (peers.empty()) out << "none (multicast discovery)";
  size_t i = 0;
  for (const auto& p : peers) {
    out << (i++ ? "," : "") << eprosima::fastrtps::rtps::IPLocator::ip_to_string(p);
  }
  return out.str();
}

fdds::DataWriterQos writer_qos(const std::string& topic, int result_depth) {
  fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
  set_common_qos(q, topic, topic == kTopicResult ? result_depth : 1);
  q.reliable_writer_qos().times.heartbeatPeriod = eprosima::fastrtps::Duration_t(0, 100000000);
  // Content filters (client_id) are evaluated on the reader side only. With
  // writer-side filtering, Fast DDS 2.9 spins on "Cannot add RTPS submessage
  // ... Buffer too small" when a filtered reader joins late while a large
  // (fragmented) sample for another client is in the history (measured here).
  q.writer_resource_limits().reader_filters_allocation =
      eprosima::fastrtps::ResourceLimitedContainerConfig::fixed_size_configuration(0);
  // Default (synchronous) publish mode: measured here to carry 32 MB samples;
  // ASYNCHRONOUS mode made the server spin on "Buffer too small" errors when a
  // reader of a large fragmented sample died (client killed mid-job).
  return q;
}

fdds::DataReaderQos reader_qos(const std::string& topic) {
  fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
  set_common_qos(q, topic, 1);
  // A writer's first heartbeat often arrives just before its DATA(w), while
  // the reader does not know the writer yet, and is dropped; the reader then
  // asks for the data only after initialAcknackDelay (Fast DDS default 70 ms,
  // seen in a packet capture as 70 ms of a one-job command's 130). Ask at once.
  q.reliable_reader_qos().times.initialAcknackDelay = eprosima::fastrtps::Duration_t(0, 2000000);
  // Every topic is keyed. Without the key hash in a sample's inline QoS, a
  // Fast DDS 2.9 reader finds the instance by deserializing the whole sample
  // into one object of its own (DataReaderHistory's get_key_object_), which
  // then keeps the last sample's vectors: 128 MB for a 4000-state model,
  // for good (issue 29, heaptrack on asered), and every request, model and
  // result was deserialized twice. Asking for inline QoS makes every writer
  // send the key hash (DataMsgUtils::serialize_inline_qos). A writer that
  // sends a false hash only files its own sample under another instance:
  // nothing on this side reads the instance handle for who sent what.
  q.expects_inline_qos(true);
  if (topic == kTopicModel) {
    // A preallocated-with-realloc pool keeps every payload it held, at the
    // largest size it grew to (TopicPayloadPool::release_payload returns it
    // to a free list): a server kept 3 x 128 MB after three 4000-state
    // models (issue 29). DYNAMIC_RESERVE frees each payload when its sample
    // is returned (DynamicTopicPayloadPool::release_payload); models are few.
    // Not for requests: with it a flood of 10 000 requests lost another
    // analyst's 40 (tests/service/flood_test.cpp, measured once); their
    // payloads are small (guarded_type.h, kPayloadFloor).
    q.endpoint().history_memory_policy = eprosima::fastrtps::rtps::DYNAMIC_RESERVE_MEMORY_MODE;
  }
  return q;
}

// Fast DDS 2.9.1 enables a participant in an order that loses replies:
// RTPSParticipantImpl::enable() first calls BuiltinProtocols::enable(), which
// sends the first DATA(p) to every initial peer, and only then registers the
// receivers (ReceiverResource::RegisterReceiver); ReceiverResource::
// OnDataReceived drops what arrives before that. A peer that discovers the
// newcomer answers at once (PDPListener::onNewCacheChangeAdded ->
// assignRemoteEndpoints sends its DATA(p)) - on loopback within 0.3 ms, often
// before the newcomer listens. Later DATA(p) of the newcomer are updates, which
// the peer does not answer, so the newcomer hears of it only at its next
// periodic announcement: measured on loopback, 11 of 20 one-job commands
// waited 1.9-3.0 s for the server this way (packet capture: the server's reply
// and its EDP ACKNACKs unanswered until its periodic DATA(p)).
// The answer here: PDPListener calls the participant listener before it
// answers, so holding that call 10 ms lets the newcomer register its
// receivers first (its announcement to 32 ports takes about 1.5 ms here).
// At most 20 holds a second, so a flood of newcomers cannot stall this
// participant's discovery. (Re-announcing by changing user_data instead,
// through set_qos -> RTPSParticipantImpl::update_attributes, recomputes the
// listening locators while the receive threads read them and hit Fast DDS's
// assertion "Unexpected locator kind" in ExternalLocatorsProcessor once in
// about 40 test runs here.)
class NewcomerHold : public fdds::DomainParticipantListener {
 public:
  explicit NewcomerHold(const ParticipantOptions& options)
      : hold_(options.answer_newcomers), on_peer_(options.on_peer), on_writer_(options.on_writer) {}
  uint64_t holds() const { return total_.load(); }

  void on_publisher_discovery(fdds::DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    if (!on_writer_) return;
    using Info = eprosima::fastrtps::rtps::WriterDiscoveryInfo;
    const bool alive = info.status == Info::DISCOVERED_WRITER || info.status == Info::CHANGED_QOS_WRITER;
    std::ostringstream guid;
    guid << info.info.guid();
    on_writer_(guid.str(), info.info.topicName().to_string(), info.info.m_qos.m_partition.getNames(), alive);
  }

  void on_participant_discovery(fdds::DomainParticipant*,
                                eprosima::fastrtps::rtps::ParticipantDiscoveryInfo&& info) override {
    using Info = eprosima::fastrtps::rtps::ParticipantDiscoveryInfo;
    const bool discovered = info.status == Info::DISCOVERED_PARTICIPANT;
    const bool gone = info.status == Info::REMOVED_PARTICIPANT || info.status == Info::DROPPED_PARTICIPANT;
    if (on_peer_ && (discovered || gone)) {
      std::ostringstream guid;
      guid << info.info.m_guid.guidPrefix;
      const auto& data = info.info.m_userData;
      on_peer_(guid.str(), std::string(data.begin(), data.end()),
               discovered                                      ? PeerEvent::kDiscovered
               : info.status == Info::DROPPED_PARTICIPANT ? PeerEvent::kLost
                                                               : PeerEvent::kLeft);
    }
    if (!hold_ || !discovered) return;
    // Discovery callbacks of one participant are serialized (PDPListener
    // holds PDP::callback_mtx_ around them): no lock needed here.
    const auto now = std::chrono::steady_clock::now();
    if (now - window_start_ > std::chrono::seconds(1)) {
      window_start_ = now;
      holds_ = 0;
    }
    if (++holds_ <= 20) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      ++total_;
    }
  }

 private:
  const bool hold_;
  const std::function<void(const std::string&, const std::string&, PeerEvent)> on_peer_;
  const decltype(ParticipantOptions::on_writer) on_writer_;
  std::chrono::steady_clock::time_point window_start_{};
  int holds_ = 0;
  std::atomic<uint64_t> total_{0};
};

namespace {

// Fast DDS 2.9.1 gives a participant the shared-memory ports of the lowest
// free participant id, so a new process takes the ports of one that died
// without closing them (kill -9, a crash). SharedMemGlobal::open_port_internal
// then finds the port a zombie and removes its segment to make a new one, but
// a live peer that wrote to the dead participant keeps its mapping of the
// removed segment (SharedMemTransport::opened_ports_ is never refreshed; the
// fix, eProsima/Fast-DDS PR #4728, sets is_port_ok = false first, which 2.9.1
// lacks). That peer's every message to the newcomer then goes into a segment
// nobody reads: measured here, after one SHM client was killed during a job,
// 5 of 5 new clients in a row got no answer from the server within 10 s, and
// it stays so until the server restarts.
// The answer here: a participant chooses its own shared-memory ports, as
// explicit locators, never one that a dead participant left locked. Fast DDS
// keeps a port's exclusive-reader lock in /dev/shm/fastrtps_port<N>_el while
// the port is open and removes it on a clean close; a crash leaves it. A port
// pair is taken from this domain's range (2^24 + domain * 2^16, even ports)
// among the first free pairs with no such file, at random among 8 so that
// processes starting together rarely pick the same one. The range stays
// bounded: a cleanly closed port is reused as before (a peer's mapping of it
// is still the live segment); only a crash retires a pair, 105 KB of /dev/shm
// each, until `fastdds shm clean` (safe only with no Fast DDS process
// running). UDP keeps its well-known, id-based ports (port 0 below: Fast DDS
// fills them in), on which discovery by initial peers relies. An SHM locator
// names the host in address bytes 1-2 (SHMLocator::create_locator), the same
// 16-bit host id as GUID prefix bytes 2-3 (GuidUtils), so the participant is
// created disabled to read its GUID, given the locators, and enabled.
bool uses_shared_memory(const fdds::DomainParticipantQos& qos) {
  if (qos.transport().use_builtin_transports) return true;
  for (const auto& t : qos.transport().user_transports) {
    if (dynamic_cast<const eprosima::fastdds::rtps::SharedMemTransportDescriptor*>(t.get())) return true;
  }
  return false;
}

uint32_t free_shm_port_pair(int domain) {
  namespace fs = std::filesystem;
  const uint32_t base = (1u << 24) + uint32_t(domain) * (1u << 16);
  auto locked = [](uint32_t port) {
    std::error_code ec;
    return fs::exists("/dev/shm/fastrtps_port" + std::to_string(port) + "_el", ec);
  };
  std::vector<uint32_t> free;
  for (uint32_t k = 0; k < (1u << 15) && free.size() < 8; ++k) {
    const uint32_t port = base + 2 * k;
    if (!locked(port) && !locked(port + 1)) free.push_back(port);
  }
  std::random_device rd;
  if (free.empty()) return base + 2 * std::uniform_int_distribution<uint32_t>(0, (1u << 15) - 1)(rd);
  return free[std::uniform_int_distribution<size_t>(0, free.size() - 1)(rd)];
}

fdds::DomainParticipant* create_with_own_shm_ports(fdds::DomainParticipantFactory* factory, int domain,
                                                   const fdds::DomainParticipantQos& qos,
                                                   fdds::DomainParticipantListener* listener) {
  using eprosima::fastrtps::rtps::Locator_t;
  const auto& builtin = qos.wire_protocol().builtin;
  const bool own_ports = uses_shared_memory(qos) && builtin.metatrafficUnicastLocatorList.empty() &&
                         builtin.metatrafficMulticastLocatorList.empty() &&
                         qos.wire_protocol().default_unicast_locator_list.empty() &&
                         qos.wire_protocol().default_multicast_locator_list.empty();
  // ASE_DDS_FASTDDS_SHM_PORTS=1 restores Fast DDS's own choice (to show the
  // failure this avoids; tests/service/crash_test.sh).
  const char* fastdds_ports = std::getenv("ASE_DDS_FASTDDS_SHM_PORTS");
  if (!own_ports || (fastdds_ports != nullptr && std::string(fastdds_ports) == "1"))
    return factory->create_participant(domain, qos, listener, fdds::StatusMask::none());

  // The factory's QoS is process-wide: one creation at a time changes it.
  static std::mutex factory_mu;
  fdds::DomainParticipant* p = nullptr;
  {
    std::lock_guard<std::mutex> lock(factory_mu);
    fdds::DomainParticipantFactoryQos saved;
    factory->get_qos(saved);
    fdds::DomainParticipantFactoryQos disabled = saved;
    disabled.entity_factory().autoenable_created_entities = false;
    factory->set_qos(disabled);
    p = factory->create_participant(domain, qos, listener, fdds::StatusMask::none());
    factory->set_qos(saved);
  }
  if (p == nullptr) return nullptr;

  const auto& prefix = p->guid().guidPrefix.value;
  const uint32_t port = free_shm_port_pair(domain);
  auto shm_locator = [&](uint32_t shm_port) {
    Locator_t l;
    l.kind = LOCATOR_KIND_SHM;
    l.port = shm_port;
    l.address[0] = 'U';  // unicast
    l.address[1] = prefix[2];
    l.address[2] = prefix[3];
    return l;
  };
  auto udp_any = [] {
    Locator_t l;  // 0.0.0.0: every interface the UDP transport allows
    l.kind = LOCATOR_KIND_UDPv4;
    l.port = 0;   // filled in from the domain and participant id
    return l;
  };
  fdds::DomainParticipantQos with_ports = qos;
  auto& wire = with_ports.wire_protocol();
  wire.builtin.metatrafficUnicastLocatorList.push_back(shm_locator(port));
  wire.default_unicast_locator_list.push_back(shm_locator(port + 1));
  const bool udp = qos.transport().use_builtin_transports ||
                   std::any_of(qos.transport().user_transports.begin(), qos.transport().user_transports.end(),
                               [](const auto& t) {
                                 return dynamic_cast<const eprosima::fastdds::rtps::UDPv4TransportDescriptor*>(
                                            t.get()) != nullptr;
                               });
  if (udp) {
    wire.builtin.metatrafficUnicastLocatorList.push_back(udp_any());
    wire.default_unicast_locator_list.push_back(udp_any());
    if (wire.builtin.initialPeersList.empty() &&
        wire.builtin.discovery_config.discoveryProtocol == eprosima::fastrtps::rtps::DiscoveryProtocol_t::SIMPLE) {
      // Discovery by multicast (no initial peers, no discovery server): keep
      // Fast DDS's default metatraffic multicast group, which explicit
      // locators would drop.
      Locator_t group;
      group.kind = LOCATOR_KIND_UDPv4;
      eprosima::fastrtps::rtps::IPLocator::setIPv4(group, 239, 255, 0, 1);
      wire.builtin.metatrafficMulticastLocatorList.push_back(group);
    }
  }
  if (p->set_qos(with_ports) != ReturnCode_t::RETCODE_OK || p->enable() != ReturnCode_t::RETCODE_OK) {
    factory->delete_participant(p);
    return nullptr;
  }
  return p;
}

}  // namespace

Participant::Participant(int domain, const std::string& profile_file, const std::string& name,
                         const ParticipantOptions& options) {
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  // Fast DDS's own log goes to stderr, whatever its kind: its default
  // consumer writes to stdout, where a line after a client's --json document
  // makes the document unreadable (one CI run of security_test.sh failed so).
  // ASE_DDS_LOG=warning|info: that log at that verbosity (default: errors
  // only), e.g. to see its shared-memory transport's port warnings.
  static std::once_flag log_once;
  std::call_once(log_once, [] {
    auto to_stderr = std::make_unique<fdds::StdoutErrConsumer>();
    to_stderr->stderr_threshold(fdds::Log::Kind::Info);
    fdds::Log::ClearConsumers();
    fdds::Log::RegisterConsumer(std::move(to_stderr));
    const char* level = std::getenv("ASE_DDS_LOG");
    if (level == nullptr) return;
    const std::string l = level;
    if (l == "warning") fdds::Log::SetVerbosity(fdds::Log::Warning);
    else if (l == "info") fdds::Log::SetVerbosity(fdds::Log::Info);
  });
  register_type_objects();
  ParticipantConfig config = participant_config(profile_file);
  if (options.shm_segment_bytes && config.source == kBuiltinSource) {
    config.qos = loopback_qos(*options.shm_segment_bytes);
  }
  transports_ = describe_transports(config.qos) + " (" + config.source + ")";
  fdds::DomainParticipantQos qos = std::move(config.qos);
  qos.name(name);
  if (!options.user_data.empty()) {
    qos.user_data().data_vec(std::vector<eprosima::fastrtps::rtps::octet>(options.user_data.begin(),
                                                                          options.user_data.end()));
  }
  if (options.answer_newcomers || options.on_peer || options.on_writer) {
    hold_ = std::make_unique<NewcomerHold>(options);
  }
  if (options.answer_newcomers) {
    // The newcomer that still loses the race hears of this participant at
    // its next periodic announcement: every second, not Fast DDS's 3 s.
    qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod =
        eprosima::fastrtps::Duration_t(1, 0);
  }
  if (options.lease_s > 0) {
    qos.wire_protocol().builtin.discovery_config.leaseDuration = eprosima::fastrtps::Duration_t(options.lease_s);
  }
  if (options.announce_s > 0) {
    qos.wire_protocol().builtin.discovery_config.leaseDuration_announcementperiod =
        eprosima::fastrtps::Duration_t(options.announce_s);
  }
  std::optional<Enclave> enclave;
  if (!options.security.empty()) {
    enclave = read_enclave(options.security);  // throws naming a missing file
    apply_security(qos, *enclave);
    security_enclave_ = enclave->dir;
    transports_ += "; DDS Security as " + enclave->name + " (" + to_string(enclave->role) + ", " + enclave->dir + ")";
  }
  participant_ = create_with_own_shm_ports(factory, domain, qos, hold_.get());
  if (participant_ == nullptr) {
    hold_.reset();
    throw DdsError("cannot create a DDS participant on domain " + std::to_string(domain) +
                   (enclave ? " with the security enclave " + enclave->dir +
                                  ": Fast DDS refused its certificate, key, governance or permissions (its log "
                                  "above says which; a certificate not signed by identity_ca.cert.pem, or a "
                                  "document not signed by permissions_ca.cert.pem, or permissions out of their "
                                  "validity, are refused here)"
                            : std::string()));
  }
  publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  if (publisher_ == nullptr || subscriber_ == nullptr) {
    shutdown();
    throw DdsError("cannot create the DDS publisher/subscriber");
  }
}

Participant::~Participant() { shutdown(); }

fdds::Topic* Participant::topic(const std::string& name) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  auto it = topics_.find(name);
  if (it != topics_.end()) return it->second;
  fdds::TypeSupport type = topic_type(name);
  check(type.register_type(participant_), "register_type " + name);
  fdds::Topic* t = participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  if (t == nullptr) throw DdsError("cannot create topic " + name);
  topics_[name] = t;
  return t;
}

std::string client_partition(const std::string& client_id) {
  static const char* hex = "0123456789abcdef";
  std::string out = "ase/client/";
  for (unsigned char c : client_id) {
    out += hex[c >> 4];
    out += hex[c & 15];
  }
  return out;
}

fdds::Publisher* Participant::publisher(const std::string& partition) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  if (partition.empty()) return publisher_;
  auto it = partition_publishers_.find(partition);
  if (it != partition_publishers_.end()) return it->second;
  fdds::PublisherQos qos = fdds::PUBLISHER_QOS_DEFAULT;
  qos.partition().push_back(partition.c_str());
  fdds::Publisher* p = participant_->create_publisher(qos);
  if (p == nullptr) throw DdsError("cannot create a publisher in partition " + partition);
  partition_publishers_[partition] = p;
  return p;
}

fdds::Subscriber* Participant::subscriber(const std::string& partition) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  if (partition.empty()) return subscriber_;
  auto it = partition_subscribers_.find(partition);
  if (it != partition_subscribers_.end()) return it->second;
  fdds::SubscriberQos qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  qos.partition().push_back(partition.c_str());
  fdds::Subscriber* s = participant_->create_subscriber(qos);
  if (s == nullptr) throw DdsError("cannot create a subscriber in partition " + partition);
  partition_subscribers_[partition] = s;
  return s;
}

fdds::DataWriter* Participant::writer(const std::string& topic_name, fdds::DataWriterListener* listener,
                                      int result_depth, const std::string& partition) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  fdds::DataWriter* w = publisher(partition)->create_datawriter(
      topic(topic_name), writer_qos(topic_name, result_depth), listener,
      listener ? fdds::StatusMask::all() : fdds::StatusMask::none());
  if (w == nullptr) throw DdsError("cannot create a writer on " + topic_name + denied_by(partition));
  writers_.push_back(w);
  return w;
}

void Participant::delete_writer(fdds::DataWriter* w) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  const auto it = std::find(writers_.begin(), writers_.end(), w);
  if (it == writers_.end()) return;
  writers_.erase(it);
  fdds::Publisher* p = const_cast<fdds::Publisher*>(w->get_publisher());
  p->delete_datawriter(w);
  // An empty partition publisher goes too: partitions come and go with clients.
  for (auto pit = partition_publishers_.begin(); pit != partition_publishers_.end(); ++pit) {
    if (pit->second == p && !p->has_datawriters()) {
      participant_->delete_publisher(p);
      partition_publishers_.erase(pit);
      break;
    }
  }
}

void Participant::delete_reader(fdds::DataReader* r) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  const auto it = std::find(readers_.begin(), readers_.end(), r);
  if (it == readers_.end()) return;
  readers_.erase(it);
  // Its listener runs no more once delete_datareader has returned.
  r->set_listener(nullptr);
  const_cast<fdds::Subscriber*>(r->get_subscriber())->delete_datareader(r);
}

size_t Participant::reader_count() const {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  return readers_.size();
}

fdds::DataReader* Participant::reader(fdds::TopicDescription* topic, fdds::DataReaderListener* listener,
                                      const std::string& partition, bool history) {
  std::lock_guard<std::recursive_mutex> lock(entities_mu_);
  // A filtered topic takes the QoS of the topic it filters.
  const auto* filtered = dynamic_cast<fdds::ContentFilteredTopic*>(topic);
  const std::string base = filtered != nullptr ? filtered->get_related_topic()->get_name() : topic->get_name();
  fdds::DataReaderQos qos = reader_qos(base);
  if (!history) qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  fdds::DataReader* r = subscriber(partition)->create_datareader(
      topic, qos, listener,
      listener ? fdds::StatusMask::data_available() << fdds::StatusMask::liveliness_changed()
                     << fdds::StatusMask::subscription_matched()
               : fdds::StatusMask::none());
  if (r == nullptr) throw DdsError("cannot create a reader on " + topic->get_name() + denied_by(partition));
  readers_.push_back(r);
  return r;
}

std::string Participant::denied_by(const std::string& partition) const {
  if (security_enclave_.empty()) return "";
  return " in partition '" + partition + "': the permissions of the security enclave " + security_enclave_ +
         " do not allow it (an analyst reads and writes only in its own partition, dds::client_partition of its "
         "name)";
}

uint64_t Participant::newcomer_holds() const { return hold_ ? hold_->holds() : 0; }

void Participant::shutdown() {
  if (participant_ == nullptr) return;
  if (hold_) participant_->set_listener(nullptr);
  for (fdds::DataReader* r : readers_) {
    r->set_listener(nullptr);
    const_cast<fdds::Subscriber*>(r->get_subscriber())->delete_datareader(r);
  }
  readers_.clear();
  for (fdds::DataWriter* w : writers_) const_cast<fdds::Publisher*>(w->get_publisher())->delete_datawriter(w);
  writers_.clear();
  for (auto& [name, p] : partition_publishers_) participant_->delete_publisher(p);
  partition_publishers_.clear();
  for (auto& [name, sub] : partition_subscribers_) participant_->delete_subscriber(sub);
  partition_subscribers_.clear();
  if (publisher_) participant_->delete_publisher(publisher_);
  if (subscriber_) participant_->delete_subscriber(subscriber_);
  for (auto& [n, t] : topics_) participant_->delete_topic(t);
  topics_.clear();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
}

}  // namespace ase::dds
