#pragma once
/// @file
/// The recording file of a distributed run: what cdcr-recorder writes and cdcr-sim --recording reads.
///
/// Format (text, one sample per line, greppable and diff-able):
///   # cdcr recording v1
///   #columns <topic>,<column>,<column>,...     once per topic, before its first sample
///   <topic>,<value>,<value>,...                one line per sample, in the order received
///   # end <free text summary>
/// Values: integers exactly, doubles with 17 significant digits, char arrays as text with ',' and
/// newlines replaced by ';' and ' '. Column names are the IDL field names; arrays are flattened with
/// an index suffix (p_WT_m_0, p_WT_m_1, ...), nested structs with a dot (header.cycle).

#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "idl/cdcr_msgs.h"

namespace cdcr::recording {

/// The topics a recording holds, in the order of this list.
inline constexpr std::string_view kRecordedTopics[] = {
    "sim/ground_truth", "rig/motor_torque_cmd", "cdcr/tip_state",     "cdcr/motor_state",
    "cdcr/reference",   "cdcr/cable_cmd",       "cdcr/controller_status", "cdcr/active_controller",
    "cdcr/system_status"};

/// The column names of a topic's rows (without the leading topic field).
std::vector<std::string> columns(const msg::GroundTruth&);
std::vector<std::string> columns(const msg::MotorTorqueCmd&);
std::vector<std::string> columns(const msg::TipState&);
std::vector<std::string> columns(const msg::MotorState&);
std::vector<std::string> columns(const msg::Reference&);
std::vector<std::string> columns(const msg::CableCmd&);
std::vector<std::string> columns(const msg::ControllerStatus&);
std::vector<std::string> columns(const msg::ActiveController&);
std::vector<std::string> columns(const msg::SystemStatus&);

/// Appends the sample's values (comma-separated, no topic, no newline) to `line`.
void append_row(std::string& line, const msg::GroundTruth& s);
void append_row(std::string& line, const msg::MotorTorqueCmd& s);
void append_row(std::string& line, const msg::TipState& s);
void append_row(std::string& line, const msg::MotorState& s);
void append_row(std::string& line, const msg::Reference& s);
void append_row(std::string& line, const msg::CableCmd& s);
void append_row(std::string& line, const msg::ControllerStatus& s);
void append_row(std::string& line, const msg::ActiveController& s);
void append_row(std::string& line, const msg::SystemStatus& s);

/// One topic's samples as read back: cells as text, numbers on demand.
class Table {
 public:
  Table() = default;
  explicit Table(std::vector<std::string> columns);
  /// Index of a column; throws std::invalid_argument naming the topic's columns if absent.
  std::size_t column(std::string_view name) const;
  bool has_column(std::string_view name) const noexcept;
  std::size_t rows() const noexcept { return cells_.size(); }
  const std::string& text(std::size_t row, std::size_t col) const { return cells_.at(row).at(col); }
  /// The cell as a number; throws std::invalid_argument naming the row and column if it is not one.
  double number(std::size_t row, std::size_t col) const;
  std::uint64_t unsigned_integer(std::size_t row, std::size_t col) const;
  void add_row(std::vector<std::string> row) { cells_.push_back(std::move(row)); }
  const std::vector<std::string>& column_names() const noexcept { return columns_; }

 private:
  std::vector<std::string> columns_;
  std::vector<std::vector<std::string>> cells_;
};

/// The MCAP Metadata record that carries the recorder's end summary (the text format's "# end").
inline constexpr std::string_view kMcapEndMetadata = "cdcr_recorder";

/// A whole recording: one table per topic that appeared.
struct Recording {
  std::map<std::string, Table, std::less<>> topics;
  std::string end_summary;   ///< text after "# end", empty if the recorder did not finish cleanly
  const Table* find(std::string_view topic) const;
};

/// Reads a recording, text or MCAP (told apart by the MCAP magic). Throws std::runtime_error naming
/// the file and line for a malformed line (a row before its #columns, a wrong number of cells, an
/// unknown header line), or, for MCAP, the byte (mcap::read_file) or the message that does not decode
/// as its topic's type. MCAP rows are the same cells the text format would hold.
Recording read_recording(const std::filesystem::path& file);

/// Calls `line` with every line of the recording in the text format, whichever format the file is
/// in: a text file's lines as they are; an MCAP file's messages decoded and rendered as the text
/// recorder writes them (the header line, a topic's #columns before its first row, the rows in the
/// file's order, the end line), so an MCAP recording exports to the text file a text recorder would
/// have written of the same samples. Streams the rows (an MCAP file's messages are held once).
/// Throws as read_recording.
void for_each_text_line(const std::filesystem::path& file, const std::function<void(std::string_view)>& line);

/// Writes `file` (text or MCAP) to `out` in the text format (for_each_text_line). Throws
/// std::invalid_argument if `out` is `file` itself, std::runtime_error naming the file that cannot be
/// read or written.
void export_text(const std::filesystem::path& file, const std::filesystem::path& out);

/// Writes `file` (text or MCAP) as one CSV file per topic into `dir` (created if missing):
/// `<topic with / as _>.csv`, a header row of the column names, then the rows, streamed. Numbers as
/// they are; a text cell quoted (RFC 4180) if it holds a quote, and with a leading ' if it starts as a
/// spreadsheet formula would (= + - @). Returns the files written; throws as export_text.
std::vector<std::filesystem::path> export_csv(const std::filesystem::path& file, const std::filesystem::path& dir);

}  // namespace cdcr::recording
