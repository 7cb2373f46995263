#pragma once
/// @file
/// The DDS domain participant of one process, created from the project's XML QoS profile file.
/// This layer (services/) is the only place raw Fast DDS pointers live: everything above it holds
/// RAII handles (Participant, Writer, Reader, WaitLoop) and the generated value types.

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace cdcr::dds {

namespace detail {
class ParticipantCore;
}

/// A DDS endpoint's GUID (prefix, then entity id): SampleInfo::publication_handle of a sample's writer.
using EndpointGuid = std::array<std::uint8_t, 16>;

/// Highest domain id that fits Fast DDS's default UDP port mapping (7400 + 250 * domain + offsets).
inline constexpr std::uint32_t kMaxDomainId = 232;

/// Environment variable Fast DDS itself reads for the XML profile file; used when no path is given.
inline constexpr const char* kProfilesFileEnv = "FASTRTPS_DEFAULT_PROFILES_FILE";

/// DDS Security of one participant (docs/security.md): the files of identity `identity` in a
/// directory laid out by deploy/security/make_pki.sh:
///   <dir>/identity_ca.pem, <dir>/permissions_ca.pem, <dir>/governance.p7s, <dir>/crl.pem (optional),
///   <dir>/<identity>/cert.pem, <dir>/<identity>/key.pem, <dir>/<identity>/permissions.p7s.
/// With `dir` empty the participant is not secured.
struct SecurityFiles {
  std::string dir;
  std::string identity;
};

/// Everything a participant is made from besides its domain.
struct ParticipantConfig {
  std::string profile;              ///< participant profile name in the loaded files
  std::string profiles_file;        ///< the project's QoS file; empty: FASTRTPS_DEFAULT_PROFILES_FILE
  /// Optional second file, loaded after profiles_file: a host's own participant profiles (its
  /// interface, its discovery server or peers; deploy/hosts/). Empty: none.
  std::string host_profiles_file;
  SecurityFiles security;
  /// Reader profiles this participant replaces by others, {from, to}: the topic table binds one
  /// profile name per topic, and a clock mode picks its own QoS for it (make_participant: the wall
  /// clock's best-effort control readers, docs/performance.md). Empty: every profile as named.
  std::vector<std::pair<std::string, std::string>> reader_profile_overrides{};
  /// Reader profiles (as used, after the overrides) whose readers of a one-writer topic take only the
  /// newest sample of their writer: a take drains the history. For the wall clock's control readers,
  /// to which a superseded cycle is only a late one; their history keeps several samples, so a second
  /// writer's sample arriving between the real one and the take cannot push it out (a KEEP_LAST 1
  /// history would keep the forged one, which the reader then drops: the cycle lost). Empty: every
  /// reader takes its samples oldest first.
  std::vector<std::string> newest_only_reader_profiles{};
  /// An IPv4 multicast group (224.0.0.0/4) on which this participant's best-effort readers listen,
  /// each topic on its own port (data_multicast_port): a writer then sends each sample once for all
  /// of a host's readers of it. Empty: unicast only. make_participant sets it for the wall clock on
  /// the loopback profile (docs/performance.md, "Cheaper hops").
  std::string data_multicast_group{};
  /// ROS 2 tools can see the topics (docs/services.md, "ROS 2 tools"): each topic goes on the wire as
  /// rmw_fastrtps names a ROS 2 topic, "rt/" + name, with its type named as a ROS 2 message
  /// (ros2_type_name). Every participant of a system must agree. Not with `security` (the
  /// permissions name the plain topics): refused.
  bool ros2_names = false;
};

/// rmw_fastrtps's DDS type name of the ROS 2 message a cdcr type stands for:
/// "cdcr::msg::TipState" -> "cdcr_msgs::msg::dds_::TipState_". Other names are returned unchanged.
std::string ros2_type_name(std::string_view dds_type_name);

/// 32-bit FNV-1a of `text`: a hash that is the same on every host and build (std::hash is not), for
/// ids and ports every process must derive alike (controller_id_of, data_multicast_port).
constexpr std::uint32_t fnv1a_32(std::string_view text) noexcept {
  std::uint32_t hash = 2166136261u;
  for (const char c : text) hash = (hash ^ static_cast<unsigned char>(c)) * 16777619u;
  return hash;
}

/// The UDP port of `topic_name` in the data multicast group of domain `domain_id`: 20000 + 32 x domain
/// + a stable (FNV-1a) hash of the name modulo 32, above Fast DDS's own ports (7400 + 250 x domain +
/// offsets < 250 would collide with participants' unicast ports). Two topics sharing a port only cost
/// their readers the other one's samples, which they discard.
std::uint16_t data_multicast_port(std::uint32_t domain_id, std::string_view topic_name) noexcept;

/// One DomainParticipant with a Publisher and a Subscriber for each DDS partition its endpoints use
/// (the default one for most), and the topics its endpoints use.
///
/// Not real-time safe (construction and destruction allocate and talk to the network); create it at
/// startup. Writers and readers share ownership of the underlying entities, so they stay valid even
/// if the Participant object goes first; the DDS participant is deleted with the last of them, in
/// the order DDS requires (endpoints, topics, publisher/subscriber, participant).
class Participant {
 public:
  /// Loads `profiles_file` (empty: the file named by FASTRTPS_DEFAULT_PROFILES_FILE) and creates the
  /// participant `participant_profile` of it in `domain_id`.
  /// Throws std::invalid_argument naming the bad value (domain above kMaxDomainId, no file given and
  /// none in the environment, a file that does not parse, an unknown profile) and
  /// std::runtime_error if Fast DDS refuses to create an entity.
  Participant(std::uint32_t domain_id, const std::string& participant_profile,
              const std::string& profiles_file = {});
  /// As above, with the optional host file loaded after the QoS file and, when config.security.dir
  /// is set, the builtin PKI-DH authentication, Access-Permissions and AES-GCM-GMAC plugins on the
  /// identity's files. Throws std::invalid_argument naming a missing security file or an empty
  /// identity.
  Participant(std::uint32_t domain_id, const ParticipantConfig& config);
  ~Participant();

  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) noexcept = default;
  Participant& operator=(Participant&&) noexcept = default;

  std::uint32_t domain_id() const noexcept;
  /// The XML file the profiles came from (after the environment fallback).
  const std::string& profiles_file() const noexcept;
  /// True when the participant runs with DDS Security.
  bool secure() const noexcept;
  /// Times one of this participant's readers or writers found a remote endpoint on its topic whose
  /// QoS it cannot match (they never exchange data). Each is logged as a warning naming the topic
  /// and the policy: a wrong profile is otherwise silent.
  std::uint64_t incompatible_qos_total() const noexcept;
  /// The DDS partition remote writer `writer` announced in discovery, copied into `out`; its length,
  /// or 0 when the writer is unknown (not discovered yet, or gone), announced no partition or more
  /// than one, or its name does not fit. Under DDS Security the partition was checked against the
  /// writer's signed permissions before it matched. Locks a mutex discovery holds briefly; no
  /// allocation.
  std::size_t writer_partition(const EndpointGuid& writer, std::span<char> out) const noexcept;

  /// For Writer/Reader: the shared entity owner.
  const std::shared_ptr<detail::ParticipantCore>& core() const noexcept { return core_; }

 private:
  std::shared_ptr<detail::ParticipantCore> core_;
};

}  // namespace cdcr::dds
