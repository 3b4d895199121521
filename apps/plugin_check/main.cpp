// manitrack-plugin-check: the plugin kit's conformance checker (docs/plugins.md "Checking a
// plugin"). Loads each plugin library given by path the way the engine does — by absolute path,
// through PluginRegistry, so the trust rules apply and the C-level ABI symbol is checked before
// anything else in the library is called — and runs the SDK's conformance checks
// (manitrack/sdk/testing/conformance.hpp) on the plugin it provides. All checking logic is in
// that header; this file parses options, loads and prints.
#include <signal.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <boost/program_options.hpp>

#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/testing/conformance.hpp"

namespace po = boost::program_options;
namespace fs = std::filesystem;
using manitrack::Error;
using manitrack::engine::PluginRegistry;

namespace {

// What is running, for the crash message: a crash is a failed check too, and the only one the
// checker cannot catch, so it at least says where.
char g_plugin[256] = "";
char g_check[64] = "loading";

void copy_into(char* dst, std::size_t size, const std::string& s) {
  const std::size_t n = std::min(size - 1, s.size());
  std::memcpy(dst, s.data(), n);
  dst[n] = '\0';
}

extern "C" void on_fatal_signal(int sig) {
  // Only async-signal-safe calls: write(2), then the default action (core dump, exit status).
  const char* parts[] = {"manitrack-plugin-check: FAIL: ", g_plugin, " crashed (", strsignal(sig), ") in check '",
                         g_check, "'; a plugin must throw manitrack::Error for bad input, never crash\n"};
  for (const char* p : parts) {
    if (p && ::write(STDERR_FILENO, p, std::strlen(p)) < 0) break;
  }
  ::signal(sig, SIG_DFL);
  ::raise(sig);
}

void install_crash_report() {
  for (int sig : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) ::signal(sig, on_fatal_signal);
}

std::map<std::string, std::string> parse_sets(const std::vector<std::string>& sets) {
  std::map<std::string, std::string> out;
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos || eq == 0) throw po::error("--set '" + s + "': expected key=value");
    out[s.substr(0, eq)] = s.substr(eq + 1);
  }
  return out;
}

// The registry searches directories; a library given by path is found by searching its own
// directory alone (nothing from the environment, the build tree or the installation) and
// picking the plugin whose file is that library.
const manitrack::engine::PluginInfo& find_by_path(const PluginRegistry& registry, const std::string& file) {
  for (const auto& p : registry.plugins()) {
    if (p.file == file) return p;
  }
  for (const auto& b : registry.broken()) {
    if (b.file == file) throw Error(file + ": the registry refuses this library: " + b.reason);
  }
  for (const auto& s : registry.shadowed()) {
    if (s.file == file) {
      throw Error(file + ": plugin '" + s.name + "' is also provided by " + s.shadowed_by +
                  ", which comes first in the same folder; the engine would load that one. Check a folder that holds "
                  "one library per plugin name");
    }
  }
  throw Error(file + ": not loaded by the registry (searched " +
              (registry.searched_directories().empty() ? std::string("nothing") : registry.searched_directories().front()) +
              ")");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> libraries, sets, plugin_paths;
  std::string name;
  manitrack::testing::ConformanceOptions options;
  long long rows = options.rows, pose_dim = options.pose_dim, latent_dim = options.latent_dim;
  bool quiet = false;
  po::options_description visible(
      "Usage: manitrack-plugin-check [options] LIBRARY.so...\n"
      "       manitrack-plugin-check [options] --name PLUGIN [--plugin-path DIR]...\n\n"
      "Loads each plugin library as the engine does (absolute path, trust rules, ABI symbol first)\n"
      "and checks the plugin it provides: construction with the defaults, fit on synthetic data of\n"
      "its kind, save/load round trip (bit-exact), determinism for a seed, manitrack::Error on NaN\n"
      "and on wrong shapes, const calls from several threads equal to the serial results, and for\n"
      "regressors the grouped capability. Exit status: 0 when every check passed, 1 when one failed\n"
      "or a library could not be loaded, 2 for bad options. docs/plugins.md \"Checking a plugin\".\n\nOptions");
  visible.add_options()
      ("help,h", "print this help")
      ("name,n", po::value(&name), "check the plugin of this name, found as the apps find plugins")
      ("plugin-path,p", po::value(&plugin_paths)->composing(), "with --name: extra plugin directory (repeatable)")
      ("set", po::value(&sets)->composing(), "use this parameter value instead of the default: key=value (repeatable)")
      ("rows", po::value(&rows)->default_value(rows), "N: rows of the synthetic training data")
      ("pose-dim", po::value(&pose_dim)->default_value(pose_dim), "D: pose dimension (embedder input, regressor output)")
      ("latent-dim", po::value(&latent_dim)->default_value(latent_dim), "d_x: regressor input, prior and dynamics dimension")
      ("threads", po::value(&options.threads)->default_value(options.threads), "threads of the thread-safety check")
      ("seed", po::value(&options.seed)->default_value(options.seed), "seed of the data and of the Rng given to the plugin")
      ("quiet,q", po::bool_switch(&quiet), "print only failures and the summary line");
  po::options_description hidden;
  hidden.add_options()("library", po::value(&libraries)->composing());
  po::options_description all;
  all.add(visible).add(hidden);
  po::positional_options_description positional;
  positional.add("library", -1);
  install_crash_report();
  try {
    po::variables_map vm;
    po::store(po::command_line_parser(argc, argv).options(all).positional(positional).run(), vm);
    po::notify(vm);
    if (vm.count("help")) {
      std::cout << visible << "\n";
      return std::cout.flush() ? 0 : 1;
    }
    if (libraries.empty() == name.empty()) throw po::error("give either library paths or --name PLUGIN");
    if (!plugin_paths.empty() && name.empty()) throw po::error("--plugin-path goes with --name");
    if (rows < 2 || pose_dim < 1 || latent_dim < 1) throw po::error("--rows must be >= 2, --pose-dim and --latent-dim >= 1");
    options.rows = rows;
    options.pose_dim = pose_dim;
    options.latent_dim = latent_dim;
    options.parameters = parse_sets(sets);
    options.on_check = [](const char* check) { copy_into(g_check, sizeof g_check, check); };

    // Each target: a registry that has loaded it, and its name there.
    struct Target {
      std::shared_ptr<PluginRegistry> registry;
      std::string name;
    };
    std::vector<Target> targets;
    if (!name.empty()) {
      PluginRegistry::Options ro;
      for (const auto& d : plugin_paths) ro.directories.push_back(fs::absolute(d).lexically_normal().string());
      ro.warnings = &std::cerr;
      ro.remedy = "--plugin-path, MANITRACK_PLUGIN_PATH, or give the library's path";
      auto registry = std::make_shared<PluginRegistry>(ro);
      registry->info(name);  // throws with the search report when missing or broken
      targets.push_back({registry, name});
    }
    for (const auto& lib : libraries) {
      std::error_code ec;
      const fs::path path = fs::absolute(lib);  // relative to where the user typed it
      if (!fs::is_regular_file(path, ec)) throw Error(lib + ": no such library file");
      const std::string file = fs::canonical(path).string();
      const std::string filename = fs::path(file).filename().string();
      if (filename.rfind("lib", 0) != 0 || filename.size() < 7 || filename.compare(filename.size() - 3, 3, ".so") != 0) {
        throw Error(lib + ": the registry loads only files named lib<name>.so (manitrack_add_plugin names them so)");
      }
      PluginRegistry::Options ro;
      ro.use_environment = false;
      ro.use_build_tree = false;
      ro.use_install_prefix = false;
      ro.directories = {fs::path(file).parent_path().string()};
      ro.warnings = &std::cerr;
      auto registry = std::make_shared<PluginRegistry>(ro);
      targets.push_back({registry, find_by_path(*registry, file).name});
    }

    int failed = 0;
    for (const auto& t : targets) {
      const auto& info = t.registry->info(t.name);
      copy_into(g_plugin, sizeof g_plugin, "plugin '" + info.name + "' (" + info.file + ")");
      std::cout << "checking " << info.name << " (" << manitrack::to_string(info.kind) << ", version " << info.version
                << ") from " << info.file << "\n"
                << std::flush;
      const auto registry = t.registry;
      const manitrack::PluginKind kind = info.kind;
      const std::string plugin = info.name;
      manitrack::testing::PluginFactory make = [registry, plugin, kind](const std::map<std::string, std::string>& p) {
        return registry->create_plugin(plugin, kind, p, "manitrack-plugin-check");
      };
      const auto report = manitrack::testing::check_plugin(info.name, info.kind, make, options);
      if (quiet) {
        for (const auto& c : report.checks) {
          if (c.status == manitrack::testing::CheckStatus::Failed) std::cout << "  FAIL  " << c.name << "  " << c.detail << "\n";
        }
        const std::string text = report.text();
        std::cout << text.substr(text.rfind('\n', text.size() - 2) + 1);
      } else {
        std::cout << report.text();
      }
      std::cout << std::flush;
      failed += !report.passed();
    }
    copy_into(g_check, sizeof g_check, "reporting");
    if (!std::cout.flush()) {
      std::cerr << "manitrack-plugin-check: cannot write the report to stdout\n";
      return 1;
    }
    return failed ? 1 : 0;
  } catch (const po::error& e) {
    std::cerr << "manitrack-plugin-check: " << e.what() << "\n" << visible << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "manitrack-plugin-check: " << e.what() << "\n";
    return 1;
  }
}
