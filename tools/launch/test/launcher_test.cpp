// The launcher end to end: the real cdcr-launch executable with /bin/sh "services".
#include <gtest/gtest.h>

#include <fstream>

#include "tools/launch/launch_file.hpp"
#include "tools/launch/launcher.hpp"
#include "tools/launch/process_group.hpp"
#include "tools/launch/test/test_util.hpp"

namespace cdcr::launch {
namespace {

using namespace std::chrono_literals;
using test::alive;
using test::read_file;
using test::read_pid;
using test::TempDir;
using test::wait_until;
using test::write_file;

// A YAML single-quoted scalar of a shell script.
std::string q(const std::string& text) {
  std::string out = "'";
  for (const char c : text) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

// A process entry running `script` under /bin/sh.
std::string sh_process(const std::string& name, const std::string& script, const std::string& extra = "") {
  return "  - name: " + name + "\n    command: /bin/sh\n    args: [-c, " + q(script) + "]\n" + extra;
}

CommandResult launch(const std::filesystem::path& file, const std::vector<std::string>& flags = {},
                     std::chrono::milliseconds timeout = 30s) {
  ProcessSpec spec{"cdcr-launch", {CDCR_LAUNCH_EXE}, {}, {}};
  spec.argv.insert(spec.argv.end(), flags.begin(), flags.end());
  spec.argv.push_back(file.string());
  return run_command(spec, timeout);
}

TEST(Launcher, RequiredProcessDeathEndsTheRunNamingIt) {
  TempDir dir;
  const auto pid_file = dir / "survivor.pid";
  write_file(dir / "l.yaml", "processes:\n" +
                                 sh_process("survivor", "echo $$ > " + pid_file.string() + "; exec sleep 30") +
                                 sh_process("crasher", "sleep 0.3; echo about to fail; exit 7"));
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("required process crasher"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("exit code 7"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("about to fail"), std::string::npos) << "the log's tail is shown\n" << r.output;
  const auto survivor = read_pid(pid_file);
  ASSERT_TRUE(survivor.has_value());
  EXPECT_FALSE(alive(*survivor)) << "the other process was not stopped";
}

TEST(Launcher, SigintStopsEveryChildAndExitsZero) {
  TempDir dir;
  std::string yaml = "processes:\n";
  for (const char* name : {"a", "b"}) {
    // b also starts a grandchild that must go as well; a ignores SIGTERM and needs the SIGKILL.
    const std::string script = std::string(name) == "a"
                                   ? "trap '' TERM; echo $$ > " + (dir / "a.pid").string() + "; while :; do sleep 0.05; done"
                                   : "sleep 60 & echo $! > " + (dir / "b-child.pid").string() + "; echo $$ > " +
                                         (dir / "b.pid").string() + "; wait";
    yaml += sh_process(name, script);
  }
  yaml += "stop_grace_s: 0.5\n";
  write_file(dir / "l.yaml", yaml);
  ProcessGroup group;
  const auto launcher = group.start(ProcessSpec{
      "cdcr-launch", {CDCR_LAUNCH_EXE, "--log-dir", (dir / "logs").string(), (dir / "l.yaml").string()}, {},
      dir / "launcher.log"});
  std::optional<pid_t> a, b, b_child;
  ASSERT_TRUE(wait_until(
      [&] {
        a = read_pid(dir / "a.pid");
        b = read_pid(dir / "b.pid");
        b_child = read_pid(dir / "b-child.pid");
        return a && b && b_child;
      },
      20s))
      << read_file(dir / "launcher.log");
  ASSERT_TRUE(alive(*a) && alive(*b) && alive(*b_child));
  ::kill(group.pid(launcher), SIGINT);   // the launcher only: the children are in their own groups
  const ExitStatus s = group.wait(launcher, 20s);
  EXPECT_TRUE(s.success()) << s.describe() << "\n" << read_file(dir / "launcher.log");
  for (const pid_t pid : {*a, *b, *b_child}) {
    EXPECT_TRUE(wait_until([&] { return !alive(pid); }, 5s)) << "pid " << pid << " survived";
  }
  const std::string log = read_file(dir / "launcher.log");
  EXPECT_NE(log.find("a did not stop on SIGTERM"), std::string::npos) << log;
}

struct BadFileCase {
  std::string yaml;
  std::string key;   // must appear in the message
};

TEST(Launcher, BadLaunchFileExitsTwoNamingFileAndKey) {
  const std::string ok_process = "processes:\n  - name: a\n    command: /bin/sh\n";
  const std::vector<BadFileCase> cases = {
      {ok_process + "    restart: sometimes\n", "processes[0].restart"},
      {ok_process + "    colour: red\n", "processes[0].colour"},
      {"processes:\n  - name: a\n", "processes[0].command"},
      {ok_process + "  - name: a\n    command: /bin/sh\n", "processes[1].name"},
      {ok_process + "script:\n  - kill: nobody\n", "script[0].kill"},
      {ok_process + "script:\n  - kill: a\n    signal: FOO\n", "script[0].signal"},
      {ok_process + "script:\n  - run: [sh]\n    sleep_s: 1\n", "script[0]"},
      {ok_process + "    delay_s: -1\n", "processes[0].delay_s"},
      {"processes:\n  - name: a\n    command: cdcr-no-such-executable\n", "processes[0].command"},
      {ok_process + "script:\n  - run: [cdcr-no-such-executable]\n", "script[0].run"},
      {"environment: [1, 2]\n" + ok_process, "environment"},
      {"processes: {", "YAML"},
      {"nothing: here\n", "nothing"},
  };
  TempDir dir;
  for (const auto& c : cases) {
    write_file(dir / "bad.yaml", c.yaml);
    const CommandResult r = launch(dir / "bad.yaml", {"--log-dir", (dir / "logs").string()});
    EXPECT_EQ(r.status.code, 2) << c.yaml << "\n" << r.output;
    EXPECT_NE(r.output.find((dir / "bad.yaml").string()), std::string::npos) << r.output;
    EXPECT_NE(r.output.find(c.key), std::string::npos) << "key " << c.key << " not named:\n" << r.output;
  }
}

TEST(Launcher, RestartOnFailureUntilMaxRestarts) {
  TempDir dir;
  const auto runs = dir / "runs";
  write_file(dir / "l.yaml", "processes:\n" +
                                 sh_process("flaky", "echo run >> " + runs.string() + "; exit 1",
                                            "    restart: on-failure\n    max_restarts: 2\n    delay_s: 0.05\n"));
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_EQ(read_file(runs), "run\nrun\nrun\n");   // the first run and two restarts
  EXPECT_NE(r.output.find("no restarts left"), std::string::npos) << r.output;
}

TEST(Launcher, RestartedProcessCarriesOnAndScriptSucceeds) {
  TempDir dir;
  const auto marker = dir / "ran-once";
  const auto second = dir / "second-run";
  write_file(dir / "l.yaml",
             "processes:\n" +
                 sh_process("phoenix",
                            "if [ -f " + marker.string() + " ]; then touch " + second.string() +
                                "; exec sleep 30; fi; touch " + marker.string() + "; kill -KILL $$",
                            "    restart: on-failure\n    delay_s: 0.1\n") +
                 "script:\n  - run: [/bin/sh, -c, " + q("while [ ! -f " + second.string() + " ]; do sleep 0.02; done") +
                 "]\n    timeout_s: 20\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("signal 9 (KILL)"), std::string::npos) << r.output;
}

TEST(Launcher, ScriptStepFailureIsNamed) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("idle", "exec sleep 30") +
                                 "script:\n  - run: [/bin/sh, -c, 'exit 3']\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("script step 0 (run /bin/sh -c exit 3) failed: exit code 3, expected exit code 0"),
            std::string::npos)
      << r.output;
}

TEST(Launcher, RunStepRetriesUntilTheExpectedExitCode) {
  TempDir dir;
  const auto tries = dir / "tries";
  // Fails twice (exit 4, as a client refused while the system settles), then succeeds.
  const std::string attempt = "echo x >> " + tries.string() + "; [ $(wc -l < " + tries.string() + ") -ge 3 ] || exit 4";
  write_file(dir / "ok.yaml", "processes:\n" + sh_process("idle", "exec sleep 30") + "script:\n  - run: [/bin/sh, -c, " +
                                  q(attempt) + "]\n    attempts: 5\n    retry_delay_s: 0.05\n");
  CommandResult r = launch(dir / "ok.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_EQ(read_file(tries), "x\nx\nx\n");
  std::filesystem::remove(tries);
  write_file(dir / "few.yaml", "processes:\n" + sh_process("idle", "exec sleep 30") + "script:\n  - run: [/bin/sh, -c, " +
                                   q(attempt) + "]\n    attempts: 2\n    retry_delay_s: 0.05\n");
  r = launch(dir / "few.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("exit code 4, expected exit code 0 (attempt 2 of 2)"), std::string::npos) << r.output;
}

TEST(Launcher, ScriptTimeoutIsAFailure) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("idle", "exec sleep 30") +
                                 "script:\n  - run: [/bin/sh, -c, 'sleep 30']\n    timeout_s: 0.3\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("no end within 0.3 s"), std::string::npos) << r.output;
}

TEST(Launcher, ReadyLineOrdersStartsAndStopStepIsOrderly) {
  TempDir dir;
  const auto a_ready = dir / "a-ready";
  const auto b_saw = dir / "b-saw";
  write_file(dir / "l.yaml",
             "processes:\n" +
                 sh_process("a", "sleep 0.3; touch " + a_ready.string() + "; echo READY now; exec sleep 30",
                            "    ready: READY\n") +
                 sh_process("b", "if [ -f " + a_ready.string() + " ]; then echo yes > " + b_saw.string() +
                                     "; else echo no > " + b_saw.string() + "; fi; exec sleep 30") +
                 "script:\n"
                 "  - stop: a\n"
                 "  - run: [/bin/sh, -c, 'echo step-output $CDCR_DOMAIN $CDCR_CLOCK']\n"
                 "  - start: a\n"
                 "  - kill: b\n    signal: TERM\n");
  // b is required and the kill is a fault injection: the run fails naming b (after the script's steps ran).
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string(), "--domain", "41"});
  EXPECT_EQ(read_file(b_saw), "yes\n");
  EXPECT_NE(r.output.find("step-output 41"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("a stopped"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("a is ready"), std::string::npos) << r.output;
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("required process b"), std::string::npos) << r.output;
}

TEST(Launcher, ReadyLineTimeoutFails) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("mute", "exec sleep 30", "    ready: never-said\n    ready_timeout_s: 0.3\n"));
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 1) << r.output;
  EXPECT_NE(r.output.find("mute did not print its ready line"), std::string::npos) << r.output;
}

TEST(Launcher, OptionalProcessMayEndAndKillOfItIsNoFailure) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("main", "exec sleep 30") +
                                 sh_process("extra", "exec sleep 30", "    required: false\n") +
                                 "script:\n  - kill: extra\n  - run: [/bin/sh, -c, 'sleep 0.2']\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("optional process extra"), std::string::npos) << r.output;
}

TEST(Launcher, FlagsOverrideTheFilesEnvironmentAndPlaceholdersAreSubstituted) {
  TempDir dir;
  write_file(dir / "l.yaml",
             "environment: {CDCR_CLOCK: lockstep, CDCR_DOMAIN: '7', OUT: '{log_dir}/out'}\n"
             "recording: '{log_dir}/rec.csv'\n"
             "processes:\n" +
                 sh_process("p", "exec sleep 30") +
                 "script:\n  - run: [/bin/sh, -c, 'echo \"D=$CDCR_DOMAIN C=$CDCR_CLOCK O=$OUT R=$0\"', '{recording}']\n");
  const auto logs = dir / "logs";
  CommandResult r = launch(dir / "l.yaml", {"--log-dir", logs.string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("D=7 C=lockstep O=" + (logs / "out").string() + " R=" + (logs / "rec.csv").string()),
            std::string::npos)
      << r.output;
  r = launch(dir / "l.yaml", {"--log-dir", logs.string(), "--domain", "42", "--clock", "wall"});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("D=42 C=wall"), std::string::npos) << r.output;
  EXPECT_TRUE(std::filesystem::exists(logs / "p.log"));
  // The host profile file and the security directory reach the children too (each names its identity).
  write_file(dir / "host.xml", "<dds/>\n");
  std::filesystem::create_directories(dir / "pki");
  write_file(dir / "h.yaml", "processes:\n" + sh_process("p", "exec sleep 30") +
                                 "script:\n  - run: [/bin/sh, -c, 'echo \"H=$CDCR_QOS_HOST_FILE S=$CDCR_SECURITY_DIR\"']\n");
  r = launch(dir / "h.yaml", {"--log-dir", logs.string(), "--qos-host", (dir / "host.xml").string(), "--security",
                              (dir / "pki").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("H=" + (dir / "host.xml").string() + " S=" + (dir / "pki").string()), std::string::npos)
      << r.output;
  r = launch(dir / "h.yaml", {"--log-dir", logs.string(), "--identity", "plant"});
  EXPECT_EQ(r.status.code, 2) << r.output;
  EXPECT_NE(r.output.find("--identity: cdcr-launch takes none"), std::string::npos) << r.output;
}

TEST(Launcher, LogLevelQuietsTheLauncherAndReachesEveryChild) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("p", "exec sleep 30") +
                                 "script:\n  - run: [/bin/sh, -c, 'echo \"L=$CDCR_LOG_LEVEL\"']\n");
  CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string(), "--log-level", "warn"});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("L=warn"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("[info]"), std::string::npos) << "info lines at --log-level warn:\n" << r.output;
  // Without the flag: info lines, in the services' format ([time] [launch] [level] message).
  r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("] [launch] [info] "), std::string::npos) << r.output;
}

// A long step prints the newest matching line of the progress process's log every period_s.
TEST(Launcher, ALongStepPrintsTheProgressLineOfItsProcess) {
  TempDir dir;
  write_file(dir / "l.yaml", "progress: {process: p, match: 'real-time factor', period_s: 1}\nprocesses:\n" +
                                 sh_process("p", "i=0; while true; do i=$((i+1)); echo \"[t] [p] [info] cycle $i, "
                                                 "real-time factor 0.5\"; echo other line; sleep 0.1; done") +
                                 "script:\n  - run: [/bin/sh, -c, 'sleep 2.6']\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("script step 0 running for 1 s; p: cycle "), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("script step 0 running for 2 s; p: cycle "), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("p: [t]"), std::string::npos) << "the log line's prefix is not repeated\n" << r.output;
  // A progress process the file does not have is refused, naming the key.
  write_file(dir / "bad.yaml", "progress: {process: nobody, match: x}\nprocesses:\n" + sh_process("p", "exit 0"));
  const CommandResult bad = launch(dir / "bad.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(bad.status.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("progress.process"), std::string::npos) << bad.output;
}

// {launch_dir} is the launch file's own folder, wherever cdcr-launch is started.
TEST(Launcher, LaunchDirIsTheLaunchFilesFolder) {
  TempDir dir;
  std::filesystem::create_directories(dir / "sub");
  write_file(dir / "sub" / "l.yaml", "processes:\n" + sh_process("p", "exec sleep 30") +
                                         "script:\n  - run: [/bin/sh, -c, 'echo \"F=$0\"', '{launch_dir}/x.yaml']\n");
  const CommandResult r = launch(dir / "sub" / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("F=" + (std::filesystem::absolute(dir / "sub").lexically_normal() / "x.yaml").string()), std::string::npos)
      << r.output;
}

TEST(Launcher, StartGapSpacesTheStartsOfTheProcesses) {
  TempDir dir;
  // Each process writes its start time (ns since the epoch) to a file of its own.
  const auto stamp = [&](const std::string& name) {
    return sh_process(name, "date +%s%N > " + (dir / name).string() + "; exec sleep 30");
  };
  write_file(dir / "l.yaml", "start_gap_s: 0.4\nprocesses:\n" + stamp("first") + stamp("second") +
                                 "script:\n  - sleep_s: 0.5\n");
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  ASSERT_EQ(r.status.code, 0) << r.output;
  const auto read_ns = [&](const std::string& name) {
    std::ifstream in(dir / name);
    long long ns = 0;
    in >> ns;
    return ns;
  };
  const long long first = read_ns("first"), second = read_ns("second");
  ASSERT_GT(first, 0);
  ASSERT_GT(second, 0);
  EXPECT_GE(second - first, 400'000'000LL) << "the second process started " << (second - first) << " ns after the first";
  // The flag overrides the file.
  const CommandResult r2 = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string(), "--start-gap-s", "1.2"});
  ASSERT_EQ(r2.status.code, 0) << r2.output;
  EXPECT_GE(read_ns("second") - read_ns("first"), 1'200'000'000LL);
}

TEST(Launcher, DryRunStartsNothing) {
  TempDir dir;
  const auto touched = dir / "touched";
  write_file(dir / "l.yaml", "processes:\n" + sh_process("p", "touch " + touched.string()) +
                                 "  - name: future\n    command: cdcr-not-built-yet\n");
  const CommandResult r = launch(dir / "l.yaml", {"--dry-run", "--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
  EXPECT_NE(r.output.find("/bin/sh -c 'touch"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("cdcr-not-built-yet   [NOT FOUND]"), std::string::npos) << r.output;
  EXPECT_FALSE(std::filesystem::exists(touched));
}

TEST(Launcher, NoScriptAndEveryProcessEndedCleanlyIsDone) {
  TempDir dir;
  write_file(dir / "l.yaml", "processes:\n" + sh_process("once", "exit 0", "    required: false\n"));
  const CommandResult r = launch(dir / "l.yaml", {"--log-dir", (dir / "logs").string()});
  EXPECT_EQ(r.status.code, 0) << r.output;
}

// The project's launch files parse, and sim_demo's script is the README's job.
TEST(LaunchFiles, DeployLaunchFilesParse) {
  const std::filesystem::path deploy = std::filesystem::path(CDCR_SOURCE_DIR) / "deploy/launch";
  const LaunchFile demo = LaunchFile::load(deploy / "sim_demo.yaml");
  for (const char* name : {"plant", "motor_bridge", "imu_estimator", "fnitsmc-a", "ann-b", "supervisor", "recorder"}) {
    EXPECT_NE(demo.find(name), nullptr) << name;
  }
  ASSERT_TRUE(demo.has_script);
  std::string steps;
  for (const auto& s : demo.script) steps += s.describe() + "\n";
  EXPECT_NE(steps.find("wait --state idle"), std::string::npos) << steps;
  EXPECT_NE(steps.find("run circle"), std::string::npos) << steps;
  EXPECT_NE(steps.find("switch ann-b --at-s 2.5"), std::string::npos) << steps;
  EXPECT_NE(steps.find("wait --state hold"), std::string::npos) << steps;
  EXPECT_NE(steps.find("stop recorder"), std::string::npos) << steps;
  EXPECT_NE(steps.find("cdcr-sim --recording {recording}"), std::string::npos) << steps;
  const LaunchFile system = LaunchFile::load(deploy / "system.yaml");
  EXPECT_FALSE(system.has_script);
  EXPECT_GE(system.processes.size(), 6u);
}

}  // namespace
}  // namespace cdcr::launch
