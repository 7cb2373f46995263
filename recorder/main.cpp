// cdcr-recorder: writes every cdcr/* topic, the motor torque commands and the ground truth to a file
// (MCAP or text rows) that `cdcr-sim --recording FILE` turns into the study's tables and figures.
#include <string>

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include "config/cli_checks.hpp"
#include "recorder/recorder.hpp"
#include "services/stop_signals.hpp"

int main(int argc, char** argv) {
  using namespace cdcr;
  std::string out = "cdcr_recording.mcap";
  std::string format;
  double duration_s = 0;
  CLI::App app{"Records the distributed system's topics to a file for cdcr-sim --recording.", "cdcr-recorder"};
  app.add_option("--out,-o", out, "recording file to write (replaced if it exists)")->capture_default_str();
  app.add_option("--format", format,
                 "mcap (Foxglove, PlotJuggler, rosbag2: the samples' CDR bytes, the IDL as omgidl schemas, zstd "
                 "chunks) or text (rows, recording.hpp); default: mcap for a .mcap file, else text")
      ->check(CLI::IsMember({"text", "mcap"}));
  app.add_option("--duration-s", duration_s, "stop after this much wall time (0: until SIGINT/SIGTERM)")
      ->capture_default_str()
      ->check(cdcr::cli::kNonNegative);
  const auto body = [&](const dds::NodeOptions& node) {
    dds::setup_logging("recorder", node.log_level);
    const dds::Participant participant = dds::make_participant(node);
    recording::Recorder recorder(participant, out, recording::format_for(format, out));
    dds::StopOnSignals stop(recorder.loop());
    spdlog::info("recording domain {} to {}", node.domain_id, out);
    recorder.run(duration_s);
    return cdcr::exit_code::kOk;
  };
  return dds::service_main(app, argc, argv, "cdcr-recorder", body, dds::ConfigFile::kNone);   // nothing to configure
}
