// Container deployment (issue 4, "Containers"): docker-compose.yml and the Dockerfile, checked
// without a Docker engine. The compose file is validated by Debian's docker-compose (`config`
// resolves anchors, merge keys and variables exactly as `up` would) and its resolved form is
// compared with what it must agree with: the processes and script of deploy/launch/sim_demo.yaml,
// the restart policies of deploy/launch/system.yaml, the executables of the CMake build and the
// image the Dockerfile makes.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "tools/launch/launch_file.hpp"

namespace {

namespace fs = std::filesystem;
using cdcr::launch::LaunchFile;

const fs::path kSourceDir = CDCR_SOURCE_DIR;
const fs::path kComposeFile = kSourceDir / "docker-compose.yml";
const fs::path kDockerfile = kSourceDir / "Dockerfile";
// The compose file's variables: unset while a test runs, so the documented defaults are what it sees.
const std::vector<std::string> kComposeVariables = {"CDCR_DOMAIN", "CDCR_CLOCK", "CDCR_RUN",
                                                    "CDCR_UID",    "CDCR_GID",   "CDCR_IMAGE"};

struct CommandResult {
  int exit_code = -1;
  std::string out;
  std::string err;
};

std::string shell_quote(const std::string& word) {
  std::string quoted = "'";
  for (char c : word) quoted += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return quoted + "'";
}

/// Runs argv through /bin/sh with `env` first (NAME=VALUE, or -u NAME), capturing its output.
CommandResult run_command(const std::vector<std::string>& argv, const std::vector<std::string>& env = {}) {
  std::string command = "env";
  // append(), not " " + text: GCC 12 warns falsely (-Wrestrict) on operator+(const char*, string&&).
  for (const auto& e : env) command.append(" ").append(shell_quote(e));
  for (const auto& a : argv) command.append(" ").append(shell_quote(a));
  const fs::path err_file =
      fs::temp_directory_path() / ("cdcr-deploy-test-" + std::to_string(::getpid()) + ".err");
  command.append(" 2>").append(shell_quote(err_file.string()));
  CommandResult result;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) return result;
  std::array<char, 4096> buffer{};
  std::size_t n = 0;
  while ((n = std::fread(buffer.data(), 1, buffer.size(), pipe)) > 0) result.out.append(buffer.data(), n);
  const int status = ::pclose(pipe);
  result.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  {
    std::ifstream in(err_file);
    std::stringstream text;
    text << in.rdbuf();
    result.err = text.str();
  }
  std::error_code ignored;
  fs::remove(err_file, ignored);
  return result;
}

std::optional<fs::path> find_on_path(const std::string& name) {
  const char* path = std::getenv("PATH");
  if (path == nullptr) return std::nullopt;
  std::stringstream dirs(path);
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    const fs::path candidate = fs::path(dir.empty() ? "." : dir) / name;
    if (::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return std::nullopt;
}

std::string read_text(const fs::path& file) {
  std::ifstream in(file);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

std::string join(const std::vector<std::string>& words) {
  std::string joined;
  for (const auto& w : words) joined.append(joined.empty() ? "" : " ").append(w);
  return joined;
}

std::vector<std::string> split_words(const std::string& text) {
  std::vector<std::string> words;
  std::stringstream in(text);
  std::string w;
  while (in >> w) words.push_back(w);
  return words;
}

std::vector<std::string> string_list(const YAML::Node& node) {
  std::vector<std::string> list;
  if (node && node.IsSequence())
    for (const auto& item : node) list.push_back(item.as<std::string>());
  return list;
}

std::map<std::string, std::string> string_map(const YAML::Node& node) {
  std::map<std::string, std::string> map;
  if (node && node.IsMap())
    for (const auto& item : node) map[item.first.as<std::string>()] = item.second.as<std::string>();
  return map;
}

/// `docker-compose config` of the project (every profile enabled), with the compose variables unset
/// except those in `set`. Fails the test (fatal) when docker-compose is missing or refuses the file.
YAML::Node compose_config(const std::vector<std::string>& set = {}) {
  const auto compose = find_on_path("docker-compose");
  if (!compose) {
    ADD_FAILURE() << "docker-compose not found on PATH: tools/setup.sh installs it (Debian package "
                     "docker-compose; CI runs tools/setup.sh)";
    return {};
  }
  std::vector<std::string> env;
  for (const auto& v : kComposeVariables) env.push_back("-u" + v);
  env.insert(env.end(), set.begin(), set.end());
  const std::vector<std::string> argv = {compose->string(), "--project-directory", kSourceDir.string(),
                                         "--file", kComposeFile.string(), "--profile", "report", "config"};
  // docker-compose takes seconds to start on a loaded machine and every test is its own process: the
  // accepted output is kept, keyed by everything it depends on (the files, the variables, the tool).
  std::string key = read_text(kComposeFile) + '\0' + read_text(kSourceDir / ".env") + '\0' + join(env) + '\0' +
                    join(argv) + '\0' +
                    std::to_string(fs::last_write_time(*compose).time_since_epoch().count());
  const fs::path cache = fs::path(CDCR_DEPLOY_CACHE_DIR) / ("compose-config-" + std::to_string(std::hash<std::string>{}(key)) + ".yml");
  if (fs::exists(cache)) return YAML::LoadFile(cache.string());
  const CommandResult result = run_command(argv, env);
  if (result.exit_code != 0) {
    ADD_FAILURE() << "docker-compose config refused " << kComposeFile << " (exit " << result.exit_code
                  << "):\n" << result.err << result.out;
    return {};
  }
  YAML::Node config;
  try {
    config = YAML::Load(result.out);
  } catch (const YAML::Exception& e) {
    ADD_FAILURE() << "docker-compose config printed no YAML (" << e.what() << "):\n" << result.out;
    return {};
  }
  // Written whole, then renamed: a test running beside this one reads the old file or the new one.
  std::error_code error;
  fs::create_directories(cache.parent_path(), error);
  const fs::path partial = cache.string() + "." + std::to_string(::getpid());
  std::ofstream(partial) << result.out;
  fs::rename(partial, cache, error);
  return config;
}

/// The Dockerfile as instructions (continuations joined, comments dropped), split into stages.
struct Instruction {
  std::string keyword;  ///< upper case: FROM, RUN, COPY, ...
  std::string args;
};
struct Stage {
  std::string image;  ///< FROM's image, global ARGs substituted
  std::string name;   ///< AS name, or empty
  std::vector<Instruction> instructions;
  std::map<std::string, std::string> args;  ///< ARG NAME=default of the stage (quotes removed)
};
struct Dockerfile {
  std::map<std::string, std::string> global_args;
  std::vector<Stage> stages;
};

std::string unquote(std::string value) {
  if (value.size() >= 2 && (value.front() == '"' || value.front() == '\'') && value.back() == value.front())
    value = value.substr(1, value.size() - 2);
  return value;
}

std::string substitute_args(std::string text, const std::map<std::string, std::string>& args) {
  for (const auto& [name, value] : args) {
    for (const std::string& ref : {"${" + name + "}", "$" + name}) {
      for (std::size_t at = text.find(ref); at != std::string::npos; at = text.find(ref, at + value.size()))
        text.replace(at, ref.size(), value);
    }
  }
  return text;
}

Dockerfile parse_dockerfile(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> logical;
  std::string line, current;
  while (std::getline(in, line)) {
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;  // blank or comment (also inside RUN)
    const auto last = line.find_last_not_of(" \t\r");
    line = line.substr(0, last + 1);
    if (!line.empty() && line.back() == '\\') {
      current += line.substr(0, line.size() - 1) + " ";
      continue;
    }
    logical.push_back(current + line);
    current.clear();
  }
  if (!current.empty()) logical.push_back(current);

  Dockerfile df;
  for (const auto& l : logical) {
    std::stringstream words(l);
    Instruction ins;
    words >> ins.keyword;
    std::transform(ins.keyword.begin(), ins.keyword.end(), ins.keyword.begin(), ::toupper);
    std::getline(words, ins.args);
    ins.args.erase(0, ins.args.find_first_not_of(" \t"));
    if (ins.keyword == "ARG") {
      const auto eq = ins.args.find('=');
      const std::string name = ins.args.substr(0, eq);
      const std::string value = eq == std::string::npos ? "" : unquote(ins.args.substr(eq + 1));
      (df.stages.empty() ? df.global_args : df.stages.back().args)[name] = value;
    }
    if (ins.keyword == "FROM") {
      const auto w = split_words(ins.args);
      Stage stage;
      stage.image = w.empty() ? "" : substitute_args(w[0], df.global_args);
      if (w.size() >= 3 && (w[1] == "AS" || w[1] == "as")) stage.name = w[2];
      df.stages.push_back(stage);
      continue;
    }
    if (!df.stages.empty()) df.stages.back().instructions.push_back(ins);
  }
  return df;
}

/// The executables of the CMake build: name -> path (tests/deploy/CMakeLists.txt writes the file).
std::map<std::string, fs::path> cmake_executables() {
  std::map<std::string, fs::path> executables;
  std::ifstream in(CDCR_EXECUTABLES_FILE);
  std::string line;
  while (std::getline(in, line)) {
    const auto tab = line.find('\t');
    if (tab != std::string::npos) executables[line.substr(0, tab)] = line.substr(tab + 1);
  }
  return executables;
}

/// The packages `apt-get install` names in a stage's RUN instructions.
std::set<std::string> apt_installed(const Stage& stage) {
  std::set<std::string> packages;
  for (const auto& ins : stage.instructions) {
    if (ins.keyword != "RUN") continue;
    const auto w = split_words(ins.args);
    for (std::size_t i = 0; i + 1 < w.size(); ++i) {
      if (w[i] != "apt-get" || w[i + 1] != "install") continue;
      for (std::size_t j = i + 2; j < w.size() && w[j] != "&&" && w[j] != ";"; ++j)
        if (w[j][0] != '-') packages.insert(w[j]);
    }
  }
  return packages;
}

const Instruction* last_instruction(const Stage& stage, const std::string& keyword) {
  const Instruction* found = nullptr;
  for (const auto& ins : stage.instructions)
    if (ins.keyword == keyword) found = &ins;
  return found;
}

/// ENV NAME=VALUE (or ENV NAME VALUE) of a stage.
std::map<std::string, std::string> stage_env(const Stage& stage) {
  std::map<std::string, std::string> env;
  for (const auto& ins : stage.instructions) {
    if (ins.keyword != "ENV") continue;
    const auto eq = ins.args.find('=');
    const auto space = ins.args.find(' ');
    if (eq != std::string::npos && (space == std::string::npos || eq < space)) {
      for (const auto& w : split_words(ins.args)) {
        const auto e = w.find('=');
        if (e != std::string::npos) env[w.substr(0, e)] = unquote(w.substr(e + 1));
      }
    } else if (space != std::string::npos) {
      env[ins.args.substr(0, space)] = unquote(ins.args.substr(space + 1));
    }
  }
  return env;
}

class ComposeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = compose_config();
    ASSERT_TRUE(config_ && config_["services"] && config_["services"].IsMap()) << "no services in the config";
    services_ = config_["services"];
    demo_ = LaunchFile::load(kSourceDir / "deploy/launch/sim_demo.yaml");
    system_ = LaunchFile::load(kSourceDir / "deploy/launch/system.yaml");
  }

  std::vector<std::string> service_names() const {
    std::vector<std::string> names;
    for (const auto& s : services_) names.push_back(s.first.as<std::string>());
    return names;
  }
  YAML::Node service(const std::string& name) const { return services_[name]; }
  std::vector<std::string> command(const std::string& name) const { return string_list(service(name)["command"]); }
  /// The value after `flag` in a service's command; empty if absent.
  std::string flag_value(const std::string& name, const std::string& flag) const {
    const auto argv = command(name);
    const auto it = std::find(argv.begin(), argv.end(), flag);
    return it != argv.end() && it + 1 != argv.end() ? *(it + 1) : std::string();
  }
  /// (host source, container target) of a service's volumes.
  std::vector<std::pair<std::string, std::string>> volumes(const std::string& name) const {
    std::vector<std::pair<std::string, std::string>> list;
    for (const auto& v : service(name)["volumes"]) {
      if (v.IsMap()) {
        list.emplace_back(v["source"].as<std::string>(""), v["target"].as<std::string>(""));
      } else {
        const auto text = v.as<std::string>();
        const auto colon = text.find(':');
        const auto colon2 = text.find(':', colon + 1);
        list.emplace_back(text.substr(0, colon), text.substr(colon + 1, colon2 - colon - 1));
      }
    }
    return list;
  }
  /// The service whose container runs the one-shot script (its command is not a launch process's).
  static constexpr const char* kRunService = "run";
  static constexpr const char* kReportService = "report";

  YAML::Node config_;
  YAML::Node services_;
  LaunchFile demo_;
  LaunchFile system_;
};

TEST_F(ComposeTest, EveryProcessOfTheDemoIsAServiceWithItsCommand) {
  const std::string recording = flag_value("recorder", "--out");
  ASSERT_FALSE(recording.empty()) << "the recorder service has no --out";
  // The containers run in the tree's root: the launch file's folder is deploy/launch there.
  const std::map<std::string, std::string> vars = {{"recording", recording},
                                                   {"log_dir", fs::path(recording).parent_path().string()},
                                                   {"launch_dir", "deploy/launch"}};
  std::set<std::string> expected = {kRunService, kReportService};
  for (const auto& p : demo_.processes) {
    expected.insert(p.name);
    ASSERT_TRUE(service(p.name)) << "sim_demo.yaml's process '" << p.name << "' has no compose service";
    std::vector<std::string> argv = {p.command};
    for (const auto& a : p.args) argv.push_back(cdcr::launch::substitute(a, vars));
    EXPECT_EQ(join(command(p.name)), join(argv)) << "service " << p.name;
  }
  const auto names = service_names();
  EXPECT_EQ(std::set<std::string>(names.begin(), names.end()), expected)
      << "the compose services are sim_demo.yaml's processes plus '" << kRunService << "' and '"
      << kReportService << "'";
}

TEST_F(ComposeTest, EveryServiceSharesTheHostNetworkAndIpc) {
  for (const auto& name : service_names()) {
    EXPECT_EQ(service(name)["network_mode"].as<std::string>(""), "host") << "service " << name;
    EXPECT_EQ(service(name)["ipc"].as<std::string>(""), "host") << "service " << name;
  }
}

TEST_F(ComposeTest, EveryServiceHasTheSameEnvironmentAndImage) {
  const auto names = service_names();
  ASSERT_FALSE(names.empty());
  const auto reference = string_map(service(names.front())["environment"]);
  const std::string image = service(names.front())["image"].as<std::string>("");
  EXPECT_FALSE(image.empty());
  for (const auto& name : names) {
    EXPECT_EQ(string_map(service(name)["environment"]), reference) << "service " << name;
    EXPECT_EQ(service(name)["image"].as<std::string>(""), image) << "service " << name;
    EXPECT_EQ(service(name)["working_dir"].as<std::string>(""),
              service(names.front())["working_dir"].as<std::string>(""))
        << "service " << name;
  }
  ASSERT_TRUE(reference.count("CDCR_DOMAIN")) << "no CDCR_DOMAIN";
  EXPECT_EQ(reference.at("CDCR_DOMAIN"), "0") << "the services' default domain is 0 (docs/services.md)";
  // The demo's own environment (lockstep) is the default, as with cdcr-launch.
  for (const auto& [key, value] : demo_.environment) {
    ASSERT_TRUE(reference.count(key)) << "sim_demo.yaml sets " << key << ", the compose services do not";
    EXPECT_EQ(reference.at(key), value) << key;
  }
  ASSERT_TRUE(reference.count("FASTRTPS_DEFAULT_PROFILES_FILE"));
}

TEST_F(ComposeTest, OneDomainVariableMovesEveryService) {
  // A domain other than the default, so that a service still on the default would show.
  const std::string domain = std::to_string(std::stoi(string_map(service("plant")["environment"]).at("CDCR_DOMAIN")) + 17);
  const YAML::Node moved = compose_config({"CDCR_DOMAIN=" + domain});
  ASSERT_TRUE(moved && moved["services"]);
  std::size_t count = 0;
  for (const auto& s : moved["services"]) {
    EXPECT_EQ(string_map(s.second["environment"])["CDCR_DOMAIN"], domain) << "service " << s.first;
    ++count;
  }
  EXPECT_EQ(count, service_names().size());
}

TEST_F(ComposeTest, RestartPoliciesAreThoseOfTheSystemLaunchFile) {
  for (const auto& p : system_.processes) {
    ASSERT_TRUE(service(p.name)) << "system.yaml's process '" << p.name << "' has no compose service";
    const std::string expected = p.restart == cdcr::launch::RestartPolicy::kOnFailure
                                     ? "on-failure:" + std::to_string(p.max_restarts)
                                     : "no";
    EXPECT_EQ(service(p.name)["restart"].as<std::string>("no"), expected) << "service " << p.name;
  }
  // One shot: a restarted run would start the trajectory again.
  EXPECT_EQ(service(kRunService)["restart"].as<std::string>("no"), "no");
  EXPECT_EQ(service(kReportService)["restart"].as<std::string>("no"), "no");
}

TEST_F(ComposeTest, TheRecordingIsOnAHostVolumeTheReportReads) {
  const fs::path recording = flag_value("recorder", "--out");
  std::optional<std::pair<std::string, std::string>> mount;
  for (const auto& v : volumes("recorder"))
    if (recording.parent_path() == fs::path(v.second)) mount = v;
  ASSERT_TRUE(mount) << "the recorder writes " << recording << " outside its volumes";
  EXPECT_TRUE(fs::path(mount->first).is_absolute()) << "not a host directory: " << mount->first;
  EXPECT_EQ(fs::path(mount->first).parent_path(), kSourceDir / "cdcr-logs")
      << "the recording goes to ./cdcr-logs/<run>/ as the launcher's";
  const auto report_volumes = volumes(kReportService);
  EXPECT_NE(std::find(report_volumes.begin(), report_volumes.end(), *mount), report_volumes.end())
      << "the report service does not mount the recorder's directory";
  const auto report = command(kReportService);
  ASSERT_FALSE(report.empty());
  EXPECT_EQ(report.front(), "cdcr-sim");
  EXPECT_EQ(flag_value(kReportService, "--recording"), recording.string());
  EXPECT_EQ(string_list(service(kReportService)["profiles"]), std::vector<std::string>{kReportService})
      << "the report must not start with `up` (the recording is not closed yet)";
}

TEST_F(ComposeTest, TheRunServiceStartsAfterEveryProcessAndRunsTheDemoScript) {
  std::set<std::string> depends;
  const YAML::Node deps = service(kRunService)["depends_on"];
  if (deps.IsMap())
    for (const auto& d : deps) depends.insert(d.first.as<std::string>());
  else
    for (const auto& d : string_list(deps)) depends.insert(d);
  for (const auto& p : demo_.processes) EXPECT_TRUE(depends.count(p.name)) << "run does not wait for " << p.name;

  const auto argv = command(kRunService);
  ASSERT_EQ(argv.size(), 1u);
  const fs::path script = kSourceDir / argv.front();  // relative to the working dir = the installed deploy/'s parent
  ASSERT_TRUE(fs::exists(script)) << script;
  EXPECT_EQ(::access(script.c_str(), X_OK), 0) << script << " is not executable";
  EXPECT_EQ(run_command({"bash", "-n", script.string()}).exit_code, 0) << script << " has a syntax error";
  // Every supervisor step of sim_demo.yaml's script, with at least as many attempts and as long a
  // timeout: the line `step ATTEMPTS DELAY_S TIMEOUT_S ARGV...`.
  const std::string text = read_text(script);
  int supervisor_steps = 0;
  for (const auto& step : demo_.script) {
    if (step.kind != cdcr::launch::ScriptStep::Kind::kRun || step.argv.empty() || step.argv[0] != "cdcr-supervisor")
      continue;
    ++supervisor_steps;
    std::stringstream lines(text);
    std::string line;
    bool found = false;
    while (std::getline(lines, line)) {
      const auto w = split_words(line);
      if (w.size() < 4 || w[0] != "step") continue;
      if (join(std::vector<std::string>(w.begin() + 4, w.end())) != join(step.argv)) continue;
      found = true;
      EXPECT_GE(std::stoi(w[1]), step.attempts) << line;
      EXPECT_GE(std::stod(w[3]), step.timeout_s) << line;
    }
    EXPECT_TRUE(found) << script << " lacks the step '" << join(step.argv) << "'";
  }
  EXPECT_GT(supervisor_steps, 0) << "sim_demo.yaml has no supervisor step to compare with";
}

TEST_F(ComposeTest, EveryExecutableItRunsIsBuiltAndInTheImage) {
  const auto built = cmake_executables();
  ASSERT_FALSE(built.empty()) << "no executables listed in " << CDCR_EXECUTABLES_FILE;
  const Dockerfile df = parse_dockerfile(kDockerfile);
  ASSERT_GE(df.stages.size(), 2u);
  const auto& build = df.stages.front();
  ASSERT_TRUE(build.args.count("CDCR_EXECUTABLES")) << "the build stage has no ARG CDCR_EXECUTABLES";
  const auto shipped_list = split_words(build.args.at("CDCR_EXECUTABLES"));
  const std::set<std::string> shipped(shipped_list.begin(), shipped_list.end());
  for (const auto& exe : shipped) EXPECT_TRUE(built.count(exe)) << "the image ships '" << exe << "', the build makes no such executable";

  std::set<std::string> run_by_compose;
  for (const auto& name : service_names()) {
    const auto argv = command(name);
    ASSERT_FALSE(argv.empty()) << "service " << name << " has no command";
    if (name == kRunService) {
      for (const auto& w : split_words(read_text(kSourceDir / argv.front())))
        if (w.rfind("cdcr-", 0) == 0) run_by_compose.insert(w);
    } else {
      run_by_compose.insert(argv.front());
    }
  }
  for (const auto& exe : run_by_compose) {
    EXPECT_TRUE(built.count(exe)) << "compose runs '" << exe << "', the build makes no such executable";
    EXPECT_TRUE(shipped.count(exe)) << "compose runs '" << exe << "', the Dockerfile does not ship it";
  }
}

TEST(Dockerfile, IsMultiStageOnDebian12WithTheSetupScript) {
  const Dockerfile df = parse_dockerfile(kDockerfile);
  ASSERT_GE(df.stages.size(), 2u) << "not multi-stage";
  for (const auto& stage : df.stages) EXPECT_EQ(stage.image, "debian:bookworm") << "stage " << stage.name;
  const Stage& build = df.stages.front();
  const Stage& run = df.stages.back();
  ASSERT_FALSE(build.name.empty());

  bool setup = false;
  for (const auto& ins : build.instructions)
    if (ins.keyword == "RUN" && (ins.args.find("./tools/setup.sh") == 0 || ins.args.find("tools/setup.sh") == 0))
      setup = true;
  EXPECT_TRUE(setup) << "the build stage does not run tools/setup.sh";
  const fs::path setup_sh = kSourceDir / "tools/setup.sh";
  EXPECT_EQ(::access(setup_sh.c_str(), X_OK), 0) << setup_sh << " is not executable";

  // The run stage: only the build stage's products, no sources, no toolchain, not root.
  for (const auto& ins : run.instructions) {
    if (ins.keyword == "COPY" || ins.keyword == "ADD") {
      EXPECT_NE(ins.args.find("--from=" + build.name), std::string::npos)
          << "the run stage copies from the build context: " << ins.keyword << " " << ins.args;
    }
  }
  for (const auto& p : apt_installed(run)) {
    EXPECT_FALSE(p.size() > 4 && p.substr(p.size() - 4) == "-dev") << "a -dev package in the run stage: " << p;
    for (const auto& tool : {"build-essential", "cmake", "ninja-build", "fastddsgen", "g++"})
      EXPECT_NE(p, tool) << "a build tool in the run stage";
  }
  const Instruction* user = last_instruction(run, "USER");
  ASSERT_NE(user, nullptr) << "the run stage runs as root";
  const std::string name = user->args.substr(0, user->args.find(':'));
  EXPECT_NE(name, "root");
  EXPECT_NE(name, "0");
}

TEST(Dockerfile, RunStageLayoutIsTheComposeFiles) {
  const YAML::Node config = compose_config();
  ASSERT_TRUE(config && config["services"]);
  const Dockerfile df = parse_dockerfile(kDockerfile);
  ASSERT_GE(df.stages.size(), 2u);
  const Stage& run = df.stages.back();
  const Instruction* workdir = last_instruction(run, "WORKDIR");
  ASSERT_NE(workdir, nullptr);
  const auto env = stage_env(run);
  for (const auto& s : config["services"]) {
    EXPECT_EQ(s.second["working_dir"].as<std::string>(""), workdir->args) << "service " << s.first;
    const auto service_env = string_map(s.second["environment"]);
    for (const auto& [key, value] : env)
      if (service_env.count(key)) {
        EXPECT_EQ(service_env.at(key), value) << "service " << s.first << ", " << key;
      }
  }
  // The files the services are pointed at exist in the tree the image installs them from.
  const fs::path installed_share = workdir->args;
  ASSERT_TRUE(env.count("FASTRTPS_DEFAULT_PROFILES_FILE"));
  const fs::path qos = fs::path(env.at("FASTRTPS_DEFAULT_PROFILES_FILE")).lexically_relative(installed_share);
  EXPECT_EQ(qos, fs::path("qos/cdcr_qos.xml"));
  EXPECT_TRUE(fs::exists(kSourceDir / "deploy" / qos));
}

/// The packages of a Debian base image as this host knows them: what debootstrap's minbase (the
/// debian:* images) installs, the Essential packages and apt, with their dependencies (installed
/// ones, every alternative).
std::set<std::string> base_image_packages() {
  std::map<std::string, std::vector<std::string>> depends;
  std::vector<std::string> todo = {"apt"};
  std::stringstream in(
      run_command({"dpkg-query", "-W", "-f=${Package}\t${Essential}\t${Pre-Depends}, ${Depends}\n"}).out);
  for (std::string line; std::getline(in, line);) {
    std::stringstream fields(line);
    std::string package, essential, deps;
    std::getline(fields, package, '\t');
    std::getline(fields, essential, '\t');
    std::getline(fields, deps);
    if (essential == "yes") todo.push_back(package);
    auto& list = depends[package];
    std::string dep;
    for (char c : deps + ",") {
      if (c == ',' || c == '|') {
        const auto w = split_words(dep);
        if (!w.empty()) list.push_back(w[0].substr(0, w[0].find(':')));
        dep.clear();
      } else {
        dep += c;
      }
    }
  }
  std::set<std::string> base;
  while (!todo.empty()) {
    const std::string p = todo.back();
    todo.pop_back();
    if (!depends.count(p) || !base.insert(p).second) continue;  // not installed here, or seen
    for (const auto& d : depends.at(p)) todo.push_back(d);
  }
  return base;
}

// The run stage installs the package of every shared library an executable it ships needs (its
// direct NEEDED entries, resolved by ldd on this Debian 12 build), or the package is in the base
// image.
TEST(Dockerfile, RunStageHasTheLibrariesOfEveryExecutable) {
  if (!find_on_path("dpkg-query") || !find_on_path("objdump") || !find_on_path("ldd"))
    GTEST_SKIP() << "needs dpkg-query, objdump and ldd (a Debian build host; tools/setup.sh installs binutils)";
  const Dockerfile df = parse_dockerfile(kDockerfile);
  ASSERT_GE(df.stages.size(), 2u);
  const auto installed = apt_installed(df.stages.back());
  ASSERT_FALSE(installed.empty()) << "the run stage installs no packages";
  const auto built = cmake_executables();
  const auto shipped = split_words(df.stages.front().args.count("CDCR_EXECUTABLES")
                                       ? df.stages.front().args.at("CDCR_EXECUTABLES")
                                       : std::string());
  ASSERT_FALSE(shipped.empty());
  // library path as ldd resolved it -> the executable that needs it (for messages)
  std::map<std::string, std::string> libraries;
  for (const auto& exe : shipped) {
    ASSERT_TRUE(built.count(exe)) << exe;
    const fs::path file = built.at(exe);
    ASSERT_TRUE(fs::exists(file)) << file << " is not built";
    std::set<std::string> needed;
    std::stringstream dynamic(run_command({"objdump", "-p", file.string()}).out);
    for (std::string line; std::getline(dynamic, line);) {
      const auto w = split_words(line);
      if (w.size() == 2 && w[0] == "NEEDED") needed.insert(w[1]);
    }
    ASSERT_FALSE(needed.empty()) << "no NEEDED entries in " << file;
    std::stringstream ldd(run_command({"ldd", file.string()}).out);
    std::size_t resolved = 0;
    for (std::string line; std::getline(ldd, line);) {
      const auto w = split_words(line);
      if (w.size() < 3 || w[1] != "=>" || !needed.count(w[0])) continue;
      ASSERT_NE(w[2], "not") << exe << " needs " << w[0] << ", which is not installed here";
      libraries.emplace(w[2], exe);
      ++resolved;
    }
    EXPECT_EQ(resolved, needed.size()) << "ldd did not resolve every NEEDED entry of " << file;
  }
  // dpkg knows a file by the path its package ships it under: with Debian 12's merged /usr that is
  // /lib/... or /usr/lib/..., the link or its target. One query for all (each one scans every list).
  std::map<std::string, std::vector<std::string>> candidates;
  std::vector<std::string> query = {"dpkg-query", "-S"};
  for (const auto& [library, exe] : libraries) {
    for (const std::string& p : {library, fs::canonical(library).string()}) {
      for (const std::string& c : {p, p.rfind("/usr/", 0) == 0 ? p.substr(4) : "/usr" + p}) {
        candidates[library].push_back(c);
        query.push_back(c);
      }
    }
  }
  std::map<std::string, std::string> owner;  // path -> package
  std::stringstream owners(run_command(query).out);  // exit 1: some candidates are nobody's, as expected
  for (std::string line; std::getline(owners, line);) {
    const auto colon_space = line.find(": /");
    if (colon_space == std::string::npos || line.rfind("diversion", 0) == 0) continue;
    owner[line.substr(colon_space + 2)] = line.substr(0, line.find_first_of(":,"));
  }
  std::set<std::string> needed_packages;
  for (const auto& [library, exe] : libraries) {
    std::string package;
    for (const auto& c : candidates[library])
      if (package.empty() && owner.count(c)) package = owner.at(c);
    EXPECT_FALSE(package.empty()) << "no package owns " << library << " (needed by " << exe << ")";
    if (!package.empty()) needed_packages.insert(package);
  }
  EXPECT_GE(needed_packages.size(), 5u) << "fewer packages than expected: ldd output not parsed?";
  const auto base = base_image_packages();
  ASSERT_TRUE(base.count("libc6")) << "the base image's packages were not found";
  for (const auto& package : needed_packages) {
    EXPECT_TRUE(installed.count(package) || base.count(package))
        << "the run stage does not install " << package << " (and it is not in the Debian base image)";
  }
}

// The Dockerfile's build stage takes the image's files from `cmake --install`: the install rules of
// this build must put every shipped executable in bin/ and deploy/'s contents in share/cdcr/ (read
// from the install script CMake generated for this build tree).
TEST(Dockerfile, TheInstallRulesInstallWhatTheImageShips) {
  const std::string install = read_text(fs::path(CDCR_BINARY_DIR) / "cmake_install.cmake");
  ASSERT_FALSE(install.empty()) << "no cmake_install.cmake in " << CDCR_BINARY_DIR;
  const Dockerfile df = parse_dockerfile(kDockerfile);
  ASSERT_FALSE(df.stages.empty());
  const auto built = cmake_executables();
  const auto shipped = split_words(df.stages.front().args.count("CDCR_EXECUTABLES")
                                       ? df.stages.front().args.at("CDCR_EXECUTABLES")
                                       : std::string());
  ASSERT_FALSE(shipped.empty());
  for (const auto& exe : shipped) {
    ASSERT_TRUE(built.count(exe)) << exe;
    const std::string rule = "DESTINATION \"${CMAKE_INSTALL_PREFIX}/bin\" TYPE EXECUTABLE FILES \"" +
                             built.at(exe).string() + "\"";
    EXPECT_NE(install.find(rule), std::string::npos) << "no install rule puts " << exe << " in bin/";
  }
  const std::string deploy_rule = "DESTINATION \"${CMAKE_INSTALL_PREFIX}/share/cdcr\" TYPE DIRECTORY FILES \"" +
                                  (kSourceDir / "deploy").string() + "/\"";
  EXPECT_NE(install.find(deploy_rule), std::string::npos) << "no install rule puts deploy/'s contents in share/cdcr/";
}

TEST(SetupScript, InstallsDockerCompose) {
  // The compose validation needs it; the failure message of compose_config() says setup.sh installs it.
  const auto words = split_words(read_text(kSourceDir / "tools/setup.sh"));
  EXPECT_NE(std::find(words.begin(), words.end(), "docker-compose"), words.end());
}

}  // namespace
