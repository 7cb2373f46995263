#pragma once
/// @file
/// The client side of `cdcr-supervisor`: one request, one reply (status, switch, run, hold, estop,
/// reset), and `wait` on cdcr/system_status. Each returns the process exit code to use
/// (services/node.hpp exit_code) with the text to print.

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <string_view>

#include "idl/cdcr_msgs.h"
#include "services/participant.hpp"

namespace cdcr::supervisor {

struct ClientOptions {
  double timeout_s = 2.0;     ///< no reply within this -> "no supervisor answered", kNoAnswer
  /// COMMAND_SWITCH only: the supervisor replies when the bridge applies the new controller, which
  /// may be many cycles ahead (--at-s). Once a supervisor is matched, wait this much longer.
  double switch_wait_s = 120.0;
};

struct ClientReply {
  int exit_code = 0;          ///< kOk, kNoAnswer or kRejected
  std::uint32_t result = msg::RESULT_FAILED;
  std::string message;        ///< the supervisor's message, or why there is none
  std::uint64_t stamp_ns = 0; ///< the reply's header stamp (supervisor's monotonic clock, same host)
};

/// A client id from the pid and a random number (never 0).
std::uint32_t make_client_id() noexcept;

/// Sends one request and waits for the reply with this client's id and request id. Resends every
/// 0.5 s until answered (the supervisor answers a repeated request id again without executing it
/// twice): the first write can precede the supervisor's match with this client's reader.
/// `argument` longer than 127 characters throws std::invalid_argument. `time_s`: for COMMAND_SWITCH
/// the trajectory time it takes effect at, for COMMAND_RUN the trajectory's duration (< 0: none).
/// `at_cycle`: COMMAND_RUN only, the control cycle the run starts at (0: now).
ClientReply send_request(const dds::Participant& participant, std::uint32_t command, std::string_view argument,
                         double time_s, const ClientOptions& options, std::uint64_t at_cycle = 0);

/// What `wait` waits for: every condition given must hold in one cdcr/system_status sample.
struct WaitCondition {
  std::optional<std::uint32_t> state;        ///< SYSTEM_*
  std::optional<double> trajectory_time_s;   ///< trajectory_time_s >= this, on SEGMENT_TRACK or _HOLD
  std::optional<std::uint32_t> segment;      ///< SEGMENT_*
  /// Ready for `run`: not in fault/e-stop, the motor bridge and the estimator alive (health OK or
  /// DEGRADED), an active controller named.
  bool ready = false;
};
bool condition_holds(const WaitCondition& condition, const msg::SystemStatus& status) noexcept;
/// The condition cannot come any more in `status`: the system is in FAULT or e-stop, which only a
/// `reset` leaves (to idle, no segment), and the condition needs a run: state running or hold, a
/// segment other than none, or a trajectory time. Idle, fault, e-stop, segment none and `ready` may
/// still come (a reset, a drive fault, an e-stop request), so they wait.
bool condition_unreachable(const WaitCondition& condition, const msg::SystemStatus& status) noexcept;
/// The supervisor's health table in `status` has `service_id` alive (OK or degraded), as `ready` needs.
bool service_alive(const msg::SystemStatus& status, std::uint32_t service_id) noexcept;

struct WaitResult {
  int exit_code = 0;          ///< kOk, kNoAnswer when it timed out, kUnreachable when it cannot come
  std::string message;
  std::optional<msg::SystemStatus> status;   ///< the last status seen
};
WaitResult wait_for_status(const dds::Participant& participant, const WaitCondition& condition, double timeout_s);

/// `status`: the STATUS reply plus the latest cdcr/system_status and the controller names.
struct StatusReport {
  ClientReply reply;
  std::optional<msg::SystemStatus> status;
  std::map<std::uint32_t, std::string> names;   ///< controller id -> name (from SystemStatus.services)
};
StatusReport query_status(const dds::Participant& participant, const ClientOptions& options);
std::string format_status_text(const StatusReport& report);
std::string format_status_json(const StatusReport& report);

/// "idle" ... "estop" -> SYSTEM_*, "none" ... "hold" -> SEGMENT_*; nullopt if unknown.
std::optional<std::uint32_t> parse_state(std::string_view text) noexcept;
std::optional<std::uint32_t> parse_segment(std::string_view text) noexcept;

}  // namespace cdcr::supervisor
