// Plugin registry: finds plugin libraries, checks them, and creates plugin objects.
//
// Discovery order (the first library found for a plugin name wins; a library with the same
// name found later is recorded as shadowed, never silently dropped):
//   1. each directory of MANITRACK_PLUGIN_PATH, left to right      (Options::use_environment)
//   2. Options::directories, in order (config key [plugins] path,
//      manitrack-plugins --plugin-path)                            (always)
//   3. the build tree's plugin directory, <build>/plugins,
//      baked in at compile time                                    (Options::use_build_tree)
//   4. the install prefix, <prefix>/lib/manitrack/plugins          (Options::use_install_prefix)
// Why this order: explicit beats implicit. A directory someone named for this run (shell
// environment, config file, command line) expresses intent, so a user can replace a
// built-in plugin with their own build (a patched nadaraya_watson, say) without touching
// the tree; the build tree comes before the install prefix so that a developer running
// from build/ gets the plugins they just compiled, not stale installed ones. The
// environment precedes the config file like LD_LIBRARY_PATH precedes RUNPATH: it is the
// per-session override of a file that is shared. Shadowing is listed by manitrack-plugins
// and shadowed(), so a stale override is visible.
//
// In each directory the files named lib*.so are candidates, in lexicographic order. Each is
// loaded by absolute path with Boost.DLL (rtld_local | rtld_now, so an unresolved symbol
// fails at load time with the dynamic linker's message, and plugins cannot see each other's
// symbols). The plain C symbol `manitrack_plugin_abi_version` is resolved and called FIRST;
// on a mismatch the library is refused before anything else in it is resolved. Only then is
// `manitrack_plugin_descriptor` resolved and its metadata (name, kind, version, parameter
// specs) copied into a PluginInfo. A library that fails any step is recorded as broken with
// the reason; the registry stays usable, and asking for a broken plugin by name throws that
// reason.
//
// Lifetime: every object made by create() holds a shared reference to its library, so the
// library cannot be unloaded while the object lives, even after the registry is destroyed.
// Beyond that, libraries that were accepted are deliberately never unloaded (a
// process-wide cache keeps them until exit): unloading code is unsafe for many libraries
// (thread_local destructors, threads started by a plugin's dependencies such as OpenMP,
// exception objects or function pointers that escaped, atexit handlers), while the gain —
// a few hundred kB of address space — is worthless for a tracker that loads each plugin
// once. The cache also means that building several registries loads each file once.
// Libraries that were refused (ABI mismatch, missing symbol, bad metadata) are closed at
// once: nothing from them escaped.
//
// Thread safety: the constructor does all discovery. After construction every method is
// const and may be called from several threads at once; create() calls the plugin's
// factory, which plugin authors must keep free of unsynchronised global state.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace boost::dll {
class shared_library;
}

namespace manitrack::engine {

namespace detail {
struct LoadedPlugin;  // a library handle and its descriptor; defined in registry.cpp
}

// Metadata of one usable plugin, copied out of its library.
struct PluginInfo {
  std::string name;     // unique snake_case name used in config files
  std::string version;  // the plugin's own version ("1.0.0")
  std::string summary;  // one line
  std::string file;     // absolute path of the library
  std::string directory;  // the search directory it was found in
  PluginKind kind = PluginKind::Embedder;
  std::vector<ParameterSpec> parameters;
};

// A library found during discovery that cannot be used.
struct BrokenLibrary {
  std::string file;    // absolute path
  std::string name;    // plugin name if the descriptor could be read, else the file stem
  std::string reason;  // one sentence: what was wrong (dlerror text, ABI found vs expected, ...)
};

// A usable library whose plugin name was already taken by an earlier directory.
struct ShadowedPlugin {
  std::string name;
  std::string file;         // the library that is NOT used
  std::string version;
  std::string shadowed_by;  // the library that is used
};

// One search directory, in search order, and where it came from.
struct SearchDirectory {
  std::string path;
  std::string origin;  // "MANITRACK_PLUGIN_PATH", "option", "build tree", "install prefix"
  bool exists = false;
  int libraries = 0;   // lib*.so files seen there
};

class PluginRegistry {
 public:
  struct Options {
    // Extra directories searched after MANITRACK_PLUGIN_PATH and before the build tree,
    // e.g. the config key [plugins] path or manitrack-plugins --plugin-path. Default none.
    std::vector<std::string> directories;
    // Search MANITRACK_PLUGIN_PATH (colon-separated, empty entries ignored). Default true;
    // tests turn it off to be independent of the caller's shell.
    bool use_environment = true;
    // Search <build>/plugins of the tree this library was compiled in. Default true; turn
    // off for an installed application that must not pick up a developer's build.
    bool use_build_tree = true;
    // Search <install prefix>/lib/manitrack/plugins. Default true.
    bool use_install_prefix = true;
  };

  // Runs discovery. Never throws for a bad library (it is recorded as broken); throws
  // manitrack::Error only if a directory exists but cannot be listed.
  explicit PluginRegistry(Options options);
  PluginRegistry();

  // Usable plugins, sorted by name.
  const std::vector<PluginInfo>& plugins() const { return plugins_; }
  const std::vector<BrokenLibrary>& broken() const { return broken_; }
  const std::vector<ShadowedPlugin>& shadowed() const { return shadowed_; }
  const std::vector<SearchDirectory>& search_directories() const { return directories_; }
  // Just the paths of search_directories(), in order.
  std::vector<std::string> searched_directories() const;

  bool has(const std::string& name) const;
  // Throws manitrack::Error: for a broken library of that name, its reason; for an unknown
  // name, the nearest names, every directory searched and what was found there.
  const PluginInfo& info(const std::string& name) const;

  // Creates plugin `name` as a T (Embedder, Regressor, Prior or Dynamics). `params` are
  // validated and completed with defaults by manitrack::resolve_parameters; `context`
  // (e.g. "[embedder] in paper.ini") is quoted by every message. Throws manitrack::Error on
  // an unknown/broken plugin, a wrong kind, an unknown parameter or bad value, or a factory
  // that throws (the message names the plugin and quotes the factory's message). The object
  // keeps its library loaded, so it may outlive the registry.
  template <class T>
  std::shared_ptr<T> create(const std::string& name, const std::map<std::string, std::string>& params,
                            const std::string& context = {}) const;

  // The untyped core of create(): `expected` is the kind the caller needs.
  std::shared_ptr<Plugin> create_plugin(const std::string& name, PluginKind expected,
                                        const std::map<std::string, std::string>& params,
                                        const std::string& context = {}) const;

  // Human-readable listing (what manitrack-plugins prints): every plugin with kind,
  // version, file and parameters, broken and shadowed libraries, the directories searched.
  std::string report() const;
  // Details of one plugin (throws like info()).
  std::string describe(const std::string& name) const;

  // Compile-time locations (for messages and docs).
  static std::string build_tree_directory();
  static std::string install_prefix_directory();

 private:
  void scan_directory(SearchDirectory& dir);
  void load_candidate(const std::string& file, const std::string& directory);
  [[noreturn]] void throw_not_found(const std::string& name) const;

  std::vector<PluginInfo> plugins_;
  std::vector<BrokenLibrary> broken_;
  std::vector<ShadowedPlugin> shadowed_;
  std::vector<SearchDirectory> directories_;
  // name -> library and descriptor of the winning plugin.
  std::map<std::string, std::shared_ptr<const detail::LoadedPlugin>> loaded_;
};

// Maps an SDK interface type to its kind (used by create<T>).
template <class T>
struct plugin_kind_of;
template <>
struct plugin_kind_of<Embedder> { static constexpr PluginKind value = PluginKind::Embedder; };
template <>
struct plugin_kind_of<Regressor> { static constexpr PluginKind value = PluginKind::Regressor; };
template <>
struct plugin_kind_of<Prior> { static constexpr PluginKind value = PluginKind::Prior; };
template <>
struct plugin_kind_of<Dynamics> { static constexpr PluginKind value = PluginKind::Dynamics; };

template <class T>
std::shared_ptr<T> PluginRegistry::create(const std::string& name,
                                          const std::map<std::string, std::string>& params,
                                          const std::string& context) const {
  std::shared_ptr<Plugin> object = create_plugin(name, plugin_kind_of<T>::value, params, context);
  // create_plugin checked object->kind(); dynamic_cast also catches a class that derives
  // from Plugin directly and lies in kind(). The typeinfo lives in libmanitrack_sdk only,
  // so the cast works across libraries. The aliasing constructor shares the control
  // block, which holds the library alive.
  T* typed = dynamic_cast<T*>(object.get());
  if (typed == nullptr) {
    throw Error("plugin '" + name + "' reports kind " + to_string(object->kind()) +
                " but its object does not derive from the " + to_string(plugin_kind_of<T>::value) + " interface" +
                " (a bug in the plugin)");
  }
  return std::shared_ptr<T>(object, typed);
}

// Up to `max_count` entries of `candidates` nearest to `name` by edit distance, nearest
// first, leaving out those farther than max(2, name.size()/2) edits (a suggestion that far
// off misleads more than it helps). Shared by the registry and the config validator.
std::vector<std::string> nearest_names(const std::string& name, const std::vector<std::string>& candidates,
                                       std::size_t max_count = 3);

}  // namespace manitrack::engine
