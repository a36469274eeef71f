#include "handpose/cli/app.hpp"

#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include <fmt/format.h>

#include "handpose/core/error.hpp"
#include "handpose/core/logging.hpp"
#include "handpose/core/progress.hpp"
#include "handpose/core/threads.hpp"
#include "toml_config.hpp"

namespace handpose::cli {

void RunContext::AddOutput(const std::string& key, const std::string& path) { summary_["outputs"][key] = path; }

Provenance RunContext::MakeProvenance() const {
  Provenance p;
  p.tool = tool_;
  p.command_line = command_line_;
  p.config_toml = config_toml_;
  p.seed = common_.seed;
  p.created_utc = UtcNowIso8601();
  return p;
}

CLI::Option* PathOption(CLI::Option* option) { return option->type_name("PATH"); }

bool IsPathOption(const CLI::Option& option) { return option.get_type_name().rfind("PATH", 0) == 0; }

CLI::Validator ExistingPath() {
  return CLI::Validator(
      [](std::string& path) -> std::string {
        if (!std::filesystem::exists(path)) return fmt::format("{}: no such file or folder", path);
        return {};
      },
      "PATH");
}

namespace {

// The nearest existing ancestor of `path` (itself included), "." for a relative
// path whose first component does not exist.
std::filesystem::path NearestExisting(const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::path p = path;
  while (!p.empty() && !std::filesystem::exists(p, ec)) p = p.parent_path();
  return p.empty() ? std::filesystem::path(".") : p;
}

// Creating (and removing) a file is the only test that also holds for root,
// read-only mounts and ACLs; access(2) answers for none of them reliably.
void ProbeWritableFolder(const std::filesystem::path& folder, const std::string& option,
                         const std::filesystem::path& path) {
  std::error_code ec;
  if (!std::filesystem::is_directory(folder, ec))
    throw IoError(fmt::format("{} {}: {} is not a directory, so the output cannot be created there", option,
                              path.string(), folder.string()));
  std::string probe = (folder / ".handpose-write-test-XXXXXX").string();
  const int fd = ::mkstemp(probe.data());
  if (fd < 0)
    throw IoError(fmt::format("{} {}: cannot create files in {}: {}", option, path.string(), folder.string(),
                              std::strerror(errno)));
  ::close(fd);
  std::filesystem::remove(probe, ec);
}

}  // namespace

void CheckOutputFile(const std::filesystem::path& path, const std::string& option) {
  std::error_code ec;
  if (path.empty()) throw UsageError(fmt::format("{}: an empty path", option));
  if (std::filesystem::is_directory(path, ec))
    throw UsageError(fmt::format("{} {}: is a directory, expected an output file", option, path.string()));
  const std::filesystem::path parent = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  ProbeWritableFolder(NearestExisting(parent), option, path);
}

void CheckOutputFolder(const std::filesystem::path& path, const std::string& option) {
  std::error_code ec;
  if (path.empty()) throw UsageError(fmt::format("{}: an empty path", option));
  if (std::filesystem::exists(path, ec) && !std::filesystem::is_directory(path, ec))
    throw UsageError(fmt::format("{} {}: exists and is not a directory, expected an output folder", option,
                                 path.string()));
  ProbeWritableFolder(NearestExisting(path), option, path);
}

namespace {

extern "C" void HandleSignal(int sig) {
  if (InterruptRequested()) {  // Second signal: the user means it.
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  RequestInterrupt();
}

// Inside a Slurm task the allocation says how many CPUs the task has.
int DefaultThreads() {
  if (const char* v = std::getenv("SLURM_CPUS_PER_TASK")) {
    char* end = nullptr;
    const long n = std::strtol(v, &end, 10);
    if (end != v && *end == '\0' && n >= 1 && n <= 256) return static_cast<int>(n);
  }
  return 1;
}

void AddCommonOptions(CLI::App& app, CommonOptions* common) {
  app.add_flag("--json", common->json, "Print the run's summary as one JSON object on stdout");
  app.add_option("--seed", common->seed, "Random seed (same inputs + seed => same numbers)")->capture_default_str();
  common->threads = DefaultThreads();
  app.add_option("--threads", common->threads, "Threads this process may use (default: $SLURM_CPUS_PER_TASK in a Slurm task, else 1)")
      ->check(CLI::Range(1, 256))
      ->capture_default_str();
  app.add_option("--log-level", common->log_level, "trace|debug|info|warn|error|off")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "warning", "error", "off"}))
      ->capture_default_str();
  app.add_flag("--quiet,-q", common->quiet, "Only warnings and errors; no progress display");
}

std::string JoinArgs(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    const std::string a = argv[i];
    s += a.find_first_of(" \t\"'") == std::string::npos ? a : "'" + a + "'";
  }
  return s;
}

// A subcommand's --help lists the tool's own options too: they apply after the subcommand as well.
std::string CommonOptionsHelp(const CLI::App& app) {
  std::string s = "\nOptions of the tool (also accepted after the subcommand):\n";
  for (const CLI::Option* op : app.get_options()) {
    if (op->get_lnames().empty() || op->get_lnames().front() == "help") continue;
    std::string type = op->get_type_name();  // "INT:INT in [1 - 256]": the first word is enough here
    type = type.substr(0, type.find(':')).empty() ? type.substr(type.find(':') + 1) : type.substr(0, type.find(':'));
    const std::string name = "--" + op->get_lnames().front() + (op->get_type_size() == 0 ? "" : " " + type);
    s += fmt::format("  {:<32} {}\n", name, op->get_description());
  }
  return s;
}

std::string HelpFooter(const CommandSpec& spec, const std::string& tool, const std::string& common = "") {
  std::string footer = common;
  if (!spec.example.empty()) footer += "\nExample:\n  " + spec.example + "\n";
  footer += fmt::format(
      "\nEvery option can also be set in a TOML file given with --config (keys are the option names\n"
      "without dashes; unknown keys are an error). Exit codes: 0 ok, 1 runtime error, 2 usage error.\n"
      "{} {} ({})\n",
      tool, ToolVersion(), GitCommit());
  return footer;
}

}  // namespace

class AppRunner {
 public:
  static int Run(int argc, char** argv, const std::string& tool, const std::string& description,
                 const std::vector<CommandSpec>& commands, bool single) {
    CLI::App app(description, tool);
    RunContext ctx;
    auto formatter = std::make_shared<internal::TomlConfig>(&app);
    app.config_formatter(formatter);
    app.allow_config_extras(CLI::config_extras_mode::error);
    CLI::Option* config_opt = app.set_config("--config", "", "TOML file holding any of the options below");
    config_opt->check(CLI::ExistingFile);
    config_opt->each([formatter](const std::string& path) { formatter->source_name = path; });
    AddCommonOptions(app, &ctx.common_);
    app.set_version_flag("--version", fmt::format("{} {} ({})", tool, ToolVersion(), GitCommit()));
    app.get_formatter()->column_width(34);

    std::vector<CLI::App*> subs;
    if (single) {
      app.footer(HelpFooter(commands.front(), tool));
      if (commands.front().add_options) commands.front().add_options(app);
    } else {
      app.require_subcommand(1);
      std::string footer = "\nSubcommands are run as: " + tool + " SUBCOMMAND [OPTIONS]; see " + tool +
                           " SUBCOMMAND --help.\n";
      app.footer(footer + HelpFooter(CommandSpec{}, tool));
      for (const CommandSpec& c : commands) {
        CLI::App* sub = app.add_subcommand(c.name, c.summary);
        sub->description(c.description.empty() ? c.summary : c.description);
        sub->footer(HelpFooter(c, tool + " " + c.name, CommonOptionsHelp(app)));
        sub->fallthrough();
        if (c.add_options) c.add_options(*sub);
        subs.push_back(sub);
      }
    }

    try {
      app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
      return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
      return app.exit(e);
    } catch (const CLI::ParseError& e) {
      return Fail(ctx, tool, fmt::format("{} (run '{} --help' for usage)", e.what(), tool), 2);
    } catch (const ConfigError& e) {
      return Fail(ctx, tool, e.what(), 2);
    } catch (const std::exception& e) {
      return Fail(ctx, tool, e.what(), 2);
    }

    const CommandSpec* chosen = &commands.front();
    ctx.tool_ = tool;
    for (std::size_t i = 0; i < subs.size(); ++i)
      if (subs[i]->parsed()) chosen = &commands[i], ctx.tool_ = tool + " " + commands[i].name;

    try {
      SetLogLevel(ctx.common_.quiet ? LogLevel::kWarn : ParseLogLevel(ctx.common_.log_level));
      SetProgressStyle(ctx.common_.quiet ? ProgressStyle::kNone : ProgressStyle::kAuto);
      SetThreadBudget(ctx.common_.threads);
      ctx.command_line_ = JoinArgs(argc, argv);
      ctx.config_toml_ = app.config_to_str(true, false);
      std::signal(SIGINT, HandleSignal);
      std::signal(SIGTERM, HandleSignal);
      ResetInterrupt();
      chosen->run(ctx);
    } catch (const Interrupted&) {
      return Fail(ctx, ctx.tool_, "interrupted; finished work was saved and a rerun resumes from it", 130);
    } catch (const UsageError& e) {
      return Fail(ctx, ctx.tool_, e.what(), 2);
    } catch (const ConfigError& e) {
      return Fail(ctx, ctx.tool_, e.what(), 2);
    } catch (const std::exception& e) {
      return Fail(ctx, ctx.tool_, e.what(), 1);
    } catch (...) {
      return Fail(ctx, ctx.tool_, "unknown internal error", 1);
    }

    if (ctx.common_.json) {
      nlohmann::json out = ctx.summary_;
      out["ok"] = true;
      out["tool"] = ctx.tool_;
      out["tool_version"] = ToolVersion();
      out["git_commit"] = GitCommit();
      out["seed"] = ctx.common_.seed;
      std::cout << out.dump() << std::endl;
    }
    return 0;
  }

 private:
  static int Fail(const RunContext& ctx, const std::string& tool, const std::string& message, int code) {
    std::fflush(stdout);
    std::fprintf(stderr, "%s: error: %s\n", tool.c_str(), message.c_str());
    if (ctx.common_.json) {
      nlohmann::json out{{"ok", false}, {"tool", tool}, {"error", message}, {"exit_code", code}};
      std::cout << out.dump() << std::endl;
    }
    return code;
  }
};

int AppMain(int argc, char** argv, const CommandSpec& command) {
  return AppRunner::Run(argc, argv, command.name, command.summary + "\n\n" + command.description, {command}, true);
}

int AppMain(int argc, char** argv, const std::string& tool, const std::string& description,
            const std::vector<CommandSpec>& subcommands) {
  return AppRunner::Run(argc, argv, tool, description, subcommands, false);
}

}  // namespace handpose::cli
