#include "hardware/xbus/xbus.hpp"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace cdcr::xbus {

std::string_view error_text(std::uint8_t code) noexcept {
  switch (code) {
    case 0x03: return "period out of range";
    case 0x04: return "message invalid";
    case 0x1E: return "timer overflow";
    case 0x20: return "baud rate out of range";
    case 0x21: return "parameter out of range";
    case 0x28: return "device error";
    default: return "unknown error code";
  }
}

void append_frame(std::vector<std::uint8_t>& out, std::uint8_t message_id, std::span<const std::uint8_t> payload,
                  std::uint8_t bus_id) {
  if (payload.size() > kMaxPayloadLimit)
    throw std::invalid_argument("xbus frame: payload of " + std::to_string(payload.size()) +
                                " bytes is above the limit of 65535");
  const std::size_t start = out.size();
  out.push_back(kPreamble);
  out.push_back(bus_id);
  out.push_back(message_id);
  if (payload.size() > kMaxStandardPayload) {
    out.push_back(kExtendedLength);
    out.push_back(static_cast<std::uint8_t>(payload.size() >> 8));
    out.push_back(static_cast<std::uint8_t>(payload.size() & 0xFF));
  } else {
    out.push_back(static_cast<std::uint8_t>(payload.size()));
  }
  out.insert(out.end(), payload.begin(), payload.end());
  std::uint8_t sum = 0;
  for (std::size_t i = start + 1; i < out.size(); ++i) sum = static_cast<std::uint8_t>(sum + out[i]);
  out.push_back(static_cast<std::uint8_t>(0x100 - sum));
}

std::vector<std::uint8_t> encode_frame(std::uint8_t message_id, std::span<const std::uint8_t> payload,
                                       std::uint8_t bus_id) {
  std::vector<std::uint8_t> out;
  out.reserve(frame_size(payload.size()));
  append_frame(out, message_id, payload, bus_id);
  return out;
}

FrameParser::FrameParser(std::size_t max_payload) : max_payload_(max_payload) {
  if (max_payload < 1 || max_payload > kMaxPayloadLimit)
    throw std::invalid_argument("xbus parser: max_payload = " + std::to_string(max_payload) +
                                " is outside 1..65535");
  // Room for one whole maximal frame plus as much again of fresh bytes.
  buffer_.resize(2 * frame_size(max_payload));
}

void FrameParser::reset() noexcept {
  begin_ = end_ = pending_ = 0;
  lost_sync_ = false;
}

std::size_t FrameParser::feed(const std::uint8_t* data, std::size_t size) noexcept {
  if (pending_ != 0) {
    drop(pending_);
    pending_ = 0;
  }
  if (begin_ == end_) begin_ = end_ = 0;
  if (end_ + size > buffer_.size() && begin_ > 0) {
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    begin_ = 0;
  }
  const std::size_t n = std::min(size, buffer_.size() - end_);
  if (n > 0) std::memcpy(buffer_.data() + end_, data, n);
  end_ += n;
  return n;
}

bool FrameParser::next(Frame& out) noexcept {
  if (pending_ != 0) {
    drop(pending_);
    pending_ = 0;
  }
  for (;;) {
    // Skip to a preamble.
    const std::uint8_t* base = buffer_.data();
    std::size_t skipped = 0;
    while (begin_ + skipped < end_ && base[begin_ + skipped] != kPreamble) ++skipped;
    if (skipped > 0) {
      counters_.garbage_bytes += skipped;
      lost_sync_ = true;
      drop(skipped);
    }
    const std::size_t avail = end_ - begin_;
    if (avail < 2) return false;
    const std::uint8_t* p = base + begin_;
    if (p[1] != kBusIdMaster) {   // 0xFA inside garbage, not a frame start
      ++counters_.garbage_bytes;
      lost_sync_ = true;
      drop(1);
      continue;
    }
    if (avail < 4) return false;
    std::size_t header = 4;
    std::size_t length = p[3];
    if (length == kExtendedLength) {
      if (avail < 6) return false;
      length = (static_cast<std::size_t>(p[4]) << 8) | p[5];
      header = 6;
    }
    if (length > max_payload_) {
      ++counters_.oversized;
      lost_sync_ = true;
      drop(1);
      continue;
    }
    const std::size_t total = header + length + 1;
    if (avail < total) return false;
    std::uint8_t sum = 0;
    for (std::size_t i = 1; i < total; ++i) sum = static_cast<std::uint8_t>(sum + p[i]);
    if (sum != 0) {
      ++counters_.checksum_errors;
      lost_sync_ = true;
      drop(1);
      continue;
    }
    ++counters_.frames_ok;
    if (lost_sync_) {
      ++counters_.resyncs;
      lost_sync_ = false;
    }
    out.bus_id = p[1];
    out.message_id = p[2];
    out.payload = std::span<const std::uint8_t>(p + header, length);
    pending_ = total;
    return true;
  }
}

}  // namespace cdcr::xbus
