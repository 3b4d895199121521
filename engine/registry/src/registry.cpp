#include "manitrack/engine/registry.hpp"

#include <dlfcn.h>
#include <pwd.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <ostream>
#include <set>
#include <sstream>

#include <boost/dll/shared_library.hpp>

#include "manitrack/sdk/register.hpp"
#include "manitrack/sdk/version.hpp"

// The installed plugin directory relative to the installed applications' directory
// ("../lib/manitrack/plugins"): a relative path, so no build or configure-time prefix is
// baked into the binaries.
#if !defined(MANITRACK_PLUGIN_DIR_FROM_BINDIR) || !defined(MANITRACK_PLUGIN_INSTALL_SUBDIR)
#  error "MANITRACK_PLUGIN_DIR_FROM_BINDIR and MANITRACK_PLUGIN_INSTALL_SUBDIR must be defined by the build (engine/registry/CMakeLists.txt)"
#endif

namespace manitrack::engine {

namespace fs = std::filesystem;

// An accepted library: the handle keeps it mapped, the descriptor lives inside it.
namespace detail {
struct LoadedPlugin {
  std::shared_ptr<boost::dll::shared_library> library;
  const PluginDescriptor* descriptor = nullptr;
  PluginInfo info;  // directory is that of the first registry that loaded it
};
}  // namespace detail

namespace {

constexpr const char* kAbiSymbol = "manitrack_plugin_abi_version";
constexpr const char* kDescriptorSymbol = "manitrack_plugin_descriptor";

// Accepted libraries by canonical path, never erased: see "Lifetime" in registry.hpp.
std::mutex& cache_mutex() {
  static std::mutex m;
  return m;
}
std::map<std::string, std::shared_ptr<detail::LoadedPlugin>>& library_cache();


bool is_snake_case(const std::string& s) {
  if (s.empty() || !(s[0] >= 'a' && s[0] <= 'z')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; });
}

std::string article(PluginKind kind) { return kind == PluginKind::Embedder ? "an" : "a"; }

std::string file_stem_name(const std::string& file) {
  std::string stem = fs::path(file).filename().string();
  if (stem.rfind("lib", 0) == 0) stem = stem.substr(3);
  if (stem.size() > 3 && stem.compare(stem.size() - 3, 3, ".so") == 0) stem.resize(stem.size() - 3);
  return stem;
}

// Result of examining one file: either `loaded` or `reason` (and maybe a name) is set.
struct Examined {
  std::shared_ptr<detail::LoadedPlugin> loaded;
  std::string name;
  std::string reason;
};

Examined broken(std::string reason, std::string name = {}) {
  Examined e;
  e.reason = std::move(reason);
  e.name = std::move(name);
  return e;
}

// Checks a descriptor's metadata and parameter specs; returns a reason or "".
std::string check_descriptor(const PluginDescriptor& d, std::vector<ParameterSpec>& specs) {
  if (d.name == nullptr || !is_snake_case(d.name)) {
    return std::string("its descriptor has an invalid plugin name '") + (d.name ? d.name : "(null)") +
           "' (expected snake_case: a lower-case letter, then letters, digits or '_')";
  }
  const int kind = static_cast<int>(d.kind);
  if (kind < static_cast<int>(PluginKind::Embedder) || kind > static_cast<int>(PluginKind::Dynamics)) {
    return "its descriptor has an invalid kind value " + std::to_string(kind);
  }
  if (d.version == nullptr || d.summary == nullptr || d.parameters == nullptr || d.create == nullptr) {
    return "its descriptor has a null version, summary, parameters or create field";
  }
  try {
    specs = d.parameters();
  } catch (const std::exception& e) {
    return std::string("its parameters() function threw: ") + e.what();
  } catch (...) {
    return "its parameters() function threw a non-standard exception";
  }
  std::set<std::string> seen;
  for (const auto& spec : specs) {
    if (!is_snake_case(spec.name)) return "it declares a parameter with an invalid name '" + spec.name + "'";
    if (spec.name == "plugin") {
      return "it declares a parameter named 'plugin', which config files reserve for choosing the plugin";
    }
    if (!seen.insert(spec.name).second) return "it declares parameter '" + spec.name + "' twice";
    if (!spec.choices.empty() && spec.type != ParameterType::String) {
      return "parameter '" + spec.name + "' lists choices but is not a string parameter";
    }
    if (const std::string bad_range = check_range(spec); !bad_range.empty()) {
      return "parameter '" + spec.name + "': " + bad_range;
    }
    const std::string problem = check_value(spec, spec.default_value);
    if (!problem.empty()) return "the default of parameter '" + spec.name + "' is invalid: " + problem;
  }
  return {};
}

// Loads and checks one candidate file. Order matters: the ABI symbol is resolved and
// called before the descriptor symbol is even looked up.
Examined examine(const std::string& file) {
  {
    std::lock_guard<std::mutex> lock(cache_mutex());
    auto it = library_cache().find(file);
    if (it != library_cache().end()) {
      Examined e;
      e.loaded = it->second;
      return e;
    }
  }
  auto library = std::make_shared<boost::dll::shared_library>();
  boost::dll::fs::error_code ec;
  dlerror();  // clear any stale message so the one read below belongs to this load
  library->load(boost::dll::fs::path(file), boost::dll::load_mode::rtld_local | boost::dll::load_mode::rtld_now, ec);
  if (ec || !library->is_loaded()) {
    // Boost.DLL reports only a generic error code; the dynamic linker's own message
    // (missing dependency, undefined symbol, not an ELF file) is what a user needs.
    const char* message = dlerror();
    return broken(std::string("the dynamic linker cannot load it: ") + (message ? message : ec.message()));
  }
  if (!library->has(kAbiSymbol)) {
    return broken(std::string("it is not a manitrack plugin: it does not export the C symbol '") + kAbiSymbol +
                  "' (a plugin is built with MANITRACK_REGISTER_PLUGIN and manitrack_add_plugin)");
  }
  int abi = 0;
  try {
    abi = library->get<int()>(kAbiSymbol)();
  } catch (...) {
    return broken(std::string("its '") + kAbiSymbol + "' function threw");
  }
  if (abi != MANITRACK_SDK_ABI_VERSION) {
    return broken("it was built against SDK ABI version " + std::to_string(abi) + ", this engine expects version " +
                  std::to_string(MANITRACK_SDK_ABI_VERSION) + "; rebuild the plugin against this SDK (" +
                  MANITRACK_SDK_VERSION_STRING + ")");
  }
  if (!library->has(kDescriptorSymbol)) {
    return broken(std::string("it exports '") + kAbiSymbol + "' but not the C symbol '" + kDescriptorSymbol +
                  "' (use MANITRACK_REGISTER_PLUGIN, which exports both)");
  }
  const PluginDescriptor* descriptor = nullptr;
  try {
    descriptor = library->get<const PluginDescriptor*()>(kDescriptorSymbol)();
  } catch (const std::exception& e) {
    return broken(std::string("its '") + kDescriptorSymbol + "' function threw: " + e.what());
  }
  if (descriptor == nullptr) return broken(std::string("its '") + kDescriptorSymbol + "' function returned null");
  std::vector<ParameterSpec> specs;
  std::string problem = check_descriptor(*descriptor, specs);
  if (!problem.empty()) {
    return broken(problem, descriptor->name && is_snake_case(descriptor->name) ? descriptor->name : std::string());
  }

  auto loaded = std::make_shared<detail::LoadedPlugin>();
  loaded->library = library;
  loaded->descriptor = descriptor;
  loaded->info.name = descriptor->name;
  loaded->info.kind = descriptor->kind;
  loaded->info.version = descriptor->version;
  loaded->info.summary = descriptor->summary;
  loaded->info.file = file;
  loaded->info.parameters = std::move(specs);
  std::lock_guard<std::mutex> lock(cache_mutex());
  // Another thread may have loaded the same file meanwhile; keep the first.
  auto inserted = library_cache().emplace(file, loaded);
  Examined e;
  e.loaded = inserted.first->second;
  return e;
}

std::map<std::string, std::shared_ptr<detail::LoadedPlugin>>& library_cache() {
  // Deliberately leaked: destroying it at exit would dlclose libraries while other static
  // destructors (or still-running threads) may use objects they made.
  static auto* cache = new std::map<std::string, std::shared_ptr<detail::LoadedPlugin>>();
  return *cache;
}

std::vector<std::string> split_path_list(const std::string& list) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(list);
  while (std::getline(in, item, ':')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

std::string octal_mode(mode_t mode) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%04o", static_cast<unsigned>(mode & 07777));
  return buf;
}

std::string user_name(uid_t uid) {
  const struct passwd* pw = ::getpwuid(uid);
  return "uid " + std::to_string(uid) + (pw && pw->pw_name ? " (" + std::string(pw->pw_name) + ")" : "");
}

// Is `path` (canonical) equal to or below one of `trusted` (canonical)?
bool under_any(const fs::path& path, const std::vector<std::string>& trusted) {
  for (const auto& t : trusted) {
    const fs::path root(t);
    auto p = path.begin();
    auto r = root.begin();
    for (; r != root.end() && p != path.end() && *r == *p; ++r, ++p) {
    }
    if (r == root.end()) return true;
  }
  return false;
}

// MANITRACK_TRUSTED_PLUGIN_DIRS and Options::trusted_directories, canonical; relative or
// missing entries are ignored (they could not match a canonical path anyway).
std::vector<std::string> trusted_roots(const std::vector<std::string>& given, bool use_environment) {
  std::vector<std::string> list = given;
  if (use_environment) {
    if (const char* env = std::getenv("MANITRACK_TRUSTED_PLUGIN_DIRS")) {
      for (const auto& d : split_path_list(env)) list.push_back(d);
    }
  }
  std::vector<std::string> out;
  for (const auto& d : list) {
    std::error_code ec;
    if (!fs::path(d).is_absolute()) continue;
    const fs::path c = fs::canonical(d, ec);
    if (!ec) out.push_back(c.string());
  }
  return out;
}

const char* kTrustHint =
    "; fix it with chmod go-w / chown, or, for a deliberately shared folder, name it in "
    "MANITRACK_TRUSTED_PLUGIN_DIRS (docs/plugins.md, \"Trust model\")";

}  // namespace

std::string untrusted_reason(const std::string& path) {
  std::error_code ec;
  const fs::path canonical = fs::canonical(path, ec);
  if (ec) return "'" + path + "' cannot be resolved: " + ec.message();
  const uid_t me = ::geteuid();
  bool first = true;
  for (fs::path p = canonical;; p = p.parent_path()) {
    struct stat st {};
    if (::stat(p.c_str(), &st) != 0) return "cannot stat '" + p.string() + "': " + std::strerror(errno);
    const std::string what = first ? "'" + p.string() + "'" : "'" + p.string() + "' (above '" + canonical.string() + "')";
    if (st.st_uid != 0 && st.st_uid != me) {
      return what + " is owned by " + user_name(st.st_uid) + ", not by root or you (" + user_name(me) + ")";
    }
    const bool others_can_write = (st.st_mode & (S_IWGRP | S_IWOTH)) != 0;
    // The sticky bit lets nobody but the owner rename or delete an entry, so a sticky
    // world-writable folder above (such as /tmp) cannot swap out what is below it.
    const bool sticky_ancestor = !first && S_ISDIR(st.st_mode) && (st.st_mode & S_ISVTX) != 0;
    if (others_can_write && !sticky_ancestor) {
      return what + " is writable by " + ((st.st_mode & S_IWOTH) ? "everyone" : "its group") + " (mode " +
             octal_mode(st.st_mode) + ")";
    }
    first = false;
    if (p == p.root_path() || p.parent_path() == p) break;
  }
  return {};
}

std::string PluginRegistry::application_directory() {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string() : exe.parent_path().string();
}

std::string PluginRegistry::build_tree_directory() {
  const std::string app = application_directory();
  if (app.empty()) return {};
  // CMake writes "CMAKE_PROJECT_NAME:STATIC=manitrack" into the cache of this project's
  // build trees; an installation has no CMakeCache.txt. Programs sit one level below the
  // build folder (bin/, tests/) or two (bench/tracking/).
  fs::path build = fs::path(app);
  for (int up = 0; up < 2; ++up) {
    build = build.parent_path();
    std::ifstream cache(build / "CMakeCache.txt");
    for (std::string line; std::getline(cache, line);) {
      if (line == "CMAKE_PROJECT_NAME:STATIC=manitrack") return (build / MANITRACK_PLUGIN_INSTALL_SUBDIR).string();
    }
  }
  return {};
}

std::string PluginRegistry::install_prefix_directory() {
  const std::string app = application_directory();
  if (app.empty()) return {};
  return (fs::path(app) / MANITRACK_PLUGIN_DIR_FROM_BINDIR).lexically_normal().string();
}

PluginRegistry::PluginRegistry() : PluginRegistry(Options{}) {}

PluginRegistry::PluginRegistry(Options options) : remedy_(options.remedy) {
  std::vector<SearchDirectory> wanted;
  if (options.use_environment) {
    if (const char* env = std::getenv("MANITRACK_PLUGIN_PATH")) {
      for (const auto& d : split_path_list(env)) wanted.push_back({d, "MANITRACK_PLUGIN_PATH"});
    }
  }
  for (const auto& d : options.directories) {
    if (!d.empty()) wanted.push_back({d, "option"});
  }
  if (options.use_build_tree) {
    const std::string build = build_tree_directory();
    if (!build.empty()) wanted.push_back({build, "build tree"});
  }
  if (options.use_install_prefix) {
    const std::string installed = install_prefix_directory();
    if (!installed.empty()) wanted.push_back({installed, "install prefix"});
  }
  for (const auto& d : options.fallback_directories) {
    if (!d.empty()) wanted.push_back({d, "model"});
  }
  const std::vector<std::string> trusted = trusted_roots(options.trusted_directories, options.use_environment);

  std::set<std::string> seen;
  for (auto& dir : wanted) {
    if (!fs::path(dir.path).is_absolute()) {
      // Never resolved against the working directory: "MANITRACK_PLUGIN_PATH=." would run
      // the code of whatever folder the user happens to be in.
      dir.refused = "it is a relative path; plugin directories must be absolute (a relative one would load "
                    "code from wherever the program is started)";
    } else {
      std::error_code ec;
      dir.exists = fs::is_directory(dir.path, ec);
      // The canonical form merges "plugins", "plugins/." and symlinks into one entry.
      dir.path = (dir.exists ? fs::canonical(dir.path, ec) : fs::path(dir.path).lexically_normal()).string();
    }
    if (!seen.insert(dir.path).second) continue;
    if (dir.exists && dir.refused.empty() && !under_any(dir.path, trusted)) {
      const std::string why = untrusted_reason(dir.path);
      if (!why.empty()) dir.refused = "not trusted: " + why;
    }
    if (!dir.refused.empty()) {
      if (options.warnings) {
        *options.warnings << "warning: plugin directory '" << dir.path << "' (from " << dir.origin
                          << ") is not searched: " << dir.refused << (dir.refused.rfind("not trusted", 0) == 0 ? kTrustHint : "")
                          << "\n";
      }
    } else if (dir.exists) {
      scan_directory(dir, trusted, options.warnings);
    }
    directories_.push_back(dir);
  }
  std::sort(plugins_.begin(), plugins_.end(),
            [](const PluginInfo& a, const PluginInfo& b) { return a.name < b.name; });
}

void PluginRegistry::scan_directory(SearchDirectory& dir, const std::vector<std::string>& trusted,
                                    std::ostream* warnings) {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir.path, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string filename = it->path().filename().string();
    if (filename.size() > 6 && filename.rfind("lib", 0) == 0 &&
        filename.compare(filename.size() - 3, 3, ".so") == 0 && fs::is_regular_file(it->path())) {
      files.push_back(fs::canonical(it->path()).string());
    }
  }
  if (ec) {
    throw Error("plugin directory '" + dir.path + "' (from " + dir.origin + ") exists but cannot be listed: " +
                ec.message());
  }
  std::sort(files.begin(), files.end());
  dir.libraries = static_cast<int>(files.size());
  for (const auto& f : files) {
    // Checked before dlopen: opening a library runs its static initialisers.
    const std::string why = under_any(f, trusted) ? std::string() : untrusted_reason(f);
    if (!why.empty()) {
      broken_.push_back({f, file_stem_name(f), "not loaded, not trusted: " + why + kTrustHint});
      if (warnings) *warnings << "warning: plugin library '" << f << "' is not loaded: " << why << kTrustHint << "\n";
      continue;
    }
    load_candidate(f, dir.path);
  }
}

void PluginRegistry::load_candidate(const std::string& file, const std::string& directory) {
  for (const auto& [name, loaded] : loaded_) {
    if (loaded->info.file == file) return;  // the same file reached through a symlinked directory
  }
  Examined e = examine(file);
  if (!e.loaded) {
    broken_.push_back({file, e.name.empty() ? file_stem_name(file) : e.name, e.reason});
    return;
  }
  const PluginInfo& info = e.loaded->info;
  auto existing = loaded_.find(info.name);
  if (existing != loaded_.end()) {
    shadowed_.push_back({info.name, file, info.version, existing->second->info.file});
    return;
  }
  loaded_[info.name] = e.loaded;
  plugins_.push_back(info);
  plugins_.back().directory = directory;
}

std::vector<std::string> PluginRegistry::searched_directories() const {
  std::vector<std::string> out;
  for (const auto& d : directories_) out.push_back(d.path);
  return out;
}

bool PluginRegistry::has(const std::string& name) const { return loaded_.count(name) != 0; }

const PluginInfo& PluginRegistry::info(const std::string& name) const {
  for (const auto& p : plugins_) {
    if (p.name == name) return p;
  }
  for (const auto& b : broken_) {
    if (b.name == name) {
      throw Error("plugin '" + name + "' was found in " + b.file + " but cannot be used: " + b.reason);
    }
  }
  throw_not_found(name);
}

void PluginRegistry::throw_not_found(const std::string& name) const {
  std::vector<std::string> names;
  for (const auto& p : plugins_) names.push_back(p.name);
  for (const auto& b : broken_) names.push_back(b.name);
  std::ostringstream msg;
  msg << "no plugin named '" << name << "'";
  const auto near = nearest_names(name, names);
  if (!near.empty()) {
    msg << "; did you mean ";
    for (std::size_t i = 0; i < near.size(); ++i) msg << (i ? ", '" : "'") << near[i] << "'";
    msg << "?";
  }
  msg << "\nSearched, in order:";
  if (directories_.empty()) msg << " no directory (every search location is switched off)";
  for (std::size_t i = 0; i < directories_.size(); ++i) {
    const auto& d = directories_[i];
    msg << "\n  " << i + 1 << ". " << d.path << " (" << d.origin << "): ";
    if (!d.refused.empty()) {
      msg << "refused, " << d.refused;
    } else if (d.exists) {
      msg << d.libraries << " lib*.so file" << (d.libraries == 1 ? "" : "s");
    } else {
      msg << "does not exist";
    }
  }
  msg << "\nFound plugins:";
  if (plugins_.empty()) msg << " none";
  for (const auto& p : plugins_) msg << " " << p.name << " (" << to_string(p.kind) << ")";
  for (const auto& b : broken_) msg << "\nBroken library " << b.file << ": " << b.reason;
  msg << "\nAdd a directory with " << remedy_ << ", or install the plugin into "
      << (install_prefix_directory().empty() ? std::string("the installation's lib/manitrack/plugins")
                                             : install_prefix_directory())
      << ".";
  throw Error(msg.str());
}

std::shared_ptr<Plugin> PluginRegistry::create_plugin(const std::string& name, PluginKind expected,
                                                      const std::map<std::string, std::string>& params,
                                                      const std::string& context) const {
  const PluginInfo& information = info(name);  // throws for unknown or broken names
  const auto& loaded = *loaded_.at(name);
  const std::string where = context.empty() ? std::string() : " (" + context + ")";
  if (information.kind != expected) {
    throw Error("plugin '" + name + "'" + where + " is " + article(information.kind) + " " +
                to_string(information.kind) + ", but " + article(expected) + " " + to_string(expected) +
                " is needed here; " + to_string(expected) + " plugins found:" + [&] {
                  std::string list;
                  for (const auto& p : plugins_) {
                    if (p.kind == expected) list += " " + p.name;
                  }
                  return list.empty() ? std::string(" none") : list;
                }());
  }
  const ParameterValues values = resolve_parameters(information.parameters, params, "plugin '" + name + "'" + where);
  std::unique_ptr<Plugin> made;
  try {
    made = loaded.descriptor->create(values);
  } catch (const std::exception& e) {
    // A plugin's message usually starts with the context it was given (ParameterValues::
    // context() is "plugin 'x' (where)"); say it once.
    std::string what = e.what();
    const std::string context_prefix = "plugin '" + name + "'" + where;
    if (what.rfind(context_prefix, 0) == 0) {
      what = what.substr(context_prefix.size());
      what = what.substr(std::min(what.find_first_not_of(": "), what.size()));
    }
    throw Error("plugin '" + name + "'" + where + " failed to construct: " + what);
  } catch (...) {
    throw Error("plugin '" + name + "'" + where + " failed to construct: its factory threw a non-standard exception");
  }
  if (!made) throw Error("plugin '" + name + "'" + where + ": its factory returned null");
  if (made->kind() != expected) {
    throw Error("plugin '" + name + "' is registered as " + to_string(expected) + " but made an object of kind " +
                to_string(made->kind()) + " (a bug in the plugin)");
  }
  // The deleter owns a reference to the library: the object's destructor is code in that
  // library, so the library must still be mapped when the last owner lets go.
  std::shared_ptr<boost::dll::shared_library> library = loaded.library;
  return std::shared_ptr<Plugin>(made.release(), [library](Plugin* p) { delete p; });
}

}  // namespace manitrack::engine
