// Child process of the services tests (fork + exec'd by them):
//   cdcr_dds_test_helper writer <domain> <topic>   writes cdcr::msg::MotorState at 1 kHz until killed
//   cdcr_dds_test_helper loop <domain> <topic>     WaitLoop + StopOnSignals; exits 0 on SIGINT/SIGTERM
//   cdcr_dds_test_helper hang <domain> <topic>     the same with a 300 ms process watchdog; its loop waits
//                                                  1 s at a time (idle: the wait does not count), and
//                                                  hangs in its first wake-up after 1.5 s (prints "hanging")
// Prints "ready" on stdout once its endpoints exist. Gives up after 30 s (exit 3) so a failed test
// never leaves an orphan behind.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>
#include <thread>

#include "services/stop_signals.hpp"
#include "services/topics.hpp"
#include "services/wait_loop.hpp"

namespace {

using namespace std::chrono_literals;
using cdcr::dds::Participant;
namespace qos = cdcr::dds::qos;

constexpr auto kGiveUpAfter = 30s;

int run_writer(Participant& participant, const std::string& topic) {
  cdcr::dds::Writer<cdcr::msg::MotorState> writer(participant, topic, qos::kControlWriter);
  std::puts("ready");
  std::fflush(stdout);
  cdcr::msg::MotorState sample;
  const auto start = std::chrono::steady_clock::now();
  auto next = start;
  while (std::chrono::steady_clock::now() - start < kGiveUpAfter) {
    sample.t_s(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    writer.write_stamped(sample);
    next += 1ms;
    std::this_thread::sleep_until(next);
  }
  return 3;
}

/// `hang`: with a 300 ms process watchdog, waits 1 s at a time (idle longer than the limit: waiting
/// does not count), then hangs in its first wake-up after 1.5 s.
int run_loop(Participant& participant, const std::string& topic, bool hang) {
  if (hang) cdcr::dds::WaitLoop::set_process_watchdog(300ms, 6);
  cdcr::dds::Reader<cdcr::msg::MotorState> reader(participant, topic, qos::kControlReader);
  cdcr::dds::WaitLoop loop;
  loop.attach(reader);
  cdcr::dds::StopOnSignals stopper(loop);
  std::puts("ready");
  std::fflush(stdout);
  cdcr::msg::MotorState sample;
  const auto start = std::chrono::steady_clock::now();
  const cdcr::dds::Wake end = loop.run(hang ? 1000ms : 100ms, [&](cdcr::dds::Wake) {
    reader.take_latest(sample);
    if (hang && std::chrono::steady_clock::now() - start > 1500ms) {
      std::puts("hanging");
      std::fflush(stdout);
      std::this_thread::sleep_for(kGiveUpAfter);   // the watchdog ends the process long before
    }
    return std::chrono::steady_clock::now() - start < kGiveUpAfter;
  });
  if (end != cdcr::dds::Wake::kStop) return 3;
  std::printf("stopped %d\n", stopper.last_signal());
  std::fflush(stdout);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: %s writer|loop|hang <domain> <topic>\n", argv[0]);
    return 2;
  }
  try {
    const std::string mode = argv[1];
    // hang: UDP only, as the services run by default (an ended process leaves no shared memory).
    Participant participant(static_cast<std::uint32_t>(std::stoul(argv[2])),
                            std::string(mode == "hang" ? qos::kParticipantLocalUdp : qos::kParticipantLocal),
                            CDCR_QOS_FILE);
    if (mode == "writer") return run_writer(participant, argv[3]);
    if (mode == "loop" || mode == "hang") return run_loop(participant, argv[3], mode == "hang");
    std::fprintf(stderr, "unknown mode '%s'\n", mode.c_str());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "cdcr_dds_test_helper: %s\n", e.what());
    return 1;
  }
}
