#pragma once
// Internal to services/: the entities behind a Participant, shared by its Writer/Reader cores.

#include <array>
#include <cstdint>
#include <map>
#include <span>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace eprosima::fastdds::dds {
class DomainParticipant;
class Publisher;
class Subscriber;
class Topic;
class TopicDataType;
}  // namespace eprosima::fastdds::dds

namespace cdcr::dds {
struct ParticipantConfig;
}

namespace cdcr::dds::detail {

class ParticipantEvents;

class ParticipantCore {
 public:
  ParticipantCore(std::uint32_t domain_id, const ParticipantConfig& config);
  ~ParticipantCore();
  ParticipantCore(const ParticipantCore&) = delete;
  ParticipantCore& operator=(const ParticipantCore&) = delete;

  /// The topic `topic_name`, created (and its type registered) on first use. Throws
  /// std::invalid_argument if it exists with another type.
  eprosima::fastdds::dds::Topic* topic(std::string_view topic_name,
                                       std::unique_ptr<eprosima::fastdds::dds::TopicDataType> type);

  /// The publisher (subscriber) of the endpoints in DDS partition `partition` ("": the default
  /// partition), created on first use. Not real-time safe. Throws std::runtime_error if DDS refuses it.
  eprosima::fastdds::dds::Publisher* publisher(std::string_view partition = {});
  eprosima::fastdds::dds::Subscriber* subscriber(std::string_view partition = {});
  /// Participant::writer_partition.
  std::size_t writer_partition(const std::array<std::uint8_t, 16>& writer, std::span<char> out) const noexcept;
  const std::string& profiles_file() const noexcept { return profiles_file_; }
  std::uint32_t domain_id() const noexcept { return domain_id_; }
  bool secure() const noexcept { return secure_; }
  /// ParticipantConfig::data_multicast_group (validated), empty when off.
  const std::string& data_multicast_group() const noexcept { return data_multicast_group_; }
  /// Endpoints of this participant that found a remote one on their topic whose QoS cannot match
  /// (each such discovery once; logged as it happens).
  std::uint64_t incompatible_qos_total() const noexcept;
  /// `profile`, or its replacement from ParticipantConfig::reader_profile_overrides.
  std::string_view reader_profile(std::string_view profile) const noexcept {
    for (const auto& [from, to] : reader_profile_overrides_)
      if (from == profile) return to;
    return profile;
  }
  /// True when `used_profile` is one of ParticipantConfig::newest_only_reader_profiles.
  bool newest_only(std::string_view used_profile) const noexcept {
    for (const auto& p : newest_only_reader_profiles_)
      if (p == used_profile) return true;
    return false;
  }

 private:
  void destroy() noexcept;

  std::uint32_t domain_id_;
  std::string profiles_file_;
  bool secure_ = false;
  bool ros2_names_ = false;
  std::vector<std::pair<std::string, std::string>> reader_profile_overrides_;
  std::vector<std::string> newest_only_reader_profiles_;
  std::string data_multicast_group_;
  std::unique_ptr<ParticipantEvents> events_;   // outlives participant_ (deleted in destroy())
  eprosima::fastdds::dds::DomainParticipant* participant_ = nullptr;
  std::mutex mutex_;   // topics_, publishers_, subscribers_
  std::map<std::string, eprosima::fastdds::dds::Topic*, std::less<>> topics_;
  std::map<std::string, eprosima::fastdds::dds::Publisher*, std::less<>> publishers_;     // by partition
  std::map<std::string, eprosima::fastdds::dds::Subscriber*, std::less<>> subscribers_;
};

}  // namespace cdcr::dds::detail
