// SupervisorCore without DDS: switch planning and confirmation, refused requests, the fallback
// record, faults, health and the settings.
#include "supervisor/service/test/supervisor_harness.hpp"

#include <gtest/gtest.h>

#include "config/config.hpp"

namespace cdcr::supervisor {
namespace {

using namespace test;

TEST(SupervisorCore, SwitchAtTrajectoryTimeTakesEffectAtTheExactCycle) {
  for (const double at_s : {0.25, 0.0, 0.7777}) {
    Harness h;
    const std::uint32_t a = h.add_controller("a");
    const std::uint32_t b = h.add_controller("b");
    h.tip({0, 0, 0.3});
    for (int i = 0; i < 40; ++i) h.step();
    ASSERT_EQ(h.core.active_id(), a);
    ASSERT_EQ(h.core.standby_id(), b);
    msg::ActiveController ac;
    h.core.take_active_controller(ac);
    h.ms.applied_controller_id(a);
    h.ms.bridge_mode(msg::BRIDGE_APPLYING);
    ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
    for (int i = 0; i < 123; ++i) h.step();   // inside the approach

    auto reply = h.request(msg::COMMAND_SWITCH, "b", at_s);
    EXPECT_EQ(reply.result(), 9999u) << "no reply before the bridge applies b: " << h.text(reply);
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.active_id(), b);
    EXPECT_EQ(ac.standby_id(), a);
    const std::uint64_t e = ac.effective_cycle();

    // The cycle where the reference first reaches at_s, found by stepping.
    std::uint64_t reached = 0;
    while (reached == 0) {
      h.ms.applied_controller_id(h.k + 1 >= e ? b : a);   // the bridge hands over at E
      if (h.step().t_s() >= at_s - 1e-9) reached = h.k;
      if (h.k == e) {
        reply = h.take_reply();
        EXPECT_EQ(reply.result(), msg::RESULT_OK) << h.text(reply);
        EXPECT_NE(h.text(reply).find(std::to_string(e)), std::string::npos) << h.text(reply);
      }
      ASSERT_LT(h.k, 10'000u);
    }
    EXPECT_EQ(reached, e) << "at_s " << at_s;
    EXPECT_EQ(h.core.switches_total(), 1u);
    EXPECT_EQ(h.core.fallbacks_total(), 0u) << "a switch is no fallback";
  }
}

TEST(SupervisorCore, SwitchRefusalsNoOpAndTimeout) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  h.add_controller("b");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  ASSERT_EQ(h.core.active_id(), a);
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "nobody").result(), msg::RESULT_INVALID_ARGUMENT);
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "a").result(), msg::RESULT_OK);   // already active
  EXPECT_FALSE(h.core.switch_pending());
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b", 1.0).result(), msg::RESULT_REJECTED) << "--at-s needs a trajectory";
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.step();
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b", 5.0).result(), msg::RESULT_INVALID_ARGUMENT) << "beyond the end";
  for (int i = 0; i < 401; ++i) h.step();   // trajectory time 0.001 s
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b", 0.0).result(), msg::RESULT_INVALID_ARGUMENT) << "already passed";
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b", 0.002).result(), msg::RESULT_INVALID_ARGUMENT)
      << "fewer cycles ahead than switch_min_lead_cycles (2)";

  // A controller whose status stopped more than controller_alive_s ago cannot be switched to.
  h.names = {"a"};
  for (int i = 0; i < 1100; ++i) h.step();
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b").result(), msg::RESULT_INVALID_ARGUMENT);

  // The bridge never applies c: RESULT_FAILED after switch_reply_timeout_s of cycles past E.
  h.add_controller("c");
  h.ms.applied_controller_id(a);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "c").result(), 9999u);
  const std::uint64_t e = h.core.pending_switch_cycle();
  EXPECT_EQ(e, h.k + 50);
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "a").result(), msg::RESULT_BUSY);
  std::uint64_t failed_at = 0;
  while (failed_at == 0 && h.k < e + 5000) {
    h.step();
    const auto r = h.take_reply();
    if (r.result() != 9999u) {
      EXPECT_EQ(r.result(), msg::RESULT_FAILED) << h.text(r);
      failed_at = h.k;
    }
  }
  EXPECT_EQ(failed_at, e + 2000) << "2 s of 1 ms cycles after the effective cycle";
}

TEST(SupervisorCore, BadFileAndUnreachableTrajectoriesAreRefused) {
  Harness h;
  h.tip({0, 0, 0.3});
  h.step();
  write_file("sup_bad.csv", "t_s,x_m,y_m,z_m\n0,0,0,0.25\n0.5,zero,0,0.25\n");
  auto r = h.request(msg::COMMAND_RUN, "sup_bad.csv");
  EXPECT_EQ(r.result(), msg::RESULT_INVALID_ARGUMENT);
  EXPECT_NE(h.text(r).find("sup_bad.csv:3"), std::string::npos) << h.text(r);

  write_file("sup_far.csv", "t_s,x_m,y_m,z_m\n0,0,0,1.0\n1,0,0,0.25\n");
  r = h.request(msg::COMMAND_RUN, "sup_far.csv");
  EXPECT_EQ(r.result(), msg::RESULT_INVALID_ARGUMENT);
  EXPECT_NE(h.text(r).find("workspace"), std::string::npos) << h.text(r);

  // Reachable ends, unreachable middle (below the base beside the axis).
  write_file("sup_mid.csv", "t_s,x_m,y_m,z_m\n0,0,0,0.25\n1,0.05,0,-0.2\n2,0,0,0.25\n");
  r = h.request(msg::COMMAND_RUN, "sup_mid.csv");
  EXPECT_EQ(r.result(), msg::RESULT_INVALID_ARGUMENT) << h.text(r);

  EXPECT_EQ(h.request(msg::COMMAND_RUN, "no_such_trajectory").result(), msg::RESULT_INVALID_ARGUMENT);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  EXPECT_EQ(h.step().trajectory_id(), 0u);
  // The project's own file is fine, named inside the folder.
  std::filesystem::copy_file(std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/trajectories/square.csv",
                             trajectory_folder() / "square.csv", std::filesystem::copy_options::overwrite_existing);
  EXPECT_EQ(h.request(msg::COMMAND_RUN, "square.csv").result(), msg::RESULT_OK);
}

TEST(SupervisorCore, ARunRequestOpensNoFileOutsideTheTrajectoryFolderAndEchoesNone) {
  // Issue 14: `run /etc/passwd` was answered with the file's first line.
  namespace fs = std::filesystem;
  const fs::path outside = fs::temp_directory_path() / "cdcr_supervisor_secret.csv";
  std::ofstream(outside) << "root:x:0:0:secret-first-line\n";
  const fs::path link = trajectory_folder() / "link_out.csv";
  fs::remove(link);
  fs::create_symlink(outside, link);
  write_file("inside.csv", "t_s,x_m,y_m,z_m\n0,0,0,0.25\n1,0.005,0,0.25\n");

  Harness h;
  h.tip({0, 0, 0.3});
  h.step();
  std::vector<std::string> names = {"/etc/passwd", outside.string(), "../cdcr_supervisor_secret.csv", "link_out.csv",
                                    ".hidden.csv", "inside.csv/", "in\nside.csv", "inside"};
  names.push_back(std::string(70, 'a').append(".csv"));
  for (const std::string& name : names) {
    const auto r = h.request(msg::COMMAND_RUN, name);
    EXPECT_EQ(r.result(), msg::RESULT_INVALID_ARGUMENT) << name << ": " << h.text(r);
    EXPECT_EQ(h.text(r).find("secret-first-line"), std::string::npos) << h.text(r);
    EXPECT_EQ(h.text(r).find("root:"), std::string::npos) << h.text(r);
  }
  EXPECT_EQ(h.step().trajectory_id(), 0u) << "nothing started";
  EXPECT_EQ(h.request(msg::COMMAND_RUN, "inside.csv").result(), msg::RESULT_OK);

  // Without a folder, only the built-in trajectories run.
  SupervisorSettings no_folder = short_settings();
  no_folder.trajectory_dir.clear();
  Harness bare(no_folder);
  bare.tip({0, 0, 0.3});
  bare.step();
  const auto r = bare.request(msg::COMMAND_RUN, "inside.csv");
  EXPECT_EQ(r.result(), msg::RESULT_INVALID_ARGUMENT);
  EXPECT_NE(bare.text(r).find("trajectory_dir is not set"), std::string::npos) << bare.text(r);
  EXPECT_EQ(bare.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  fs::remove(link);
  fs::remove(outside);
}

TEST(SupervisorCore, RequestsWithoutTipUnknownCommandUnterminatedArgumentAndDuplicates) {
  Harness h;
  h.step();
  EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_REJECTED) << "no tip_state yet";
  EXPECT_EQ(h.request(42).result(), msg::RESULT_UNKNOWN_COMMAND);
  msg::SupervisorRequest r;
  r.client_id(5);
  r.request_id(1);
  r.command(msg::COMMAND_STATUS);
  r.argument().fill('x');
  h.core.handle_request(r, h.now_ns);
  EXPECT_EQ(h.take_reply().result(), msg::RESULT_INVALID_ARGUMENT);

  // A resent request is answered again, executed once.
  h.tip({0, 0, 0.3});
  r.client_id(6);
  r.request_id(1);
  r.command(msg::COMMAND_ESTOP);
  r.argument().fill('\0');
  h.core.handle_request(r, h.now_ns);
  h.core.handle_request(r, h.now_ns);
  const auto first = h.take_reply();
  const auto second = h.take_reply();
  EXPECT_EQ(first.result(), msg::RESULT_OK);
  EXPECT_EQ(second.request_id(), 1u);
  EXPECT_EQ(h.text(first), h.text(second));
  msg::SystemStatus st;
  h.core.fill_status(st);
  EXPECT_EQ(st.estops_total(), 1u);
  EXPECT_EQ(st.requests_total(), 4u);   // run, 42, unterminated, estop (once), and none for the resend
  EXPECT_EQ(st.rejected_requests_total(), 3u);
}

TEST(SupervisorCore, FallbackIsRecordedAndTheDecisionFollowsTheBridge) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  const std::uint32_t b = h.add_controller("b");
  const std::uint32_t c = h.add_controller("c");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  ASSERT_EQ(h.core.active_id(), a);
  ASSERT_EQ(h.core.standby_id(), b);
  msg::ActiveController ac;
  h.core.take_active_controller(ac);
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.ms.applied_controller_id(a);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  for (int i = 0; i < 100; ++i) h.step();
  // a dies; the bridge applies b and counts a fallback.
  h.names = {"b", "c"};
  h.ms.applied_controller_id(b);
  h.ms.fallbacks_total(1);
  h.step();
  EXPECT_EQ(h.core.fallbacks_total(), 1u);
  EXPECT_EQ(h.core.active_id(), b);
  EXPECT_EQ(h.core.standby_id(), c);
  EXPECT_NE(std::string(h.core.last_event()).find("fallback from a to b"), std::string::npos) << h.core.last_event();
  ASSERT_TRUE(h.core.take_active_controller(ac));
  EXPECT_EQ(ac.active_id(), b);
  EXPECT_EQ(ac.standby_id(), c);
  EXPECT_EQ(ac.effective_cycle(), h.k);
  for (int i = 0; i < 100; ++i) h.step();
  EXPECT_EQ(h.core.fallbacks_total(), 1u) << "counted once";
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);

  // A bridge that does not count: the applied id moves from the active to the standby.
  h.ms.applied_controller_id(c);
  h.step();
  EXPECT_EQ(h.core.fallbacks_total(), 2u);
  EXPECT_EQ(h.core.active_id(), c);
  msg::SystemStatus st;
  h.core.fill_status(st);
  EXPECT_EQ(st.fallbacks_total(), 2u);
}

TEST(SupervisorCore, ASwitchThatBecameAFallbackSaysSoAndNamesTwoControllers) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  const std::uint32_t b = h.add_controller("b");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  msg::ActiveController ac;
  h.core.take_active_controller(ac);
  h.ms.applied_controller_id(a);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  for (int i = 0; i < 10; ++i) h.step();
  ASSERT_EQ(h.request(msg::COMMAND_SWITCH, "b").result(), 9999u);
  ASSERT_TRUE(h.core.switch_pending());
  const std::uint64_t e = h.core.pending_switch_cycle();
  ASSERT_GT(e, h.k + 2);
  // Before E, a falls silent and the bridge falls back to b, the switch's target.
  h.ms.applied_controller_id(b);
  h.ms.fallbacks_total(1);
  h.step();
  const auto reply = h.take_reply();
  EXPECT_EQ(reply.result(), msg::RESULT_OK) << h.text(reply);
  EXPECT_NE(h.text(reply).find("by a fallback, not by the switch"), std::string::npos) << h.text(reply);
  EXPECT_NE(h.text(reply).find("from a to it"), std::string::npos) << h.text(reply);
  EXPECT_FALSE(h.core.switch_pending());
  EXPECT_EQ(h.core.fallbacks_total(), 1u);
  EXPECT_EQ(h.core.switches_total(), 0u) << "a fallback is no switch";
  EXPECT_NE(std::string(h.core.last_event()).find("fallback from a to b"), std::string::npos) << h.core.last_event();
  for (std::uint64_t k = h.k; k < e + 10; ++k) h.step();
  EXPECT_EQ(h.core.switches_total(), 0u) << "not counted later either";
}

TEST(SupervisorCore, WithTwoControllersTheSilentOneStaysStandbyUntilLost) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  const std::uint32_t b = h.add_controller("b");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  h.ms.applied_controller_id(a);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  h.step();
  h.names = {"b"};   // a goes silent
  h.ms.applied_controller_id(b);
  h.ms.fallbacks_total(1);
  h.step();
  EXPECT_EQ(h.core.active_id(), b);
  EXPECT_EQ(h.core.standby_id(), a) << "a's status is still fresh";
  for (int i = 0; i < 1500; ++i) h.step();
  EXPECT_EQ(h.core.active_id(), b);
  EXPECT_EQ(h.core.standby_id(), 0u) << "a is lost: no standby";
  EXPECT_EQ(h.core.fallbacks_total(), 1u);
}

TEST(SupervisorCore, FaultWhenTheBridgeStaysInFailsafeOrTheEstimatorIsLost) {
  {
    Harness h;
    h.add_controller("a");
    h.tip({0, 0, 0.3});
    for (int i = 0; i < 40; ++i) h.step();
    ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
    for (int i = 0; i < 100; ++i) h.step();   // pretension before the first command: no fault
    h.ms.bridge_mode(msg::BRIDGE_APPLYING);
    for (int i = 0; i < 100; ++i) h.step();
    h.ms.bridge_mode(msg::BRIDGE_FAILSAFE_HOLD);
    std::uint64_t fault_at = 0;
    const std::uint64_t since = h.k + 1;
    while (fault_at == 0 && h.k < since + 2000)
      if (h.step(), h.core.state() == msg::SYSTEM_FAULT) fault_at = h.k;
    EXPECT_EQ(fault_at, since + 500);
    EXPECT_EQ(h.ref.trajectory_id(), 0u);
    EXPECT_EQ(h.core.faults_total(), 1u);
    EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_REJECTED);
    EXPECT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
    EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  }
  {
    Harness h;
    h.tip({0, 0, 0.3});
    h.step();
    ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
    h.step();
    // The estimator's writer dies: liveliness lost. FAULT after fault_after_lost_s, not before.
    HealthInputs in = h.all_alive();
    in.tip_state = {true, 0, 1, 1, 0};
    const std::uint64_t t0 = h.now_ns;
    h.core.update_health(in, t0);
    h.core.update_health(in, t0 + 4900 * kMsNs);
    EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
    msg::SystemStatus st;
    h.core.fill_status(st);
    EXPECT_EQ(st.services()[2].service_id(), msg::SERVICE_ID_IMU_ESTIMATOR);
    EXPECT_EQ(st.services()[2].health(), msg::HEALTH_LOST);
    h.core.update_health(in, t0 + 5000 * kMsNs);
    EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  }
}

/// A circle running, the bridge applying the controller's commands.
void start_run_on_commands(Harness& h) {
  h.add_controller("a");
  h.tip({0, 0, 0.3});
  h.step();
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
}

TEST(SupervisorCore, FaultWhenTheLoopIsStarvedOfCommandsButNotForAFewLateCycles) {
  SupervisorSettings settings = short_settings();
  settings.trajectory_duration_s = 20.0;   // running throughout
  Harness h(settings);
  start_run_on_commands(h);
  if (HasFatalFailure()) return;
  // 4 % of the cycles without a command (inside the 5 % limit) for 3 s, with a restarted bridge
  // (its counter back to 0) in the middle: no fault.
  std::uint64_t without = 0;
  for (int i = 0; i < 3000; ++i) {
    if (i == 1500) without = 0;
    if (i % 25 == 0) ++without;
    h.ms.commands_missing_total(without);
    h.step();
  }
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  // Then one cycle in 10: FAULT within the window, naming the cause.
  const std::uint64_t starved_from = h.k;
  while (h.core.state() == msg::SYSTEM_RUNNING && h.k < starved_from + 3000) {
    if (h.k % 10 == 0) ++without;
    h.ms.commands_missing_total(without);
    h.step();
  }
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_LE(h.k - starved_from, 1200u);
  EXPECT_NE(std::string(h.core.last_event()).find("the loop is starved"), std::string::npos) << h.core.last_event();
  EXPECT_EQ(h.ref.trajectory_id(), 0u);
  // A forged counter far beyond the cycles is bounded by them (and still a fault, the safe side).
  Harness f(settings);
  start_run_on_commands(f);
  if (HasFatalFailure()) return;
  for (int i = 0; i < 1200; ++i) f.step();
  EXPECT_EQ(f.core.state(), msg::SYSTEM_RUNNING);
  f.ms.commands_missing_total(1ull << 62);
  for (int i = 0; i < 200; ++i) f.step();
  EXPECT_EQ(f.core.state(), msg::SYSTEM_FAULT);
  EXPECT_NE(std::string(f.core.last_event()).find("100.0 %"), std::string::npos) << f.core.last_event();
}

TEST(SupervisorCore, DriveFaultInAnyStateIsAFaultThatResetCannotClearWhileItLasts) {
  Harness h;
  h.add_controller("a");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  for (int i = 0; i < 50; ++i) h.step();
  ASSERT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  // Torque-limit and timeout bits of other cables are no drive fault.
  h.ms.fault_flags((msg::MOTOR_TORQUE_LIMIT << 8) | msg::MOTOR_CMD_TIMEOUT);
  h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  h.ms.fault_flags(msg::MOTOR_DRIVE_FAULT << (8 * 2));
  h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_EQ(h.ref.trajectory_id(), 0u);
  msg::SystemStatus st;
  h.core.fill_status(st);
  EXPECT_NE(std::string(dds::field_view(st.last_event())).find("drive fault (alarm, lost heartbeat or stale encoder) on cable 2"),
            std::string::npos)
      << dds::field_view(st.last_event());
  // Reset while the drive still reports it: FAULT again on the next cycle.
  ASSERT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
  h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_EQ(h.core.faults_total(), 2u);
  // Cleared: reset holds, and a fault while idle is one as well.
  h.ms.fault_flags(0);
  ASSERT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
  h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  h.ms.fault_flags(msg::MOTOR_DRIVE_FAULT | (msg::MOTOR_ENCODER_STALE << 24));
  h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  h.core.fill_status(st);
  EXPECT_NE(std::string(dds::field_view(st.last_event())).find("on cable 0,3"), std::string::npos)
      << dds::field_view(st.last_event());
}

TEST(SupervisorCore, HealthTableAndCounters) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  msg::CableCmd cmd;
  cmd.controller_id(a);
  for (std::uint64_t c : {1, 2, 3, 7}) {   // cycles 4..6 missing
    cmd.header().cycle(c);
    h.core.on_cable_cmd(cmd, h.now_ns);
  }
  msg::ControllerStatus st_a;
  st_a.controller_id(a);
  dds::copy_to_field(st_a.name(), "a");
  st_a.invalid_inputs_total(4);
  h.core.on_controller_status(st_a, h.now_ns);
  h.ms.commands_rejected_total(9);
  h.step();
  HealthInputs in = h.all_alive();
  in.motor_state.deadline_missed_total = 3;
  h.core.update_health(in, h.now_ns);
  msg::SystemStatus st;
  h.core.fill_status(st);
  ASSERT_EQ(st.service_count(), 4u);
  EXPECT_EQ(st.services()[0].service_id(), msg::SERVICE_ID_PLANT);
  EXPECT_EQ(st.services()[1].service_id(), msg::SERVICE_ID_MOTOR_BRIDGE);
  EXPECT_EQ(st.services()[1].health(), msg::HEALTH_DEGRADED);
  EXPECT_EQ(st.services()[1].deadline_misses_total(), 3u);
  EXPECT_EQ(st.services()[3].service_id(), a);
  EXPECT_EQ(st.services()[3].deadline_misses_total(), 3u);
  EXPECT_EQ(st.services()[3].health(), msg::HEALTH_DEGRADED);
  EXPECT_EQ(st.bridge_commands_rejected_total(), 9u);
  EXPECT_EQ(st.controller_inputs_rejected_total(), 4u);
  // Lockstep: the wall-clock deadlines are not watched: later misses are not counted and do not degrade.
  h.core.set_deadline_misses_watched(false);
  in.motor_state.deadline_missed_total = 5;
  h.core.update_health(in, h.now_ns);
  h.core.fill_status(st);
  EXPECT_EQ(st.services()[1].health(), msg::HEALTH_OK);
  EXPECT_EQ(st.services()[1].deadline_misses_total(), 3u);
  EXPECT_EQ(st.services()[3].health(), msg::HEALTH_DEGRADED) << "a skipped cable_cmd cycle still degrades";
  // Silence for longer than lost_after_s: LOST, counted once.
  h.core.update_health(in, h.now_ns + 1500 * kMsNs);
  h.core.update_health(in, h.now_ns + 1600 * kMsNs);
  h.core.fill_status(st);
  EXPECT_EQ(st.services()[3].health(), msg::HEALTH_LOST);
  EXPECT_EQ(st.services()[3].liveliness_losses_total(), 1u);
  EXPECT_EQ(st.services()[1].health(), msg::HEALTH_LOST);
}

// Issue 14: with phi1 = 1e12 the tension sat at the limit, the tip 18 cm off, and health said "ok".
TEST(SupervisorCore, AControllerTheBridgeLimitsMostCyclesIsReportedSaturatedUntilItIsNot) {
  Harness h;
  h.settle_with("a");
  const std::uint32_t a = dds::controller_id_of("a");
  h.ms.applied_controller_id(a);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  msg::SystemStatus st;
  auto health_of_a = [&] {
    h.core.fill_status(st);
    for (std::uint32_t i = 0; i < st.service_count(); ++i)
      if (st.services()[i].service_id() == a) return st.services()[i].health();
    return msg::HEALTH_UNKNOWN;
  };
  // One second with 3 cycles in 5 limited on one cable (step or spread), then one with 1 in 5.
  auto run_s = [&](int limited_of_5, std::uint32_t flag) {
    for (int i = 0; i < 1000; ++i) {
      h.ms.fault_flags(i % 5 < limited_of_5 ? flag << 8 : 0u);
      h.step();
    }
    return health_of_a();
  };
  EXPECT_EQ(run_s(1, msg::MOTOR_TENSION_LIMIT), msg::HEALTH_OK);
  run_s(3, msg::MOTOR_TENSION_LIMIT);
  EXPECT_EQ(run_s(3, msg::MOTOR_TENSION_LIMIT), msg::HEALTH_SATURATED);
  EXPECT_EQ(SupervisorCore::health_name(msg::HEALTH_SATURATED), "saturated");
  run_s(1, msg::MOTOR_TENSION_LIMIT);
  EXPECT_EQ(run_s(1, msg::MOTOR_TENSION_LIMIT), msg::HEALTH_OK);
  run_s(5, msg::MOTOR_TORQUE_LIMIT);   // the torque limit counts too
  EXPECT_EQ(run_s(5, msg::MOTOR_TORQUE_LIMIT), msg::HEALTH_SATURATED);
  // Not applying (the failsafe holds): not the controller's doing, the window starts over.
  h.ms.bridge_mode(msg::BRIDGE_FAILSAFE_HOLD);
  EXPECT_EQ(run_s(5, msg::MOTOR_TORQUE_LIMIT), msg::HEALTH_OK);
}

TEST(SupervisorCore, NamedDefaultsArePublishedWithTheBridgesFirstState) {
  SupervisorSettings s = short_settings();
  s.default_active = "fnitsmc";
  s.default_standby = "ann";
  Harness h(s);
  msg::ActiveController ac;
  h.step();   // no controller seen yet: the names do not wait for them
  ASSERT_TRUE(h.core.take_active_controller(ac));
  EXPECT_EQ(ac.active_id(), dds::controller_id_of("fnitsmc"));
  EXPECT_EQ(ac.standby_id(), dds::controller_id_of("ann"));
  EXPECT_EQ(ac.effective_cycle(), 0u);
  EXPECT_EQ(h.core.display_name(ac.active_id()), "fnitsmc");
}

TEST(SupervisorSettings, FromConfigChecksKeysAndLimits) {
  const auto settings = SupervisorSettings::from_config(config::ConfigFile::parse(
      "supervisor: {switch_lead_cycles: 20, health: {lost_after_s: 0.5}, default_active: x}", "f.yaml"));
  EXPECT_EQ(settings.switch_lead_cycles, 20u);
  EXPECT_EQ(settings.lost_after_s, 0.5);
  EXPECT_EQ(settings.default_active, "x");
  EXPECT_EQ(settings.approach_ramp_s, 4.0);
  const auto message = [](const char* yaml) {
    try {
      SupervisorSettings::from_config(config::ConfigFile::parse(yaml, "f.yaml"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("supervisor: {swtch_lead_cycles: 3}").find("swtch_lead_cycles"), std::string::npos);
  EXPECT_NE(message("supervisor: {status_period_s: 0}").find("status_period_s"), std::string::npos);
  EXPECT_NE(message("supervisor: {health: {lost_after: 1}}").find("lost_after"), std::string::npos);
  EXPECT_NE(message("supervisor: {default_active: a, default_standby: a}").find("default_standby"), std::string::npos);
  EXPECT_NE(message("supervisor: {trajectory_dir: /no/such/folder}").find("supervisor.trajectory_dir"),
            std::string::npos);
  // The deployed file is valid and at the defaults; its trajectory folder is relative to the file.
  const std::string deployed = std::string(CDCR_SOURCE_DIR) + "/deploy/config/supervisor.yaml";
  const auto file = config::load_service_config<SupervisorSettings>(deployed);
  EXPECT_TRUE(std::filesystem::equivalent(file.trajectory_dir,
                                          std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/trajectories"))
      << file.trajectory_dir;
  EXPECT_EQ(file.switch_lead_cycles, SupervisorSettings{}.switch_lead_cycles);
  EXPECT_EQ(file.approach_ramp_s, SupervisorSettings{}.approach_ramp_s);
  EXPECT_EQ(file.fault_after_lost_s, SupervisorSettings{}.fault_after_lost_s);
}

}  // namespace
}  // namespace cdcr::supervisor
