// MotorBridgeService, backend hardware: the cycle clock the bridge keeps itself and the drives'
// currents (the rest of the service: motor_bridge_service.cpp).
#include "motor_bridge/motor_bridge_impl.hpp"

#include <cmath>
#include <exception>

namespace cdcr::bridge {

void MotorBridgeService::Impl::arm_drives() {
  drives->enable_current_mode();
  // A hung loop (its watchdog ends the process) must not leave the drives powered at the last current.
  dds::WaitLoop::set_hang_hook(
      [](void* group) noexcept {
        if (group != nullptr) static_cast<innfos::MotorGroup*>(group)->emergency_disable();
      },
      drives.get());
}

void MotorBridgeService::Impl::hardware_tick(std::uint64_t now_ns) noexcept {
  const auto period_ns = static_cast<std::uint64_t>(std::llround(config.period_s * 1e9));
  if (now_ns > hw_next_tick_ns + period_ns) {
    // More than a period late: count, log, and restart the clock instead of bursting to catch up.
    ++hw_overruns_total;
    if (hw_log.allow(now_ns))
      spdlog::warn("hardware cycle {}: {:.3f} ms late ({} overruns)", hw_cycle + 1,
                   static_cast<double>(now_ns - hw_next_tick_ns) * 1e-6, hw_overruns_total);
    hw_next_tick_ns = now_ns;
  }
  const std::uint64_t tick_ns = hw_next_tick_ns;
  hw_next_tick_ns += period_ns;
  drives->poll(now_ns);
  msg::MotorRaw& raw = raw_sample;
  raw.header().cycle(++hw_cycle);
  // The tick's scheduled time: k * period_s while no tick overran (the simulation's plant clock).
  raw.t_s(static_cast<double>(tick_ns - hw_start_ns) * 1e-9);
  const auto& fb = drives->feedback();
  for (int i = 0; i < kCables; ++i) {
    raw.angle_rad()[i] = fb[i].angle_rad;
    raw.speed_radps()[i] = fb[i].speed_radps;
    raw.torque_Nm()[i] = fb[i].torque_Nm;
  }
  const std::uint32_t faults = drives->fault_flags();
  raw.drive_fault_flags(faults);
  if (faults != hw_last_faults) {
    // Changes only (a fault lasts many cycles); the supervisor sees every cycle's flags in motor_state.
    spdlog::log(faults != 0 ? spdlog::level::err : spdlog::level::info,
                "hardware cycle {}: drive fault flags 0x{:08x} -> 0x{:08x} (alarms {} {} {} {}; heartbeat losses {}, "
                "alarms {}, position timeouts {})",
                hw_cycle, hw_last_faults, faults, drives->alarm_code(0), drives->alarm_code(1), drives->alarm_code(2),
                drives->alarm_code(3), drives->counters().heartbeat_losses, drives->counters().alarms,
                drives->counters().timeouts);
    hw_last_faults = faults;
  }
  const dds::Result written = motor_raw_writer->write_stamped(raw);
  if (written != dds::Result::kOk && hw_log.allow(now_ns))
    spdlog::error("hardware cycle {}: motor_raw write failed: {}", hw_cycle, dds::to_string(written));
  on_motor_raw(raw, now_ns);
}

void MotorBridgeService::Impl::apply_to_drives(const CycleOutput& out, std::uint64_t now_ns) noexcept {
  if (out.mode == Mode::kEstop) {
    // Once per e-stop, whatever enabled() says: a drive that did not acknowledge an earlier disable
    // gets another one.
    if (!hw_estop_disabled) {
      spdlog::warn("cycle {}: e-stop: disabling the drives", out.cycle);
      drives->disable_all();
      hw_estop_disabled = true;
    }
    return;
  }
  hw_estop_disabled = false;
  if (!drives->enabled()) {
    // The e-stop was reset: enable again (blocking for the drives' replies, at most once a second).
    if (hw_last_reenable_ns != 0 && now_ns - hw_last_reenable_ns < kSecondNs) return;
    hw_last_reenable_ns = now_ns;
    try {
      arm_drives();
      spdlog::info("cycle {}: e-stop left: drives enabled in current mode again", out.cycle);
    } catch (const std::exception& e) {
      ++hw_reenable_failures_total;
      spdlog::error("cycle {}: enabling the drives again failed ({} times): {}", out.cycle, hw_reenable_failures_total,
                    e.what());
      return;
    }
  }
  drives->command_torque(out.torque_Nm);
}

}  // namespace cdcr::bridge
