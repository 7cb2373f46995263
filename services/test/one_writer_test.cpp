// The one-writer topics, the command partitions and the wall clock's control readers (issue 14): who a
// reader takes samples from, and what a forged writer beside the real one can and cannot do.
#include <chrono>
#include <string>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <gtest/gtest.h>
#include <unistd.h>

#include "idl/cdcr_msgsPubSubTypes.h"

#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "services/test/dds_test_fixture.hpp"
#include "services/test/dds_test_support.hpp"
#include "services/topics.hpp"

namespace cdcr::dds {
namespace {

using test::wait_until;
using namespace std::chrono_literals;

// issue 14: a forged motor_raw of the next cycle, from a second writer, made the bridge run ahead of
// the plant in lockstep. A one-writer topic is read from the writer first heard; another is taken
// only after the first has been silent kWriterHandoverSilenceNs (a restarted service).
TEST_F(DdsTest, AOneWriterTopicIgnoresASecondWriterUntilTheFirstFallsSilent) {
  Participant plant = participant();
  Participant rogue = participant();
  Participant bridge = participant();
  const std::string name = topic(std::string(topics::kMotorRaw.name));
  const TopicSpec<msg::MotorRaw> spec{name, topics::kMotorRaw.writer_profile, topics::kMotorRaw.reader_profile,
                                      Writers::kOne};
  ASSERT_EQ(topics::kMotorRaw.writers, Writers::kOne);
  Writer<msg::MotorRaw> real(plant, spec);
  Writer<msg::MotorRaw> forged(rogue, spec);
  Reader<msg::MotorRaw> one(bridge, spec);
  Reader<msg::MotorRaw> any(bridge, name, spec.reader_profile);   // by name: every writer
  ASSERT_TRUE(wait_until([&] { return one.matched_writers() == 2 && real.matched_readers() == 2 &&
                                      forged.matched_readers() == 2; }, 5s));
  shm_.track(::getpid());

  msg::MotorRaw sample, got;
  // Writes cycle k from `w`; true when `one` took it within 2 s (the `any` reader always gets it).
  auto send = [&](Writer<msg::MotorRaw>& w, std::uint64_t k) {
    sample.header().cycle(k);
    EXPECT_EQ(w.write(sample), Result::kOk);
    const std::uint64_t dropped = one.foreign_samples_total();
    bool taken = false;
    wait_until([&] {
      taken = one.take(got) == Result::kOk && got.header().cycle() == k;
      return taken || one.foreign_samples_total() > dropped;
    }, 2s);
    msg::MotorRaw seen;
    EXPECT_TRUE(wait_until([&] { return any.take(seen) == Result::kOk && seen.header().cycle() == k; }, 2s)) << k;
    return taken;
  };
  EXPECT_TRUE(send(real, 1));
  EXPECT_FALSE(send(forged, 2));    // a second writer while the first is heard: dropped
  EXPECT_EQ(one.foreign_samples_total(), 1u);
  EXPECT_TRUE(send(real, 2));
  EXPECT_EQ(one.writer_changes_total(), 0u);

  std::this_thread::sleep_for(std::chrono::nanoseconds(kWriterHandoverSilenceNs) + 100ms);
  EXPECT_TRUE(send(forged, 1));     // the first silent long enough: the new writer is taken, counted
  EXPECT_EQ(one.writer_changes_total(), 1u);
  EXPECT_FALSE(send(real, 3));      // and now the old one is the second writer
  EXPECT_EQ(one.foreign_samples_total(), 2u);
  EXPECT_EQ(any.foreign_samples_total(), 0u);
}

// issue 14, wall clock: the control readers were KEEP_LAST 1, so a forged sample arriving after the
// real one and before the take replaced it in the history; the reader then dropped the forged one and
// the cycle was lost. Now their history keeps 4 and a take gives the newest sample of the topic's
// writer: the real one survives a forged one, and a backlog still yields only its newest (depth 1's
// semantics). Lockstep readers keep taking every sample in order.
TEST_F(DdsTest, AWallClockControlReaderKeepsTheRealSampleBesideAForgedOneAndGivesOnlyTheNewest) {
  NodeOptions wall;
  wall.domain_id = domain_;
  wall.qos_file = CDCR_QOS_FILE;
  wall.participant_profile = std::string(qos::kParticipantLocal);
  wall.clock = ClockMode::kWall;
  NodeOptions lockstep = wall;
  lockstep.clock = ClockMode::kLockstep;
  Participant plant = participant();
  Participant rogue = participant();
  Participant controller = make_participant(wall);
  Participant stepped = make_participant(lockstep);
  const std::string name = topic(std::string(topics::kTipState.name));
  const TopicSpec<msg::TipState> spec{name, topics::kTipState.writer_profile, topics::kTipState.reader_profile,
                                      Writers::kOne};
  Writer<msg::TipState> real(plant, spec);
  Writer<msg::TipState> forged(rogue, spec);
  Reader<msg::TipState> newest(controller, spec);
  Reader<msg::TipState> every(stepped, spec);
  EXPECT_FALSE(newest.reliable());   // the wall clock's profile, control_reader_wall
  EXPECT_TRUE(every.reliable());
  ASSERT_TRUE(wait_until([&] { return newest.matched_writers() == 2 && every.matched_writers() == 2 &&
                                      real.matched_readers() == 2 && forged.matched_readers() == 2; }, 5s));
  shm_.track(::getpid());

  msg::TipState sample, got;
  auto write = [&](Writer<msg::TipState>& w, std::uint64_t k) {
    sample.header().cycle(k);
    EXPECT_EQ(w.write(sample), Result::kOk) << k;
  };
  // Both readers take cycle 1 of the real writer, which makes it theirs.
  write(real, 1);
  ASSERT_TRUE(wait_until([&] { return newest.take(got) == Result::kOk && got.header().cycle() == 1; }, 2s));
  ASSERT_TRUE(wait_until([&] { return every.take(got) == Result::kOk && got.header().cycle() == 1; }, 2s));

  // The real cycle 2, then a forged "cycle 2" of the other writer, both delivered before the take.
  write(real, 2);
  write(forged, 2);
  sample.p_WT_m()[0] = 0.5;   // the forged one would move the tip
  write(forged, 2);
  sample.p_WT_m()[0] = 0.0;
  std::this_thread::sleep_for(300ms);
  ASSERT_EQ(newest.take(got), Result::kOk) << "the forged samples pushed the real cycle 2 out of the history";
  EXPECT_EQ(got.header().cycle(), 2u);
  EXPECT_EQ(got.p_WT_m()[0], 0.0);
  EXPECT_EQ(newest.foreign_samples_total(), 2u);
  EXPECT_EQ(newest.take(got), Result::kNoData);
  ASSERT_EQ(every.take(got), Result::kOk);
  EXPECT_EQ(got.header().cycle(), 2u);
  EXPECT_EQ(every.take(got), Result::kNoData);
  EXPECT_EQ(every.foreign_samples_total(), 2u);

  // A backlog of three real cycles (each delivered before the next is written): the wall-clock
  // reader gets the newest only, the lockstep one each in order.
  for (std::uint64_t k = 3; k <= 5; ++k) {
    write(real, k);
    std::this_thread::sleep_for(50ms);
  }
  std::this_thread::sleep_for(200ms);
  ASSERT_EQ(newest.take(got), Result::kOk);
  EXPECT_EQ(got.header().cycle(), 5u);
  EXPECT_EQ(newest.take(got), Result::kNoData);
  for (const std::uint64_t k : {3u, 4u, 5u}) {
    ASSERT_EQ(every.take(got), Result::kOk) << k;
    EXPECT_EQ(got.header().cycle(), k);
  }
  EXPECT_EQ(every.take(got), Result::kNoData);
}

// cdcr/cable_cmd goes in a partition a controller: a reader of "controller-*" hears every
// controller's writer and none in the default partition, the reader's participant knows each
// writer's partition from discovery, and WriterIds maps a writer to the id its partition names.
TEST_F(DdsTest, ACommandWritersPartitionNamesTheControllerItMayCommandAs) {
  Participant controllers = participant();
  Participant bridge = participant();
  const std::string name = topic(std::string(topics::kCableCmd.name));
  const TopicSpec<msg::CableCmd> spec{name, topics::kCableCmd.writer_profile, topics::kCableCmd.reader_profile,
                                      Writers::kAny, topics::kCableCmd.reader_partition};
  EXPECT_THROW(Writer<msg::CableCmd>(controllers, spec), std::invalid_argument);   // no partition of its own
  Writer<msg::CableCmd> a(controllers, spec, controller_partition("a"));
  Writer<msg::CableCmd> odd(controllers, spec, "elsewhere-a");                  // matches no reader
  Writer<msg::CableCmd> plain(controllers, name, spec.writer_profile);          // default partition
  Writer<msg::CableCmd> b(controllers, spec, controller_partition("b"));
  Reader<msg::CableCmd> reader(bridge, spec, spec.reader_profile);
  ASSERT_TRUE(wait_until([&] { return a.matched_readers() == 1 && b.matched_readers() == 1; }, 5s));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(reader.matched_writers(), 2);
  EXPECT_EQ(plain.matched_readers(), 0);
  EXPECT_EQ(odd.matched_readers(), 0);

  WriterIds writers(bridge);
  msg::CableCmd sample, got;
  EndpointGuid writer{};
  std::map<std::uint32_t, std::uint32_t> seen;   // the id its writer may command as -> the sample's id
  sample.controller_id(controller_id_of("b"));   // a claims b's id, b its own (one instance: one at a time)
  for (Writer<msg::CableCmd>* w : {&a, &b}) {
    const std::size_t before = seen.size();
    ASSERT_EQ(w->write(sample), Result::kOk);
    ASSERT_TRUE(wait_until([&] {
      while (reader.take(got, writer) == Result::kOk) seen[writers.id_of(writer)] = got.controller_id();
      return seen.size() > before;
    }, 5s));
  }
  EXPECT_EQ(seen.at(controller_id_of("a")), controller_id_of("b"));   // refused by the bridge: not a's id
  EXPECT_EQ(seen.at(controller_id_of("b")), controller_id_of("b"));   // taken
  std::array<char, 64> partition{};
  EXPECT_EQ(std::string_view(partition.data(), bridge.writer_partition(writer, partition)).substr(0, 11), "controller-");
  EXPECT_EQ(bridge.writer_partition(EndpointGuid{}, partition), 0u);   // an unknown writer: none
  EXPECT_EQ(controller_id_of_partition("controller-a"), controller_id_of("a"));
  EXPECT_EQ(controller_id_of_partition("controller-"), 0u);
  EXPECT_EQ(controller_id_of_partition("controller-a b"), 0u);
  EXPECT_EQ(controller_id_of_partition("elsewhere-a"), 0u);
}

// A live writer that changes its partition (Publisher::set_qos: Fast DDS checks no permissions then)
// keeps the one it was discovered with; one that gains a partition only by a change names no one.
TEST_F(DdsTest, AWriterThatChangesItsPartitionKeepsTheOneItWasDiscoveredWith) {
  namespace fdds = eprosima::fastdds::dds;
  using eprosima::fastrtps::types::ReturnCode_t;
  Participant bridge = participant();
  const std::string name = topic(std::string(topics::kCableCmd.name));
  const TopicSpec<msg::CableCmd> spec{name, topics::kCableCmd.writer_profile, topics::kCableCmd.reader_profile,
                                      Writers::kAny, topics::kCableCmd.reader_partition};
  Reader<msg::CableCmd> reader(bridge, spec, spec.reader_profile);
  // A rogue with raw Fast DDS: two writers, one in b's partition, one in the default one.
  fdds::DomainParticipant* rogue = fdds::DomainParticipantFactory::get_instance()->create_participant(
      static_cast<fdds::DomainId_t>(domain_), fdds::PARTICIPANT_QOS_DEFAULT);
  ASSERT_NE(rogue, nullptr);
  fdds::TypeSupport type(new msg::CableCmdPubSubType());
  type.register_type(rogue);
  fdds::Topic* rogue_topic = rogue->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::PublisherQos in_b = fdds::PUBLISHER_QOS_DEFAULT;
  in_b.partition().push_back("controller-b");
  fdds::Publisher* moved = rogue->create_publisher(in_b);
  fdds::Publisher* gained = rogue->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
  fdds::DataWriterQos wq = fdds::DATAWRITER_QOS_DEFAULT;
  wq.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
  wq.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
  wq.deadline().period = eprosima::fastrtps::Duration_t(0, 1'000'000);   // what control_reader accepts
  wq.liveliness().lease_duration = eprosima::fastrtps::Duration_t(0, 100'000'000);
  wq.liveliness().announcement_period = eprosima::fastrtps::Duration_t(0, 50'000'000);
  fdds::DataWriter* moved_writer = moved->create_datawriter(rogue_topic, wq);
  fdds::DataWriter* gained_writer = gained->create_datawriter(rogue_topic, wq);
  ASSERT_NE(moved_writer, nullptr);
  ASSERT_NE(gained_writer, nullptr);
  ASSERT_TRUE(wait_until([&] { return reader.matched_writers() == 1; }, 5s));   // the one in b's partition
  // Both into a's partition, then a command under a's id from each.
  fdds::PublisherQos in_a = fdds::PUBLISHER_QOS_DEFAULT;
  in_a.partition().push_back("controller-a");
  ASSERT_TRUE(moved->set_qos(in_a) == ReturnCode_t::RETCODE_OK);
  ASSERT_TRUE(gained->set_qos(in_a) == ReturnCode_t::RETCODE_OK);
  ASSERT_TRUE(wait_until([&] { return reader.matched_writers() == 2; }, 5s));
  std::this_thread::sleep_for(200ms);
  msg::CableCmd sample, got;
  sample.controller_id(controller_id_of("a"));
  WriterIds writers(bridge);
  EndpointGuid writer{};
  std::vector<std::uint32_t> ids;
  for (fdds::DataWriter* w : {moved_writer, gained_writer}) {
    ASSERT_TRUE(w->write(&sample));   // DataWriter::write(void*) returns bool in 2.9
    ASSERT_TRUE(wait_until([&] {
      bool took = false;
      while (reader.take(got, writer) == Result::kOk) {
        ids.push_back(writers.id_of(writer));
        took = true;
      }
      return took;
    }, 5s));
  }
  EXPECT_EQ(ids, (std::vector<std::uint32_t>{controller_id_of("b"), 0u}));   // neither speaks for a
  rogue->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(rogue);
}

TEST_F(DdsTest, WallClockParticipantsReadTheControlPathBestEffortAndLockstepOnesReliably) {
  NodeOptions options;
  options.domain_id = domain_;
  options.qos_file = CDCR_QOS_FILE;
  options.participant_profile = std::string(qos::kParticipantLocalUdp);
  options.clock = ClockMode::kWall;
  const Participant wall = make_participant(options);
  options.clock = ClockMode::kLockstep;
  const Participant lockstep = make_participant(options);
  const std::string name = topic(std::string(topics::kMotorState.name));
  Writer<msg::MotorState> writer(lockstep, name, topics::kMotorState.writer_profile);
  Reader<msg::MotorState> wall_reader(wall, name, topics::kMotorState.reader_profile);
  Reader<msg::MotorState> lockstep_reader(lockstep, name, topics::kMotorState.reader_profile);
  Reader<msg::MotorState> wall_recorder(wall, name, qos::kRecordReader);
  shm_.track(::getpid());
  EXPECT_FALSE(wall_reader.reliable());
  EXPECT_FALSE(wall_recorder.reliable());
  EXPECT_TRUE(lockstep_reader.reliable());
  // Best-effort readers on loopback listen on the topic's port of the data multicast group.
  EXPECT_EQ(wall_reader.multicast_port(), data_multicast_port(domain_, name));
  EXPECT_EQ(wall_recorder.multicast_port(), data_multicast_port(domain_, name));
  EXPECT_EQ(lockstep_reader.multicast_port(), 0);
  // The writer stays reliable in both modes, so either kind of reader matches and receives it.
  ASSERT_TRUE(wait_until([&] { return writer.matched_readers() == 3; }, 3s));
  // Matched on the writer's side is not yet on the best-effort reader's (a sample written in between
  // is lost to it, as best effort may): written again until both have it.
  msg::MotorState sample;
  sample.t_s(4.0);
  msg::MotorState got;
  bool wall_got = false, lockstep_got = false;
  ASSERT_TRUE(wait_until([&] {
    EXPECT_EQ(writer.write_stamped(sample), Result::kOk);
    std::this_thread::sleep_for(20ms);
    while (wall_reader.take(got) == Result::kOk) wall_got = wall_got || got.t_s() == 4.0;
    while (lockstep_reader.take(got) == Result::kOk) lockstep_got = lockstep_got || got.t_s() == 4.0;
    return wall_got && lockstep_got;
  }, 5s)) << "best-effort reader got it: " << wall_got << ", reliable reader: " << lockstep_got;
}

TEST_F(DdsTest, DataMulticastGroupIsValidatedAndPortsAreStablePerDomainAndTopic) {
  ParticipantConfig config{std::string(qos::kParticipantLocalUdp), CDCR_QOS_FILE, {}, {}};
  config.data_multicast_group = "127.0.0.1";
  const std::string message = invalid_argument_message([&] { Participant p(domain_, config); });
  EXPECT_NE(message.find("'127.0.0.1' is not an IPv4 multicast address"), std::string::npos) << message;
  config.data_multicast_group = "239.255.0.300";
  EXPECT_NE(invalid_argument_message([&] { Participant p(domain_, config); }).find("not an IPv4 multicast"),
            std::string::npos);
  // FNV-1a of the name: the same on every host and build; per domain its own 32 ports, above Fast DDS's.
  EXPECT_EQ(data_multicast_port(0, "cdcr/motor_state"), data_multicast_port(0, "cdcr/motor_state"));
  for (const std::string_view t : {topics::kMotorState.name, topics::kTipState.name, topics::kCableCmd.name}) {
    EXPECT_EQ(data_multicast_port(5, t) - data_multicast_port(4, t), 32);
    EXPECT_GE(data_multicast_port(0, t), 20000);
    EXPECT_LT(data_multicast_port(kMaxDomainId, t), 20000 + 32 * (kMaxDomainId + 1));
  }
}

}  // namespace
}  // namespace cdcr::dds
