#include "shm_tracker.hpp"

#include <unistd.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <string_view>
#include <system_error>

namespace cdcr::dds::test {

namespace fs = std::filesystem;

namespace {

constexpr std::string_view kShmDir = "/dev/shm/";

void add_if_fastdds(std::string_view path, std::set<std::string>& out) {
  if (path.substr(0, kShmDir.size()) != kShmDir) return;
  std::string name(path.substr(kShmDir.size()));
  if (const auto deleted = name.find(" (deleted)"); deleted != std::string::npos) name.resize(deleted);
  if (ShmTracker::is_fastdds_name(name)) out.insert(std::move(name));
}

std::set<std::string> in_use_by_any_process() {
  std::set<std::string> used;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || !std::isdigit(static_cast<unsigned char>(name[0]))) continue;
    const auto files = ShmTracker::files_of(static_cast<pid_t>(std::stol(name)));
    used.insert(files.begin(), files.end());
  }
  return used;
}

}  // namespace

ShmTracker::ShmTracker() {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(std::string(kShmDir), ec)) {
    const std::string name = entry.path().filename().string();
    if (is_fastdds_name(name)) preexisting_.insert(name);
  }
}

bool ShmTracker::is_fastdds_name(const std::string& name) {
  return name.starts_with("fastrtps_") || name.starts_with("sem.fastrtps_") ||
         name.starts_with("fast_datasharing_");
}

std::set<std::string> ShmTracker::files_of(pid_t pid) {
  std::set<std::string> files;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::ifstream maps(proc + "/maps");
  for (std::string line; std::getline(maps, line);) {
    if (const auto slash = line.find('/'); slash != std::string::npos) {
      add_if_fastdds(std::string_view(line).substr(slash), files);
    }
  }
  std::error_code ec;
  for (const auto& fd : fs::directory_iterator(proc + "/fd", ec)) {
    std::error_code link_ec;
    const fs::path target = fs::read_symlink(fd.path(), link_ec);
    if (!link_ec) add_if_fastdds(target.string(), files);
  }
  return files;
}

void ShmTracker::track(pid_t pid) {
  for (const auto& name : files_of(pid)) {
    tracked_.insert(name);
    // A port's mutex and lock file are only open while the port is being set up or locked, so
    // they are rarely caught in /proc: derive them from the port's name.
    if (name.starts_with("fastrtps_port") && !name.ends_with("_el")) {
      tracked_.insert("sem." + name + "_mutex");
      tracked_.insert(name + "_el");
    }
  }
}

std::vector<std::string> ShmTracker::leftovers() const {
  const auto used = in_use_by_any_process();
  std::vector<std::string> left;
  for (const auto& name : tracked_) {
    std::error_code ec;
    if (preexisting_.contains(name) || used.contains(name)) continue;
    if (fs::exists(fs::path(std::string(kShmDir)) / name, ec)) left.push_back(name);
  }
  return left;
}

std::size_t ShmTracker::remove_leftovers() const {
  std::size_t removed = 0;
  for (const auto& name : leftovers()) {
    std::error_code ec;
    if (fs::remove(fs::path(std::string(kShmDir)) / name, ec)) ++removed;
  }
  return removed;
}

}  // namespace cdcr::dds::test
