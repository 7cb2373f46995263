// DDS latency of a control-path sample (cdcr::msg::TipState, the largest type on the IMU-to-torque
// path, control_* profiles) between two processes of one host. Two modes:
//   oneway   (default): the publisher stamps SampleHeader.stamp_ns with CLOCK_MONOTONIC, the
//            subscriber subtracts it from its own CLOCK_MONOTONIC on reception (same host, same clock).
//   pingpong: the publisher sends a ping, the subscriber echoes it unchanged on --echo-topic, the
//            publisher measures the round trip on its own clock and reports round trip / 2 as the
//            one-hop latency (no cross-process clock at all; what cdcr-bench uses as its anchor).
//   cdcr-dds-latency --role sub --samples 5000 &
//   cdcr-dds-latency --role pub --samples 5000
//   cdcr-dds-latency --role sub --mode pingpong & cdcr-dds-latency --role pub --mode pingpong --json hop.json
// The measuring side (sub in oneway, pub in pingpong) prints one summary line and, with --json, writes
// {"mode","samples","lost","p50_us","p90_us","p99_us","p999_us","max_us","mean_us"}.
// Exit codes: 0 ok, 1 no peer / no sample / a failed write or file, 2 bad flag.
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <stdexcept>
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
  std::string mode = "oneway";
  std::size_t samples = 5000;
  double rate_hz = 1000.0;
  dds::NodeOptions node;   // domain, QoS and host files, participant profile, security
  std::string topic = std::string(dds::topics::kTipState.name);
  std::string echo_topic = "bench/tip_state_echo";
  std::string writer_profile = std::string(dds::qos::kControlWriter);
  std::string reader_profile = std::string(dds::qos::kControlReader);
  std::string json_file;
  double peer_timeout_s = 20.0;
};

double percentile(const std::vector<double>& sorted, double q) {
  const auto i = static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1) + 0.5);
  return sorted[std::min(i, sorted.size() - 1)];
}

/// Prints the summary line and writes the JSON file (if asked). Returns the exit code.
int report(const Options& o, std::vector<double> latency_us, std::uint64_t lost, const char* what) {
  if (latency_us.empty()) {
    std::fprintf(stderr, "%s: no sample measured\n", o.role.c_str());
    return 1;
  }
  std::sort(latency_us.begin(), latency_us.end());
  double sum = 0.0;
  for (double v : latency_us) sum += v;
  const double mean = sum / static_cast<double>(latency_us.size());
  std::printf("%s: %zu samples (%llu lost), mode %s, participant '%s', reader '%s', %s [us]: "
              "p50 %.1f  p90 %.1f  p99 %.1f  p99.9 %.1f  max %.1f  mean %.1f\n",
              o.role.c_str(), latency_us.size(), static_cast<unsigned long long>(lost), o.mode.c_str(),
              o.node.participant_profile.c_str(), o.reader_profile.c_str(), what, percentile(latency_us, 0.50),
              percentile(latency_us, 0.90), percentile(latency_us, 0.99), percentile(latency_us, 0.999),
              latency_us.back(), mean);
  std::fflush(stdout);
  if (o.json_file.empty()) return 0;
  std::FILE* f = std::fopen(o.json_file.c_str(), "w");
  if (f == nullptr) {
    std::fprintf(stderr, "cdcr-dds-latency: cannot write --json %s\n", o.json_file.c_str());
    return 1;
  }
  std::fprintf(f,
               "{\"mode\": \"%s\", \"participant_profile\": \"%s\", \"samples\": %zu, \"lost\": %llu, "
               "\"p50_us\": %.3f, \"p90_us\": %.3f, \"p99_us\": %.3f, \"p999_us\": %.3f, \"max_us\": %.3f, "
               "\"mean_us\": %.3f}\n",
               o.mode.c_str(), o.node.participant_profile.c_str(), latency_us.size(),
               static_cast<unsigned long long>(lost), percentile(latency_us, 0.50), percentile(latency_us, 0.90),
               percentile(latency_us, 0.99), percentile(latency_us, 0.999), latency_us.back(), mean);
  const bool ok = std::fclose(f) == 0;
  if (!ok) std::fprintf(stderr, "cdcr-dds-latency: cannot write --json %s\n", o.json_file.c_str());
  return ok ? 0 : 1;
}

/// Polls `matched` every 10 ms until true or the peer timeout passes.
template <class F>
bool wait_matched(const Options& o, F&& matched) {
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.peer_timeout_s);
  while (!matched()) {
    if (std::chrono::steady_clock::now() > give_up) {
      std::fprintf(stderr, "%s: no peer matched on domain %u within %.0f s\n", o.role.c_str(), o.node.domain_id,
                   o.peer_timeout_s);
      return false;
    }
    std::this_thread::sleep_for(10ms);
  }
  return true;
}

int publish(const Options& o) {
  const dds::Participant participant = dds::make_participant(o.node);
  dds::Writer<msg::TipState> writer(participant, o.topic, o.writer_profile);
  if (!wait_matched(o, [&] { return writer.matched_readers() > 0; })) return 1;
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

/// Ping-pong, measuring side: one ping in flight at a time, at most one per period.
int ping(const Options& o) {
  const dds::Participant participant = dds::make_participant(o.node);
  dds::Writer<msg::TipState> writer(participant, o.topic, o.writer_profile);
  dds::Reader<msg::TipState> echo(participant, o.echo_topic, o.reader_profile);
  dds::WaitLoop loop;
  loop.attach(echo);
  dds::StopOnSignals stopper(loop);
  if (!wait_matched(o, [&] { return writer.matched_readers() > 0 && echo.matched_writers() > 0; })) return 1;
  std::this_thread::sleep_for(500ms);   // let discovery settle in both directions
  const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / o.rate_hz));
  constexpr auto kEchoTimeout = 100ms;  // a lost echo (never seen with RELIABLE) must not stall the run
  std::vector<double> one_hop_us;
  one_hop_us.reserve(o.samples);
  std::uint64_t lost = 0;
  std::size_t failed = 0;
  msg::TipState sample;
  msg::TipState back;
  auto next = std::chrono::steady_clock::now();
  for (std::size_t k = 0; k < o.samples + kWarmupSamples && !loop.stop_requested(); ++k) {
    if (writer.write_stamped(sample) != dds::Result::kOk) ++failed;
    const std::uint64_t seq = sample.header().seq();
    const auto give_up = std::chrono::steady_clock::now() + kEchoTimeout;
    bool answered = false;
    while (!answered && std::chrono::steady_clock::now() < give_up) {
      const auto left = std::max<std::chrono::nanoseconds>(0ns, give_up - std::chrono::steady_clock::now());
      if (loop.wait(left) == dds::Wake::kStop) break;
      while (echo.take(back) == dds::Result::kOk) {
        if (back.header().seq() != seq) continue;   // a late echo of an earlier ping
        const std::uint64_t now = monotonic_ns();
        answered = true;
        if (k >= kWarmupSamples) one_hop_us.push_back(0.5e-3 * static_cast<double>(now - back.header().stamp_ns()));
      }
    }
    if (!answered && k >= kWarmupSamples) ++lost;
    next += period;
    std::this_thread::sleep_until(next);
  }
  if (failed > 0) std::fprintf(stderr, "pub: %zu ping writes failed\n", failed);
  const int rc = report(o, std::move(one_hop_us), lost, "one hop = round trip / 2");
  return failed == 0 ? rc : 1;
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
      const std::uint64_t now = monotonic_ns();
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
  return report(o, std::move(latency_us), gaps, "one-hop latency");
}

/// Ping-pong, echoing side: every ping back unchanged (its stamp is the pinger's clock), until the
/// pinger leaves, a signal, or nobody came within the peer timeout.
int echo(const Options& o) {
  const dds::Participant participant = dds::make_participant(o.node);
  dds::Reader<msg::TipState> reader(participant, o.topic, o.reader_profile);
  dds::Writer<msg::TipState> writer(participant, o.echo_topic, o.writer_profile);
  dds::WaitLoop loop;
  loop.attach(reader);
  dds::StopOnSignals stopper(loop);
  msg::TipState sample;
  std::uint64_t echoed = 0, failed = 0;
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::duration<double>(o.peer_timeout_s);
  bool seen_writer = false;
  loop.run(100ms, [&](dds::Wake) {
    while (reader.take(sample) == dds::Result::kOk) {
      if (writer.write(sample) == dds::Result::kOk)
        ++echoed;
      else
        ++failed;
    }
    if (reader.matched_writers() > 0) seen_writer = true;
    if (seen_writer) return reader.matched_writers() > 0;
    return std::chrono::steady_clock::now() < give_up;
  });
  std::printf("sub: echoed %llu pings (%llu writes failed)\n", static_cast<unsigned long long>(echoed),
              static_cast<unsigned long long>(failed));
  if (!seen_writer) std::fprintf(stderr, "sub: no pinger matched within %.0f s\n", o.peer_timeout_s);
  return seen_writer && failed == 0 ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  CLI::App app{"DDS latency of a control-path sample between two processes: one way (the subscriber\n"
               "measures against the publisher's stamp) or ping-pong (the publisher measures round trip / 2).\n"
               "Exit codes: 0 ok, 1 no peer, no sample or a failed write, 2 bad flag."};
  app.add_option("--role", o.role, "pub or sub")->required()->check(CLI::IsMember({"pub", "sub"}));
  app.add_option("--mode", o.mode, "oneway (sub measures) or pingpong (sub echoes, pub measures)")
      ->check(CLI::IsMember({"oneway", "pingpong"}))
      ->capture_default_str();
  app.add_option("--samples", o.samples, "samples measured (after 200 warm-up samples)")
      ->check(CLI::Range(std::size_t{1}, std::size_t{10'000'000}));
  app.add_option("--rate-hz", o.rate_hz, "publishing (ping) rate")->check(CLI::Range(1.0, 100000.0));
  try {
    o.node = dds::NodeOptions::from_environment();
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "cdcr-dds-latency: %s\n", e.what());
    return 2;
  }
  dds::add_node_options(app, o.node, dds::ConfigFile::kNone);   // nothing to configure
  app.add_option("--topic", o.topic, "topic name (ping topic in pingpong mode)")->capture_default_str();
  app.add_option("--echo-topic", o.echo_topic, "pingpong: the topic the echo goes back on")->capture_default_str();
  app.add_option("--writer-profile", o.writer_profile, "data_writer profile")->capture_default_str();
  app.add_option("--reader-profile", o.reader_profile, "data_reader profile")->capture_default_str();
  app.add_option("--json", o.json_file, "measuring side: write the distribution as JSON to this file");
  app.add_option("--peer-timeout-s", o.peer_timeout_s, "give up when no peer matched within this time")
      ->check(CLI::Range(0.1, 3600.0))
      ->capture_default_str();
  // Bad input found after parsing (an unknown profile, an empty topic) is std::invalid_argument: exit 2.
  return cdcr::run_cli_main(app, argc, argv, "cdcr-dds-latency", [&] {
    if (o.topic.empty() || o.echo_topic.empty()) throw std::invalid_argument("--topic and --echo-topic must not be empty");
    if (o.mode == "pingpong") return o.role == "pub" ? ping(o) : echo(o);
    return o.role == "pub" ? publish(o) : subscribe(o);
  });
}
