// SupervisorCore without DDS: run sequencing, e-stop/reset, switch planning and confirmation,
// refused requests, fallback record, faults, settings.
#include "supervisor/service/supervisor_core.hpp"

#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "services/node.hpp"

namespace cdcr::supervisor {
namespace {

constexpr std::uint64_t kMsNs = 1'000'000;

Vec3 vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

/// The folder the harness's supervisor reads `run NAME.csv` from.
std::filesystem::path trajectory_folder() {
  const auto dir = std::filesystem::temp_directory_path() / "cdcr_supervisor_core_test_trajectories";
  std::filesystem::create_directories(dir);
  return dir;
}

SupervisorSettings short_settings() {
  SupervisorSettings s;
  s.trajectory_dir = trajectory_folder();
  s.approach_ramp_s = 0.3;
  s.approach_hold_s = 0.1;
  s.trajectory_duration_s = 1.0;
  return s;
}

/// Plays the bridge (motor_state per cycle), the estimator and the controllers' status.
struct Harness {
  explicit Harness(SupervisorSettings s = short_settings()) : core(std::move(s), model::NominalParams{}) {
    ms.bridge_mode(msg::BRIDGE_FAILSAFE_PRETENSION);
  }

  void tip(const Vec3& p, std::uint64_t cycle = 0) {
    msg::TipState t;
    t.header().cycle(cycle);
    t.p_WT_m({p.x(), p.y(), p.z()});
    t.status_flags(msg::TIP_VALID);
    core.on_tip_state(t, now_ns);
  }
  /// One controller `name`, the tip at rest and 40 cycles: idle, ready to run.
  void settle_with(const std::string& name) {
    add_controller(name);
    tip({0, 0, 0.3});
    for (int i = 0; i < 40; ++i) step();
  }
  std::uint32_t add_controller(const std::string& name) {
    names.push_back(name);
    status(name);
    return dds::controller_id_of(name);
  }
  void status(const std::string& name) {
    msg::ControllerStatus st;
    st.controller_id(dds::controller_id_of(name));
    dds::copy_to_field(st.name(), name);
    core.on_controller_status(st, now_ns);
  }
  HealthInputs all_alive() const {
    const TopicLiveness ok{true, 1, 0, 0, 0};
    return {ok, ok, ok};
  }
  /// One cycle: motor_state(k) at t = k * dt, the estimator and the controllers alive.
  const msg::Reference& step() {
    ++k;
    now_ns += kMsNs;
    ms.header().cycle(k);
    ms.t_s(static_cast<double>(k) * dt_s);
    if (k % 100 == 0)
      for (const std::string& n : names) status(n);
    if (k % 20 == 0) {
      msg::TipState t;
      t.status_flags(msg::TIP_VALID);
      t.p_WT_m({ref.p_WT_m()[0] + tip_offset_m.x(), ref.p_WT_m()[1] + tip_offset_m.y(),
                ref.p_WT_m()[2] + tip_offset_m.z()});
      core.on_tip_state(t, now_ns);
      core.on_ground_truth(now_ns);
      core.update_health(all_alive(), now_ns);
    }
    core.on_motor_state(ms, now_ns, ref);
    return ref;
  }
  msg::SupervisorReply request(std::uint32_t command, const std::string& argument = "", double at_s = -1.0,
                               std::uint64_t at_cycle = 0) {
    msg::SupervisorRequest r;
    r.at_cycle(at_cycle);
    r.client_id(77);
    r.request_id(++request_id);
    r.command(command);
    // As the client: a time means "effective at" for a switch and "duration" for a run.
    r.at_trajectory_time_s(command == msg::COMMAND_SWITCH ? at_s : -1.0);
    r.duration_s(command == msg::COMMAND_RUN ? at_s : -1.0);
    dds::copy_to_field(r.argument(), argument);
    core.handle_request(r, now_ns);
    return take_reply();
  }
  msg::SupervisorReply take_reply() {
    msg::SupervisorReply reply;
    reply.result(9999);   // "no reply"
    core.take_reply(reply);
    return reply;
  }
  std::string text(const msg::SupervisorReply& r) const { return std::string(dds::field_view(r.message())); }

  SupervisorCore core;
  msg::MotorState ms;
  msg::Reference ref;
  std::vector<std::string> names;
  Vec3 tip_offset_m = Vec3::Zero();   // the estimator's tip, off the reference by this
  std::uint64_t now_ns = 10'000 * kMsNs;
  std::uint64_t k = 0;
  double dt_s = 0.001;
  std::uint64_t request_id = 0;
};

std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto path = trajectory_folder() / name;
  std::ofstream(path) << text;
  return path;
}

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
  const auto settings = SupervisorSettings::from_config(
      YAML::Load("supervisor: {switch_lead_cycles: 20, health: {lost_after_s: 0.5}, default_active: x}"), "f.yaml");
  EXPECT_EQ(settings.switch_lead_cycles, 20u);
  EXPECT_EQ(settings.lost_after_s, 0.5);
  EXPECT_EQ(settings.default_active, "x");
  EXPECT_EQ(settings.approach_ramp_s, 4.0);
  const auto message = [](const char* yaml) {
    try {
      SupervisorSettings::from_config(YAML::Load(yaml), "f.yaml");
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
  const auto file = SupervisorSettings::from_config(YAML::LoadFile(deployed), deployed);
  EXPECT_TRUE(std::filesystem::equivalent(file.trajectory_dir,
                                          std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/trajectories"))
      << file.trajectory_dir;
  EXPECT_EQ(file.switch_lead_cycles, SupervisorSettings{}.switch_lead_cycles);
  EXPECT_EQ(file.approach_ramp_s, SupervisorSettings{}.approach_ramp_s);
  EXPECT_EQ(file.fault_after_lost_s, SupervisorSettings{}.fault_after_lost_s);
}

}  // namespace
}  // namespace cdcr::supervisor
