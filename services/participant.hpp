#pragma once
/// @file
/// The DDS domain participant of one process, created from the project's XML QoS profile file.
/// This layer (services/) is the only place raw Fast DDS pointers live: everything above it holds
/// RAII handles (Participant, Writer, Reader, WaitLoop) and the generated value types.

#include <cstdint>
#include <memory>
#include <string>

namespace cdcr::dds {

namespace detail {
class ParticipantCore;
}

/// Highest domain id that fits Fast DDS's default UDP port mapping (7400 + 250 * domain + offsets).
inline constexpr std::uint32_t kMaxDomainId = 232;

/// Environment variable Fast DDS itself reads for the XML profile file; used when no path is given.
inline constexpr const char* kProfilesFileEnv = "FASTRTPS_DEFAULT_PROFILES_FILE";

/// One DomainParticipant with one Publisher and one Subscriber, and the topics its endpoints use.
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
  ~Participant();

  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  Participant(Participant&&) noexcept = default;
  Participant& operator=(Participant&&) noexcept = default;

  std::uint32_t domain_id() const noexcept;
  /// The XML file the profiles came from (after the environment fallback).
  const std::string& profiles_file() const noexcept;

  /// For Writer/Reader: the shared entity owner.
  const std::shared_ptr<detail::ParticipantCore>& core() const noexcept { return core_; }

 private:
  std::shared_ptr<detail::ParticipantCore> core_;
};

}  // namespace cdcr::dds
