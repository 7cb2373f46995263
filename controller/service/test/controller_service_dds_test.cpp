// cdcr-controller over DDS with in-process peers (lockstep): hello first, then for every cycle k
// the peers publish tip_state(k), reference(k), motor_state(k) and get cable_cmd(k) and a step
// ack(k) from the controller's wire id; controller_status carries the name and the counters.

#include <chrono>
#include <cstdio>
#include <optional>
#include <thread>

#include <gtest/gtest.h>

#include "services/test/child_process.hpp"
#include "cycle_harness.hpp"
#include "services/test/dds_test_support.hpp"

namespace cdcr::control::service_test {
namespace {

using dds::test::wait_until;

using namespace std::chrono_literals;

/// The controller's peers: the writers of its inputs and the reader of its commands.
struct Peers {
  explicit Peers(std::uint32_t domain)
      : participant(domain, "cdcr_local", CDCR_QOS_FILE),
        tip(participant, dds::topics::kTipState),
        reference(participant, dds::topics::kReference),
        motor(participant, dds::topics::kMotorState),
        active(participant, dds::topics::kActiveController),
        commands(participant, dds::topics::kCableCmd) {}
  dds::Participant participant;
  dds::Writer<msg::TipState> tip;
  dds::Writer<msg::Reference> reference;
  dds::Writer<msg::MotorState> motor;
  dds::Writer<msg::ActiveController> active;
  dds::Reader<msg::CableCmd> commands;
};

class RunningController {
 public:
  RunningController(std::uint32_t domain, const std::string& name, std::string_view algorithm)
      : service_(options(domain), name, algorithm, ControllerServiceConfig{}),
        thread_([this] { code_ = service_.run(); }) {}
  ~RunningController() { stop(); }
  int stop() {
    if (thread_.joinable()) {
      service_.request_stop();
      thread_.join();
    }
    return code_;
  }
  std::uint32_t wire_id() const { return service_.wire_id(); }

 private:
  static dds::NodeOptions options(std::uint32_t domain) {
    dds::NodeOptions o;
    o.domain_id = domain;
    o.qos_file = CDCR_QOS_FILE;
    o.clock = dds::ClockMode::kLockstep;
    return o;
  }
  ControllerService service_;
  int code_ = -1;
  std::thread thread_;
};

TEST(ControllerServiceDds, AnswersEveryCycleInLockstep) {
  constexpr std::uint32_t kDomain = 25;
  Peers p(kDomain);
  auto& [peers, tip_w, ref_w, motor_w, active_w, cmd_r] = p;
  dds::Reader<msg::StepAck> ack_r(peers, dds::topics::kStepAck);
  dds::Reader<msg::ControllerStatus> status_r(peers, dds::topics::kControllerStatus);

  RunningController controller(kDomain, "ctl_test_A", "fnitsmc");
  const std::uint32_t id = controller.wire_id();
  EXPECT_EQ(id, dds::controller_id_of("ctl_test_A"));

  // Hello (step 0) once every input topic has a writer.
  std::optional<std::uint64_t> last_step;
  auto poll_acks = [&] {
    msg::StepAck a;
    while (ack_r.take(a) == dds::Result::kOk)
      if (a.service_id() == id) last_step = a.step();
  };
  ASSERT_TRUE(wait_until([&] { poll_acks(); return last_step.has_value() && *last_step == 0; }, 5s));
  ASSERT_TRUE(wait_until([&] { return cmd_r.matched_writers() > 0 && tip_w.matched_readers() > 0; }, 5s));

  Rig rig;
  msg::ActiveController active;
  active.active_id(id);
  active.effective_cycle(1);
  rig.active() = active;
  // Latched, written before cycle 1's inputs; the service takes it before the cycle's inputs. From
  // cycle 2 on motor_state's applied_controller_id names the controller too.
  active_w.write_stamped(active);

  constexpr std::uint64_t kCycles = 300;
  const double error_start_m = rig.error_m(1);
  int ok = 0, active_role = 0;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    msg::TipState tip;
    msg::Reference ref;
    msg::MotorState motor;
    rig.inputs(k, tip, ref, motor);
    ASSERT_EQ(tip_w.write_stamped(tip), dds::Result::kOk);
    ASSERT_EQ(ref_w.write_stamped(ref), dds::Result::kOk);
    ASSERT_EQ(motor_w.write_stamped(motor), dds::Result::kOk);
    std::optional<msg::CableCmd> cmd;
    ASSERT_TRUE(wait_until(
        [&] {
          msg::CableCmd c;
          while (cmd_r.take(c) == dds::Result::kOk) {
            EXPECT_FALSE(cmd.has_value()) << "two commands for cycle " << k;
            EXPECT_EQ(c.header().cycle(), k);
            cmd = c;
          }
          poll_acks();
          return cmd.has_value() && last_step == k;
        },
        2s))
        << "cycle " << k;
    EXPECT_EQ(cmd->controller_id(), id);
    EXPECT_EQ(cmd->header().origin_stamp_ns(), tip.header().origin_stamp_ns());
    ok += cmd->update_status() == msg::UPDATE_OK;
    active_role += cmd->role() == msg::ROLE_ACTIVE;
    rig.apply(k, *cmd);
  }
  EXPECT_EQ(ok, static_cast<int>(kCycles));
  EXPECT_EQ(active_role, static_cast<int>(kCycles));
  EXPECT_LT(rig.error_m(kCycles), error_start_m);   // the loop closed through DDS tracks

  // controller_status: name, algorithm and counters (published every 50 ms).
  std::optional<msg::ControllerStatus> status;
  ASSERT_TRUE(wait_until(
      [&] {
        msg::ControllerStatus s;
        while (status_r.take(s) == dds::Result::kOk)
          if (s.controller_id() == id && s.last_cycle() == kCycles) status = s;
        return status.has_value();
      },
      2s));
  EXPECT_EQ(dds::field_view(status->name()), "ctl_test_A");
  EXPECT_EQ(status->algorithm(), msg::ALGORITHM_FNITSMC);
  EXPECT_EQ(status->role(), msg::ROLE_ACTIVE);
  EXPECT_EQ(status->lifecycle(), msg::LIFECYCLE_ACTIVE);
  EXPECT_EQ(status->cycles_total(), kCycles);
  EXPECT_EQ(status->invalid_inputs_total(), 0u);
  EXPECT_EQ(controller.stop(), cdcr::exit_code::kOk);
}

// Issue 14: one reference with a cycle far ahead (forged, or from a supervisor of another run) used
// to stall the controller for good: its cycle join took every real cycle after it for late. The cycle
// rule drops it (services/cycle_guard.hpp), and every real cycle is still answered.
TEST(ControllerServiceDds, AForgedFarAheadReferenceIsDroppedAndEveryCycleIsStillAnswered) {
  constexpr std::uint32_t kDomain = 28;
  Peers p(kDomain);
  auto& [peers, tip_w, ref_w, motor_w, active_w, cmd_r] = p;
  RunningController controller(kDomain, "ctl_test_F", "fnitsmc");
  ASSERT_TRUE(wait_until([&] { return cmd_r.matched_writers() > 0 && ref_w.matched_readers() > 0 &&
                                      tip_w.matched_readers() > 0 && motor_w.matched_readers() > 0; }, 5s));
  Rig rig;
  msg::ActiveController active;
  active.active_id(controller.wire_id());
  active.effective_cycle(1);
  rig.active() = active;
  active_w.write_stamped(active);
  constexpr std::uint64_t kForgedAt = 20, kCycles = 60;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    msg::TipState tip;
    msg::Reference ref;
    msg::MotorState motor;
    rig.inputs(k, tip, ref, motor);
    if (k == kForgedAt) {
      msg::Reference forged = ref;
      forged.header().cycle(1'000'000'000'000'000ull);
      ASSERT_EQ(ref_w.write_stamped(forged), dds::Result::kOk);
      std::this_thread::sleep_for(100ms);   // taken on its own (the reader keeps one sample)
    }
    ASSERT_EQ(tip_w.write_stamped(tip), dds::Result::kOk);
    ASSERT_EQ(ref_w.write_stamped(ref), dds::Result::kOk);
    ASSERT_EQ(motor_w.write_stamped(motor), dds::Result::kOk);
    std::optional<msg::CableCmd> cmd;
    ASSERT_TRUE(wait_until(
        [&] {
          msg::CableCmd c;
          while (cmd_r.take(c) == dds::Result::kOk)
            if (c.header().cycle() == k) cmd = c;
          return cmd.has_value();
        },
        2s))
        << "no command for cycle " << k << (k >= kForgedAt ? " after the forged reference" : "");
    EXPECT_EQ(cmd->update_status(), msg::UPDATE_OK) << "cycle " << k;
    rig.apply(k, *cmd);
  }
  EXPECT_EQ(controller.stop(), cdcr::exit_code::kOk);
}

// A cycle whose reference never comes is given up after input_timeout_s (lockstep): the command
// is still published, marked invalid, and the step acknowledged.
TEST(ControllerServiceDds, GivesUpOnAMissingInputAfterTheTimeout) {
  constexpr std::uint32_t kDomain = 26;
  Peers p(kDomain);
  auto& [peers, tip_w, ref_w, motor_w, active_w, cmd_r] = p;
  RunningController controller(kDomain, "ctl_test_B", "pid");
  ASSERT_TRUE(wait_until([&] { return cmd_r.matched_writers() > 0 && ref_w.matched_readers() > 0; }, 5s));
  Rig rig;
  msg::TipState tip;
  msg::Reference ref;
  msg::MotorState motor;
  rig.inputs(1, tip, ref, motor);
  tip_w.write_stamped(tip);
  motor_w.write_stamped(motor);
  const auto t0 = std::chrono::steady_clock::now();
  msg::CableCmd cmd;
  ASSERT_TRUE(wait_until([&] { return cmd_r.take(cmd) == dds::Result::kOk; }, 2s));
  const double waited_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(cmd.header().cycle(), 1u);
  EXPECT_EQ(cmd.update_status(), msg::UPDATE_INVALID_INPUT);
  EXPECT_GE(waited_s, 0.04);   // not before the 0.05 s timeout (minus the writes' own latency)
}

// The real executable (main.cpp: flags, config file, signals, exit code) in lockstep with in-process
// peers, then SIGTERM -> exit 0.
TEST(ControllerServiceDds, ExecutableRunsInLockstepAndStopsCleanlyOnSigterm) {
  constexpr std::uint32_t kDomain = 27;
  Peers p(kDomain);
  auto& [peers, tip_w, ref_w, motor_w, active_w, cmd_r] = p;
  dds::Reader<msg::StepAck> ack_r(peers, dds::topics::kStepAck);
  const std::uint32_t id = dds::controller_id_of("proc_pid");
  cdcr::test::ChildProcess child({CDCR_CONTROLLER_EXE, "--id", "proc_pid", "--algorithm", "pid", "--domain",
                            std::to_string(kDomain), "--qos", CDCR_QOS_FILE, "--clock", "lockstep", "--config",
                            CDCR_SERVICE_CONFIG, "--log-level", "warn"});
  ASSERT_TRUE(child.started());
  std::optional<std::uint64_t> last_step;
  auto poll_acks = [&] {
    msg::StepAck a;
    while (ack_r.take(a) == dds::Result::kOk)
      if (a.service_id() == id) last_step = a.step();
  };
  ASSERT_TRUE(wait_until([&] { poll_acks(); return last_step == 0u; }, 10s));   // hello
  ASSERT_TRUE(wait_until([&] { return cmd_r.matched_writers() > 0; }, 5s));
  Rig rig;
  constexpr std::uint64_t kCycles = 100;
  for (std::uint64_t k = 1; k <= kCycles; ++k) {
    msg::TipState tip;
    msg::Reference ref;
    msg::MotorState motor;
    rig.inputs(k, tip, ref, motor);
    tip_w.write_stamped(tip);
    ref_w.write_stamped(ref);
    motor_w.write_stamped(motor);
    std::optional<msg::CableCmd> cmd;
    ASSERT_TRUE(wait_until(
        [&] {
          msg::CableCmd c;
          while (cmd_r.take(c) == dds::Result::kOk)
            if (c.controller_id() == id && c.header().cycle() == k) cmd = c;
          poll_acks();
          return cmd.has_value() && last_step == k;
        },
        2s))
        << "cycle " << k;
    EXPECT_EQ(cmd->update_status(), msg::UPDATE_OK);
    rig.hold(k);   // nobody named it active: a shadow's command is not applied
    EXPECT_EQ(cmd->role(), msg::ROLE_SHADOW);
  }
  EXPECT_EQ(child.stop(SIGTERM, 5s), std::optional<int>(cdcr::exit_code::kOk));
}

}  // namespace
}  // namespace cdcr::control::service_test
