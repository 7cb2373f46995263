// cdcr-rogue: an attacker's DDS participant, built only from idl/cdcr_msgs.idl (its own fastddsgen run,
// see CMakeLists.txt), with QoS written here by hand and no code of the project: what anyone on the
// domain can do without the secure profile (issue 14). One attack per run; tests/attack drives it.
//
// It prints one line per action on stdout ("rogue: ...") and exits 0 when its samples were written
// (matched by at least one reader), 1 when nothing matched in time, 2 for bad usage.
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <algorithm>
#include <array>
#include <stdexcept>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <thread>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>

#include "cdcr_msgs.h"
#include "cdcr_msgsPubSubTypes.h"

namespace {

namespace fdds = eprosima::fastdds::dds;
namespace msg = cdcr::msg;
using eprosima::fastrtps::types::ReturnCode_t;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

constexpr const char* kUsage = R"(usage: cdcr-rogue --domain N --attack NAME [--id CONTROLLER_ID] [--partition P] [--count N]

An attacker's participant on DDS domain N (UDP on 127.0.0.1, default discovery), built from the IDL
alone. NAME is one of:
  reference-far     cdcr/reference with cycle 1e15 and a reference 1 m away
  motor-raw-far     rig/motor_raw with cycle 1e15
  motor-raw-time    rig/motor_raw of the next cycle with plant time 1000 s
  torque-far        rig/motor_torque_cmd with cycle 2^62 and 6 N m on two motors
  cable-ahead       cdcr/cable_cmd 50 cycles ahead under --id, 300 N on one cable
  cable-nan         cdcr/cable_cmd of the next cycle under --id with a NaN tension
  estop             cdcr/active_controller with ACTIVE_ESTOP (the last decision's ids)
  run-file          cdcr/supervisor_request "run /etc/passwd"; prints the reply
--partition P: the DDS partition of the cable_cmd writer (the services read "controller-*"; a
controller writes in "controller-<its name>"). --count N repeats the samples N times, 2 ms apart
(default 5). Exit: 0 written (and, for run-file,
answered), 1 nothing matched or answered within 10 s, 2 bad usage.
)";

struct Options {
  int domain = -1;
  std::string attack;
  std::uint32_t controller_id = 0;
  std::string partition;
  int count = 5;
};

bool parse(int argc, char** argv, Options& o) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    }
    if (i + 1 >= argc) return false;
    const char* v = argv[++i];
    char* end = nullptr;
    if (a == "--domain") o.domain = static_cast<int>(std::strtol(v, &end, 10));
    else if (a == "--attack") o.attack = v;
    else if (a == "--id") o.controller_id = static_cast<std::uint32_t>(std::strtoul(v, &end, 0));
    else if (a == "--partition") o.partition = v;
    else if (a == "--count") o.count = static_cast<int>(std::strtol(v, &end, 10));
    else return false;
    if (end != nullptr && *end != '\0') return false;
  }
  return o.domain >= 0 && o.domain <= 232 && !o.attack.empty() && o.count >= 1 && o.count <= 100000;
}

/// One participant with hand-written QoS: what the services' readers accept (reliable, transient local,
/// a deadline and a liveliness lease shorter than any they request).
class Rogue {
 public:
  explicit Rogue(int domain) {
    fdds::DomainParticipantQos pqos;
    pqos.name("rogue");
    pqos.transport().use_builtin_transports = false;
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    pqos.transport().user_transports.push_back(udp);
    participant_ = fdds::DomainParticipantFactory::get_instance()->create_participant(domain, pqos);
    if (participant_ == nullptr) throw std::runtime_error("cannot create a participant");
    publisher_ = participant_->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    subscriber_ = participant_->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
  }
  ~Rogue() {
    participant_->delete_contained_entities();
    fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }

  /// `partition`: empty for the default one.
  template <class PubSubType>
  fdds::DataWriter* writer(const char* topic_name, const std::string& partition = {}) {
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::TRANSIENT_LOCAL_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
    q.deadline().period = eprosima::fastrtps::Duration_t(0, 1'000'000);
    q.liveliness().lease_duration = eprosima::fastrtps::Duration_t(0, 100'000'000);
    q.liveliness().announcement_period = eprosima::fastrtps::Duration_t(0, 50'000'000);
    q.data_sharing().off();
    fdds::Publisher* publisher = publisher_;
    if (!partition.empty()) {
      fdds::PublisherQos pq = fdds::PUBLISHER_QOS_DEFAULT;
      pq.partition().push_back(partition.c_str());
      publisher = participant_->create_publisher(pq);
    }
    return publisher->create_datawriter(topic<PubSubType>(topic_name), q);
  }
  /// Best effort (matches any writer); `latched`: reliable and transient local, to get the last
  /// value of a latched topic.
  template <class PubSubType>
  fdds::DataReader* reader(const char* topic_name, bool latched = false) {
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = latched ? fdds::RELIABLE_RELIABILITY_QOS : fdds::BEST_EFFORT_RELIABILITY_QOS;
    q.durability().kind = latched ? fdds::TRANSIENT_LOCAL_DURABILITY_QOS : fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_LAST_HISTORY_QOS;
    q.history().depth = 1;
    q.data_sharing().off();
    return subscriber_->create_datareader(topic<PubSubType>(topic_name), q);
  }

 private:
  template <class PubSubType>
  fdds::Topic* topic(const char* name) {
    fdds::TypeSupport type(new PubSubType());
    type.register_type(participant_);
    if (fdds::TopicDescription* existing = participant_->lookup_topicdescription(name))
      return static_cast<fdds::Topic*>(existing);
    return participant_->create_topic(name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }

  fdds::DomainParticipant* participant_ = nullptr;
  fdds::Publisher* publisher_ = nullptr;
  fdds::Subscriber* subscriber_ = nullptr;
};

/// True once some reader matched and no new one came for 500 ms (every reader of the topic, not only
/// the first to match: a sample written before a reader matched never reaches it), then 200 ms for
/// the other side's match of us.
bool wait_matched(fdds::DataWriter* w) {
  const auto deadline = Clock::now() + 10s;
  fdds::PublicationMatchedStatus st;
  std::int32_t count = 0;
  auto stable_since = Clock::now();
  while (Clock::now() < deadline) {
    if (w->get_publication_matched_status(st) == ReturnCode_t::RETCODE_OK && st.current_count != count) {
      count = st.current_count;
      stable_since = Clock::now();
    }
    if (count > 0 && Clock::now() - stable_since >= 500ms) {
      std::this_thread::sleep_for(200ms);
      return true;
    }
    std::this_thread::sleep_for(10ms);
  }
  return count > 0;
}

/// The newest sample of `r` within 10 s (false if none).
template <class T>
bool newest(fdds::DataReader* r, T& out) {
  const auto deadline = Clock::now() + 10s;
  bool got = false;
  while (Clock::now() < deadline) {
    fdds::SampleInfo info;
    while (r->take_next_sample(&out, &info) == ReturnCode_t::RETCODE_OK) got = got || info.valid_data;
    if (got) return true;
    std::this_thread::sleep_for(2ms);
  }
  return false;
}

/// Writes `count` samples 2 ms apart once a reader matched; `fill` sets each one just before it
/// goes (an attack that follows the loop's cycle reads it then).
template <class T, class Fill>
int write_n(fdds::DataWriter* w, T& sample, int count, const char* what, Fill fill) {
  if (w == nullptr || !wait_matched(w)) {
    std::printf("rogue: nothing matched %s\n", what);
    return 1;
  }
  for (int i = 0; i < count; ++i) {
    if (!fill(sample)) {
      std::printf("rogue: no rig/motor_raw to follow\n");
      return 1;
    }
    w->write(&sample);
    std::this_thread::sleep_for(2ms);
  }
  std::printf("rogue: wrote %d x %s\n", count, what);
  return 0;
}
template <class T>
int write_n(fdds::DataWriter* w, T& sample, int count, const char* what) {
  return write_n(w, sample, count, what, [](T&) { return true; });
}

/// The loop's newest cycle, from rig/motor_raw (0: none within 10 s).
class CycleFollower {
 public:
  explicit CycleFollower(Rogue& rogue) : reader_(rogue.reader<msg::MotorRawPubSubType>("rig/motor_raw")) {}
  std::uint64_t now() {
    msg::MotorRaw sample;
    if (newest(reader_, sample)) last_ = std::max(last_, sample.header().cycle());
    return last_;
  }

 private:
  fdds::DataReader* reader_;
  std::uint64_t last_ = 0;
};

int run(const Options& o) {
  Rogue rogue(o.domain);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (o.attack == "reference-far") {
    msg::Reference r;
    r.header().cycle(1'000'000'000'000'000ull);
    r.trajectory_id(77);
    r.segment(msg::SEGMENT_TRACK);
    r.p_WT_m({1.0, 0.0, 0.25});
    return write_n(rogue.writer<msg::ReferencePubSubType>("cdcr/reference"), r, o.count, "cdcr/reference cycle 1e15");
  }
  if (o.attack == "motor-raw-far") {
    msg::MotorRaw m;
    m.header().cycle(1'000'000'000'000'000ull);
    m.t_s(1.0);
    return write_n(rogue.writer<msg::MotorRawPubSubType>("rig/motor_raw"), m, o.count, "rig/motor_raw cycle 1e15");
  }
  CycleFollower cycles(rogue);
  if (o.attack == "motor-raw-time") {
    msg::MotorRaw m;
    m.t_s(1000.0);
    return write_n(rogue.writer<msg::MotorRawPubSubType>("rig/motor_raw"), m, o.count,
                   "rig/motor_raw of the next cycle at t = 1000 s", [&](msg::MotorRaw& s) {
                     const std::uint64_t now = cycles.now();
                     s.header().cycle(now + 1);
                     return now != 0;
                   });
  }
  if (o.attack == "torque-far") {
    msg::MotorTorqueCmd t;
    t.header().cycle(std::uint64_t{1} << 62);
    t.torque_Nm({0.0, 0.0, 6.0, 6.0});
    return write_n(rogue.writer<msg::MotorTorqueCmdPubSubType>("rig/motor_torque_cmd"), t, o.count,
                   "rig/motor_torque_cmd cycle 2^62");
  }
  if (o.attack == "cable-ahead" || o.attack == "cable-nan") {
    if (o.controller_id == 0) return std::printf("rogue: --id is needed\n"), 2;
    const bool ahead = o.attack == "cable-ahead";
    msg::CableCmd c;
    c.controller_id(o.controller_id);
    c.role(msg::ROLE_ACTIVE);
    c.update_status(msg::UPDATE_OK);
    c.tension_N(ahead ? std::array<double, 4>{300.0, 2.0, 2.0, 2.0} : std::array<double, 4>{nan, 2.0, 2.0, 2.0});
    if (o.partition.empty()) return std::printf("rogue: --partition is needed (the readers read controller-*)\n"), 2;
    return write_n(rogue.writer<msg::CableCmdPubSubType>("cdcr/cable_cmd", o.partition), c, o.count,
                   ahead ? "cdcr/cable_cmd 50 cycles ahead, 300 N" : "cdcr/cable_cmd of the next cycle, NaN",
                   [&](msg::CableCmd& s) {
                     const std::uint64_t now = cycles.now();
                     s.header().cycle(now + (ahead ? 50 : 1));
                     return now != 0;
                   });
  }
  if (o.attack == "estop") {
    // The decision as the supervisor published it (latched), with the e-stop flag.
    fdds::DataReader* r = rogue.reader<msg::ActiveControllerPubSubType>("cdcr/active_controller", true);
    msg::ActiveController a;
    if (!newest(r, a)) std::printf("rogue: no decision seen: e-stop with ids 0\n");
    a.flags(msg::ACTIVE_ESTOP);
    return write_n(rogue.writer<msg::ActiveControllerPubSubType>("cdcr/active_controller"), a, o.count,
                   "cdcr/active_controller with ACTIVE_ESTOP");
  }
  if (o.attack == "run-file") {
    fdds::DataReader* replies = rogue.reader<msg::SupervisorReplyPubSubType>("cdcr/supervisor_reply");
    msg::SupervisorRequest q;
    q.client_id(0x0bad0bad);
    q.request_id(1);
    q.command(msg::COMMAND_RUN);
    q.at_trajectory_time_s(-1.0);
    q.duration_s(-1.0);
    const char* path = "/etc/passwd";
    std::memcpy(q.argument().data(), path, std::strlen(path) + 1);
    if (write_n(rogue.writer<msg::SupervisorRequestPubSubType>("cdcr/supervisor_request"), q, 1,
                "cdcr/supervisor_request run /etc/passwd") != 0)
      return 1;
    msg::SupervisorReply reply;
    const auto deadline = Clock::now() + 10s;
    while (Clock::now() < deadline) {
      if (newest(replies, reply) && reply.client_id() == q.client_id()) {
        const std::size_t n = strnlen(reply.message().data(), reply.message().size());
        std::printf("rogue: reply result %u: %.*s\n", reply.result(), static_cast<int>(n), reply.message().data());
        return 0;
      }
    }
    std::printf("rogue: no reply\n");
    return 1;
  }
  std::fprintf(stderr, "cdcr-rogue: unknown attack '%s'\n%s", o.attack.c_str(), kUsage);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (!parse(argc, argv, o)) {
    std::fputs(kUsage, stderr);
    return 2;
  }
  try {
    const int rc = run(o);
    std::fflush(stdout);
    return rc;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cdcr-rogue: %s\n", e.what());
    return 1;
  }
}
