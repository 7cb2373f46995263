#include "bench/micro_benchmarks.hpp"

#include <cmath>
#include <memory>
#include <string>

#include <benchmark/benchmark.h>
#include <fastdds/rtps/common/SerializedPayload.h>
#include <yaml-cpp/yaml.h>

#include "controller/algorithms.hpp"
#include "controller/controller.hpp"
#include "estimator/tip_ekf.hpp"
#include "tests/support/malloc_counter.hpp"
#include "model/nominal_model.hpp"
#include "plant/plant.hpp"
#include "plant/plant_params.hpp"
#include "services/topics.hpp"

namespace cdcr::bench {
namespace {

/// Runs `call` 1000 times outside the timed loop (whose framework may allocate now and then) with
/// the allocation counter on, and reports allocations per call as the counter "allocs"; then times
/// `call` in the benchmark loop.
template <class Call>
void measure(benchmark::State& state, Call&& call) {
  constexpr int kCountedCalls = 1000;
  call();   // one-time set-up (first-call statics) is not per call
  std::uint64_t allocations = 0;
  {
    test::MallocCounter counter;
    for (int i = 0; i < kCountedCalls; ++i) call();
    allocations = counter.count();
  }
  for (auto _ : state) call();
  state.counters["allocs"] = static_cast<double>(allocations) / kCountedCalls;
}

void controller_update(benchmark::State& state, std::string algorithm) {
  const model::NominalModel model{model::NominalParams{}};
  auto controller = control::make_controller(algorithm);
  controller->configure(model, control::ControllersParams{});
  control::ControlInput in;
  in.reference.p_m << 0.2, 0.0, 0.1;
  in.reference.v_mps << 0.0, 0.0126, 0.0;
  in.p_WT_m = in.reference.p_m + Vec3(0.004, -0.002, 0.001);
  control::ControlOutput out;
  controller->activate(in, nullptr);
  int k = 0;
  measure(state, [&] {
    in.t_s = ++k * 1e-3;
    in.v_WT_mps.x() = 1e-3 * std::sin(0.01 * k);   // moving feedback: every branch of the law runs
    benchmark::DoNotOptimize(controller->update(in, 1e-3, out));
    benchmark::DoNotOptimize(out.tension_N.data());
  });
}

void rbf_forward_adapt(benchmark::State& state) {
  control::ControlRbf::Centres centres;
  for (int j = 0; j < control::kRbfNodes; ++j) centres.col(j).setConstant(-1.0 + j / 3.0);
  control::ControlRbf network(centres, 10.0, 0.005, 2.0);
  control::ControlRbf::Input x = control::ControlRbf::Input::Constant(0.3);
  control::ControlRbf::Output s = control::ControlRbf::Output::Constant(0.1);
  measure(state, [&] {
    const control::ControlRbf::Hidden h = network.activations(x);
    benchmark::DoNotOptimize(network.output(h));
    network.adapt(h, s, 1e-3);
    x(0) += 1e-6;
  });
}

plant::PlantParams plant_params(int disks) {
  plant::PlantParams params;
  params.disks.count = disks;
  params.water.enabled = true;
  return params;
}

/// One internal substep of the plant (0.1 ms), the unit whose cost grows with the number of disks.
void plant_step(benchmark::State& state) {
  plant::Plant plant(plant_params(static_cast<int>(state.range(0))), 1);
  plant.reset();
  plant.set_torque_command(Vec4::Constant(0.05));
  const double substep_s = plant.params().substep_s;
  measure(state, [&] { plant.step(substep_s); });
}

/// One control period (1 ms = ten substeps) at 6 disks: the plant's real-time factor is 1 ms over this.
void plant_control_period(benchmark::State& state) {
  plant::Plant plant(plant_params(6), 1);
  plant.reset();
  plant.set_torque_command(Vec4::Constant(0.05));
  measure(state, [&] { plant.step(1e-3); });
}

void ekf_step(benchmark::State& state) {
  const model::NominalModel model{model::NominalParams{}};
  plant::Plant plant(plant_params(6), 1);
  plant.reset();
  estimation::TipEkf ekf(estimation::EkfParams{}, model);
  ekf.reset(plant.tip_truth().p_WT_m, Vec3::Zero());
  const ImuSample imu = plant.read_imu();
  const MotorReading motors = plant.read_motors();
  measure(state, [&] {
    ekf.predict(imu, 1e-3);
    benchmark::DoNotOptimize(ekf.correct_encoders(motors.angle_rad));
  });
}

template <class T>
void serialize(benchmark::State& state) {
  typename dds::PubSubTypeOf<T>::type type;
  T sample;
  sample.header().seq(42);
  eprosima::fastrtps::rtps::SerializedPayload_t payload(type.m_typeSize);
  measure(state, [&] {
    payload.length = 0;
    payload.pos = 0;
    benchmark::DoNotOptimize(type.serialize(&sample, &payload));
  });
  state.counters["bytes"] = static_cast<double>(payload.length);
}

}  // namespace

void register_micro_benchmarks() {
  for (const std::string_view algorithm : control::kAlgorithms) {
    const std::string name(algorithm);
    benchmark::RegisterBenchmark(("controller_update/" + name).c_str(),
                                 [name](benchmark::State& s) { controller_update(s, name); });
  }
  benchmark::RegisterBenchmark("rbf_forward_adapt", rbf_forward_adapt);
  benchmark::RegisterBenchmark("plant_step", plant_step)->Arg(6)->Arg(12)->Arg(24);
  benchmark::RegisterBenchmark("plant_control_period", plant_control_period);
  benchmark::RegisterBenchmark("ekf_step", ekf_step);
  benchmark::RegisterBenchmark("serialize/ImuRaw", serialize<msg::ImuRaw>);
  benchmark::RegisterBenchmark("serialize/MotorRaw", serialize<msg::MotorRaw>);
  benchmark::RegisterBenchmark("serialize/MotorTorqueCmd", serialize<msg::MotorTorqueCmd>);
  benchmark::RegisterBenchmark("serialize/TipState", serialize<msg::TipState>);
  benchmark::RegisterBenchmark("serialize/MotorState", serialize<msg::MotorState>);
  benchmark::RegisterBenchmark("serialize/Reference", serialize<msg::Reference>);
  benchmark::RegisterBenchmark("serialize/CableCmd", serialize<msg::CableCmd>);
}

}  // namespace cdcr::bench
