// share/configs/*.ini must validate against the engine's sections (engine/schema) and the real
// plugins of this build tree. Until a plugin a config names is built, that config is skipped
// with a WARN (to be made strict).
#include <algorithm>
#include <filesystem>

#include <catch2/catch.hpp>

#include "manitrack/engine/config.hpp"
#include "manitrack/engine/schema.hpp"

using namespace manitrack::engine;

TEST_CASE("share/configs validate against the built plugins") {
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;  // the build tree only: what this build made
  const PluginRegistry registry(o);
  std::vector<std::string> files;
  for (const auto& entry : std::filesystem::directory_iterator(MANITRACK_CONFIG_DIR)) {
    if (entry.path().extension() == ".ini") files.push_back(entry.path().string());
  }
  std::sort(files.begin(), files.end());
  REQUIRE(files.size() >= 3);
  int checked = 0;
  for (const auto& file : files) {
    INFO(file);
    const Config config = Config::from_file(file);
    std::string missing;
    for (const auto& section : config.sections()) {
      const auto plugin = config.get(section, "plugin");
      if (plugin && !registry.has(plugin->value)) missing += " " + plugin->value;
    }
    if (!missing.empty()) {
      WARN(file << ": skipped, plugins not built in this tree:" << missing);
      continue;
    }
    const auto sections = engine_sections();
    CHECK_NOTHROW(validate(config, registry, sections, {}, compound_roles()));  // shipped configs are full trackers
    CHECK_NOTHROW(EngineOptions::from(config));  // and their engine sections' keys go together
    // The resolved form of a shipped config must itself be valid and stable.
    const std::string resolved = resolved_ini(config, registry, sections);
    const Config again = Config::from_string(resolved, file + " (resolved)");
    const std::string twice = resolved_ini(again, registry, sections);  // first line names the file
    CHECK(twice.substr(twice.find('\n')) == resolved.substr(resolved.find('\n')));
    ++checked;
  }
  if (checked == 0) WARN("no config in share/configs could be checked yet");
}
