#include "motor_bridge/bridge_config.hpp"

#include <algorithm>
#include <stdexcept>

#include <fmt/format.h>

#include "config/archive.hpp"

namespace cdcr::bridge {

namespace {
constexpr double kMaxCanBusLoad = 0.8;
// Bits of a CAN 2.0A frame with n data bytes before stuffing, and the stuffing allowance.
constexpr double frame_bits(int data_bytes) { return 47.0 + 8.0 * data_bytes; }
constexpr double kStuffing = 1.2;
}  // namespace

double BridgeConfig::can_bus_load() const noexcept {
  const innfos::MotorGroupConfig& h = hardware;
  const double read_period_s = std::max(h.feedback_period_s, period_s);
  // Command byte + IQ24 parameter = 5 bytes; requests are the command byte alone; the heartbeat reply
  // carries 1 parameter byte, the alarm reply 2.
  const double bits_per_s = 4.0 / period_s * frame_bits(5) +
                            3.0 * 4.0 / read_period_s * (frame_bits(1) + frame_bits(5)) +
                            4.0 / h.heartbeat_period_s * (frame_bits(1) + frame_bits(2)) +
                            4.0 / h.alarm_poll_period_s * (frame_bits(1) + frame_bits(3));
  return bits_per_s * kStuffing / 1e6;
}

void BridgeConfig::validate() const {
  hardware.validate();
  const BridgeParams& p = logic;
  if (p.pretension_N > p.max_tension_N)
    throw std::invalid_argument(fmt::format("motor_bridge.pretension_N = {} is above max_tension_N = {}",
                                            p.pretension_N, p.max_tension_N));
  const double pretension_torque_Nm = p.pretension_N * p.spool_radius_m / p.motor_efficiency;
  if (pretension_torque_Nm > p.torque_limit_Nm)
    throw std::invalid_argument(fmt::format("motor_bridge.pretension_N = {} needs {} N m, above torque_limit_Nm = {}",
                                            p.pretension_N, pretension_torque_Nm, p.torque_limit_Nm));

  if (backend == "hardware" && can_bus_load() > kMaxCanBusLoad)
    throw std::invalid_argument(fmt::format(
        "motor_bridge.period_s = {} s with motor_bridge.hardware.feedback_period_s = {} s needs ~{:.2f} of the "
        "1 Mbit/s CAN bus, above {}: raise feedback_period_s (reads) or period_s", period_s,
        hardware.feedback_period_s, can_bus_load(), kMaxCanBusLoad));
}

BridgeConfig BridgeConfig::from_config(const config::ConfigFile& file) {
  BridgeConfig c;
  const config::ConfigSection s = file.section("motor_bridge");
  config::read_into(s, c);
  if (s.has("pretension_N")) c.pretension_from = PretensionFrom::kBridgeKey;
  // The failsafe holds the controllers' tension floor: declared once, as controllers.allocation.
  // pretension_N, and taken from there. The bridge's own key is for a file without controllers (the
  // emulated rig's drives hold no cable: 0); beside a different controllers' value it is refused.
  // Taken before validate(), which checks the pretension the failsafe will hold.
  const config::ConfigSection allocation = file.section("controllers").section("allocation");
  if (allocation.has("pretension_N")) {
    const double floor_N = allocation.number("pretension_N", c.logic.pretension_N, 0.0, 1e4);
    if (s.has("pretension_N") && floor_N != c.logic.pretension_N)
      throw std::invalid_argument(fmt::format(
          "{} = {} differs from {} = {}: the failsafe holds the controllers' floor; remove motor_bridge.pretension_N",
          s.where("pretension_N"), c.logic.pretension_N, allocation.where("pretension_N"), floor_N));
    c.logic.pretension_N = floor_N;
    c.pretension_from = PretensionFrom::kControllers;
  }
  config::in_file(file.origin(), [&] { c.validate(); });
  c.model = config::read_params<model::NominalParams>(file.section("model"));
  return c;
}

namespace {
/// The failsafe's tension floor, printed where it is declared (controllers.allocation).
struct PrintedPretension {
  struct Allocation {
    double pretension_N;
    template <class Archive>
    void serialize(Archive& a) {
      a.visit("pretension_N", pretension_N, "N, the tension floor the failsafe holds too (controller_params.hpp)");
    }
  } allocation;
  template <class Archive>
  void serialize(Archive& a) {
    a.section("allocation", allocation);
  }
};
}  // namespace

std::string BridgeConfig::print() const {
  config::ConfigPrinter printer;
  printer.add("motor_bridge", *this,
              "cdcr-motor-bridge; cable length = model.rest_length_m - spool_radius_m * angle_rad");
  if (pretension_from == PretensionFrom::kControllers)
    printer.add("controllers", PrintedPretension{{logic.pretension_N}}, "the bridge reads the allocation's floor only");
  return printer.add("model", model, "the controllers' nominal model (model/nominal_model.hpp)").text();
}

}  // namespace cdcr::bridge
