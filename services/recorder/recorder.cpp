#include "services/recorder/recorder.hpp"

#include <chrono>
#include <fstream>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "services/recorder/recording.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::recording {
namespace {

/// How often the recorder takes what arrived: 100 batches a second instead of a wake-up per sample.
constexpr std::chrono::milliseconds kBatchPeriod{10};

/// One recorded topic: its reader and its "#columns" line, written before its first sample.
template <class T>
struct Channel {
  Channel(const dds::Participant& participant, const dds::TopicSpec<T>& topic, std::string_view profile)
      : reader(participant, topic.name, profile), name(topic.name) {}
  dds::Reader<T> reader;
  std::string name;
  bool header_written = false;
  std::map<std::uint64_t, std::uint64_t> last_seq;   // per writer instance (key), 0 for unkeyed
};

template <class T>
std::uint64_t instance_key(const T& s) {
  if constexpr (requires { s.controller_id(); }) return s.controller_id();
  else return 0;
}

}  // namespace

struct Recorder::Impl {
  explicit Impl(const dds::Participant& p)
      : channels(Channel<msg::GroundTruth>(p, dds::topics::kGroundTruth, dds::qos::kRecordReader),
                 Channel<msg::MotorTorqueCmd>(p, dds::topics::kMotorTorqueCmd, dds::qos::kRecordReader),
                 Channel<msg::TipState>(p, dds::topics::kTipState, dds::qos::kRecordReader),
                 Channel<msg::MotorState>(p, dds::topics::kMotorState, dds::qos::kRecordReader),
                 Channel<msg::Reference>(p, dds::topics::kReference, dds::qos::kRecordReader),
                 Channel<msg::CableCmd>(p, dds::topics::kCableCmd, dds::qos::kRecordReader),
                 Channel<msg::ControllerStatus>(p, dds::topics::kControllerStatus, dds::qos::kRecordReader),
                 // Latched topics with their own (transient local) profile: a recorder started late
                 // still learns the current decision and state.
                 Channel<msg::ActiveController>(p, dds::topics::kActiveController, dds::qos::kLatchedReader),
                 Channel<msg::SystemStatus>(p, dds::topics::kSystemStatus, dds::qos::kLatchedReader)) {}

  template <class T>
  void drain(Channel<T>& channel) {
    T sample;
    while (channel.reader.take(sample) == dds::Result::kOk) {
      if (!channel.header_written) {
        line = "#columns " + channel.name;
        for (const auto& c : columns(sample)) line += "," + c;
        line += '\n';
        out << line;
        channel.header_written = true;
      }
      line = channel.name;
      line += ',';
      append_row(line, sample);
      line += '\n';
      out << line;
      const std::uint64_t seq = sample.header().seq();
      auto [it, inserted] = channel.last_seq.try_emplace(instance_key(sample), seq);
      if (!inserted) {
        if (seq > it->second + 1) counters.sequence_gaps += seq - it->second - 1;
        it->second = seq;
      }
      ++counters.samples;
      ++counters.samples_per_topic[channel.name];
    }
  }

  std::tuple<Channel<msg::GroundTruth>, Channel<msg::MotorTorqueCmd>, Channel<msg::TipState>,
             Channel<msg::MotorState>, Channel<msg::Reference>, Channel<msg::CableCmd>,
             Channel<msg::ControllerStatus>, Channel<msg::ActiveController>, Channel<msg::SystemStatus>>
      channels;
  dds::WaitLoop loop;
  std::ofstream out;
  std::string line;
  RecorderCounters counters;
};

Recorder::Recorder(const dds::Participant& participant, const std::filesystem::path& out)
    : impl_(std::make_unique<Impl>(participant)) {
  impl_->out.open(out, std::ios::out | std::ios::trunc);
  if (!impl_->out) throw std::invalid_argument(fmt::format("recorder: cannot write the recording '{}'", out.string()));
  impl_->out << "# cdcr recording v1\n";
  // The readers are not attached: the loop wakes every kBatchPeriod (or on a stop) and takes what
  // arrived, instead of waking for each of the ~10 samples of every 1 ms cycle (docs/performance.md,
  // "Fewer wake-ups"). The readers' 4000-sample histories hold 4 s of a 1 kHz topic.
}

Recorder::~Recorder() = default;

dds::WaitLoop& Recorder::loop() noexcept { return impl_->loop; }
const RecorderCounters& Recorder::counters() const noexcept { return impl_->counters; }

void Recorder::run(double duration_s) {
  using clock = std::chrono::steady_clock;
  const auto start = clock::now();
  auto last_log = start;
  impl_->loop.run(kBatchPeriod, [&](dds::Wake) {
    std::apply([this](auto&... channel) { (impl_->drain(channel), ...); }, impl_->channels);
    const auto now = clock::now();
    if (now - last_log > std::chrono::seconds(5)) {
      last_log = now;
      spdlog::info("recorded {} samples ({} sequence gaps)", impl_->counters.samples, impl_->counters.sequence_gaps);
    }
    return duration_s <= 0 || std::chrono::duration<double>(now - start).count() < duration_s;
  });
  // What arrived while stopping is still written.
  std::apply([this](auto&... channel) { (impl_->drain(channel), ...); }, impl_->channels);
  std::string per_topic;
  for (const auto& [topic, n] : impl_->counters.samples_per_topic) per_topic += fmt::format(" {}={}", topic, n);
  impl_->out << fmt::format("# end samples={} sequence_gaps={}{}\n", impl_->counters.samples,
                            impl_->counters.sequence_gaps, per_topic);
  impl_->out.flush();
  if (!impl_->out) throw std::runtime_error("recorder: writing the recording failed (disk full?)");
  if (impl_->counters.sequence_gaps > 0)
    spdlog::warn("{} samples were lost on the way (sequence gaps)", impl_->counters.sequence_gaps);
  spdlog::info("recording closed: {} samples", impl_->counters.samples);
}

}  // namespace cdcr::recording
