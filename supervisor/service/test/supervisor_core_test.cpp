// SupervisorCore without DDS: run sequencing, the trajectory's segments, forged and restarted inputs,
// e-stop/reset.
#include "supervisor/service/test/supervisor_harness.hpp"

#include <gtest/gtest.h>

namespace cdcr::supervisor {
namespace {

using namespace test;

TEST(SupervisorCore, RunApproachesTracksThenHoldsTheEnd) {
  Harness h;
  const Vec3 tip0(0.0, 0.0, 0.30);
  h.tip(tip0);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(h.step().trajectory_id(), 0u);
  const auto reply = h.request(msg::COMMAND_RUN, "circle");
  ASSERT_EQ(reply.result(), msg::RESULT_OK) << h.text(reply);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);

  const auto circle = make_circle(1.0);
  const double approach_s = 0.4;
  const std::uint64_t first = h.k + 1;
  std::uint32_t id = 0;
  std::uint64_t first_track = 0, first_hold = 0;
  for (int i = 0; i < 1600; ++i) {
    const msg::Reference& r = h.step();
    EXPECT_EQ(r.header().cycle(), h.k);
    if (i == 0) {
      id = r.trajectory_id();
      EXPECT_NE(id, 0u);
      // The approach starts where the tip is.
      EXPECT_LT((vec(r.p_WT_m()) - tip0).norm(), 1e-9);
      EXPECT_NEAR(r.t_s(), -approach_s, 1e-12);
    }
    EXPECT_EQ(r.trajectory_id(), id);
    if (r.segment() == msg::SEGMENT_TRACK && first_track == 0) {
      first_track = h.k;
      EXPECT_LT((vec(r.p_WT_m()) - circle->sample(0.0).p_m).norm(), 1e-9);
    }
    if (r.segment() == msg::SEGMENT_HOLD && first_hold == 0) first_hold = h.k;
    if (r.segment() == msg::SEGMENT_APPROACH) {
      EXPECT_LT(r.t_s(), 0.0);
    }
    if (r.segment() == msg::SEGMENT_TRACK) {
      EXPECT_LT((vec(r.p_WT_m()) - circle->sample(r.t_s()).p_m).norm(), 1e-12);
      EXPECT_LT((vec(r.v_WT_mps()) - circle->sample(r.t_s()).v_mps).norm(), 1e-12);
    }
  }
  // Approach: cycles first .. first + 399 (t = -0.4 .. -0.001); track from t = 0 to the end (1 s).
  EXPECT_EQ(first_track, first + static_cast<std::uint64_t>(std::llround(approach_s / h.dt_s)));
  EXPECT_EQ(first_hold, first_track + static_cast<std::uint64_t>(std::llround(1.0 / h.dt_s)) + 1);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_HOLD);
  EXPECT_EQ(h.ref.segment(), msg::SEGMENT_HOLD);
  EXPECT_LT((vec(h.ref.p_WT_m()) - circle->sample(1.0).p_m).norm(), 1e-12);
  EXPECT_EQ(vec(h.ref.v_WT_mps()).norm(), 0.0);

  // A second run gets a new trajectory id, from the current tip.
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "spiral", 2.0).result(), msg::RESULT_OK);
  EXPECT_NE(h.step().trajectory_id(), id);
  EXPECT_EQ(h.ref.segment(), msg::SEGMENT_APPROACH);
}

// run --at-cycle N: accepted at once, idle until N, then the approach starts at exactly N from the
// tip estimate of cycle N-1 (not the one at the request); a switch --at-s planned before the start
// lands on the cycle where the track reaches that time; a past cycle is refused naming it.
TEST(SupervisorCore, RunAtCycleStartsAtExactlyThatCycleFromTheTipOfTheCycleBefore) {
  Harness h;
  h.add_controller("a");
  const std::uint32_t b = h.add_controller("b");
  const Vec3 tip0(0.0, 0.0, 0.30);
  h.tip(tip0);
  for (int i = 0; i < 25; ++i) h.step();   // the health update at cycle 20 names a active
  ASSERT_EQ(h.core.active_id(), dds::controller_id_of("a"));
  const std::uint64_t start = h.k + 30;
  ASSERT_NE(start % 20, 0u) << "the harness's own tip samples (every 20 cycles) would replace the test's";
  auto reply = h.request(msg::COMMAND_RUN, "circle", -1.0, start);
  ASSERT_EQ(reply.result(), msg::RESULT_OK) << h.text(reply);
  EXPECT_NE(h.text(reply).find("cycle " + std::to_string(start)), std::string::npos) << h.text(reply);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  EXPECT_TRUE(h.core.run_pending());
  EXPECT_EQ(h.core.pending_run_cycle(), start);
  reply = h.request(msg::COMMAND_RUN, "spiral", -1.0, start + 5);
  EXPECT_EQ(reply.result(), msg::RESULT_BUSY) << h.text(reply);
  reply = h.request(msg::COMMAND_RUN, "spiral");
  EXPECT_EQ(reply.result(), msg::RESULT_BUSY) << "an immediate run would pre-empt the planned one: " << h.text(reply);

  // A switch against the pending run: effective where its track reaches 0.5 s.
  const double at_s = 0.5;
  const SupervisorSettings s = short_settings();
  const double approach_s = s.approach_ramp_s + s.approach_hold_s;
  reply = h.request(msg::COMMAND_SWITCH, "b", at_s);
  EXPECT_EQ(reply.result(), 9999u) << h.text(reply);
  ASSERT_TRUE(h.core.switch_pending());
  const std::uint64_t effective = h.core.pending_switch_cycle();
  EXPECT_EQ(effective, start + static_cast<std::uint64_t>(std::llround((at_s + approach_s) / h.dt_s)));
  // The same switch again (a retried client): no second plan, the new request gets the confirmation.
  reply = h.request(msg::COMMAND_SWITCH, "b", at_s);
  EXPECT_EQ(reply.result(), 9999u) << h.text(reply);
  EXPECT_EQ(h.core.pending_switch_cycle(), effective);
  const std::uint64_t retried_request = h.request_id;
  // Not published while nothing applies the current active controller (it would stay in shadow).
  msg::ActiveController ac;
  while (h.core.take_active_controller(ac)) EXPECT_NE(ac.active_id(), b) << "decision naming b before the run";

  while (h.k + 2 < start) {
    const msg::Reference& r = h.step();
    EXPECT_EQ(r.trajectory_id(), 0u) << "cycle " << h.k << " is before the planned start " << start;
    EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  }
  // The estimator's estimate moved since the request: the approach starts from the one of start - 1.
  const Vec3 tip1 = tip0 + Vec3(0.002, -0.001, -0.001);
  h.tip(tip0, h.k);
  EXPECT_EQ(h.step().trajectory_id(), 0u);
  h.tip(tip1, h.k);
  // The estimator runs in parallel: its estimate of the start cycle itself may come first. Not used.
  h.tip(tip1 + Vec3(0.003, 0.0, 0.0), h.k + 1);
  const msg::Reference& first = h.step();
  ASSERT_EQ(h.k, start);
  EXPECT_NE(first.trajectory_id(), 0u);
  EXPECT_EQ(first.segment(), msg::SEGMENT_APPROACH);
  EXPECT_NEAR(first.t_s(), -approach_s, 1e-12);
  EXPECT_LT((vec(first.p_WT_m()) - tip1).norm(), 1e-9);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  EXPECT_FALSE(h.core.run_pending());
  EXPECT_EQ(h.core.runs_started_from_old_tip_total(), 0u);

  EXPECT_FALSE(h.core.take_active_controller(ac));
  std::uint64_t first_track = 0, reached = 0;
  bool decided = false;
  while (reached == 0) {
    h.ms.applied_controller_id(h.k + 1 >= effective ? b : dds::controller_id_of("a"));
    const msg::Reference& r = h.step();
    if (!decided && h.core.take_active_controller(ac)) {
      // Once the bridge applies a: b from the planned cycle on.
      decided = true;
      EXPECT_EQ(h.k, start + 1);
      EXPECT_EQ(ac.active_id(), b);
      EXPECT_EQ(ac.effective_cycle(), effective);
    }
    if (r.segment() == msg::SEGMENT_TRACK && first_track == 0) first_track = h.k;
    if (r.segment() == msg::SEGMENT_TRACK && r.t_s() >= at_s - 1e-9) reached = h.k;
    ASSERT_LT(h.k, start + 10'000);
  }
  EXPECT_EQ(first_track, start + static_cast<std::uint64_t>(std::llround(approach_s / h.dt_s)));
  EXPECT_EQ(reached, effective);
  EXPECT_TRUE(decided);
  reply = h.take_reply();   // the switch's confirmation
  EXPECT_EQ(reply.result(), msg::RESULT_OK) << h.text(reply);
  EXPECT_EQ(reply.request_id(), retried_request);
  EXPECT_NE(h.text(reply).find("cycle " + std::to_string(effective)), std::string::npos) << h.text(reply);

  // A cycle already past, or the current one, is refused naming it; nothing is planned.
  for (const std::uint64_t past : {h.k, h.k - 7}) {
    reply = h.request(msg::COMMAND_RUN, "circle", -1.0, past);
    EXPECT_EQ(reply.result(), msg::RESULT_REJECTED) << h.text(reply);
    EXPECT_NE(h.text(reply).find("cycle " + std::to_string(past) + " is already past"), std::string::npos)
        << h.text(reply);
    EXPECT_FALSE(h.core.run_pending());
  }
}

TEST(SupervisorCore, RunAtCycleIsCancelledByEstopAndHold) {
  for (const std::uint32_t command : {msg::COMMAND_ESTOP, msg::COMMAND_HOLD}) {
    Harness h;
    h.tip({0.0, 0.0, 0.30});
    for (int i = 0; i < 5; ++i) h.step();
    ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle", -1.0, h.k + 10).result(), msg::RESULT_OK);
    ASSERT_EQ(h.request(command).result(), msg::RESULT_OK);
    EXPECT_FALSE(h.core.run_pending());
    for (int i = 0; i < 30; ++i) h.step();
    EXPECT_NE(h.core.state(), msg::SYSTEM_RUNNING) << "command " << command;
  }
}

TEST(SupervisorCore, ABridgeEstopThisSupervisorDidNotOrderIsReassertedThenFaults) {
  // Issue 14: a forged cdcr/active_controller with ACTIVE_ESTOP held the bridge at zero torque while
  // the supervisor reported "running".
  Harness h;
  h.settle_with("a");
  msg::ActiveController ac;
  ASSERT_TRUE(h.core.take_active_controller(ac));
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  for (int i = 0; i < 20; ++i) h.step();
  h.ms.bridge_mode(msg::BRIDGE_ESTOP);   // the forged decision reached the bridge
  h.step();
  ASSERT_TRUE(h.core.take_active_controller(ac)) << "the supervisor says its decision again";
  EXPECT_EQ(ac.flags() & msg::ACTIVE_ESTOP, 0u);
  const std::uint64_t since = h.k;
  while (h.core.state() != msg::SYSTEM_FAULT && h.k < since + 2000) h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_EQ(h.k, since + 500) << "fault.failsafe_s = 0.5 s of 1 ms cycles";
  EXPECT_NE(h.core.last_event().find("another writer of cdcr/active_controller"), std::string_view::npos)
      << h.core.last_event();
  EXPECT_EQ(h.step().trajectory_id(), 0u);
}

TEST(SupervisorCore, AForgedEstopOnceCostsACycleTwiceIsAFault) {
  Harness h;
  h.settle_with("a");
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  h.ms.bridge_mode(msg::BRIDGE_APPLYING);
  for (int i = 0; i < 20; ++i) h.step();
  const auto blip = [&] {
    h.ms.bridge_mode(msg::BRIDGE_ESTOP);
    h.step();
    h.ms.bridge_mode(msg::BRIDGE_APPLYING);
    for (int i = 0; i < 5; ++i) h.step();
  };
  blip();   // one forged decision, answered by the supervisor's own: the robot lost a cycle
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  for (int i = 0; i < 1100; ++i) h.step();   // a quiet second ends the episode
  blip();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING) << h.core.last_event();
  blip();   // again within the episode: someone keeps writing
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_NE(h.core.last_event().find("cdcr/active_controller: an e-stop not ordered here, again"), std::string_view::npos)
      << h.core.last_event();
}

TEST(SupervisorCore, TheBridgeLeavingAnOrderedEstopLateIsNoFault) {
  Harness h;
  h.settle_with("a");
  ASSERT_EQ(h.request(msg::COMMAND_ESTOP).result(), msg::RESULT_OK);
  h.ms.bridge_mode(msg::BRIDGE_ESTOP);
  for (int i = 0; i < 1000; ++i) h.step();
  ASSERT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
  for (int i = 0; i < 30; ++i) h.step();   // the bridge takes a while to hear the reset
  h.ms.bridge_mode(msg::BRIDGE_FAILSAFE_PRETENSION);
  for (int i = 0; i < 1000; ++i) h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE) << h.core.last_event();
}

TEST(SupervisorCore, RunIsRefusedWhileTheBridgeThePlantOrTheEstimatorIsLost) {
  // Issue 14: after kill -9 of the plant, `run` was accepted with the plant and the bridge LOST.
  Harness h;
  h.settle_with("a");
  HealthInputs in = h.all_alive();
  in.motor_state.matched = false;   // the bridge's writer went away
  h.core.update_health(in, h.now_ns);
  const auto r = h.request(msg::COMMAND_RUN, "circle");
  EXPECT_EQ(r.result(), msg::RESULT_REJECTED);
  EXPECT_NE(h.text(r).find("the motor bridge is lost"), std::string::npos) << h.text(r);
  h.core.update_health(h.all_alive(), h.now_ns);   // back
  EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
}

TEST(SupervisorCore, AForgedPlantCycleOrTimeMovesNeitherTheCycleNorTheTrajectory) {
  // Issue 14: the supervisor took any cycle and plant time; one sample at t = 1000 s jumped the
  // trajectory to its end (a step of the reference), one at cycle 1e15 moved its cycle there.
  Harness h;
  h.settle_with("a");
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  for (int i = 0; i < 500; ++i) h.step();
  const double before_s = h.ref.t_s();
  msg::Reference forged_out;
  forged_out.trajectory_id(4242);
  EXPECT_FALSE(h.core.on_plant_cycle(h.k + 1, 1000.0, 0, forged_out)) << "plant time far ahead";
  EXPECT_FALSE(h.core.on_plant_cycle(h.k + 1, std::nan(""), 0, forged_out)) << "not finite";
  EXPECT_FALSE(h.core.on_plant_cycle(h.k + 1, -5.0, 0, forged_out)) << "time going back";
  EXPECT_FALSE(h.core.on_plant_cycle(1'000'000'000'000'000ull, static_cast<double>(h.k) * h.dt_s, 0, forged_out))
      << "cycle far ahead";
  EXPECT_FALSE(h.core.on_plant_cycle(h.k - 3, static_cast<double>(h.k - 3) * h.dt_s, 0, forged_out)) << "replayed";
  EXPECT_EQ(forged_out.trajectory_id(), 4242u) << "nothing written for a refused cycle";
  EXPECT_EQ(h.core.plant_cycles_refused_total(), 5u);
  const msg::Reference& next = h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  EXPECT_EQ(next.segment(), msg::SEGMENT_TRACK);
  EXPECT_NEAR(next.t_s(), before_s + h.dt_s, 1e-9) << "the trajectory went on from where it was";

  // A plant that really restarted (cycle 1) during the run: FAULT, naming it.
  msg::Reference out;
  EXPECT_TRUE(h.core.on_plant_cycle(1, 0.0, 0, out));
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_NE(h.core.last_event().find("the plant restarted"), std::string_view::npos) << h.core.last_event();
}

TEST(SupervisorCore, ANewWriterOfMotorRawIsARestartedPlantWhateverItsFirstCycle) {
  // A restarted plant whose first samples came within the readers' handover silence
  // (services/endpoint.hpp) is first heard at a cycle below the old one: before, the supervisor
  // refused those cycles as old and never saw the restart.
  Harness h;
  h.settle_with("a");
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  for (int i = 0; i < 200; ++i) h.step();
  ASSERT_EQ(h.core.state(), msg::SYSTEM_RUNNING);
  h.core.on_plant_writer_changed();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_NE(h.core.last_event().find("a new writer of rig/motor_raw"), std::string_view::npos) << h.core.last_event();
  msg::Reference out;
  EXPECT_TRUE(h.core.on_plant_cycle(40, 39 * h.dt_s, 0, out)) << "the new plant's cycles are taken";
  EXPECT_EQ(out.header().cycle(), 40u);
  EXPECT_TRUE(h.core.on_plant_cycle(41, 40 * h.dt_s, 0, out));
}

TEST(SupervisorCore, ARealJumpOfThePlantClockIsTakenAfterARunOfCycles) {
  Harness h;
  for (int i = 0; i < 40; ++i) h.step();
  msg::Reference out;
  // The rig's clock jumped 1 s (an overrun): refused for kResyncRun - 1 cycles, then taken.
  std::uint64_t k = h.k;
  int refused = 0;
  const auto jumped_s = [&](std::uint64_t cycle) { return 1.0 + static_cast<double>(cycle) * h.dt_s; };
  for (int i = 1; i <= dds::CycleGuard::kResyncRun; ++i) {
    ++k;
    if (!h.core.on_plant_cycle(k, jumped_s(k), 0, out)) ++refused;
  }
  EXPECT_EQ(refused, dds::CycleGuard::kResyncRun - 1);
  ++k;
  EXPECT_TRUE(h.core.on_plant_cycle(k, jumped_s(k), 0, out)) << "in step again";
}

TEST(SupervisorCore, ATipFarFromTheReferenceForASecondFaultsAShortExcursionDoesNot) {
  // Issue 14: a gain of 1e12 pinned the tensions, the tip sat 18 cm off and health said "ok".
  Harness h;
  h.settle_with("a");
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  for (int i = 0; i < 100; ++i) h.step();
  // 0.5 s at 10 cm: no fault.
  h.tip_offset_m = Vec3(0.10, 0.0, 0.0);
  for (int i = 0; i < 500; ++i) h.step();
  h.tip_offset_m = Vec3::Zero();
  for (int i = 0; i < 100; ++i) h.step();
  EXPECT_EQ(h.core.state(), msg::SYSTEM_RUNNING) << h.core.last_event();
  // 18 cm for good: FAULT after 1 s (tips every 20 cycles: within 20 cycles of it).
  h.tip_offset_m = Vec3(0.0, 0.18, 0.0);
  const std::uint64_t from = h.k;
  while (h.core.state() != msg::SYSTEM_FAULT && h.k < from + 3000) h.step();
  ASSERT_EQ(h.core.state(), msg::SYSTEM_FAULT);
  EXPECT_GE(h.k, from + 1000);
  EXPECT_LE(h.k, from + 1040);
  EXPECT_NE(h.core.last_event().find("from the reference"), std::string_view::npos) << h.core.last_event();
}

// Issue 14, a supervisor restarted mid-run: the bridge still obeys its predecessor's decision.
TEST(SupervisorCore, ARestartedSupervisorKeepsTheDecisionTheBridgeObeys) {
  SupervisorSettings named = short_settings();
  named.default_active = "a";
  named.default_standby = "b";
  const std::uint32_t a = dds::controller_id_of("a"), b = dds::controller_id_of("b");
  msg::ActiveController ac;
  {  // Nothing is said before the bridge's first state; then a fresh bridge gets the defaults.
    Harness h(named);
    EXPECT_FALSE(h.core.take_active_controller(ac)) << "a decision before the bridge's first state";
    h.step();
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.active_id(), a);
    EXPECT_EQ(ac.standby_id(), b);
  }
  {  // The bridge applies b (a switch before the restart): b stays active, a is its standby.
    Harness h(named);
    h.add_controller("a");
    h.add_controller("b");
    h.ms.applied_controller_id(b);
    h.ms.bridge_mode(msg::BRIDGE_FAILSAFE_HOLD);   // b holds: no reference since its supervisor died
    for (int i = 0; i < 40; ++i) h.step();
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.active_id(), b);
    EXPECT_EQ(ac.standby_id(), a);
    EXPECT_EQ(ac.flags(), 0u);
    EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
    EXPECT_FALSE(h.core.take_active_controller(ac)) << "said once";
    EXPECT_NE(h.core.last_event().find("kept active"), std::string_view::npos) << h.core.last_event();
  }
  {  // A controller neither of the pair (a forged first motor_state could name any): the defaults.
    Harness h(named);
    h.ms.applied_controller_id(dds::controller_id_of("rogue"));
    h.ms.bridge_mode(msg::BRIDGE_APPLYING);
    h.step();
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.active_id(), a);
  }
  {  // Without names: the controller the bridge applies, not the first one seen, and nothing before the
     // bridge's first state (the first controller's status may come first).
    Harness h;
    h.add_controller("a");
    h.add_controller("b");
    h.core.update_health(h.all_alive(), h.now_ns);
    EXPECT_EQ(h.core.active_id(), 0u) << "assigned before the bridge's first state";
    h.ms.applied_controller_id(b);
    h.ms.bridge_mode(msg::BRIDGE_APPLYING);
    h.tip({0, 0, 0.3});
    for (int i = 0; i < 40; ++i) h.step();
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.active_id(), b);
    EXPECT_EQ(ac.standby_id(), a);
  }
  {  // Without names, the applied controller's status not in yet: waited for, then the first seen.
    SupervisorSettings s = short_settings();
    Harness h(s);
    h.add_controller("a");
    h.ms.applied_controller_id(b);
    h.ms.bridge_mode(msg::BRIDGE_FAILSAFE_HOLD);
    for (int i = 0; i < 500; ++i) h.step();   // 0.5 s < controller_alive_s
    EXPECT_EQ(h.core.active_id(), 0u) << "did not wait for the controller the bridge applies";
    for (int i = 0; i < 600; ++i) h.step();
    EXPECT_EQ(h.core.active_id(), dds::controller_id_of("a"));
  }
  {  // An e-stop outlives the supervisor that ordered it: kept, with the pair rule, and only reset
     // leaves it. A run planned before the bridge was heard is refused, so none starts in it.
    Harness h(named);
    h.add_controller("a");
    h.add_controller("b");
    h.tip({0, 0, 0.3});
    EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle", -1.0, 30).result(), msg::RESULT_REJECTED)
        << "a run before the bridge's first state";
    EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "b").result(), msg::RESULT_REJECTED);
    h.ms.applied_controller_id(b);
    h.ms.bridge_mode(msg::BRIDGE_ESTOP);
    for (int i = 0; i < 40; ++i) h.step();
    EXPECT_EQ(h.core.state(), msg::SYSTEM_ESTOP);
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.flags() & msg::ACTIVE_ESTOP, msg::ACTIVE_ESTOP);
    EXPECT_EQ(ac.active_id(), b);
    EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_REJECTED);
    for (int i = 0; i < 2000; ++i) EXPECT_EQ(h.step().trajectory_id(), 0u);
    EXPECT_EQ(h.core.state(), msg::SYSTEM_ESTOP) << "no FAULT for an e-stop it keeps: " << h.core.last_event();
    ASSERT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
    ASSERT_TRUE(h.core.take_active_controller(ac));
    EXPECT_EQ(ac.flags(), 0u);
    EXPECT_EQ(ac.active_id(), b) << "reset must not switch the robot";
  }
}

TEST(SupervisorCore, EstopUntilResetThenIdle) {
  Harness h;
  const std::uint32_t a = h.add_controller("a");
  h.tip({0, 0, 0.3});
  for (int i = 0; i < 40; ++i) h.step();
  msg::ActiveController ac;
  ASSERT_TRUE(h.core.take_active_controller(ac));   // first controller seen becomes active
  EXPECT_EQ(ac.active_id(), a);
  EXPECT_EQ(ac.flags(), 0u);
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  EXPECT_NE(h.step().trajectory_id(), 0u);

  ASSERT_EQ(h.request(msg::COMMAND_ESTOP).result(), msg::RESULT_OK);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_ESTOP);
  ASSERT_TRUE(h.core.take_active_controller(ac));
  EXPECT_EQ(ac.flags() & msg::ACTIVE_ESTOP, msg::ACTIVE_ESTOP);
  EXPECT_EQ(ac.active_id(), a);
  EXPECT_EQ(h.step().trajectory_id(), 0u);
  EXPECT_EQ(h.ref.segment(), msg::SEGMENT_NONE);
  // Nothing but reset leaves it.
  EXPECT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_REJECTED);
  EXPECT_EQ(h.request(msg::COMMAND_HOLD).result(), msg::RESULT_REJECTED);
  EXPECT_EQ(h.request(msg::COMMAND_SWITCH, "a").result(), msg::RESULT_REJECTED);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_ESTOP);
  ASSERT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_OK);
  EXPECT_EQ(h.core.state(), msg::SYSTEM_IDLE);
  ASSERT_TRUE(h.core.take_active_controller(ac));
  EXPECT_EQ(ac.flags(), 0u);
  EXPECT_EQ(h.step().trajectory_id(), 0u);
  msg::SystemStatus st;
  h.core.fill_status(st);
  EXPECT_EQ(st.estops_total(), 1u);
  // Reset while running is refused (it would silently drop the trajectory).
  ASSERT_EQ(h.request(msg::COMMAND_RUN, "circle").result(), msg::RESULT_OK);
  EXPECT_EQ(h.request(msg::COMMAND_RESET).result(), msg::RESULT_REJECTED);
}

}  // namespace
}  // namespace cdcr::supervisor
