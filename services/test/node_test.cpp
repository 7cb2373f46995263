// Common service options, ids and the lockstep acknowledgement.
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <thread>

#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <unistd.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include "idl/cdcr_msgsPubSubTypes.h"
#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "services/participant.hpp"
#include "services/topics.hpp"

namespace cdcr::dds {
namespace {

TEST(Node, ControllerIdsAreAboveEveryServiceIdAndDistinct) {
  const std::uint32_t a = controller_id_of("fnitsmc-a"), b = controller_id_of("ann-b");
  EXPECT_NE(a, b);
  EXPECT_GE(a, 0x80000000u);
  EXPECT_GT(a, msg::MAX_SERVICES);
  EXPECT_EQ(a, controller_id_of("fnitsmc-a"));
  EXPECT_NE(controller_id_of("A"), controller_id_of("a"));
}

TEST(Node, ClockModesParseAndBadOnesAreNamed) {
  EXPECT_EQ(parse_clock_mode("wall"), ClockMode::kWall);
  EXPECT_EQ(parse_clock_mode("lockstep"), ClockMode::kLockstep);
  try {
    parse_clock_mode("fast");
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("fast"), std::string::npos);
  }
}

TEST(Node, EnvironmentSetsDefaultsAndBadValuesAreRefused) {
  ::setenv("CDCR_DOMAIN", "42", 1);
  ::setenv("CDCR_CLOCK", "lockstep", 1);
  NodeOptions o = NodeOptions::from_environment();
  EXPECT_EQ(o.domain_id, 42u);
  EXPECT_EQ(o.clock, ClockMode::kLockstep);
  ::setenv("CDCR_DOMAIN", "300", 1);
  EXPECT_THROW(NodeOptions::from_environment(), std::invalid_argument);
  ::setenv("CDCR_DOMAIN", "7x", 1);
  EXPECT_THROW(NodeOptions::from_environment(), std::invalid_argument);
  ::unsetenv("CDCR_DOMAIN");
  ::unsetenv("CDCR_CLOCK");
  o = NodeOptions::from_environment();
  EXPECT_EQ(o.domain_id, 0u);
  EXPECT_EQ(o.clock, ClockMode::kWall);
  EXPECT_TRUE(std::filesystem::exists(o.qos_file)) << o.qos_file;
  EXPECT_EQ(o.log_level, "info");
  ::setenv("CDCR_LOG_LEVEL", "warn", 1);
  EXPECT_EQ(NodeOptions::from_environment().log_level, "warn");
  ::setenv("CDCR_LOG_LEVEL", "loud", 1);
  EXPECT_THROW(NodeOptions::from_environment(), std::invalid_argument);
  ::unsetenv("CDCR_LOG_LEVEL");
}

TEST(Node, RealTimePriorityFromTheEnvironmentIsCheckedAndApplied) {
  ::setenv("CDCR_RT_PRIORITY", "20", 1);
  EXPECT_EQ(NodeOptions::from_environment().rt_priority, 20);
  ::setenv("CDCR_RT_PRIORITY", "100", 1);
  EXPECT_THROW(NodeOptions::from_environment(), std::invalid_argument);
  ::unsetenv("CDCR_RT_PRIORITY");
  EXPECT_EQ(NodeOptions::from_environment().rt_priority, 0);

  // make_participant switches the calling thread (whose policy DDS's threads inherit) to SCHED_FIFO,
  // or says why not. On a thread of its own, so the test process keeps its scheduler.
  NodeOptions o = NodeOptions::from_environment();
  o.domain_id = 23;
  o.rt_priority = 7;
  int policy = -1;
  sched_param param{};
  std::string error;
  std::thread([&] {
    try {
      const Participant p = make_participant(o);
      pthread_getschedparam(pthread_self(), &policy, &param);
    } catch (const std::runtime_error& e) {
      error = e.what();
    }
  }).join();
  if (error.empty()) {
    EXPECT_EQ(policy, SCHED_FIFO);
    EXPECT_EQ(param.sched_priority, 7);
  } else {
    EXPECT_NE(::geteuid(), 0u) << "root was refused SCHED_FIFO: " << error;
    EXPECT_NE(error.find("--rt-priority 7"), std::string::npos) << error;
  }
}

TEST(Node, CharFieldsAreTruncatedAndTerminated) {
  std::array<char, 8> field{};
  copy_to_field(field, "0123456789");
  EXPECT_EQ(field_view(field), "0123456");
  copy_to_field(field, "ab");
  EXPECT_EQ(field_view(field), "ab");
  field.fill('x');  // not terminated: the view stops at the array's end
  EXPECT_EQ(field_view(field).size(), 8u);
}

TEST(ControllerNames, OnlyTheNameOfItsIdIsTakenAndOthersAreLabelledById) {
  ControllerNames names;
  const std::uint32_t a = controller_id_of("fnitsmc-a");
  const std::uint32_t b = controller_id_of("ann-b");
  EXPECT_EQ(names.label(a).view(), fmt::format("0x{:08x}", a)) << "unknown: the id";
  EXPECT_FALSE(names.learn(a, "ann-b")) << "another controller's name under a's id";
  EXPECT_EQ(names.label(a).view(), fmt::format("0x{:08x}", a));
  EXPECT_TRUE(names.learn(a, "fnitsmc-a"));
  EXPECT_EQ(names.label(a).view(), "fnitsmc-a");
  std::array<char, 32> field{};
  copy_to_field(field, "ann-b");
  EXPECT_TRUE(names.learn(b, field));
  EXPECT_EQ(names.label(b).view(), "ann-b");
  // Text that would forge a log line is no name, even under the id it hashes to.
  EXPECT_FALSE(ControllerNames::is_name_of(controller_id_of("x\n[info] forged"), "x\n[info] forged"));
  EXPECT_FALSE(ControllerNames::is_name_of(controller_id_of(""), ""));
  EXPECT_EQ(names.label(0).view(), "none");
  EXPECT_EQ(names.label(msg::SERVICE_ID_MOTOR_BRIDGE).view(), "motor_bridge");
  EXPECT_EQ(names.label(msg::SERVICE_ID_PLANT).view(), "plant");
  // Full: the oldest name makes room.
  for (std::size_t i = 0; i < ControllerNames::kCapacity - 1; ++i) {
    const std::string n = "c" + std::to_string(i);
    ASSERT_TRUE(names.learn(controller_id_of(n), n));
  }
  EXPECT_EQ(names.label(a).view(), fmt::format("0x{:08x}", a));
  EXPECT_EQ(names.label(b).view(), "ann-b");
}

// Under CDCR_ROS2_NAMES a topic is what a ROS 2 node's subscription looks for (rmw_fastrtps: "rt/" + the
// topic, the message's type name); a reader of the plain name no longer matches.
TEST(Ros2Names, ARos2NodesSubscriptionReceivesTheSamplesAndThePlainNameDoesNot) {
  namespace fdds = eprosima::fastdds::dds;
  EXPECT_EQ(ros2_type_name("cdcr::msg::TipState"), "cdcr_msgs::msg::dds_::TipState_");
  EXPECT_EQ(ros2_type_name("other::Type"), "other::Type");
  constexpr std::uint32_t kDomain = 56;
  ParticipantConfig config{"cdcr_local_udp", CDCR_QOS_FILE, "", {}, {}};
  config.ros2_names = true;
  const Participant ros_side(kDomain, config);
  Writer<msg::TipState> writer(ros_side, topics::kTipState);
  const Participant plain_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  Reader<msg::TipState> plain_reader(plain_side, topics::kTipState);

  // The subscription as rmw_fastrtps makes it: its own participant (on the host's loopback UDP, as the
  // system's profile), the ROS 2 names, the ROS 2 default QoS (reliable, volatile, keep last 10).
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  fdds::DomainParticipantQos pqos;
  pqos.transport().use_builtin_transports = false;
  auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
  udp->interfaceWhiteList.emplace_back("127.0.0.1");
  pqos.transport().user_transports.push_back(udp);
  fdds::DomainParticipant* node = factory->create_participant(kDomain, pqos);
  ASSERT_NE(node, nullptr);
  auto* type = new msg::TipStatePubSubType();
  type->setName("cdcr_msgs::msg::dds_::TipState_");
  fdds::TypeSupport support(type);
  ASSERT_EQ(support.register_type(node), ReturnCode_t::RETCODE_OK);
  fdds::Topic* topic = node->create_topic("rt/cdcr/tip_state", "cdcr_msgs::msg::dds_::TipState_", fdds::TOPIC_QOS_DEFAULT);
  fdds::Subscriber* subscriber = node->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  fdds::DataReaderQos qos = fdds::DATAREADER_QOS_DEFAULT;
  qos.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  qos.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
  qos.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
  qos.history().depth = 10;
  fdds::DataReader* reader = subscriber->create_datareader(topic, qos);
  ASSERT_NE(reader, nullptr);

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (writer.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched_readers(), 0) << "the ROS 2-style subscription never matched";
  std::this_thread::sleep_for(std::chrono::milliseconds(300));   // reliable: both directions matched
  msg::TipState sent;
  sent.header().cycle(4242);
  sent.p_WT_m({0.01, 0.02, 0.29});
  ASSERT_EQ(writer.write(sent), Result::kOk);
  msg::TipState got;
  fdds::SampleInfo info;
  bool received = false;
  while (!received && std::chrono::steady_clock::now() < deadline) {
    received = reader->take_next_sample(&got, &info) == ReturnCode_t::RETCODE_OK && info.valid_data;
    if (!received) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE(received);
  EXPECT_EQ(got.header().cycle(), 4242u);
  EXPECT_DOUBLE_EQ(got.p_WT_m()[2], 0.29);
  msg::TipState plain;
  EXPECT_NE(plain_reader.take(plain), Result::kOk) << "a reader of the plain name matched the ROS 2 topic";
  EXPECT_EQ(plain_reader.matched_writers(), 0);
  node->delete_contained_entities();
  factory->delete_participant(node);

  // With DDS Security: refused, naming both.
  ParticipantConfig secure = config;
  secure.security = SecurityFiles{"/nonexistent", "x"};
  EXPECT_THROW(Participant(kDomain, secure), std::invalid_argument);
}

TEST(StepAcker, SaysHelloUntilTheFirstAckThenAcknowledgesSteps) {
  constexpr std::uint32_t kDomain = 61;
  const Participant service_side(kDomain, "cdcr_local", CDCR_QOS_FILE);
  const Participant plant_side(kDomain, "cdcr_local", CDCR_QOS_FILE);
  Reader<msg::StepAck> acks(plant_side, topics::kStepAck);
  StepAcker acker(service_side, 1234, ClockMode::kLockstep);
  StepAcker wall(service_side, 99, ClockMode::kWall);
  EXPECT_TRUE(acker.lockstep());
  EXPECT_FALSE(wall.lockstep());
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  msg::StepAck got;
  int hellos = 0;
  acker.poll_hello(false);   // inputs not matched yet: nothing sent
  while (hellos < 2 && std::chrono::steady_clock::now() < deadline) {
    acker.poll_hello(true);
    wall.poll_hello(true);
    while (acks.take(got) == Result::kOk) {
      EXPECT_EQ(got.service_id(), 1234u);
      EXPECT_EQ(got.step(), 0u);
      ++hellos;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(hellos, 2) << "a hello every 200 ms until the first ack";
  acker.ack(5);
  wall.ack(5);
  bool acked = false;
  while (!acked && std::chrono::steady_clock::now() < deadline) {
    acker.poll_hello(true);  // after an ack: no more hellos
    while (acks.take(got) == Result::kOk) {
      EXPECT_EQ(got.step(), 5u);
      EXPECT_EQ(got.header().cycle(), 5u);
      acked = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(acked);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  acker.poll_hello(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(acks.take(got), Result::kNoData);
  // No step for a second (the plant died; a new one counts only hellos): hello again (issue 14).
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  bool hello_again = false;
  while (!hello_again && std::chrono::steady_clock::now() < deadline + std::chrono::seconds(5)) {
    acker.poll_hello(true);
    while (acks.take(got) == Result::kOk) hello_again = hello_again || got.step() == 0u;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_TRUE(hello_again);
}

}  // namespace
}  // namespace cdcr::dds
