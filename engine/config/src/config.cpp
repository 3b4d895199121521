#include "manitrack/engine/config.hpp"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <set>
#include <sstream>

#include <boost/program_options/options_description.hpp>
#include <boost/program_options/parsers.hpp>

#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::engine {

namespace fs = std::filesystem;
namespace po = boost::program_options;

namespace {

std::string trim(const std::string& s) {
  const auto first = s.find_first_not_of(" \t\r\n");
  if (first == std::string::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n");
  return s.substr(first, last - first + 1);
}

// Splits "a.b.c" into ("a.b", "c"); false if there is no dot or either side is empty.
bool split_last_dot(const std::string& dotted, std::string& section, std::string& key) {
  const auto dot = dotted.rfind('.');
  if (dot == std::string::npos || dot == 0 || dot + 1 == dotted.size()) return false;
  section = dotted.substr(0, dot);
  key = dotted.substr(dot + 1);
  return true;
}

std::string did_you_mean(const std::string& name, const std::vector<std::string>& candidates) {
  const auto near = nearest_names(name, candidates, 1);
  return near.empty() ? std::string() : "; did you mean '" + near.front() + "'?";
}

std::string list_names(const std::vector<std::string>& names) {
  if (names.empty()) return "none";
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out;
}

const ParameterSpec* find_spec(const std::vector<ParameterSpec>& specs, const std::string& name) {
  for (const auto& s : specs) {
    if (s.name == name) return &s;
  }
  return nullptr;
}

std::vector<std::string> spec_names(const std::vector<ParameterSpec>& specs) {
  std::vector<std::string> out;
  for (const auto& s : specs) out.push_back(s.name);
  return out;
}

std::vector<std::string> plugin_names(const PluginRegistry& registry, std::optional<PluginKind> kind = {}) {
  std::vector<std::string> out;
  for (const auto& p : registry.plugins()) {
    if (!kind || p.kind == *kind) out.push_back(p.name);
  }
  return out;
}

std::string with_article(PluginKind kind) {
  return std::string(kind == PluginKind::Embedder ? "an " : "a ") + to_string(kind);
}

std::optional<Role> role_from_section(const std::string& name) {
  for (Role r : all_roles()) {
    if (name == section_name(r)) return r;
  }
  return std::nullopt;
}

std::vector<std::string> role_section_names() {
  std::vector<std::string> out;
  for (Role r : all_roles()) out.push_back(section_name(r));
  return out;
}

}  // namespace

std::string location(const ConfigEntry& entry) {
  return entry.line > 0 ? entry.file + ":" + std::to_string(entry.line) : entry.file;
}

// ---------------------------------------------------------------------------- parsing

Config Config::from_file(const std::string& path) {
  return from_string(io::read_file(path, "config file"), path);
}

Config Config::from_string(const std::string& text, const std::string& name) {
  // Pass 1, our own scan: syntax errors and the line of every key and section (Boost.PO
  // reports neither). It follows PO's rules: '#' starts a comment anywhere on a line,
  // whitespace around names and values is dropped.
  std::map<std::string, int> key_lines;  // "section.key" -> line
  std::vector<std::pair<std::string, int>> section_headers;
  {
    std::istringstream lines(text);
    std::string raw;
    std::string current;
    int number = 0;
    while (std::getline(lines, raw)) {
      ++number;
      const std::string where = name + ":" + std::to_string(number) + ": ";
      std::string line = trim(raw.substr(0, raw.find('#')));
      if (line.empty()) continue;
      if (line.front() == '[') {
        if (line.back() != ']') throw Error(where + "a section header must end with ']', found '" + line + "'");
        current = line.substr(1, line.size() - 2);
        if (current.empty()) throw Error(where + "empty section name '[]'");
        // Boost.PO keeps the text between the brackets verbatim, so "[ embedder ]" would be
        // a different section there than here: refuse blanks instead of guessing.
        if (current.find_first_of(" \t") != std::string::npos) {
          throw Error(where + "section name '[" + current + "]' contains blanks; write it without spaces, "
                      "as in [embedder.walk]");
        }
        if (current.front() == '.' || current.back() == '.' || current.find("..") != std::string::npos) {
          throw Error(where + "invalid section name '[" + current + "]' (dots separate role and activity, "
                      "as in [embedder.walk])");
        }
        // A repeated header would merge both blocks silently; a second [tracker] far below the
        // first is almost always a copy-paste slip, so say where the first one is.
        for (const auto& [seen, at] : section_headers) {
          if (seen == current) {
            throw Error(where + "section [" + current + "] appears again (first at line " + std::to_string(at) +
                        "); write its keys under one [" + current + "] header");
          }
        }
        section_headers.emplace_back(current, number);
        continue;
      }
      const auto eq = line.find('=');
      if (eq == std::string::npos) {
        throw Error(where + "expected '[section]', 'key = value', a comment (#) or a blank line, found '" + line +
                    "'");
      }
      const std::string key = trim(line.substr(0, eq));
      if (key.empty()) throw Error(where + "missing key name before '='");
      if (key.find('.') != std::string::npos) {
        throw Error(where + "key '" + key + "' contains a dot; keys are plain names, put them under a [section]");
      }
      if (current.empty()) {
        throw Error(where + "key '" + key + "' is outside any section; add a [section] header above it");
      }
      const std::string full = current + "." + key;
      auto [it, fresh] = key_lines.emplace(full, number);
      if (!fresh) {
        throw Error(where + "key '" + key + "' in [" + current + "] is already set at line " +
                    std::to_string(it->second));
      }
    }
  }

  // Pass 2, Boost.Program_options: the values. No option is registered: every key arrives
  // as an unregistered "section.key" option with its value.
  po::parsed_options parsed(nullptr);
  try {
    std::istringstream in(text);
    po::options_description none;
    parsed = po::parse_config_file(in, none, /*allow_unregistered=*/true);
  } catch (const po::error& e) {
    throw Error(name + ": cannot parse as INI: " + e.what());
  }

  Config config;
  config.source_ = name;
  for (const auto& [section, line] : section_headers) {
    if (!config.sections_.count(section)) {
      config.sections_[section];
      config.order_.push_back(section);
      config.section_locations_[section] = name + ":" + std::to_string(line);
    }
  }
  for (const auto& option : parsed.options) {
    std::string section, key;
    if (!split_last_dot(option.string_key, section, key)) {
      throw Error(name + ": key '" + option.string_key + "' is outside any section");
    }
    const auto line = key_lines.find(option.string_key);
    const std::string value = option.value.empty() ? std::string() : option.value.front();
    config.add(section, key, ConfigEntry{value, name, line == key_lines.end() ? 0 : line->second}, false);
  }
  return config;
}

void Config::add(const std::string& section, const std::string& key, ConfigEntry entry, bool replace) {
  if (!sections_.count(section)) {
    order_.push_back(section);
    section_locations_[section] = location(entry);
  }
  auto& keys = sections_[section];
  if (!replace && keys.count(key)) {
    throw Error(location(entry) + ": key '" + key + "' in [" + section + "] is already set at " +
                location(keys[key]));
  }
  keys[key] = std::move(entry);
}

void Config::set_override(const std::string& assignment) {
  const auto eq = assignment.find('=');
  std::string section, key;
  if (eq == std::string::npos || !split_last_dot(trim(assignment.substr(0, eq)), section, key)) {
    throw Error("--set '" + assignment + "': expected section.key=value (e.g. tracker.particles=800; the key is "
                "after the last dot, so embedder.walk.k=20 sets k in [embedder.walk])");
  }
  const std::string value = trim(assignment.substr(eq + 1));
  const std::string origin = "--set " + trim(assignment);
  auto s = sections_.find(section);
  if (value.empty()) {
    if (s != sections_.end() && s->second.count(key)) {
      notices_.push_back(origin + ": removed '" + key + "' from [" + section + "] (set at " +
                         location(s->second[key]) + ")");
      s->second.erase(key);
    }
    return;
  }
  const std::string role = section.substr(0, section.find('.'));
  if (key == "plugin" && role_from_section(role) && s != sections_.end()) {
    // An activity section without its own plugin key inherits the role's plugin.
    std::optional<ConfigEntry> previous = get(section, "plugin");
    if (!previous && role != section) previous = get(role, "plugin");
    if (previous && previous->value != value) {
      std::string dropped;
      for (auto it = s->second.begin(); it != s->second.end();) {
        if (it->first != "plugin") {
          dropped += (dropped.empty() ? "" : ", ") + it->first + " (" + location(it->second) + ")";
          it = s->second.erase(it);
        } else {
          ++it;
        }
      }
      if (!dropped.empty()) {
        notices_.push_back(origin + ": [" + section + "] now chooses '" + value + "' instead of '" +
                           previous->value + "', so the keys set there before (for '" + previous->value +
                           "') are dropped: " + dropped);
      }
    }
  }
  add(section, key, ConfigEntry{value, origin, 0}, true);
}

std::optional<ConfigEntry> Config::get(const std::string& section, const std::string& key) const {
  auto s = sections_.find(section);
  if (s == sections_.end()) return std::nullopt;
  auto k = s->second.find(key);
  if (k == s->second.end()) return std::nullopt;
  return k->second;
}

std::map<std::string, ConfigEntry> Config::section(const std::string& name) const {
  auto s = sections_.find(name);
  return s == sections_.end() ? std::map<std::string, ConfigEntry>{} : s->second;
}

std::string Config::section_location(const std::string& name) const {
  auto s = section_locations_.find(name);
  return s == section_locations_.end() ? source_ : s->second;
}

Config load_config(const std::string& path, const std::vector<std::string>& overrides, std::ostream* notices) {
  Config config = path.empty() ? Config() : Config::from_file(path);
  for (const auto& o : overrides) config.set_override(o);
  if (notices) {
    for (const auto& n : config.notices()) *notices << "note: " << n << "\n";
  }
  return config;
}

// ---------------------------------------------------------------------------- roles

const std::vector<Role>& all_roles() {
  static const std::vector<Role> roles{Role::Embedder, Role::PoseRegressor, Role::SensorRegressor, Role::Prior,
                                       Role::Dynamics,  Role::PoseReadout};
  return roles;
}

const std::vector<Role>& compound_roles() {
  static const std::vector<Role> roles{Role::Embedder, Role::PoseRegressor, Role::SensorRegressor, Role::Prior,
                                       Role::Dynamics};
  return roles;
}

const char* section_name(Role role) {
  switch (role) {
    case Role::Embedder: return "embedder";
    case Role::PoseRegressor: return "pose_regressor";
    case Role::SensorRegressor: return "sensor_regressor";
    case Role::Prior: return "prior";
    case Role::Dynamics: return "dynamics";
    case Role::PoseReadout: return "pose_readout";
  }
  return "unknown";
}

PluginKind kind_of(Role role) {
  switch (role) {
    case Role::Embedder: return PluginKind::Embedder;
    case Role::PoseRegressor:
    case Role::SensorRegressor:
    case Role::PoseReadout: return PluginKind::Regressor;
    case Role::Prior: return PluginKind::Prior;
    case Role::Dynamics: return PluginKind::Dynamics;
  }
  return PluginKind::Embedder;
}

bool chooses(const Config& config, Role role, const std::string& activity) {
  const std::string base = section_name(role);
  auto given = [&](const std::string& section) {
    const auto entry = config.get(section, "plugin");
    return entry && !entry->value.empty();
  };
  return given(base) || (!activity.empty() && given(base + "." + activity));
}

ComponentChoice component(const Config& config, Role role, const std::string& activity) {
  const std::string base_name = section_name(role);
  const std::string activity_name = activity.empty() ? std::string() : base_name + "." + activity;
  const auto base = config.section(base_name);
  const auto specific = activity.empty() ? std::map<std::string, ConfigEntry>{} : config.section(activity_name);

  std::optional<ConfigEntry> plugin;
  if (auto it = specific.find("plugin"); it != specific.end()) plugin = it->second;
  if (!plugin) {
    if (auto it = base.find("plugin"); it != base.end()) plugin = it->second;
  }
  if (!plugin || plugin->value.empty()) {
    throw Error((config.source().empty() ? std::string("configuration") : config.source()) + ": no plugin chosen for [" +
                base_name + "]" + (activity.empty() ? "" : " (activity '" + activity + "')") + "; add 'plugin = <name>' "
                "under [" + base_name + "] (manitrack-plugins lists the " + to_string(kind_of(role)) + " plugins)");
  }

  ComponentChoice choice;
  choice.plugin = plugin->value;
  for (const auto& [key, entry] : config.section(choice.plugin)) choice.parameters[key] = entry.value;
  auto base_plugin = base.find("plugin");
  if (base_plugin != base.end() && base_plugin->second.value == choice.plugin) {
    for (const auto& [key, entry] : base) {
      if (key != "plugin") choice.parameters[key] = entry.value;
    }
  }
  for (const auto& [key, entry] : specific) {
    if (key != "plugin") choice.parameters[key] = entry.value;
  }
  const bool from_activity = !specific.empty();
  choice.context = "[" + (from_activity ? activity_name : base_name) + "] in " +
                   (plugin->line > 0 ? plugin->file : std::string("--set"));
  return choice;
}

// ---------------------------------------------------------------------------- validation

namespace {

struct Validator {
  const Config& config;
  const PluginRegistry& registry;
  const std::vector<SectionSpec>& engine_sections;
  const std::vector<std::string>& activities;
  const std::vector<Role>& required_roles;
  std::vector<std::string> problems;

  const SectionSpec* engine_section(const std::string& name) const {
    for (const auto& s : engine_sections) {
      if (s.name == name) return &s;
    }
    return nullptr;
  }

  void check_keys(const std::string& section, const std::vector<ParameterSpec>& specs, const std::string& owner,
                  bool allow_plugin_key) {
    for (const auto& [key, entry] : config.section(section)) {
      if (key == "plugin" && allow_plugin_key) continue;
      const ParameterSpec* spec = find_spec(specs, key);
      if (!spec) {
        problems.push_back(location(entry) + ": unknown key '" + key + "' in [" + section + "]" +
                           did_you_mean(key, spec_names(specs)) + (owner.empty() ? "" : " (" + owner + ")"));
        continue;
      }
      const std::string problem = check_value(*spec, entry.value);
      if (!problem.empty()) {
        problems.push_back(location(entry) + ": bad value for '" + key + "' in [" + section + "]: " + problem +
                           " (" + to_string(spec->type) + ": " + spec->doc + ")");
      }
    }
  }

  // Checks that `entry` names a usable plugin of the role's kind; returns it or null.
  const PluginInfo* check_plugin(const std::string& section, const ConfigEntry& entry, Role role) {
    const PluginKind kind = kind_of(role);
    if (!registry.has(entry.value)) {
      for (const auto& b : registry.broken()) {
        if (b.name == entry.value) {
          problems.push_back(location(entry) + ": plugin '" + entry.value + "' chosen in [" + section +
                             "] cannot be used: " + b.file + ": " + b.reason);
          return nullptr;
        }
      }
      problems.push_back(location(entry) + ": unknown plugin '" + entry.value + "' in [" + section + "]" +
                         did_you_mean(entry.value, plugin_names(registry)) + " (" + to_string(kind) +
                         " plugins found: " + list_names(plugin_names(registry, kind)) +
                         "; run manitrack-plugins to see the directories searched)");
      return nullptr;
    }
    const PluginInfo& info = registry.info(entry.value);
    if (info.kind != kind) {
      problems.push_back(location(entry) + ": plugin '" + entry.value + "' in [" + section + "] is " +
                         with_article(info.kind) + ", but the role " + section_name(role) + " needs " +
                         with_article(kind) + " (" + to_string(kind) +
                         " plugins found: " + list_names(plugin_names(registry, kind)) + ")");
      return nullptr;
    }
    return &info;
  }

  void check_role(Role role) {
    const std::string name = section_name(role);
    const auto plugin = config.get(name, "plugin");
    const bool required = std::find(required_roles.begin(), required_roles.end(), role) != required_roles.end();
    if (!plugin && !required && !config.has_section(name)) return;
    if (!plugin) {
      problems.push_back((config.has_section(name) ? config.section_location(name)
                                                   : (config.source().empty() ? std::string("configuration")
                                                                              : config.source())) +
                         ": no plugin chosen for the role [" + name + "]; add 'plugin = <name>' under [" + name +
                         "] (" + to_string(kind_of(role)) +
                         " plugins found: " + list_names(plugin_names(registry, kind_of(role))) + ")");
      return;
    }
    if (const PluginInfo* info = check_plugin(name, *plugin, role)) {
      check_keys(name, info->parameters, "plugin " + info->name, true);
    }
  }

  void check_activity_section(const std::string& section, Role role, const std::string& activity) {
    if (!activities.empty() && std::find(activities.begin(), activities.end(), activity) == activities.end()) {
      problems.push_back(config.section_location(section) + ": [" + section + "] is for activity '" + activity +
                         "', which is not one of the activities (" + list_names(activities) + ")" +
                         did_you_mean(activity, activities));
      return;
    }
    std::optional<ConfigEntry> plugin = config.get(section, "plugin");
    if (!plugin) plugin = config.get(section_name(role), "plugin");
    if (!plugin) return;  // reported by check_role
    if (const PluginInfo* info = check_plugin(section, *plugin, role)) {
      check_keys(section, info->parameters, "plugin " + info->name, true);
    }
  }

  void check_plugins_section() {
    for (const auto& [key, entry] : config.section("plugins")) {
      if (key != "path") {
        problems.push_back(location(entry) + ": unknown key '" + key + "' in [plugins]" +
                           did_you_mean(key, {"path"}) + " ([plugins] takes only 'path')");
      }
    }
    for (const auto& dir : plugin_directories(config)) {
      std::error_code ec;
      if (!fs::is_directory(dir, ec)) {
        problems.push_back(location(*config.get("plugins", "path")) + ": plugin directory '" + dir +
                           "' does not exist");
      }
    }
  }

  void run() {
    std::vector<std::string> valid_sections{"plugins"};
    for (const auto& s : engine_sections) valid_sections.push_back(s.name);
    for (const auto& r : role_section_names()) valid_sections.push_back(r);
    for (const auto& p : registry.plugins()) valid_sections.push_back(p.name);

    for (const auto& section : config.sections()) {
      if (section == "plugins") {
        check_plugins_section();
      } else if (const SectionSpec* spec = engine_section(section)) {
        check_keys(section, spec->parameters, "", false);
      } else if (role_from_section(section)) {
        continue;  // checked below, also when absent
      } else if (registry.has(section)) {
        check_keys(section, registry.info(section).parameters, "defaults of plugin " + section, false);
      } else if (const auto dot = section.find('.'); dot != std::string::npos && role_from_section(section.substr(0, dot))) {
        check_activity_section(section, *role_from_section(section.substr(0, dot)), section.substr(dot + 1));
      } else {
        std::string hint = did_you_mean(section, valid_sections);
        if (hint.empty() && section.find('.') != std::string::npos) {
          hint = did_you_mean(section.substr(0, section.find('.')), role_section_names());
          if (!hint.empty()) hint += " (per-activity sections are [<role>.<activity>])";
        }
        bool is_broken = false;
        for (const auto& b : registry.broken()) {
          if (b.name == section) {
            problems.push_back(config.section_location(section) + ": [" + section + "] sets defaults of plugin '" +
                               section + "', which cannot be used: " + b.reason);
            is_broken = true;
          }
        }
        if (!is_broken) {
          problems.push_back(config.section_location(section) + ": unknown section [" + section + "]" + hint +
                             " (valid: engine sections, roles " + list_names(role_section_names()) +
                             ", [<role>.<activity>], [plugins], or a plugin's name)");
        }
      }
    }
    for (Role role : all_roles()) check_role(role);
  }
};

}  // namespace

void validate(const Config& config, const PluginRegistry& registry, const std::vector<SectionSpec>& engine_sections,
              const std::vector<std::string>& activities, const std::vector<Role>& required_roles) {
  Validator v{config, registry, engine_sections, activities, required_roles, {}};
  v.run();
  if (v.problems.empty()) return;
  std::string message;
  for (const auto& p : v.problems) message += (message.empty() ? "" : "\n") + p;
  throw Error(message);
}

ParameterValues section_values(const Config& config, const SectionSpec& spec) {
  std::vector<SectionSpec> only{spec};
  PluginRegistry::Options none;
  none.use_environment = none.use_build_tree = none.use_install_prefix = false;
  static const PluginRegistry empty_registry(none);
  static const std::vector<std::string> no_activities;
  static const std::vector<Role> no_roles;
  Validator v{config, empty_registry, only, no_activities, no_roles, {}};
  v.check_keys(spec.name, spec.parameters, "", false);
  if (!v.problems.empty()) {
    std::string message;
    for (const auto& p : v.problems) message += (message.empty() ? "" : "\n") + p;
    throw Error(message);
  }
  std::map<std::string, std::string> given;
  for (const auto& [key, entry] : config.section(spec.name)) given[key] = entry.value;
  return resolve_parameters(spec.parameters, given,
                            "[" + spec.name + "] in " + (config.source().empty() ? "--set" : config.source()));
}

std::vector<std::string> plugin_directories(const Config& config) {
  std::vector<std::string> out;
  const auto path = config.get("plugins", "path");
  if (!path) return out;
  const fs::path base = path->line > 0 ? fs::absolute(fs::path(path->file)).parent_path() : fs::current_path();
  std::istringstream in(path->value);
  std::string item;
  while (std::getline(in, item, ':')) {
    item = trim(item);
    if (item.empty()) continue;
    fs::path p(item);
    out.push_back((p.is_absolute() ? p : base / p).lexically_normal().string());
  }
  return out;
}

PluginRegistry::Options registry_options(const Config& config, const std::vector<std::string>& plugin_paths,
                                         std::ostream* warnings) {
  PluginRegistry::Options options;
  for (const auto& d : plugin_paths) {
    if (d.empty()) continue;
    // Typed on this command line, so the working directory is what the user meant.
    std::error_code ec;
    options.directories.push_back(fs::absolute(d, ec).lexically_normal().string());
  }
  for (const auto& d : plugin_directories(config)) options.directories.push_back(d);
  options.warnings = warnings;
  return options;
}

PluginRegistry::Options model_registry_options(const std::string& model_config_text,
                                               const std::vector<std::string>& plugin_paths, std::ostream* warnings) {
  PluginRegistry::Options options = registry_options(Config(), plugin_paths, warnings);
  options.fallback_directories = remembered_plugin_directories(model_config_text);
  options.remedy = "--plugin-path or MANITRACK_PLUGIN_PATH";
  return options;
}

const char* const kPluginPathHelp =
    "extra plugin directory, searched after MANITRACK_PLUGIN_PATH and before the config's [plugins] path, the "
    "build tree and the installation (repeatable; docs/plugins.md)";

std::vector<std::string> remembered_plugin_directories(const std::string& config_text) {
  std::vector<std::string> out;
  Config stored;
  try {
    stored = Config::from_string(config_text, "the model's resolved config");
  } catch (const Error&) {
    return out;  // a model whose config does not parse remembers nothing; loading reports the rest
  }
  const auto path = stored.get("plugins", "path");
  if (!path) return out;
  std::istringstream in(path->value);
  for (std::string item; std::getline(in, item, ':');) {
    item = trim(item);
    if (!item.empty() && fs::path(item).is_absolute()) out.push_back(item);
  }
  return out;
}

// ---------------------------------------------------------------------------- printing

namespace {

void write_parameters(std::ostringstream& out, const std::vector<ParameterSpec>& specs,
                      const std::map<std::string, std::string>& given) {
  for (const auto& spec : specs) {
    auto it = given.find(spec.name);
    const std::string value = it == given.end() ? spec.default_value : it->second;
    out << "# " << spec.doc << " (" << to_string(spec.type) << ", default " << spec.default_value
        << (spec.range.empty() ? "" : ", in " + spec.range) << ")\n"
        << spec.name << " = " << value << "\n";
  }
}

}  // namespace

std::string resolved_ini(const Config& config, const PluginRegistry& registry,
                         const std::vector<SectionSpec>& engine_sections, const std::vector<std::string>& activities) {
  validate(config, registry, engine_sections, activities);
  std::ostringstream out;
  out << "# Resolved manitrack configuration: every value, defaults filled in";
  if (!config.source().empty()) out << ", from " << config.source();
  out << ".\n# Reading it back gives the same configuration.\n";

  std::vector<std::string> dirs = plugin_directories(config);
  // Where the chosen plugins came from, unless from the build tree or the installation
  // (found anyway): the model trained with this text then remembers it (manitrack-track).
  auto remember = [&](const std::string& plugin) {
    if (!registry.has(plugin)) return;
    const std::string& dir = registry.info(plugin).directory;
    for (const auto& d : registry.search_directories()) {
      if (d.path == dir && (d.origin == "build tree" || d.origin == "install prefix")) return;
    }
    if (std::find(dirs.begin(), dirs.end(), dir) == dirs.end()) dirs.push_back(dir);
  };
  for (Role role : all_roles()) {
    if (const auto entry = config.get(section_name(role), "plugin")) remember(entry->value);
    const std::string prefix = std::string(section_name(role)) + ".";
    for (const auto& section : config.sections()) {
      if (section.rfind(prefix, 0) != 0) continue;
      if (const auto entry = config.get(section, "plugin")) remember(entry->value);
    }
  }
  if (!dirs.empty()) {
    std::string joined;
    for (const auto& d : dirs) joined += (joined.empty() ? "" : ":") + d;
    out << "\n[plugins]\npath = " << joined << "\n";
  }
  for (const auto& spec : engine_sections) {
    out << "\n";
    if (!spec.doc.empty()) out << "# " << spec.doc << "\n";
    out << "[" << spec.name << "]\n";
    std::map<std::string, std::string> given;
    for (const auto& [key, entry] : config.section(spec.name)) given[key] = entry.value;
    write_parameters(out, spec.parameters, given);
  }
  auto write_component = [&](const std::string& section, Role role, const std::string& activity) {
    const ComponentChoice choice = component(config, role, activity);
    const PluginInfo& info = registry.info(choice.plugin);
    out << "\n[" << section << "]\n# " << info.summary << " (version " << info.version << ")\nplugin = "
        << choice.plugin << "\n";
    write_parameters(out, info.parameters, choice.parameters);
  };
  for (Role role : all_roles()) {
    if (!config.get(section_name(role), "plugin")) continue;  // not used by this config's method
    write_component(section_name(role), role, "");
    // Per-activity sections: those present, in file order (restricted to `activities` when given).
    for (const auto& section : config.sections()) {
      const std::string prefix = std::string(section_name(role)) + ".";
      if (section.rfind(prefix, 0) != 0) continue;
      const std::string activity = section.substr(prefix.size());
      if (!activities.empty() && std::find(activities.begin(), activities.end(), activity) == activities.end()) {
        continue;
      }
      write_component(section, role, activity);
    }
  }
  return out.str();
}

}  // namespace manitrack::engine
