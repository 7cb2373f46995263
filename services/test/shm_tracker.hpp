#pragma once
// Which Fast DDS shared-memory files (/dev/shm) a test's processes used, and which of them outlive
// the test. Attribution goes through /proc/<pid>/maps and /proc/<pid>/fd while the processes run,
// because segment names carry no pid and parallel tests create their own. Files that were in
// /dev/shm before the tracker was made are not attributed to it: Fast DDS reopens a stale port of a
// process that died earlier (same domain, same participant id) and, not having created it, leaves it.

#include <sys/types.h>

#include <set>
#include <string>
#include <vector>

namespace cdcr::dds::test {

class ShmTracker {
 public:
  /// Snapshots the Fast DDS files already in /dev/shm (never this tracker's leftovers).
  ShmTracker();

  /// Records the Fast DDS files under /dev/shm that `pid` maps or holds open right now.
  void track(pid_t pid);
  const std::set<std::string>& tracked() const noexcept { return tracked_; }
  /// Tracked files that still exist, that no live process maps or holds open and that were not in
  /// /dev/shm before the tracker was made: garbage of the tracked processes.
  std::vector<std::string> leftovers() const;
  /// Unlinks leftovers() (what a SIGKILLed process could not); returns how many.
  std::size_t remove_leftovers() const;

  /// Fast DDS's names: SHM transport segments and ports (fastrtps_*), their semaphores
  /// (sem.fastrtps_*), data-sharing pools (fast_datasharing_*).
  static bool is_fastdds_name(const std::string& name);
  /// Fast DDS files `pid` maps or holds open (names relative to /dev/shm).
  static std::set<std::string> files_of(pid_t pid);

 private:
  std::set<std::string> preexisting_;
  std::set<std::string> tracked_;
};

}  // namespace cdcr::dds::test
