#include "supervisor/service/client.hpp"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <random>
#include <stdexcept>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "services/node.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"
#include "supervisor/service/supervisor_core.hpp"

namespace cdcr::supervisor {
namespace {

constexpr std::uint64_t kNsPerS = 1'000'000'000ull;
constexpr std::uint64_t kResendNs = 500'000'000ull;
constexpr auto kPollTimeout = std::chrono::milliseconds(10);

std::uint64_t to_ns(double s) noexcept { return s <= 0 ? 0 : static_cast<std::uint64_t>(s * 1e9); }

std::string no_answer(const dds::Participant& participant, double timeout_s) {
  return fmt::format("no supervisor answered on domain {} within {:g} s", participant.domain_id(), timeout_s);
}

std::string service_name(std::uint32_t id, const std::map<std::uint32_t, std::string>& names) {
  switch (id) {
    case msg::SERVICE_ID_PLANT: return "plant";
    case msg::SERVICE_ID_MOTOR_BRIDGE: return "motor_bridge";
    case msg::SERVICE_ID_IMU_ESTIMATOR: return "imu_estimator";
    case msg::SERVICE_ID_SUPERVISOR: return "supervisor";
    case msg::SERVICE_ID_RECORDER: return "recorder";
    default: break;
  }
  if (id == 0) return "none";
  if (auto it = names.find(id); it != names.end()) return it->second;
  return fmt::format("0x{:08x}", id);
}

double seen_ago_s(std::uint64_t last_seen_ns) noexcept {
  if (last_seen_ns == 0) return -1.0;
  const std::uint64_t now = monotonic_ns();
  return now > last_seen_ns ? static_cast<double>(now - last_seen_ns) / 1e9 : 0.0;
}

}  // namespace

std::uint32_t make_client_id() noexcept {
  std::random_device device;
  const std::uint32_t r = static_cast<std::uint32_t>(device()) ^ (static_cast<std::uint32_t>(::getpid()) << 16) ^
                          static_cast<std::uint32_t>(monotonic_ns());
  return r == 0 ? 1u : r;
}

ClientReply send_request(const dds::Participant& participant, std::uint32_t command, std::string_view argument,
                         double time_s, const ClientOptions& options, std::uint64_t at_cycle) {
  static std::atomic<std::uint64_t> next_request_id{0};
  static const std::uint32_t client_id = make_client_id();
  msg::SupervisorRequest request;
  if (argument.size() >= request.argument().size())
    throw std::invalid_argument(fmt::format("argument '{}' is {} characters long: at most {}", argument,
                                            argument.size(), request.argument().size() - 1));
  const std::uint64_t start = monotonic_ns();
  dds::Writer<msg::SupervisorRequest> writer(participant, dds::topics::kSupervisorRequest);
  dds::Reader<msg::SupervisorReply> reader(participant, dds::topics::kSupervisorReply);
  dds::WaitLoop loop;
  loop.attach(reader);

  request.client_id(client_id);
  request.command(command);
  request.request_id(++next_request_id);
  request.at_trajectory_time_s(command == msg::COMMAND_SWITCH ? time_s : -1.0);
  request.duration_s(command == msg::COMMAND_RUN ? time_s : -1.0);
  request.at_cycle(command == msg::COMMAND_RUN ? at_cycle : 0);
  dds::copy_to_field(request.argument(), argument);

  std::uint64_t deadline = start + to_ns(options.timeout_s);
  bool matched = false;
  std::uint64_t sent_ns = 0;
  std::uint64_t unmatched_since = 0;
  msg::SupervisorReply reply;
  for (;;) {
    const std::uint64_t now = monotonic_ns();
    // A supervisor is a reader of requests and the only writer of replies.
    const bool supervisor = writer.matched_readers() > 0 && reader.matched_writers() > 0;
    if (supervisor && !matched) {
      matched = true;
      if (command == msg::COMMAND_SWITCH) deadline += to_ns(options.switch_wait_s);
    }
    if (supervisor && (sent_ns == 0 || now - sent_ns >= kResendNs)) {
      writer.write_stamped(request);
      sent_ns = now;
    }
    while (reader.take(reply) == dds::Result::kOk) {
      if (reply.client_id() != client_id || reply.request_id() != request.request_id()) continue;
      ClientReply out;
      out.result = reply.result();
      out.message = std::string(dds::field_view(reply.message()));
      out.exit_code = reply.result() == msg::RESULT_OK ? cdcr::exit_code::kOk : cdcr::exit_code::kRejected;
      out.stamp_ns = reply.header().stamp_ns();
      return out;
    }
    // A supervisor that is gone: no reply writer for --timeout-s. Not at the first unmatch: on a
    // loaded machine a match can drop and come back (a late participant announcement) while the
    // supervisor is fine, and a client waiting for a switch to take effect waits long.
    if (matched && sent_ns != 0 && reader.matched_writers() == 0) {
      if (unmatched_since == 0) unmatched_since = now;
      if (now - unmatched_since >= to_ns(options.timeout_s))
        return {cdcr::exit_code::kNoAnswer, msg::RESULT_FAILED,
                fmt::format("the supervisor on domain {} went away before answering (no reply writer for {:g} s)",
                            participant.domain_id(), options.timeout_s)};
    } else {
      unmatched_since = 0;
    }
    if (now >= deadline) {
      const double waited_s = static_cast<double>(deadline - start) / kNsPerS;
      return {cdcr::exit_code::kNoAnswer, msg::RESULT_FAILED,
              matched ? fmt::format("the supervisor on domain {} did not answer within {:g} s", participant.domain_id(),
                                    waited_s)
                      : no_answer(participant, options.timeout_s)};
    }
    loop.wait(kPollTimeout);
  }
}

bool service_alive(const msg::SystemStatus& s, std::uint32_t service_id) noexcept {
  for (std::uint32_t i = 0; i < s.service_count() && i < msg::MAX_SERVICES; ++i) {
    const msg::ServiceHealth& h = s.services()[i];
    if (h.service_id() == service_id) return h.health() == msg::HEALTH_OK || h.health() == msg::HEALTH_DEGRADED ||
                                          h.health() == msg::HEALTH_SATURATED;
  }
  return false;
}

bool condition_holds(const WaitCondition& c, const msg::SystemStatus& s) noexcept {
  if (c.state && s.state() != *c.state) return false;
  if (c.segment && s.segment() != *c.segment) return false;
  if (c.ready) {
    if (s.state() == msg::SYSTEM_FAULT || s.state() == msg::SYSTEM_ESTOP || s.active_controller_id() == 0) return false;
    if (!service_alive(s, msg::SERVICE_ID_MOTOR_BRIDGE) || !service_alive(s, msg::SERVICE_ID_IMU_ESTIMATOR)) return false;
  }
  if (c.trajectory_time_s) {
    const bool on_trajectory = s.segment() == msg::SEGMENT_TRACK || s.segment() == msg::SEGMENT_HOLD;
    if (!on_trajectory || s.trajectory_id() == 0 || !(s.trajectory_time_s() >= *c.trajectory_time_s)) return false;
  }
  return true;
}

bool condition_unreachable(const WaitCondition& c, const msg::SystemStatus& s) noexcept {
  if (s.state() != msg::SYSTEM_FAULT && s.state() != msg::SYSTEM_ESTOP) return false;
  if (condition_holds(c, s)) return false;
  // What needs a run cannot come: only `reset` leaves fault and e-stop, to idle with no segment. Idle,
  // fault (a drive fault in e-stop), e-stop (requested in fault), segment none and ready still may.
  const bool needs_run = (c.state && (*c.state == msg::SYSTEM_RUNNING || *c.state == msg::SYSTEM_HOLD)) ||
                         (c.segment && *c.segment != msg::SEGMENT_NONE) || c.trajectory_time_s.has_value();
  return needs_run;
}

WaitResult wait_for_status(const dds::Participant& participant, const WaitCondition& condition, double timeout_s) {
  const std::uint64_t deadline = monotonic_ns() + to_ns(timeout_s);
  dds::Reader<msg::SystemStatus> reader(participant, dds::topics::kSystemStatus);
  dds::WaitLoop loop;
  loop.attach(reader);
  WaitResult out;
  msg::SystemStatus sample;
  for (;;) {
    while (reader.take(sample) == dds::Result::kOk) {
      out.status = sample;
      if (condition_holds(condition, sample)) {
        out.exit_code = cdcr::exit_code::kOk;
        out.message = fmt::format("state {}, segment {}, trajectory time {:.3f} s, cycle {}",
                                  SupervisorCore::state_name(sample.state()),
                                  SupervisorCore::segment_name(sample.segment()), sample.trajectory_time_s(),
                                  sample.cycle());
        return out;
      }
    }
    // On the newest sample only: an older one in fault may have been reset since.
    if (out.status && condition_unreachable(condition, *out.status)) {
      out.exit_code = cdcr::exit_code::kUnreachable;
      out.message = fmt::format("cannot come: the system is in {} (only `reset` leaves it, to idle); last event: {}",
                                SupervisorCore::state_name(out.status->state()), dds::field_view(out.status->last_event()));
      return out;
    }
    if (monotonic_ns() >= deadline) {
      out.exit_code = cdcr::exit_code::kNoAnswer;
      if (!out.status) out.message = no_answer(participant, timeout_s);
      else
        out.message = fmt::format("condition not met within {:g} s: state {}, segment {}, trajectory time {:.3f} s",
                                  timeout_s, SupervisorCore::state_name(out.status->state()),
                                  SupervisorCore::segment_name(out.status->segment()),
                                  out.status->trajectory_time_s());
      return out;
    }
    loop.wait(kPollTimeout);
  }
}

StatusReport query_status(const dds::Participant& participant, const ClientOptions& options) {
  // The reader first: its discovery runs while the request is on its way. Only the supervisor's
  // topics: the controller names come in the status itself (a short-lived reader of a controller's
  // writer is the trigger of a Fast DDS 2.9.1 deadlock, issue 14).
  dds::Reader<msg::SystemStatus> status_reader(participant, dds::topics::kSystemStatus);
  StatusReport report;
  report.reply = send_request(participant, msg::COMMAND_STATUS, "", -1.0, options);
  if (report.reply.exit_code != cdcr::exit_code::kOk) return report;

  // The supervisor publishes a status right after answering: prefer that one to the latched sample
  // from before the request. Best effort within one second.
  const std::uint64_t deadline = monotonic_ns() + kNsPerS;
  dds::WaitLoop loop;
  loop.attach(status_reader);
  msg::SystemStatus status;
  for (;;) {
    if (status_reader.take_latest(status) == dds::Result::kOk) report.status = status;
    if (report.status.has_value() && report.status->header().stamp_ns() >= report.reply.stamp_ns) break;
    if (monotonic_ns() >= deadline) break;
    loop.wait(kPollTimeout);
  }
  if (!report.status) return report;
  for (std::uint32_t i = 0; i < report.status->service_count() && i < msg::MAX_SERVICES; ++i) {
    const msg::ServiceHealth& h = report.status->services()[i];
    std::array<char, 32> name = h.name();
    name.back() = '\0';
    if (name[0] != '\0') report.names[h.service_id()] = std::string(dds::field_view(name));
  }
  return report;
}

std::string format_status_text(const StatusReport& report) {
  std::string out = report.reply.message + "\n";
  if (!report.status) return out + "(no cdcr/system_status received)\n";
  const msg::SystemStatus& s = *report.status;
  out += fmt::format("state:      {}\nsegment:    {}\ntrajectory: {} at {:.3f} s\ncycle:      {}\n",
                     SupervisorCore::state_name(s.state()), SupervisorCore::segment_name(s.segment()),
                     s.trajectory_id(), s.trajectory_time_s(), s.cycle());
  out += fmt::format("active:     {}\nstandby:    {}\n", service_name(s.active_controller_id(), report.names),
                     service_name(s.standby_controller_id(), report.names));
  out += fmt::format(
      "counters:   faults {}, estops {}, switches {}, fallbacks {}, requests {} (refused {}), bridge commands "
      "rejected {}, controller inputs rejected {}\n",
      s.faults_total(), s.estops_total(), s.switches_total(), s.fallbacks_total(), s.requests_total(),
      s.rejected_requests_total(), s.bridge_commands_rejected_total(), s.controller_inputs_rejected_total());
  out += fmt::format("last event: {}\n", dds::field_view(s.last_event()));
  out += fmt::format("{:<20} {:<9} {:>15} {:>17} {:>12}\n", "service", "health", "deadline misses",
                     "liveliness losses", "last seen");
  for (std::uint32_t i = 0; i < s.service_count() && i < msg::MAX_SERVICES; ++i) {
    const msg::ServiceHealth& h = s.services()[i];
    const double ago = seen_ago_s(h.last_seen_ns());
    out += fmt::format("{:<20} {:<9} {:>15} {:>17} {:>12}\n", service_name(h.service_id(), report.names),
                       SupervisorCore::health_name(h.health()), h.deadline_misses_total(),
                       h.liveliness_losses_total(), ago < 0 ? std::string("never") : fmt::format("{:.2f} s ago", ago));
  }
  return out;
}

std::string format_status_json(const StatusReport& report) {
  nlohmann::json j;
  j["message"] = report.reply.message;
  if (report.status) {
    const msg::SystemStatus& s = *report.status;
    j["state"] = SupervisorCore::state_name(s.state());
    j["segment"] = SupervisorCore::segment_name(s.segment());
    j["trajectory_id"] = s.trajectory_id();
    j["trajectory_time_s"] = s.trajectory_time_s();
    j["cycle"] = s.cycle();
    j["active"] = {{"id", s.active_controller_id()}, {"name", service_name(s.active_controller_id(), report.names)}};
    j["standby"] = {{"id", s.standby_controller_id()}, {"name", service_name(s.standby_controller_id(), report.names)}};
    j["counters"] = {{"faults_total", s.faults_total()},
                     {"estops_total", s.estops_total()},
                     {"switches_total", s.switches_total()},
                     {"fallbacks_total", s.fallbacks_total()},
                     {"requests_total", s.requests_total()},
                     {"rejected_requests_total", s.rejected_requests_total()},
                     {"bridge_commands_rejected_total", s.bridge_commands_rejected_total()},
                     {"controller_inputs_rejected_total", s.controller_inputs_rejected_total()}};
    j["last_event"] = std::string(dds::field_view(s.last_event()));
    nlohmann::json services = nlohmann::json::array();
    for (std::uint32_t i = 0; i < s.service_count() && i < msg::MAX_SERVICES; ++i) {
      const msg::ServiceHealth& h = s.services()[i];
      const double ago = seen_ago_s(h.last_seen_ns());
      services.push_back({{"id", h.service_id()},
                          {"name", service_name(h.service_id(), report.names)},
                          {"health", SupervisorCore::health_name(h.health())},
                          {"deadline_misses_total", h.deadline_misses_total()},
                          {"liveliness_losses_total", h.liveliness_losses_total()},
                          {"last_seen_ago_s", ago < 0 ? nlohmann::json(nullptr) : nlohmann::json(ago)}});
    }
    j["services"] = services;
  } else {
    j["state"] = nullptr;
  }
  return j.dump(2);
}

std::optional<std::uint32_t> parse_state(std::string_view text) noexcept {
  if (text == "idle") return msg::SYSTEM_IDLE;
  if (text == "running") return msg::SYSTEM_RUNNING;
  if (text == "hold") return msg::SYSTEM_HOLD;
  if (text == "fault") return msg::SYSTEM_FAULT;
  if (text == "estop") return msg::SYSTEM_ESTOP;
  return std::nullopt;
}

std::optional<std::uint32_t> parse_segment(std::string_view text) noexcept {
  if (text == "none") return msg::SEGMENT_NONE;
  if (text == "approach") return msg::SEGMENT_APPROACH;
  if (text == "track") return msg::SEGMENT_TRACK;
  if (text == "hold") return msg::SEGMENT_HOLD;
  return std::nullopt;
}

}  // namespace cdcr::supervisor
