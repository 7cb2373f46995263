#include "supervisor/service/supervisor_node.hpp"

#include <chrono>
#include <cmath>
#include <stdexcept>

#include <spdlog/spdlog.h>

#include "config/archive.hpp"
#include "services/stop_signals.hpp"

namespace cdcr::supervisor {
namespace {

// Health is judged from counters and stamps; every 20 ms is far finer than its 1 s horizons and
// keeps the 1 kHz path light.
constexpr std::uint64_t kHealthPeriodNs = 20'000'000;
// The wait timeout bounds how late a status or a loss is noticed when no sample arrives.
constexpr auto kWaitTimeout = std::chrono::milliseconds(10);

template <class T>
TopicLiveness liveness_of(dds::Reader<T>& reader) noexcept {
  const dds::LivelinessCounts l = reader.liveliness();
  return {reader.matched_writers() > 0, l.alive, l.not_alive, l.losses_total, reader.deadline_missed_total()};
}

}  // namespace

SupervisorNode::SupervisorNode(const dds::Participant& participant, SupervisorSettings settings,
                               const model::NominalParams& model, dds::ClockMode clock)
    : core_(std::move(settings), model),
      motor_state_(participant, dds::topics::kMotorState),
      // Deep history (the recorder's profile): a run planned at cycle k starts from tip_state(k-1),
      // which a KEEP_LAST 1 reader loses when the estimator's tip_state(k) overwrites it while this
      // process is descheduled (measured on a loaded machine: the run then depends on timing).
      tip_state_(participant, dds::topics::kTipState, dds::qos::kRecordReader),
      batch_writers_(participant),
      controller_status_(participant, dds::topics::kControllerStatus),
      requests_(participant, dds::topics::kSupervisorRequest),
      batcher_(participant, msg::SERVICE_ID_SUPERVISOR),
      reference_(participant, dds::topics::kReference),
      active_controller_(participant, dds::topics::kActiveController),
      system_status_(participant, dds::topics::kSystemStatus),
      replies_(participant, dds::topics::kSupervisorReply),
      acker_(participant, msg::SERVICE_ID_SUPERVISOR, clock),
      status_period_ns_(static_cast<std::uint64_t>(std::llround(core_.settings().status_period_s * 1e9))) {
  core_.set_deadline_misses_watched(clock == dds::ClockMode::kWall);
  dds::record_into(reference_, batcher_);
  // One wake-up a cycle: the input the reference is computed from (lockstep: motor_state; wall:
  // motor_raw), plus the low-rate status and requests. tip_state, cable_cmd, ground_truth (and in
  // wall clock motor_state) are only counted and remembered: they are taken at each wake (poll()),
  // at most a cycle late, never waited on.
  if (clock == dds::ClockMode::kWall) {
    motor_raw_.emplace(participant, dds::topics::kMotorRaw);
    batches_.emplace(participant, dds::topics::kRecordBatch);
    batch_sample_ = std::make_unique<msg::RecordBatch>();
    loop_.attach(*motor_raw_);
  } else {
    // Deep: it is taken once a cycle (below), and a KEEP_LAST 1 instance would lose a controller's
    // command whenever two arrive between takes (counted as a skipped cycle).
    cable_cmd_.emplace(participant, dds::topics::kCableCmd, dds::qos::kRecordReader);
    ground_truth_.emplace(participant, dds::topics::kGroundTruth);
    loop_.attach(motor_state_);
  }
  loop_.attach(controller_status_);
  loop_.attach(requests_);
  spdlog::info("supervisor on domain {} ({} clock): status every {} s, switch lead {} cycles, approach {} + {} s",
               participant.domain_id(), dds::to_string(clock), core_.settings().status_period_s,
               core_.settings().switch_lead_cycles, core_.settings().approach_ramp_s, core_.settings().approach_hold_s);
  publish_outputs();   // the first decision waits for the bridge's first state (SupervisorCore)
}

SupervisorNode::~SupervisorNode() = default;

void SupervisorNode::count_write(dds::Result result, const char* topic) noexcept {
  if (result == dds::Result::kOk) return;
  ++write_failures_total_;
  const std::uint64_t now = monotonic_ns();
  if (now - last_write_failure_log_ns_ > 1'000'000'000ull) {
    last_write_failure_log_ns_ = now;
    spdlog::warn("write on {} failed: {} ({} write failures so far)", topic, dds::to_string(result),
                 write_failures_total_);
  }
}

void SupervisorNode::publish_outputs() noexcept {
  while (core_.take_reply(reply_sample_)) count_write(replies_.write_stamped(reply_sample_), "cdcr/supervisor_reply");
  if (core_.take_active_controller(active_sample_))
    count_write(active_controller_.write_stamped(active_sample_), "cdcr/active_controller");
}

void SupervisorNode::poll(std::uint64_t now_ns) noexcept {
  while (controller_status_.take(controller_status_sample_) == dds::Result::kOk)
    core_.on_controller_status(controller_status_sample_, now_ns);
  if (cable_cmd_)
    while (cable_cmd_->take(cable_cmd_sample_, batch_writer_) == dds::Result::kOk) {
      // As the bridge: a command counts for the controller its writer's partition names only.
      const std::uint32_t writer_id = batch_writers_.id_of(batch_writer_);
      if (writer_id != 0 && writer_id == cable_cmd_sample_.controller_id()) core_.on_cable_cmd(cable_cmd_sample_, now_ns);
      else unbound_batches_total_.fetch_add(1, std::memory_order_relaxed);
    }
  while (tip_state_.take(tip_state_sample_) == dds::Result::kOk) core_.on_tip_state(tip_state_sample_, now_ns);
  if (ground_truth_ && ground_truth_->take_latest(ground_truth_sample_) == dds::Result::kOk)
    core_.on_ground_truth(now_ns);
  if (batches_) {
    while (batches_->take(*batch_sample_, batch_writer_) == dds::Result::kOk) {
      // A participant that claims the plant's id cannot keep the plant "alive" in the health table.
      if (const std::uint32_t writer_id = batch_writers_.id_of(batch_writer_);
          writer_id == 0 || writer_id != batch_sample_->source_id()) {
        const std::uint64_t n = unbound_batches_total_.fetch_add(1, std::memory_order_relaxed) + 1;
        if (refusal_log_.allow(now_ns))
          spdlog::warn("cdcr/record_batch under source {} refused: its writer's partition names source {} ({} such "
                       "batches so far)",
                       batch_sample_->source_id(), writer_id, n);
        continue;
      }
      on_batch(*batch_sample_, now_ns);
    }
  }
  while (requests_.take(request_sample_) == dds::Result::kOk) {
    core_.handle_request(request_sample_, now_ns);
    publish_outputs();
    next_status_ns_ = 0;   // a client's next look at the status sees the request's effect
  }
  if (motor_raw_) {
    // Wall clock: the bridge's state first (its cycle k-1 usually), then the reference of each new
    // plant cycle.
    while (motor_state_.take(motor_state_sample_) == dds::Result::kOk) {
      core_.on_bridge_state(motor_state_sample_, now_ns);
      publish_outputs();
    }
    while (motor_raw_->take(motor_raw_sample_) == dds::Result::kOk) {
      if (motor_raw_->writer_changes_total() != motor_raw_writer_changes_) {
        motor_raw_writer_changes_ = motor_raw_->writer_changes_total();
        core_.on_plant_writer_changed();
      }
      while (tip_state_.take(tip_state_sample_) == dds::Result::kOk) core_.on_tip_state(tip_state_sample_, now_ns);
      const msg::SampleHeader& h = motor_raw_sample_.header();
      if (!core_.on_plant_cycle(h.cycle(), motor_raw_sample_.t_s(), h.stamp_ns(), reference_sample_)) continue;
      count_write(reference_.write_stamped(reference_sample_), "cdcr/reference");
      publish_outputs();
    }
  }
  // Lockstep: every cycle in order (KEEP_LAST 1, one a cycle there).
  while (!motor_raw_ && motor_state_.take(motor_state_sample_) == dds::Result::kOk) {
    // Every estimate up to this cycle: a run starting at cycle k plans its approach from
    // tip_state(k-1), written before the plant started k, so it is here unless delivery lagged (the
    // core logs that).
    while (tip_state_.take(tip_state_sample_) == dds::Result::kOk) core_.on_tip_state(tip_state_sample_, now_ns);
    // A refused cycle (forged, replayed) gets no reference; the ack still says this process is alive.
    if (core_.on_motor_state(motor_state_sample_, now_ns, reference_sample_)) {
      count_write(reference_.write_stamped(reference_sample_), "cdcr/reference");
      publish_outputs();
    }
    acker_.ack(motor_state_sample_.header().cycle());
  }
  acker_.poll_hello(motor_state_.matched_writers() > 0);

  if (now_ns >= next_health_ns_) {
    next_health_ns_ = now_ns + kHealthPeriodNs;
    const HealthInputs inputs{liveness_of(motor_state_), liveness_of(tip_state_),
                              ground_truth_ ? liveness_of(*ground_truth_) : plant_batch_liveness(now_ns)};
    core_.update_health(inputs, now_ns);
    publish_outputs();
  }
  batcher_.poll(now_ns);
  if (now_ns >= next_status_ns_) {
    next_status_ns_ = now_ns + status_period_ns_;
    core_.fill_status(status_sample_);
    count_write(system_status_.write_stamped(status_sample_), "cdcr/system_status");
  }
}

void SupervisorNode::on_batch(const msg::RecordBatch& batch, std::uint64_t now_ns) noexcept {
  const std::uint32_t source = batch.source_id();
  bool truth = false;
  std::uint64_t refused = 0;
  const bool well_formed = dds::for_each_entry(batch, [&](const dds::RecordEntry& e) {
    if (e.topic == msg::RECORD_TOPIC_CABLE_CMD) {
      // A controller batches only its own commands (dds::source_may_batch).
      if (!dds::decode(e, cable_cmd_sample_) || !dds::source_may_batch(source, cable_cmd_sample_)) {
        ++refused;
        return;
      }
      core_.on_cable_cmd(cable_cmd_sample_, now_ns);
    } else if (e.topic == msg::RECORD_TOPIC_GROUND_TRUTH) {
      if (!dds::decode(e, ground_truth_sample_) || !dds::source_may_batch(source, ground_truth_sample_)) {
        ++refused;
        return;
      }
      // A stall of the plant shows as a gap in its stamps (its reader's 5 ms deadline did this), a
      // lost sample as a gap in its sequence numbers: either is a deadline miss of the health table.
      const std::uint64_t seq = ground_truth_sample_.header().seq();
      const std::uint64_t stamp = ground_truth_sample_.header().stamp_ns();
      if (ground_truth_seq_ != 0 && (seq > ground_truth_seq_ + 1 || stamp > ground_truth_stamp_ns_ + kPlantDeadlineNs))
        ++ground_truth_misses_total_;
      ground_truth_seq_ = seq;
      ground_truth_stamp_ns_ = stamp;
      truth = true;
    }
  });
  if (truth) {
    plant_batch_ns_ = now_ns;
    core_.on_ground_truth(now_ns);
  }
  if (!well_formed) ++malformed_batches_total_;
  if (refused > 0) batch_entries_refused_total_.fetch_add(refused, std::memory_order_relaxed);
  if ((refused > 0 || !well_formed) && refusal_log_.allow(now_ns)) {
    spdlog::warn("cdcr/record_batch from source {}: {} entries refused (not its own, or not whole samples){}; "
                 "{} refused and {} malformed batches so far",
                 source, refused, well_formed ? "" : ", the batch malformed", batch_entries_refused_total(),
                 malformed_batches_total_);
  }
}

TopicLiveness SupervisorNode::plant_batch_liveness(std::uint64_t now_ns) noexcept {
  // As the ground-truth reader's liveliness would say (its lease is 1 s): a batch at least every
  // 50 ms while the plant runs.
  constexpr std::uint64_t kBatchLeaseNs = 1'000'000'000;
  const bool alive = plant_batch_ns_ != 0 && now_ns - plant_batch_ns_ <= kBatchLeaseNs;
  if (plant_batches_alive_ && !alive) ++plant_batch_losses_total_;
  plant_batches_alive_ = alive;
  // "Matched" once a plant batch came: on the rig there is no plant, and the plant's health then
  // mirrors the bridge's (SupervisorCore::update_health), as with an unmatched ground-truth reader.
  return {plant_batch_ns_ != 0, alive ? 1 : 0, plant_batch_ns_ != 0 && !alive ? 1 : 0, plant_batch_losses_total_,
          ground_truth_misses_total_};
}

bool SupervisorNode::run() {
  const dds::Wake end = loop_.run(kWaitTimeout, [this](dds::Wake) {
    poll(monotonic_ns());
    return true;
  });
  return end != dds::Wake::kError;
}

int serve(const dds::NodeOptions& options, const std::string& active, const std::string& standby, bool print_config) {
  const config::ConfigFile file = config::ConfigFile::load(options.config_file);
  SupervisorSettings settings = SupervisorSettings::from_config(file);
  if (!active.empty()) settings.default_active = active;
  if (!standby.empty()) settings.default_standby = standby;
  if (!settings.default_active.empty() && settings.default_active == settings.default_standby)
    throw std::invalid_argument("--standby " + settings.default_standby + " must differ from the active controller");
  const model::NominalParams model = config::read_params<model::NominalParams>(file.section("model"));
  if (print_config) {
    const std::string text = config::ConfigPrinter()
                                 .add("supervisor", settings, "cdcr-supervisor serve (supervisor/service/, docs/services.md)")
                                 .add("model", model)
                                 .text();
    std::fwrite(text.data(), 1, text.size(), stdout);
    return cdcr::exit_code::kOk;
  }
  const dds::Participant participant = dds::make_participant(options);
  SupervisorNode node(participant, settings, model, options.clock);
  dds::StopOnSignals stop(node.loop());
  if (!node.run()) {
    spdlog::error("the wait set failed: stopping");
    return cdcr::exit_code::kRuntimeError;
  }
  spdlog::info("stopped (signal {})", stop.last_signal());
  return cdcr::exit_code::kOk;
}

}  // namespace cdcr::supervisor
