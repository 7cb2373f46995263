#include "plant/service/plant_service.hpp"

#include "services/controller_names.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include <spdlog/spdlog.h>

#include "plant/plant.hpp"
#include "plant/service/command_age.hpp"
#include "plant/service/lockstep_gate.hpp"
#include "config/rate_limit.hpp"
#include "services/record_batch.hpp"
#include "services/wait_loop.hpp"

namespace cdcr::plant_service {
namespace {

constexpr std::uint64_t kSecondNs = 1'000'000'000;


/// Stamps a rig sample: it is the origin of every chain computed from it.
template <class T>
void stamp(T& sample, std::uint64_t cycle, std::uint64_t& seq, std::uint64_t now_ns) noexcept {
  sample.header().stamp_ns(now_ns);
  sample.header().seq(++seq);
  sample.header().cycle(cycle);
  sample.header().origin_stamp_ns(now_ns);
}

template <class A>
void copy_quat(A& dst, const Quat& q) noexcept {
  dst[0] = q.w();
  dst[1] = q.x();
  dst[2] = q.y();
  dst[3] = q.z();
}

void sleep_until_ns(std::uint64_t t_ns) noexcept {
  // CLOCK_MONOTONIC is the clock of monotonic_ns (steady_clock on Linux).
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t_ns / kSecondNs);
  ts.tv_nsec = static_cast<long>(t_ns % kSecondNs);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

}  // namespace

struct PlantService::Impl {
  Impl(const dds::NodeOptions& options, const PlantServiceConfig& cfg)
      : config(cfg),
        lockstep(options.clock == dds::ClockMode::kLockstep),
        plant(cfg.plant, cfg.seed),
        participant(dds::make_participant(options)),
        imu_writer(participant, dds::topics::kImuRaw),
        batcher(participant, msg::SERVICE_ID_PLANT),
        truth_writer(participant, dds::topics::kGroundTruth),
        motor_writer(participant, dds::topics::kMotorRaw),
        clock_writer(participant, dds::topics::kSimClock),
        torque_reader(participant, dds::topics::kMotorTorqueCmd),
        gate(cfg.require_ids, cfg.min_controllers, static_cast<std::uint64_t>(cfg.ack_timeout_s * 1e9)),
        command_age(cfg.pipeline_delay_cycles) {
    if (lockstep) ack_reader = std::make_unique<dds::Reader<msg::StepAck>>(participant, dds::topics::kStepAck);
    loop.attach(torque_reader);
    if (ack_reader) loop.attach(*ack_reader);
    dds::record_into(truth_writer, batcher);
    // The required controllers' names, for the log lines (lockstep.require's controller:NAME).
    for (const std::string& member : cfg.require_names)
      if (const std::string_view name = controller_of_member(member); !name.empty())
        member_names.learn(dds::controller_id_of(name), name);
    plant.reset();
    torque_Nm.setZero();
  }

  int run();
  int run_wall();
  int run_lockstep();
  void publish(std::uint64_t k) noexcept;
  void step() noexcept;
  /// Logs an error and returns true once the plant has diverged (plant::Plant::diverged).
  bool diverged() noexcept;
  void take_acks(std::uint64_t now_ns) noexcept;
  /// Takes every queued torque command; true if the one of `cycle` is among them.
  bool take_torques(std::uint64_t cycle) noexcept;
  bool done() const noexcept {
    return config.duration_s > 0.0 && plant.time_s() >= config.duration_s - 0.5 * config.period_s;
  }
  void log_status(std::uint64_t now_ns) noexcept;
  void wait_for_start_log(std::uint64_t now_ns, bool readers_matched) noexcept;

  PlantServiceConfig config;
  dds::ControllerNames member_names;
  bool lockstep;
  plant::Plant plant;
  dds::Participant participant;
  dds::Writer<msg::ImuRaw> imu_writer;
  dds::RecordBatcher batcher;   // before the writer recorded into it
  dds::Writer<msg::GroundTruth> truth_writer;
  dds::Writer<msg::MotorRaw> motor_writer;
  dds::Writer<msg::SimClock> clock_writer;
  dds::Reader<msg::MotorTorqueCmd> torque_reader;
  std::unique_ptr<dds::Reader<msg::StepAck>> ack_reader;
  dds::WaitLoop loop;   // after the readers it waits on
  LockstepGate gate;

  msg::ImuRaw imu_sample;
  msg::GroundTruth truth_sample;
  msg::MotorRaw motor_sample;
  msg::SimClock clock_sample;
  msg::MotorTorqueCmd torque_sample;
  msg::StepAck ack_sample;
  std::uint64_t imu_seq = 0, truth_seq = 0, motor_seq = 0, clock_seq = 0;

  std::uint64_t cycle = 0;            // last published
  Vec4 torque_Nm = Vec4::Zero();      // the command applied over the coming step
  std::uint64_t torque_cycle = 0;     // cycle of the newest command received
  bool have_torque_cmd = false;       // a command arrived at all
  bool torque_from_controller = false;  // ... from a controller (not the bridge's failsafe / e-stop)
  std::uint64_t torque_origin_ns = 0;   // ... computed from the sample stamped so
  CommandAge command_age;
  plant::PlantCounters last_plant_counters;

  // Stats, written by the loop thread only, read by stats().
  std::atomic<std::uint64_t> s_cycle{0}, s_overruns{0}, s_missing{0}, s_late{0}, s_timeouts{0}, s_drops{0},
      s_joins{0}, s_non_finite{0}, s_clamped{0}, s_beyond_delay{0}, s_ahead{0};
  std::array<std::atomic<std::uint64_t>, CommandAgeCounters::kBuckets> s_steps_by_age{};
  std::atomic<double> s_sim_time{0.0};
  std::uint64_t overruns = 0, missing = 0, late = 0, timeouts = 0, ahead = 0;

  std::uint64_t status_wall_ns = 0;
  double status_sim_s = 0.0;
  RateLimit status_log, overrun_log, torque_log, late_log, plant_log, ahead_log;
  RateLimit start_log{2 * kSecondNs};
};

void PlantService::Impl::publish(std::uint64_t k) noexcept {
  cycle = k;
  const double t_s = plant.time_s();
  const ImuSample imu = plant.read_imu();
  const TipState truth = plant.tip_truth();
  const MotorReading motors = plant.read_motors();
  const std::uint64_t now = monotonic_ns();

  stamp(imu_sample, k, imu_seq, now);
  imu_sample.t_s(t_s);
  put(imu_sample.specific_force_B_mps2(), imu.specific_force_B_mps2);
  put(imu_sample.rate_of_turn_B_radps(), imu.rate_of_turn_B_radps);
  copy_quat(imu_sample.q_WB(), imu.q_WB);
  imu_sample.counter(imu.counter);
  imu_sample.status_flags(0);

  stamp(truth_sample, k, truth_seq, now);
  truth_sample.t_s(t_s);
  put(truth_sample.p_WT_m(), truth.p_WT_m);
  put(truth_sample.v_WT_mps(), truth.v_WT_mps);
  put(truth_sample.a_WT_mps2(), truth.a_WT_mps2);
  copy_quat(truth_sample.q_WT(), truth.q_WT);

  stamp(motor_sample, k, motor_seq, now);
  motor_sample.t_s(t_s);
  put(motor_sample.angle_rad(), motors.angle_rad);
  put(motor_sample.speed_radps(), motors.speed_radps);
  put(motor_sample.torque_Nm(), motors.torque_Nm);
  motor_sample.drive_fault_flags(0);

  stamp(clock_sample, k, clock_seq, now);
  clock_sample.step(k);
  clock_sample.sim_time_s(t_s);
  clock_sample.step_s(config.period_s);

  command_age.on_published(k, now);
  // Before the writes: a peer that received cycle k reads stats() of at least k.
  s_cycle.store(k, std::memory_order_relaxed);
  s_sim_time.store(t_s, std::memory_order_relaxed);
  // IMU and truth first, motor_raw last but the clock: the bridge's motor_state(k) (and so every
  // service's cycle) starts from motor_raw, by when the IMU sample of k is already out.
  const dds::Result r1 = imu_writer.write(imu_sample);
  const dds::Result r2 = truth_writer.write(truth_sample);
  const dds::Result r3 = motor_writer.write(motor_sample);
  const dds::Result r4 = clock_writer.write(clock_sample);
  if ((r1 != dds::Result::kOk || r2 != dds::Result::kOk || r3 != dds::Result::kOk || r4 != dds::Result::kOk) &&
      torque_log.allow(now))
    spdlog::warn("cycle {}: a write failed (imu {}, truth {}, motor {}, clock {})", k, dds::to_string(r1),
                 dds::to_string(r2), dds::to_string(r3), dds::to_string(r4));
}

void PlantService::Impl::step() noexcept {
  command_age.on_step(cycle, have_torque_cmd, torque_from_controller, torque_origin_ns);
  const CommandAgeCounters& a = command_age.counters();
  for (std::size_t i = 0; i < a.steps_by_age.size(); ++i)
    s_steps_by_age[i].store(a.steps_by_age[i], std::memory_order_relaxed);
  s_beyond_delay.store(a.beyond_delay_total, std::memory_order_relaxed);
  plant.set_torque_command(torque_Nm);
  const plant::PlantCounters& c = plant.counters();
  if (c.non_finite_commands != last_plant_counters.non_finite_commands ||
      c.torque_commands_clamped != last_plant_counters.torque_commands_clamped) {
    const std::uint64_t now = monotonic_ns();
    if (plant_log.allow(now))
      spdlog::warn("cycle {}: torque command [{:.3f}, {:.3f}, {:.3f}, {:.3f}] N m: non-finite {} / clamped {} so "
                   "far (the plant zeroes non-finite values and clamps at {} N m)",
                   cycle, torque_Nm(0), torque_Nm(1), torque_Nm(2), torque_Nm(3), c.non_finite_commands,
                   c.torque_commands_clamped, config.plant.motors.torque_limit_Nm);
    s_non_finite.store(c.non_finite_commands, std::memory_order_relaxed);
    s_clamped.store(c.torque_commands_clamped, std::memory_order_relaxed);
  }
  last_plant_counters = c;
  plant.step(config.period_s);
}

bool PlantService::Impl::diverged() noexcept {
  if (!plant.diverged()) return false;
  const Vec3 p = plant.tip_truth().p_WT_m;
  spdlog::error("cycle {}: the plant diverged at t = {:.3f} s (tip at [{:.3f}, {:.3f}, {:.3f}] m, last torque command "
                "[{:.3f}, {:.3f}, {:.3f}, {:.3f}] N m): nothing after it is physics, so the plant stops (exit {})",
                cycle, plant.time_s(), p.x(), p.y(), p.z(), torque_Nm(0), torque_Nm(1), torque_Nm(2), torque_Nm(3),
                cdcr::exit_code::kRuntimeError);
  return true;
}

bool PlantService::Impl::take_torques(std::uint64_t want) noexcept {
  bool got = false;
  while (torque_reader.take(torque_sample) == dds::Result::kOk) {
    const std::uint64_t k = torque_sample.header().cycle();
    if (k > cycle) {
      // The plant numbers the cycles: a command for one not yet published is forged or from before a
      // restart. Latched, it would be the newest for ever (docs/services.md, "Cycles").
      ++ahead;
      s_ahead.store(ahead, std::memory_order_relaxed);
      const std::uint64_t now = monotonic_ns();
      if (ahead_log.allow(now))
        spdlog::warn("torque command of cycle {} ignored: the newest cycle published is {} ({} so far)", k, cycle,
                     ahead);
      continue;
    }
    if (k < want) {
      ++late;
      s_late.store(late, std::memory_order_relaxed);
      const std::uint64_t now = monotonic_ns();
      if (late_log.allow(now))
        spdlog::warn("torque command of cycle {} arrived at cycle {} ({} late so far)", k, want, late);
      if (lockstep) continue;   // lockstep applies exactly cycle k's command
    }
    if (k >= torque_cycle) {
      torque_cycle = k;
      for (int i = 0; i < kNumCables; ++i) torque_Nm(i) = torque_sample.torque_Nm()[i];
      have_torque_cmd = true;
      torque_from_controller = torque_sample.bridge_mode() == msg::BRIDGE_APPLYING;
      torque_origin_ns = torque_sample.header().origin_stamp_ns();
    }
    got = got || k == want;
  }
  return got;
}

void PlantService::Impl::take_acks(std::uint64_t now_ns) noexcept {
  while (ack_reader->take(ack_sample) == dds::Result::kOk) {
    const bool was_member = gate.is_member(ack_sample.service_id());
    const std::uint64_t joins = gate.joins_total();
    gate.on_ack(ack_sample.service_id(), ack_sample.step(), now_ns);
    if (gate.joins_total() != joins)
      spdlog::info("lockstep: service {} {} at cycle {} (expected from cycle {})", member_names.label(ack_sample.service_id()).view(),
                   was_member ? "restarted and rejoins" : "joins", cycle, cycle == 0 ? 1 : cycle + 2);
  }
  s_joins.store(gate.joins_total(), std::memory_order_relaxed);
}

void PlantService::Impl::log_status(std::uint64_t now_ns) noexcept {
  if (status_wall_ns == 0) {
    status_wall_ns = now_ns;
    status_sim_s = plant.time_s();
    return;
  }
  if (now_ns - status_wall_ns < kSecondNs) return;
  const double wall_s = static_cast<double>(now_ns - status_wall_ns) * 1e-9;
  const double rtf = (plant.time_s() - status_sim_s) / wall_s;
  const plant::PlantCounters& c = plant.counters();
  const CommandAgeCounters& a = command_age.counters();
  spdlog::info("cycle {} t {:.3f} s, real-time factor {:.3f}; overruns {} torque missing {} late {} timeouts {}, "
               "members dropped {} joined {}; plant: clamped {} non-finite {} slack substeps {}; command age "
               "0/1/2/3+ {}/{}/{}/{} beyond delay {} (pipeline delay {} cycles), failsafe {} unknown origin {}",
               cycle, plant.time_s(), rtf, overruns, missing, late, timeouts, gate.drops_total(), gate.joins_total(),
               c.torque_commands_clamped, c.non_finite_commands, c.slack_cable_steps, a.steps_by_age[0],
               a.steps_by_age[1], a.steps_by_age[2], a.steps_by_age[3], a.beyond_delay_total,
               command_age.pipeline_delay_cycles(), a.failsafe_total, a.unknown_origin_total);
  status_wall_ns = now_ns;
  status_sim_s = plant.time_s();
}

int PlantService::Impl::run_wall() {
  const auto tick_ns = static_cast<std::uint64_t>(std::llround(config.period_s / config.realtime_factor * 1e9));
  std::uint64_t next_ns = monotonic_ns();
  for (std::uint64_t k = 1; !loop.stop_requested(); ++k) {
    publish(k);
    next_ns += tick_ns;
    sleep_until_ns(next_ns);
    // The newest command received during the period, whatever its cycle (the rig's behaviour).
    if (!take_torques(k)) {
      ++missing;
      s_missing.store(missing, std::memory_order_relaxed);
      const std::uint64_t now = monotonic_ns();
      if (torque_log.allow(now))
        spdlog::debug("cycle {}: no torque command of the cycle by the tick, applying cycle {}'s ({} so far)", k,
                      torque_cycle, missing);
    }
    step();
    if (diverged()) return cdcr::exit_code::kRuntimeError;
    const std::uint64_t now = monotonic_ns();
    batcher.poll(now);   // after the cycle's writes: a batch never goes out between two of them
    if (now > next_ns + tick_ns) {
      // Late by more than a period: count, log, and restart the timer instead of bursting to catch up.
      ++overruns;
      s_overruns.store(overruns, std::memory_order_relaxed);
      if (overrun_log.allow(now))
        spdlog::warn("cycle {}: overrun, {:.3f} ms behind the {:.3f} ms timer ({} overruns, {} messages hidden)", k,
                     static_cast<double>(now - next_ns) * 1e-6, static_cast<double>(tick_ns) * 1e-6, overruns,
                     overrun_log.suppressed_total());
      next_ns = now;
    }
    log_status(now);
    if (done()) {
      spdlog::info("simulated {:.3f} s: stopping (duration_s)", plant.time_s());
      return cdcr::exit_code::kOk;
    }
  }
  return cdcr::exit_code::kOk;
}

void PlantService::Impl::wait_for_start_log(std::uint64_t now_ns, bool readers_matched) noexcept {
  if (!start_log.allow(now_ns)) return;
  std::string missing_names;   // start-up only: allocation is fine here
  for (std::size_t i = 0; i < config.require_ids.size(); ++i)
    if (!gate.is_member(config.require_ids[i])) missing_names += " " + config.require_names[i];
  int controllers = 0;
  for (const auto& m : gate.members())
    if (m.active && (m.id & kControllerIdBit) != 0) ++controllers;
  spdlog::info("lockstep: waiting for the hello of:{}{} (controllers {} of at least {}){}",
               missing_names.empty() ? "" : missing_names, missing_names.empty() ? " (required ones are in)" : "",
               controllers, config.min_controllers,
               readers_matched ? "" : "; rig/motor_raw (or rig/imu_raw) has no matched reader yet");
}

int PlantService::Impl::run_lockstep() {
  using std::chrono::nanoseconds;
  // Our own writers must know the bridge's (and the estimator's) readers too: a cycle published
  // before they matched is lost to it, and the lockstep would stall for ack_timeout_s.
  const bool need_imu_reader =
      std::find(config.require_ids.begin(), config.require_ids.end(), msg::SERVICE_ID_IMU_ESTIMATOR) !=
      config.require_ids.end();
  auto readers_matched = [&] {
    return motor_writer.matched_readers() > 0 && (!need_imu_reader || imu_writer.matched_readers() > 0);
  };
  while (!gate.can_start() || !readers_matched()) {
    const dds::Wake wake = loop.wait(nanoseconds(100'000'000));
    if (wake == dds::Wake::kStop) return cdcr::exit_code::kOk;
    if (wake == dds::Wake::kError) return cdcr::exit_code::kRuntimeError;
    const std::uint64_t now = monotonic_ns();
    take_acks(now);
    take_torques(0);
    wait_for_start_log(now, readers_matched());
  }
  spdlog::info("lockstep: every required service said hello, starting cycle 1");

  for (std::uint64_t k = 1;; ++k) {
    publish(k);
    gate.begin_cycle(k, monotonic_ns());
    bool have_torque = false;
    bool torque_timed_out = false;
    for (;;) {
      const std::uint64_t now = monotonic_ns();
      const std::uint64_t due = gate.cycle_start_ns() + gate.ack_timeout_ns();
      const std::uint64_t left = due > now ? due - now : 0;
      const dds::Wake wake = loop.wait(nanoseconds(std::min<std::uint64_t>(left + 1'000'000, 100'000'000)));
      if (wake == dds::Wake::kStop) return cdcr::exit_code::kOk;
      if (wake == dds::Wake::kError) {
        spdlog::error("the wait set failed");
        return cdcr::exit_code::kRuntimeError;
      }
      const std::uint64_t t = monotonic_ns();
      take_acks(t);
      have_torque = take_torques(k) || have_torque;
      // The torque command is waited for while the bridge is a member; without one (dropped, or not
      // required and not there) the previous command stays.
      const bool need_torque = gate.expected_now(msg::SERVICE_ID_MOTOR_BRIDGE) && !have_torque && !torque_timed_out;
      if (!need_torque && gate.acks_complete()) break;
      if (gate.cycle_timed_out(t)) {
        const int dropped = gate.drop_silent(t);
        for (int i = 0; i < dropped; ++i)
          spdlog::warn("lockstep: service {} silent for {} s at cycle {}: dropped (it rejoins with its next ack)",
                       member_names.label(gate.dropped()[i]).view(), config.ack_timeout_s, k);
        s_drops.store(gate.drops_total(), std::memory_order_relaxed);
        if (!have_torque && !torque_timed_out) {
          torque_timed_out = true;
          ++timeouts;
          s_timeouts.store(timeouts, std::memory_order_relaxed);
          spdlog::warn("lockstep: no torque command of cycle {} within {} s: applying cycle {}'s ({} so far)", k,
                       config.ack_timeout_s, torque_cycle, timeouts);
        }
        if (gate.acks_complete()) break;
      }
    }
    step();
    if (diverged()) return cdcr::exit_code::kRuntimeError;
    batcher.poll(monotonic_ns());
    log_status(monotonic_ns());
    if (done()) {
      spdlog::info("simulated {:.3f} s: stopping (duration_s)", plant.time_s());
      return cdcr::exit_code::kOk;
    }
  }
}

int PlantService::Impl::run() {
  spdlog::info("plant: {} clock, period {} s, water {}, seed {}, domain {}{}", lockstep ? "lockstep" : "wall",
               config.period_s, config.water ? "on" : "off", config.seed, participant.domain_id(),
               config.duration_s > 0 ? fmt::format(", for {} s", config.duration_s) : std::string());
  const int rc = lockstep ? run_lockstep() : run_wall();
  spdlog::info("plant stopped at cycle {}, t {:.3f} s", cycle, plant.time_s());
  return rc;
}

PlantService::PlantService(const dds::NodeOptions& options, const PlantServiceConfig& config)
    : impl_(std::make_unique<Impl>(options, config)) {}
PlantService::~PlantService() = default;
int PlantService::run() { return impl_->run(); }
void PlantService::request_stop() noexcept { impl_->loop.request_stop(); }

PlantServiceStats PlantService::stats() const noexcept {
  const Impl& i = *impl_;
  PlantServiceStats s;
  s.cycle = i.s_cycle.load(std::memory_order_relaxed);
  s.sim_time_s = i.s_sim_time.load(std::memory_order_relaxed);
  s.overruns_total = i.s_overruns.load(std::memory_order_relaxed);
  s.torque_missing_total = i.s_missing.load(std::memory_order_relaxed);
  s.torque_late_total = i.s_late.load(std::memory_order_relaxed);
  s.torque_timeouts_total = i.s_timeouts.load(std::memory_order_relaxed);
  s.member_drops_total = i.s_drops.load(std::memory_order_relaxed);
  s.member_joins_total = i.s_joins.load(std::memory_order_relaxed);
  s.non_finite_torque_total = i.s_non_finite.load(std::memory_order_relaxed);
  s.torque_clamped_total = i.s_clamped.load(std::memory_order_relaxed);
  for (std::size_t k = 0; k < s.steps_by_command_age.size(); ++k)
    s.steps_by_command_age[k] = i.s_steps_by_age[k].load(std::memory_order_relaxed);
  s.commands_beyond_delay_total = i.s_beyond_delay.load(std::memory_order_relaxed);
  s.torque_ahead_total = i.s_ahead.load(std::memory_order_relaxed);
  return s;
}

}  // namespace cdcr::plant_service
