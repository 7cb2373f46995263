#pragma once
/// @file
/// The project's topics (architecture.md's table): names, sample types and QoS profiles.
/// Usage: `cdcr::dds::Writer<cdcr::msg::CableCmd> w(participant, cdcr::dds::topics::kCableCmd);`

#include <string_view>

#include "idl/cdcr_msgsPubSubTypes.h"
#include "services/endpoint.hpp"

namespace cdcr::dds {

#define CDCR_DDS_PUBSUB_TYPE(T)          \
  template <>                            \
  struct PubSubTypeOf<::cdcr::msg::T> {  \
    using type = ::cdcr::msg::T##PubSubType; \
  }
CDCR_DDS_PUBSUB_TYPE(ImuRaw);
CDCR_DDS_PUBSUB_TYPE(MotorRaw);
CDCR_DDS_PUBSUB_TYPE(MotorTorqueCmd);
CDCR_DDS_PUBSUB_TYPE(GroundTruth);
CDCR_DDS_PUBSUB_TYPE(TipState);
CDCR_DDS_PUBSUB_TYPE(MotorState);
CDCR_DDS_PUBSUB_TYPE(Reference);
CDCR_DDS_PUBSUB_TYPE(CableCmd);
CDCR_DDS_PUBSUB_TYPE(ControllerStatus);
CDCR_DDS_PUBSUB_TYPE(ActiveController);
CDCR_DDS_PUBSUB_TYPE(SupervisorRequest);
CDCR_DDS_PUBSUB_TYPE(SupervisorReply);
CDCR_DDS_PUBSUB_TYPE(SystemStatus);
CDCR_DDS_PUBSUB_TYPE(SimClock);
CDCR_DDS_PUBSUB_TYPE(StepAck);
CDCR_DDS_PUBSUB_TYPE(RecordBatch);
#undef CDCR_DDS_PUBSUB_TYPE

/// Participant and endpoint profile names of deploy/qos/cdcr_qos.xml.
namespace qos {
inline constexpr std::string_view kParticipantLocal = "cdcr_local";          ///< SHM + UDP loopback
inline constexpr std::string_view kParticipantLocalUdp = "cdcr_local_udp";   ///< UDP loopback only
inline constexpr std::string_view kControlWriter = "control_writer";
inline constexpr std::string_view kControlReader = "control_reader";
/// The wall clock's control_reader: best effort (make_participant swaps it in; docs/performance.md).
inline constexpr std::string_view kControlReaderWall = "control_reader_wall";
/// control_reader with 8 samples per instance: the motor bridge's cable_cmd (every command taken).
inline constexpr std::string_view kCableCmdReader = "cable_cmd_reader";
inline constexpr std::string_view kCableCmdReaderWall = "cable_cmd_reader_wall";
inline constexpr std::string_view kImuWriter = "imu_writer";
inline constexpr std::string_view kImuReader = "imu_reader";
inline constexpr std::string_view kStatusWriter = "status_writer";
inline constexpr std::string_view kStatusReader = "status_reader";
inline constexpr std::string_view kCommandWriter = "command_writer";
inline constexpr std::string_view kCommandReader = "command_reader";
inline constexpr std::string_view kLatchedWriter = "latched_writer";
inline constexpr std::string_view kLatchedReader = "latched_reader";
/// The recorder's reader of a latched topic: transient local as kLatchedReader, with a history deep
/// enough that a burst (a FAULT, a restated decision) is taken whole.
inline constexpr std::string_view kLatchedRecordReader = "latched_record_reader";
inline constexpr std::string_view kLockstepWriter = "lockstep_writer";
inline constexpr std::string_view kLockstepReader = "lockstep_reader";
inline constexpr std::string_view kRecordReader = "record_reader";   ///< any topic, deep history
inline constexpr std::string_view kRecordReaderWall = "record_reader_wall";   ///< its best-effort twin
/// cdcr/record_batch: reliable, 2 s of batches per source (services/record_batch.hpp).
inline constexpr std::string_view kRecordBatchWriter = "record_batch_writer";
inline constexpr std::string_view kRecordBatchReader = "record_batch_reader";
}  // namespace qos

namespace topics {
inline constexpr TopicSpec<msg::ImuRaw> kImuRaw{
    "rig/imu_raw", qos::kImuWriter, qos::kImuReader, Writers::kOne};
inline constexpr TopicSpec<msg::MotorRaw> kMotorRaw{
    "rig/motor_raw", qos::kControlWriter, qos::kControlReader, Writers::kOne};
inline constexpr TopicSpec<msg::MotorTorqueCmd> kMotorTorqueCmd{
    "rig/motor_torque_cmd", qos::kControlWriter, qos::kControlReader, Writers::kOne};
inline constexpr TopicSpec<msg::GroundTruth> kGroundTruth{
    "sim/ground_truth", qos::kControlWriter, qos::kControlReader, Writers::kOne};
inline constexpr TopicSpec<msg::TipState> kTipState{
    "cdcr/tip_state", qos::kControlWriter, qos::kControlReader, Writers::kOne};
inline constexpr TopicSpec<msg::MotorState> kMotorState{
    "cdcr/motor_state", qos::kControlWriter, qos::kControlReader, Writers::kOne};
inline constexpr TopicSpec<msg::Reference> kReference{
    "cdcr/reference", qos::kControlWriter, qos::kControlReader, Writers::kOne};
/// Each controller writes its commands in the partition kControllerPartitionPrefix + its name
/// (controller_partition, services/controller_names.hpp): the bridge takes a command only under the
/// id of its writer's partition.
inline constexpr std::string_view kControllerPartitionPrefix = "controller-";
inline constexpr TopicSpec<msg::CableCmd> kCableCmd{
    "cdcr/cable_cmd", qos::kControlWriter, qos::kControlReader, Writers::kAny, "controller-*"};
inline constexpr TopicSpec<msg::ControllerStatus> kControllerStatus{
    "cdcr/controller_status", qos::kStatusWriter, qos::kStatusReader};
inline constexpr TopicSpec<msg::ActiveController> kActiveController{
    "cdcr/active_controller", qos::kLatchedWriter, qos::kLatchedReader};
inline constexpr TopicSpec<msg::SupervisorRequest> kSupervisorRequest{
    "cdcr/supervisor_request", qos::kCommandWriter, qos::kCommandReader};
inline constexpr TopicSpec<msg::SupervisorReply> kSupervisorReply{
    "cdcr/supervisor_reply", qos::kCommandWriter, qos::kCommandReader};
inline constexpr TopicSpec<msg::SystemStatus> kSystemStatus{
    "cdcr/system_status", qos::kLatchedWriter, qos::kLatchedReader};
inline constexpr TopicSpec<msg::SimClock> kSimClock{
    "sim/clock", qos::kLockstepWriter, qos::kLockstepReader};
inline constexpr TopicSpec<msg::StepAck> kStepAck{
    "sim/step_ack", qos::kLockstepWriter, qos::kLockstepReader};
/// Each source writes its batches in the partition of its identity (service_partition,
/// controller_partition; services/controller_names.hpp): a batch is taken only under its writer's id.
inline constexpr TopicSpec<msg::RecordBatch> kRecordBatch{
    "cdcr/record_batch", qos::kRecordBatchWriter, qos::kRecordBatchReader, Writers::kAny, "*"};
}  // namespace topics

}  // namespace cdcr::dds
