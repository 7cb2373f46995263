#include "recorder/recording.hpp"

#include "services/record_batch.hpp"
#include "recorder/mcap.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace cdcr::recording {
namespace {

/// Collects column names.
struct Names {
  std::vector<std::string> out;
  std::string prefix;
  void value(std::string_view name, double) { out.push_back(prefix + std::string(name)); }
  void value(std::string_view name, std::uint64_t) { out.push_back(prefix + std::string(name)); }
  template <std::size_t N>
  void value(std::string_view name, const std::array<double, N>&) {
    for (std::size_t i = 0; i < N; ++i) out.push_back(fmt::format("{}{}_{}", prefix, name, i));
  }
  template <std::size_t N>
  void text(std::string_view name, const std::array<char, N>&) { out.push_back(prefix + std::string(name)); }
};

/// Appends values.
struct Values {
  std::string& line;
  bool first = true;
  void sep() {
    if (!first) line.push_back(',');
    first = false;
  }
  void value(std::string_view, double v) {
    sep();
    fmt::format_to(std::back_inserter(line), "{:.17g}", v);
  }
  void value(std::string_view, std::uint64_t v) {
    sep();
    fmt::format_to(std::back_inserter(line), "{}", v);
  }
  template <std::size_t N>
  void value(std::string_view name, const std::array<double, N>& a) {
    for (const double v : a) value(name, v);
  }
  template <std::size_t N>
  void text(std::string_view, const std::array<char, N>& a) {
    sep();
    for (const char c : a) {
      if (c == '\0') break;
      line.push_back(c == ',' ? ';' : (c == '\n' || c == '\r') ? ' ' : c);
    }
  }
};

template <class V>
void header(V& v, const msg::SampleHeader& h) {
  v.value("header.stamp_ns", std::uint64_t{h.stamp_ns()});
  v.value("header.seq", std::uint64_t{h.seq()});
  v.value("header.cycle", std::uint64_t{h.cycle()});
  v.value("header.origin_stamp_ns", std::uint64_t{h.origin_stamp_ns()});
}
std::uint64_t u(std::uint64_t x) { return x; }

template <class V>
void visit(V& v, const msg::GroundTruth& s) {
  header(v, s.header());
  v.value("t_s", s.t_s());
  v.value("p_WT_m", s.p_WT_m());
  v.value("v_WT_mps", s.v_WT_mps());
  v.value("a_WT_mps2", s.a_WT_mps2());
  v.value("q_WT", s.q_WT());
}
template <class V>
void visit(V& v, const msg::MotorTorqueCmd& s) {
  header(v, s.header());
  v.value("torque_Nm", s.torque_Nm());
  v.value("source_controller_id", u(s.source_controller_id()));
  v.value("bridge_mode", u(s.bridge_mode()));
}
template <class V>
void visit(V& v, const msg::TipState& s) {
  header(v, s.header());
  v.value("t_s", s.t_s());
  v.value("p_WT_m", s.p_WT_m());
  v.value("v_WT_mps", s.v_WT_mps());
  v.value("a_WT_mps2", s.a_WT_mps2());
  // The position and velocity variances (the diagonal) are what a plot or a NEES check needs.
  std::array<double, 6> variance{};
  for (int i = 0; i < 6; ++i) variance[i] = s.cov_pv()[i][i];
  v.value("cov_pv_diag", variance);
  v.value("status_flags", u(s.status_flags()));
  v.value("p_tip_estimate_WT_m", s.p_tip_estimate_WT_m());
  v.value("v_tip_estimate_WT_mps", s.v_tip_estimate_WT_mps());
}
template <class V>
void visit(V& v, const msg::MotorState& s) {
  header(v, s.header());
  v.value("t_s", s.t_s());
  v.value("angle_rad", s.angle_rad());
  v.value("speed_radps", s.speed_radps());
  v.value("torque_Nm", s.torque_Nm());
  v.value("cable_length_m", s.cable_length_m());
  v.value("fault_flags", u(s.fault_flags()));
  v.value("applied_controller_id", u(s.applied_controller_id()));
  v.value("applied_cycle", u(s.applied_cycle()));
  v.value("bridge_mode", u(s.bridge_mode()));
  v.value("applied_tension_N", s.applied_tension_N());
  v.value("applied_task_force_N", s.applied_task_force_N());
  v.value("estop_cycles_total", u(s.estop_cycles_total()));
  v.value("commands_applied_total", u(s.commands_applied_total()));
  v.value("commands_rejected_total", u(s.commands_rejected_total()));
  v.value("commands_ignored_total", u(s.commands_ignored_total()));
  v.value("cycles_without_command_total", u(s.cycles_without_command_total()));
  v.value("fallbacks_total", u(s.fallbacks_total()));
  v.value("switches_total", u(s.switches_total()));
  v.value("late_handovers_total", u(s.late_handovers_total()));
  v.value("torque_clamps_total", u(s.torque_clamps_total()));
  v.value("commands_missing_total", u(s.commands_missing_total()));
}
template <class V>
void visit(V& v, const msg::Reference& s) {
  header(v, s.header());
  v.value("t_s", s.t_s());
  v.value("p_WT_m", s.p_WT_m());
  v.value("v_WT_mps", s.v_WT_mps());
  v.value("a_WT_mps2", s.a_WT_mps2());
  v.value("trajectory_id", u(s.trajectory_id()));
  v.value("segment", u(s.segment()));
}
template <class V>
void visit(V& v, const msg::CableCmd& s) {
  v.value("controller_id", u(s.controller_id()));
  v.value("update_status", u(s.update_status()));
  header(v, s.header());
  v.value("role", u(s.role()));
  v.value("tension_N", s.tension_N());
  v.value("task_force_N", s.task_force_N());
  v.value("nn_estimate_N", s.nn_estimate_N());
  v.value("sliding_surface_cmps", s.sliding_surface_cmps());
}
template <class V>
void visit(V& v, const msg::ControllerStatus& s) {
  v.value("controller_id", u(s.controller_id()));
  v.value("algorithm", u(s.algorithm()));
  header(v, s.header());
  v.text("name", s.name());
  v.value("lifecycle", u(s.lifecycle()));
  v.value("role", u(s.role()));
  v.value("cycles_total", u(s.cycles_total()));
  v.value("saturations_total", u(s.saturations_total()));
  v.value("invalid_inputs_total", u(s.invalid_inputs_total()));
  v.value("input_deadline_misses_total", u(s.input_deadline_misses_total()));
  v.value("last_update_ns", u(s.last_update_ns()));
  v.value("last_cycle", u(s.last_cycle()));
  v.value("stale_inputs_total", u(s.stale_inputs_total()));
}
template <class V>
void visit(V& v, const msg::ActiveController& s) {
  header(v, s.header());
  v.value("active_id", u(s.active_id()));
  v.value("standby_id", u(s.standby_id()));
  v.value("effective_cycle", u(s.effective_cycle()));
  v.value("flags", u(s.flags()));
  v.text("active_name", s.active_name());
  v.text("standby_name", s.standby_name());
}
template <class V>
void visit(V& v, const msg::SystemStatus& s) {
  header(v, s.header());
  v.value("state", u(s.state()));
  v.value("active_controller_id", u(s.active_controller_id()));
  v.value("standby_controller_id", u(s.standby_controller_id()));
  v.value("trajectory_id", u(s.trajectory_id()));
  v.value("segment", u(s.segment()));
  v.value("cycle", u(s.cycle()));
  v.value("trajectory_time_s", s.trajectory_time_s());
  v.value("faults_total", u(s.faults_total()));
  v.value("estops_total", u(s.estops_total()));
  v.value("switches_total", u(s.switches_total()));
  v.value("fallbacks_total", u(s.fallbacks_total()));
  v.value("requests_total", u(s.requests_total()));
  v.value("rejected_requests_total", u(s.rejected_requests_total()));
  v.value("bridge_commands_rejected_total", u(s.bridge_commands_rejected_total()));
  v.value("controller_inputs_rejected_total", u(s.controller_inputs_rejected_total()));
  // The health table, flattened to its used entries' deadline misses, as "id:health:misses;...".
  std::array<char, 512> health{};
  std::string text;
  for (std::uint32_t i = 0; i < s.service_count() && i < s.services().size(); ++i) {
    const auto& h = s.services()[i];
    text += fmt::format("{}{}:{}:{}", text.empty() ? "" : " ", h.service_id(), h.health(), h.deadline_misses_total());
  }
  for (std::size_t i = 0; i < text.size() && i + 1 < health.size(); ++i) health[i] = text[i];
  v.text("services", health);
  v.text("last_event", s.last_event());
}

template <class T>
std::vector<std::string> names_of() {
  Names n;
  visit(n, T{});
  return n.out;
}
template <class T>
void append(std::string& line, const T& s) {
  Values v{line};
  visit(v, s);
}

std::vector<std::string> split(std::string_view line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = line.find(',', start);
    out.emplace_back(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start));
    if (comma == std::string_view::npos) return out;
    start = comma + 1;
  }
}

}  // namespace

#define CDCR_RECORDING_TYPE(T)                                                         \
  std::vector<std::string> columns(const msg::T&) { return names_of<msg::T>(); }     \
  void append_row(std::string& line, const msg::T& s) { append(line, s); }
CDCR_RECORDING_TYPE(GroundTruth)
CDCR_RECORDING_TYPE(MotorTorqueCmd)
CDCR_RECORDING_TYPE(TipState)
CDCR_RECORDING_TYPE(MotorState)
CDCR_RECORDING_TYPE(Reference)
CDCR_RECORDING_TYPE(CableCmd)
CDCR_RECORDING_TYPE(ControllerStatus)
CDCR_RECORDING_TYPE(ActiveController)
CDCR_RECORDING_TYPE(SystemStatus)
#undef CDCR_RECORDING_TYPE

Table::Table(std::vector<std::string> columns) : columns_(std::move(columns)) {}

bool Table::has_column(std::string_view name) const noexcept {
  for (const auto& c : columns_)
    if (c == name) return true;
  return false;
}

std::size_t Table::column(std::string_view name) const {
  for (std::size_t i = 0; i < columns_.size(); ++i)
    if (columns_[i] == name) return i;
  std::string list;
  for (const auto& c : columns_) list += (list.empty() ? "" : ", ") + c;
  throw std::invalid_argument(fmt::format("recording: no column '{}' (columns: {})", name, list));
}

double Table::number(std::size_t row, std::size_t col) const {
  const std::string& cell = text(row, col);
  double value = 0;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  if (ec != std::errc() || end != cell.data() + cell.size())
    throw std::invalid_argument(fmt::format("recording: row {} column '{}' = '{}' is not a number", row,
                                            columns_.at(col), cell));
  return value;
}

std::uint64_t Table::unsigned_integer(std::size_t row, std::size_t col) const {
  const std::string& cell = text(row, col);
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), value);
  if (ec != std::errc() || end != cell.data() + cell.size())
    throw std::invalid_argument(fmt::format("recording: row {} column '{}' = '{}' is not an unsigned integer", row,
                                            columns_.at(col), cell));
  return value;
}

const Table* Recording::find(std::string_view topic) const {
  const auto it = topics.find(topic);
  return it == topics.end() ? nullptr : &it->second;
}

namespace {

/// Renders one MCAP message of `topic` as the text recorder's line (with the topic's #columns line
/// first, once).
template <class T>
void mcap_line(const std::string& topic, const mcap::Message& m, const std::string& file, bool& columns_said,
               std::string& line, const std::function<void(std::string_view)>& emit) {
  T sample;
  bool ok = dds::deserialise_cdr(m.data.data(), m.data.size(), sample);
  if (!ok && std::is_same_v<T, msg::ActiveController> && m.data.size() < 4096) {
    // Recorded before the decision carried the two names (64 bytes at its end): read with them empty.
    std::string padded = m.data;
    padded.append(2 * 32, '\0');
    ok = dds::deserialise_cdr(padded.data(), padded.size(), sample);
  }
  if (!ok)
    throw std::runtime_error(fmt::format("{}: a message on {} (sequence {}) is not a whole {} sample", file, topic,
                                         m.sequence, topic));
  if (!columns_said) {
    line = "#columns " + topic;
    for (const auto& c : columns(sample)) line += "," + c;
    emit(line);
    columns_said = true;
  }
  line = topic;
  line += ',';
  append_row(line, sample);
  emit(line);
}

void for_each_mcap_line(const std::filesystem::path& file, const std::function<void(std::string_view)>& emit) {
  // A recorder that was killed leaves no summary: its whole chunks are still the run.
  const mcap::File f = mcap::read_file(file, mcap::Truncated::kRecover);
  if (f.recovered)
    spdlog::warn("{}: the recorder did not close it (killed?): read its {} whole chunks, {} bytes after them lost",
                 file.string(), f.chunks, f.bytes_dropped);
  const std::string name = file.string();
  std::string line;
  std::map<std::string, bool, std::less<>> columns_said;   // by topic: two channels of one topic share a table
  emit("# cdcr recording v1");
  for (const mcap::Message& m : f.messages) {
    const std::string& topic = f.channels.at(m.channel_id).topic;
    bool& said = columns_said[topic];
    if (topic == "sim/ground_truth") mcap_line<msg::GroundTruth>(topic, m, name, said, line, emit);
    else if (topic == "rig/motor_torque_cmd") mcap_line<msg::MotorTorqueCmd>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/tip_state") mcap_line<msg::TipState>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/motor_state") mcap_line<msg::MotorState>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/reference") mcap_line<msg::Reference>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/cable_cmd") mcap_line<msg::CableCmd>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/controller_status") mcap_line<msg::ControllerStatus>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/active_controller") mcap_line<msg::ActiveController>(topic, m, name, said, line, emit);
    else if (topic == "cdcr/system_status") mcap_line<msg::SystemStatus>(topic, m, name, said, line, emit);
    // Other channels (another recorder's) are not the study's business.
  }
  if (const auto it = f.metadata.find(std::string(kMcapEndMetadata)); it != f.metadata.end())
    if (const auto end = it->second.find("end"); end != it->second.end()) emit("# end " + end->second);
}

bool is_mcap(const std::filesystem::path& file) {
  std::ifstream probe(file, std::ios::binary);
  char magic[5] = {};
  return probe.read(magic, 5) && std::string_view(magic, 5) == std::string_view("\x89MCAP", 5);
}

}  // namespace

void for_each_text_line(const std::filesystem::path& file, const std::function<void(std::string_view)>& line) {
  if (is_mcap(file)) return for_each_mcap_line(file, line);
  std::ifstream in(file);
  if (!in) throw std::runtime_error(fmt::format("{}: cannot open the recording", file.string()));
  std::string text;
  while (std::getline(in, text)) line(text);
}

namespace {
/// Refuses to write over the file being read (the output is opened, and so emptied, first).
void refuse_overwriting(const std::filesystem::path& in, const std::filesystem::path& out) {
  std::error_code ec;
  if (std::filesystem::exists(out, ec) && std::filesystem::equivalent(in, out, ec))
    throw std::invalid_argument(fmt::format("{}: the export would overwrite the recording it reads", out.string()));
}

/// A CSV cell (RFC 4180): as it is if it is a number; otherwise quoted when it holds a quote, and with
/// a leading ' when it starts like a spreadsheet formula (= + - @), so a recorded text cannot run as one.
std::string csv_cell(std::string_view cell) {
  double number = 0;
  const auto [end, ec] = std::from_chars(cell.data(), cell.data() + cell.size(), number);
  if (!cell.empty() && ec == std::errc() && end == cell.data() + cell.size()) return std::string(cell);
  std::string text;
  if (!cell.empty() && (cell.front() == '=' || cell.front() == '+' || cell.front() == '-' || cell.front() == '@'))
    text += '\'';
  text += cell;
  if (text.find('"') == std::string::npos) return text;
  std::string quoted = "\"";
  for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}
}  // namespace

void export_text(const std::filesystem::path& file, const std::filesystem::path& out) {
  refuse_overwriting(file, out);
  std::ofstream o(out);
  if (!o) throw std::runtime_error(fmt::format("{}: cannot be written", out.string()));
  for_each_text_line(file, [&](std::string_view line) { o << line << '\n'; });
  o.flush();
  if (!o) throw std::runtime_error(fmt::format("{}: writing failed (disk full?)", out.string()));
}

std::vector<std::filesystem::path> export_csv(const std::filesystem::path& file, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("{}: cannot be created: {}", dir.string(), ec.message()));
  // Streamed: one open file per topic, a row written as it is read.
  std::map<std::string, std::ofstream, std::less<>> files;
  std::vector<std::filesystem::path> written;
  const auto put = [](std::ofstream& o, std::string_view cells) {
    bool first = true;
    for (std::size_t start = 0;;) {
      const std::size_t comma = cells.find(',', start);
      o << (first ? "" : ",") << csv_cell(cells.substr(start, comma == std::string_view::npos ? std::string_view::npos
                                                                                               : comma - start));
      first = false;
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
    o << '\n';
  };
  for_each_text_line(file, [&](std::string_view line) {
    if (line.rfind("#columns ", 0) == 0) {
      const std::string_view rest = line.substr(9);
      const std::string topic(rest.substr(0, rest.find(',')));
      if (files.contains(topic) || rest.find(',') == std::string_view::npos) return;
      std::string stem = topic;
      std::replace(stem.begin(), stem.end(), '/', '_');
      const std::filesystem::path path = dir / (stem + ".csv");
      refuse_overwriting(file, path);
      std::ofstream& o = files.emplace(topic, std::ofstream(path)).first->second;
      if (!o) throw std::runtime_error(fmt::format("{}: cannot be written", path.string()));
      put(o, rest.substr(rest.find(',') + 1));
      written.push_back(path);
      return;
    }
    if (line.empty() || line.front() == '#') return;
    const std::size_t comma = line.find(',');
    const auto it = files.find(line.substr(0, comma));
    if (it == files.end() || comma == std::string_view::npos) return;   // a row before its #columns: as read_recording, not exported
    put(it->second, line.substr(comma + 1));
  });
  for (auto& [topic, o] : files) {
    o.flush();
    if (!o) throw std::runtime_error(fmt::format("{}: writing the CSV of {} failed (disk full?)", dir.string(), topic));
  }
  return written;
}

Recording read_recording(const std::filesystem::path& file) {
  Recording recording;
  std::size_t number = 0;
  auto fail = [&](std::string_view why) {
    throw std::runtime_error(fmt::format("{}:{}: {}", file.string(), number, why));
  };
  for_each_text_line(file, [&](std::string_view line) {
    ++number;
    if (line.empty()) return;
    if (number == 1) {
      if (line != "# cdcr recording v1") fail("not a cdcr recording (expected '# cdcr recording v1')");
      return;
    }
    if (line.rfind("#columns ", 0) == 0) {
      std::vector<std::string> cells = split(line.substr(9));
      const std::string topic = cells.front();
      cells.erase(cells.begin());
      if (recording.topics.count(topic) != 0) fail(fmt::format("second #columns line for {}", topic));
      recording.topics.emplace(topic, Table(std::move(cells)));
      return;
    }
    if (line.rfind("# end", 0) == 0) {
      recording.end_summary = line.size() > 6 ? std::string(line.substr(6)) : std::string();
      return;
    }
    if (line.front() == '#') fail(fmt::format("unknown header line '{}'", line.substr(0, 40)));
    std::vector<std::string> cells = split(line);
    const auto it = recording.topics.find(cells.front());
    if (it == recording.topics.end()) fail(fmt::format("a sample of '{}' before its #columns line", cells.front()));
    cells.erase(cells.begin());
    if (cells.size() != it->second.column_names().size())
      fail(fmt::format("{} cells for {}, whose #columns line has {}", cells.size(), it->first,
                       it->second.column_names().size()));
    it->second.add_row(std::move(cells));
  });
  return recording;
}

}  // namespace cdcr::recording
