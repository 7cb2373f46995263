#include "tests/support/harness.hpp"

#ifdef CDCR_HAVE_STUDY
#include "tools/sim/closed_loop.hpp"
#include "tools/sim/study_config.hpp"
#endif

namespace cdcr::test_harness {

Stats stats(const std::map<std::uint64_t, double>& values, std::uint64_t from, std::uint64_t to) {
  Stats s;
  double sum = 0;
  for (auto it = values.lower_bound(from); it != values.end() && it->first <= to; ++it) {
    sum += it->second;
    s.max = std::max(s.max, it->second);
    ++s.n;
  }
  s.mean = s.n > 0 ? sum / static_cast<double>(s.n) : 0.0;
  return s;
}

std::vector<std::string> leftover_processes(const std::set<std::string>& exes, std::uint32_t domain) {
  std::vector<std::string> found;
  const std::string marker = "CDCR_DOMAIN=" + std::to_string(domain);
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string pid = entry.path().filename().string();
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    std::error_code link_ec;
    const std::string exe = fs::read_symlink(entry.path() / "exe", link_ec).string();
    if (link_ec || !exes.contains(exe)) continue;
    std::ifstream environ_file(entry.path() / "environ", std::ios::binary);
    std::string env((std::istreambuf_iterator<char>(environ_file)), std::istreambuf_iterator<char>());
    bool ours = false;
    for (std::size_t pos = 0; pos < env.size();) {
      const std::size_t end = env.find('\0', pos);
      if (env.compare(pos, (end == std::string::npos ? env.size() : end) - pos, marker) == 0) ours = true;
      if (end == std::string::npos) break;
      pos = end + 1;
    }
    std::ifstream stat(entry.path() / "stat");
    std::string line;
    std::getline(stat, line);
    const auto paren = line.rfind(')');
    const bool zombie = paren != std::string::npos && paren + 2 < line.size() && line[paren + 2] == 'Z';
    if (ours && !zombie) found.push_back(pid + " " + exe);
  }
  return found;
}

std::optional<OfflineResult> offline_reference(const std::string& algorithm, const std::string& trajectory) {
#ifdef CDCR_HAVE_STUDY
  study::ClosedLoopStudy offline(study::load_study_config());
  const auto result =
      offline.run(study::RunSpec{algorithm, trajectory, true, study::Feedback::kEstimate, 1e-3}, false);
  return OfflineResult{result.metrics.mean_abs_error_cm, result.metrics.peak_error_cm};
#else
  (void)algorithm;
  (void)trajectory;
  return std::nullopt;
#endif
}

std::string describe(const std::vector<std::string>& argv) {
  std::string text;
  for (const auto& a : argv) text += (text.empty() ? "" : " ") + a;
  return text;
}

launch::CommandResult run_tool(const std::vector<std::string>& argv, std::chrono::milliseconds timeout) {
  const auto exe = launch::resolve_executable(argv.front(), {});
  if (!exe) {
    launch::CommandResult r;
    r.status.kind = launch::ExitStatus::Kind::kExited;
    r.status.code = 127;
    r.output = argv.front() + ": not found in PATH";
    return r;
  }
  std::vector<std::string> full = argv;
  full.front() = exe->string();
  return launch::run_command(launch::ProcessSpec{describe(argv), full, {}, {}}, timeout);
}

std::string file_text(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace cdcr::test_harness
