// LockstepGate (membership, start, completion, drop, rejoin) and the plant service's configuration.
#include <gtest/gtest.h>

#include <iostream>
#include <string>
#include <vector>

#include "config/config.hpp"
#include "plant/service/lockstep_gate.hpp"
#include "plant/service/plant_service_config.hpp"
#include "services/node.hpp"

namespace cdcr::plant_service {
namespace {

constexpr std::uint32_t kBridge = msg::SERVICE_ID_MOTOR_BRIDGE;
constexpr std::uint32_t kEstimator = msg::SERVICE_ID_IMU_ESTIMATOR;
constexpr std::uint32_t kSupervisor = msg::SERVICE_ID_SUPERVISOR;
constexpr std::uint64_t kMs = 1'000'000;
constexpr std::uint64_t kTimeout = 100 * kMs;

TEST(LockstepGate, StartsOnceTheRequiredServicesAndEnoughControllersSaidHello) {
  const std::uint32_t controller = dds::controller_id_of("A");
  LockstepGate gate({kBridge, kEstimator, kSupervisor}, 1, kTimeout);
  EXPECT_FALSE(gate.can_start());
  gate.on_ack(kBridge, 0, 1 * kMs);
  gate.on_ack(kEstimator, 0, 1 * kMs);
  gate.on_ack(kSupervisor, 0, 1 * kMs);
  EXPECT_FALSE(gate.can_start()) << "no controller yet";
  gate.on_ack(controller, 0, 2 * kMs);
  EXPECT_TRUE(gate.can_start());
  EXPECT_EQ(gate.joins_total(), 4u);
}

TEST(LockstepGate, CycleCompletesWhenEveryExpectedMemberAcked) {
  LockstepGate gate({kBridge, kSupervisor}, 0, kTimeout);
  gate.on_ack(kBridge, 0, 0);
  gate.on_ack(kSupervisor, 0, 0);
  gate.begin_cycle(1, 10 * kMs);
  EXPECT_FALSE(gate.acks_complete());
  gate.on_ack(kBridge, 1, 11 * kMs);
  EXPECT_FALSE(gate.acks_complete());
  gate.on_ack(kSupervisor, 1, 12 * kMs);
  EXPECT_TRUE(gate.acks_complete());
  gate.begin_cycle(2, 13 * kMs);
  EXPECT_FALSE(gate.acks_complete());
}

TEST(LockstepGate, JoinerIsExpectedFromTheCycleAfterNext) {
  LockstepGate gate({kBridge}, 0, kTimeout);
  gate.on_ack(kBridge, 0, 0);
  gate.begin_cycle(5, 0);
  gate.on_ack(kEstimator, 0, 1 * kMs);   // joins during cycle 5
  EXPECT_TRUE(gate.is_member(kEstimator));
  gate.on_ack(kBridge, 5, 2 * kMs);
  EXPECT_TRUE(gate.acks_complete()) << "not waited for in cycle 5";
  gate.begin_cycle(6, 3 * kMs);
  gate.on_ack(kBridge, 6, 4 * kMs);
  EXPECT_TRUE(gate.acks_complete()) << "nor in cycle 6";
  gate.begin_cycle(7, 5 * kMs);
  gate.on_ack(kBridge, 7, 6 * kMs);
  EXPECT_FALSE(gate.acks_complete()) << "expected from cycle 7 = 5 + 2";
  gate.on_ack(kEstimator, 7, 7 * kMs);
  EXPECT_TRUE(gate.acks_complete());
}

TEST(LockstepGate, SilentMemberIsDroppedAfterTheTimeoutAndRejoinsWithItsNextAck) {
  LockstepGate gate({kBridge}, 0, kTimeout);
  gate.on_ack(kBridge, 0, 0);
  gate.on_ack(kEstimator, 0, 0);
  gate.begin_cycle(1, 10 * kMs);
  gate.on_ack(kBridge, 1, 11 * kMs);
  EXPECT_FALSE(gate.cycle_timed_out(10 * kMs + kTimeout));
  EXPECT_EQ(gate.drop_silent(10 * kMs + kTimeout), 0) << "exactly at the timeout: not yet";
  EXPECT_TRUE(gate.cycle_timed_out(10 * kMs + kTimeout + 1));
  ASSERT_EQ(gate.drop_silent(10 * kMs + kTimeout + 1), 1);
  EXPECT_EQ(gate.dropped()[0], kEstimator);
  EXPECT_EQ(gate.drops_total(), 1u);
  EXPECT_FALSE(gate.is_member(kEstimator));
  EXPECT_TRUE(gate.acks_complete());
  gate.begin_cycle(2, 200 * kMs);
  gate.on_ack(kEstimator, 1, 201 * kMs);   // its late ack of cycle 1: rejoins, expected from cycle 4
  EXPECT_TRUE(gate.is_member(kEstimator));
  EXPECT_FALSE(gate.expected_now(kEstimator));
  EXPECT_EQ(gate.joins_total(), 3u);
  gate.on_ack(kBridge, 2, 202 * kMs);
  EXPECT_TRUE(gate.acks_complete());
}

TEST(LockstepGate, ARestartedMemberSayingHelloAgainRejoins) {
  LockstepGate gate({kBridge}, 0, kTimeout);
  gate.on_ack(kBridge, 0, 0);
  gate.on_ack(kEstimator, 0, 0);
  for (std::uint64_t k = 1; k <= 3; ++k) {
    gate.begin_cycle(k, k * kMs);
    gate.on_ack(kBridge, k, k * kMs);
    gate.on_ack(kEstimator, k, k * kMs);
  }
  gate.begin_cycle(4, 4 * kMs);
  gate.on_ack(kBridge, 4, 4 * kMs);
  gate.on_ack(kEstimator, 0, 5 * kMs);   // hello of a new process: it never saw cycle 4's inputs
  EXPECT_TRUE(gate.acks_complete());
  EXPECT_EQ(gate.joins_total(), 3u);
}

TEST(PlantServiceConfig, DefaultsFileEqualsCodeDefaultsAndErrorsNameTheKey) {
  const PlantServiceConfig d = PlantServiceConfig::from_config(config::ConfigFile::load({}));
  const PlantServiceConfig f = PlantServiceConfig::from_config(config::ConfigFile::load(CDCR_PLANT_SERVICE_YAML));
  EXPECT_EQ(d.period_s, f.period_s);
  EXPECT_EQ(d.water, f.water);
  EXPECT_EQ(d.seed, f.seed);
  EXPECT_EQ(d.require_ids, f.require_ids);
  EXPECT_EQ(d.min_controllers, f.min_controllers);
  EXPECT_EQ(d.ack_timeout_s, f.ack_timeout_s);
  EXPECT_EQ(d.realtime_factor, f.realtime_factor);
  EXPECT_EQ(d.duration_s, f.duration_s);
  EXPECT_TRUE(d.plant.water.enabled) << "water: true by default";
  EXPECT_EQ(d.require_ids, (std::vector<std::uint32_t>{kBridge, kEstimator, kSupervisor}));
  auto message = [](const char* text) {
    try {
      PlantServiceConfig::from_config(config::ConfigFile::parse(text, "t.yaml"));
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no exception");
  };
  EXPECT_NE(message("plant_service: {period_s: 0}").find("plant_service.period_s"), std::string::npos);
  EXPECT_NE(message("plant_service: {lockstep: {ack_timeout_s: -1}}").find("plant_service.lockstep.ack_timeout_s"),
            std::string::npos);
  EXPECT_NE(message("plant_service: {lockstep: {require: [bridge]}}").find("bridge"), std::string::npos);
  EXPECT_NE(message("plant_service: {lockstep: {requires: []}}").find("requires"), std::string::npos);
  EXPECT_NE(message("plant: {disks: {count: 0}}").find("plant.disks.count"), std::string::npos);
  const PlantServiceConfig c = PlantServiceConfig::from_config(
      config::ConfigFile::parse("plant_service: {water: false, lockstep: {require: [controller:A]}}", "t"));
  EXPECT_FALSE(c.plant.water.enabled);
  EXPECT_EQ(c.require_ids, (std::vector<std::uint32_t>{dds::controller_id_of("A")}));
}

TEST(PlantServiceConfig, PrintReadsBackToTheSameValues) {
  // Every plant_service key off its default, and a few of the plant's (the rig constant included).
  const PlantServiceConfig c = PlantServiceConfig::from_config(config::ConfigFile::parse(
      "plant_service: {period_s: 2.0e-3, water: false, seed: 7, realtime_factor: 2.5, pipeline_delay_cycles: 3,\n"
      "  duration_s: 4.0, lockstep: {require: [supervisor, controller:A], min_controllers: 2, ack_timeout_s: 0.5}}\n"
      "plant: {disks: {count: 8}, motors: {encoder_location: motor}, water: {current: {period_s: 3.0}}}\n"
      "rig: {spool_radius_m: 0.02}\n",
      "t.yaml"));
  const std::string text = c.print();
  std::cout << text;
  const PlantServiceConfig r = PlantServiceConfig::from_config(config::ConfigFile::parse(text, "printed"));
  EXPECT_EQ(r.period_s, c.period_s);
  EXPECT_EQ(r.water, c.water);
  EXPECT_EQ(r.seed, 7u);
  EXPECT_EQ(r.require_names, (std::vector<std::string>{"supervisor", "controller:A"}));
  EXPECT_EQ(r.require_ids, c.require_ids);
  EXPECT_EQ(r.min_controllers, 2);
  EXPECT_EQ(r.ack_timeout_s, c.ack_timeout_s);
  EXPECT_EQ(r.realtime_factor, c.realtime_factor);
  EXPECT_EQ(r.pipeline_delay_cycles, 3u);
  EXPECT_EQ(r.duration_s, c.duration_s);
  EXPECT_EQ(r.plant.disks.count, 8);
  EXPECT_EQ(r.plant.motors.encoder_location, plant::EncoderLocation::kMotor);
  EXPECT_EQ(r.plant.water.current.period_s, 3.0);
  EXPECT_EQ(r.plant.motors.spool_radius_m, 0.02);
  EXPECT_FALSE(r.plant.water.enabled);
  EXPECT_EQ(r.print(), text);
  // An empty require list prints as one and reads back empty.
  const PlantServiceConfig none = PlantServiceConfig::from_config(
      config::ConfigFile::parse("plant_service: {lockstep: {require: []}}", "t.yaml"));
  const PlantServiceConfig none_again = PlantServiceConfig::from_config(config::ConfigFile::parse(none.print(), "p"));
  EXPECT_TRUE(none_again.require_names.empty());
}

}  // namespace
}  // namespace cdcr::plant_service
