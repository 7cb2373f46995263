#pragma once
/// @file
/// What every service executable shares: the common command-line options (config file, domain, QoS
/// file and profile, clock mode, log level), logging set-up, the exit-code convention, controller
/// ids, and the lockstep acknowledgement.
///
/// Defaults come from the environment so that a launcher (or a test) sets them once for all
/// processes: CDCR_DOMAIN, CDCR_CLOCK, CDCR_QOS_PROFILE, FASTRTPS_DEFAULT_PROFILES_FILE,
/// CDCR_QOS_HOST_FILE, CDCR_SECURITY_DIR, CDCR_IDENTITY, CDCR_DATA_MULTICAST. A command-line flag wins over the environment.

#include <array>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

#include "config/cli_main.hpp"
#include "services/topics.hpp"

namespace CLI {
class App;
}

namespace cdcr::dds {

/// How simulated time advances (architecture.md, "Time").
enum class ClockMode : std::uint8_t {
  kWall = 0,   ///< the plant steps on a real-time timer; services react to whatever arrives
  kLockstep,   ///< the plant steps only when every service acknowledged the previous step
};
std::string_view to_string(ClockMode mode) noexcept;
/// "wall" or "lockstep"; throws std::invalid_argument naming the value otherwise.
ClockMode parse_clock_mode(std::string_view text);

/// The options every service takes.
struct NodeOptions {
  std::string config_file;                     ///< YAML; empty: built-in defaults
  std::uint32_t domain_id = 0;                 ///< CDCR_DOMAIN, else 0
  std::string qos_file;                        ///< FASTRTPS_DEFAULT_PROFILES_FILE, else the built-in path
  /// CDCR_QOS_PROFILE, else cdcr_local_udp: UDP loopback only. Fast DDS 2.9.1 (Debian) has
  /// shared-memory bugs fixed only in 2.9.2 that a service restart or a SIGKILL hits (a restarted
  /// reader that never receives again; "Interprocess mutex timeout ... owner died" aborts), and SHM
  /// buys nothing measurable here (one hop p50 ~46 us either way). cdcr_local adds SHM.
  std::string participant_profile = "cdcr_local_udp";
  std::string host_qos_file;                   ///< CDCR_QOS_HOST_FILE: a host's own profiles (deploy/hosts/)
  std::string security_dir;                    ///< CDCR_SECURITY_DIR: DDS Security on with these files
  std::string identity;                        ///< CDCR_IDENTITY: the identity in security_dir
  /// CDCR_RT_PRIORITY: SCHED_FIFO at this priority (1-99) for the process and every thread it creates
  /// from make_participant on (Fast DDS's included); 0: the default scheduler. docs/performance.md
  /// measured why the 1 kHz loop needs it on a busy host.
  int rt_priority = 0;
  ClockMode clock = ClockMode::kWall;          ///< CDCR_CLOCK, else wall
  /// CDCR_DATA_MULTICAST: the group of ParticipantConfig::data_multicast_group that make_participant
  /// uses for the wall clock on the loopback profile (cdcr_local_udp) without security; "off": none.
  /// Other profiles and lockstep never use it (a LAN's multicast is the host file's business).
  std::string data_multicast = "239.255.0.1";
  std::string log_level = "info";              ///< CDCR_LOG_LEVEL, else info: trace, debug, info, warn, error, critical, off
  /// CDCR_ROS2_NAMES=1: topics and types as ROS 2 names them (ParticipantConfig::ros2_names).
  bool ros2_names = false;
  /// CDCR_WATCHDOG_S: a service whose loop does not come back to wait for its inputs within this
  /// many seconds is hung and ends itself with exit_code::kHung, for its launcher to restart
  /// (WaitLoop::set_process_watchdog); 0: no watchdog. 5 s: far above any wake's work (the slowest,
  /// a recorder's chunk, takes milliseconds), short beside a person noticing.
  double watchdog_s = 5.0;

  /// Defaults from the environment (see the file comment). Throws std::invalid_argument for a
  /// malformed CDCR_DOMAIN or CDCR_CLOCK.
  static NodeOptions from_environment();
};

/// The QoS file used when neither a flag nor the environment names one: the source tree's
/// deploy/qos/cdcr_qos.xml when it exists, else the installed share/cdcr/qos/cdcr_qos.xml.
std::string default_qos_file();

/// The log levels every program takes (--log-level, CDCR_LOG_LEVEL), spdlog's names.
inline constexpr std::array<std::string_view, 7> kLogLevels = {"trace", "debug", "info", "warn",
                                                               "error", "critical", "off"};
/// "trace, debug, info, warn, error, critical, off".
std::string log_level_list();

/// Whether a program reads a --config file (a tool with nothing to configure does not offer one).
enum class ConfigFile : std::uint8_t { kRead, kNone };

/// Adds --config (unless kNone), --domain, --qos, --qos-host, --qos-profile, --security, --identity,
/// --rt-priority, --clock and --log-level to `app`, bound to `options`
/// (whose current values, e.g. from_environment(), are the defaults shown in --help).
void add_node_options(CLI::App& app, NodeOptions& options, ConfigFile config = ConfigFile::kRead);

/// spdlog to stderr, pattern "[time] [service] [level] message", at `level`. Throws
/// std::invalid_argument for an unknown level name.
void setup_logging(std::string_view service_name, const std::string& level);

/// The participant of `options` (domain, profile, QoS and host files, security). With
/// options.rt_priority > 0 it first switches the calling thread to SCHED_FIFO, so that the
/// participant's threads inherit it; throws std::runtime_error naming the priority and the reason
/// when the system refuses (no root, CAP_SYS_NICE or LimitRTPRIO). Otherwise throws as Participant's
/// constructor.
Participant make_participant(const NodeOptions& options);

/// The whole frame of a service's main(): NodeOptions from the environment (a malformed variable:
/// its message and kUsage), the node options added to `app` after the service's own, the command line
/// parsed, then `body(options)` as run_cli_main runs it. `executable` names the program in errors.
int service_main(CLI::App& app, int argc, char** argv, std::string_view executable,
                 const std::function<int(const NodeOptions&)>& body, ConfigFile config = ConfigFile::kRead);

/// A controller's wire id from its --id NAME: FNV-1a of the name with the top bit set, so it never
/// collides with the SERVICE_ID_* constants (all < 2^31). Names are case-sensitive.
std::uint32_t controller_id_of(std::string_view name) noexcept;

/// Copies `text` into a fixed char array field, NUL-terminated, truncating if needed.
template <std::size_t N>
void copy_to_field(std::array<char, N>& field, std::string_view text) noexcept {
  const std::size_t n = text.size() < N - 1 ? text.size() : N - 1;
  for (std::size_t i = 0; i < n; ++i) field[i] = text[i];
  for (std::size_t i = n; i < N; ++i) field[i] = '\0';
}
/// The NUL-terminated string of a fixed char array field (never reads past the array).
template <std::size_t N>
std::string_view field_view(const std::array<char, N>& field) noexcept {
  std::size_t n = 0;
  while (n < N && field[n] != '\0') ++n;
  return {field.data(), n};
}

/// The service side of the lockstep protocol (docs/services.md, "Lockstep"): a hello (step 0) every
/// 200 ms until the first acknowledged step, then one StepAck per finished cycle. No step for 1 s (the
/// plant died, or a restarted one waits for hellos): hello again until the next step, or a new plant
/// waits for ever. In wall mode every call is a no-op, so services call it unconditionally.
class StepAcker {
 public:
  /// Not real-time safe (creates a writer). service_id: SERVICE_ID_* or controller_id_of(name).
  StepAcker(const Participant& participant, std::uint32_t service_id, ClockMode mode);

  /// Call every loop iteration. Says hello only while `inputs_matched` (every input topic of the
  /// service has a matched writer): the plant counts a service from its hello on, so a service that
  /// cannot yet receive its inputs must not be waited for. Real-time safe.
  void poll_hello(bool inputs_matched) noexcept;
  /// The service finished cycle `step`. Real-time safe.
  void ack(std::uint64_t step) noexcept;
  bool lockstep() const noexcept { return writer_ != nullptr; }

 private:
  std::unique_ptr<Writer<msg::StepAck>> writer_;
  msg::StepAck sample_;
  bool acked_any_ = false;
  std::uint64_t last_hello_ns_ = 0;
  std::uint64_t last_ack_ns_ = 0;
};

}  // namespace cdcr::dds
