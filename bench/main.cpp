// cdcr-bench: the project's benchmarks in one command; prints a table and, with --json, the summary
// docs/performance.md describes. Exit codes: 0 ok, 1 a hot path allocated, 2 bad flags.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench/micro_benchmarks.hpp"

namespace {

struct Measured {
  double median_ns = NAN;
  double allocs_per_call = 0;
  double bytes = NAN;
};

/// Keeps the median aggregate of every benchmark (and the largest allocation count of its runs).
class CollectingReporter final : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, Measured> results;
  bool ReportContext(const Context& context) override { return ConsoleReporter::ReportContext(context); }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const std::string name = run.run_name.str();
      Measured& m = results[name];
      if (const auto it = run.counters.find("allocs"); it != run.counters.end())
        m.allocs_per_call = std::max(m.allocs_per_call, static_cast<double>(it->second));
      if (const auto it = run.counters.find("bytes"); it != run.counters.end()) m.bytes = it->second;
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "median")
        m.median_ns = run.GetAdjustedRealTime();   // time unit is ns (set below)
      else if (run.run_type == Run::RT_Iteration && std::isnan(m.median_ns))
        m.median_ns = run.GetAdjustedRealTime();
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::optional<std::string> json_path;
  std::string filter = ".*";
  CLI::App app{"cdcr-bench: per-call cost and allocations of every hot path (controllers, RBF, plant, EKF,\n"
               "serialisation of the control-path types). Exit codes: 0 ok, 1 a hot path allocated, 2 bad flags."};
  app.add_flag("--quick", quick, "short runs (CI): 3 repetitions of at least 0.02 s each");
  app.add_option("--json", json_path, "write the summary as JSON to this file");
  app.add_option("--filter", filter, "regular expression of the benchmarks to run")->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  std::vector<std::string> args{argv[0], "--benchmark_filter=" + filter,
                                std::string("--benchmark_min_time=") + (quick ? "0.02" : "0.5"),
                                std::string("--benchmark_repetitions=") + (quick ? "3" : "7"),
                                "--benchmark_report_aggregates_only=true"};
  std::vector<char*> bargv;
  for (auto& a : args) bargv.push_back(a.data());
  int bargc = static_cast<int>(bargv.size());
  benchmark::Initialize(&bargc, bargv.data());
  cdcr::bench::register_micro_benchmarks();
  CollectingReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();

  auto median = [&](const std::string& name) {
    const auto it = reporter.results.find(name);
    return it == reporter.results.end() ? NAN : it->second.median_ns;
  };
  std::cout << fmt::format("\n{:<34} {:>14} {:>12}\n", "benchmark (median of repetitions)", "time", "allocs/call");
  bool allocated = false;
  for (const auto& [name, m] : reporter.results) {
    const bool us = m.median_ns >= 1e4;
    std::cout << fmt::format("{:<34} {:>11.3f} {} {:>12.4g}\n", name, us ? m.median_ns * 1e-3 : m.median_ns,
                             us ? "us" : "ns", m.allocs_per_call);
    allocated = allocated || m.allocs_per_call > 0;
  }
  if (allocated) std::cout << "FAIL: a hot path allocated (allocs/call > 0)\n";

  if (json_path) {
    nlohmann::json j;
    for (const char* algorithm : {"tsmc", "fnitsmc", "ann-fnitsmc", "pid"})
      j["controller_update_ns"][algorithm] = number_or_null(median(std::string("controller_update/") + algorithm));
    j["rbf_forward_adapt_ns"] = number_or_null(median("rbf_forward_adapt"));
    j["plant_step_us"] = number_or_null(median("plant_step/6") * 1e-3);
    j["plant_step_us_by_disks"] = {{"6", number_or_null(median("plant_step/6") * 1e-3)},
                                   {"12", number_or_null(median("plant_step/12") * 1e-3)},
                                   {"24", number_or_null(median("plant_step/24") * 1e-3)}};
    const double period_ns = median("plant_control_period");
    j["plant_realtime_factor"] = number_or_null(1e6 / period_ns);
    j["ekf_step_ns"] = number_or_null(median("ekf_step"));
    for (const auto& [name, m] : reporter.results)
      if (name.rfind("serialize/", 0) == 0) j["serialize_ns"][name.substr(10)] = number_or_null(m.median_ns);
    j["allocations_on_hot_paths"] = allocated;
    std::ofstream out(*json_path);
    out << j.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "cdcr-bench: cannot write %s\n", json_path->c_str());
      return 1;
    }
  }
  return allocated ? 1 : 0;
}
