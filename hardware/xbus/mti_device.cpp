#include "hardware/xbus/mti_device.hpp"

#include <fmt/format.h>

#include <system_error>
#include <utility>

namespace cdcr::xbus {
namespace {

std::uint64_t now_ns() noexcept {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

ParserCounters sum(const ParserCounters& a, const ParserCounters& b) noexcept {
  return {a.frames_ok + b.frames_ok, a.checksum_errors + b.checksum_errors, a.oversized + b.oversized,
          a.garbage_bytes + b.garbage_bytes, a.resyncs + b.resyncs};
}

}  // namespace

const char* to_string(ReadStatus status) noexcept {
  switch (status) {
    case ReadStatus::kOk: return "ok";
    case ReadStatus::kTimeout: return "timeout";
    case ReadStatus::kDeviceGone: return "device gone";
    case ReadStatus::kIoError: return "I/O error";
    case ReadStatus::kDeviceError: return "device error message";
    case ReadStatus::kNotOpen: return "not open";
  }
  return "?";
}

std::vector<OutputSetting> default_outputs(std::uint16_t rate_hz) {
  return {{xdi::kPacketCounter, kEveryPacket}, {xdi::kSampleTimeFine, kEveryPacket},
          {xdi::kQuaternion, rate_hz},         {xdi::kAcceleration, rate_hz},
          {xdi::kRateOfTurn, rate_hz},         {xdi::kStatusWord, kEveryPacket}};
}

MtiDevice::MtiDevice(MtiDeviceConfig config) : config_(std::move(config)), parser_(config_.max_payload) {
  if (!is_supported_baud_rate(config_.baud_rate))
    throw std::invalid_argument(fmt::format("MTi {}: baud rate {} is not a termios rate", config_.device_path,
                                            config_.baud_rate));
  if (config_.output_rate_hz == 0 || config_.output_rate_hz == kEveryPacket)
    throw std::invalid_argument(fmt::format("MTi {}: output rate {} Hz is outside 1..65534", config_.device_path,
                                            config_.output_rate_hz));
  if (config_.configure_retries < 1)
    throw std::invalid_argument(fmt::format("MTi {}: configure_retries = {} is below 1", config_.device_path,
                                            config_.configure_retries));
}

const MtiCounters& MtiDevice::counters() const noexcept {
  counters_.parser = sum(parser_base_, parser_.counters());
  return counters_;
}

std::string MtiDevice::last_error() const { return port_ ? port_->last_error() : config_.device_path + ": not open"; }

void MtiDevice::open() {
  close();
  try {
    port_.emplace(config_.device_path, config_.baud_rate);
  } catch (const std::system_error& e) {
    const int err = e.code().value();
    throw DeviceError(e.what(), err == ENOENT || err == EIO || err == ENXIO || err == ENODEV);
  }
  rx_begin_ = rx_end_ = 0;
  have_counter_ = false;
}

void MtiDevice::close() noexcept {
  if (port_) port_.reset();
  // Keep the parser's counters across connections, but none of its bytes.
  parser_base_ = sum(parser_base_, parser_.counters());
  parser_ = FrameParser(config_.max_payload);
  rx_begin_ = rx_end_ = 0;
}

MtiDevice::Wait MtiDevice::next_frame(std::chrono::steady_clock::time_point deadline, Frame& frame) noexcept {
  for (;;) {
    if (parser_.next(frame)) return Wait::kFrame;
    if (rx_begin_ < rx_end_) {
      rx_begin_ += parser_.feed(rx_.data() + rx_begin_, rx_end_ - rx_begin_);
      continue;
    }
    const auto now = std::chrono::steady_clock::now();
    const auto left = deadline > now ? deadline - now : std::chrono::nanoseconds(0);
    std::size_t n = 0;
    const IoStatus s = port_->read(rx_.data(), rx_.size(), left, n);
    if (s == IoStatus::kTimeout) return Wait::kTimeout;
    if (s == IoStatus::kDeviceGone) return Wait::kGone;
    if (s != IoStatus::kOk) return Wait::kIoError;
    rx_time_ns_ = now_ns();
    rx_begin_ = 0;
    rx_end_ = n;
  }
}

void MtiDevice::send(const std::vector<std::uint8_t>& bytes, const char* step) {
  const IoStatus s = port_->write_all(bytes.data(), bytes.size(), std::chrono::seconds(1));
  if (s != IoStatus::kOk)
    throw DeviceError(fmt::format("MTi {}: {}: write {}: {}", config_.device_path, step, to_string(s),
                                  port_->last_error()),
                      s == IoStatus::kDeviceGone);
}

bool MtiDevice::await_ack(std::uint8_t ack_mid, const char* step, std::vector<std::uint8_t>* ack_payload) {
  const auto deadline = std::chrono::steady_clock::now() + config_.ack_timeout;
  Frame frame;
  for (;;) {
    const Wait w = next_frame(deadline, frame);
    if (w == Wait::kTimeout) return false;
    if (w == Wait::kGone || w == Wait::kIoError)
      throw DeviceError(fmt::format("MTi {}: {}: {}", config_.device_path, step, port_->last_error()),
                        w == Wait::kGone);
    if (frame.message_id == ack_mid) {
      if (ack_payload) ack_payload->assign(frame.payload.begin(), frame.payload.end());
      return true;
    }
    if (frame.message_id == mid::kError) {
      ++counters_.device_errors;
      last_device_error_ = parse_error(frame.payload);
      throw DeviceError(fmt::format("MTi {}: {} refused: {}", config_.device_path, step, describe(last_device_error_)),
                        false);
    }
    if (frame.message_id == mid::kWakeUp) {   // a device that just powered up: keep it in config mode
      ++counters_.wakeups_answered;
      send(wake_up_ack(), "WakeUpAck");
    }
    // MTData2 still streaming before GoToConfig took effect, or anything else: ignored.
  }
}

void MtiDevice::configure(const std::vector<OutputSetting>& outputs) {
  if (!is_open()) throw DeviceError(fmt::format("MTi {}: configure: not open", config_.device_path), false);
  port_->discard_input();
  bool in_config = false;
  for (int attempt = 0; attempt < config_.configure_retries && !in_config; ++attempt) {
    send(go_to_config(), "GoToConfig");
    in_config = await_ack(mid::kGoToConfigAck, "GoToConfig", nullptr);
  }
  if (!in_config)
    throw DeviceError(fmt::format("MTi {}: no GoToConfig acknowledgement after {} attempts of {} ms",
                                  config_.device_path, config_.configure_retries,
                                  std::chrono::duration_cast<std::chrono::milliseconds>(config_.ack_timeout).count()),
                      false);

  std::vector<std::uint8_t> payload;
  send(req_device_id(), "ReqDID");
  if (!await_ack(mid::kDeviceId, "ReqDID", &payload))
    throw DeviceError(fmt::format("MTi {}: no DeviceID answer to ReqDID", config_.device_path), false);
  device_id_ = parse_device_id(payload);

  send(set_output_configuration(outputs), "SetOutputConfiguration");
  if (!await_ack(mid::kSetOutputConfigurationAck, "SetOutputConfiguration", &payload))
    throw DeviceError(fmt::format("MTi {}: no SetOutputConfiguration acknowledgement", config_.device_path), false);
  // The ack carries the configuration the device applied (Scottapotamas/xsens-mti mtmanager_packets.md).
  if (!payload.empty()) {
    const auto applied = parse_output_configuration(payload);
    if (!applied || *applied != outputs) {
      std::string text;
      if (applied)
        for (const OutputSetting& o : *applied) text += fmt::format(" {:04X}@{}", o.data_id, o.rate_hz);
      throw DeviceError(fmt::format("MTi {}: the device applied another output configuration:{}", config_.device_path,
                                    applied ? text : std::string(" (malformed ack)")),
                        false);
    }
  }

  send(go_to_measurement(), "GoToMeasurement");
  if (!await_ack(mid::kGoToMeasurementAck, "GoToMeasurement", nullptr))
    throw DeviceError(fmt::format("MTi {}: no GoToMeasurement acknowledgement", config_.device_path), false);
  have_counter_ = false;
}

void MtiDevice::handle_measurement_frame(const Frame& frame, MtiSample& out, bool& got) noexcept {
  if (frame.message_id != mid::kMtData2) {
    ++counters_.other_messages;
    return;
  }
  const DecodeResult r = decode_mtdata2(frame.payload, out.data);
  counters_.unknown_items += r.unknown_items;
  if (r.status != DecodeStatus::kOk) {
    ++counters_.corrupt_packets;
    return;
  }
  if (out.data.has(field::kPacketCounter)) {
    const std::uint16_t c = out.data.packet_counter;
    if (have_counter_) {
      if (c == last_counter_)
        ++counters_.counter_repeats;
      else
        counters_.samples_dropped += static_cast<std::uint16_t>(c - last_counter_ - 1);
    }
    have_counter_ = true;
    last_counter_ = c;
  }
  ++counters_.samples_ok;
  out.receive_ns = rx_time_ns_;
  got = true;
}

ReadStatus MtiDevice::read_sample(std::chrono::nanoseconds timeout, MtiSample& out) noexcept {
  if (!is_open()) return ReadStatus::kNotOpen;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  Frame frame;
  for (;;) {
    const Wait w = next_frame(deadline, frame);
    if (w == Wait::kTimeout) return ReadStatus::kTimeout;
    if (w == Wait::kGone) return ReadStatus::kDeviceGone;
    if (w == Wait::kIoError) return ReadStatus::kIoError;
    if (frame.message_id == mid::kError) {
      ++counters_.device_errors;
      last_device_error_ = parse_error(frame.payload);
      return ReadStatus::kDeviceError;
    }
    bool got = false;
    handle_measurement_frame(frame, out, got);
    if (got) return ReadStatus::kOk;
  }
}

}  // namespace cdcr::xbus
