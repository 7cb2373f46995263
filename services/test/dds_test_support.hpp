#pragma once
// What the in-process DDS tests of the services share. Include after defining CDCR_QOS_FILE (the
// tests' CMake does).

#include <chrono>
#include <cstdint>
#include <thread>

#include "services/node.hpp"

namespace cdcr::dds::test {

/// Polls `pred` until it holds (true) or `timeout` passed (false, after one last look).
template <class Pred>
bool wait_until(Pred pred, std::chrono::milliseconds timeout,
                std::chrono::microseconds poll = std::chrono::microseconds(200)) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    if (pred()) return true;
    std::this_thread::sleep_for(poll);
  }
  return pred();
}

/// A service's options for a test: its domain and clock, the project's QoS file, the default profile.
inline NodeOptions node_options(std::uint32_t domain, ClockMode clock) {
  NodeOptions o;
  o.domain_id = domain;
  o.qos_file = CDCR_QOS_FILE;
  o.clock = clock;
  return o;
}

}  // namespace cdcr::dds::test
