// INI configuration: which plugin plays which role (for all activities or per activity),
// the plugins' parameters, and the engine's own sections. The schema is in docs/config.md.
//
//   [tracker]                 # engine section, declared by the engine as a SectionSpec
//   particles = 400
//   [embedder]                # role section: `plugin` chooses, every other key is a
//   plugin = laplacian_eigenmaps   # parameter of that plugin
//   k = 10
//   [embedder.walk]           # override for activity "walk"
//   k = 20
//   [nadaraya_watson]         # plugin section: defaults for that plugin in every role
//   bandwidth = 0.3
//   [plugins]
//   path = ../my-plugins      # extra plugin directories, relative to this file
//
// Precedence of a plugin parameter for role R, activity A, chosen plugin P (later wins):
//   P's declared default < [P] < [R] (only if [R] chooses P) < [R.A].
// So when [R.A] names another plugin than [R], the parameters of [R] are NOT inherited
// (they belong to a different plugin); [P] still applies.
//
// Parsing uses Boost.Program_options (parse_config_file with allow_unregistered); lines
// are located by a small scan of the same text, so every message names file:line.
// Section names may contain dots ([embedder.walk]); keys may not: "a.b.c" splits at the
// LAST dot into section "a.b" and key "c", in files and in --set alike.
#pragma once

#include <iosfwd>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack::engine {

// One value and where it was written. `line` is 0 for a command-line override, whose
// `file` is then "--set <assignment>".
struct ConfigEntry {
  std::string value;
  std::string file;
  int line = 0;
};

// "paper.ini:12" or "--set tracker.particles=5": the prefix of every message.
std::string location(const ConfigEntry& entry);

class Config {
 public:
  Config() = default;
  // Throws manitrack::Error naming the file (and line) when it cannot be read, a line is
  // not `key = value`, `[section]`, a comment or blank, a key is outside any section, or a
  // key appears twice in one section.
  static Config from_file(const std::string& path);
  // Same as from_file for text in memory; `name` stands in for the file name in messages.
  static Config from_string(const std::string& text, const std::string& name);

  // Applies "section.key=value" (the --set option); the section may contain dots, the key
  // is after the LAST dot. Replaces an existing value; an empty value ("section.key=")
  // removes the key. Choosing another plugin for a role section ("embedder.plugin=pca" when
  // the file chose laplacian_eigenmaps) also removes that section's other keys set so far
  // (file or earlier --set): they were parameters of the previous plugin; keys set after
  // the switch stay. Each removal is recorded in
  // notices(). Throws on a malformed assignment.
  void set_override(const std::string& assignment);
  // One sentence per key an override removed, in order ("--set embedder.plugin=pca: ...").
  const std::vector<std::string>& notices() const { return notices_; }

  std::optional<ConfigEntry> get(const std::string& section, const std::string& key) const;
  bool has_section(const std::string& section) const { return sections_.count(section) != 0; }
  // Section names in the order they first appeared.
  std::vector<std::string> sections() const { return order_; }
  // Every key of a section (empty map for an absent section).
  std::map<std::string, ConfigEntry> section(const std::string& name) const;
  // Where the section header was first seen ("paper.ini:7"), for messages.
  std::string section_location(const std::string& name) const;
  // The file it was read from ("" for a config built only from --set).
  const std::string& source() const { return source_; }

 private:
  void add(const std::string& section, const std::string& key, ConfigEntry entry, bool replace);
  std::map<std::string, std::map<std::string, ConfigEntry>> sections_;
  std::map<std::string, std::string> section_locations_;
  std::vector<std::string> order_;
  std::string source_;
  std::vector<std::string> notices_;
};

// Reads `path` (if not empty) and applies every --set assignment in order: what an app
// does with its --config and --set options. Each notice of set_override is written to
// `notices` as a "note: ..." line.
Config load_config(const std::string& path, const std::vector<std::string>& overrides,
                   std::ostream* notices = nullptr);

// The component roles of a tracker. Role -> plugin kind: embedder -> Embedder,
// pose_regressor, sensor_regressor and pose_readout -> Regressor, prior -> Prior,
// dynamics -> Dynamics. pose_readout is optional (see compound_roles()).
enum class Role { Embedder, PoseRegressor, SensorRegressor, Prior, Dynamics, PoseReadout };
// Every role, optional ones included (what validate() and resolved_ini() know about).
const std::vector<Role>& all_roles();
// The five roles every compound tracker needs (all_roles() without pose_readout): pass them as
// validate()'s `required_roles`.
const std::vector<Role>& compound_roles();
// Section name of the role: "embedder", "pose_regressor", "sensor_regressor", "prior",
// "dynamics", "pose_readout".
const char* section_name(Role role);
PluginKind kind_of(Role role);

// What to build for one role and activity: the plugin and its given parameters (defaults
// of the plugin are NOT filled in here; PluginRegistry::create does that).
struct ComponentChoice {
  std::string plugin;
  std::map<std::string, std::string> parameters;
  std::string context;  // "[embedder.walk] in paper.ini", quoted by the plugin's messages
};

// Applies the precedence above. `activity` may be empty (the role section alone). Throws
// manitrack::Error if no section chooses a plugin for the role.
ComponentChoice component(const Config& config, Role role, const std::string& activity);
// Whether [role] or [role.activity] chooses a plugin (for optional roles such as pose_readout).
bool chooses(const Config& config, Role role, const std::string& activity);

// An engine section ([data], [tracker], [train], ...) declared by the code that reads it.
struct SectionSpec {
  std::string name;
  std::vector<ParameterSpec> parameters;
  std::string doc;  // one line, printed as a comment above the section by resolved_ini
};

// Checks every key of every section and throws one manitrack::Error listing every problem,
// one per line, each starting with file:line: unknown section (nearest valid name), unknown
// key (nearest valid key), bad value (the expected type), a role without a plugin, an
// unknown or broken plugin, a plugin of the wrong kind for its role, a per-activity
// section for an activity not in `activities` (checked only when the list is not empty),
// a role of `required_roles` that chooses no plugin. A role section that is present must
// choose a plugin either way. Pass compound_roles() as `required_roles` for a method built
// from the five components (the compound tracker); methods that use none or some of them
// (baselines) pass those they use, so their configs need no unused sections.
void validate(const Config& config, const PluginRegistry& registry, const std::vector<SectionSpec>& engine_sections,
              const std::vector<std::string>& activities = {}, const std::vector<Role>& required_roles = {});

// The fully resolved config as INI text: [plugins] path = the config's plugin directories
// and the directory of every chosen plugin that was found outside the build tree and the
// installation (so a model remembers where its plugins came from), every engine section
// with every key (defaults filled in), every role with its plugin and all of its parameters, and a complete
// [role.activity] section for each per-activity override present (or for each of
// `activities` that has one). Roles the config does not choose are left out. [P] plugin
// sections are folded into the roles. Reading the text back and resolving again gives the
// same text. Validates first (without required roles).
std::string resolved_ini(const Config& config, const PluginRegistry& registry,
                         const std::vector<SectionSpec>& engine_sections,
                         const std::vector<std::string>& activities = {});

// Values of an engine section with defaults filled in; throws on unknown keys / bad values
// with file:line.
ParameterValues section_values(const Config& config, const SectionSpec& spec);

// Directories named by [plugins] path (colon-separated); relative ones are taken relative
// to the directory of the file that wrote them (the working directory for --set).
std::vector<std::string> plugin_directories(const Config& config);

// Registry options of an app that loads plugins: Options::directories = its --plugin-path
// directories (relative ones are taken from the working directory now, and so become
// absolute, as the registry requires), then plugin_directories(config). Refused directories
// and libraries (docs/plugins.md "Trust model") are reported on `warnings`.
PluginRegistry::Options registry_options(const Config& config, const std::vector<std::string>& plugin_paths = {},
                                         std::ostream* warnings = nullptr);

// The plugin directories a trained model remembers (the [plugins] path of its resolved
// config, see resolved_ini): the fallback directories manitrack-track searches after its
// own. `config_text` is ModelFile::config_text; entries that are not absolute are dropped
// (the registry would refuse them anyway).
std::vector<std::string> remembered_plugin_directories(const std::string& config_text);

// Registry options of an app that loads a trained model (manitrack-track): its --plugin-path
// directories (as in registry_options), then, after the build tree and the installation,
// the model's remembered directories as a fallback. Messages suggest --plugin-path and
// MANITRACK_PLUGIN_PATH only (such an app reads no config file).
PluginRegistry::Options model_registry_options(const std::string& model_config_text,
                                               const std::vector<std::string>& plugin_paths,
                                               std::ostream* warnings = nullptr);

// The help text of the --plugin-path option, the same in every app.
extern const char* const kPluginPathHelp;

}  // namespace manitrack::engine
