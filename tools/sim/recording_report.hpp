#pragma once
/// @file
/// cdcr-sim --recording: the tables of a distributed run, from cdcr-recorder's file. The tracking
/// error is the reference minus the plant's true tip of the same cycle; the scored part is the last
/// run's SEGMENT_TRACK (the approach is set-up, as the offline warm-up), split where the controller
/// whose commands the motor bridge applied changes (a switch or a fallback).

#include <cstdint>
#include <filesystem>
#include <map>
#include <ostream>
#include <string>
#include <vector>

#include "recorder/recording.hpp"
#include "tools/sim/closed_loop.hpp"

namespace cdcr::study {

/// Consecutive tracked cycles with one applied controller (or the bridge's failsafe).
struct RecordedSegment {
  std::string controller;          ///< controller name, or "failsafe" when the bridge commanded itself
  std::uint64_t first_cycle = 0, last_cycle = 0;
  double t_start_s = 0, t_end_s = 0;   ///< trajectory time
  TrackingMetrics metrics;
};

/// A change of the applied controller during tracking.
struct RecordedSwitch {
  std::uint64_t cycle = 0;         ///< first cycle of the new controller's commands
  std::string from, to;
  bool fallback = false;           ///< the bridge fell back (the active controller went silent)
  double tension_jump_N = 0;       ///< max over cables of |T(cycle) - T(cycle - 1)|, applied tensions
  double error_before_cm = 0;      ///< peak error over the 200 cycles before
  double error_after_cm = 0;       ///< peak error over the 200 cycles from the switch on
};

struct RecordingAnalysis {
  std::string trajectory;          ///< "track" segment of trajectory_id N
  std::vector<RecordedSegment> segments;
  RecordedSegment whole_track;     ///< all tracked cycles together
  std::vector<RecordedSwitch> switches;
  std::uint64_t track_cycles = 0;
  std::uint64_t cycles_without_command = 0;   ///< tracked cycles the bridge did not apply a controller's command
  std::uint64_t cycles_missing = 0;           ///< tracked cycles with no ground truth, torque or reference sample
  std::uint64_t commands_rejected = 0;        ///< bridge: rogue cable commands refused (whole recording)
  std::uint64_t fallbacks = 0;                ///< bridge fallbacks (whole recording)
  std::uint64_t controller_inputs_rejected = 0;  ///< sum over controllers (rogue references, ...)
  std::map<std::string, std::uint64_t> deadline_misses;   ///< per service, from the last system status
  std::string recorder_summary;               ///< the recorder's end line (samples, sequence gaps)
  /// What the controllers closed their loop on, from cdcr/tip_state over the tracked cycles: its
  /// p_WT_m (the control feedback) and p_tip_estimate_WT_m (the physical tip's estimate) against the
  /// true tip; NaN without tip_state (or, for the estimate, in a recording made before the field).
  double feedback_mean_error_cm = 0;
  double estimate_mean_error_cm = 0;
  bool feedback_collocated = false;           ///< the feedback differed from the estimate somewhere
  std::vector<Sample> samples;                ///< per tracked cycle, for the figures
};

/// Throws std::invalid_argument if the recording holds no tracked cycle (no `run` happened) or lacks a
/// topic the tables need.
RecordingAnalysis analyse_recording(const recording::Recording& recording, double convergence_band_cm);

void print_recording_report(std::ostream& os, const RecordingAnalysis& analysis);
void write_recording_json(const std::filesystem::path& file, const RecordingAnalysis& analysis);
/// CSV + PNG figures of the tracked part (3-D path, error, tensions), as the offline --out.
void write_recording_figures(const std::filesystem::path& dir, const RecordingAnalysis& analysis);

}  // namespace cdcr::study
