#include "services/participant.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <spdlog/spdlog.h>

#include "services/participant_core.hpp"

namespace cdcr::dds {

namespace fdds = eprosima::fastdds::dds;
using eprosima::fastrtps::types::ReturnCode_t;

namespace detail {

namespace {

std::string_view policy_name(fdds::QosPolicyId_t id) noexcept {
  switch (id) {
    case fdds::DURABILITY_QOS_POLICY_ID: return "durability";
    case fdds::PRESENTATION_QOS_POLICY_ID: return "presentation";
    case fdds::DEADLINE_QOS_POLICY_ID: return "deadline";
    case fdds::LATENCYBUDGET_QOS_POLICY_ID: return "latency budget";
    case fdds::OWNERSHIP_QOS_POLICY_ID: return "ownership";
    case fdds::LIVELINESS_QOS_POLICY_ID: return "liveliness";
    case fdds::RELIABILITY_QOS_POLICY_ID: return "reliability";
    case fdds::DESTINATIONORDER_QOS_POLICY_ID: return "destination order";
    case fdds::DATAREPRESENTATION_QOS_POLICY_ID: return "data representation";
    case fdds::DISABLEPOSITIVEACKS_QOS_POLICY_ID: return "disable positive acks";
    default: return "another policy";
  }
}

}  // namespace

/// Fast DDS calls the participant's listener for the statuses its endpoints do not handle (they
/// have none) and for discovery. Enabled: the two incompatible-QoS statuses, and the partitions of
/// discovered writers (for Participant::writer_partition). Discovery-time events, never on the data path.
class ParticipantEvents final : public fdds::DomainParticipantListener {
 public:
  /// Discovered writers with a partition kept at most: a participant announcing writers without end
  /// cannot exhaust memory; a writer beyond this has no known partition (its samples are unbound).
  static constexpr std::size_t kMaxPartitionedWriters = 1024;
  /// And from one remote participant (a service has a handful): one cannot fill the table alone.
  static constexpr std::size_t kMaxWritersAParticipant = 16;

  void on_requested_incompatible_qos(fdds::DataReader* reader,
                                     const fdds::RequestedIncompatibleQosStatus& status) override {
    total_.fetch_add(1, std::memory_order_relaxed);
    spdlog::warn("reader of '{}': a writer on the topic offers an incompatible {} QoS; they never match ({} times "
                 "on this reader)",
                 reader->get_topicdescription()->get_name(), policy_name(status.last_policy_id), status.total_count);
  }
  void on_offered_incompatible_qos(fdds::DataWriter* writer, const fdds::OfferedIncompatibleQosStatus& status) override {
    total_.fetch_add(1, std::memory_order_relaxed);
    spdlog::warn("writer of '{}': a reader on the topic requests an incompatible {} QoS; they never match ({} times "
                 "on this writer)",
                 writer->get_topic()->get_name(), policy_name(status.last_policy_id), status.total_count);
  }
  void on_publisher_discovery(fdds::DomainParticipant* /*participant*/,
                              eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    using Info = eprosima::fastrtps::rtps::WriterDiscoveryInfo;
    EndpointGuid guid{};
    const auto& g = info.info.guid();
    std::copy(std::begin(g.guidPrefix.value), std::end(g.guidPrefix.value), guid.begin());
    std::copy(std::begin(g.entityId.value), std::end(g.entityId.value), guid.begin() + 12);
    std::array<std::uint8_t, 12> prefix{};
    std::copy(guid.begin(), guid.begin() + 12, prefix.begin());
    std::lock_guard lock(mutex_);
    const auto it = partitions_.find(guid);
    if (info.status == Info::REMOVED_WRITER) {
      if (it != partitions_.end()) {
        partitions_.erase(it);
        if (--writers_of_[prefix] == 0) writers_of_.erase(prefix);
      }
      return;
    }
    if (it != partitions_.end()) {
      // Only the partition a writer matched with counts: DDS Security checked that one against its
      // permissions, and does not check a partition changed afterwards (Publisher::set_qos).
      if (info.status == Info::CHANGED_QOS_WRITER && info.info.m_qos.m_partition.names() != std::vector{it->second})
        spdlog::warn("discovery: a writer of '{}' changed its partition from '{}': still taken as '{}'",
                     info.info.topicName().to_string(), it->second, it->second);
      return;
    }
    const std::vector<std::string> names = info.info.m_qos.m_partition.names();
    if (names.empty()) return;   // the default partition: names no source (not kept, nothing to keep)
    const auto count = writers_of_.find(prefix);
    if (partitions_.size() >= kMaxPartitionedWriters ||
        (count != writers_of_.end() && count->second >= kMaxWritersAParticipant)) {
      if (overflows_++ == 0)
        spdlog::warn("discovery: more than {} writers with a partition ({} from one participant); the partitions "
                     "of further ones are not kept (their samples are refused)",
                     kMaxPartitionedWriters, kMaxWritersAParticipant);
      return;
    }
    // Exactly one partition, announced at discovery, names a source. Several, or one that appears
    // only with a later change (a writer moved out of the default partition): kept as "", which
    // names nothing, for as long as the writer lives.
    const bool names_a_source = info.status == Info::DISCOVERED_WRITER && names.size() == 1;
    partitions_.emplace(guid, names_a_source ? names[0] : std::string());
    ++writers_of_[prefix];
  }
  std::size_t writer_partition(const EndpointGuid& writer, std::span<char> out) const noexcept {
    std::lock_guard lock(mutex_);
    const auto it = partitions_.find(writer);
    if (it == partitions_.end() || it->second.empty() || it->second.size() > out.size()) return 0;
    std::copy(it->second.begin(), it->second.end(), out.begin());
    return it->second.size();
  }
  std::uint64_t total() const noexcept { return total_.load(std::memory_order_relaxed); }

 private:
  std::atomic<std::uint64_t> total_{0};
  mutable std::mutex mutex_;
  std::map<EndpointGuid, std::string> partitions_;
  std::map<std::array<std::uint8_t, 12>, std::size_t> writers_of_;   // partitions_ entries by participant
  std::uint64_t overflows_ = 0;
};

namespace {

std::string resolve_profiles_file(const std::string& profiles_file) {
  if (!profiles_file.empty()) return profiles_file;
  const char* env = std::getenv(kProfilesFileEnv);
  if (env == nullptr || *env == '\0') {
    throw std::invalid_argument(std::string("dds: no QoS profile file given and ") + kProfilesFileEnv +
                                " is not set");
  }
  return env;
}

// The factory is a process-wide singleton; loading a file it already parsed is a no-op for it, but
// serialise the calls anyway (participants may be created from several threads).
std::mutex& factory_mutex() {
  static std::mutex m;
  return m;
}

// The builtin plugins' properties (Fast DDS security docs) on the identity's files.
void add_security_properties(const SecurityFiles& security, fdds::DomainParticipantQos& qos) {
  namespace fs = std::filesystem;
  if (security.identity.empty())
    throw std::invalid_argument("dds: security directory '" + security.dir +
                                "' given without an identity (--identity NAME, env CDCR_IDENTITY)");
  const fs::path dir(security.dir);
  const auto required = [](const fs::path& file) {
    if (!fs::is_regular_file(file))
      throw std::invalid_argument("dds: security file '" + file.string() +
                                  "' does not exist (make it with deploy/security/make_pki.sh)");
    return "file://" + fs::absolute(file).string();   // Fast DDS 2.9 accepts only file:// URIs
  };
  auto& properties = qos.properties().properties();
  const auto set = [&properties](const std::string& name, const std::string& value) {
    properties.emplace_back(name, value);
  };
  const fs::path identity = dir / security.identity;
  const std::string auth = "dds.sec.auth.builtin.PKI-DH.";
  const std::string access = "dds.sec.access.builtin.Access-Permissions.";
  set("dds.sec.auth.plugin", "builtin.PKI-DH");
  set(auth + "identity_ca", required(dir / "identity_ca.pem"));
  set(auth + "identity_certificate", required(identity / "cert.pem"));
  set(auth + "private_key", required(identity / "key.pem"));
  if (fs::exists(dir / "crl.pem")) set(auth + "identity_crl", required(dir / "crl.pem"));
  set("dds.sec.access.plugin", "builtin.Access-Permissions");
  set(access + "permissions_ca", required(dir / "permissions_ca.pem"));
  set(access + "governance", required(dir / "governance.p7s"));
  set(access + "permissions", required(identity / "permissions.p7s"));
  set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace

ParticipantCore::ParticipantCore(std::uint32_t domain_id, const ParticipantConfig& config)
    : domain_id_(domain_id),
      profiles_file_(resolve_profiles_file(config.profiles_file)),
      ros2_names_(config.ros2_names),
      reader_profile_overrides_(config.reader_profile_overrides),
      newest_only_reader_profiles_(config.newest_only_reader_profiles),
      data_multicast_group_(config.data_multicast_group) {
  if (ros2_names_ && !config.security.dir.empty())
    throw std::invalid_argument("dds: ROS 2 topic names (CDCR_ROS2_NAMES) with DDS Security: the permissions "
                                "(deploy/security/make_pki.sh) name the plain topics, not rt/...; use one or the other");
  if (!data_multicast_group_.empty()) {
    in_addr address{};
    const bool parsed = ::inet_pton(AF_INET, data_multicast_group_.c_str(), &address) == 1;
    const std::uint32_t first_octet = parsed ? (ntohl(address.s_addr) >> 24) : 0;
    if (!parsed || first_octet < 224 || first_octet > 239)
      throw std::invalid_argument("dds: data multicast group '" + data_multicast_group_ +
                                  "' is not an IPv4 multicast address (224.0.0.0 to 239.255.255.255)");
  }
  if (domain_id > kMaxDomainId) {
    throw std::invalid_argument("dds: domain_id = " + std::to_string(domain_id) +
                                " is above the maximum " + std::to_string(kMaxDomainId));
  }
  const std::string& participant_profile = config.profile;
  auto* factory = fdds::DomainParticipantFactory::get_instance();
  std::lock_guard lock(factory_mutex());
  for (const std::string& file : {profiles_file_, config.host_profiles_file}) {
    if (file.empty()) continue;
    if (factory->load_XML_profiles_file(file) != ReturnCode_t::RETCODE_OK) {
      throw std::invalid_argument("dds: QoS profile file '" + file +
                                  "' cannot be read or does not parse (Fast DDS logged why)");
    }
  }
  fdds::DomainParticipantQos qos;
  if (factory->get_participant_qos_from_profile(participant_profile, qos) != ReturnCode_t::RETCODE_OK) {
    throw std::invalid_argument("dds: participant profile '" + participant_profile + "' is not in '" +
                                profiles_file_ + "'" +
                                (config.host_profiles_file.empty() ? "" : " nor in '" + config.host_profiles_file + "'"));
  }
  if (!config.security.dir.empty()) {
    add_security_properties(config.security, qos);
    secure_ = true;
  }
  events_ = std::make_unique<ParticipantEvents>();
  participant_ = factory->create_participant(
      static_cast<fdds::DomainId_t>(domain_id), qos, events_.get(),
      fdds::StatusMask::requested_incompatible_qos() << fdds::StatusMask::offered_incompatible_qos());
  if (participant_ == nullptr) {
    throw std::runtime_error("dds: cannot create participant '" + participant_profile + "' in domain " +
                             std::to_string(domain_id) +
                             (secure_ ? " (security on: Fast DDS logged why the certificates or permissions were refused)" : ""));
  }
  try {
    publisher();
    subscriber();
  } catch (const std::exception&) {
    destroy();
    throw;
  }
}

fdds::Publisher* ParticipantCore::publisher(std::string_view partition) {
  std::lock_guard lock(mutex_);
  if (const auto it = publishers_.find(partition); it != publishers_.end()) return it->second;
  fdds::PublisherQos qos = fdds::PUBLISHER_QOS_DEFAULT;
  if (!partition.empty()) qos.partition().push_back(std::string(partition).c_str());
  fdds::Publisher* publisher = participant_->create_publisher(qos);
  if (publisher == nullptr)
    throw std::runtime_error("dds: cannot create the publisher of partition '" + std::string(partition) + "'");
  publishers_.emplace(std::string(partition), publisher);
  return publisher;
}

fdds::Subscriber* ParticipantCore::subscriber(std::string_view partition) {
  std::lock_guard lock(mutex_);
  if (const auto it = subscribers_.find(partition); it != subscribers_.end()) return it->second;
  fdds::SubscriberQos qos = fdds::SUBSCRIBER_QOS_DEFAULT;
  if (!partition.empty()) qos.partition().push_back(std::string(partition).c_str());
  fdds::Subscriber* subscriber = participant_->create_subscriber(qos);
  if (subscriber == nullptr)
    throw std::runtime_error("dds: cannot create the subscriber of partition '" + std::string(partition) + "'");
  subscribers_.emplace(std::string(partition), subscriber);
  return subscriber;
}

std::size_t ParticipantCore::writer_partition(const EndpointGuid& writer, std::span<char> out) const noexcept {
  return events_ ? events_->writer_partition(writer, out) : 0;
}

ParticipantCore::~ParticipantCore() { destroy(); }

std::uint64_t ParticipantCore::incompatible_qos_total() const noexcept { return events_ ? events_->total() : 0; }

void ParticipantCore::destroy() noexcept {
  if (participant_ == nullptr) return;
  // Endpoints are gone already (each holds this core); what remains: topics, publisher, subscriber.
  {
    std::lock_guard lock(mutex_);
    for (auto& [name, topic] : topics_) participant_->delete_topic(topic);
    topics_.clear();
  }
  {
    std::lock_guard lock(mutex_);
    for (auto& [partition, publisher] : publishers_) participant_->delete_publisher(publisher);
    for (auto& [partition, subscriber] : subscribers_) participant_->delete_subscriber(subscriber);
    publishers_.clear();
    subscribers_.clear();
  }
  participant_->delete_contained_entities();   // anything left behind (nothing, normally)
  fdds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  participant_ = nullptr;
}

fdds::Topic* ParticipantCore::topic(std::string_view topic_name,
                                    std::unique_ptr<fdds::TopicDataType> type) {
  const std::string name(topic_name);
  // The ROS 2 form on the wire only; the table keeps the project's names.
  const std::string wire_name = ros2_names_ ? "rt/" + name : name;
  if (ros2_names_) type->setName(ros2_type_name(type->getName()).c_str());
  const std::string type_name = type->getName();
  std::lock_guard lock(mutex_);
  if (auto it = topics_.find(name); it != topics_.end()) {
    if (it->second->get_type_name() != type_name) {
      throw std::invalid_argument("dds: topic '" + name + "' already has type '" +
                                  it->second->get_type_name() + "', not '" + type_name + "'");
    }
    return it->second;
  }
  if (participant_->find_type(type_name).empty()) {
    fdds::TypeSupport support(type.release());
    if (support.register_type(participant_) != ReturnCode_t::RETCODE_OK) {
      throw std::runtime_error("dds: cannot register type '" + type_name + "'");
    }
  }
  fdds::Topic* created = participant_->create_topic(wire_name, type_name, fdds::TOPIC_QOS_DEFAULT);
  if (created == nullptr) {
    throw std::runtime_error("dds: cannot create topic '" + wire_name + "' of type '" + type_name + "'");
  }
  topics_.emplace(name, created);
  return created;
}

}  // namespace detail

std::string ros2_type_name(std::string_view dds_type_name) {
  constexpr std::string_view kModule = "cdcr::msg::";
  if (!dds_type_name.starts_with(kModule) || dds_type_name.size() == kModule.size()) return std::string(dds_type_name);
  return "cdcr_msgs::msg::dds_::" + std::string(dds_type_name.substr(kModule.size())) + "_";
}

std::uint16_t data_multicast_port(std::uint32_t domain_id, std::string_view topic_name) noexcept {
  return static_cast<std::uint16_t>(20000u + 32u * domain_id + fnv1a_32(topic_name) % 32u);
}

Participant::Participant(std::uint32_t domain_id, const std::string& participant_profile,
                         const std::string& profiles_file)
    : Participant(domain_id, ParticipantConfig{participant_profile, profiles_file, {}, {}}) {}

Participant::Participant(std::uint32_t domain_id, const ParticipantConfig& config)
    : core_(std::make_shared<detail::ParticipantCore>(domain_id, config)) {}

Participant::~Participant() = default;

std::uint32_t Participant::domain_id() const noexcept { return core_->domain_id(); }

const std::string& Participant::profiles_file() const noexcept { return core_->profiles_file(); }

bool Participant::secure() const noexcept { return core_->secure(); }
std::uint64_t Participant::incompatible_qos_total() const noexcept { return core_->incompatible_qos_total(); }

std::size_t Participant::writer_partition(const EndpointGuid& writer, std::span<char> out) const noexcept {
  return core_->writer_partition(writer, out);
}

}  // namespace cdcr::dds
