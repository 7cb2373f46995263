#include "tools/launch/process_group.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <cerrno>

#include "tools/launch/test/test_util.hpp"

namespace cdcr::launch {
namespace {

using namespace std::chrono_literals;
using test::alive;
using test::read_pid;
using test::TempDir;
using test::wait_until;

ProcessSpec sh(const std::string& name, const std::string& script, std::filesystem::path log = {}) {
  return ProcessSpec{name, {"/bin/sh", "-c", script}, {}, std::move(log)};
}

// No zombie of ours: the child has been reaped.
bool reaped(pid_t pid) { return ::waitpid(pid, nullptr, WNOHANG) == -1 && errno == ECHILD; }

TEST(ProcessGroup, ReportsExitCodeAndReaps) {
  ProcessGroup group;
  const auto id = group.start(sh("three", "exit 3"));
  const ExitStatus s = group.wait(id, 10s);
  ASSERT_EQ(s.kind, ExitStatus::Kind::kExited);
  EXPECT_EQ(s.code, 3);
  EXPECT_FALSE(s.success());
  EXPECT_EQ(s.describe(), "exit code 3");
  EXPECT_TRUE(reaped(group.pid(id)));
}

TEST(ProcessGroup, ReportsTheSignalThatEndedAChild) {
  ProcessGroup group;
  const auto id = group.start(sh("sleeper", "exec sleep 30"));
  EXPECT_TRUE(group.running(id));
  EXPECT_TRUE(group.signal(id, SIGKILL));
  const ExitStatus s = group.wait(id, 10s);
  ASSERT_EQ(s.kind, ExitStatus::Kind::kSignaled);
  EXPECT_EQ(s.signal, SIGKILL);
  EXPECT_EQ(s.describe(), "signal 9 (KILL)");
  EXPECT_FALSE(group.signal(id, SIGTERM));   // it has ended: nothing to signal
}

TEST(ProcessGroup, PassesEnvironmentAndWritesTheLog) {
  TempDir dir;
  ProcessGroup group;
  ProcessSpec spec = sh("env", "echo \"value=$CDCR_TEST_VALUE\"; echo to-stderr >&2", dir / "logs/env.log");
  spec.env["CDCR_TEST_VALUE"] = "42";
  const auto id = group.start(spec);
  ASSERT_TRUE(group.wait(id, 10s).success());
  const std::string log = test::read_file(dir / "logs/env.log");
  EXPECT_NE(log.find("value=42"), std::string::npos) << log;
  EXPECT_NE(log.find("to-stderr"), std::string::npos) << log;
}

TEST(ProcessGroup, ChildRunsInItsOwnProcessGroupWithDefaultSignals) {
  ProcessGroup group;
  struct sigaction ignore {}, previous {};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGTERM, &ignore, &previous);
  const auto id = group.start(sh("pgid", "exec sleep 30"));
  ::sigaction(SIGTERM, &previous, nullptr);
  EXPECT_EQ(::getpgid(group.pid(id)), group.pid(id));
  EXPECT_NE(::getpgid(group.pid(id)), ::getpgrp());
  // SIGTERM is at its default in the child (exits by the signal), even if the parent ignores it.
  EXPECT_EQ(group.stop(id, 5s).signal, SIGTERM);
}

TEST(ProcessGroup, StopEscalatesToSigkillAndReachesGrandchildren) {
  TempDir dir;
  ProcessGroup group(200ms);
  // Ignores SIGTERM, and so does its background child (ignored signals survive exec).
  const auto id = group.start(
      sh("stubborn", "trap '' TERM; sleep 30 & echo $! > " + (dir / "grandchild").string() + "; wait; sleep 30"));
  std::optional<pid_t> grandchild;
  ASSERT_TRUE(wait_until([&] { return (grandchild = read_pid(dir / "grandchild")).has_value(); }, 10s));
  ASSERT_TRUE(alive(*grandchild));
  const auto t0 = std::chrono::steady_clock::now();
  const ExitStatus s = group.stop(id);
  EXPECT_EQ(s.kind, ExitStatus::Kind::kSignaled);
  EXPECT_EQ(s.signal, SIGKILL);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 200ms);   // the grace was granted
  EXPECT_TRUE(reaped(group.pid(id)));
  EXPECT_TRUE(wait_until([&] { return !alive(*grandchild); }, 5s)) << "grandchild " << *grandchild << " survived";
}

TEST(ProcessGroup, StopOfACooperativeChildReturnsItsExitCode) {
  TempDir dir;
  ProcessGroup group;
  // The SIGTERM must come after the trap is set: the child says so through a file.
  const auto id = group.start(
      sh("polite", "trap 'exit 0' TERM; touch " + (dir / "trapped").string() + "; while :; do sleep 0.05; done"));
  ASSERT_TRUE(wait_until([&] { return std::filesystem::exists(dir / "trapped"); }, 10s));
  const ExitStatus s = group.stop(id, 5s);
  EXPECT_TRUE(s.success()) << s.describe();
}

TEST(ProcessGroup, DestructorStopsAndReapsLeftovers) {
  TempDir dir;
  pid_t leader = -1;
  std::optional<pid_t> grandchild;
  {
    ProcessGroup group(300ms);
    const auto id = group.start(
        sh("leftover", "trap '' TERM; sleep 30 & echo $! > " + (dir / "grandchild").string() + "; wait"));
    leader = group.pid(id);
    ASSERT_TRUE(wait_until([&] { return (grandchild = read_pid(dir / "grandchild")).has_value(); }, 10s));
    ASSERT_TRUE(alive(leader));
  }
  EXPECT_TRUE(reaped(leader));
  EXPECT_FALSE(alive(leader));
  EXPECT_TRUE(wait_until([&] { return !alive(*grandchild); }, 5s));
}

TEST(ProcessGroup, ChildDiesWithItsParent) {
  // A parent that dies without stopping its child (no destructor runs after _exit).
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t parent = ::fork();
  ASSERT_GE(parent, 0);
  if (parent == 0) {
    ::close(fds[0]);
    auto* group = new ProcessGroup;   // leaked on purpose
    const pid_t child = group->pid(group->start(sh("orphan", "exec sleep 30")));
    [[maybe_unused]] const ssize_t n = ::write(fds[1], &child, sizeof child);
    ::_exit(0);
  }
  ::close(fds[1]);
  pid_t child = -1;
  ASSERT_EQ(::read(fds[0], &child, sizeof child), static_cast<ssize_t>(sizeof child));
  ::close(fds[0]);
  ASSERT_EQ(::waitpid(parent, nullptr, 0), parent);
  EXPECT_TRUE(wait_until([&] { return !alive(child); }, 5s)) << "child " << child << " outlived its parent";
}

TEST(ProcessGroup, StartOfAMissingExecutableThrowsNamingIt) {
  ProcessGroup group;
  try {
    group.start(ProcessSpec{"ghost", {"/nonexistent/cdcr-ghost"}, {}, {}});
    FAIL() << "no exception";
  } catch (const std::system_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/cdcr-ghost"), std::string::npos) << e.what();
  }
  EXPECT_EQ(group.running_count(), 0u);
}

TEST(RunCommand, CapturesOutputAndExitCode) {
  const CommandResult r = run_command(sh("echo", "echo out; echo err >&2; exit 4"), 10s);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(r.status.kind, ExitStatus::Kind::kExited);
  EXPECT_EQ(r.status.code, 4);
  EXPECT_NE(r.output.find("out\n"), std::string::npos);
  EXPECT_NE(r.output.find("err\n"), std::string::npos);
}

TEST(RunCommand, TimeoutKillsTheCommandAndItsChildren) {
  TempDir dir;
  const auto t0 = std::chrono::steady_clock::now();
  const CommandResult r = run_command(
      sh("hang", "sleep 30 & echo $! > " + (dir / "grandchild").string() + "; echo started; wait"), 300ms, {}, 200ms);
  EXPECT_TRUE(r.timed_out);
  EXPECT_FALSE(r.status.running());
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 5s);
  EXPECT_NE(r.output.find("started"), std::string::npos);
  const auto grandchild = read_pid(dir / "grandchild");
  ASSERT_TRUE(grandchild.has_value());
  EXPECT_TRUE(wait_until([&] { return !alive(*grandchild); }, 5s));
}

TEST(RunCommand, KeepGoingFalseAbortsIt) {
  int calls = 0;
  const CommandResult r = run_command(sh("hang", "exec sleep 30"), 20s, [&] { return ++calls < 3; });
  EXPECT_TRUE(r.aborted);
  EXPECT_FALSE(r.timed_out);
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(r.status.signal, SIGTERM);
}

TEST(RunCommand, OutputOfAChildThatOutlivesTheCommandDoesNotBlockIt) {
  // The background sleep keeps the pipe open; the command's own end decides, and its group is killed.
  const CommandResult r = run_command(sh("bg", "sleep 30 & echo done"), 10s);
  EXPECT_FALSE(r.timed_out);
  EXPECT_TRUE(r.status.success());
  EXPECT_LT(r.elapsed, 5s);
}

TEST(Signals, ParseAndName) {
  EXPECT_EQ(parse_signal("KILL"), SIGKILL);
  EXPECT_EQ(parse_signal("sigterm"), SIGTERM);
  EXPECT_EQ(parse_signal("2"), SIGINT);
  EXPECT_THROW(parse_signal("NOPE"), std::invalid_argument);
  EXPECT_EQ(signal_name(SIGTERM), "TERM");
}

TEST(ResolveExecutable, PrefersTheFirstDirectoryThenPath) {
  TempDir dir;
  const auto tool = dir / "sh";
  test::write_file(tool, "#!/bin/sh\n");
  ::chmod(tool.c_str(), 0755);
  EXPECT_EQ(resolve_executable("sh", dir.path()), tool);
  const auto on_path = resolve_executable("sh", "/nonexistent");
  ASSERT_TRUE(on_path.has_value());
  EXPECT_NE(*on_path, tool);
  EXPECT_FALSE(resolve_executable("cdcr-no-such-tool", dir.path()).has_value());
  test::write_file(dir / "not-executable", "x");
  EXPECT_FALSE(resolve_executable("not-executable", dir.path()).has_value());
}

TEST(TailLines, KeepsTheLastLines) {
  TempDir dir;
  test::write_file(dir / "f", "1\n2\n3\n4\n");
  EXPECT_EQ(tail_lines(dir / "f", 2), (std::vector<std::string>{"3", "4"}));
  EXPECT_TRUE(tail_lines(dir / "missing", 2).empty());
}

}  // namespace
}  // namespace cdcr::launch
