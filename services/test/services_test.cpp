// Tests of the Fast DDS layer through the project's XML profile (deploy/qos/cdcr_qos.xml).
// Every test runs in its own random domain with topic names unique to its process, so parallel ctest
// runs cannot cross-talk, and checks that its processes leave no Fast DDS segment in /dev/shm.
#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/publisher/qos/PublisherQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <gtest/gtest.h>

#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "services/stop_signals.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"
#include "services/test/dds_test_fixture.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::dds {
namespace {

using test::wait_until;
using namespace std::chrono_literals;

// ---- the leftover check itself ---------------------------------------------------------------------

TEST(ShmTracker, BlamesOnlyFilesThatAppearedAfterItWasMade) {
  const std::string stem = "fastrtps_cdcr_tracker_test_" + std::to_string(::getpid());
  const std::string stale = stem + "_stale";   // e.g. a port of a process SIGKILLed before this test
  const std::string fresh = stem + "_fresh";
  const auto path = [](const std::string& name) { return "/dev/shm/" + name; };
  const int stale_fd = ::open(path(stale).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  ASSERT_GE(stale_fd, 0) << std::strerror(errno);
  test::ShmTracker shm;
  const int fresh_fd = ::open(path(fresh).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0600);
  ASSERT_GE(fresh_fd, 0) << std::strerror(errno);

  shm.track(::getpid());   // this process holds both open, as a participant would
  EXPECT_TRUE(shm.tracked().contains(stale));
  EXPECT_TRUE(shm.tracked().contains(fresh));
  EXPECT_TRUE(shm.leftovers().empty());   // both are in use
  ::close(stale_fd);
  ::close(fresh_fd);
  EXPECT_EQ(shm.leftovers(), std::vector<std::string>{fresh});
  EXPECT_EQ(shm.remove_leftovers(), 1u);
  EXPECT_FALSE(std::filesystem::exists(path(fresh)));
  EXPECT_TRUE(std::filesystem::exists(path(stale)));   // not the tracker's to remove
  std::filesystem::remove(path(stale));
}

// ---- the generated types --------------------------------------------------------------------------

template <class T>
void expect_plain_and_padding_free(const char* name) {
  typename PubSubTypeOf<T>::type support;
  EXPECT_TRUE(support.is_bounded()) << name;
  EXPECT_TRUE(support.is_plain()) << name;
  // Plain for Fast DDS means "memory layout == CDR layout": the C++ object is exactly its members,
  // with no padding, so a sample's serialised size is its sizeof.
  EXPECT_EQ(sizeof(T), T::getMaxCdrSerializedSize()) << name;
}

TEST(DdsIdl, EveryTopicTypeIsBoundedPlainAndPaddingFree) {
  expect_plain_and_padding_free<msg::ImuRaw>("ImuRaw");
  expect_plain_and_padding_free<msg::MotorRaw>("MotorRaw");
  expect_plain_and_padding_free<msg::MotorTorqueCmd>("MotorTorqueCmd");
  expect_plain_and_padding_free<msg::GroundTruth>("GroundTruth");
  expect_plain_and_padding_free<msg::TipState>("TipState");
  expect_plain_and_padding_free<msg::MotorState>("MotorState");
  expect_plain_and_padding_free<msg::Reference>("Reference");
  expect_plain_and_padding_free<msg::CableCmd>("CableCmd");
  expect_plain_and_padding_free<msg::ControllerStatus>("ControllerStatus");
  expect_plain_and_padding_free<msg::ActiveController>("ActiveController");
  expect_plain_and_padding_free<msg::SupervisorRequest>("SupervisorRequest");
  expect_plain_and_padding_free<msg::SupervisorReply>("SupervisorReply");
  expect_plain_and_padding_free<msg::SystemStatus>("SystemStatus");
  expect_plain_and_padding_free<msg::SimClock>("SimClock");
  expect_plain_and_padding_free<msg::StepAck>("StepAck");
}

TEST(DdsIdl, SharedTopicsAreKeyedBySourceAndSingleWriterTopicsAreNot) {
  // Keyed by source: a long-lived writer per key (controllers, services answering lockstep steps).
  EXPECT_TRUE(msg::CableCmd::isKeyDefined());
  EXPECT_TRUE(msg::ControllerStatus::isKeyDefined());
  EXPECT_TRUE(msg::StepAck::isKeyDefined());
  // Not keyed: every CLI invocation is a new client; instances would pile up (10 allowed by default).
  EXPECT_FALSE(msg::SupervisorRequest::isKeyDefined());
  EXPECT_FALSE(msg::SupervisorReply::isKeyDefined());
  // Unkeyed: the control topics with one writer.
  EXPECT_FALSE(msg::ImuRaw::isKeyDefined());
  EXPECT_FALSE(msg::TipState::isKeyDefined());
  EXPECT_FALSE(msg::MotorState::isKeyDefined());
  EXPECT_FALSE(msg::ActiveController::isKeyDefined());
}

// ---- configuration errors -------------------------------------------------------------------------

TEST_F(DdsTest, ConfigurationErrorsNameTheValueAndTheLimit) {
  EXPECT_NE(invalid_argument_message([] { Participant p(300, "cdcr_local", CDCR_QOS_FILE); })
                .find("domain_id = 300 is above the maximum 232"),
            std::string::npos);
  EXPECT_NE(invalid_argument_message([] { Participant p(1, "no_such_participant", CDCR_QOS_FILE); })
                .find("'no_such_participant'"),
            std::string::npos);
  EXPECT_NE(invalid_argument_message([] { Participant p(1, "cdcr_local", "/nonexistent/qos.xml"); })
                .find("/nonexistent/qos.xml"),
            std::string::npos);
  {
    ::unsetenv(kProfilesFileEnv);
    EXPECT_NE(invalid_argument_message([] { Participant p(1, "cdcr_local"); }).find(kProfilesFileEnv),
              std::string::npos);
    ::setenv(kProfilesFileEnv, CDCR_QOS_FILE, 1);
    Participant from_env(domain_, "cdcr_local");
    EXPECT_EQ(from_env.profiles_file(), CDCR_QOS_FILE);
    ::unsetenv(kProfilesFileEnv);
  }
  // Security: an identity is required, and a missing file is named (before Fast DDS sees anything).
  const std::string no_pki = ::testing::TempDir() + "cdcr_no_pki";
  std::filesystem::create_directories(no_pki);
  const auto secure = [&](const std::string& identity) {
    Participant p(1, ParticipantConfig{"cdcr_local_udp", CDCR_QOS_FILE, {}, SecurityFiles{no_pki, identity}});
  };
  EXPECT_NE(invalid_argument_message([&] { secure(""); }).find("without an identity"), std::string::npos);
  EXPECT_NE(invalid_argument_message([&] { secure("plant"); }).find(no_pki + "/identity_ca.pem"), std::string::npos);
  // A host file adds profiles (using the main file's transports); a profile in neither file names both.
  const std::string host_file = ::testing::TempDir() + "cdcr_host_profiles.xml";
  {
    std::ofstream out(host_file);
    out << R"(<?xml version="1.0" encoding="UTF-8" ?>
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"><profiles>
  <participant profile_name="cdcr_test_host_only"><rtps><useBuiltinTransports>false</useBuiltinTransports>
    <userTransports><transport_id>cdcr_udp_loopback</transport_id></userTransports></rtps></participant>
</profiles></dds>)";
  }
  EXPECT_NO_THROW(Participant(domain_, ParticipantConfig{"cdcr_test_host_only", CDCR_QOS_FILE, host_file, {}}));
  EXPECT_NE(invalid_argument_message([&] {
              Participant p(domain_, ParticipantConfig{"cdcr_not_anywhere", CDCR_QOS_FILE, host_file, {}});
            }).find("nor in '" + host_file + "'"),
            std::string::npos);

  Participant p = participant();
  EXPECT_NE(invalid_argument_message([&] { Writer<msg::TipState> w(p, topic("t"), "no_such_writer"); })
                .find("'no_such_writer'"),
            std::string::npos);
  Writer<msg::TipState> tip(p, topic("t"), qos::kControlWriter);
  EXPECT_NE(invalid_argument_message([&] { Reader<msg::MotorState> r(p, topic("t"), qos::kControlReader); })
                .find("already has type"),
            std::string::npos);
  shm_.track(::getpid());
}

// Issue 14: a well-formed profile that cannot match never matched, and nothing said so.
TEST_F(DdsTest, IncompatibleQosIsCountedOnBothSides) {
  Participant writer_side = participant();
  Participant reader_side = participant();
  const std::string name = topic("cdcr/tip_state");
  // A VOLATILE writer cannot serve a TRANSIENT_LOCAL reader.
  Writer<msg::TipState> writer(writer_side, name, qos::kLockstepWriter);
  Reader<msg::TipState> reader(reader_side, name, qos::kControlReader);
  shm_.track(::getpid());
  EXPECT_TRUE(wait_until(
      [&] { return writer_side.incompatible_qos_total() > 0 && reader_side.incompatible_qos_total() > 0; }, 5s))
      << "writer side " << writer_side.incompatible_qos_total() << ", reader side "
      << reader_side.incompatible_qos_total();
  EXPECT_EQ(reader.matched_writers(), 0);
  // A compatible pair on another topic adds nothing.
  const std::uint64_t before = reader_side.incompatible_qos_total();
  Writer<msg::TipState> good_writer(writer_side, topic("cdcr/tip_state_ok"), qos::kControlWriter);
  Reader<msg::TipState> good_reader(reader_side, topic("cdcr/tip_state_ok"), qos::kControlReader);
  ASSERT_TRUE(wait_until([&] { return good_reader.matched_writers() == 1; }, 5s));
  EXPECT_EQ(reader_side.incompatible_qos_total(), before);
}

TEST_F(DdsTest, EndpointsOutliveTheParticipantObjectThatMadeThem) {
  std::optional<Participant> p(participant());
  const std::string name = topic("cdcr/motor_state");
  Writer<msg::MotorState> writer(*p, name, qos::kControlWriter);
  Reader<msg::MotorState> reader(*p, name, qos::kControlReader);
  shm_.track(::getpid());
  p.reset();   // the DDS participant stays until the last endpoint is gone
  ASSERT_TRUE(wait_until([&] { return reader.matched_writers() == 1; }, 3s));
  msg::MotorState sample;
  sample.t_s(3.0);
  ASSERT_EQ(writer.write_stamped(sample), Result::kOk);
  msg::MotorState got;
  ASSERT_TRUE(wait_until([&] { return reader.take(got) == Result::kOk; }, 2s));
  EXPECT_EQ(got.t_s(), 3.0);
}

// ---- in-process data path -------------------------------------------------------------------------

TEST_F(DdsTest, ControlPathSampleRoundTripsThroughTheXmlProfile) {
  Participant writer_side = participant();
  Participant reader_side = participant();
  Writer<msg::TipState> writer(writer_side, topic(std::string(topics::kTipState.name)),
                               topics::kTipState.writer_profile);
  Reader<msg::TipState> reader(reader_side, topic(std::string(topics::kTipState.name)),
                               topics::kTipState.reader_profile);
  WaitLoop loop;
  loop.attach(reader);
  ASSERT_TRUE(wait_until([&] { return writer.matched_readers() == 1 && reader.matched_writers() == 1; }, 3s));
  shm_.track(::getpid());

  msg::TipState sent;
  sent.t_s(12.5);
  sent.p_WT_m({0.01, -0.02, 0.28});
  sent.v_WT_mps({0.1, 0.2, -0.3});
  sent.a_WT_mps2({1.0, -2.0, 3.0});
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) sent.cov_pv()[i][j] = 1e-6 * (i + 1) + 1e-7 * j;
  }
  sent.status_flags(msg::TIP_VALID | msg::TIP_ENCODER_STALE);
  const std::uint64_t before_ns = monotonic_ns();
  ASSERT_EQ(writer.write_stamped(sent), Result::kOk);

  msg::TipState got;
  ASSERT_EQ(loop.wait(2s), Wake::kData);
  ASSERT_EQ(reader.take(got), Result::kOk);
  EXPECT_EQ(got, sent);   // every field, bit for bit
  EXPECT_EQ(got.header().seq(), 1u);
  EXPECT_GE(got.header().stamp_ns(), before_ns);
  EXPECT_LE(got.header().stamp_ns(), monotonic_ns());
  EXPECT_EQ(reader.take(got), Result::kNoData);

  // take_latest drains: of three samples written back to back the newest survives (KEEP_LAST 1).
  for (int k = 0; k < 3; ++k) {
    sent.t_s(20.0 + k);
    ASSERT_EQ(writer.write_stamped(sent), Result::kOk);
  }
  ASSERT_TRUE(wait_until([&] { return reader.take_latest(got) == Result::kOk && got.t_s() == 22.0; }, 2s));
  EXPECT_EQ(got.header().seq(), 4u);
}

TEST_F(DdsTest, LatchedTopicGivesTheLastDecisionToALateReader) {
  Participant supervisor = participant();
  Writer<msg::ActiveController> writer(supervisor, topic(std::string(topics::kActiveController.name)),
                                       topics::kActiveController.writer_profile);
  msg::ActiveController decision;
  decision.active_id(msg::CONTROLLER_ID_FIRST + 1);
  decision.standby_id(msg::CONTROLLER_ID_FIRST);
  decision.effective_cycle(1000);
  ASSERT_EQ(writer.write_stamped(decision), Result::kOk);   // nobody listens yet

  Participant bridge = participant();
  Reader<msg::ActiveController> reader(bridge, topic(std::string(topics::kActiveController.name)),
                                       topics::kActiveController.reader_profile);
  msg::ActiveController got;
  ASSERT_TRUE(wait_until([&] { return reader.take(got) == Result::kOk; }, 3s));   // TRANSIENT_LOCAL
  EXPECT_EQ(got, decision);
  shm_.track(::getpid());
}

TEST_F(DdsTest, DeadlineMissesAreCountedOnceTheWriterStops) {
  Participant a = participant();
  Participant b = participant();
  const std::string name = topic(std::string(topics::kMotorState.name));
  Writer<msg::MotorState> writer(a, name, qos::kControlWriter);
  Reader<msg::MotorState> reader(b, name, qos::kControlReader);
  ASSERT_TRUE(wait_until([&] { return reader.matched_writers() == 1; }, 3s));
  shm_.track(::getpid());

  // 300 ms at 1 kHz: the reader gets data; the count while writing is reported, not asserted
  // (a loaded 2-core CI host may stall a thread past 5 ms).
  msg::MotorState sample;
  int received = 0;
  auto next = Clock::now();
  const std::uint64_t misses_at_start = reader.deadline_missed_total();
  for (int k = 0; k < 300; ++k) {
    writer.write_stamped(sample);
    while (reader.take(sample) == Result::kOk) ++received;
    next += 1ms;
    std::this_thread::sleep_until(next);
  }
  const std::uint64_t misses_while_writing = reader.deadline_missed_total() - misses_at_start;
  EXPECT_GT(received, 100);

  const std::uint64_t at_stop = reader.deadline_missed_total();
  const auto stop = Clock::now();
  std::this_thread::sleep_for(100ms);
  const std::uint64_t after = reader.deadline_missed_total() - at_stop;
  const double silent_ms = ms_since(stop);
  std::printf("[ figures ] received %d/300, deadline misses while writing %llu, in %.0f ms of silence %llu"
              " (5 ms deadline: expect ~%.0f), writer's offered misses %llu\n",
              received, static_cast<unsigned long long>(misses_while_writing), silent_ms,
              static_cast<unsigned long long>(after), silent_ms / 5.0,
              static_cast<unsigned long long>(writer.offered_deadline_missed_total()));
  // 100 ms of silence is 20 deadline periods; at least half must be counted even on a slow host.
  // Fast DDS 2.9.1 counts a few more than fit (measured 24 in 104 ms: it re-arms the timer slightly
  // early), so the upper bound only rules out counting something else than periods.
  EXPECT_GE(after, 10u);
  EXPECT_LE(after, static_cast<std::uint64_t>(1.5 * silent_ms / 5.0) + 2);
  EXPECT_GE(writer.offered_deadline_missed_total(), 10u);
}

// ---- processes ------------------------------------------------------------------------------------

TEST_F(DdsTest, LivelinessIsLostWhenTheWriterProcessIsKilled) {
  const std::string name = topic("cdcr/motor_state");
  {
    // The reader is on UDP only: the writer (SHM + UDP) may die holding a mutex of a shared-memory
    // port it sends to, and Fast DDS 2.9.1 then crashes the receiving participant's teardown in
    // SharedMemTransport::delete_input_channel (seen ~1 run in 20; eProsima/Fast-DDS #4728, #4737).
    // The services run on UDP by default for the same reason (services/node.hpp).
    Participant p(domain_, std::string(qos::kParticipantLocalUdp), CDCR_QOS_FILE);
    Reader<msg::MotorState> reader(p, name, qos::kControlReader);
    Child child({CDCR_DDS_TEST_HELPER, "writer", std::to_string(domain_), name});
    ASSERT_TRUE(child.wait_for_output("ready", 5s)) << child.output();
    msg::MotorState sample;
    ASSERT_TRUE(wait_until(
        [&] { return reader.take(sample) == Result::kOk && reader.liveliness().alive == 1; }, 5s));
    shm_.track(child.pid());
    shm_.track(::getpid());
    EXPECT_EQ(reader.liveliness().not_alive, 0);
    const std::uint64_t misses_before = reader.deadline_missed_total();

    ASSERT_EQ(::kill(child.pid(), SIGKILL), 0);
    const auto killed = Clock::now();
    ASSERT_TRUE(child.wait_exit(2s).has_value());
    LivelinessCounts live;
    ASSERT_TRUE(wait_until([&] { live = reader.liveliness(); return live.alive == 0; }, 4s));
    const double lost_after_ms = ms_since(killed);
    const std::uint64_t misses = reader.deadline_missed_total() - misses_before;
    std::printf("[ figures ] liveliness lost %.0f ms after SIGKILL (lease 250 ms); not_alive %d, "
                "losses %llu, deadline misses meanwhile %llu\n",
                lost_after_ms, live.not_alive, static_cast<unsigned long long>(live.losses_total),
                static_cast<unsigned long long>(misses));
    // Lost through the writer's 250 ms liveliness lease, not the 1 s participant lease: the writer
    // is still matched but not alive.
    EXPECT_EQ(live.not_alive, 1);
    EXPECT_EQ(live.losses_total, 1u);
    EXPECT_LT(lost_after_ms, 900.0);
    EXPECT_GE(misses, 10u);   // the deadline fires long before the lease (5 ms vs 250 ms)
  }
  // A SIGKILLed process cannot unlink its files (its segment and its own port). `fastdds shm clean`
  // removes the transport's dead segments; it does not know data-sharing pools (fast_datasharing_*)
  // nor ports without a lock file, which the tracker removes: files this test's processes used that
  // no live process maps or holds open.
  const std::size_t left_by_kill = shm_.leftovers().size();
  ASSERT_EQ(std::system("fastdds shm clean > /dev/null 2>&1"), 0);
  const std::size_t left_after_tool = shm_.leftovers().size();
  const std::size_t removed = shm_.remove_leftovers();
  std::printf("[ figures ] the killed writer left %zu Fast DDS file(s) in /dev/shm; `fastdds shm clean` "
              "removed %zu, the test %zu\n",
              left_by_kill, left_by_kill - left_after_tool, removed);
  EXPECT_GT(left_by_kill, 0u);   // else the tracking saw nothing and TearDown's check proves nothing
}

TEST_F(DdsTest, WaitLoopReturnsOnDataTimeoutAndStopRequest) {
  Participant p = participant();
  const std::string name = topic("cdcr/reference");
  Writer<msg::Reference> writer(p, name, qos::kControlWriter);
  Reader<msg::Reference> reader(p, name, qos::kControlReader);
  WaitLoop loop;
  loop.attach(reader);
  ASSERT_TRUE(wait_until([&] { return reader.matched_writers() == 1; }, 3s));
  shm_.track(::getpid());

  auto t0 = Clock::now();
  EXPECT_EQ(loop.wait(30ms), Wake::kTimeout);
  EXPECT_GE(ms_since(t0), 29.0);

  msg::Reference sample;
  ASSERT_EQ(writer.write_stamped(sample), Result::kOk);
  EXPECT_EQ(loop.wait(2s), Wake::kData);
  EXPECT_EQ(reader.take(sample), Result::kOk);

  // run() blocks in wait(10 s) until another thread asks it to stop.
  int wakes = 0;
  std::atomic<bool> started{false};
  Clock::time_point requested;
  std::thread stopper([&] {
    while (!started) std::this_thread::sleep_for(1ms);
    std::this_thread::sleep_for(50ms);
    requested = Clock::now();
    loop.request_stop();
  });
  started = true;
  const Wake end = loop.run(10s, [&](Wake) { ++wakes; return true; });
  const double exit_ms = ms_since(requested);
  stopper.join();
  std::printf("[ figures ] run() returned %.2f ms after request_stop()\n", exit_ms);
  EXPECT_EQ(end, Wake::kStop);
  EXPECT_EQ(wakes, 0);
  EXPECT_LT(exit_ms, 100.0);
  EXPECT_TRUE(loop.stop_requested());
  EXPECT_EQ(loop.wait(10s), Wake::kStop);   // stays stopped, without blocking
}

TEST_F(DdsTest, SignalStopsTheLoopThroughTheSelfPipe) {
  struct sigaction before {};
  ::sigaction(SIGTERM, nullptr, &before);
  Participant p = participant();
  Reader<msg::Reference> reader(p, topic("cdcr/reference"), qos::kControlReader);
  WaitLoop loop;
  loop.attach(reader);
  shm_.track(::getpid());
  {
    StopOnSignals stopper(loop);
    EXPECT_THROW(StopOnSignals second(loop), std::logic_error);
    const auto t0 = Clock::now();
    std::thread([] {
      std::this_thread::sleep_for(20ms);
      ::kill(::getpid(), SIGTERM);
    }).detach();
    EXPECT_EQ(loop.run(5s, [](Wake) { return true; }), Wake::kStop);
    EXPECT_LT(ms_since(t0), 1000.0);
    EXPECT_EQ(stopper.last_signal(), SIGTERM);
  }
  struct sigaction after {};
  ::sigaction(SIGTERM, nullptr, &after);
  EXPECT_EQ(after.sa_handler, before.sa_handler);   // the previous handler is back
}

TEST_F(DdsTest, SigtermMakesAChildLoopExitZero) {
  Child child({CDCR_DDS_TEST_HELPER, "loop", std::to_string(domain_), topic("cdcr/motor_state")});
  ASSERT_TRUE(child.wait_for_output("ready", 5s)) << child.output();
  shm_.track(child.pid());
  ASSERT_FALSE(shm_.tracked().empty());   // the child's participant segments are being watched
  const auto t0 = Clock::now();
  ASSERT_EQ(::kill(child.pid(), SIGTERM), 0);
  const auto status = child.wait_exit(3s);
  const double exit_ms = ms_since(t0);
  ASSERT_TRUE(status.has_value()) << "child still running 3 s after SIGTERM";
  std::printf("[ figures ] child exited %.1f ms after SIGTERM\n", exit_ms);
  ASSERT_TRUE(WIFEXITED(*status)) << "killed by signal " << (WIFSIGNALED(*status) ? WTERMSIG(*status) : 0);
  EXPECT_EQ(WEXITSTATUS(*status), 0);
  EXPECT_NE(child.output().find("stopped 15"), std::string::npos) << child.output();
  EXPECT_LT(exit_ms, 2000.0);
}

// A hung service (its loop stuck in a wake-up, as a controller was inside a Fast DDS 2.9.1 write)
// ends itself with exit code 6 for its launcher to restart, a SIGTERM that the hung loop never sees
// notwithstanding; waiting idle longer than the watchdog's limit is no hang, and a stop the loop
// sees disarms it (SIGTERM to an idle one still exits 0).
TEST_F(DdsTest, TheWatchdogEndsAHungLoopWithCodeSixAndNotAnIdleOrStoppedOne) {
  {
    Child child({CDCR_DDS_TEST_HELPER, "hang", std::to_string(domain_), topic("cdcr/motor_state")});
    ASSERT_TRUE(child.wait_for_output("ready", 5s)) << child.output();
    shm_.track(child.pid());
    // Idle for 1.5 s in 1 s waits, five times the 300 ms limit: not ended for it.
    ASSERT_TRUE(child.wait_for_output("hanging", 10s)) << "ended while idle: " << child.output();
    // A SIGTERM to the hung process (a launcher stopping it) does not disarm the watchdog.
    ASSERT_EQ(::kill(child.pid(), SIGTERM), 0);
    const auto status = child.wait_exit(10s);
    ASSERT_TRUE(status.has_value()) << "a hung loop still running 10 s later";
    ASSERT_TRUE(WIFEXITED(*status)) << "killed by signal " << (WIFSIGNALED(*status) ? WTERMSIG(*status) : 0);
    EXPECT_EQ(WEXITSTATUS(*status), exit_code::kHung);
  }
  {
    Child child({CDCR_DDS_TEST_HELPER, "hang", std::to_string(domain_), topic("cdcr/motor_state")});
    ASSERT_TRUE(child.wait_for_output("ready", 5s)) << child.output();
    shm_.track(child.pid());
    ASSERT_EQ(::kill(child.pid(), SIGTERM), 0);
    const auto status = child.wait_exit(5s);
    ASSERT_TRUE(status.has_value());
    ASSERT_TRUE(WIFEXITED(*status));
    EXPECT_EQ(WEXITSTATUS(*status), 0);
    EXPECT_NE(child.output().find("stopped 15"), std::string::npos) << child.output();
  }
}

}  // namespace
}  // namespace cdcr::dds
