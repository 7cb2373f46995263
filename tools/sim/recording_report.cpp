#include "tools/sim/recording_report.hpp"

#include "services/controller_names.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <unordered_map>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "idl/cdcr_msgs.h"
#include "tools/sim/report.hpp"

namespace cdcr::study {
namespace {

using recording::Table;

const Table& need(const recording::Recording& r, std::string_view topic) {
  const Table* t = r.find(topic);
  if (t == nullptr || t->rows() == 0)
    throw std::invalid_argument(fmt::format("recording: no {} samples (was the recorder running?)", topic));
  return *t;
}

Vec3 vec3(const Table& t, std::size_t row, std::string_view name) {
  Vec3 v;
  for (int i = 0; i < 3; ++i) v(i) = t.number(row, t.column(fmt::format("{}_{}", name, i)));
  return v;
}
Vec4 vec4(const Table& t, std::size_t row, std::string_view name) {
  Vec4 v;
  for (int i = 0; i < 4; ++i) v(i) = t.number(row, t.column(fmt::format("{}_{}", name, i)));
  return v;
}

/// Row of each cycle (the last one wins if a cycle appears twice), optionally filtered.
template <class Keep>
std::unordered_map<std::uint64_t, std::size_t> by_cycle(const Table& t, Keep keep) {
  std::unordered_map<std::uint64_t, std::size_t> rows;
  const std::size_t c = t.column("header.cycle");
  for (std::size_t r = 0; r < t.rows(); ++r)
    if (keep(r)) rows[t.unsigned_integer(r, c)] = r;
  return rows;
}

std::uint64_t last_value(const Table* t, std::string_view column) {
  if (t == nullptr || t->rows() == 0) return 0;
  return t->unsigned_integer(t->rows() - 1, t->column(column));
}

}  // namespace

RecordingAnalysis analyse_recording(const recording::Recording& rec, double convergence_band_cm) {
  const Table& truth = need(rec, "sim/ground_truth");
  const Table& reference = need(rec, "cdcr/reference");
  const Table& torque = need(rec, "rig/motor_torque_cmd");
  const Table& motor = need(rec, "cdcr/motor_state");
  const Table* tip = rec.find("cdcr/tip_state");

  std::map<std::uint64_t, std::string> names{{0, "failsafe"}};
  // A recorded name is any participant's text: only one that is its id's name is used (tables, figures).
  if (const Table* status = rec.find("cdcr/controller_status"))
    for (std::size_t r = 0; r < status->rows(); ++r) {
      const std::uint64_t id = status->unsigned_integer(r, status->column("controller_id"));
      const std::string& name = status->text(r, status->column("name"));
      if (id <= 0xffffffffu && dds::ControllerNames::is_name_of(static_cast<std::uint32_t>(id), name)) names[id] = name;
    }
  auto name_of = [&](std::uint64_t id) {
    const auto it = names.find(id);
    return it != names.end() ? it->second : fmt::format("id {:#x}", id);
  };

  // The last run's tracked cycles, in order.
  const std::size_t seg_col = reference.column("segment"), traj_col = reference.column("trajectory_id");
  std::uint64_t trajectory_id = 0;
  for (std::size_t r = 0; r < reference.rows(); ++r)
    if (reference.unsigned_integer(r, seg_col) == msg::SEGMENT_TRACK) trajectory_id = reference.unsigned_integer(r, traj_col);
  if (trajectory_id == 0) throw std::invalid_argument("recording: no tracked segment (no trajectory was run)");
  std::vector<std::uint64_t> cycles;
  const auto ref_rows = by_cycle(reference, [&](std::size_t r) {
    return reference.unsigned_integer(r, seg_col) == msg::SEGMENT_TRACK &&
           reference.unsigned_integer(r, traj_col) == trajectory_id;
  });
  for (const auto& [cycle, row] : ref_rows) cycles.push_back(cycle);
  std::sort(cycles.begin(), cycles.end());
  const auto truth_rows = by_cycle(truth, [](std::size_t) { return true; });
  const auto torque_rows = by_cycle(torque, [](std::size_t) { return true; });
  const auto motor_rows = by_cycle(motor, [](std::size_t) { return true; });
  std::unordered_map<std::uint64_t, std::size_t> tip_rows;
  if (tip != nullptr) tip_rows = by_cycle(*tip, [](std::size_t) { return true; });

  RecordingAnalysis a;
  a.trajectory = fmt::format("trajectory {}", trajectory_id);
  a.recorder_summary = rec.end_summary;
  const std::size_t src_col = torque.column("source_controller_id"), mode_col = torque.column("bridge_mode");

  struct Point {
    std::uint64_t cycle;
    double t_s, error_cm;
    std::uint64_t source;
    bool applied;
    Vec4 tension_N;
    bool has_tension;
  };
  std::vector<Point> points;
  double feedback_error_sum = 0, estimate_error_sum = 0;
  std::size_t feedback_n = 0;
  const bool has_estimate = tip != nullptr && tip->has_column("p_tip_estimate_WT_m_0");
  for (const std::uint64_t k : cycles) {
    const auto rt = truth_rows.find(k);
    const auto rq = torque_rows.find(k);
    if (rt == truth_rows.end() || rq == torque_rows.end()) {
      ++a.cycles_missing;
      continue;
    }
    const std::size_t rr = ref_rows.at(k);
    const Vec3 p_des = vec3(reference, rr, "p_WT_m");
    const Vec3 p_true = vec3(truth, rt->second, "p_WT_m");
    Point p{k, reference.number(rr, reference.column("t_s")), (p_des - p_true).norm() * kCmPerM,
            torque.unsigned_integer(rq->second, src_col),
            torque.unsigned_integer(rq->second, mode_col) == msg::BRIDGE_APPLYING, Vec4::Zero(), false};
    // The tensions behind torque command k are reported in motor_state(k + 1).
    if (const auto rm = motor_rows.find(k + 1); rm != motor_rows.end()) {
      p.tension_N = vec4(motor, rm->second, "applied_tension_N");
      p.has_tension = true;
    }
    if (!p.applied) ++a.cycles_without_command;
    points.push_back(p);
    Sample s{p.t_s, p_des, p_true, p_true, p.tension_N, p.tension_N, Vec3::Zero(), Vec3::Zero()};
    if (const auto rp = tip_rows.find(k); rp != tip_rows.end()) {
      s.p_feedback_m = vec3(*tip, rp->second, "p_WT_m");
      feedback_error_sum += (s.p_feedback_m - p_true).norm() * kCmPerM;
      ++feedback_n;
      if (has_estimate) {
        const Vec3 p_estimate = vec3(*tip, rp->second, "p_tip_estimate_WT_m");
        estimate_error_sum += (p_estimate - p_true).norm() * kCmPerM;
        a.feedback_collocated = a.feedback_collocated || (p_estimate - s.p_feedback_m).norm() > 1e-12;
      }
    }
    if (const auto rm = motor_rows.find(k + 1); rm != motor_rows.end())
      s.task_force_N = vec3(motor, rm->second, "applied_task_force_N");
    a.samples.push_back(s);
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  a.feedback_mean_error_cm = feedback_n > 0 ? feedback_error_sum / static_cast<double>(feedback_n) : nan;
  a.estimate_mean_error_cm = feedback_n > 0 && has_estimate ? estimate_error_sum / static_cast<double>(feedback_n) : nan;
  a.track_cycles = points.size();
  if (points.empty()) throw std::invalid_argument("recording: the tracked cycles have no ground truth or torque samples");

  auto metrics_of = [&](std::size_t begin, std::size_t end) {
    std::vector<double> t, e;
    std::vector<Vec4> u;
    for (std::size_t i = begin; i < end; ++i) {
      t.push_back(points[i].t_s);
      e.push_back(points[i].error_cm);
      if (points[i].has_tension) u.push_back(points[i].tension_N);
    }
    RecordedSegment seg;
    seg.controller = points[begin].applied ? name_of(points[begin].source) : "failsafe";
    seg.first_cycle = points[begin].cycle;
    seg.last_cycle = points[end - 1].cycle;
    seg.t_start_s = points[begin].t_s;
    seg.t_end_s = points[end - 1].t_s;
    seg.metrics = compute_metrics(t, e, u, convergence_band_cm);
    return seg;
  };
  a.whole_track = metrics_of(0, points.size());
  a.whole_track.controller = "all";

  auto key = [](const Point& p) { return p.applied ? p.source : 0; };
  const Table* motor_all = &motor;
  const std::size_t fb_col = motor_all->column("fallbacks_total");
  std::size_t begin = 0;
  for (std::size_t i = 1; i <= points.size(); ++i) {
    if (i < points.size() && key(points[i]) == key(points[begin])) continue;
    a.segments.push_back(metrics_of(begin, i));
    if (i < points.size()) {
      RecordedSwitch sw;
      sw.cycle = points[i].cycle;
      sw.from = a.segments.back().controller;
      sw.to = points[i].applied ? name_of(points[i].source) : "failsafe";
      if (points[i].has_tension && points[i - 1].has_tension)
        sw.tension_jump_N = (points[i].tension_N - points[i - 1].tension_N).cwiseAbs().maxCoeff();
      for (std::size_t j = (i > 200 ? i - 200 : 0); j < i; ++j) sw.error_before_cm = std::max(sw.error_before_cm, points[j].error_cm);
      for (std::size_t j = i; j < std::min(points.size(), i + 200); ++j) sw.error_after_cm = std::max(sw.error_after_cm, points[j].error_cm);
      // A fallback shows as the bridge's counter rising within a few cycles of the change.
      const auto before = motor_rows.find(points[i - 1].cycle), after = motor_rows.find(points[i].cycle + 5);
      if (before != motor_rows.end() && after != motor_rows.end())
        sw.fallback = motor.unsigned_integer(after->second, fb_col) > motor.unsigned_integer(before->second, fb_col);
      a.switches.push_back(sw);
    }
    begin = i;
  }

  a.commands_rejected = last_value(&motor, "commands_rejected_total");
  a.fallbacks = last_value(&motor, "fallbacks_total");
  if (const Table* status = rec.find("cdcr/system_status"); status != nullptr && status->rows() > 0) {
    const std::size_t last = status->rows() - 1;
    a.controller_inputs_rejected = status->unsigned_integer(last, status->column("controller_inputs_rejected_total"));
    // "id:health:misses id:health:misses ..."
    const std::string& table = status->text(last, status->column("services"));
    std::size_t pos = 0;
    while (pos < table.size()) {
      const std::size_t end = std::min(table.find(' ', pos), table.size());
      const std::string entry = table.substr(pos, end - pos);
      const std::size_t c1 = entry.find(':'), c2 = entry.rfind(':');
      if (c1 != std::string::npos && c2 != c1) {
        const std::uint64_t id = std::stoull(entry.substr(0, c1));
        static const std::map<std::uint64_t, std::string> services{
            {msg::SERVICE_ID_PLANT, "plant"}, {msg::SERVICE_ID_MOTOR_BRIDGE, "motor_bridge"},
            {msg::SERVICE_ID_IMU_ESTIMATOR, "imu_estimator"}, {msg::SERVICE_ID_SUPERVISOR, "supervisor"},
            {msg::SERVICE_ID_RECORDER, "recorder"}};
        const auto s = services.find(id);
        a.deadline_misses[s != services.end() ? s->second : name_of(id)] = std::stoull(entry.substr(c2 + 1));
      }
      pos = end + 1;
    }
  }
  return a;
}

void print_recording_report(std::ostream& os, const RecordingAnalysis& a) {
  os << fmt::format("Distributed run: {} tracked cycles ({}), scored against the plant's true tip\n",
                    a.track_cycles, a.trajectory);
  os << fmt::format("  {:<14} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9} {:>10}\n", "controller", "from (s)", "to (s)",
                    "cycles", "mean (cm)", "peak (cm)", "RMS (cm)", "TV (N)");
  auto row = [&](const RecordedSegment& s) {
    os << fmt::format("  {:<14} {:>9.3f} {:>9.3f} {:>9} {:>10.4f} {:>10.4f} {:>9.4f} {:>10.1f}\n", s.controller,
                      s.t_start_s, s.t_end_s, s.last_cycle - s.first_cycle + 1, s.metrics.mean_abs_error_cm,
                      s.metrics.peak_error_cm, s.metrics.rms_error_cm, s.metrics.control_tv_N);
  };
  for (const auto& s : a.segments) row(s);
  if (a.segments.size() > 1) row(a.whole_track);
  for (const auto& sw : a.switches)
    os << fmt::format("  {} at cycle {}: {} -> {}; command jump {:.3f} N; peak error {:.3f} cm before, {:.3f} cm after\n",
                      sw.fallback ? "fallback" : "switch", sw.cycle, sw.from, sw.to, sw.tension_jump_N,
                      sw.error_before_cm, sw.error_after_cm);
  if (std::isfinite(a.feedback_mean_error_cm))
    os << fmt::format("  feedback: {}; its mean error against the true tip {:.4f} cm, the estimate's {}\n",
                      a.feedback_collocated ? "collocated (encoders + slow correction)" : "the tip estimate itself",
                      a.feedback_mean_error_cm,
                      std::isfinite(a.estimate_mean_error_cm) ? fmt::format("{:.4f} cm", a.estimate_mean_error_cm)
                                                              : std::string("not recorded"));
  os << fmt::format("  cycles without a controller's command while tracking: {} (missing samples: {})\n",
                    a.cycles_without_command, a.cycles_missing);
  std::string misses;
  for (const auto& [service, n] : a.deadline_misses) misses += fmt::format("{}{} {}", misses.empty() ? "" : ", ", service, n);
  os << fmt::format("  QoS deadline misses (supervisor's health table; wall clock only, lockstep watches none): {}\n",
                    misses.empty() ? "not recorded" : misses);
  os << fmt::format("  bridge: {} rogue commands rejected, {} fallbacks; controllers: {} inputs rejected\n",
                    a.commands_rejected, a.fallbacks, a.controller_inputs_rejected);
  if (!a.recorder_summary.empty()) os << "  recorder: " << a.recorder_summary << "\n";
}

void write_recording_json(const std::filesystem::path& file, const RecordingAnalysis& a) {
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  auto seg = [&](const RecordedSegment& s) {
    return nlohmann::json{{"controller", s.controller}, {"first_cycle", s.first_cycle}, {"last_cycle", s.last_cycle},
                          {"t_start_s", s.t_start_s}, {"t_end_s", s.t_end_s},
                          {"mean_abs_error_cm", num(s.metrics.mean_abs_error_cm)},
                          {"peak_error_cm", num(s.metrics.peak_error_cm)}, {"rms_error_cm", num(s.metrics.rms_error_cm)},
                          {"control_tv", num(s.metrics.control_tv_N)}};
  };
  nlohmann::json j;
  j["track_cycles"] = a.track_cycles;
  j["track"] = seg(a.whole_track);
  j["segments"] = nlohmann::json::array();
  for (const auto& s : a.segments) j["segments"].push_back(seg(s));
  j["switches"] = nlohmann::json::array();
  for (const auto& sw : a.switches)
    j["switches"].push_back({{"cycle", sw.cycle}, {"from", sw.from}, {"to", sw.to}, {"fallback", sw.fallback},
                             {"tension_jump_N", num(sw.tension_jump_N)}, {"error_before_cm", num(sw.error_before_cm)},
                             {"error_after_cm", num(sw.error_after_cm)}});
  j["feedback_collocated"] = a.feedback_collocated;
  j["feedback_mean_error_cm"] = num(a.feedback_mean_error_cm);
  j["estimate_mean_error_cm"] = num(a.estimate_mean_error_cm);
  j["cycles_without_command"] = a.cycles_without_command;
  j["cycles_missing"] = a.cycles_missing;
  j["commands_rejected"] = a.commands_rejected;
  j["fallbacks"] = a.fallbacks;
  j["controller_inputs_rejected"] = a.controller_inputs_rejected;
  j["deadline_misses"] = a.deadline_misses;
  j["recorder"] = a.recorder_summary;
  std::ofstream out(file);
  out << j.dump(2) << "\n";
  if (!out) throw std::runtime_error(fmt::format("cannot write {}", file.string()));
}

void write_recording_figures(const std::filesystem::path& dir, const RecordingAnalysis& a) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("--out {}: {}", dir.string(), ec.message()));
  const std::string base = "recorded_run";
  write_series_csv(dir / (base + ".csv"), a.samples);
  // One curve per segment, coloured by its controller; a marker where the applied controller changed.
  std::vector<FigureCurve> curves;
  std::vector<FigureMarker> markers;
  for (std::size_t i = 0; i < a.segments.size(); ++i) {
    const RecordedSegment& s = a.segments[i];
    FigureCurve c{s.controller, base + ".csv", std::string(controller_colour(s.controller))};
    c.t_from_s = s.t_start_s - 1e-9;
    if (i + 1 < a.segments.size()) c.t_to_s = a.segments[i + 1].t_start_s - 1e-9;
    curves.push_back(std::move(c));
    if (i == 0) continue;
    const RecordedSwitch* sw = i - 1 < a.switches.size() ? &a.switches[i - 1] : nullptr;
    const bool fallback = sw != nullptr && sw->fallback;
    markers.push_back({s.t_start_s, fmt::format("{} {} -> {}", fallback ? "fallback" : "switch",
                                                a.segments[i - 1].controller, s.controller)});
  }
  const std::string feedback = !std::isfinite(a.feedback_mean_error_cm) ? "feedback not recorded"
                               : a.feedback_collocated ? "collocated feedback (encoders + slow correction)"
                                                       : "tip-estimate feedback";
  write_figures(dir, base, fmt::format("recorded run, {}", feedback), curves, markers);
}

}  // namespace cdcr::study
