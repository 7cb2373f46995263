// cdcr/record_batch: the entry framing against Fast DDS's own serialiser, every malformed batch a
// reader must refuse, and the batcher over DDS (age, fullness, the last batch at destruction).
#include <chrono>
#include <cstring>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "services/record_batch.hpp"
#include "services/test/dds_test_support.hpp"
#include "tests/support/malloc_counter.hpp"

namespace cdcr::dds {
namespace {

using namespace std::chrono_literals;

msg::TipState tip_state(std::uint64_t cycle) {
  msg::TipState s;
  s.header().cycle(cycle);
  s.header().seq(cycle + 7);
  s.header().stamp_ns(1'000'000 * cycle);
  s.t_s(0.001 * static_cast<double>(cycle));
  s.p_WT_m({0.01 * static_cast<double>(cycle), -0.02, 0.29});
  s.cov_pv()[2][3] = 1e-6 * static_cast<double>(cycle);
  s.status_flags(msg::TIP_VALID);
  return s;
}

msg::CableCmd cable_cmd(std::uint64_t cycle, std::uint32_t id) {
  msg::CableCmd c;
  c.controller_id(id);
  c.header().cycle(cycle);
  c.header().seq(cycle);
  c.tension_N({10.0, 11.0, 12.5, static_cast<double>(cycle)});
  c.role(msg::ROLE_ACTIVE);
  return c;
}

/// What Fast DDS itself puts on the wire for `sample` (the generated PubSubType), as bytes.
template <class T>
std::vector<char> fast_dds_bytes(T sample) {
  typename PubSubTypeOf<T>::type type;
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.getSerializedSizeProvider(&sample)());
  EXPECT_TRUE(type.serialize(&sample, &payload));
  return {reinterpret_cast<const char*>(payload.data), reinterpret_cast<const char*>(payload.data) + payload.length};
}

std::vector<RecordEntry> entries_of(const msg::RecordBatch& batch, bool* well_formed = nullptr) {
  std::vector<RecordEntry> out;
  const bool ok = for_each_entry(batch, [&](const RecordEntry& e) { out.push_back(e); });
  if (well_formed != nullptr) *well_formed = ok;
  return out;
}

TEST(RecordBatch, EntriesAreTheBytesFastDdsPutsOnTheWireAndDecodeToTheSameSample) {
  auto batch = std::make_unique<msg::RecordBatch>();
  const msg::TipState tip = tip_state(41);
  const msg::CableCmd cmd = cable_cmd(41, 0x8000'0011u);
  ASSERT_TRUE(append_entry(*batch, tip));
  ASSERT_TRUE(append_entry(*batch, cmd));
  EXPECT_EQ(batch->entries(), 2u);
  EXPECT_EQ(batch->size_bytes() % 4, 0u);

  bool ok = false;
  const std::vector<RecordEntry> e = entries_of(*batch, &ok);
  ASSERT_TRUE(ok);
  ASSERT_EQ(e.size(), 2u);
  EXPECT_EQ(e[0].topic, msg::RECORD_TOPIC_TIP_STATE);
  EXPECT_EQ(e[1].topic, msg::RECORD_TOPIC_CABLE_CMD);
  // Independent serialiser: the generated PubSubType Fast DDS uses for the wire.
  const std::vector<char> tip_wire = fast_dds_bytes(tip), cmd_wire = fast_dds_bytes(cmd);
  ASSERT_EQ(e[0].size, tip_wire.size());
  EXPECT_EQ(std::memcmp(e[0].bytes, tip_wire.data(), tip_wire.size()), 0);
  ASSERT_EQ(e[1].size, cmd_wire.size());
  EXPECT_EQ(std::memcmp(e[1].bytes, cmd_wire.data(), cmd_wire.size()), 0);

  msg::TipState tip_back;
  msg::CableCmd cmd_back;
  ASSERT_TRUE(decode(e[0], tip_back));
  ASSERT_TRUE(decode(e[1], cmd_back));
  EXPECT_EQ(tip_back, tip);
  EXPECT_EQ(cmd_back, cmd);
  // An entry decodes only as its own topic's type.
  msg::MotorState wrong;
  EXPECT_FALSE(decode(e[0], wrong));
  EXPECT_FALSE(decode(e[1], tip_back));
}

TEST(RecordBatch, AFullBatchRefusesTheNextSampleAndKeepsEveryEntryBeforeIt) {
  auto batch = std::make_unique<msg::RecordBatch>();
  std::uint64_t k = 0;
  while (append_entry(*batch, tip_state(k + 1))) ++k;
  const std::size_t per_entry = kRecordEntryHeaderBytes + ((record_sample_bytes<msg::TipState>() + 3) & ~std::size_t{3});
  EXPECT_EQ(k, msg::RECORD_BATCH_BYTES / per_entry);
  EXPECT_EQ(batch->entries(), k);
  EXPECT_LE(batch->size_bytes(), msg::RECORD_BATCH_BYTES);
  bool ok = false;
  const std::vector<RecordEntry> e = entries_of(*batch, &ok);
  ASSERT_TRUE(ok);
  ASSERT_EQ(e.size(), k);
  msg::TipState last;
  ASSERT_TRUE(decode(e.back(), last));
  EXPECT_EQ(last, tip_state(k));
}

TEST(RecordBatch, AppendingNeverAllocates) {
  if (!cdcr::test::malloc_counting_supported()) GTEST_SKIP() << "malloc interposition not available";
  auto batch = std::make_unique<msg::RecordBatch>();
  const msg::TipState tip = tip_state(3);
  const msg::CableCmd cmd = cable_cmd(3, 17);
  (void)record_sample_bytes<msg::TipState>();   // its one-time size computation allocates nothing either
  cdcr::test::MallocCounter counter;
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(append_entry(*batch, tip));
    ASSERT_TRUE(append_entry(*batch, cmd));
  }
  std::size_t n = 0;
  msg::TipState back;
  for_each_entry(*batch, [&](const RecordEntry& e) { n += decode(e, back) ? 1 : 0; });
  EXPECT_EQ(n, 20u);
  EXPECT_EQ(counter.count(), 0u);
}

TEST(RecordBatch, AMalformedBatchIsRefusedAtItsFirstBadEntry) {
  auto good = std::make_unique<msg::RecordBatch>();
  for (std::uint64_t k = 1; k <= 3; ++k) ASSERT_TRUE(append_entry(*good, tip_state(k)));
  const std::size_t entry_bytes = good->size_bytes() / 3;
  auto bad = std::make_unique<msg::RecordBatch>();
  bool ok = true;

  // size_bytes beyond the array: nothing is read.
  *bad = *good;
  bad->size_bytes(msg::RECORD_BATCH_BYTES + 4);
  EXPECT_TRUE(entries_of(*bad, &ok).empty());
  EXPECT_FALSE(ok);

  // More entries claimed than there are, and fewer.
  *bad = *good;
  bad->entries(4);
  EXPECT_EQ(entries_of(*bad, &ok).size(), 3u);
  EXPECT_FALSE(ok);
  bad->entries(2);
  EXPECT_EQ(entries_of(*bad, &ok).size(), 2u);
  EXPECT_FALSE(ok);

  // The second entry's length runs past size_bytes: the first is still visited.
  *bad = *good;
  bad->data()[entry_bytes + 2] = 0xff;
  bad->data()[entry_bytes + 3] = 0xff;
  EXPECT_EQ(entries_of(*bad, &ok).size(), 1u);
  EXPECT_FALSE(ok);

  // A non-zero reserved byte, and a size_bytes that cuts an entry header.
  *bad = *good;
  bad->data()[entry_bytes + 1] = 1;
  EXPECT_EQ(entries_of(*bad, &ok).size(), 1u);
  EXPECT_FALSE(ok);
  *bad = *good;
  bad->size_bytes(static_cast<std::uint32_t>(entry_bytes + 2));
  bad->entries(2);
  EXPECT_EQ(entries_of(*bad, &ok).size(), 1u);
  EXPECT_FALSE(ok);

  // Framing intact but the entry is not a sample of its topic: a wrong length, an unknown code.
  *bad = *good;
  bad->data()[2] = static_cast<unsigned char>(bad->data()[2] - 8);   // 8 bytes shorter, still padded to 4
  const std::vector<RecordEntry> shorter = entries_of(*bad, &ok);
  ASSERT_FALSE(shorter.empty());
  msg::TipState s;
  EXPECT_FALSE(decode(shorter[0], s));
  *bad = *good;
  bad->data()[0] = 99;
  const std::vector<RecordEntry> unknown = entries_of(*bad, &ok);
  ASSERT_EQ(unknown.size(), 3u);
  EXPECT_TRUE(ok);
  EXPECT_FALSE(decode(unknown[0], s));
  msg::GroundTruth g;
  EXPECT_FALSE(decode(unknown[0], g));
}

TEST(RecordBatch, RandomBytesNeverReadOutsideTheBatch) {
  // Whatever a forged batch holds, the walk stays inside size_bytes and the array (ASan/valgrind
  // would flag a stray read; here every visited entry must lie within the used bytes).
  std::mt19937 rng(20261221);
  auto batch = std::make_unique<msg::RecordBatch>();
  for (int trial = 0; trial < 2000; ++trial) {
    const std::size_t size = rng() % (msg::RECORD_BATCH_BYTES + 64);
    batch->size_bytes(static_cast<std::uint32_t>(size));
    batch->entries(rng() % 64);
    for (std::size_t i = 0; i < std::min<std::size_t>(size, 256); ++i) batch->data()[i] = static_cast<unsigned char>(rng());
    const char* begin = reinterpret_cast<const char*>(batch->data().data());
    for_each_entry(*batch, [&](const RecordEntry& e) {
      EXPECT_GE(e.bytes, begin);
      EXPECT_LE(e.bytes + e.size, begin + std::min<std::size_t>(size, msg::RECORD_BATCH_BYTES));
      msg::TipState s;
      (void)decode(e, s);
    });
  }
}

TEST(RecordBatcher, SendsABatchWhenItIsOldOrFullAndTheRestOnDestruction) {
  constexpr std::uint32_t kDomain = 52;
  const Participant writer_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  const Participant reader_side(kDomain, "cdcr_local_udp", CDCR_QOS_FILE);
  Reader<msg::RecordBatch> reader(reader_side, topics::kRecordBatch);
  auto batcher = std::make_unique<RecordBatcher>(writer_side, msg::SERVICE_ID_IMU_ESTIMATOR);
  Writer<msg::TipState> tip_writer(writer_side, "test/record_batch_tip", qos::kControlWriter);
  record_into(tip_writer, *batcher);
  ASSERT_TRUE(test::wait_until([&] { return reader.matched_writers() > 0; }, 10s));
  std::this_thread::sleep_for(200ms);   // both directions matched (reliable)

  auto batch = std::make_unique<msg::RecordBatch>();
  std::vector<std::uint64_t> cycles;
  auto take_all = [&] {
    while (reader.take(*batch) == Result::kOk) {
      EXPECT_EQ(batch->source_id(), msg::SERVICE_ID_IMU_ESTIMATOR);
      for_each_entry(*batch, [&](const RecordEntry& e) {
        msg::TipState s;
        ASSERT_TRUE(decode(e, s));
        cycles.push_back(s.header().cycle());
      });
    }
  };

  // Written samples go to the batch, which stays home until it is kPeriod old: writing sends
  // nothing, and neither does a poll with a time before the first entry or short of its period.
  const std::uint64_t before_the_writes_ns = monotonic_ns();
  for (std::uint64_t k = 1; k <= 5; ++k) {
    msg::TipState s = tip_state(k);
    ASSERT_EQ(tip_writer.write(s), Result::kOk);
  }
  batcher->poll(before_the_writes_ns);
  batcher->poll(before_the_writes_ns + 1'000'000);
  EXPECT_EQ(batcher->batches_sent_total(), 0u);
  std::this_thread::sleep_for(20ms);
  take_all();
  EXPECT_TRUE(cycles.empty()) << "a batch younger than its period went out";
  std::this_thread::sleep_for(RecordBatcher::kPeriod);
  batcher->poll(monotonic_ns());
  ASSERT_TRUE(test::wait_until([&] { take_all(); return cycles.size() == 5; }, 5s));
  EXPECT_EQ(batcher->batches_sent_total(), 1u);

  // A burst larger than one batch goes out as full batches at once, without waiting for a poll.
  const std::size_t per_batch = msg::RECORD_BATCH_BYTES /
                                (kRecordEntryHeaderBytes + ((record_sample_bytes<msg::TipState>() + 3) & ~std::size_t{3}));
  for (std::uint64_t k = 6; k < 6 + 2 * per_batch + 3; ++k) ASSERT_EQ(tip_writer.write(tip_state(k)), Result::kOk);
  EXPECT_EQ(batcher->batches_sent_total(), 3u);
  // The remainder goes when the batcher is destroyed (a service stopping).
  tip_writer.set_tap({});
  batcher.reset();
  ASSERT_TRUE(test::wait_until([&] { take_all(); return cycles.size() == 5 + 2 * per_batch + 3; }, 5s));
  for (std::size_t i = 0; i < cycles.size(); ++i) EXPECT_EQ(cycles[i], i + 1);
}

}  // namespace
}  // namespace cdcr::dds
