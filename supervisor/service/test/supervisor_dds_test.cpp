// The supervisor on DDS, in-process: a fake bridge/estimator/controllers thread answers the
// supervisor's decisions; the real client functions talk to it. Domains 30-39 (docs: helper "sup").
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "services/controller_names.hpp"
#include "services/node.hpp"
#include "services/record_batch.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"
#include "supervisor/service/client.hpp"
#include "supervisor/service/supervisor_node.hpp"

extern char** environ;

namespace cdcr::supervisor {
namespace {

using namespace std::chrono_literals;

dds::Participant participant(std::uint32_t domain) {
  return dds::Participant(domain, std::string(dds::qos::kParticipantLocal), CDCR_QOS_FILE);
}

/// Polls `condition` until it holds or `timeout` passes.
template <class F>
bool eventually(F&& condition, std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (condition()) return true;
    std::this_thread::sleep_for(5ms);
  }
  return condition();
}

/// Plays the plant (rig/motor_raw(k): the wall-clock supervisor's cycle), the motor bridge
/// (motor_state(k), then waits for reference(k); applied_controller_id follows
/// active_controller from its effective cycle), the estimator (tip = last reference: perfect
/// tracking) and two controllers ("a", "b": status and cable commands).
class FakeSystem {
 public:
  explicit FakeSystem(std::uint32_t domain)
      : p_(participant(domain)),
        motor_state_(p_, dds::topics::kMotorState),
        motor_raw_(p_, dds::topics::kMotorRaw),
        tip_state_(p_, dds::topics::kTipState),
        status_(p_, dds::topics::kControllerStatus),
        cmd_a_(p_, dds::topics::kCableCmd, dds::controller_partition("a")),
        cmd_b_(p_, dds::topics::kCableCmd, dds::controller_partition("b")),
        batches_a_(p_, dds::controller_id_of("a"), dds::controller_partition("a")),
        batches_b_(p_, dds::controller_id_of("b"), dds::controller_partition("b")),
        forged_(p_, dds::topics::kRecordBatch, dds::controller_partition("a")),   // a's own partition
        forged_plant_(p_, dds::topics::kRecordBatch, dds::controller_partition("a")),
        reference_(p_, dds::topics::kReference),
        active_(p_, dds::topics::kActiveController) {
    // As the controllers do: each command goes on cdcr/cable_cmd and into the controller's record
    // batch, which is where the wall-clock supervisor reads it.
    dds::record_into(cmd_a_, batches_a_);
    dds::record_into(cmd_b_, batches_b_);
    loop_.attach(reference_);
    thread_ = std::thread([this] { run(); });
  }
  ~FakeSystem() {
    loop_.request_stop();
    thread_.join();
  }

  std::atomic<std::uint64_t> cycle{0};
  std::atomic<std::uint64_t> references_ok{0};
  std::atomic<std::uint64_t> first_missing_cycle{0};
  std::atomic<std::uint64_t> references_missing{0};
  std::atomic<std::uint64_t> references_wrong{0};
  std::atomic<std::uint32_t> applied{0};
  std::atomic<std::uint64_t> switched_at{0};      // cycle at which applied changed to a new id last
  std::atomic<std::uint64_t> effective_cycle{0};  // of the last decision
  std::atomic<std::uint32_t> last_trajectory_id{0};
  std::atomic<std::uint32_t> decision_active{0};
  std::atomic<std::uint32_t> decision_standby{0};
  /// Set: on the next cycle the bridge falls back to the decision's standby, as if the active died.
  std::atomic<bool> fall_back{false};
  /// Set: b skips every 10th cycle's command (a controller that misses cycles).
  std::atomic<bool> b_skips{false};
  /// Set: a batch under a's id carrying commands of b for every cycle (a's batch is no place for them).
  std::atomic<bool> forge_b_in_a{false};
  /// Set: from a's writer, batches under the plant's id (to keep a dead plant "alive").
  std::atomic<bool> forge_plant_in_a{false};
  /// Readers the controllers' status writer ever matched (the supervisor's, and any client's).
  std::int32_t controller_status_readers_total() const { return status_.matched_readers_total(); }
  /// Readers of a's cdcr/cable_cmd writer (the wall-clock supervisor has none).
  std::int32_t cable_cmd_readers() const { return cmd_a_.matched_readers(); }

 private:
  void publish_controllers(std::uint64_t k) {
    for (const char* name : {"a", "b"}) {
      const std::uint32_t id = dds::controller_id_of(name);
      if (k % 20 == 1) {
        msg::ControllerStatus s;
        s.controller_id(id);
        dds::copy_to_field(s.name(), name);
        s.lifecycle(msg::LIFECYCLE_ACTIVE);
        s.role(applied == id ? msg::ROLE_ACTIVE : msg::ROLE_SHADOW);
        status_.write_stamped(s);
      }
      msg::CableCmd c;
      c.controller_id(id);
      c.header().cycle(k);
      if (name[0] == 'a') cmd_a_.write_stamped(c);
      else if (!(b_skips && k % 10 == 0)) cmd_b_.write_stamped(c);
    }
    if (forge_b_in_a && k % 50 == 0) {
      auto batch = std::make_unique<msg::RecordBatch>();
      batch->source_id(dds::controller_id_of("a"));
      for (std::uint64_t j = k - 49; j <= k; ++j) {
        msg::CableCmd c;
        c.controller_id(dds::controller_id_of("b"));
        c.header().cycle(j);
        dds::append_entry(*batch, c);
      }
      forged_.write_stamped(*batch);
    }
    if (forge_plant_in_a && k % 50 == 0) {
      auto batch = std::make_unique<msg::RecordBatch>();
      batch->source_id(msg::SERVICE_ID_PLANT);
      msg::GroundTruth g;
      g.header().cycle(k);
      dds::append_entry(*batch, g);
      forged_plant_.write_stamped(*batch);
    }
  }

  void run() {
    // Start once the supervisor listens, so no cycle is lost to discovery.
    while (!loop_.stop_requested() && (motor_state_.matched_readers() == 0 || motor_raw_.matched_readers() == 0 ||
                                       reference_.matched_writers() == 0))
      loop_.wait(5ms);
    msg::ActiveController decision;
    msg::Reference ref;
    msg::TipState tip;
    tip.p_WT_m({0.0, 0.0, 0.30});
    tip.status_flags(msg::TIP_VALID);
    msg::MotorState ms;
    msg::MotorRaw raw;
    for (std::uint64_t k = 1; !loop_.stop_requested(); ++k) {
      const auto next = std::chrono::steady_clock::now() + 500us;   // pacing only: ~2 kHz at most
      if (active_.take_latest(decision) == dds::Result::kOk) {
        effective_cycle = decision.effective_cycle();
        decision_active = decision.active_id();
        decision_standby = decision.standby_id();
      }
      const std::uint32_t want = (decision.flags() & msg::ACTIVE_ESTOP) == 0 ? decision.active_id() : 0;
      if (fall_back.exchange(false)) {
        applied = decision.standby_id();
        ms.fallbacks_total(ms.fallbacks_total() + 1);
        decision.active_id(decision.standby_id());   // the bridge's own view until the supervisor answers
      } else if (want != 0 && k >= decision.effective_cycle() && applied != want) {
        applied = want;
        switched_at = k;
      }
      publish_controllers(k);
      tip.header().cycle(k);
      tip_state_.write_stamped(tip);
      ms.header().cycle(k);
      ms.header().origin_stamp_ns(1000 * k);
      ms.t_s(0.001 * static_cast<double>(k));
      ms.applied_controller_id(applied);
      ms.bridge_mode(applied != 0 ? msg::BRIDGE_APPLYING : msg::BRIDGE_FAILSAFE_PRETENSION);
      motor_state_.write_stamped(ms);
      // The plant's sample of the cycle, stamped as the motor_state's origin (write(), not stamped).
      raw.header().cycle(k);
      raw.header().stamp_ns(1000 * k);
      raw.header().origin_stamp_ns(1000 * k);
      raw.t_s(ms.t_s());
      motor_raw_.write(raw);
      cycle = k;
      // Lockstep-like: the supervisor answers every motor_state(k) with reference(k).
      bool got = false;
      const auto give_up = std::chrono::steady_clock::now() + 200ms;
      while (!got && !loop_.stop_requested() && std::chrono::steady_clock::now() < give_up) {
        loop_.wait(10ms);
        while (reference_.take(ref) == dds::Result::kOk) {
          if (ref.header().cycle() != k || ref.header().origin_stamp_ns() != 1000 * k) {
            ++references_wrong;
            continue;
          }
          got = true;
          ++references_ok;
          last_trajectory_id = ref.trajectory_id();
          // The tip follows a tracked reference only: an idle one repeats the supervisor's own view of
          // the tip, which is the origin before the first tip_state reached it (a loop of zeros).
          if (ref.segment() != msg::SEGMENT_NONE) tip.p_WT_m(ref.p_WT_m());
        }
      }
      // Before the first answer, the supervisor's reader may not have matched this writer yet (the
      // match is not symmetric in time): those cycles are discovery, not a missed answer.
      if (!got && !loop_.stop_requested() && references_ok > 0 && references_missing++ == 0) first_missing_cycle = k;
      std::this_thread::sleep_until(next);
    }
  }

  dds::Participant p_;
  dds::Writer<msg::MotorState> motor_state_;
  dds::Writer<msg::MotorRaw> motor_raw_;
  dds::Writer<msg::TipState> tip_state_;
  dds::Writer<msg::ControllerStatus> status_;
  dds::Writer<msg::CableCmd> cmd_a_, cmd_b_;
  dds::RecordBatcher batches_a_, batches_b_;
  dds::Writer<msg::RecordBatch> forged_;
  dds::Writer<msg::RecordBatch> forged_plant_;   // one source a writer (record_batch_writer: 1 instance)
  dds::Reader<msg::Reference> reference_;
  dds::Reader<msg::ActiveController> active_;
  dds::WaitLoop loop_;
  std::thread thread_;
};

/// The supervisor node on its own thread.
class SupervisorThread {
 public:
  SupervisorThread(std::uint32_t domain, SupervisorSettings settings)
      : p_(participant(domain)), node_(p_, std::move(settings), model::NominalParams{}, dds::ClockMode::kWall) {
    thread_ = std::thread([this] { ok_ = node_.run(); });
  }
  ~SupervisorThread() {
    node_.request_stop();
    thread_.join();
  }
  bool ok() const { return ok_; }
  std::uint64_t batch_entries_refused_total() const { return node_.batch_entries_refused_total(); }
  std::uint64_t unbound_batches_total() const { return node_.unbound_batches_total(); }

 private:
  dds::Participant p_;
  SupervisorNode node_;
  std::thread thread_;
  std::atomic<bool> ok_{true};
};

/// The health entry of service `id` in a system status, or nullptr.
const msg::ServiceHealth* find_service(const msg::SystemStatus& status, std::uint32_t id) {
  for (std::uint32_t i = 0; i < status.service_count() && i < msg::MAX_SERVICES; ++i)
    if (status.services()[i].service_id() == id) return &status.services()[i];
  return nullptr;
}

SupervisorSettings quick_settings() {
  SupervisorSettings s;
  s.approach_ramp_s = 0.2;
  s.approach_hold_s = 0.1;
  // Long enough that a status of the track segment (every 0.1 s) reaches a `wait` whose new reader
  // is still being discovered on a loaded host: the fake runs up to 2x real time.
  s.trajectory_duration_s = 3.0;
  s.default_active = std::string("a");   // std::string: GCC 12 warns falsely (-Wrestrict) on the literal
  s.default_standby = std::string("b");
  return s;
}

TEST(SupervisorDds, SwitchRunAndWaitThroughTheRealClient) {
  constexpr std::uint32_t kDomain = 31;
  SupervisorThread supervisor(kDomain, quick_settings());
  FakeSystem fake(kDomain);
  const dds::Participant client = participant(kDomain);
  ClientOptions options;
  options.timeout_s = 5.0;   // generous on a loaded machine: the test is about the answer, not the time

  ASSERT_TRUE(eventually([&] { return fake.applied == dds::controller_id_of("a"); }, 5000ms))
      << "the bridge never saw the default decision";
  // The supervisor needs both controllers' status before b can be switched to.
  ASSERT_TRUE(eventually([&] { return fake.cycle > 100; }, 5000ms));

  const ClientReply unknown = send_request(client, msg::COMMAND_SWITCH, "zzz", -1.0, options);
  EXPECT_EQ(unknown.exit_code, cdcr::exit_code::kRejected) << unknown.message;
  EXPECT_EQ(unknown.result, msg::RESULT_INVALID_ARGUMENT);

  const std::uint64_t before = fake.cycle;
  const ClientReply reply = send_request(client, msg::COMMAND_SWITCH, "b", -1.0, options);
  ASSERT_EQ(reply.exit_code, cdcr::exit_code::kOk) << reply.message;
  EXPECT_EQ(reply.result, msg::RESULT_OK);
  EXPECT_NE(reply.message.find("switched to b"), std::string::npos) << reply.message;
  // The reply came only once the bridge applied b, at the planned cycle: 50 after the newest cycle
  // the supervisor had seen, which may lag the fake's own count on a loaded host (a CI run: effective
  // 167 with the fake at 118 when the request left). Half the lead as slack still tells a planned
  // switch from an immediate one.
  EXPECT_EQ(fake.applied, dds::controller_id_of("b"));
  EXPECT_GE(fake.effective_cycle, before + 50 - 25);
  // The fake applies a decision from the first cycle it has read it (a real bridge does the same):
  // at E unless the latched sample reached it late on a loaded host.
  EXPECT_GE(fake.switched_at, fake.effective_cycle);
  EXPECT_LE(fake.switched_at, fake.effective_cycle + 10);

  // run: approach, track, hold; `wait` sees every state the test names.
  const ClientReply run = send_request(client, msg::COMMAND_RUN, "circle", -1.0, options);
  ASSERT_EQ(run.exit_code, cdcr::exit_code::kOk) << run.message;
  WaitCondition tracking;
  tracking.segment = msg::SEGMENT_TRACK;
  const WaitResult tracked = wait_for_status(client, tracking, 20.0);
  EXPECT_EQ(tracked.exit_code, cdcr::exit_code::kOk) << tracked.message;
  EXPECT_NE(fake.last_trajectory_id, 0u);
  WaitCondition held;
  held.state = msg::SYSTEM_HOLD;
  held.trajectory_time_s = 3.0;
  const WaitResult done = wait_for_status(client, held, 20.0);
  ASSERT_EQ(done.exit_code, cdcr::exit_code::kOk) << done.message;
  ASSERT_TRUE(done.status.has_value());
  EXPECT_EQ(done.status->segment(), msg::SEGMENT_HOLD);
  EXPECT_EQ(done.status->active_controller_id(), dds::controller_id_of("b"));
  EXPECT_EQ(done.status->switches_total(), 1u);

  // status: the table names the controllers, without a reader of a controller's topic (issue 14: a
  // leaving client's reader of cdcr/controller_status triggered a Fast DDS 2.9.1 deadlock).
  const std::int32_t status_readers_before = fake.controller_status_readers_total();
  const StatusReport report = query_status(client, options);
  ASSERT_EQ(report.reply.exit_code, cdcr::exit_code::kOk) << report.reply.message;
  std::this_thread::sleep_for(300ms);   // a reader it made would have been matched by now
  EXPECT_EQ(fake.controller_status_readers_total(), status_readers_before);
  const std::string text = format_status_text(report);
  EXPECT_NE(text.find("active:     b"), std::string::npos) << text;
  EXPECT_NE(text.find("standby:    a"), std::string::npos) << text;
  EXPECT_NE(format_status_json(report).find("\"state\": \"hold\""), std::string::npos);

  // e-stop reaches the bridge through active_controller; wait on the state.
  ASSERT_EQ(send_request(client, msg::COMMAND_ESTOP, "", -1.0, options).exit_code, cdcr::exit_code::kOk);
  EXPECT_TRUE(eventually([&] { return fake.applied == 0u || fake.last_trajectory_id == 0u; }, 5000ms));
  WaitCondition estop;
  estop.state = msg::SYSTEM_ESTOP;
  EXPECT_EQ(wait_for_status(client, estop, 5.0).exit_code, cdcr::exit_code::kOk);
  // What cannot come in e-stop without a reset is said at once, not after the timeout; idle can come.
  const auto waited_s = [&](const WaitCondition& c, double timeout_s, WaitResult& result) {
    const auto t0 = std::chrono::steady_clock::now();
    result = wait_for_status(client, c, timeout_s);
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  WaitResult unreachable;
  const double unreachable_s = waited_s(held, 30.0, unreachable);
  EXPECT_EQ(unreachable.exit_code, cdcr::exit_code::kUnreachable) << unreachable.message;
  EXPECT_LT(unreachable_s, 10.0) << "the wait for hold in e-stop ran towards its 30 s timeout";
  EXPECT_NE(unreachable.message.find("estop"), std::string::npos) << unreachable.message;
  WaitCondition idle_after_reset;
  idle_after_reset.state = msg::SYSTEM_IDLE;
  idle_after_reset.segment = msg::SEGMENT_NONE;
  WaitResult idle_wait;
  waited_s(idle_after_reset, 0.5, idle_wait);
  EXPECT_EQ(idle_wait.exit_code, cdcr::exit_code::kNoAnswer) << "a reset leads there: " << idle_wait.message;
  WaitCondition fault_in_estop;
  fault_in_estop.state = msg::SYSTEM_FAULT;
  EXPECT_FALSE(condition_unreachable(fault_in_estop, *unreachable.status)) << "a drive fault can come in e-stop";
  EXPECT_EQ(send_request(client, msg::COMMAND_RUN, "circle", -1.0, options).exit_code, cdcr::exit_code::kRejected);

  // Every motor_state(k) got reference(k), with the origin stamp carried over.
  EXPECT_GT(fake.references_ok, 500u);
  EXPECT_EQ(fake.references_missing, 0u) << "first at cycle " << fake.first_missing_cycle;
  EXPECT_EQ(fake.references_wrong, 0u);
  EXPECT_TRUE(supervisor.ok());
}

TEST(SupervisorDds, BridgeFallbackIsRecordedAndTheDecisionRepublished) {
  constexpr std::uint32_t kDomain = 34;
  SupervisorThread supervisor(kDomain, quick_settings());
  FakeSystem fake(kDomain);
  const dds::Participant observer = participant(kDomain);
  dds::Reader<msg::SystemStatus> status(observer, dds::topics::kSystemStatus);
  const std::uint32_t a = dds::controller_id_of("a");
  const std::uint32_t b = dds::controller_id_of("b");
  ASSERT_TRUE(eventually([&] { return fake.applied == a && fake.decision_standby == b && fake.cycle > 100; }, 5000ms));
  // The default decision comes before the supervisor has heard from the controllers: fall back only
  // once its status lists both (else "a" is no live standby yet, rightly).
  msg::SystemStatus last;
  const auto lists = [&](std::uint32_t id) {
    const msg::ServiceHealth* h = find_service(last, id);
    return h != nullptr && h->last_seen_ns() != 0;
  };
  ASSERT_TRUE(eventually([&] { status.take_latest(last); return lists(a) && lists(b); }, 5000ms))
      << "the supervisor never listed both controllers";
  fake.fall_back = true;
  EXPECT_TRUE(eventually([&] { return fake.decision_active == b; }, 5000ms)) << "no republished decision";
  EXPECT_EQ(fake.decision_standby, a) << "a's status is still fresh: it stays the standby";
  EXPECT_TRUE(eventually(
      [&] {
        status.take_latest(last);
        return last.fallbacks_total() == 1 && last.active_controller_id() == b;
      },
      5000ms))
      << "fallbacks " << last.fallbacks_total();
  EXPECT_NE(dds::field_view(last.last_event()).find("fallback from a to b"), std::string_view::npos)
      << dds::field_view(last.last_event());
  EXPECT_EQ(last.state(), msg::SYSTEM_IDLE) << "a fallback alone is no fault";
}

TEST(SupervisorDds, WallClockHealthComesFromTheControllersRecordBatches) {
  // The wall-clock supervisor reads no cdcr/cable_cmd: a controller's skipped cycles reach its
  // health table through the controller's record batches, and a batch may carry only its own
  // source's commands.
  constexpr std::uint32_t kDomain = 54;
  SupervisorThread supervisor(kDomain, quick_settings());
  FakeSystem fake(kDomain);
  const dds::Participant observer = participant(kDomain);
  dds::Reader<msg::SystemStatus> status(observer, dds::topics::kSystemStatus);
  const std::uint32_t a = dds::controller_id_of("a");
  const std::uint32_t b = dds::controller_id_of("b");
  msg::SystemStatus last;
  const auto entry = [&](std::uint32_t id) { return find_service(last, id); };
  ASSERT_TRUE(eventually([&] { status.take_latest(last); return entry(a) != nullptr && entry(b) != nullptr; }, 5000ms));
  ASSERT_TRUE(eventually([&] { return fake.cycle > 200; }, 5000ms));
  status.take_latest(last);
  const std::uint64_t b_misses_before = entry(b)->deadline_misses_total();
  fake.b_skips = true;
  EXPECT_TRUE(eventually(
      [&] {
        status.take_latest(last);
        return entry(b) != nullptr && entry(b)->deadline_misses_total() >= b_misses_before + 5 &&
               entry(b)->health() == msg::HEALTH_DEGRADED;
      },
      5000ms))
      << "b's skipped cycles never reached the health table";
  EXPECT_EQ(entry(a)->deadline_misses_total(), 0u);
  EXPECT_EQ(fake.cable_cmd_readers(), 0) << "the wall-clock supervisor subscribed to cdcr/cable_cmd";
  fake.b_skips = false;
  // Forged: b's commands in a batch under a's id. They are refused, so b's count does not move
  // from them (b itself sends every cycle again).
  ASSERT_TRUE(eventually([&] { status.take_latest(last); return entry(b)->health() == msg::HEALTH_OK; }, 5000ms));
  const std::uint64_t b_misses = entry(b)->deadline_misses_total();
  fake.forge_b_in_a = true;
  EXPECT_TRUE(eventually([&] { return supervisor.batch_entries_refused_total() >= 100; }, 5000ms))
      << "refused " << supervisor.batch_entries_refused_total();
  std::this_thread::sleep_for(300ms);   // three more status periods
  status.take_latest(last);
  EXPECT_EQ(entry(b)->deadline_misses_total(), b_misses) << "the forged entries moved b's count";
  fake.forge_b_in_a = false;
  // Forged: batches under the plant's id from a's writer (its partition names a): refused whole.
  EXPECT_EQ(supervisor.unbound_batches_total(), 0u);
  fake.forge_plant_in_a = true;
  EXPECT_TRUE(eventually([&] { return supervisor.unbound_batches_total() >= 3; }, 5000ms))
      << "refused " << supervisor.unbound_batches_total();
  EXPECT_TRUE(supervisor.ok());
}

TEST(SupervisorDds, ClientWithoutSupervisorExitsThreeWithinTheTimeout) {
  constexpr std::uint32_t kDomain = 32;
  const auto start = std::chrono::steady_clock::now();
  const dds::Participant client = participant(kDomain);
  const ClientReply reply = send_request(client, msg::COMMAND_STATUS, "", -1.0, ClientOptions{});
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_EQ(reply.exit_code, cdcr::exit_code::kNoAnswer);
  EXPECT_EQ(reply.message, "no supervisor answered on domain 32 within 2 s");
  EXPECT_GE(elapsed_s, 2.0);
  EXPECT_LT(elapsed_s, 5.0);
  WaitCondition idle;
  idle.state = msg::SYSTEM_IDLE;
  const WaitResult waited = wait_for_status(client, idle, 0.5);
  EXPECT_EQ(waited.exit_code, cdcr::exit_code::kNoAnswer);
  EXPECT_NE(waited.message.find("no supervisor answered on domain 32"), std::string::npos) << waited.message;
}

/// Runs the executable with `args` and the environment `env` added; returns its pid.
pid_t spawn(const std::vector<std::string>& args, const std::vector<std::string>& env) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<std::string> env_strings(env);
  for (char** e = environ; *e != nullptr; ++e) env_strings.emplace_back(*e);
  std::vector<char*> envp;
  for (std::string& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  pid_t pid = -1;
  if (posix_spawn(&pid, argv[0], nullptr, nullptr, argv.data(), envp.data()) != 0) return -1;
  return pid;
}

/// The exit code, or nullopt if it did not end within `timeout`.
std::optional<int> wait_exit(pid_t pid, std::chrono::milliseconds timeout) {
  int status = 0;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    std::this_thread::sleep_for(10ms);
  }
  return std::nullopt;
}

TEST(SupervisorDds, ExecutableServesWithNoArgumentsAndStopsCleanlyOnSigterm) {
  const std::string exe = CDCR_SUPERVISOR_EXE;
  const std::vector<std::string> env{"CDCR_DOMAIN=33", std::string("FASTRTPS_DEFAULT_PROFILES_FILE=") + CDCR_QOS_FILE};
  const pid_t server = spawn({exe}, env);
  ASSERT_GT(server, 0);
  const pid_t client = spawn({exe, "status", "--timeout-s", "10", "--log-level", "warn"}, env);
  ASSERT_GT(client, 0);
  EXPECT_EQ(wait_exit(client, 15s), std::optional<int>(cdcr::exit_code::kOk));
  const pid_t bad = spawn({exe, "switch", "nobody", "--timeout-s", "10"}, env);
  EXPECT_EQ(wait_exit(bad, 15s), std::optional<int>(cdcr::exit_code::kRejected));
  const pid_t usage = spawn({exe, "run"}, env);   // missing trajectory
  EXPECT_EQ(wait_exit(usage, 5s), std::optional<int>(cdcr::exit_code::kUsage));
  ::kill(server, SIGTERM);
  const std::optional<int> code = wait_exit(server, 10s);
  if (!code) ::kill(server, SIGKILL), wait_exit(server, 5s);
  EXPECT_EQ(code, std::optional<int>(cdcr::exit_code::kOk));
}

}  // namespace
}  // namespace cdcr::supervisor
