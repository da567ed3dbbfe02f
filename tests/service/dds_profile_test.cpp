// The loopback transport has two sources, deploy/fastdds-loopback.xml and
// loopback_qos() in code; this test holds them equal, field by field, so the
// packet test (isolation_test.sh) proves both. Each test runs in its own
// process (gtest_discover_tests): Fast DDS's XML profiles are process-global.
#include <gtest/gtest.h>

#include <fastdds/dds/log/Log.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>

#include <memory>
#include <string>

#include "dds/dds_support.h"

namespace {

using eprosima::fastdds::rtps::SharedMemTransportDescriptor;
using eprosima::fastdds::rtps::UDPv4TransportDescriptor;
namespace fdds = eprosima::fastdds::dds;

const std::string kLoopbackXml = std::string(ASE_SOURCE_DIR) + "/deploy/fastdds-loopback.xml";
const std::string kLanXml = std::string(ASE_SOURCE_DIR) + "/deploy/fastdds-lan.xml";

template <class Descriptor>
const Descriptor* find_transport(const fdds::DomainParticipantQos& qos) {
  for (const auto& t : qos.transport().user_transports) {
    if (const auto* d = dynamic_cast<const Descriptor*>(t.get())) return d;
  }
  return nullptr;
}

TEST(DdsProfile, LoopbackXmlEqualsTheCodeConfiguration) {
  const fdds::DomainParticipantQos code = ase::dds::loopback_qos();
  const ase::dds::ParticipantConfig xml = ase::dds::participant_config(kLoopbackXml);
  EXPECT_NE(xml.source.find("fastdds-loopback.xml"), std::string::npos);
  for (const fdds::DomainParticipantQos* q : {&code, &xml.qos}) {
    EXPECT_FALSE(q->transport().use_builtin_transports);
    ASSERT_EQ(q->transport().user_transports.size(), 2u);
    const auto* udp = find_transport<UDPv4TransportDescriptor>(*q);
    const auto* shm = find_transport<SharedMemTransportDescriptor>(*q);
    ASSERT_NE(udp, nullptr);
    ASSERT_NE(shm, nullptr);
    ASSERT_EQ(udp->interfaceWhiteList.size(), 1u);
    EXPECT_EQ(udp->interfaceWhiteList[0], "127.0.0.1");
    ASSERT_EQ(q->wire_protocol().builtin.initialPeersList.size(), 1u);
    EXPECT_EQ(eprosima::fastrtps::rtps::IPLocator::ip_to_string(
                  *q->wire_protocol().builtin.initialPeersList.begin()),
              "127.0.0.1");
  }
  const auto* udp_c = find_transport<UDPv4TransportDescriptor>(code);
  const auto* udp_x = find_transport<UDPv4TransportDescriptor>(xml.qos);
  EXPECT_EQ(udp_c->sendBufferSize, udp_x->sendBufferSize);
  EXPECT_EQ(udp_c->receiveBufferSize, udp_x->receiveBufferSize);
  EXPECT_EQ(udp_c->maxInitialPeersRange, udp_x->maxInitialPeersRange);
  EXPECT_EQ(find_transport<SharedMemTransportDescriptor>(code)->segment_size(),
            find_transport<SharedMemTransportDescriptor>(xml.qos)->segment_size());
  EXPECT_EQ(ase::dds::describe_transports(code), ase::dds::describe_transports(xml.qos));
  // Metatraffic and user unicast locators: none set in either (Fast DDS then
  // derives them from the whitelisted interface).
  EXPECT_EQ(code.wire_protocol().builtin.metatrafficUnicastLocatorList.size(),
            xml.qos.wire_protocol().builtin.metatrafficUnicastLocatorList.size());
}

TEST(DdsProfile, LanProfileIsInEffectWithMulticastDiscoveryOnEveryInterface) {
  const ase::dds::ParticipantConfig lan = ase::dds::participant_config(kLanXml);
  EXPECT_FALSE(lan.qos.transport().use_builtin_transports);
  const auto* udp = find_transport<UDPv4TransportDescriptor>(lan.qos);
  ASSERT_NE(udp, nullptr);
  EXPECT_TRUE(udp->interfaceWhiteList.empty());
  EXPECT_EQ(udp->sendBufferSize, 4u * 1024 * 1024);
  const auto* shm = find_transport<SharedMemTransportDescriptor>(lan.qos);
  ASSERT_NE(shm, nullptr);
  EXPECT_EQ(shm->segment_size(), 64u * 1024 * 1024);
  EXPECT_TRUE(lan.qos.wire_protocol().builtin.initialPeersList.empty());
}

TEST(DdsProfile, MissingProfileFileIsRefusedNamingIt) {
  try {
    ase::dds::participant_config("/nonexistent/ase-profile.xml");
    FAIL() << "a missing profile file was accepted";
  } catch (const ase::dds::DdsError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/ase-profile.xml"), std::string::npos) << e.what();
  }
}

// Fast DDS's own log (its default consumer writes to stdout) must not land in
// a client's stdout, where `ase-client --json` writes its document: one CI run
// of security_test.sh read a document followed by another line. The first
// Participant routes it to stderr.
TEST(DdsProfile, FastDdsLogGoesToStderrAndNeverToStdout) {
  ase::dds::Participant participant(177, "", "log-routing");  // built-in loopback configuration
  const std::string marker = "ase-log-routing-marker";
  testing::internal::CaptureStdout();
  testing::internal::CaptureStderr();
  EPROSIMA_LOG_ERROR(ASE_TEST, marker);
  fdds::Log::Flush();
  const std::string out = testing::internal::GetCapturedStdout();
  const std::string err = testing::internal::GetCapturedStderr();
  EXPECT_EQ(out.find(marker), std::string::npos) << "stdout: " << out;
  EXPECT_NE(err.find(marker), std::string::npos) << "stderr: " << err;
}

}  // namespace
