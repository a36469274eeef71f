#include "toml_config.hpp"

#include <filesystem>
#include <sstream>

#include <fmt/format.h>
#include <toml++/toml.h>

#include "handpose/core/config_keys.hpp"
#include "handpose/cli/app.hpp"
#include "handpose/core/error.hpp"

namespace handpose::cli::internal {
namespace {

std::string ScalarToString(const toml::node& node, const std::string& where) {
  if (auto s = node.as_string()) return s->get();
  if (auto i = node.as_integer()) return std::to_string(i->get());
  if (auto f = node.as_floating_point()) return fmt::format("{}", f->get());
  if (auto b = node.as_boolean()) return b->get() ? "true" : "false";
  throw ConfigError(fmt::format("{}: expected a string, number or boolean", where));
}

CLI::Option* FindOption(CLI::App* app, const std::string& key) {
  for (const std::string& name : {key, [&] {
         std::string dashed = key;
         for (char& c : dashed)
           if (c == '_') c = '-';
         return dashed;
       }()}) {
    if (auto* op = app->get_option_no_throw("--" + name)) return op;
  }
  return nullptr;
}

std::vector<std::string> OptionNames(CLI::App* app) {
  std::vector<std::string> names;
  for (const CLI::Option* op : app->get_options())
    if (op->get_configurable() && !op->get_lnames().empty()) names.push_back(op->get_lnames().front());
  return names;
}

[[noreturn]] void ThrowUnknown(const std::string& file, const std::string& key, CLI::App* app) {
  ThrowUnknownKey(fmt::format("{} (options of {})", file, app->get_name().empty() ? "this tool" : app->get_name()), key,
                  OptionNames(app));
}

}  // namespace

std::vector<CLI::ConfigItem> TomlConfig::from_config(std::istream& input) const {
  std::stringstream buffer;
  buffer << input.rdbuf();
  const std::string file = source_name.empty() ? "config" : source_name;
  toml::table table;
  try {
    table = toml::parse(buffer.str(), file);
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: invalid TOML: {}", file, e.source().begin.line,
                                  e.source().begin.column, e.description()));
  }

  // Keys apply to the root app, or to the subcommand being run; a table named
  // after that subcommand is accepted too.
  // Subcommands may nest (handpose-crossval plan grasp): the innermost one being run.
  CLI::App* selected = nullptr;
  for (CLI::App* app = root_; !app->get_subcommands().empty();) selected = app = app->get_subcommands().back();
  const std::filesystem::path config_dir = std::filesystem::path(file).parent_path();

  std::vector<CLI::ConfigItem> items;
  auto emit = [&](CLI::App* target, const std::string& key, const toml::node& value) {
    const std::string where = fmt::format("{}: key '{}'", file, key);
    CLI::Option* op = FindOption(target, key);
    if (op == nullptr && target != root_) {
      if (FindOption(root_, key)) target = root_, op = FindOption(root_, key);
    }
    if (op == nullptr) ThrowUnknown(file, key, target);
    if (op->get_lnames().front() == "config") throw ConfigError(where + ": a config file cannot name another");
    CLI::ConfigItem item;
    for (CLI::App* app = target; app != nullptr && app != root_; app = app->get_parent())
      item.parents.insert(item.parents.begin(), app->get_name());
    item.name = op->get_lnames().front();
    if (const toml::array* arr = value.as_array()) {
      for (const toml::node& element : *arr) item.inputs.push_back(ScalarToString(element, where));
    } else {
      item.inputs.push_back(ScalarToString(value, where));
    }
    if (IsPathOption(*op) && !config_dir.empty())
      for (std::string& input : item.inputs)
        if (!input.empty() && std::filesystem::path(input).is_relative()) input = (config_dir / input).lexically_normal().string();
    items.push_back(std::move(item));
  };

  for (const auto& [key_view, node] : table) {
    const std::string key(key_view.str());
    if (const toml::table* sub_table = node.as_table()) {
      if (selected == nullptr || key != selected->get_name()) {
        throw ConfigError(fmt::format("{}: table [{}] matches no subcommand being run{}", file, key,
                                      selected ? " (running '" + selected->get_name() + "')" : ""));
      }
      for (const auto& [sub_key, sub_node] : *sub_table) emit(selected, std::string(sub_key.str()), sub_node);
      continue;
    }
    emit(selected ? selected : root_, key, node);
  }
  return items;
}

}  // namespace handpose::cli::internal
