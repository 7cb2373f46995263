// The recording format round-trips samples exactly, and the recorder writes what DDS delivers.
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "services/controller_names.hpp"
#include "services/record_batch.hpp"
#include "recorder/idl_text.hpp"
#include "recorder/mcap.hpp"

#include "recorder/recorder.hpp"
#include "recorder/recording.hpp"
#include "tests/support/mcap_reference.hpp"

namespace cdcr::recording {
namespace {

std::filesystem::path temp_file(const char* name) {
  return std::filesystem::temp_directory_path() / (std::string(name) + "_" + std::to_string(::getpid()) + ".csv");
}

msg::MotorState motor_state(std::uint64_t cycle) {
  msg::MotorState s;
  s.header().cycle(cycle);
  s.header().stamp_ns(1234567890123456789ull + cycle);
  s.t_s(0.001 * static_cast<double>(cycle));
  s.applied_tension_N({2.0, 1.0 / 3.0, 1e-300, -0.0});
  s.applied_controller_id(0x80001234u);
  s.fallbacks_total(cycle / 2);
  return s;
}

TEST(Recording, RowsReadBackExactly) {
  const auto file = temp_file("cdcr_recording_rows");
  {
    std::ofstream out(file);
    out << "# cdcr recording v1\n#columns cdcr/motor_state";
    for (const auto& c : columns(msg::MotorState{})) out << "," << c;
    out << "\n";
    for (std::uint64_t k = 1; k <= 3; ++k) {
      std::string line = "cdcr/motor_state,";
      append_row(line, motor_state(k));
      out << line << "\n";
    }
    msg::ControllerStatus status;
    std::array<char, 32> name{};
    const std::string text = "fnitsmc,a";   // the comma must not split the cell
    for (std::size_t i = 0; i < text.size(); ++i) name[i] = text[i];
    status.name(name);
    out << "#columns cdcr/controller_status";
    for (const auto& c : columns(status)) out << "," << c;
    std::string line = "\ncdcr/controller_status,";
    append_row(line, status);
    out << line << "\n# end done\n";
  }
  const Recording r = read_recording(file);
  const Table* t = r.find("cdcr/motor_state");
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->rows(), 3u);
  for (std::size_t row = 0; row < 3; ++row) {
    const msg::MotorState expected = motor_state(row + 1);
    EXPECT_EQ(t->unsigned_integer(row, t->column("header.cycle")), expected.header().cycle());
    EXPECT_EQ(t->unsigned_integer(row, t->column("header.stamp_ns")), expected.header().stamp_ns());
    for (int i = 0; i < 4; ++i)
      EXPECT_EQ(t->number(row, t->column("applied_tension_N_" + std::to_string(i))), expected.applied_tension_N()[i]);
    EXPECT_EQ(t->unsigned_integer(row, t->column("applied_controller_id")), 0x80001234u);
  }
  const Table* s = r.find("cdcr/controller_status");
  ASSERT_NE(s, nullptr);
  EXPECT_EQ(s->text(0, s->column("name")), "fnitsmc;a");
  EXPECT_EQ(r.end_summary, "done");
  EXPECT_THROW(t->column("no_such_column"), std::invalid_argument);
  std::filesystem::remove(file);
}

TEST(Recording, MalformedLinesNameTheLine) {
  const auto file = temp_file("cdcr_recording_bad");
  {
    std::ofstream out(file);
    out << "# cdcr recording v1\n#columns cdcr/reference,a,b\ncdcr/reference,1,2\ncdcr/reference,1\n";
  }
  try {
    read_recording(file);
    FAIL() << "a short row must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find(":4:"), std::string::npos) << e.what();
  }
  {
    std::ofstream out(file);
    out << "# cdcr recording v1\ncdcr/tip_state,1,2\n";
  }
  EXPECT_THROW(read_recording(file), std::runtime_error);
  {
    std::ofstream out(file);
    out << "hello\n";
  }
  EXPECT_THROW(read_recording(file), std::runtime_error);
  EXPECT_THROW(read_recording(file.string() + ".missing"), std::runtime_error);
  std::filesystem::remove(file);
}

TEST(Recorder, WritesWhatIsPublishedAndCountsGaps) {
  const auto file = temp_file("cdcr_recorder_dds");
  constexpr std::uint32_t kDomain = 60;
  const dds::Participant recorder_side(kDomain, "cdcr_local", CDCR_QOS_FILE);
  const dds::Participant writer_side(kDomain, "cdcr_local", CDCR_QOS_FILE);
  Recorder recorder(recorder_side, file);
  // As the motor bridge writes it: the sample on its topic and, through the tap, into its batch.
  dds::RecordBatcher batcher(writer_side, msg::SERVICE_ID_MOTOR_BRIDGE);
  dds::Writer<msg::MotorState> writer(writer_side, dds::topics::kMotorState);
  dds::record_into(writer, batcher);
  std::thread thread([&] { recorder.run(0); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (batcher.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(batcher.matched_readers(), 0);
  // The writer may see the reader before the reader sees the writer; a batch written then is lost.
  // Warm-up samples (cycle 0) until one is recorded, so the series below starts on a matched pair.
  std::uint64_t seq = 0;
  while (recorder.counters().samples == 0 && std::chrono::steady_clock::now() < deadline) {
    msg::MotorState warm = motor_state(0);
    warm.header().seq(++seq);
    ASSERT_EQ(writer.write(warm), dds::Result::kOk);
    batcher.flush();
    // Long enough for a delivered batch to be counted before the next warm-up is written.
    const auto patience = std::chrono::steady_clock::now() + std::chrono::milliseconds(100);
    while (recorder.counters().samples == 0 && std::chrono::steady_clock::now() < patience)
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ASSERT_GT(recorder.counters().samples, 0u);
  const std::uint64_t warm_received = recorder.counters().samples;
  // Cycles 1..50, with the writer's seq skipping 10 numbers once (a simulated loss on the way).
  for (std::uint64_t k = 1; k <= 50; ++k) {
    msg::MotorState s = motor_state(k);
    s.header().seq(seq + (k <= 20 ? k : k + 10));
    ASSERT_EQ(writer.write(s), dds::Result::kOk);
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
  batcher.flush();
  while (recorder.counters().samples < warm_received + 50 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  recorder.loop().request_stop();
  thread.join();
  EXPECT_EQ(recorder.counters().samples, warm_received + 50);
  EXPECT_EQ(recorder.counters().sequence_gaps, 10u);
  EXPECT_EQ(recorder.counters().batch_gaps, 0u);
  const Recording r = read_recording(file);
  const Table* t = r.find("cdcr/motor_state");
  ASSERT_NE(t, nullptr);
  std::vector<std::uint64_t> cycles;
  for (std::size_t row = 0; row < t->rows(); ++row)
    if (const std::uint64_t c = t->unsigned_integer(row, t->column("header.cycle")); c > 0) cycles.push_back(c);
  ASSERT_EQ(cycles.size(), 50u);
  for (std::size_t i = 0; i < 50; ++i) EXPECT_EQ(cycles[i], i + 1);
  EXPECT_NE(r.end_summary.find("samples=" + std::to_string(warm_received + 50)), std::string::npos) << r.end_summary;
  std::filesystem::remove(file);
}

// The supervisor's latched topics in a burst (a FAULT, a restated decision after forged e-stops: the
// attack test saw one status sample lost): each is recorded, none overwritten before it was taken.
TEST(Recorder, ABurstOfLatchedStatusSamplesIsRecordedWhole) {
  const auto file = temp_file("cdcr_recorder_burst");
  constexpr std::uint32_t kDomain = 61;
  const dds::Participant recorder_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  const dds::Participant writer_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  Recorder recorder(recorder_side, file);
  dds::Writer<msg::SystemStatus> writer(writer_side, dds::topics::kSystemStatus);
  std::thread thread([&] { recorder.run(0); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  msg::SystemStatus status;
  // Until the pair is matched both ways: a first sample recorded (transient local: it is not lost).
  ASSERT_EQ(writer.write_stamped(status), dds::Result::kOk);
  while (recorder.counters().samples == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(recorder.counters().samples, 1u);
  constexpr std::uint64_t kBurst = 50;
  for (std::uint64_t i = 0; i < kBurst; ++i) ASSERT_EQ(writer.write_stamped(status), dds::Result::kOk);
  while (recorder.counters().samples < 1 + kBurst && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  recorder.loop().request_stop();
  thread.join();
  EXPECT_EQ(recorder.counters().samples, 1 + kBurst);
  EXPECT_EQ(recorder.counters().sequence_gaps, 0u);
  std::filesystem::remove(file);
}

TEST(Recorder, CountsLostMalformedAndForeignBatchEntriesAndRecordsNoneOfThem) {
  const auto file = temp_file("cdcr_recorder_batches");
  constexpr std::uint32_t kDomain = 53;
  const dds::Participant recorder_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  const dds::Participant writer_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  Recorder recorder(recorder_side, file);
  // A writer of batches that is not a RecordBatcher: it sets every field itself (in the bridge's partition).
  dds::Writer<msg::RecordBatch> writer(writer_side, dds::topics::kRecordBatch,
                                       dds::service_partition(msg::SERVICE_ID_MOTOR_BRIDGE));
  std::thread thread([&] { recorder.run(0); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (writer.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GT(writer.matched_readers(), 0);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));   // reliable: both directions matched

  auto batch = std::make_unique<msg::RecordBatch>();
  batch->source_id(msg::SERVICE_ID_MOTOR_BRIDGE);
  auto send = [&](std::uint64_t seq) {
    batch->header().seq(seq);
    ASSERT_EQ(writer.write(*batch), dds::Result::kOk);
  };
  // seq 1: two whole samples.
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(1)));
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(2)));
  send(1);
  // seq 4 (2 and 3 lost): one whole sample, then an entry running past the batch's end.
  *batch = msg::RecordBatch{};
  batch->source_id(msg::SERVICE_ID_MOTOR_BRIDGE);
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(3)));
  const std::uint32_t one = batch->size_bytes();
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(4)));
  batch->data()[one + 2] = 0xff;
  batch->data()[one + 3] = 0x7f;
  send(4);
  // seq 5: framing intact, but one entry's code names a topic whose sample it is not.
  *batch = msg::RecordBatch{};
  batch->source_id(msg::SERVICE_ID_MOTOR_BRIDGE);
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(5)));
  batch->data()[0] = msg::RECORD_TOPIC_TIP_STATE;
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(6)));
  send(5);
  // From a controller's source (its own writer: one source per writer): a motor state is the
  // bridge's to write, not recorded.
  dds::Writer<msg::RecordBatch> controller_writer(writer_side, dds::topics::kRecordBatch,
                                                  dds::controller_partition("c"));
  while (controller_writer.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  *batch = msg::RecordBatch{};
  batch->source_id(dds::controller_id_of("c"));
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(7)));
  batch->header().seq(1);
  ASSERT_EQ(controller_writer.write(*batch), dds::Result::kOk);
  // From c's partition under the bridge's id (a writer of its own: one source a writer): whole
  // samples of the bridge's topic, but its writer's partition names c: not recorded, and no gap in
  // the bridge's sequence.
  dds::Writer<msg::RecordBatch> impostor(writer_side, dds::topics::kRecordBatch, dds::controller_partition("c"));
  while (impostor.matched_readers() == 0 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  *batch = msg::RecordBatch{};
  batch->source_id(msg::SERVICE_ID_MOTOR_BRIDGE);
  ASSERT_TRUE(dds::append_entry(*batch, motor_state(8)));
  batch->header().seq(9);
  ASSERT_EQ(impostor.write(*batch), dds::Result::kOk);

  while (recorder.counters().batches < 5 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  recorder.loop().request_stop();
  thread.join();
  EXPECT_EQ(recorder.counters().batches, 5u);
  EXPECT_EQ(recorder.counters().unbound_batches, 1u);
  EXPECT_EQ(recorder.counters().batch_gaps, 2u);
  EXPECT_EQ(recorder.counters().foreign_entries, 1u);
  EXPECT_EQ(recorder.counters().malformed_batches, 1u);
  EXPECT_EQ(recorder.counters().malformed_entries, 1u);
  const Recording r = read_recording(file);
  const Table* t = r.find("cdcr/motor_state");
  ASSERT_NE(t, nullptr);
  std::vector<std::uint64_t> cycles;
  for (std::size_t row = 0; row < t->rows(); ++row) cycles.push_back(t->unsigned_integer(row, t->column("header.cycle")));
  EXPECT_EQ(cycles, (std::vector<std::uint64_t>{1, 2, 3, 6}));
  EXPECT_EQ(r.find("cdcr/tip_state"), nullptr);
  EXPECT_NE(r.end_summary.find("batch_gaps=2 malformed_batches=1 malformed_entries=1 foreign_entries=1 unbound_batches=1"),
            std::string::npos)
      << r.end_summary;
  std::filesystem::remove(file);
}

TEST(Recorder, AnMcapRecordingHoldsTheSameRowsAndTheIdlAsItsSchemas) {
  const auto file = std::filesystem::temp_directory_path() / ("cdcr_recorder_" + std::to_string(::getpid()) + ".mcap");
  ASSERT_EQ(format_for("", file), Format::kMcap);
  ASSERT_EQ(format_for("", "x.csv"), Format::kText);
  EXPECT_THROW(format_for("bag", file), std::invalid_argument);
  constexpr std::uint32_t kDomain = 55;
  const dds::Participant recorder_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  const dds::Participant writer_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  Recorder recorder(recorder_side, file, Format::kMcap);
  dds::RecordBatcher batcher(writer_side, msg::SERVICE_ID_MOTOR_BRIDGE);
  dds::Writer<msg::MotorState> writer(writer_side, dds::topics::kMotorState);
  dds::record_into(writer, batcher);
  dds::Writer<msg::ControllerStatus> status(writer_side, dds::topics::kControllerStatus);
  std::thread thread([&] { recorder.run(0); });
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while ((batcher.matched_readers() == 0 || status.matched_readers() == 0) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));   // reliable: both directions matched
  for (std::uint64_t k = 1; k <= 30; ++k) {
    msg::MotorState s = motor_state(k);
    s.header().seq(k);
    ASSERT_EQ(writer.write(s), dds::Result::kOk);
  }
  batcher.flush();
  msg::ControllerStatus cs;
  cs.controller_id(0x80000011u);
  dds::copy_to_field(cs.name(), "fnitsmc-a");
  cs.header().seq(1);
  ASSERT_EQ(status.write(cs), dds::Result::kOk);
  while (recorder.counters().samples < 31 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  recorder.loop().request_stop();
  thread.join();
  ASSERT_EQ(recorder.counters().samples, 31u);

  const Recording r = read_recording(file);
  const Table* t = r.find("cdcr/motor_state");
  ASSERT_NE(t, nullptr);
  ASSERT_EQ(t->rows(), 30u);
  // The same cells as the text format: the sample's fields, one row each, in order.
  std::string expected;
  msg::MotorState seventh = motor_state(7);
  seventh.header().seq(7);
  append_row(expected, seventh);
  const std::vector<std::string> columns_text = columns(msg::MotorState{});
  EXPECT_EQ(t->column_names(), columns_text);
  std::vector<std::string> expected_cells;
  for (std::size_t from = 0;;) {
    const std::size_t comma = expected.find(',', from);
    expected_cells.push_back(expected.substr(from, comma == std::string::npos ? std::string::npos : comma - from));
    if (comma == std::string::npos) break;
    from = comma + 1;
  }
  ASSERT_EQ(expected_cells.size(), columns_text.size());
  for (std::size_t c = 0; c < columns_text.size(); ++c)
    EXPECT_EQ(t->text(6, c), expected_cells[c]) << columns_text[c];
  const Table* st = r.find("cdcr/controller_status");
  ASSERT_NE(st, nullptr);
  EXPECT_EQ(st->text(0, st->column("name")), "fnitsmc-a");
  EXPECT_NE(r.end_summary.find("samples=31"), std::string::npos) << r.end_summary;
  // Each channel carries the IDL as its omgidl schema, named by the fully qualified type.
  const mcap::File f = mcap::read_file(file);
  bool found = false;
  for (const auto& [id, s] : f.schemas) {
    EXPECT_EQ(s.encoding, "omgidl");
    EXPECT_EQ(s.data, std::string(kIdlText));
    if (s.name == "cdcr::msg::MotorState") found = true;
  }
  EXPECT_TRUE(found);
  for (const auto& [id, c] : f.channels) EXPECT_EQ(c.message_encoding, "cdr");
  // Foxglove decodes it with the schema as it is, and a ROS 2 tool with the generated cdcr_msgs
  // (tests/mcap/check_decode.mjs, Foxglove's readers): the same value in every field, the controller's
  // name (a char[32]) included.
  const nlohmann::json decoded = test_support::mcap_decode_check(file);
  ASSERT_FALSE(decoded.is_null());
  EXPECT_TRUE(decoded["problems"].empty()) << decoded["problems"].dump();
  EXPECT_EQ(decoded["counts"]["cdcr/motor_state"], 30);
  EXPECT_EQ(decoded["counts"]["cdcr/controller_status"], 1);
  // And what they decode is what was written (not only the two agreeing with each other).
  const nlohmann::json& first = decoded["first"]["cdcr/motor_state"];
  EXPECT_EQ(first["header"]["cycle"], "1");
  EXPECT_EQ(first["header"]["stamp_ns"], std::to_string(1234567890123456789ull + 1));
  EXPECT_EQ(first["t_s"].get<double>(), 0.001);
  EXPECT_EQ(first["applied_tension_N"][1].get<double>(), 1.0 / 3.0);
  EXPECT_EQ(first["applied_tension_N"][2].get<double>(), 1e-300);
  EXPECT_EQ(first["applied_controller_id"].get<std::uint32_t>(), 0x80001234u);
  std::string name;
  for (const auto& c : decoded["first"]["cdcr/controller_status"]["name"]) {
    if (c.get<int>() == 0) break;
    name += static_cast<char>(c.get<int>());
  }
  EXPECT_EQ(name, "fnitsmc-a");
  std::filesystem::remove(file);
}

}  // namespace
}  // namespace cdcr::recording
