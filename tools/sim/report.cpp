#include "tools/sim/report.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <map>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>
#include <fmt/ostream.h>
#include <nlohmann/json.hpp>

namespace cdcr::study {
namespace {

std::string group_name(const RunSpec& s) {
  return fmt::format("{}_{}_{}_{}{}", std::filesystem::path(s.trajectory).stem().string(), s.condition_name(),
                     s.feedback_name(), s.rate_name(), s.plant == PlantKind::kNominal ? "_nominal" : "");
}
// The plant last: a study on one plant keeps the order it always had.
using GroupKey = std::tuple<std::string, bool, int, double, int>;
GroupKey group_key(const RunSpec& s) {
  return {s.trajectory, !s.water, static_cast<int>(s.feedback), -s.period_s, static_cast<int>(s.plant)};
}

std::map<GroupKey, std::vector<const RunResult*>> by_group(std::span<const RunResult> results) {
  std::map<GroupKey, std::vector<const RunResult*>> groups;
  for (const RunResult& r : results) groups[group_key(r.spec)].push_back(&r);
  return groups;
}

/// A non-finite figure prints as `missing`, except the convergence time, whose NaN means `never`.
std::string fmt_num(double v, int precision, const char* non_finite = "missing") {
  return std::isfinite(v) ? fmt::format("{:.{}f}", v, precision) : std::string(non_finite);
}

}  // namespace

void print_tables(std::ostream& os, std::span<const RunResult> results) {
  for (const auto& [key, runs] : by_group(results)) {
    const RunSpec& s = runs.front()->spec;
    const std::string traj = s.trajectory == "circle" ? "Table I: circle (eq. 35)"
                             : s.trajectory == "spiral" ? "Table II: spiral (eq. 36)"
                                                        : "trajectory " + s.trajectory;
    fmt::print(os, "\n{} | {} | {} feedback | control period {:g} s{}\n", traj, s.condition_name(), s.feedback_name(),
               s.period_s, s.plant == PlantKind::kNominal ? " | nominal plant" : "");
    fmt::print(os, "  {:<28}", "metric");
    for (const RunResult* r : runs) fmt::print(os, "{:>13}", r->spec.controller);
    fmt::print(os, "\n");
    auto row = [&](const char* name, auto get, int precision, const char* non_finite = "missing") {
      fmt::print(os, "  {:<28}", name);
      for (const RunResult* r : runs) fmt::print(os, "{:>13}", fmt_num(get(*r), precision, non_finite));
      fmt::print(os, "\n");
    };
    row("mean abs error (cm)", [](const RunResult& r) { return r.metrics.mean_abs_error_cm; }, 4);
    row("peak error (cm)", [](const RunResult& r) { return r.metrics.peak_error_cm; }, 4);
    row("variance (cm^2)", [](const RunResult& r) { return r.metrics.variance_cm2; }, 5);
    row("RMS error (cm)", [](const RunResult& r) { return r.metrics.rms_error_cm; }, 4);
    row("convergence time (s)", [](const RunResult& r) { return r.metrics.convergence_time_s; }, 3, "never");
    row("band reached at (s)", [](const RunResult& r) { return r.metrics.band_reached_s; }, 3, "never");
    row("mean after convergence (cm)", [](const RunResult& r) { return r.metrics.converged_mean_error_cm; }, 4, "never");
    row("peak after convergence (cm)", [](const RunResult& r) { return r.metrics.converged_peak_error_cm; }, 4, "never");
    row("error at start (cm)", [](const RunResult& r) { return r.metrics.start_error_cm; }, 4);
    row("control TV (N)", [](const RunResult& r) { return r.metrics.control_tv_N; }, 1);
    row("saturated updates", [](const RunResult& r) { return static_cast<double>(r.saturated_updates); }, 0);
    row("max torque (N m)", [](const RunResult& r) { return r.max_torque_Nm; }, 3);
    bool any_diverged = false;
    for (const RunResult* r : runs) any_diverged |= r->diverged;
    if (any_diverged) {
      fmt::print(os, "  {:<28}", "plant diverged at (s)");
      for (const RunResult* r : runs) fmt::print(os, "{:>13}", r->diverged ? fmt::format("{:.3f}", r->diverged_at_s) : "-");
      fmt::print(os, "\n");
    }
    row("feedback error (cm)", [](const RunResult& r) { return r.feedback_mean_error_cm; }, 4);
    if (s.feedback == Feedback::kEstimate) {
      row("EKF mean error (cm)", [](const RunResult& r) { return r.ekf_mean_error_cm; }, 4);
      row("EKF peak error (cm)", [](const RunResult& r) { return r.ekf_peak_error_cm; }, 4);
    }
  }
}

double paper_mean_error_cm(std::string_view trajectory, std::string_view controller) noexcept {
  // Tables I (circle, eq. 35) and II (spiral, eq. 36): absolute average tracking error, cm.
  struct Entry {
    const char* trajectory;
    const char* controller;
    double mean_cm;
  };
  static constexpr Entry kPaper[] = {{"circle", "ann-fnitsmc", 0.1093}, {"circle", "fnitsmc", 0.1437},
                                     {"circle", "tsmc", 0.1846},        {"spiral", "ann-fnitsmc", 0.1119},
                                     {"spiral", "fnitsmc", 0.1201},     {"spiral", "tsmc", 0.1795}};
  for (const Entry& e : kPaper)
    if (trajectory == e.trajectory && controller == e.controller) return e.mean_cm;
  return std::nan("");
}

void print_paper_comparison(std::ostream& os, std::span<const RunResult> results) {
  // One block per setting; in it one line per trajectory for the paper and for us, and our deviation.
  using Setting = std::tuple<int, bool, int, double>;  // plant, air first, feedback, period (0.05 s first)
  std::map<Setting, std::vector<const RunResult*>> settings;
  for (const RunResult& r : results)
    if (std::isfinite(paper_mean_error_cm(r.spec.trajectory, r.spec.controller)))
      settings[{static_cast<int>(r.spec.plant), r.spec.water, static_cast<int>(r.spec.feedback), -r.spec.period_s}]
          .push_back(&r);
  static constexpr const char* kControllers[] = {"ann-fnitsmc", "fnitsmc", "tsmc"};
  for (const auto& [setting, runs] : settings) {
    const RunSpec& s = runs.front()->spec;
    const bool papers = !s.water && s.feedback == Feedback::kTruth && std::abs(s.period_s - 0.05) < 1e-12;
    fmt::print(os, "\nPaper's Tables I-II beside ours: mean abs error (cm) | {} plant | {} | {} feedback | control period {:g} s | {}\n",
               s.plant_name(), s.condition_name(), s.feedback_name(), s.period_s,
               papers ? "the paper's setting" : "not the paper's setting (air, truth, 0.05 s)");
    fmt::print(os, "  {:<28}", "trajectory");
    for (const char* c : kControllers) fmt::print(os, "{:>13}", c);
    fmt::print(os, "\n");
    for (const char* trajectory : {"circle", "spiral"}) {
      std::map<std::string_view, const RunResult*> ours;
      for (const RunResult* r : runs)
        if (r->spec.trajectory == trajectory) ours[r->spec.controller] = r;
      if (ours.empty()) continue;
      fmt::print(os, "  {:<28}", fmt::format("{}, paper", trajectory));
      for (const char* c : kControllers) fmt::print(os, "{:>13.4f}", paper_mean_error_cm(trajectory, c));
      fmt::print(os, "\n");
      auto line = [&](const std::string& name, auto cell) {
        fmt::print(os, "  {:<28}", name);
        for (const char* c : kControllers) fmt::print(os, "{:>13}", ours.contains(c) ? cell(c, *ours[c]) : "-");
        fmt::print(os, "\n");
      };
      line(fmt::format("{}, ours", trajectory),
           [](const char*, const RunResult& r) { return fmt_num(r.metrics.mean_abs_error_cm, 4); });
      line(fmt::format("{}, ours vs paper", trajectory), [&](const char* c, const RunResult& r) {
        const double rel = r.metrics.mean_abs_error_cm / paper_mean_error_cm(trajectory, c) - 1.0;
        return std::isfinite(rel) ? fmt::format("{:+.1f} %", 100.0 * rel) : std::string("missing");
      });
    }
  }
}

std::vector<EstimationComparison> run_estimation_comparison() {
  return {{"varying_frequency", run_estimation_study(StudySignal::kVaryingFrequency)},
          {"varying_amplitude", run_estimation_study(StudySignal::kVaryingAmplitude)}};
}

void print_estimation(std::ostream& os, std::span<const EstimationComparison> runs) {
  fmt::print(os, "\nRBF vs BPNN online estimation (section 4.1, Figs. 4-5): 95th percentile of |error| after warm-up\n");
  fmt::print(os, "  {:<20}{:>12}{:>12}\n", "signal", "RBF band", "BPNN band");
  for (const auto& r : runs) fmt::print(os, "  {:<20}{:>12.4f}{:>12.4f}\n", r.signal, r.result.rbf_band, r.result.bpnn_band);
}

void write_estimation_figures(const std::filesystem::path& dir, std::span<const EstimationComparison> runs) {
  for (const auto& r : runs) {
    const std::string base = fmt::format("estimation_{}", r.signal);
    std::ofstream csv(dir / (base + ".csv"));
    if (!csv) throw std::runtime_error(fmt::format("--out {}: cannot write {}.csv", dir.string(), base));
    csv << "t_s,truth,rbf,bpnn,rbf_error,bpnn_error\n";
    const auto& e = r.result;
    for (std::size_t k = 0; k < e.t_s.size(); ++k)
      fmt::print(csv, "{:.3f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", e.t_s[k], e.truth[k], e.rbf_estimate[k],
                 e.bpnn_estimate[k], e.truth[k] - e.rbf_estimate[k], e.truth[k] - e.bpnn_estimate[k]);
    csv.close();
    const std::filesystem::path script = dir / (base + ".gp");
    std::ofstream gp(script);
    // RBF in ANN-FNITSMC's colour (it is that controller's network), BPNN brown, in both panels.
    fmt::print(gp, "set datafile separator ','\nset terminal pngcairo size 1000,700 noenhanced\ncd {}\n"
                   "set output '{}.png'\nset multiplot layout 2,1 title 'RBF vs BPNN online estimation, test signal {}'\n"
                   "set grid\nset key outside right top\nset xlabel 't (s)'\n"
                   "set ylabel 'f(t) (the test signal, dimensionless)'\n"
                   "plot '{}.csv' using 1:2 with lines lw 2 lc rgb 'black' title 'truth', '' using 1:3 with lines lc rgb "
                   "'{}' title 'RBF', '' using 1:4 with lines lc rgb '#8c564b' title 'BPNN'\n"
                   "set ylabel 'estimation error (dimensionless)'\n"
                   "plot '{}.csv' using 1:5 with lines lc rgb '{}' title 'RBF', '' using 1:6 with lines lc rgb '#8c564b' "
                   "title 'BPNN'\nunset multiplot\n",
               gp_quote(dir.string()), base, r.signal, base, controller_colour("ann-fnitsmc"), base,
               controller_colour("ann-fnitsmc"));
    gp.close();
    run_gnuplot(script);
  }
}

void write_json(const std::filesystem::path& file, std::span<const RunResult> results,
                std::span<const EstimationComparison> estimation) {
  nlohmann::json runs = nlohmann::json::array();
  auto num = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  for (const RunResult& r : results) {
    nlohmann::json j{{"controller", r.spec.controller},
                     {"trajectory", r.spec.trajectory},
                     {"condition", r.spec.condition_name()},
                     {"feedback", r.spec.feedback_name()},
                     {"plant", r.spec.plant_name()},
                     {"period_s", r.spec.period_s},
                     {"mean_abs_error_cm", r.metrics.mean_abs_error_cm},
                     {"peak_error_cm", r.metrics.peak_error_cm},
                     {"variance_cm2", r.metrics.variance_cm2},
                     {"rms_error_cm", r.metrics.rms_error_cm},
                     {"convergence_time_s", num(r.metrics.convergence_time_s)},
                     {"band_reached_s", num(r.metrics.band_reached_s)},
                     {"converged_mean_error_cm", num(r.metrics.converged_mean_error_cm)},
                     {"converged_peak_error_cm", num(r.metrics.converged_peak_error_cm)},
                     {"start_error_cm", r.metrics.start_error_cm},
                     {"feedback_mean_error_cm", r.feedback_mean_error_cm},
                     {"control_tv", r.metrics.control_tv_N},
                     {"saturated_updates", r.saturated_updates},
                     {"torque_clamps", r.torque_clamps},
                     {"max_torque_Nm", r.max_torque_Nm},
                     {"diverged", r.diverged}};
    if (r.diverged) j["diverged_at_s"] = r.diverged_at_s;
    if (r.spec.feedback == Feedback::kEstimate) {
      j["ekf_mean_error_cm"] = r.ekf_mean_error_cm;
      j["ekf_peak_error_cm"] = r.ekf_peak_error_cm;
    }
    runs.push_back(std::move(j));
  }
  std::ofstream out(file);
  if (!out) throw std::runtime_error(fmt::format("--json {}: cannot open for writing", file.string()));
  nlohmann::json est = nlohmann::json::array();
  for (const auto& e : estimation)
    est.push_back({{"signal", e.signal}, {"rbf_band", e.result.rbf_band}, {"bpnn_band", e.result.bpnn_band}});
  out << nlohmann::json{{"runs", runs}, {"estimation", est}}.dump(2) << "\n";
  if (!out) throw std::runtime_error(fmt::format("--json {}: write failed", file.string()));
}

void run_gnuplot(const std::filesystem::path& script) {
  // POSIX shell single quotes: ' becomes '\''.
  const auto sh = [](const std::string& text) {
    std::string out = "'";
    for (const char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return out + "'";
  };
  const std::string cmd = fmt::format("gnuplot {} 2>{}", sh(script.string()), sh(script.string() + ".log"));
  const int rc = std::system(cmd.c_str());
  if (rc != 0)
    throw std::runtime_error(fmt::format("gnuplot failed on {} (exit {}; see {}.log; tools/setup.sh installs gnuplot)",
                                         script.string(), rc, script.string()));
}

void write_series_csv(const std::filesystem::path& file, std::span<const Sample> samples) {
  std::ofstream csv(file);
  if (!csv) throw std::runtime_error(fmt::format("--out: cannot write {}", file.string()));
  csv << "t_s,xd_cm,yd_cm,zd_cm,x_cm,y_cm,z_cm,xfb_cm,yfb_cm,zfb_cm,error_cm,"
         "T0cmd_N,T1cmd_N,T2cmd_N,T3cmd_N,T0_N,T1_N,T2_N,T3_N,Fx_N,Fy_N,Fz_N,NNx_N,NNy_N,NNz_N\n";
  for (const Sample& s : samples) {
    const Vec3 d = s.p_des_m * kCmPerM, p = s.p_true_m * kCmPerM, f = s.p_feedback_m * kCmPerM;
    fmt::print(csv, "{:.4f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},", s.t_s, d.x(), d.y(),
               d.z(), p.x(), p.y(), p.z(), f.x(), f.y(), f.z(), (d - p).norm());
    fmt::print(csv, "{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},{:.4f},", s.tension_cmd_N(0), s.tension_cmd_N(1),
               s.tension_cmd_N(2), s.tension_cmd_N(3), s.tension_true_N(0), s.tension_true_N(1), s.tension_true_N(2),
               s.tension_true_N(3));
    fmt::print(csv, "{:.5f},{:.5f},{:.5f},{:.5f},{:.5f},{:.5f}\n", s.task_force_N.x(), s.task_force_N.y(),
               s.task_force_N.z(), s.nn_estimate_N.x(), s.nn_estimate_N.y(), s.nn_estimate_N.z());
  }
  if (!csv) throw std::runtime_error(fmt::format("--out: writing {} failed", file.string()));
}

void write_series_and_figures(const std::filesystem::path& dir, std::span<const RunResult> results) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw std::runtime_error(fmt::format("--out {}: {}", dir.string(), ec.message()));
  for (const auto& [key, runs] : by_group(results)) {
    const std::string group = group_name(runs.front()->spec);
    std::vector<std::pair<std::string, std::string>> csvs;  // controller, file name
    for (const RunResult* r : runs) {
      if (r->samples.empty()) continue;
      const std::string name = fmt::format("{}_{}.csv", group, r->spec.controller);
      write_series_csv(dir / name, r->samples);
      csvs.emplace_back(r->spec.controller, name);
    }
    if (csvs.empty()) continue;
    std::vector<FigureCurve> curves;
    for (const auto& [controller, file] : csvs)
      curves.push_back({controller, file, std::string(controller_colour(controller))});
    const RunSpec& spec = runs.front()->spec;
    const std::string title =
        fmt::format("{}, {}, {} feedback, {}{}", std::filesystem::path(spec.trajectory).stem().string(),
                    spec.condition_name(), spec.feedback_name(), spec.rate_name(),
                    spec.plant == PlantKind::kNominal ? ", nominal plant" : "");
    write_figures(dir, group, title, curves, {});
  }
}

std::string_view controller_colour(std::string_view c) noexcept {
  // Matplotlib's tab10 blue, orange, green and purple.
  if (c.starts_with("ann")) return "#2ca02c";
  if (c.starts_with("fnitsmc")) return "#ff7f0e";
  if (c.starts_with("tsmc")) return "#1f77b4";
  if (c.starts_with("pid")) return "#9467bd";
  return "#7f7f7f";
}

std::string gp_quote(std::string_view text) {
  std::string out = "'";
  for (const char c : text) {
    if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) continue;
    if (c == '\'') out += "''";
    else out += c;
  }
  return out + "'";
}

void write_figures(const std::filesystem::path& dir, const std::string& base, const std::string& title,
                   const std::vector<FigureCurve>& curves, const std::vector<FigureMarker>& markers) {
  if (curves.empty()) return;
  const std::filesystem::path script = dir / (base + ".gp");
  std::ofstream gp(script);
  if (!gp) throw std::runtime_error(fmt::format("--out {}: cannot write {}.gp", dir.string(), base));
  // Every text from outside (a folder, a file or controller name, a title) goes in through gp_quote.
  fmt::print(gp, "set datafile separator ','\nset grid\nset terminal pngcairo size 1400,650 noenhanced\ncd {}\n",
             gp_quote(dir.string()));
  // A column, or nothing outside the curve's time window (1/0 leaves a gap).
  const auto col = [](const FigureCurve& c, int column) {
    const bool from = c.t_from_s > -1e299, to = c.t_to_s < 1e299;
    if (!from && !to) return fmt::format("{}", column);
    return fmt::format("({} && {} ? ${} : 1/0)", from ? fmt::format("$1 >= {:.9g}", c.t_from_s) : std::string("1"),
                       to ? fmt::format("$1 < {:.9g}", c.t_to_s) : std::string("1"), column);
  };
  const auto list = [&](const std::string& how, const std::vector<int>& columns, bool keyed, bool desired,
                        const std::vector<int>& desired_columns) {
    std::string s;
    if (desired) {
      s += gp_quote(curves.front().csv) + " using ";
      for (std::size_t i = 0; i < desired_columns.size(); ++i) {
        if (i > 0) s += ':';
        s += std::to_string(desired_columns[i]);
      }
      s += fmt::format(" with lines lw 2 lc rgb 'black' {}, ", keyed ? "title 'desired'" : "notitle");
    }
    for (std::size_t i = 0; i < curves.size(); ++i) {
      const FigureCurve& c = curves[i];
      s += gp_quote(c.csv) + " using ";
      for (std::size_t j = 0; j < columns.size(); ++j) {
        if (j > 0) s += ':';
        s += col(c, columns[j]);
      }
      // One legend entry per label, however many pieces it is drawn in.
      bool first = true;
      for (std::size_t k = 0; k < i; ++k) first = first && curves[k].label != c.label;
      s += fmt::format(" {} lc rgb {} {}{}", how, gp_quote(c.colour),
                       keyed && first ? "title " + gp_quote(c.label) : std::string("notitle"),
                       i + 1 < curves.size() ? ", " : "");
    }
    return s;
  };
  const auto mark = [&] {
    std::string s = "unset arrow\nunset label\n";
    for (const FigureMarker& m : markers)
      s += fmt::format("set arrow from {0:.9g}, graph 0 to {0:.9g}, graph 1 nohead dt 2 lw 1.5 lc rgb '#444444'\n"
                       "set label {1} at {0:.9g}, graph 0.97 left offset 0.5,0 font ',9'\n",
                       m.t_s, gp_quote(m.text));
    return s;
  };
  // The path: the x-y projection, equal axes, beside the 3-D view; the legend in the first panel only.
  fmt::print(gp, "set output {}\nset multiplot layout 1,2 title {}\n", gp_quote(base + "_path.png"),
             gp_quote(title + ": tip path"));
  fmt::print(gp, "set key outside right top\nset size ratio -1\nset format x '%.1f'\nset format y '%.1f'\n"
                 "set xtics rotate by 90 right\nset xlabel 'x (cm)'\nset ylabel 'y (cm)'\n"
                 "set title 'x-y projection (equal axes)'\nplot {}\n",
             list("with lines lw 1.5", {5, 6}, true, true, {2, 3}));
  fmt::print(gp, "unset key\nset size noratio\nset xtics norotate center\nset format z '%.2f'\nset view 60,30\n"
                 "set view equal xy\nset ticslevel 0\nset xlabel 'x (cm)'\nset ylabel 'y (cm)'\n"
                 "set zlabel 'z (cm)' rotate parallel\nset title '3-D (x and y equal)'\nsplot {}\n"
                 "unset multiplot\nset view noequal\nunset format\nset format x '%g'\nset format y '%g'\n",
             list("with lines lw 1.5", {5, 6, 7}, false, true, {2, 3, 4}));
  fmt::print(gp, "set terminal pngcairo size 1000,650 noenhanced\n");
  fmt::print(gp, "set output {}\nset key inside top right opaque box\n{}set title {}\nset xlabel 't (s)'\n"
                 "set ylabel 'error (cm)'\nplot {}\n",
             gp_quote(base + "_error.png"), mark(), gp_quote(title + ": tracking error |p_d - p| against the true tip"),
             list("with lines lw 1.5", {1, 11}, true, false, {}));
  fmt::print(gp, "set terminal pngcairo size 1200,800 noenhanced\nset output {}\nset multiplot layout 2,2 title {}\n",
             gp_quote(base + "_control.png"), gp_quote(title + ": cable tension commands"));
  for (int c = 0; c < kNumCables; ++c)
    fmt::print(gp, "{}set key {}\nset title 'cable {}'\nset xlabel 't (s)'\nset ylabel 'tension command (N)'\nplot {}\n",
               mark(), c == 0 ? "inside bottom left opaque box" : "off", c, list("with lines", {1, 12 + c}, c == 0, false, {}));
  fmt::print(gp, "unset multiplot\n");
  gp.close();
  if (!gp) throw std::runtime_error(fmt::format("--out {}: writing {}.gp failed", dir.string(), base));
  run_gnuplot(script);
}

}  // namespace cdcr::study
