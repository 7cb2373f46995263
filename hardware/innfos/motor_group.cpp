#include "hardware/innfos/motor_group.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "config/clock.hpp"

namespace cdcr::innfos {

namespace {
std::uint64_t to_ns(double s) noexcept { return static_cast<std::uint64_t>(std::llround(s * 1e9)); }
}  // namespace

void MotorGroupConfig::validate(std::string_view section) const {
  for (std::size_t i = 0; i < 4; ++i)
    if (addresses[i] < 1 || addresses[i] > 254)
      throw std::invalid_argument(fmt::format("{}.addresses[{}] = {} is outside [1, 254]", section, i, addresses[i]));
  for (int i = 0; i < 4; ++i)
    for (int j = i + 1; j < 4; ++j)
      if (addresses[i] == addresses[j])
        throw std::invalid_argument(fmt::format("{}.addresses = {} appears twice (cables {} and {}): addresses must "
                                                "be distinct", section, addresses[i], i, j));
  for (std::size_t i = 0; i < 4; ++i)
    if (direction[i] != 1 && direction[i] != -1)
      throw std::invalid_argument(fmt::format("{}.direction[{}] = {} must be +1 or -1", section, i, direction[i]));
  for (std::size_t i = 0; i < 4; ++i)
    if (!std::isfinite(zero_position_rev[i]) || zero_position_rev[i] < -128.0 || zero_position_rev[i] >= 128.0)
      throw std::invalid_argument(fmt::format("{}.zero_position_rev[{}] = {} is outside the IQ24 range [-128, 128)",
                                              section, i, zero_position_rev[i]));
  if (heartbeat_timeout_s <= heartbeat_period_s)
    throw std::invalid_argument(fmt::format("{}.heartbeat_timeout_s = {} must be above heartbeat_period_s = {}",
                                            section, heartbeat_timeout_s, heartbeat_period_s));
}

std::unique_ptr<Transport> open_transport(const MotorGroupConfig& c) {
  if (c.transport == "socketcan") return std::make_unique<SocketCanTransport>(c.can_interface);
  return std::make_unique<EcbUdpTransport>(c.gateway_host, c.gateway_port, c.handshake_timeout_s);
}

MotorGroup::MotorGroup(std::unique_ptr<Transport> transport, const MotorGroupConfig& config)
    : transport_(std::move(transport)),
      config_(config),
      heartbeat_period_ns_(to_ns(config.heartbeat_period_s)),
      heartbeat_timeout_ns_(to_ns(config.heartbeat_timeout_s)),
      alarm_period_ns_(to_ns(config.alarm_poll_period_s)),
      feedback_period_ns_(to_ns(config.feedback_period_s)) {
  if (!transport_) throw std::invalid_argument("MotorGroup: no transport");
  for (int c = 0; c < 4; ++c) {
    if (config.addresses[c] < 1 || config.addresses[c] > 254)
      throw std::invalid_argument(fmt::format("MotorGroup: address of cable {} = {} is outside [1, 254]", c,
                                              config.addresses[c]));
    for (int d = 0; d < c; ++d)
      if (config.addresses[c] == config.addresses[d])
        throw std::invalid_argument(fmt::format("MotorGroup: address {} used by cables {} and {}",
                                                config.addresses[c], d, c));
    drives_[c].address = static_cast<std::uint8_t>(config.addresses[c]);
  }
  if (config.max_current_A > config.current_full_scale_A)
    throw std::invalid_argument(fmt::format("MotorGroup: max_current_A = {} is above current_full_scale_A = {}",
                                            config.max_current_A, config.current_full_scale_A));
}

MotorGroup::~MotorGroup() {
  disable_all();
  spdlog::info("innfos: {} drives disabled on shutdown ({} replies, {} bad, {} clamps, {} heartbeat losses, "
               "{} alarms)", transport_->describe(), counters_.replies, counters_.bad_replies, counters_.clamps,
               counters_.heartbeat_losses, counters_.alarms);
}

int MotorGroup::index_of(std::uint8_t address) const noexcept {
  for (int c = 0; c < 4; ++c)
    if (drives_[c].address == address) return c;
  return -1;
}

void MotorGroup::send_counted(const Message& m) noexcept {
  if (transport_->send(m) != Status::ok) ++counters_.send_errors;
}

bool MotorGroup::dispatch(const Message& m, std::uint64_t now_ns) noexcept {
  const int c = index_of(m.address);
  if (c < 0) {
    ++counters_.unknown_address;
    return false;
  }
  Reply r;
  if (decode_reply(m, config_.current_full_scale_A, r) != Status::ok) {
    ++counters_.bad_replies;
    std::uint64_t suppressed = 0;
    if (log_limit_.should_log(now_ns, suppressed))
      spdlog::warn("innfos: drive {}: undecodable reply command 0x{:02X} length {} ({} more log lines suppressed)",
                   m.address, m.command, m.length, suppressed);
    return false;
  }
  ++counters_.replies;
  Drive& d = drives_[c];
  switch (m.command) {
    case cmd::read_position:
      d.position_rev = r.value;
      d.last_position_ns = now_ns;
      d.stale = false;
      break;
    case cmd::read_speed: d.speed_rpm = r.value; break;
    case cmd::read_current: d.current_A = r.value; break;
    case cmd::heartbeat:
      if (r.success) {
        d.last_heartbeat_ns = now_ns;
        d.heartbeat_lost = false;
      }
      break;
    case cmd::read_alarm:
      if (r.alarm_bits != 0 && d.alarm == 0) {
        ++counters_.alarms;
        std::uint64_t suppressed = 0;
        if (log_limit_.should_log(now_ns, suppressed))
          spdlog::error("innfos: drive {} (cable {}) alarm 0x{:04X} ({}) ({} more log lines suppressed)",
                        m.address, c, r.alarm_bits, alarm::name(r.alarm_bits), suppressed);
      }
      d.alarm = r.alarm_bits;
      break;
    default:
      d.ack_command = m.command;
      d.ack_seen = true;
      d.ack_success = r.success;
      break;
  }
  update_feedback(c);
  return m.command != cmd::heartbeat || r.success;
}

void MotorGroup::update_feedback(int c) noexcept {
  const Drive& d = drives_[c];
  const double dir = config_.direction[c];
  DriveFeedback& f = feedback_[c];
  f.angle_rad = dir * (d.position_rev - config_.zero_position_rev[c]) / config_.gear_ratio * 2.0 * std::numbers::pi;
  f.speed_radps = dir * d.speed_rpm / config_.gear_ratio * 2.0 * std::numbers::pi / 60.0;
  f.torque_Nm = dir * d.current_A * config_.torque_constant_Nm_per_A;
}

bool MotorGroup::request_ack(int c, const Message& request, double timeout_s) noexcept {
  Drive& d = drives_[c];
  d.ack_seen = false;
  if (transport_->send(request) != Status::ok) {
    ++counters_.send_errors;
    return false;
  }
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(static_cast<std::int64_t>(timeout_s * 1e9));
  for (;;) {
    if (d.ack_seen && d.ack_command == request.command) return d.ack_success;
    const auto left = deadline - std::chrono::steady_clock::now();
    if (left <= std::chrono::nanoseconds::zero()) return false;
    Message m;
    const Status s = transport_->receive(m, left);
    if (s != Status::ok) return false;
    const bool valid = dispatch(m, monotonic_ns());
    // The heartbeat and the reads are handled by dispatch, not as acks: their reply counts only when it
    // decoded (a malformed alarm reply must not pass for "no alarm").
    if (m.address == request.address && m.command == request.command &&
        (request.command == cmd::heartbeat || request.command == cmd::read_alarm || request.command == cmd::read_position ||
         request.command == cmd::read_speed || request.command == cmd::read_current))
      return valid;
  }
}

void MotorGroup::read_blocking(int c, std::uint8_t command, const char* what) {
  if (!request_ack(c, make_read(drives_[c].address, command), config_.response_timeout_s))
    throw std::runtime_error(fmt::format("innfos: drive {} (cable {}) via {}: no valid reply to the {} read (0x{:02X}) "
                                         "within {} s", drives_[c].address, c, transport_->describe(), what,
                                         command, config_.response_timeout_s));
}

void MotorGroup::enable_current_mode() {
  try {
    enable_each();
  } catch (...) {
    // The drives enabled before the one that failed must not stay powered.
    disable_all();
    throw;
  }
  for (Drive& d : drives_) d.fault_latched = false;
  enabled_ = true;
  const std::uint64_t now = monotonic_ns();
  next_heartbeat_ns_ = next_alarm_ns_ = next_feedback_ns_ = now;
}

void MotorGroup::enable_each() {
  const double t = config_.response_timeout_s;
  for (int c = 0; c < 4; ++c) {
    Drive& d = drives_[c];
    const auto fail = [&](const std::string& what) {
      throw std::runtime_error(fmt::format("innfos: drive {} (cable {}) via {}: {}", d.address, c,
                                           transport_->describe(), what));
    };
    if (!request_ack(c, make_heartbeat(d.address), t))
      fail(fmt::format("no heartbeat reply within {} s (powered? address right? see cdcr-motor-tool scan)", t));
    read_blocking(c, cmd::read_alarm, "alarm");
    if (d.alarm != 0)
      fail(fmt::format("alarm 0x{:04X} ({}) is set; find its cause, then cdcr-motor-tool clear-alarms", d.alarm,
                       alarm::name(d.alarm)));
    if (!request_ack(c, make_enable(d.address, true), t)) fail("enable (0x2A 01) not acknowledged with 0x01");
    if (!request_ack(c, make_mode(d.address, Mode::current), t))
      fail("current mode (0x07 01) not acknowledged with 0x01");
    Message zero;
    (void)make_current(d.address, 0.0, zero);
    if (transport_->send(zero) != Status::ok) fail("current setpoint 0 could not be sent");
    d.commanded_A = 0.0;
    read_blocking(c, cmd::read_position, "position");
    read_blocking(c, cmd::read_speed, "speed");
    read_blocking(c, cmd::read_current, "current");
    spdlog::info("innfos: drive {} (cable {}) enabled in current mode at {:.4f} rev", d.address, c, d.position_rev);
  }
}

void MotorGroup::emergency_disable() const noexcept {
  for (const Drive& d : drives_) {
    Message zero;
    (void)make_current(d.address, 0.0, zero);
    (void)transport_->send(zero);
    (void)transport_->send(make_enable(d.address, false));
  }
}

void MotorGroup::disable_all() noexcept {
  const bool was_enabled = enabled_;
  enabled_ = false;  // first: command_torque stops sending at once
  // Zero current and disable to every drive first, then the acknowledgements: a silent drive must
  // not keep the others powered while its reply times out.
  for (Drive& d : drives_) {
    Message zero;
    (void)make_current(d.address, 0.0, zero);
    send_counted(zero);
    d.commanded_A = 0.0;
    d.ack_seen = false;
    send_counted(make_enable(d.address, false));
  }
  const auto acknowledged = [](const Drive& d) { return d.ack_seen && d.ack_command == cmd::enable && d.ack_success; };
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::nanoseconds(static_cast<std::int64_t>(config_.response_timeout_s * 1e9));
  while (!std::all_of(drives_.begin(), drives_.end(), acknowledged)) {
    const auto left = deadline - std::chrono::steady_clock::now();
    Message m;
    if (left <= std::chrono::nanoseconds::zero() || transport_->receive(m, left) != Status::ok) break;
    dispatch(m, monotonic_ns());
  }
  int failed = 0;
  for (int c = 0; c < 4; ++c) {
    const Drive& d = drives_[c];
    if (!acknowledged(d)) {
      ++counters_.failed_acks;
      ++failed;
      spdlog::error("innfos: drive {} (cable {}): disable (0x2A 00) not acknowledged within {} s", d.address, c,
                    config_.response_timeout_s);
    }
  }
  spdlog::log(was_enabled ? spdlog::level::info : spdlog::level::debug,
              "innfos: disable sent to all drives ({} not acknowledged)", failed);
}

void MotorGroup::poll(std::uint64_t now_ns) noexcept {
  // Bounded: a flood of frames must not hold the cycle; what is left is read in the next one.
  Message m;
  for (int i = 0; i < kMaxRepliesPerPoll; ++i) {
    if (transport_->receive(m, std::chrono::nanoseconds::zero()) != Status::ok) break;
    dispatch(m, now_ns);
  }
  if (const std::uint64_t bad = transport_->counters().bad_frames; bad != counters_.bad_frames) {
    std::uint64_t suppressed = 0;
    if (log_limit_.should_log(now_ns, suppressed))
      spdlog::warn("innfos: {}: {} bad frames so far ({} more log lines suppressed)", transport_->describe(), bad,
                   suppressed);
    counters_.bad_frames = bad;
  }

  for (int c = 0; c < 4; ++c) {
    Drive& d = drives_[c];
    const bool hb_lost = d.last_heartbeat_ns == 0 || now_ns - d.last_heartbeat_ns > heartbeat_timeout_ns_;
    if (hb_lost && !d.heartbeat_lost) {
      ++counters_.heartbeat_losses;
      // The drive may have lost power or its mode meanwhile: it stays a fault until enable_current_mode()
      // has checked it again (e-stop + reset), even when its heartbeat comes back.
      if (enabled_) d.fault_latched = true;
      std::uint64_t suppressed = 0;
      if (log_limit_.should_log(now_ns, suppressed))
        spdlog::error("innfos: drive {} (cable {}): no heartbeat reply for {} s ({} more log lines suppressed)",
                      d.address, c, config_.heartbeat_timeout_s, suppressed);
    }
    d.heartbeat_lost = hb_lost;
    const bool stale = d.last_position_ns == 0 || now_ns - d.last_position_ns > heartbeat_timeout_ns_;
    if (stale && !d.stale) ++counters_.timeouts;
    d.stale = stale;
  }

  if (now_ns >= next_feedback_ns_) {
    // From the planned time, not from now: at a feedback period of two cycles a late tick must not
    // push the reads to every third cycle.
    next_feedback_ns_ += feedback_period_ns_;
    if (next_feedback_ns_ <= now_ns) next_feedback_ns_ = now_ns + feedback_period_ns_;
    for (const Drive& d : drives_) {
      send_counted(make_read(d.address, cmd::read_position));
      send_counted(make_read(d.address, cmd::read_speed));
      send_counted(make_read(d.address, cmd::read_current));
    }
  }
  if (now_ns >= next_heartbeat_ns_) {
    next_heartbeat_ns_ = now_ns + heartbeat_period_ns_;
    for (const Drive& d : drives_) send_counted(make_heartbeat(d.address));
  }
  if (now_ns >= next_alarm_ns_) {
    next_alarm_ns_ = now_ns + alarm_period_ns_;
    for (const Drive& d : drives_) send_counted(make_read_alarm(d.address));
  }
}

void MotorGroup::command_torque(const std::array<double, 4>& torque_Nm) noexcept {
  if (!enabled_) {
    ++counters_.commands_while_disabled;
    return;
  }
  for (int c = 0; c < 4; ++c) {
    Drive& d = drives_[c];
    if (!std::isfinite(torque_Nm[c])) {
      ++counters_.rejected_setpoints;
      continue;  // the previous setpoint stays: the bridge's own checks come first
    }
    double current_A = config_.direction[c] * torque_Nm[c] / config_.torque_constant_Nm_per_A;
    if (std::abs(current_A) > config_.max_current_A) {
      ++counters_.clamps;
      current_A = std::copysign(config_.max_current_A, current_A);
    }
    Message m;
    if (make_current(d.address, current_A / config_.current_full_scale_A, m) != Status::ok) {
      ++counters_.rejected_setpoints;
      continue;
    }
    send_counted(m);
    d.commanded_A = current_A;
  }
}

std::uint32_t MotorGroup::fault_flags() const noexcept {
  std::uint32_t flags = 0;
  for (int c = 0; c < 4; ++c) {
    const Drive& d = drives_[c];
    std::uint32_t bits = 0;
    if (d.heartbeat_lost || d.fault_latched || d.alarm != 0) bits |= kDriveFault;
    if (d.stale) bits |= kEncoderStale;
    flags |= bits << (8 * c);
  }
  return flags;
}

std::uint32_t MotorGroup::alarm_code(int cable) const noexcept {
  return cable >= 0 && cable < 4 ? drives_[cable].alarm : 0;
}

double MotorGroup::commanded_current_A(int cable) const noexcept {
  return cable >= 0 && cable < 4 ? drives_[cable].commanded_A : 0.0;
}

}  // namespace cdcr::innfos
