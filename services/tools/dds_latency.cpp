// One-hop latency of a control-path sample (cdcr::msg::TipState, control_* profiles) between two
// processes of one host: the publisher stamps SampleHeader.stamp_ns with CLOCK_MONOTONIC, the
// subscriber subtracts it from its own CLOCK_MONOTONIC on reception (same host, same clock).
//   cdcr-dds-latency --role sub --samples 5000 &
//   cdcr-dds-latency --role pub --samples 5000
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "services/node.hpp"
#include "services/stop_signals.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"

namespace {

using namespace std::chrono_literals;
using namespace cdcr;

constexpr std::uint64_t kWarmupSamples = 200;   // first samples pay for page faults and cache misses

struct Options {
  std::string role;
  std::size_t samples = 5000;
  double rate_hz = 1000.0;
  dds::NodeOptions node;   // domain, QoS and host files, participant profile, security
  std::string topic = std::string(dds::topics::kTipState.name);
  std::string writer_profile = std::string(dds::qos::kControlWriter);
  std::string reader_profile = std::string(dds::qos::kControlReader);
};

int publish(const Options& o) {
  const dds::Participant participant = dds::make_participant(o.node);
  dds::Writer<msg::TipState> writer(participant, o.topic, o.writer_profile);
  const auto give_up = std::chrono::steady_clock::now() + 20s;
  while (writer.matched_readers() == 0) {
    if (std::chrono::steady_clock::now() > give_up) {
      std::fprintf(stderr, "pub: no subscriber matched within 20 s\n");
      return 1;
    }
    std::this_thread::sleep_for(10ms);
  }
  std::this_thread::sleep_for(500ms);   // let discovery settle (both directions, SHM locators)
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / o.rate_hz));
  msg::TipState sample;
  auto next = std::chrono::steady_clock::now();
  std::size_t failed = 0;
  for (std::size_t k = 0; k < o.samples + kWarmupSamples; ++k) {
    if (writer.write_stamped(sample) != dds::Result::kOk) ++failed;
    next += period;
    std::this_thread::sleep_until(next);
  }
  std::printf("pub: wrote %zu samples at %.0f Hz (%zu failed)\n", o.samples + kWarmupSamples, o.rate_hz,
              failed);
  std::this_thread::sleep_for(200ms);   // the last samples leave before the participant goes
  return failed == 0 ? 0 : 1;
}

double percentile(const std::vector<double>& sorted, double q) {
  const auto i = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(i, sorted.size() - 1)];
}

int subscribe(const Options& o) {
  const dds::Participant participant = dds::make_participant(o.node);
  dds::Reader<msg::TipState> reader(participant, o.topic, o.reader_profile);
  dds::WaitLoop loop;
  loop.attach(reader);
  dds::StopOnSignals stopper(loop);
  std::vector<double> latency_us;
  latency_us.reserve(o.samples);
  std::uint64_t last_seq = 0;
  std::uint64_t gaps = 0;
  msg::TipState sample;
  const auto give_up = std::chrono::steady_clock::now() + 60s;
  bool seen_writer = false;
  loop.run(100ms, [&](dds::Wake) {
    while (reader.take(sample) == dds::Result::kOk) {
      const std::uint64_t now = dds::monotonic_ns();
      const std::uint64_t seq = sample.header().seq();
      if (last_seq != 0 && seq > last_seq + 1) gaps += seq - last_seq - 1;
      last_seq = seq;
      if (seq > kWarmupSamples && latency_us.size() < o.samples) {
        latency_us.push_back(static_cast<double>(now - sample.header().stamp_ns()) * 1e-3);
      }
    }
    // Done: enough samples, the publisher left (it was seen and is unmatched), or nobody came.
    if (reader.matched_writers() > 0) seen_writer = true;
    const bool writer_left = seen_writer && reader.matched_writers() == 0;
    return latency_us.size() < o.samples && !writer_left && std::chrono::steady_clock::now() < give_up;
  });
  if (latency_us.empty()) {
    std::fprintf(stderr, "sub: no sample received\n");
    return 1;
  }
  std::vector<double> sorted = latency_us;
  std::sort(sorted.begin(), sorted.end());
  double sum = 0.0;
  for (double v : sorted) sum += v;
  std::printf("sub: %zu samples (%llu lost), participant '%s', reader '%s', one-hop latency [us]: "
              "p50 %.1f  p90 %.1f  p99 %.1f  max %.1f  mean %.1f\n",
              sorted.size(), static_cast<unsigned long long>(gaps), o.node.participant_profile.c_str(),
              o.reader_profile.c_str(),
              percentile(sorted, 0.50), percentile(sorted, 0.90), percentile(sorted, 0.99), sorted.back(),
              sum / static_cast<double>(sorted.size()));
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"One-hop DDS latency of a control-path sample between two processes"};
  app.add_option("--role", o.role, "pub or sub")->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--samples", o.samples, "samples measured (after 200 warm-up samples)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{10'000'000}));
  app.add_option("--rate-hz", o.rate_hz, "publishing rate")->check(CLI::Range(1.0, 100000.0));
  o.node = dds::NodeOptions::from_environment();
  dds::add_node_options(app, o.node);
  app.add_option("--topic", o.topic, "topic name");
  app.add_option("--writer-profile", o.writer_profile, "data_writer profile (pub)");
  app.add_option("--reader-profile", o.reader_profile, "data_reader profile (sub)");
  CLI11_PARSE(app, argc, argv);
  try {
    return o.role == "pub" ? publish(o) : subscribe(o);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cdcr-dds-latency: %s\n", e.what());
    return 1;
  }
}
