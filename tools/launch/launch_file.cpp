#include "tools/launch/launch_file.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include "tools/launch/process_group.hpp"

namespace cdcr::launch {

namespace {

using Path = std::filesystem::path;

// Parsing context: the file for messages, and helpers that name the key on every error.
struct Ctx {
  Path file;
  [[noreturn]] void fail(const std::string& key, const std::string& message) const {
    throw LaunchFileError(file, key, message);
  }

  void only_keys(const YAML::Node& map, const std::string& key, const std::set<std::string>& allowed) const {
    for (const auto& kv : map) {
      const std::string k = kv.first.as<std::string>();
      if (!allowed.contains(k)) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        fail(key.empty() ? k : key + "." + k, "unknown key (allowed: " + list + ")");
      }
    }
  }

  std::string scalar(const YAML::Node& node, const std::string& key) const {
    if (!node.IsScalar()) fail(key, "expected a text or number");
    return node.as<std::string>();
  }

  double number(const YAML::Node& node, const std::string& key, double min, double max) const {
    double v = 0;
    try {
      v = node.as<double>();
    } catch (const YAML::Exception&) {
      fail(key, "expected a number, got '" + (node.IsScalar() ? node.as<std::string>() : "a non-scalar") + "'");
    }
    if (!std::isfinite(v) || v < min || v > max) {
      std::ostringstream os;
      os << "value " << v << " outside [" << min << ", " << max << "]";
      fail(key, os.str());
    }
    return v;
  }

  int integer(const YAML::Node& node, const std::string& key, int min, int max) const {
    int v = 0;
    try {
      v = node.as<int>();
    } catch (const YAML::Exception&) {
      fail(key, "expected an integer, got '" + (node.IsScalar() ? node.as<std::string>() : "a non-scalar") + "'");
    }
    if (v < min || v > max) {
      fail(key, "value " + std::to_string(v) + " outside [" + std::to_string(min) + ", " + std::to_string(max) + "]");
    }
    return v;
  }

  bool boolean(const YAML::Node& node, const std::string& key) const {
    try {
      return node.as<bool>();
    } catch (const YAML::Exception&) {
      fail(key, "expected true or false");
    }
  }

  std::vector<std::string> strings(const YAML::Node& node, const std::string& key) const {
    if (!node.IsSequence()) fail(key, "expected a list");
    std::vector<std::string> out;
    for (std::size_t i = 0; i < node.size(); ++i) out.push_back(scalar(node[i], key + "[" + std::to_string(i) + "]"));
    return out;
  }
};

ProcessEntry parse_process(const Ctx& ctx, const YAML::Node& node, const std::string& key) {
  if (!node.IsMap()) ctx.fail(key, "expected a map with name and command");
  ctx.only_keys(node, key, {"name", "command", "args", "restart", "max_restarts", "delay_s", "required",
                            "ready", "ready_timeout_s"});
  ProcessEntry p;
  p.key = key;
  if (!node["name"]) ctx.fail(key + ".name", "missing");
  p.name = ctx.scalar(node["name"], key + ".name");
  if (p.name.empty() || p.name.find_first_of("/ \t") != std::string::npos) {
    ctx.fail(key + ".name", "'" + p.name + "' must be non-empty, without spaces or '/'");
  }
  if (!node["command"]) ctx.fail(key + ".command", "missing");
  p.command = ctx.scalar(node["command"], key + ".command");
  if (p.command.empty()) ctx.fail(key + ".command", "empty");
  if (node["args"]) p.args = ctx.strings(node["args"], key + ".args");
  if (node["restart"]) {
    const std::string r = ctx.scalar(node["restart"], key + ".restart");
    if (r == "never") {
      p.restart = RestartPolicy::kNever;
    } else if (r == "on-failure") {
      p.restart = RestartPolicy::kOnFailure;
    } else {
      ctx.fail(key + ".restart", "'" + r + "' is neither never nor on-failure");
    }
  }
  if (node["max_restarts"]) p.max_restarts = ctx.integer(node["max_restarts"], key + ".max_restarts", 0, 1000);
  if (node["delay_s"]) p.delay_s = ctx.number(node["delay_s"], key + ".delay_s", 0.0, 3600.0);
  if (node["required"]) p.required = ctx.boolean(node["required"], key + ".required");
  if (node["ready"]) p.ready = ctx.scalar(node["ready"], key + ".ready");
  if (node["ready_timeout_s"]) {
    p.ready_timeout_s = ctx.number(node["ready_timeout_s"], key + ".ready_timeout_s", 0.0, 3600.0);
  }
  return p;
}

ScriptStep parse_step(const Ctx& ctx, const YAML::Node& node, const std::string& key) {
  if (!node.IsMap()) ctx.fail(key, "expected a map with one of run, sleep_s, kill, start, stop");
  ScriptStep s;
  s.key = key;
  int kinds = 0;
  for (const char* k : {"run", "sleep_s", "kill", "start", "stop"}) kinds += node[k] ? 1 : 0;
  if (kinds != 1) ctx.fail(key, "needs exactly one of run, sleep_s, kill, start, stop");
  if (node["run"]) {
    ctx.only_keys(node, key, {"run", "expect_exit", "timeout_s", "attempts", "retry_delay_s"});
    s.kind = ScriptStep::Kind::kRun;
    s.argv = ctx.strings(node["run"], key + ".run");
    if (s.argv.empty() || s.argv.front().empty()) ctx.fail(key + ".run", "empty command");
    if (node["expect_exit"]) s.expect_exit = ctx.integer(node["expect_exit"], key + ".expect_exit", 0, 255);
    if (node["timeout_s"]) s.timeout_s = ctx.number(node["timeout_s"], key + ".timeout_s", 0.001, 86400.0);
    if (node["attempts"]) s.attempts = ctx.integer(node["attempts"], key + ".attempts", 1, 10000);
    if (node["retry_delay_s"]) s.retry_delay_s = ctx.number(node["retry_delay_s"], key + ".retry_delay_s", 0.0, 3600.0);
  } else if (node["sleep_s"]) {
    ctx.only_keys(node, key, {"sleep_s"});
    s.kind = ScriptStep::Kind::kSleep;
    s.sleep_s = ctx.number(node["sleep_s"], key + ".sleep_s", 0.0, 86400.0);
  } else if (node["kill"]) {
    ctx.only_keys(node, key, {"kill", "signal"});
    s.kind = ScriptStep::Kind::kKill;
    s.target = ctx.scalar(node["kill"], key + ".kill");
    if (node["signal"]) {
      try {
        s.signal = parse_signal(ctx.scalar(node["signal"], key + ".signal"));
      } catch (const LaunchFileError&) {
        throw;
      } catch (const std::invalid_argument& e) {
        ctx.fail(key + ".signal", e.what());
      }
    }
  } else if (node["start"]) {
    ctx.only_keys(node, key, {"start"});
    s.kind = ScriptStep::Kind::kStart;
    s.target = ctx.scalar(node["start"], key + ".start");
  } else {
    ctx.only_keys(node, key, {"stop"});
    s.kind = ScriptStep::Kind::kStop;
    s.target = ctx.scalar(node["stop"], key + ".stop");
  }
  return s;
}

}  // namespace

LaunchFileError::LaunchFileError(const Path& file, const std::string& key, const std::string& message)
    : std::invalid_argument(file.string() + ": " + (key.empty() ? "" : key + ": ") + message), key_(key) {}

std::string ScriptStep::describe() const {
  switch (kind) {
    case Kind::kRun: {
      std::string text = "run";
      for (const auto& a : argv) text += " " + a;
      return text;
    }
    case Kind::kSleep: {
      std::ostringstream os;
      os << "sleep " << sleep_s << " s";
      return os.str();
    }
    case Kind::kKill:
      return "kill -" + signal_name(signal) + " " + target;
    case Kind::kStart:
      return "start " + target;
    case Kind::kStop:
      return "stop " + target;
  }
  return "?";
}

const ProcessEntry* LaunchFile::find(const std::string& name) const {
  for (const auto& p : processes) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

LaunchFile LaunchFile::load(const Path& file) {
  std::ifstream in(file);
  if (!in) throw LaunchFileError(file, "", "cannot read the file");
  std::stringstream text;
  text << in.rdbuf();
  return parse(text.str(), file);
}

LaunchFile LaunchFile::parse(const std::string& text, const Path& file) {
  const Ctx ctx{file};
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    ctx.fail("", std::string("YAML syntax: ") + e.what());
  }
  if (!root.IsMap()) ctx.fail("", "expected a map with processes (and environment, script)");
  ctx.only_keys(root, "", {"environment", "processes", "script", "recording", "stop_grace_s", "start_gap_s", "progress"});

  LaunchFile lf;
  lf.file = file;
  try {
    if (root["environment"]) {
      const YAML::Node env = root["environment"];
      if (!env.IsMap()) ctx.fail("environment", "expected a map NAME: value");
      for (const auto& kv : env) {
        const std::string name = kv.first.as<std::string>();
        if (name.empty() || name.find('=') != std::string::npos) ctx.fail("environment." + name, "bad variable name");
        lf.environment.emplace_back(name, ctx.scalar(kv.second, "environment." + name));
      }
    }
    if (!root["processes"]) ctx.fail("processes", "missing");
    const YAML::Node procs = root["processes"];
    if (!procs.IsSequence() || procs.size() == 0) ctx.fail("processes", "expected a non-empty list");
    for (std::size_t i = 0; i < procs.size(); ++i) {
      const std::string key = "processes[" + std::to_string(i) + "]";
      ProcessEntry p = parse_process(ctx, procs[i], key);
      if (lf.find(p.name) != nullptr) ctx.fail(key + ".name", "duplicate name '" + p.name + "'");
      lf.processes.push_back(std::move(p));
    }
    if (root["recording"]) lf.recording = ctx.scalar(root["recording"], "recording");
    if (root["stop_grace_s"]) lf.stop_grace_s = ctx.number(root["stop_grace_s"], "stop_grace_s", 0.0, 600.0);
    if (root["start_gap_s"]) lf.start_gap_s = ctx.number(root["start_gap_s"], "start_gap_s", 0.0, 60.0);
    if (const YAML::Node p = root["progress"]) {
      if (!p.IsMap()) ctx.fail("progress", "expected a map with process, match (and period_s)");
      ctx.only_keys(p, "progress", {"process", "match", "period_s"});
      Progress progress;
      if (!p["process"]) ctx.fail("progress.process", "missing");
      progress.process = ctx.scalar(p["process"], "progress.process");
      if (lf.find(progress.process) == nullptr) ctx.fail("progress.process", "no process named '" + progress.process + "'");
      if (!p["match"]) ctx.fail("progress.match", "missing");
      progress.match = ctx.scalar(p["match"], "progress.match");
      if (progress.match.empty()) ctx.fail("progress.match", "must not be empty");
      if (p["period_s"]) progress.period_s = ctx.number(p["period_s"], "progress.period_s", 1.0, 3600.0);
      lf.progress = progress;
    }
    if (root["script"]) {
      const YAML::Node script = root["script"];
      if (!script.IsSequence()) ctx.fail("script", "expected a list of steps");
      lf.has_script = true;
      for (std::size_t i = 0; i < script.size(); ++i) {
        const std::string key = "script[" + std::to_string(i) + "]";
        ScriptStep s = parse_step(ctx, script[i], key);
        if (!s.target.empty() && lf.find(s.target) == nullptr) {
          const char* k = s.kind == ScriptStep::Kind::kKill ? ".kill" : s.kind == ScriptStep::Kind::kStart ? ".start" : ".stop";
          ctx.fail(key + k, "no process named '" + s.target + "'");
        }
        lf.script.push_back(std::move(s));
      }
    }
  } catch (const LaunchFileError&) {
    throw;
  } catch (const YAML::Exception& e) {
    ctx.fail("", std::string("YAML: ") + e.what());
  }
  return lf;
}

std::string substitute(std::string text, const std::map<std::string, std::string>& vars) {
  for (const auto& [name, value] : vars) {
    const std::string pattern = "{" + name + "}";
    for (std::size_t pos = text.find(pattern); pos != std::string::npos; pos = text.find(pattern, pos + value.size())) {
      text.replace(pos, pattern.size(), value);
    }
  }
  return text;
}

}  // namespace cdcr::launch
