// Plugin registry: finds plugin libraries, checks them, and creates plugin objects.
//
// Discovery order (the first library found for a plugin name wins; a library with the same
// name found later is recorded as shadowed, never silently dropped):
//   1. each directory of MANITRACK_PLUGIN_PATH, left to right      (Options::use_environment)
//   2. Options::directories, in order (an app's --plugin-path,
//      then the config key [plugins] path)                         (always)
//   3. the build tree's plugins, <build>/lib/manitrack/plugins, when the
//      running executable sits in a manitrack build tree           (Options::use_build_tree)
//   4. the installation: <exe>/../lib/manitrack/plugins, resolved
//      from the running executable's location                      (Options::use_install_prefix)
//   5. Options::fallback_directories (track: the directories the
//      model's plugins came from when it was trained)              (always)
// Why this order: explicit beats implicit. A directory someone named for this run (shell
// environment, command line, config file) expresses intent, so a user can replace a
// built-in plugin with their own build (a patched nadaraya_watson, say) without touching
// the tree; the build tree comes before the installation so that a developer running
// from build/ gets the plugins they just compiled, not stale installed ones. The
// environment precedes the config file like LD_LIBRARY_PATH precedes RUNPATH: it is the
// per-session override of a file that is shared. A model's remembered directories come
// last: they only fill in what nothing else provides. Shadowing is listed by
// manitrack-plugins and shadowed(), so a stale override is visible.
//
// Locations 3 and 4 are computed at run time from /proc/self/exe, never baked in: an
// installed application finds the plugins of the prefix it was installed to, wherever that
// is, and carries no path of the tree it was built in. "A manitrack build tree" is the
// parent (or grandparent) of the executable's directory when it holds the CMakeCache.txt of
// project manitrack (build/bin/manitrack-train, build/tests/test_x, build/bench/tracking/x);
// its plugins are in <build>/lib/manitrack/plugins (the build tree mirrors an installation).
//
// Trust (docs/plugins.md "Trust model"): loading a library runs its code, so a directory is
// searched only if it is absolute and it and every folder above it are owned by root or the
// caller and writable by nobody else (an ancestor with the sticky bit, such as /tmp, may be
// world-writable); a library file must pass the same test. A directory that fails is
// recorded with the reason (SearchDirectory::refused) and not listed; a library that fails
// is recorded as broken without being opened. Directories named in
// MANITRACK_TRUSTED_PLUGIN_DIRS or Options::trusted_directories (and everything below them)
// skip the ownership and permission test, for a deliberately shared group folder. Relative
// directories are refused always: their meaning changes with the working directory.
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

#include <iosfwd>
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
  std::string origin;  // "MANITRACK_PLUGIN_PATH", "option", "build tree", "install prefix", "model"
  bool exists = false;
  int libraries = 0;   // lib*.so files seen there
  std::string refused;  // why it was not searched (relative, unsafe owner or mode); empty if searched
};

class PluginRegistry {
 public:
  struct Options {
    // Extra directories searched after MANITRACK_PLUGIN_PATH and before the build tree,
    // e.g. an app's --plugin-path and the config key [plugins] path. Must be absolute
    // (registry_options() in config.hpp makes command-line ones so). Default none.
    std::vector<std::string> directories;
    // Searched after everything else: the directories a model's plugins were found in
    // when it was trained (manitrack-track). Default none.
    std::vector<std::string> fallback_directories;
    // Directories exempt from the ownership/permission test, with everything below them;
    // added to those of MANITRACK_TRUSTED_PLUGIN_DIRS (colon-separated, absolute). Default none.
    std::vector<std::string> trusted_directories;
    // Search MANITRACK_PLUGIN_PATH (colon-separated, empty entries ignored). Default true;
    // tests turn it off to be independent of the caller's shell.
    bool use_environment = true;
    // Search <build>/plugins when the running executable is in a manitrack build tree
    // (see above). Default true.
    bool use_build_tree = true;
    // Search the installation's plugin directory, <exe dir>/../lib/manitrack/plugins.
    // Default true.
    bool use_install_prefix = true;
    // Where each refused directory or library is reported, one "warning: ..." line each, as
    // discovery meets it (apps pass std::cerr). Default: nowhere (still listed by report()).
    std::ostream* warnings = nullptr;
    // How the user of this program can add a plugin directory, quoted by "not found"
    // messages: only what the program offers (manitrack-track reads no config file).
    std::string remedy = "--plugin-path, MANITRACK_PLUGIN_PATH or the config key [plugins] path";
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
  // Options::remedy: how to add a directory (for messages of code that loads plugins).
  const std::string& remedy() const { return remedy_; }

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

  // The run-time locations (for messages, docs and tests): the directory of the running
  // executable ("" if /proc/self/exe cannot be read); <build>/plugins if that executable is
  // in a manitrack build tree, else ""; <exe dir>/../lib/manitrack/plugins (the relative part
  // is fixed at configure time: CMAKE_INSTALL_BINDIR to the plugin install directory).
  static std::string application_directory();
  static std::string build_tree_directory();
  static std::string install_prefix_directory();

 private:
  void scan_directory(SearchDirectory& dir, const std::vector<std::string>& trusted, std::ostream* warnings);
  void load_candidate(const std::string& file, const std::string& directory);
  [[noreturn]] void throw_not_found(const std::string& name) const;

  std::vector<PluginInfo> plugins_;
  std::vector<BrokenLibrary> broken_;
  std::vector<ShadowedPlugin> shadowed_;
  std::vector<SearchDirectory> directories_;
  std::string remedy_;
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

// Why the absolute path `path` may not be trusted to hold code, or "" when it may: it and
// every folder above it must be owned by root or the effective user and not be writable by
// group or others (a folder above it may be, if it has the sticky bit: /tmp). The sentence
// names the offending path, its owner and its mode. Symbolic links are resolved first.
std::string untrusted_reason(const std::string& path);

}  // namespace manitrack::engine
