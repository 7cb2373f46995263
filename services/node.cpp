#include "services/node.hpp"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <pthread.h>
#include <sched.h>
#include <filesystem>
#include <iterator>
#include <stdexcept>
#include <string_view>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "services/wait_loop.hpp"

namespace cdcr::dds {

std::string_view to_string(ClockMode mode) noexcept {
  return mode == ClockMode::kLockstep ? "lockstep" : "wall";
}

ClockMode parse_clock_mode(std::string_view text) {
  if (text == "wall") return ClockMode::kWall;
  if (text == "lockstep") return ClockMode::kLockstep;
  throw std::invalid_argument("clock mode '" + std::string(text) + "' is neither 'wall' nor 'lockstep'");
}

namespace {
const char* env_or_null(const char* name) {
  const char* value = std::getenv(name);
  return value != nullptr && *value != '\0' ? value : nullptr;
}
}  // namespace

namespace {
/// An hour: beyond it a watchdog catches nothing a person would not have.
constexpr double kMaxWatchdogS = 3600.0;
}  // namespace

NodeOptions NodeOptions::from_environment() {
  NodeOptions options;
  if (const char* domain = env_or_null("CDCR_DOMAIN")) {
    char* end = nullptr;
    const unsigned long value = std::strtoul(domain, &end, 10);
    if (*end != '\0' || value > kMaxDomainId)
      throw std::invalid_argument(std::string("CDCR_DOMAIN = '") + domain + "' is not a domain id in 0.." +
                                  std::to_string(kMaxDomainId));
    options.domain_id = static_cast<std::uint32_t>(value);
  }
  if (const char* clock = env_or_null("CDCR_CLOCK")) {
    try {
      options.clock = parse_clock_mode(clock);
    } catch (const std::invalid_argument& e) {
      throw std::invalid_argument(std::string("CDCR_CLOCK: ") + e.what());
    }
  }
  if (const char* profile = env_or_null("CDCR_QOS_PROFILE")) options.participant_profile = profile;
  if (const char* file = env_or_null(kProfilesFileEnv)) options.qos_file = file;
  else options.qos_file = default_qos_file();
  if (const char* file = env_or_null("CDCR_QOS_HOST_FILE")) options.host_qos_file = file;
  if (const char* dir = env_or_null("CDCR_SECURITY_DIR")) options.security_dir = dir;
  if (const char* group = env_or_null("CDCR_DATA_MULTICAST")) options.data_multicast = group;
  if (const char* identity = env_or_null("CDCR_IDENTITY")) options.identity = identity;
  if (const char* priority = env_or_null("CDCR_RT_PRIORITY")) {
    char* end = nullptr;
    const long value = std::strtol(priority, &end, 10);
    if (*end != '\0' || value < 0 || value > 99)
      throw std::invalid_argument(std::string("CDCR_RT_PRIORITY = '") + priority + "' is not a priority in 0..99");
    options.rt_priority = static_cast<int>(value);
  }
  if (const char* watchdog = env_or_null("CDCR_WATCHDOG_S")) {
    char* end = nullptr;
    const double value = std::strtod(watchdog, &end);
    if (*end != '\0' || !(value >= 0.0 && value <= kMaxWatchdogS))
      throw std::invalid_argument(std::string("CDCR_WATCHDOG_S = '") + watchdog + "' is not a number of seconds in 0.." +
                                  std::to_string(static_cast<int>(kMaxWatchdogS)));
    options.watchdog_s = value;
  }
  if (const char* ros2 = env_or_null("CDCR_ROS2_NAMES")) {
    const std::string_view v(ros2);
    if (v != "0" && v != "1")
      throw std::invalid_argument(std::string("CDCR_ROS2_NAMES = '") + ros2 + "' is not 0 or 1");
    options.ros2_names = v == "1";
  }
  if (const char* level = env_or_null("CDCR_LOG_LEVEL")) {
    if (std::find(kLogLevels.begin(), kLogLevels.end(), std::string_view(level)) == kLogLevels.end())
      throw std::invalid_argument(std::string("CDCR_LOG_LEVEL = '") + level + "' is not one of " + log_level_list());
    options.log_level = level;
  }
  return options;
}

std::string default_qos_file() {
#ifdef CDCR_SOURCE_QOS_FILE
  if (std::filesystem::exists(CDCR_SOURCE_QOS_FILE)) return CDCR_SOURCE_QOS_FILE;
#endif
#ifdef CDCR_INSTALLED_QOS_FILE
  return CDCR_INSTALLED_QOS_FILE;
#else
  return {};
#endif
}

void add_node_options(CLI::App& app, NodeOptions& options, ConfigFile config) {
  if (config == ConfigFile::kRead)
    app.add_option("--config", options.config_file, "YAML configuration file (default: built-in defaults)")
        ->check(CLI::ExistingFile);
  app.add_option("--domain", options.domain_id, "DDS domain id (env CDCR_DOMAIN)")
      ->capture_default_str()
      ->check(CLI::Range(0u, kMaxDomainId));
  app.add_option("--qos", options.qos_file, "Fast DDS XML profile file (env FASTRTPS_DEFAULT_PROFILES_FILE)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  app.add_option("--qos-host", options.host_qos_file,
                 "a host's own profile file, loaded after --qos (deploy/hosts/*.xml) (env CDCR_QOS_HOST_FILE)")
      ->capture_default_str()
      ->check(CLI::ExistingFile);
  app.add_option("--qos-profile", options.participant_profile,
                 "participant profile: cdcr_local_udp (UDP loopback), cdcr_local (SHM + UDP), or one of the "
                 "--qos-host file (env CDCR_QOS_PROFILE)")
      ->capture_default_str();
  app.add_option("--security", options.security_dir,
                 "DDS Security on, with the CA, governance and identities in this directory "
                 "(deploy/security/make_pki.sh) (env CDCR_SECURITY_DIR)")
      ->capture_default_str()
      ->check(CLI::ExistingDirectory);
  app.add_option("--identity", options.identity,
                 "the identity (a subdirectory of --security) this process runs as (env CDCR_IDENTITY)")
      ->capture_default_str();
  app.add_option("--rt-priority", options.rt_priority,
                 "SCHED_FIFO priority 1-99 for this process and its DDS threads (root, CAP_SYS_NICE or "
                 "LimitRTPRIO); 0: normal scheduling (env CDCR_RT_PRIORITY)")
      ->capture_default_str()
      ->check(CLI::Range(0, 99));
  app.add_option("--watchdog-s", options.watchdog_s,
                 "end the service with exit code 6 when its loop has not come back to wait for its inputs for this "
                 "long (hung), for its launcher to restart; 0: off (env CDCR_WATCHDOG_S)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, kMaxWatchdogS));
  app.add_flag("--ros2-names", options.ros2_names,
               "topics and types as ROS 2 names them (rt/cdcr/tip_state, cdcr_msgs::msg::dds_::TipState_), for "
               "ros2 topic and other ROS 2 tools; every process of a system must agree (env CDCR_ROS2_NAMES=1)");
  app.add_option_function<std::string>(
         "--clock", [&options](const std::string& text) { options.clock = parse_clock_mode(text); },
         "wall (real time) or lockstep (the plant waits for every service each step) (env CDCR_CLOCK)")
      ->default_str(std::string(to_string(options.clock)))
      ->check(CLI::IsMember({"wall", "lockstep"}));
  app.add_option("--log-level", options.log_level, log_level_list() + " (env CDCR_LOG_LEVEL)")
      ->capture_default_str()
      ->check(CLI::IsMember(std::vector<std::string>(kLogLevels.begin(), kLogLevels.end())));
}

std::string log_level_list() {
  std::string list;
  for (const std::string_view l : kLogLevels) {
    if (!list.empty()) list += ", ";
    list += l;
  }
  return list;
}

void setup_logging(std::string_view service_name, const std::string& level) {
  const spdlog::level::level_enum parsed = spdlog::level::from_str(level);
  if (parsed == spdlog::level::off && level != "off")
    throw std::invalid_argument("log level '" + level + "' is not one of " + log_level_list());
  auto logger = spdlog::stderr_color_mt(std::string(service_name));
  logger->set_pattern("[%H:%M:%S.%e] [%n] [%^%l%$] %v");
  logger->set_level(parsed);
  logger->flush_on(spdlog::level::info);
  spdlog::set_default_logger(logger);
}

Participant make_participant(const NodeOptions& options) {
  if (options.rt_priority > 0) {
    sched_param param{};
    param.sched_priority = options.rt_priority;
    if (const int error = pthread_setschedparam(pthread_self(), SCHED_FIFO, &param); error != 0) {
      throw std::runtime_error("--rt-priority " + std::to_string(options.rt_priority) +
                               ": SCHED_FIFO refused (" + std::strerror(error) +
                               "; needs root, CAP_SYS_NICE or the unit's LimitRTPRIO)");
    }
    spdlog::info("SCHED_FIFO priority {} for this process's DDS threads", options.rt_priority);
  }
  ParticipantConfig config{options.participant_profile, options.qos_file, options.host_qos_file,
                           SecurityFiles{options.security_dir, options.identity}, {}};
  // Wall clock: the control path's readers are best effort (a newer sample supersedes a lost one, and
  // the writers' heartbeats and the readers' acknowledgements cost a loaded host more than the rare
  // loss on loopback: docs/performance.md). Lockstep keeps them reliable: it waits for every
  // cycle's samples. Writers stay reliable either way, so each reader's request decides.
  if (options.clock == ClockMode::kWall)
    config.reader_profile_overrides = {{std::string(qos::kControlReader), std::string(qos::kControlReaderWall)},
                                       {std::string(qos::kCableCmdReader), std::string(qos::kCableCmdReaderWall)},
                                       {std::string(qos::kRecordReader), std::string(qos::kRecordReaderWall)}};
  // ... and its one-writer control readers take the newest sample of their writer (a cycle superseded
  // is only late), from a history of 4 so that a forged sample cannot push the real one out.
  if (options.clock == ClockMode::kWall) config.newest_only_reader_profiles = {std::string(qos::kControlReaderWall)};
  // And, on loopback, one multicast send per sample for all the host's readers instead of one unicast
  // send per reader (measured: docs/performance.md). Not with security (per-reader protection) nor
  // on the LAN profiles.
  if (options.clock == ClockMode::kWall && options.participant_profile == qos::kParticipantLocalUdp &&
      options.security_dir.empty() && options.data_multicast != "off")
    config.data_multicast_group = options.data_multicast;
  config.ros2_names = options.ros2_names;
  return Participant(options.domain_id, config);
}

int service_main(CLI::App& app, int argc, char** argv, std::string_view executable,
                 const std::function<int(const NodeOptions&)>& body, ConfigFile config) {
  NodeOptions options;
  try {
    options = NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: %s\n", std::string(executable).c_str(), e.what());
    return exit_code::kUsage;
  }
  add_node_options(app, options, config);
  return run_cli_main(app, argc, argv, executable, [&] {
    WaitLoop::set_process_watchdog(std::chrono::nanoseconds(static_cast<std::int64_t>(options.watchdog_s * 1e9)),
                                   exit_code::kHung);
    return body(options);
  });
}

std::uint32_t controller_id_of(std::string_view name) noexcept {
  return fnv1a_32(name) | 0x80000000u;
}

StepAcker::StepAcker(const Participant& participant, std::uint32_t service_id, ClockMode mode) {
  if (mode != ClockMode::kLockstep) return;
  writer_ = std::make_unique<Writer<msg::StepAck>>(participant, topics::kStepAck);
  sample_.service_id(service_id);
}

void StepAcker::poll_hello(bool inputs_matched) noexcept {
  if (!writer_ || !inputs_matched) return;
  constexpr std::uint64_t kHelloPeriodNs = 200'000'000;
  // No step for this long: the plant is gone or a new one waits for hellos (it counts a service from
  // its hello, and the old hello went to the old plant). A running plant steps every few ms, and one
  // stalled this long on a silent member drops it anyway; a hello from a member just rejoins it.
  constexpr std::uint64_t kRehelloAfterNs = 1'000'000'000;
  const std::uint64_t now = monotonic_ns();
  if (acked_any_) {
    if (now - last_ack_ns_ < kRehelloAfterNs) return;
    acked_any_ = false;
    spdlog::warn("no lockstep step for {} s: saying hello again (a restarted plant waits for it)",
                 kRehelloAfterNs / 1'000'000'000);
  }
  if (last_hello_ns_ != 0 && now - last_hello_ns_ < kHelloPeriodNs) return;
  last_hello_ns_ = now;
  sample_.step(0);
  sample_.header().cycle(0);
  writer_->write_stamped(sample_);
}

void StepAcker::ack(std::uint64_t step) noexcept {
  if (!writer_) return;
  acked_any_ = true;
  last_ack_ns_ = monotonic_ns();
  sample_.step(step);
  sample_.header().cycle(step);
  writer_->write_stamped(sample_);
}

}  // namespace cdcr::dds
