// cdcr-sim --recording: segments, switches and counts from a synthetic recording whose numbers are
// known by construction, cross-checked against compute_metrics on the same series.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>

#include <gtest/gtest.h>
#include <unistd.h>

#include "services/node.hpp"
#include "tools/sim/recording_report.hpp"

namespace cdcr::study {
namespace {

// Real wire ids: a recorded name is used only when it is its id's (controller_id_of).
const std::uint32_t kA = dds::controller_id_of("fnitsmc-a"), kB = dds::controller_id_of("ann-b");
constexpr std::uint64_t kTrackFrom = 11, kTrackTo = 310, kSwitchAt = 161, kFailsafeCycle = 250;

double error_cm(std::uint64_t k) { return 0.5 + 0.25 * std::sin(0.05 * static_cast<double>(k)); }
Vec4 tension(std::uint64_t k) {
  const double base = 3.0 + 0.01 * static_cast<double>(k) + (k >= kSwitchAt ? 0.4 : 0.0);
  return Vec4(base, base + 1, base + 2, base + 3);
}

class Rows {
 public:
  explicit Rows(const std::filesystem::path& file) : out_(file) { out_ << "# cdcr recording v1\n"; }
  template <class T>
  void add(const std::string& topic, const T& sample) {
    if (!seen_.count(topic)) {
      out_ << "#columns " << topic;
      for (const auto& c : recording::columns(sample)) out_ << "," << c;
      out_ << "\n";
      seen_.insert(topic);
    }
    std::string line = topic + ",";
    recording::append_row(line, sample);
    out_ << line << "\n";
  }
  std::ofstream& stream() { return out_; }

 private:
  std::ofstream out_;
  std::set<std::string> seen_;
};

std::filesystem::path write_synthetic() {
  const auto file = std::filesystem::temp_directory_path() / ("cdcr_report_" + std::to_string(::getpid()) + ".csv");
  Rows rows(file);
  for (const auto& [id, name] : {std::pair{kA, "fnitsmc-a"}, std::pair{kB, "ann-b"}}) {
    msg::ControllerStatus s;
    s.controller_id(id);
    std::array<char, 32> field{};
    dds::copy_to_field(field, name);
    s.name(field);
    rows.add("cdcr/controller_status", s);
  }
  for (std::uint64_t k = 1; k <= kTrackTo + 1; ++k) {
    const double t = 0.001 * static_cast<double>(k - kTrackFrom);
    msg::GroundTruth g;
    g.header().cycle(k);
    g.p_WT_m({0.1, 0.0, 0.2 - error_cm(k) / 100.0});  // error along z only
    rows.add("sim/ground_truth", g);
    // The control feedback 1 mm beside the true tip along x, the physical tip's estimate 2 mm along y.
    msg::TipState tip;
    tip.header().cycle(k);
    tip.p_WT_m({g.p_WT_m()[0] + 0.001, g.p_WT_m()[1], g.p_WT_m()[2]});
    tip.p_tip_estimate_WT_m({g.p_WT_m()[0], g.p_WT_m()[1] + 0.002, g.p_WT_m()[2]});
    rows.add("cdcr/tip_state", tip);
    msg::Reference r;
    r.header().cycle(k);
    r.t_s(t);
    r.p_WT_m({0.1, 0.0, 0.2});
    r.trajectory_id(7);
    r.segment(k < kTrackFrom ? msg::SEGMENT_APPROACH : k <= kTrackTo ? msg::SEGMENT_TRACK : msg::SEGMENT_HOLD);
    rows.add("cdcr/reference", r);
    msg::MotorTorqueCmd c;
    c.header().cycle(k);
    c.source_controller_id(k == kFailsafeCycle ? 0 : (k >= kSwitchAt ? kB : kA));
    c.bridge_mode(k == kFailsafeCycle ? msg::BRIDGE_FAILSAFE_HOLD : msg::BRIDGE_APPLYING);
    rows.add("rig/motor_torque_cmd", c);
    msg::MotorState m;
    m.header().cycle(k);
    const Vec4 applied = tension(k - 1);  // motor_state(k) reports what was applied in k - 1
    m.applied_tension_N({applied(0), applied(1), applied(2), applied(3)});
    m.commands_rejected_total(k / 100);
    rows.add("cdcr/motor_state", m);
  }
  rows.stream() << "# end samples=1 sequence_gaps=0\n";
  return file;
}

TEST(RecordingReport, SegmentsSwitchesAndCountsFromASyntheticRun) {
  const auto file = write_synthetic();
  const RecordingAnalysis a = analyse_recording(recording::read_recording(file), 0.2);
  std::filesystem::remove(file);

  EXPECT_EQ(a.track_cycles, kTrackTo - kTrackFrom + 1);
  EXPECT_EQ(a.cycles_without_command, 1u);
  EXPECT_EQ(a.cycles_missing, 0u);
  EXPECT_EQ(a.commands_rejected, (kTrackTo + 1) / 100);
  EXPECT_TRUE(a.feedback_collocated);
  EXPECT_NEAR(a.feedback_mean_error_cm, 0.1, 1e-9);
  EXPECT_NEAR(a.estimate_mean_error_cm, 0.2, 1e-9);
  // fnitsmc-a, ann-b, failsafe (one cycle), ann-b again.
  ASSERT_EQ(a.segments.size(), 4u);
  EXPECT_EQ(a.segments[0].controller, "fnitsmc-a");
  EXPECT_EQ(a.segments[0].first_cycle, kTrackFrom);
  EXPECT_EQ(a.segments[0].last_cycle, kSwitchAt - 1);
  EXPECT_EQ(a.segments[1].controller, "ann-b");
  EXPECT_EQ(a.segments[2].controller, "failsafe");
  EXPECT_EQ(a.segments[3].last_cycle, kTrackTo);

  // The first segment's figures equal compute_metrics on the same series.
  std::vector<double> t, e;
  std::vector<Vec4> u;
  for (std::uint64_t k = kTrackFrom; k < kSwitchAt; ++k) {
    t.push_back(0.001 * static_cast<double>(k - kTrackFrom));
    e.push_back(error_cm(k));
    u.push_back(tension(k));
  }
  const TrackingMetrics expected = compute_metrics(t, e, u, 0.2);
  EXPECT_NEAR(a.segments[0].metrics.mean_abs_error_cm, expected.mean_abs_error_cm, 1e-9);
  EXPECT_NEAR(a.segments[0].metrics.peak_error_cm, expected.peak_error_cm, 1e-9);
  EXPECT_NEAR(a.segments[0].metrics.control_tv_N, expected.control_tv_N, 1e-9);

  ASSERT_EQ(a.switches.size(), 3u);
  EXPECT_EQ(a.switches[0].cycle, kSwitchAt);
  EXPECT_EQ(a.switches[0].from, "fnitsmc-a");
  EXPECT_EQ(a.switches[0].to, "ann-b");
  EXPECT_NEAR(a.switches[0].tension_jump_N, (tension(kSwitchAt) - tension(kSwitchAt - 1)).maxCoeff(), 1e-12);
  EXPECT_FALSE(a.switches[0].fallback);
}

TEST(RecordingReport, ARecordingWithoutARunIsRefused) {
  const auto file = std::filesystem::temp_directory_path() / ("cdcr_report_empty_" + std::to_string(::getpid()) + ".csv");
  {
    Rows rows(file);
    msg::Reference r;
    r.header().cycle(1);
    rows.add("cdcr/reference", r);
    rows.add("sim/ground_truth", msg::GroundTruth{});
    rows.add("rig/motor_torque_cmd", msg::MotorTorqueCmd{});
    rows.add("cdcr/motor_state", msg::MotorState{});
  }
  EXPECT_THROW(analyse_recording(recording::read_recording(file), 0.2), std::invalid_argument);
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace cdcr::study
