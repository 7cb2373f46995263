// cdcr-bench: the project's benchmarks in one command; prints a table and, with --json, the summary
// docs/performance.md describes: the micro benchmarks in this process, then the closed loop of the
// real service processes (bench/loop.hpp) and the offline study's time.
// Exit codes: 0 ok, 1 a hot path allocated or a measurement failed, 2 bad flags.
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <map>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <benchmark/benchmark.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "bench/loop.hpp"
#include "bench/micro_benchmarks.hpp"
#include "tools/launch/process_group.hpp"

namespace {

struct Measured {
  double median_ns = NAN;        ///< CPU time
  double median_wall_ns = NAN;
  double allocs_per_call = 0;
  double bytes = NAN;
};

/// Keeps the median aggregate of every benchmark (and the largest allocation count of its runs).
class CollectingReporter final : public benchmark::ConsoleReporter {
 public:
  std::map<std::string, Measured> results;
  // Colour codes only for a terminal: a redirected report stays plain text.
  CollectingReporter() : ConsoleReporter(::isatty(STDOUT_FILENO) != 0 ? OO_ColorTabular : OO_Tabular) {}
  bool ReportContext(const Context& context) override { return ConsoleReporter::ReportContext(context); }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& run : runs) {
      const std::string name = run.run_name.str();
      Measured& m = results[name];
      if (const auto it = run.counters.find("allocs"); it != run.counters.end())
        m.allocs_per_call = std::max(m.allocs_per_call, static_cast<double>(it->second));
      if (const auto it = run.counters.find("bytes"); it != run.counters.end()) m.bytes = it->second;
      // CPU time of the benchmark's thread, not wall time: on the shared 2-core machine a preempted
      // iteration's wall time measures the other processes, not the hot path (both are printed).
      if (run.run_type == Run::RT_Aggregate && run.aggregate_name == "median") {
        m.median_ns = run.GetAdjustedCPUTime();   // time unit is ns (the default)
        m.median_wall_ns = run.GetAdjustedRealTime();
      } else if (run.run_type == Run::RT_Iteration && std::isnan(m.median_ns)) {
        m.median_ns = run.GetAdjustedCPUTime();
        m.median_wall_ns = run.GetAdjustedRealTime();
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
};

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

/// The offline study's wall time: cdcr-sim run to completion, its output discarded.
struct Study {
  std::vector<std::string> args;
  bool reduced = false;
  double seconds = NAN;
  std::string error;
};

void time_study(const std::filesystem::path& bin_dir, Study& study) {
  std::vector<std::string> argv{(bin_dir / "cdcr-sim").string()};
  argv.insert(argv.end(), study.args.begin(), study.args.end());
  if (!std::filesystem::exists(argv.front())) {
    study.error = argv.front() + " not found (build the target cdcr-sim)";
    return;
  }
  const auto result = cdcr::launch::run_command(cdcr::launch::ProcessSpec{"cdcr-sim", argv, {}, {}},
                                                std::chrono::minutes(30));
  if (!result.status.success()) {
    study.error = "cdcr-sim " + result.status.describe() + ": " + result.output.substr(0, 2000);
    return;
  }
  study.seconds = 1e-3 * static_cast<double>(result.elapsed.count());
}

std::string join(const std::vector<std::string>& words) {
  std::string s;
  for (const auto& w : words) s += (s.empty() ? "" : " ") + w;
  return s;
}

void print_loop(const cdcr::bench::LoopResult& r, double hop_bound_us, const std::string& qos) {
  const auto& l = r.latency_us;
  std::cout << fmt::format(
      "\nclosed loop, 1 kHz wall clock, {:.1f} s (cycles {}..{}), processes: plant, motor bridge, estimator,\n"
      "fnitsmc-a (active), ann-b (shadow), supervisor, recorder; QoS {}\n",
      r.window_s, r.first_cycle, r.last_cycle, qos);
  std::cout << fmt::format("  IMU sample -> torque command [us]   p50 {:.1f}  p99 {:.1f}  p99.9 {:.1f}  max {:.1f}  "
                           "(n {}; own cycle's sample {}, older {}, unmatched {})\n",
                           l.p50, l.p99, l.p999, l.max, l.n, r.commands_same_cycle, r.commands_older_sample,
                           r.commands_unmatched_origin);
  for (const auto& [stage, d] : r.stage_us)
    std::cout << fmt::format("    {:<42} p50 {:7.1f}  p99 {:7.1f}  max {:7.1f} us after the IMU sample\n", stage, d.p50,
                             d.p99, d.max);
  std::cout << fmt::format("  raw one hop (ping-pong RTT/2) [us]  p50 {:.1f}  p99 {:.1f}  p99.9 {:.1f}  max {:.1f}  (n {}, "
                           "lost {})\n",
                           r.raw_one_hop_us.p50, r.raw_one_hop_us.p99, r.raw_one_hop_us.p999, r.raw_one_hop_us.max,
                           r.raw_one_hop_us.n, r.raw_one_hop_lost);
  std::cout << fmt::format("  path hops {}; loop p99 {:.1f} us vs 3 x {} x one-hop p50 = {:.1f} us ({}), vs 1000 us ({})\n",
                           r.path_hops, l.p99, r.path_hops, hop_bound_us, l.p99 < hop_bound_us ? "met" : "NOT met",
                           l.p99 < 1000.0 ? "met" : "NOT met");
  std::cout << fmt::format("  period [us]  p50 {:.1f}  mean {:.2f}  max {:.1f};  |period - 1 ms| p99 {:.1f}  max {:.1f}\n",
                           r.period_us.p50, r.period_us.mean, r.period_us.max, r.period_error_us.p99,
                           r.period_error_us.max);
  std::cout << fmt::format("  deadline misses: 1 ms slot (plant: command not in by the tick) {}, late commands {}, "
                           "overruns {}, bridge cycles without command {}, fallbacks {}\n",
                           r.slot_misses, r.late_commands, r.overruns, r.cycles_without_command, r.fallbacks);
  if (r.command_age_measured) {
    const std::uint64_t steps = r.steps_by_command_age[0] + r.steps_by_command_age[1] + r.steps_by_command_age[2] +
                                r.steps_by_command_age[3];
    const std::uint64_t all = steps + r.steps_on_failsafe;
    std::cout << fmt::format("  plant steps by the age of their command's sample (cycles) 0/1/2/3+: {}/{}/{}/{}, "
                             "on a failsafe command {}; beyond the pipeline delay of {} cycles: {} ({:.3f} %)\n",
                             r.steps_by_command_age[0], r.steps_by_command_age[1], r.steps_by_command_age[2],
                             r.steps_by_command_age[3], r.steps_on_failsafe, r.pipeline_delay_cycles,
                             r.steps_beyond_pipeline_delay,
                             all == 0 ? 0.0 : 100.0 * static_cast<double>(r.steps_beyond_pipeline_delay) /
                                                  static_cast<double>(all));
  }
  for (const auto& [topic, n] : r.dds_deadline_misses)
    std::cout << fmt::format("    QoS deadline (5 ms) misses {:<52} {}\n", topic, n);
  if (r.switch_measured)
    std::cout << fmt::format("  switch {:x} -> {:x}: decided at cycle {}, effective {}, first command of the new one at the bridge {} "
                             "({} cycles after the decision, {} late); missed cycles at the handover {}, in the\n"
                             "          {} cycles from the decision on {} (the loop window's rate for as many cycles: {:.1f})\n",
                             r.switch_from_id, r.switch_to_id, r.switch_request_cycle, r.switch_effective_cycle,
                             r.switch_first_cycle, r.switch_first_cycle - r.switch_request_cycle, r.switch_late_cycles, r.switch_missed_cycles,
                             r.switch_first_cycle + 200 - r.switch_request_cycle + 1, r.switch_window_missed,
                             r.loop_missed_per_window);
  else
    std::cout << "  switch: not measured (see the notes)\n";
  if (r.fallback_measured)
    std::cout << fmt::format("  kill -9 of the active controller ({:x}): its last command cycle {}, the standby's first "
                             "torque command {}: fallback {} cycles ({} cycles not held)\n",
                             r.killed_id, r.killed_last_command_cycle, r.fallback_first_cycle, r.fallback_cycles,
                             r.fallback_failsafe_cycles);
  else
    std::cout << "  kill -9: not measured (see the notes)\n";
  for (const auto& [name, p] : r.process_load)
    std::cout << fmt::format("    {:<16} CPU {:6.1f} ms/s   context switches/s: voluntary {:7.0f}, preempted {:6.0f}\n",
                             name, p.cpu_ms_per_s, p.voluntary_switches_per_s, p.involuntary_switches_per_s);
  std::cout << fmt::format("    the loop's processes together {:.0f} ms/s ({:.2f} cores), {:.0f} us of CPU per plant cycle run\n",
                           r.loop_cpu_ms_per_s(), r.loop_cpu_ms_per_s() * 1e-3, r.loop_cpu_us_per_cycle());
  std::cout << fmt::format("    the host's {} cores were {:.0f} % busy over the window; everything else on the host "
                           "used {:.2f} cores\n",
                           r.host_cores, 100.0 * r.machine_busy_fraction, r.other_cores_busy());
  std::cout << "  load average (1, 5, 15 min) at the start " << r.loadavg_before << ", at the end " << r.loadavg_after
            << "\n";
  for (const auto& n : r.notes) std::cout << "  note: " << n << "\n";
  std::cout << "  recording: " << r.recording.string() << "\n";
}

nlohmann::json distribution_json(const cdcr::bench::Distribution& d) {
  return {{"p50", number_or_null(d.p50)}, {"p99", number_or_null(d.p99)}, {"p999", number_or_null(d.p999)},
          {"max", number_or_null(d.max)}, {"mean", number_or_null(d.mean)}, {"samples", d.n}};
}

}  // namespace

int main(int argc, char** argv) {
  bool quick = false;
  std::optional<std::string> json_path;
  std::string filter = ".*";
  CLI::App app{"cdcr-bench: per-call cost and allocations of every hot path (controllers, RBF, plant, EKF,\n"
               "serialisation of the control-path types), then the closed loop of the real service processes at\n"
               "1 kHz wall clock (sample-to-command latency, period jitter, deadline misses, the raw Fast DDS one\n"
               "hop beside it, a switch, a kill -9 of the active controller) and the offline study's time.\n"
               "docs/performance.md explains every figure.\n"
               "Exit codes: 0 ok, 1 a hot path allocated or a measurement failed (JSON still written), 2 bad flags."};
  app.add_flag("--quick", quick, "short runs (CI): 3 repetitions of at least 0.02 s each");
  app.add_option("--json", json_path, "write the summary as JSON to this file");
  app.add_option("--filter", filter, "regular expression of the micro benchmarks to run")->capture_default_str();
  std::uint32_t domain = 80;
  app.add_option("--domain", domain, "DDS domain of the loop measurement")->check(CLI::Range(0, 232))->capture_default_str();
  std::optional<double> loop_s;
  app.add_option("--loop-s", loop_s, "measured window of the loop, wall time (default 60, --quick 4)")
      ->check(CLI::Range(1.0, 3600.0));
  std::string work_dir = "cdcr-logs/bench";
  app.add_option("--work-dir", work_dir, "logs and recording of the loop run (replaced)")->capture_default_str();
  int rt_priority = 0;
  app.add_option("--rt-priority", rt_priority,
                 "run the loop's processes under chrt -f N (SCHED_FIFO, needs root or CAP_SYS_NICE); 0: normal")
      ->check(CLI::Range(0, 99))
      ->capture_default_str();
  std::string qos_file, qos_profile = "cdcr_local_udp";
  app.add_option("--qos", qos_file, "QoS profiles file of the loop's processes (default: deploy/qos/cdcr_qos.xml)")
      ->check(CLI::ExistingFile);
  app.add_option("--qos-profile", qos_profile, "participant profile of the loop's processes")->capture_default_str();
  bool skip_loop = false, skip_study = false;
  app.add_flag("--skip-loop", skip_loop, "micro benchmarks only: no processes (loop figures are null)");
  app.add_flag("--skip-study", skip_study, "do not time the offline study (study_s is null)");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 2;   // --help: 0; a bad flag: 2 (CLI11's own code would be 105)
  }
  try {
    (void)std::regex(filter);   // Google Benchmark would print the error and run nothing, exit 0
  } catch (const std::regex_error& e) {
    std::cerr << "--filter '" << filter << "' is not a regular expression: " << e.what() << "\n";
    return 2;
  }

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
  const std::size_t benchmarks_run = benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  if (benchmarks_run == 0) {
    std::cerr << "--filter '" << filter << "' matches no micro benchmark\n";
    return 2;
  }

  auto median = [&](const std::string& name) {
    const auto it = reporter.results.find(name);
    return it == reporter.results.end() ? NAN : it->second.median_ns;
  };
  std::cout << fmt::format("\n{:<34} {:>14} {:>14} {:>12}\n", "benchmark (median of repetitions)", "CPU time",
                           "wall time", "allocs/call");
  bool allocated = false;
  for (const auto& [name, m] : reporter.results) {
    const bool us = m.median_ns >= 1e4;
    const double scale = us ? 1e-3 : 1.0;
    std::cout << fmt::format("{:<34} {:>11.3f} {} {:>11.3f} {} {:>12.4g}\n", name, m.median_ns * scale, us ? "us" : "ns",
                             m.median_wall_ns * scale, us ? "us" : "ns", m.allocs_per_call);
    allocated = allocated || m.allocs_per_call > 0;
  }
  if (allocated) std::cout << "FAIL: a hot path allocated (allocs/call > 0)\n";

  // The closed loop across processes, with its anchor, the switch and the kill.
  bool failed = false;
  std::optional<cdcr::bench::LoopResult> loop;
  const std::filesystem::path bin_dir = cdcr::launch::own_executable_dir();
  double hop_bound_us = NAN;
  if (!skip_loop) {
    cdcr::bench::LoopOptions lo;
    lo.bin_dir = bin_dir;
    lo.source_dir = CDCR_SOURCE_DIR;
    lo.work_dir = std::filesystem::absolute(work_dir);
    lo.domain = domain;
    lo.loop_s = loop_s.value_or(quick ? 4.0 : 60.0);
    lo.hop_samples = quick ? 1000 : 10000;
    lo.rt_priority = rt_priority;
    if (!qos_file.empty()) lo.qos_file = std::filesystem::absolute(qos_file);
    lo.qos_profile = qos_profile;
    try {
      loop = cdcr::bench::run_loop(lo);
      hop_bound_us = 3.0 * loop->path_hops * loop->raw_one_hop_us.p50;
      print_loop(*loop, hop_bound_us,
                 qos_profile + (qos_file.empty() ? std::string() : " from " + qos_file));
      if (!loop->switch_measured || !loop->fallback_measured) failed = true;   // with or without --json
    } catch (const std::exception& e) {
      std::cout << "FAIL: loop measurement: " << e.what() << "\n";
      failed = true;
    }
  }
  // The offline study: in full, every combination (docs/study.md); --quick one combination.
  Study study;
  study.reduced = quick;
  study.args = quick ? std::vector<std::string>{"--scenario", "headline", "--controller", "fnitsmc", "--trajectory",
                                                "circle", "--no-progress"}
                     : std::vector<std::string>{"--no-progress"};
  if (!skip_study) {
    time_study(bin_dir, study);
    if (!study.error.empty()) {
      std::cout << "FAIL: offline study: " << study.error << "\n";
      failed = true;
    } else {
      std::cout << fmt::format("\noffline study (cdcr-sim {}): {:.1f} s{}\n", join(study.args), study.seconds,
                               quick ? " (reduced: --quick)" : "");
    }
  }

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
    j["quick"] = quick;
    nlohmann::json& l = j["loop"];
    if (loop) {
      const auto& r = *loop;
      l = {{"p50_us", number_or_null(r.latency_us.p50)},
           {"p99_us", number_or_null(r.latency_us.p99)},
           {"p999_us", number_or_null(r.latency_us.p999)},
           {"max_us", number_or_null(r.latency_us.max)},
           {"mean_us", number_or_null(r.latency_us.mean)},
           {"samples", r.latency_us.n},
           {"measured_at", "rig/motor_torque_cmd written by the bridge: header.stamp_ns - header.origin_stamp_ns"},
           {"window_s", r.window_s},
           {"cycles", r.last_cycle - r.first_cycle + 1},
           {"commands_same_cycle_sample", r.commands_same_cycle},
           {"commands_older_sample", r.commands_older_sample},
           {"commands_unmatched_origin", r.commands_unmatched_origin},
           {"commands_failsafe", r.commands - r.commands_from_controller},
           {"cycles_not_recorded", r.cycles_not_recorded},
           {"tip_state_origin_mismatches", r.tip_origin_mismatch},
           {"deadline_misses", r.slot_misses},
           {"late_commands", r.late_commands},
           {"overruns", r.overruns},
           {"steps_by_command_age", r.command_age_measured ? nlohmann::json(r.steps_by_command_age) : nlohmann::json()},
           {"steps_beyond_pipeline_delay", r.command_age_measured ? nlohmann::json(r.steps_beyond_pipeline_delay) : nlohmann::json()},
           {"steps_on_failsafe_command", r.command_age_measured ? nlohmann::json(r.steps_on_failsafe) : nlohmann::json()},
           {"pipeline_delay_cycles", r.command_age_measured ? nlohmann::json(r.pipeline_delay_cycles) : nlohmann::json()},
           {"cycles_without_command", r.cycles_without_command},
           {"fallbacks", r.fallbacks},
           {"dds_deadline_misses", r.dds_deadline_misses},
           {"period_jitter_us", number_or_null(r.period_error_us.p99)},
           {"period_jitter_max_us", number_or_null(r.period_error_us.max)},
           {"period_p50_us", number_or_null(r.period_us.p50)},
           {"period_mean_us", number_or_null(r.period_us.mean)},
           {"period_max_us", number_or_null(r.period_us.max)},
           {"notes", r.notes},
           {"loadavg_start", r.loadavg_before},
           {"loadavg_end", r.loadavg_after}};
      for (const auto& [stage, d] : r.stage_us) l["stages_us"][stage] = distribution_json(d);
      for (const auto& [name, p] : r.process_load)
        l["process_load"][name] = {{"cpu_ms_per_s", p.cpu_ms_per_s},
                                   {"voluntary_switches_per_s", p.voluntary_switches_per_s},
                                   {"involuntary_switches_per_s", p.involuntary_switches_per_s}};
      l["host_busy_fraction"] = r.machine_busy_fraction;
      l["host_cores"] = r.host_cores;
      l["loop_cpu_ms_per_s"] = r.loop_cpu_ms_per_s();
      l["loop_cpu_us_per_cycle"] = number_or_null(r.loop_cpu_us_per_cycle());
      l["other_processes_cores"] = r.other_cores_busy();
      std::uint64_t dds_total = 0;
      for (const auto& [topic, n] : r.dds_deadline_misses) dds_total += n;
      l["dds_deadline_misses_total"] = dds_total;
      j["raw_one_hop_us"] = distribution_json(r.raw_one_hop_us);
      j["raw_one_hop_us"]["lost"] = r.raw_one_hop_lost;
      j["raw_one_hop_us"]["method"] = "cdcr-dds-latency --mode pingpong: round trip / 2, TipState, control profiles";
      j["path_hops"] = r.path_hops;
      j["loop_vs_raw"] = {{"bound_us", number_or_null(hop_bound_us)},
                          {"bound", "3 x path_hops x raw_one_hop_us.p50"},
                          {"loop_p99_over_bound", number_or_null(r.latency_us.p99 / hop_bound_us)}};
      const auto count_or_null = [](bool measured, std::uint64_t v) {
        return measured ? nlohmann::json(v) : nlohmann::json(nullptr);
      };
      j["switch_missed_cycles"] = count_or_null(r.switch_measured, r.switch_missed_cycles);
      j["switch"] = {{"reply_ok", r.switch_reply_ok},
                     {"from_controller_id", r.switch_from_id},
                     {"to_controller_id", r.switch_to_id},
                     {"decision_cycle", count_or_null(r.switch_measured, r.switch_request_cycle)},
                     {"effective_cycle", count_or_null(r.switch_measured, r.switch_effective_cycle)},
                     {"first_command_cycle", count_or_null(r.switch_measured, r.switch_first_cycle)},
                     {"cycles_request_to_command",
                      count_or_null(r.switch_measured, r.switch_first_cycle - r.switch_request_cycle)},
                     {"late_cycles", count_or_null(r.switch_measured, r.switch_late_cycles)},
                     {"missed_cycles", count_or_null(r.switch_measured, r.switch_missed_cycles)},
                     {"missed_cycles_decision_to_first_plus_200", count_or_null(r.switch_measured, r.switch_window_missed)},
                     {"loop_rate_for_as_many_cycles",
                      r.switch_measured ? nlohmann::json(r.loop_missed_per_window) : nlohmann::json(nullptr)}};
      j["fallback_cycles"] = count_or_null(r.fallback_measured, r.fallback_cycles);
      j["fallback"] = {{"killed_controller_id", r.killed_id},
                       {"killed_last_command_cycle", count_or_null(r.fallback_measured, r.killed_last_command_cycle)},
                       {"standby_first_command_cycle", count_or_null(r.fallback_measured, r.fallback_first_cycle)},
                       {"cycles_not_held", count_or_null(r.fallback_measured, r.fallback_failsafe_cycles)}};
      j["rt_priority"] = rt_priority;
      j["qos_profile"] = qos_profile;
      j["qos_file"] = qos_file.empty() ? nlohmann::json(nullptr) : nlohmann::json(qos_file);
    } else {
      for (const char* key : {"p50_us", "p99_us", "p999_us", "max_us", "deadline_misses", "period_jitter_us"})
        l[key] = nullptr;
      j["raw_one_hop_us"] = {{"p50", nullptr}, {"p99", nullptr}};
      j["path_hops"] = nullptr;
      j["switch_missed_cycles"] = nullptr;
      j["fallback_cycles"] = nullptr;
    }
    j["study_s"] = number_or_null(study.seconds);
    j["study"] = {{"command", "cdcr-sim " + join(study.args)},
                  {"reduced", study.reduced},
                  {"skipped", skip_study}};
    std::ofstream out(*json_path);
    out << j.dump(2) << "\n";
    if (!out) {
      std::fprintf(stderr, "cdcr-bench: cannot write %s\n", json_path->c_str());
      return 1;
    }
  }
  return allocated || failed ? 1 : 0;
}
