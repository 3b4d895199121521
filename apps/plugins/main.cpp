// manitrack-plugins: lists every plugin the registry finds (or details of one), the
// broken and shadowed libraries, and the directories searched. All logic is in
// manitrack::engine::PluginRegistry; this file parses options and prints.
#include <iostream>
#include <string>
#include <vector>

#include "manitrack/app/command_line.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/registry.hpp"

namespace po = boost::program_options;

int main(int argc, char** argv) {
  std::vector<std::string> plugin_paths;
  std::string name;
  std::string config_file;
  po::options_description options(
      "Usage: manitrack-plugins [--plugin-path DIR]... [--config FILE] [--name PLUGIN]\n\n"
      "Lists the plugins found, in search order: MANITRACK_PLUGIN_PATH, --plugin-path, the config's\n"
      "[plugins] path, the build tree, the installation (beside this program's bin/), and the\n"
      "directories refused as untrusted (docs/plugins.md).\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("plugin-path,p", po::value(&plugin_paths)->composing(), manitrack::engine::kPluginPathHelp)
      ("config,c", po::value(&config_file), "also search the directories of this config's [plugins] path")
      ("name,n", po::value(&name), "print the details of one plugin (exit status 1 if it is missing or broken)");
  return manitrack::app::run_app("manitrack-plugins", options, argc, argv, [&](const po::variables_map&) {
    const manitrack::engine::Config config =
        config_file.empty() ? manitrack::engine::Config() : manitrack::engine::Config::from_file(config_file);
    const manitrack::engine::PluginRegistry registry(manitrack::engine::registry_options(config, plugin_paths, &std::cerr));
    if (!name.empty()) {
      std::cout << registry.describe(name);
    } else {
      std::cout << registry.report();
    }
    return 0;  // run_app checks that the listing arrived (a failed write is an error)
  });
}
