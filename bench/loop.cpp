#include "bench/loop.hpp"

#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <thread>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "idl/cdcr_msgs.h"
#include "services/node.hpp"
#include "recorder/recording.hpp"
#include "tools/launch/process_group.hpp"

namespace cdcr::bench {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using launch::CommandResult;
using launch::ProcessGroup;
using launch::ProcessSpec;

constexpr double kPeriodUs = 1000.0;   // the plant's wall-clock period (plant_service.period_s default)
constexpr const char* kActiveName = "fnitsmc-a";
constexpr const char* kStandbyName = "ann-b";
// Cycles after the switch's first command still inspected for a missing command.
constexpr std::uint64_t kSwitchTailCycles = 200;

std::uint64_t now_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::steady_clock::now().time_since_epoch())
                                        .count());
}

// ---- the recording, read selectively ----------------------------------------------------------
// A 60 s run holds ~0.5 M rows; only a few columns of five topics are needed, so the rows are
// streamed and only those kept (recording::read_recording would hold every cell as a string).

using Row = std::vector<std::uint64_t>;

struct Wanted {
  std::vector<std::string> columns;
  std::vector<std::size_t> index;   // position of each wanted column in the topic's #columns
  std::vector<Row> rows;
  std::vector<std::string> texts;   // one text column (optional): the last wanted column when `text`
  bool text = false;
};

std::uint64_t parse_u64(std::string_view cell, std::string_view what) {
  std::uint64_t v = 0;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), v);
  if (ec != std::errc() || end != cell.data() + cell.size())
    throw std::runtime_error(fmt::format("recording: {} = '{}' is not an unsigned integer", what, cell));
  return v;
}

void read_selected(const fs::path& file, std::map<std::string, Wanted, std::less<>>& topics) {
  std::vector<std::string_view> cells;
  // Text or MCAP: MCAP messages come as the text rows they stand for.
  recording::for_each_text_line(file, [&](std::string_view line) {
    if (line.empty() || line[0] == '#') {
      if (line.rfind("#columns ", 0) != 0) return;
      std::string_view rest = line.substr(9);
      cells.clear();
      for (std::size_t start = 0;;) {
        const std::size_t comma = rest.find(',', start);
        cells.push_back(rest.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
        if (comma == std::string_view::npos) break;
        start = comma + 1;
      }
      const auto it = topics.find(cells.front());
      if (it == topics.end()) return;
      Wanted& w = it->second;
      w.index.clear();
      for (const std::string& c : w.columns) {
        const auto pos = std::find(cells.begin() + 1, cells.end(), c);
        if (pos == cells.end())
          throw std::runtime_error(fmt::format("recording {}: topic {} has no column {}", file.string(), it->first, c));
        // +1: data rows start with the topic name too.
        w.index.push_back(static_cast<std::size_t>(pos - cells.begin()));
      }
      return;
    }
    const std::size_t comma = line.find(',');
    const auto it = topics.find(line.substr(0, comma));
    if (it == topics.end() || it->second.index.empty()) return;
    Wanted& w = it->second;
    cells.clear();
    const std::string_view all(line);
    for (std::size_t start = 0;;) {
      const std::size_t c = all.find(',', start);
      cells.push_back(all.substr(start, c == std::string_view::npos ? std::string_view::npos : c - start));
      if (c == std::string_view::npos) break;
      start = c + 1;
    }
    Row row;
    const std::size_t numeric = w.text ? w.columns.size() - 1 : w.columns.size();
    bool complete = true;
    for (std::size_t i = 0; i < w.index.size(); ++i) complete = complete && w.index[i] < cells.size();
    if (!complete) return;   // a line cut by the stop (the recorder was signalled mid-write)
    for (std::size_t i = 0; i < numeric; ++i) row.push_back(parse_u64(cells[w.index[i]], w.columns[i]));
    if (w.text) w.texts.emplace_back(cells[w.index.back()]);
    w.rows.push_back(std::move(row));
  });
}

// ---- processes -----------------------------------------------------------------------------------

/// A progress line on stderr (the report goes to stdout): a 60 s loop is not silence.
template <class... Args>
void progress(fmt::format_string<Args...> format, Args&&... args) {
  std::cerr << "[cdcr-bench] " << fmt::format(format, std::forward<Args>(args)...) << std::endl;
}

class Run {
 public:
  explicit Run(const LoopOptions& o) : o_(o), group_(5000ms) {
    std::error_code ec;
    fs::remove_all(o_.work_dir / "logs", ec);
    fs::create_directories(o_.work_dir / "logs");
  }

  std::string exe(const char* name) const {
    const fs::path p = o_.bin_dir / name;
    if (!fs::exists(p))
      throw std::runtime_error(fmt::format("{} not found in {} (build the target {})", name, o_.bin_dir.string(), name));
    return p.string();
  }

  std::map<std::string, std::string> env() const {
    return {{"CDCR_DOMAIN", std::to_string(o_.domain)},
            {"CDCR_CLOCK", "wall"},
            {"FASTRTPS_DEFAULT_PROFILES_FILE", qos_file().string()},
            {"CDCR_QOS_PROFILE", o_.qos_profile}};
  }

  fs::path qos_file() const {
    return o_.qos_file.empty() ? o_.source_dir / "deploy/qos/cdcr_qos.xml" : o_.qos_file;
  }

  fs::path log(const std::string& name) const { return o_.work_dir / "logs" / (name + ".log"); }

  /// `chrt -f N` with --rt-priority N: SCHED_FIFO for the process and every thread it creates (Fast
  /// DDS's receive threads too); empty otherwise.
  std::vector<std::string> prefix() const {
    if (o_.rt_priority <= 0) return {};
    const auto chrt = launch::resolve_executable("chrt", {});
    if (!chrt) throw std::runtime_error("--rt-priority needs chrt (util-linux) in PATH");
    return {chrt->string(), "-f", std::to_string(o_.rt_priority)};
  }

  void start(const std::string& name, const char* executable, std::vector<std::string> args) {
    std::vector<std::string> argv = prefix();
    argv.push_back(exe(executable));
    argv.insert(argv.end(), args.begin(), args.end());
    ids_[name] = group_.start(ProcessSpec{name, argv, env(), log(name)});
  }

  CommandResult command(const std::string& name, const char* executable, std::vector<std::string> args,
                        std::chrono::milliseconds timeout, bool realtime = false) {
    std::vector<std::string> argv = realtime ? prefix() : std::vector<std::string>{};
    argv.push_back(exe(executable));
    argv.insert(argv.end(), args.begin(), args.end());
    return launch::run_command(ProcessSpec{name, argv, env(), {}}, timeout);
  }

  /// A supervisor client command that must succeed.
  CommandResult client(std::vector<std::string> args, std::chrono::milliseconds timeout) {
    std::string text = "cdcr-supervisor";
    for (const auto& a : args) text += " " + a;
    CommandResult r = command(text, "cdcr-supervisor", args, timeout);
    if (!r.status.success())
      throw std::runtime_error(fmt::format("{} -> {}:\n{}{}", text, r.status.describe(), r.output, report()));
    return r;
  }

  /// Throws naming the dead process and its log's end.
  void check_alive() {
    for (const auto& [name, id] : ids_) {
      if (name == killed_) continue;
      const auto s = group_.poll(id);
      if (!s.running()) throw std::runtime_error(fmt::format("{} ended ({}) during the run:\n{}", name, s.describe(), report()));
    }
  }

  /// Waits `duration`, checking every 100 ms that every process still runs.
  void hold_for(std::chrono::nanoseconds duration) {
    const auto end = std::chrono::steady_clock::now() + duration;
    while (std::chrono::steady_clock::now() < end) {
      check_alive();
      std::this_thread::sleep_for(std::min<std::chrono::nanoseconds>(100ms, end - std::chrono::steady_clock::now()));
    }
  }

  void kill(const std::string& name) {
    killed_ = name;
    group_.signal(ids_.at(name), SIGKILL);
    group_.wait(ids_.at(name), 5000ms);
  }

  void stop_all() { group_.stop_all(); }
  /// Stops one process and forgets it (it is no longer expected to run).
  void stop(const std::string& name) {
    group_.stop(ids_.at(name));
    ids_.erase(name);
  }

  std::string report() {
    std::ostringstream os;
    for (const auto& [name, id] : ids_) {
      const auto s = group_.poll(id);
      os << "  " << name << ": " << s.describe() << " (log " << log(name).string() << ")\n";
      if (!s.running() && name != killed_)
        for (const auto& line : launch::tail_lines(log(name), 10)) os << "    | " << line << "\n";
    }
    return os.str();
  }

  ProcessGroup& group() { return group_; }
  std::map<std::string, pid_t> pids() const {
    std::map<std::string, pid_t> out;
    for (const auto& [name, id] : ids_) out[name] = group_.pid(id);
    return out;
  }

 private:
  const LoopOptions& o_;
  ProcessGroup group_;
  std::map<std::string, ProcessGroup::Id> ids_;
  std::string killed_;
};

/// The raw one hop: cdcr-dds-latency ping-pong between two processes, same domain, profile, QoS.
void measure_one_hop(Run& run, const LoopOptions& o, LoopResult& r) {
  run.start("dds_latency_echo", "cdcr-dds-latency", {"--role", "sub", "--mode", "pingpong"});
  const fs::path json = o.work_dir / "raw_one_hop.json";
  std::error_code ec;
  fs::remove(json, ec);
  const auto budget = std::chrono::milliseconds(30'000 + static_cast<std::int64_t>(o.hop_samples) * 3);
  const CommandResult pub = run.command(
      "cdcr-dds-latency pub", "cdcr-dds-latency",
      {"--role", "pub", "--mode", "pingpong", "--samples", std::to_string(o.hop_samples), "--json", json.string()}, budget,
      /*realtime=*/true);
  if (!pub.status.success())
    throw std::runtime_error(fmt::format("cdcr-dds-latency --role pub --mode pingpong -> {}:\n{}(the echo's log: {})",
                                         pub.status.describe(), pub.output, run.log("dds_latency_echo").string()));
  run.stop("dds_latency_echo");
  std::ifstream in(json);
  const nlohmann::json j = nlohmann::json::parse(in);
  r.raw_one_hop_us.n = j.at("samples").get<std::size_t>();
  r.raw_one_hop_us.p50 = j.at("p50_us").get<double>();
  r.raw_one_hop_us.p90 = j.at("p90_us").get<double>();
  r.raw_one_hop_us.p99 = j.at("p99_us").get<double>();
  r.raw_one_hop_us.p999 = j.at("p999_us").get<double>();
  r.raw_one_hop_us.max = j.at("max_us").get<double>();
  r.raw_one_hop_us.mean = j.at("mean_us").get<double>();
  r.raw_one_hop_lost = j.at("lost").get<std::uint64_t>();
}

/// The plant's status lines: "cycle N t ... overruns O torque missing M late L timeouts ... command
/// age 0/1/2/3+ A/B/C/D beyond delay E (pipeline delay P cycles), failsafe F ...".
struct PlantCounters {
  std::uint64_t cycle = 0, overruns = 0, missing = 0, late = 0;
  std::array<std::uint64_t, 4> steps_by_age{};
  std::uint64_t beyond_delay = 0, pipeline_delay = 0, failsafe = 0;
  bool has_age = false;
};
std::vector<PlantCounters> plant_counters(const fs::path& log) {
  std::vector<PlantCounters> out;
  std::ifstream in(log);
  std::string line;
  while (std::getline(in, line)) {
    const auto c = line.find("] cycle ");
    const auto o = line.find("overruns ");
    const auto m = line.find("torque missing ");
    const auto l = line.find(" late ");
    if (c == std::string::npos || o == std::string::npos || m == std::string::npos || l == std::string::npos) continue;
    PlantCounters p;
    p.cycle = std::stoull(line.substr(c + 8));
    p.overruns = std::stoull(line.substr(o + 9));
    p.missing = std::stoull(line.substr(m + 15));
    p.late = std::stoull(line.substr(l + 6));
    const auto a = line.find("command age 0/1/2/3+ ");
    const auto b = line.find("beyond delay ");
    const auto d = line.find("(pipeline delay ");
    const auto f = line.find("failsafe ");
    if (a != std::string::npos && b != std::string::npos && d != std::string::npos && f != std::string::npos) {
      std::istringstream ages(line.substr(a + 21));
      char slash = 0;
      ages >> p.steps_by_age[0] >> slash >> p.steps_by_age[1] >> slash >> p.steps_by_age[2] >> slash >>
          p.steps_by_age[3];
      p.beyond_delay = std::stoull(line.substr(b + 13));
      p.pipeline_delay = std::stoull(line.substr(d + 16));
      p.failsafe = std::stoull(line.substr(f + 9));
      p.has_age = static_cast<bool>(ages);
    }
    out.push_back(p);
  }
  return out;
}

/// "id:health:misses id:health:misses ..." of the recorded system_status -> id -> misses.
std::map<std::uint64_t, std::uint64_t> health_misses(const std::string& text) {
  std::map<std::uint64_t, std::uint64_t> out;
  std::istringstream is(text);
  std::string entry;
  while (is >> entry) {
    const auto c1 = entry.find(':');
    const auto c2 = entry.rfind(':');
    if (c1 == std::string::npos || c2 == c1) continue;
    out[std::stoull(entry.substr(0, c1))] = std::stoull(entry.substr(c2 + 1));
  }
  return out;
}

}  // namespace

Distribution distribution_of(std::vector<double> values) {
  Distribution d;
  d.n = values.size();
  if (values.empty()) {
    d.p50 = d.p90 = d.p99 = d.p999 = d.max = d.mean = std::numeric_limits<double>::quiet_NaN();
    return d;
  }
  std::sort(values.begin(), values.end());
  const auto at = [&](double q) {
    const auto i = static_cast<std::size_t>(q * static_cast<double>(values.size() - 1) + 0.5);
    return values[std::min(i, values.size() - 1)];
  };
  double sum = 0;
  for (const double v : values) sum += v;
  d.p50 = at(0.50);
  d.p90 = at(0.90);
  d.p99 = at(0.99);
  d.p999 = at(0.999);
  d.max = values.back();
  d.mean = sum / static_cast<double>(values.size());
  return d;
}

/// CPU time (ticks) and context switches of a process, from /proc/PID/stat and /proc/PID/status.
struct ProcSample {
  double cpu_ticks = 0, voluntary = 0, involuntary = 0;
};
ProcSample proc_sample(pid_t pid) {
  ProcSample p;
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(stat, line);
  const auto paren = line.rfind(')');
  if (paren != std::string::npos) {
    std::istringstream is(line.substr(paren + 2));
    std::string field;
    // Fields after the command: state(3) ... utime(14) stime(15).
    for (int i = 3; i <= 15 && is >> field; ++i)
      if (i == 14 || i == 15) p.cpu_ticks += std::stod(field);
  }
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  while (std::getline(status, line)) {
    if (line.rfind("voluntary_ctxt_switches:", 0) == 0) p.voluntary = std::stod(line.substr(24));
    if (line.rfind("nonvoluntary_ctxt_switches:", 0) == 0) p.involuntary = std::stod(line.substr(27));
  }
  return p;
}
/// (busy, total) jiffies of the whole host.
std::pair<double, double> host_ticks() {
  std::ifstream in("/proc/stat");
  std::string cpu;
  in >> cpu;
  double v = 0, total = 0, idle = 0;
  for (int i = 0; i < 8 && in >> v; ++i) {
    total += v;
    if (i == 3 || i == 4) idle += v;   // idle, iowait
  }
  return {total - idle, total};
}

std::string loadavg() {
  std::ifstream in("/proc/loadavg");
  std::string a, b, c;
  in >> a >> b >> c;
  return a + " " + b + " " + c;
}

double LoopResult::loop_cpu_ms_per_s() const noexcept {
  double total = 0;
  for (const auto& [name, p] : process_load) total += p.cpu_ms_per_s;
  return total;
}

double LoopResult::loop_cpu_us_per_cycle() const noexcept {
  const double cycles_per_s = window_s > 0 ? static_cast<double>(last_cycle - first_cycle) / window_s : 0.0;
  return cycles_per_s > 0 ? loop_cpu_ms_per_s() * 1e3 / cycles_per_s : NAN;
}

double LoopResult::other_cores_busy() const noexcept {
  return std::max(0.0, machine_busy_fraction * host_cores - loop_cpu_ms_per_s() * 1e-3);
}

LoopResult run_loop(const LoopOptions& o) {
  LoopResult r;
  r.loadavg_before = loadavg();
  fs::create_directories(o.work_dir);
  Run run(o);
  const std::uint32_t id_a = dds::controller_id_of(kActiveName);
  const std::uint32_t id_b = dds::controller_id_of(kStandbyName);

  // 1. The anchor, before the system (the same host, domain, transport and profile).
  progress("raw one hop: {} ping-pongs (load average {})", o.hop_samples, r.loadavg_before);
  measure_one_hop(run, o, r);

  // 2. The system, as deploy/launch/system.yaml starts it, plus the recorder.
  r.recording = o.work_dir / "loop_recording.mcap";
  run.start("plant", "cdcr-plant", {});
  run.start("motor_bridge", "cdcr-motor-bridge", {});
  run.start("imu_estimator", "cdcr-imu-estimator", {});
  run.start(kActiveName, "cdcr-controller", {"--id", kActiveName, "--algorithm", "fnitsmc"});
  run.start(kStandbyName, "cdcr-controller", {"--id", kStandbyName, "--algorithm", "ann-fnitsmc"});
  run.start("supervisor", "cdcr-supervisor", {"serve", "--active", kActiveName, "--standby", kStandbyName});
  run.start("recorder", "cdcr-recorder", {"--out", r.recording.string()});
  progress("started the 7 processes of the loop (domain {}, QoS profile {}); waiting for them", o.domain, o.qos_profile);
  run.client({"wait", "--ready", "--timeout-s", "90"}, 100s);
  progress("ready: asking for the circle");
  // The trajectory outlasts the window, the switch and the kill.
  // `run` is refused (exit 4) until the estimator published a valid tip: ask again, within a deadline.
  const std::vector<std::string> run_args{"run", "circle", "--duration-s", fmt::format("{:.0f}", o.loop_s + 30.0),
                                          "--timeout-s", "20"};
  for (const auto give_up = std::chrono::steady_clock::now() + 60s;;) {
    const CommandResult started = run.command("cdcr-supervisor run", "cdcr-supervisor", run_args, 30s);
    if (started.status.success()) break;
    if (started.status.code != cdcr::exit_code::kRejected || std::chrono::steady_clock::now() > give_up)
      throw std::runtime_error(fmt::format("cdcr-supervisor run circle -> {}:\n{}{}", started.status.describe(),
                                           started.output, run.report()));
    run.hold_for(500ms);
  }
  const std::uint64_t t0_ns = now_ns();
  const auto pids = run.pids();
  std::map<std::string, ProcSample> at0;
  for (const auto& [name, pid] : pids) at0[name] = proc_sample(pid);
  const auto host0 = host_ticks();
  progress("measuring a {:.0f} s window", o.loop_s);
  for (double done_s = 0; done_s < o.loop_s;) {
    const double step_s = std::min(10.0, o.loop_s - done_s);
    run.hold_for(std::chrono::nanoseconds(static_cast<std::int64_t>(step_s * 1e9)));
    done_s += step_s;
    progress("  {:.0f} / {:.0f} s (load average {})", done_s, o.loop_s, loadavg());
  }
  const std::uint64_t t1_ns = now_ns();
  const auto host1 = host_ticks();
  r.window_s = static_cast<double>(t1_ns - t0_ns) * 1e-9;
  const double tick_ms = 1e3 / static_cast<double>(sysconf(_SC_CLK_TCK));
  for (const auto& [name, pid] : pids) {
    const ProcSample p1 = proc_sample(pid);
    const ProcSample& p0 = at0[name];
    r.process_load[name] = {(p1.cpu_ticks - p0.cpu_ticks) * tick_ms / r.window_s,
                            (p1.voluntary - p0.voluntary) / r.window_s, (p1.involuntary - p0.involuntary) / r.window_s};
  }
  r.host_cores = static_cast<unsigned>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)));
  if (host1.second > host0.second) r.machine_busy_fraction = (host1.first - host0.first) / (host1.second - host0.second);

  // 3. A switch (replies once the bridge applies the new controller), then a kill -9 of the active
  //    controller. Either may fail on an overloaded host (the loop fell into failsafe or fault):
  //    then it is a note, the figures of the window still stand, the missing ones are null.
  std::string killed, standby;
  const auto active_id = [&]() -> std::optional<std::uint32_t> {
    const CommandResult st = run.command("cdcr-supervisor status", "cdcr-supervisor", {"status", "--json", "--timeout-s", "5"}, 10s);
    if (!st.status.success()) return std::nullopt;
    try {
      const auto begin = st.output.find('{');
      const nlohmann::json j = nlohmann::json::parse(st.output.substr(begin == std::string::npos ? 0 : begin));
      return j.at("active").at("id").get<std::uint32_t>();
    } catch (const std::exception&) {
      return std::nullopt;   // not JSON (a log line first): the caller asks again
    }
  };
  // To the controller that is not active now (a fallback in the window may have swapped them).
  const std::string switch_to = active_id() == id_b ? kActiveName : kStandbyName;
  r.switch_to_id = dds::controller_id_of(switch_to);
  r.switch_from_id = r.switch_to_id == id_a ? id_b : id_a;
  progress("switch to {}", switch_to);
  try {
    run.client({"switch", switch_to, "--timeout-s", "20", "--switch-wait-s", "20"}, 45s);
    r.switch_reply_ok = true;
  } catch (const std::exception& e) {
    r.notes.push_back(std::string("switch: ") + e.what());
  }
  run.hold_for(500ms);
  const auto active_before = active_id();
  if (active_before == id_a || active_before == id_b) {
    killed = *active_before == id_b ? kStandbyName : kActiveName;
    standby = *active_before == id_b ? kActiveName : kStandbyName;
    r.killed_id = *active_before;
    r.standby_id = dds::controller_id_of(standby);
    progress("kill -9 of {}", killed);
    run.kill(killed);
    // The supervisor names the standby active once the bridge fell back.
    bool fell_back = false;
    for (int attempt = 0; attempt < 20 && !fell_back; ++attempt) {
      fell_back = active_id() == r.standby_id;
      if (!fell_back) run.hold_for(200ms);
    }
    if (!fell_back) r.notes.push_back("after the kill of " + killed + " the supervisor did not name " + standby +
                                      " active within 20 status polls");
  } else {
    r.notes.push_back("no active controller before the kill (supervisor in fault?): kill -9 not measured");
  }
  run.hold_for(500ms);
  r.loadavg_after = loadavg();
  progress("stopping; reading the recording");
  run.stop_all();

  // 4. The figures, from the recording.
  std::map<std::string, Wanted, std::less<>> t;
  t["cdcr/motor_state"].columns = {"header.cycle",    "header.origin_stamp_ns", "cycles_without_command_total",
                                   "fallbacks_total", "switches_total",         "applied_controller_id",
                                   "header.stamp_ns", "applied_cycle"};
  t["rig/motor_torque_cmd"].columns = {"header.cycle", "header.stamp_ns", "header.origin_stamp_ns",
                                       "source_controller_id", "bridge_mode"};
  t["cdcr/tip_state"].columns = {"header.cycle", "header.origin_stamp_ns", "header.stamp_ns"};
  t["cdcr/cable_cmd"].columns = {"controller_id", "header.cycle", "header.stamp_ns"};
  t["cdcr/reference"].columns = {"header.cycle", "header.stamp_ns"};
  t["cdcr/active_controller"].columns = {"header.cycle", "header.stamp_ns", "active_id", "effective_cycle"};
  t["cdcr/controller_status"].columns = {"controller_id", "header.stamp_ns", "input_deadline_misses_total"};
  t["cdcr/system_status"].columns = {"header.stamp_ns", "services"};
  t["cdcr/system_status"].text = true;
  read_selected(r.recording, t);
  for (const auto& [topic, w] : t)
    if (w.rows.empty()) throw std::runtime_error(fmt::format("recording {} has no {} sample", r.recording.string(), topic));

  // Plant cycle k -> its stamp (the IMU, ground truth and motor_raw samples of k share it).
  std::map<std::uint64_t, const Row*> motor;
  std::unordered_map<std::uint64_t, std::uint64_t> cycle_of_stamp;
  for (const Row& row : t["cdcr/motor_state"].rows) {
    motor[row[0]] = &row;
    cycle_of_stamp[row[1]] = row[0];
  }
  std::uint64_t first = 0, last = 0;
  for (const auto& [k, row] : motor) {
    const std::uint64_t stamp = (*row)[1];
    if (stamp < t0_ns || stamp > t1_ns) continue;
    if (first == 0) first = k;
    last = k;
  }
  if (first == 0 || last <= first) throw std::runtime_error("no plant cycle recorded inside the loop window");
  r.first_cycle = first;
  r.last_cycle = last;
  const auto stamp_of = [&](std::uint64_t k) -> std::optional<std::uint64_t> {
    const auto it = motor.find(k);
    return it == motor.end() ? std::nullopt : std::optional<std::uint64_t>((*it->second)[1]);
  };

  // Sample-to-command latency, and which IMU sample each command used.
  std::map<std::uint64_t, const Row*> torque;   // cycle -> command (the last one written for it)
  std::vector<double> latency_us;
  for (const Row& row : t["rig/motor_torque_cmd"].rows) {
    torque[row[0]] = &row;
    if (row[0] < first || row[0] > last) continue;
    ++r.commands;
    if (row[3] == 0 || row[4] != msg::BRIDGE_APPLYING) continue;   // failsafe: no controller command used
    ++r.commands_from_controller;
    latency_us.push_back(1e-3 * static_cast<double>(row[1] - row[2]));
    const auto own = stamp_of(row[0]);
    if (own && *own == row[2])
      ++r.commands_same_cycle;
    else if (cycle_of_stamp.contains(row[2]))
      ++r.commands_older_sample;
    else
      ++r.commands_unmatched_origin;
  }
  r.latency_us = distribution_of(std::move(latency_us));
  for (std::uint64_t k = first; k <= last; ++k) r.cycles_not_recorded += torque.contains(k) ? 0 : 1;
  for (const Row& row : t["cdcr/tip_state"].rows) {
    if (row[0] < first || row[0] > last) continue;
    const auto own = stamp_of(row[0]);
    if (!own) continue;
    ++r.tip_origin_checked;
    r.tip_origin_mismatch += *own == row[1] ? 0 : 1;
  }

  // Where the latency accumulates: each stage's write, since the IMU sample of its cycle.
  {
    std::map<std::uint64_t, std::uint64_t> tip_stamp, ref_stamp;
    std::map<std::pair<std::uint64_t, std::uint64_t>, std::uint64_t> cmd_stamp;   // (controller, cycle)
    for (const Row& row : t["cdcr/tip_state"].rows) tip_stamp[row[0]] = row[2];
    for (const Row& row : t["cdcr/reference"].rows) ref_stamp[row[0]] = row[1];
    for (const Row& row : t["cdcr/cable_cmd"].rows) cmd_stamp[{row[0], row[1]}] = row[2];
    std::map<std::string, std::vector<double>> stages;
    for (std::uint64_t k = first; k <= last; ++k) {
      const auto tq = torque.find(k);
      const auto ms = motor.find(k);
      if (tq == torque.end() || ms == motor.end()) continue;
      const Row& c = *tq->second;
      const std::uint64_t origin = (*ms->second)[1];
      if (c[3] == 0 || c[2] != origin) continue;   // only commands that used their own cycle's sample
      const auto since = [&](std::uint64_t stamp) { return 1e-3 * (static_cast<double>(stamp) - static_cast<double>(origin)); };
      stages["1 motor_state written (bridge)"].push_back(since((*ms->second)[6]));
      if (const auto it = ref_stamp.find(k); it != ref_stamp.end()) stages["2 reference written (supervisor)"].push_back(since(it->second));
      if (const auto it = tip_stamp.find(k); it != tip_stamp.end()) stages["3 tip_state written (estimator)"].push_back(since(it->second));
      if (const auto it = cmd_stamp.find({c[3], k}); it != cmd_stamp.end())
        stages["4 cable_cmd written (applied controller)"].push_back(since(it->second));
      stages["5 motor_torque_cmd written (bridge)"].push_back(since(c[1]));
    }
    for (auto& [name, values] : stages) r.stage_us[name] = distribution_of(std::move(values));
  }

  // The period, from consecutive recorded cycles.
  std::vector<double> period_us, error_us;
  for (auto it = motor.find(first); it != motor.end() && it->first < last; ++it) {
    const auto next = std::next(it);
    if (next->first != it->first + 1) continue;
    const double p = 1e-3 * static_cast<double>((*next->second)[1] - (*it->second)[1]);
    period_us.push_back(p);
    error_us.push_back(std::abs(p - kPeriodUs));
  }
  r.period_us = distribution_of(std::move(period_us));
  r.period_error_us = distribution_of(std::move(error_us));
  r.cycles_without_command = (*motor.at(last))[2] - (*motor.at(first))[2];
  r.fallbacks = (*motor.at(last))[3] - (*motor.at(first))[3];

  // The plant's counters (logged once a second): the status lines bracketing the window.
  const auto plant = plant_counters(run.log("plant"));
  std::optional<PlantCounters> from, to;
  for (const auto& p : plant) {
    if (p.cycle <= first) from = p;
    if (p.cycle <= last) to = p;
  }
  if (!from && !plant.empty()) from = PlantCounters{};   // the window started before the first line
  if (from && to && to->cycle > from->cycle) {
    r.slot_misses = to->missing - from->missing;
    r.late_commands = to->late - from->late;
    r.overruns = to->overruns - from->overruns;
    if (to->has_age) {
      for (std::size_t a = 0; a < r.steps_by_command_age.size(); ++a)
        r.steps_by_command_age[a] = to->steps_by_age[a] - from->steps_by_age[a];
      r.steps_beyond_pipeline_delay = to->beyond_delay - from->beyond_delay;
      r.steps_on_failsafe = to->failsafe - from->failsafe;
      r.pipeline_delay_cycles = to->pipeline_delay;
      r.command_age_measured = true;
    }
    if (to->cycle + 1000 < last || from->cycle + 1000 < first)
      r.notes.push_back(fmt::format("plant counters cover cycles {}..{} of the window {}..{}", from->cycle, to->cycle,
                                    first, last));
  } else {
    r.notes.push_back("no plant status line inside the window: plant counters not measured");
  }

  // QoS deadline misses: the supervisor's health table (per service, i.e. per topic it reads) and
  // the controllers' own input deadlines, as counter increments over the window.
  std::map<std::uint64_t, std::string> names;
  std::map<std::uint64_t, std::pair<std::uint64_t, std::uint64_t>> input_misses;   // id -> (at t0, at t1)
  {
    const Wanted& cs = t["cdcr/controller_status"];
    for (const Row& row : cs.rows) {
      auto& m = input_misses[row[0]];
      if (row[1] <= t0_ns) m.first = row[2];
      if (row[1] <= t1_ns) m.second = row[2];
    }
  }
  names[id_a] = kActiveName;
  names[id_b] = kStandbyName;
  for (const auto& [id, m] : input_misses)
    r.dds_deadline_misses["cdcr/tip_state+cdcr/reference (" + names[id] + " inputs)"] = m.second - m.first;
  {
    const Wanted& ss = t["cdcr/system_status"];
    std::map<std::uint64_t, std::uint64_t> at0, at1;
    for (std::size_t i = 0; i < ss.rows.size(); ++i) {
      if (ss.rows[i][0] <= t0_ns) at0 = health_misses(ss.texts[i]);
      if (ss.rows[i][0] <= t1_ns) at1 = health_misses(ss.texts[i]);
    }
    const std::map<std::uint64_t, std::string> topic_of = {{msg::SERVICE_ID_PLANT, "sim/ground_truth"},
                                                           {msg::SERVICE_ID_MOTOR_BRIDGE, "cdcr/motor_state"},
                                                           {msg::SERVICE_ID_IMU_ESTIMATOR, "cdcr/tip_state"}};
    for (const auto& [id, n] : at1) {
      const auto topic = topic_of.find(id);
      const std::string key = topic != topic_of.end() ? topic->second + " (supervisor)"
                              : names.contains(id)    ? "cdcr/cable_cmd (" + names[id] + ", supervisor: skipped cycles)"
                                                      : fmt::format("service {} (supervisor)", id);
      r.dds_deadline_misses[key] = n - (at0.contains(id) ? at0[id] : 0);
    }
  }

  // The switch: the decision naming ann-b after the window, its first applied command.
  for (const Row& row : t["cdcr/active_controller"].rows) {
    if (row[1] < t1_ns || row[2] != r.switch_to_id) continue;
    r.switch_request_cycle = row[0];
    r.switch_effective_cycle = row[3];
    break;
  }
  if (r.switch_request_cycle != 0) {
    for (auto it = torque.lower_bound(r.switch_request_cycle); it != torque.end(); ++it) {
      if ((*it->second)[3] == r.switch_to_id) {
        r.switch_first_cycle = it->first;
        break;
      }
    }
  }
  // A cycle k is missed when its recorded command is not a controller's (or absent); the bridge's
  // counter in motor_state(k + 1) covers cycle k. The larger of the two counts.
  const auto missed_in = [&](std::uint64_t from, std::uint64_t to) {
    std::uint64_t recorded = 0;
    for (std::uint64_t k = from; k <= to; ++k) {
      const auto it = torque.find(k);
      if (it == torque.end() || (*it->second)[3] == 0 || (*it->second)[4] != msg::BRIDGE_APPLYING) ++recorded;
    }
    const auto before = motor.upper_bound(from);       // first motor_state after `from`: covers from
    const auto after = motor.upper_bound(to + 1);
    std::uint64_t bridge = 0;
    if (before != motor.end() && after != motor.begin())
      bridge = (*std::prev(after)->second)[2] - (*before->second)[2];
    return std::max(recorded, bridge);
  };
  // Only a switch the supervisor acknowledged: otherwise the decision found above would be the
  // kill's fallback naming the same controller.
  if (r.switch_reply_ok && r.switch_first_cycle != 0 && r.switch_first_cycle >= r.switch_effective_cycle) {
    r.switch_measured = true;
    for (std::uint64_t k = r.switch_effective_cycle; k < r.switch_first_cycle; ++k) {
      const auto it = torque.find(k);
      if (it != torque.end() && (*it->second)[3] == r.switch_from_id) ++r.switch_late_cycles;
    }
    r.switch_missed_cycles = missed_in(r.switch_effective_cycle - 1, r.switch_first_cycle + 1);
    const std::uint64_t switch_end = r.switch_first_cycle + kSwitchTailCycles;
    r.switch_window_missed = missed_in(r.switch_request_cycle, switch_end);
    r.loop_missed_per_window = static_cast<double>(missed_in(first, last)) *
                               static_cast<double>(switch_end - r.switch_request_cycle + 1) /
                               static_cast<double>(last - first + 1);
  } else {
    r.notes.push_back(r.switch_request_cycle == 0 ? "recording: no active_controller decision naming the switch's controller after the window"
                                                  : "recording: the bridge did not apply the switch's controller from its effective cycle on");
  }

  // The kill: the killed controller's last cable command, then the first torque command from the standby.
  // Its last commands died with it in its unsent record batch (up to 50 ms), so the bridge's record of
  // the last one it applied (motor_state.applied_cycle) counts too.
  if (r.killed_id != 0) {
    for (const Row& row : t["cdcr/cable_cmd"].rows)
      if (row[0] == r.killed_id) r.killed_last_command_cycle = std::max(r.killed_last_command_cycle, row[1]);
    for (const Row& row : t["cdcr/motor_state"].rows)
      if (row[5] == r.killed_id) r.killed_last_command_cycle = std::max(r.killed_last_command_cycle, row[7]);
    for (auto it = torque.upper_bound(r.killed_last_command_cycle); it != torque.end(); ++it) {
      if ((*it->second)[3] == r.standby_id) {
        r.fallback_first_cycle = it->first;
        break;
      }
      const std::uint64_t mode = (*it->second)[4];
      if (mode != msg::BRIDGE_APPLYING && mode != msg::BRIDGE_FAILSAFE_HOLD) ++r.fallback_failsafe_cycles;
    }
    if (r.fallback_first_cycle != 0) {
      r.fallback_measured = true;
      r.fallback_cycles = r.fallback_first_cycle - r.killed_last_command_cycle;
    } else {
      r.notes.push_back("recording: the bridge never applied the standby after the kill");
    }
  }
  return r;
}

}  // namespace cdcr::bench
