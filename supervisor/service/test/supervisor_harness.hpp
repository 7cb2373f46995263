#pragma once
// The harness of SupervisorCore's tests (supervisor_core_test.cpp, supervisor_switch_test.cpp): a core
// with short settings, driven cycle by cycle with the bridge's, the estimator's and the controllers'
// samples as the node would feed them.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "services/node.hpp"
#include "supervisor/service/supervisor_core.hpp"

namespace cdcr::supervisor::test {

inline constexpr std::uint64_t kMsNs = 1'000'000;

inline Vec3 vec(const std::array<double, 3>& a) { return {a[0], a[1], a[2]}; }

/// The folder the harness's supervisor reads `run NAME.csv` from.
inline std::filesystem::path trajectory_folder() {
  const auto dir = std::filesystem::temp_directory_path() / "cdcr_supervisor_core_test_trajectories";
  std::filesystem::create_directories(dir);
  return dir;
}

inline SupervisorSettings short_settings() {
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

inline std::filesystem::path write_file(const std::string& name, const std::string& text) {
  const auto path = trajectory_folder() / name;
  std::ofstream(path) << text;
  return path;
}

}  // namespace cdcr::supervisor::test
