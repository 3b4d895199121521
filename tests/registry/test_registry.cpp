// Plugin registry: discovery, ABI handshake, errors, kinds, lifetime, search order.
#include <dlfcn.h>
#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <random>
#include <sstream>

#include <catch2/catch.hpp>

#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/version.hpp"

using Catch::Matchers::Contains;
using manitrack::engine::PluginRegistry;

namespace {

const std::string kGood = std::string(MANITRACK_FIXTURE_DIR) + "/good";
const std::string kBroken = std::string(MANITRACK_FIXTURE_DIR) + "/broken";
const std::string kShadow = std::string(MANITRACK_FIXTURE_DIR) + "/shadow";

// Only the given directories: independent of the caller's shell and of built plugins.
PluginRegistry::Options only(std::vector<std::string> dirs) {
  PluginRegistry::Options o;
  o.directories = std::move(dirs);
  o.use_environment = false;
  o.use_build_tree = false;
  o.use_install_prefix = false;
  return o;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const manitrack::Error& e) {
    return e.what();
  }
  FAIL("expected manitrack::Error");
  return {};
}

const manitrack::engine::BrokenLibrary& broken_named(const PluginRegistry& r, const std::string& file_part) {
  for (const auto& b : r.broken()) {
    if (b.file.find(file_part) != std::string::npos) return b;
  }
  FAIL("no broken library matching " << file_part);
  throw 0;
}

// Restores an environment variable when the test ends.
struct ScopedEnv {
  std::string name;
  std::string old;
  bool had;
  ScopedEnv(std::string n, const std::string& value) : name(std::move(n)) {
    const char* o = getenv(name.c_str());
    had = o != nullptr;
    if (had) old = o;
    setenv(name.c_str(), value.c_str(), 1);
  }
  ~ScopedEnv() {
    if (had) {
      setenv(name.c_str(), old.c_str(), 1);
    } else {
      unsetenv(name.c_str());
    }
  }
};

}  // namespace

TEST_CASE("good plugins of every kind load, report metadata and run") {
  const PluginRegistry registry(only({kGood}));
  REQUIRE(registry.plugins().size() == 5);
  REQUIRE(registry.broken().empty());
  const auto& info = registry.info("fixture_embedder");
  CHECK(info.kind == manitrack::PluginKind::Embedder);
  CHECK(info.version == "1.0.0");
  CHECK(info.file == kGood + "/libfixture_embedder.so");
  REQUIRE(info.parameters.size() == 2);
  CHECK(info.parameters[0].name == "dims");
  CHECK(info.parameters[0].default_value == "2");

  auto embedder = registry.create<manitrack::Embedder>("fixture_embedder", {{"scale", "3"}});
  Eigen::MatrixXd Y(4, 3);
  Y << 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12;
  const Eigen::MatrixXd X = embedder->fit_transform(Y, {0});
  REQUIRE(X.rows() == 4);
  REQUIRE(X.cols() == 2);
  CHECK(X(3, 1) == 33.0);  // scale reached the object; the default dims = 2 was filled in

  auto regressor = registry.create<manitrack::Regressor>("fixture_regressor", {{"offset", "1"}});
  regressor->fit(X, Y);
  CHECK(regressor->predict(X.topRows(2))(1, 2) == Approx(7.5 + 1.0));
  auto prior = registry.create<manitrack::Prior>("fixture_prior", {});
  prior->fit(X);
  CHECK(prior->log_density(Eigen::MatrixXd::Zero(1, 2))(0) == Approx(-std::log(2.0 * M_PI)));
  auto dynamics = registry.create<manitrack::Dynamics>("fixture_dynamics", {{"step", "0.5"}});
  Eigen::MatrixXd particles = Eigen::MatrixXd::Zero(3, 2);
  manitrack::Rng rng(1);
  dynamics->propagate(rng, particles);
  CHECK(particles(2, 1) == 0.5);

  // save/load crosses the library boundary with the SDK's archive type.
  manitrack::StateArchive archive;
  regressor->save(archive);
  auto restored = registry.create<manitrack::Regressor>("fixture_regressor", {{"offset", "1"}});
  restored->load(archive);
  CHECK(restored->predict(X.topRows(1))(0, 0) == regressor->predict(X.topRows(1))(0, 0));
}

TEST_CASE("a missing plugin lists the nearest names, every directory searched and what was found") {
  const std::string missing = kGood + "/../no-such-dir";
  const PluginRegistry registry(only({kGood, missing}));
  const std::string message = error_of([&] { registry.info("fixture_embeder"); });
  CHECK_THAT(message, Contains("no plugin named 'fixture_embeder'"));
  CHECK_THAT(message, Contains("did you mean 'fixture_embedder'"));
  CHECK_THAT(message, Contains("1. " + kGood + " (option): 5 lib*.so files"));
  CHECK_THAT(message, Contains("no-such-dir (option): does not exist"));
  CHECK_THAT(message, Contains("fixture_dynamics (dynamics)"));
  // create() goes through the same lookup.
  CHECK_THAT(error_of([&] { registry.create<manitrack::Prior>("gaussian_kde_x", {}); }),
             Contains("no plugin named 'gaussian_kde_x'"));
  REQUIRE(registry.searched_directories().size() == 2);
}

TEST_CASE("asking for a plugin as the wrong kind names both kinds and the plugins of the wanted kind") {
  const PluginRegistry registry(only({kGood}));
  const std::string message = error_of([&] { registry.create<manitrack::Regressor>("fixture_prior", {}, "[pose_regressor] in a.ini"); });
  CHECK_THAT(message, Contains("plugin 'fixture_prior' ([pose_regressor] in a.ini) is a prior"));
  CHECK_THAT(message, Contains("a regressor is needed"));
  CHECK_THAT(message, Contains("fixture_regressor"));
}

TEST_CASE("unknown parameters and bad values are refused before the factory runs") {
  const PluginRegistry registry(only({kGood}));
  CHECK_THAT(error_of([&] { registry.create<manitrack::Embedder>("fixture_embedder", {{"scael", "2"}}); }),
             Contains("unknown parameter 'scael' in plugin 'fixture_embedder'; did you mean 'scale'?"));
  // Nothing near: the parameters it does take, not a far-off guess.
  CHECK_THAT(error_of([&] { registry.create<manitrack::Embedder>("fixture_embedder", {{"bandwidth_rule", "2"}}); }),
             Contains("unknown parameter 'bandwidth_rule' in plugin 'fixture_embedder'; its parameters are "));
  CHECK_THAT(error_of([&] { registry.create<manitrack::Embedder>("fixture_embedder", {{"dims", "2.5"}}); }),
             Contains("expected an integer, found '2.5'"));
  CHECK_THAT(error_of([&] { registry.create<manitrack::Regressor>("fixture_regressor", {{"kernel", "tophat"}}); }),
             Contains("expected one of {gaussian, box}"));
}

TEST_CASE("a throwing factory is reported with the plugin name and its message") {
  const PluginRegistry registry(only({kGood}));
  const std::string message = error_of([&] { registry.create<manitrack::Prior>("fixture_throwing", {}, "[prior] in x.ini"); });
  CHECK_THAT(message, Contains("plugin 'fixture_throwing' ([prior] in x.ini) failed to construct"));
  CHECK_THAT(message, Contains("fixture constructor refuses to start"));
  // A plugin-side manitrack::Error (its own validation) is wrapped the same way.
  CHECK_THAT(error_of([&] { registry.create<manitrack::Embedder>("fixture_embedder", {{"dims", "0"}}); }),
             Contains("failed to construct: fixture_embedder: dims must be >= 1"));
  // The same plugin with fail = false constructs: the library itself is fine.
  CHECK(registry.create<manitrack::Prior>("fixture_throwing", {{"fail", "false"}}) != nullptr);
}

TEST_CASE("broken libraries are recorded with reasons and do not spoil the registry") {
  const PluginRegistry registry(only({kBroken, kGood}));
  CHECK(registry.plugins().size() == 5);
  REQUIRE(registry.broken().size() == 7);

  SECTION("ABI mismatch: found and expected versions, the descriptor is never called") {
    // fixture_bad_abi aborts the process if its descriptor is called, so reaching this
    // line already shows that the ABI was checked first.
    const auto& b = broken_named(registry, "libfixture_bad_abi.so");
    CHECK_THAT(b.reason, Contains("SDK ABI version 999"));
    CHECK_THAT(b.reason, Contains("expects version " + std::to_string(MANITRACK_SDK_ABI_VERSION)));
    CHECK_THAT(error_of([&] { registry.info("fixture_bad_abi"); }), Contains("libfixture_bad_abi.so but cannot be used"));
  }
  SECTION("missing descriptor symbol names the symbol") {
    CHECK_THAT(broken_named(registry, "libfixture_no_descriptor.so").reason,
               Contains("not the C symbol 'manitrack_plugin_descriptor'"));
  }
  SECTION("a library without the ABI symbol is not a plugin") {
    CHECK_THAT(broken_named(registry, "libfixture_not_plugin.so").reason,
               Contains("does not export the C symbol 'manitrack_plugin_abi_version'"));
  }
  SECTION("dlopen failures quote the dynamic linker") {
    CHECK_THAT(broken_named(registry, "libfixture_unresolved.so").reason,
               Contains("undefined symbol: fixture_function_that_does_not_exist"));
    CHECK_THAT(broken_named(registry, "libgarbage.so").reason, Contains("cannot load it"));
  }
  SECTION("a bad parameter default is caught at discovery and asking for it by name throws the reason") {
    const auto& b = broken_named(registry, "libfixture_bad_default.so");
    CHECK(b.name == "fixture_bad_default");
    CHECK_THAT(b.reason, Contains("default of parameter 'steps' is invalid"));
    const std::string message = error_of([&] { registry.create<manitrack::Dynamics>("fixture_bad_default", {}); });
    CHECK_THAT(message, Contains("default of parameter 'steps' is invalid"));
  }
  SECTION("the listing shows broken libraries and their reasons") {
    const std::string report = registry.report();
    CHECK_THAT(report, Contains("Broken libraries (7)"));
    CHECK_THAT(report, Contains("SDK ABI version 999"));
    CHECK_THAT(report, Contains("fixture_regressor  [regressor]  version 1.0.0"));
    CHECK_THAT(report, Contains("kernel  string = gaussian  {gaussian, box}"));
    CHECK_THAT(report, Contains("offset  real = 0  in [-100, 100]"));  // a declared range is shown
  }
  SECTION("a declared range that no value fits is caught at discovery") {
    CHECK_THAT(broken_named(registry, "libfixture_bad_range.so").reason,
               Contains("parameter 'steps': range '[5, 1]' is empty"));
  }
}

TEST_CASE("declared ranges: interval notation, bounds included with [ ], excluded with ( ), open sides") {
  using manitrack::check_range;
  using manitrack::check_value;
  using manitrack::ParameterSpec;
  using manitrack::ParameterType;
  const ParameterSpec positive{"h", ParameterType::Real, "1", "a bandwidth", {}, "(0, )"};
  CHECK(check_range(positive).empty());
  CHECK(check_value(positive, "0.001").empty());
  CHECK(check_value(positive, "0") == "expected a value in (0, ), found 0");
  CHECK(check_value(positive, "-2") == "expected a value in (0, ), found -2");
  const ParameterSpec k{"k", ParameterType::Int, "10", "neighbours", {}, "[1, 100000]"};
  CHECK(check_value(k, "1").empty());
  CHECK(check_value(k, "100000").empty());
  CHECK(check_value(k, "100001") == "expected a value in [1, 100000], found 100001");
  CHECK(check_value(k, "x") == "expected an integer, found 'x'");  // the type comes first
  const ParameterSpec fraction{"f", ParameterType::Real, "0.2", "share", {}, "(0, 0.9]"};
  CHECK(check_value(fraction, "0.9").empty());
  CHECK_FALSE(check_value(fraction, "0.91").empty());
  CHECK(check_range({"s", ParameterType::String, "a", "doc", {}, "[0, 1]"}) ==
        "a range is declared, but the parameter is string, not int or real");
  CHECK_THAT(check_range({"n", ParameterType::Int, "1", "doc", {}, "1..10"}), Contains("is not an interval"));
  CHECK_THAT(check_range({"n", ParameterType::Int, "1", "doc", {}, "[0.5, 2]"}), Contains("not an integer"));
  CHECK_THAT(check_range({"n", ParameterType::Real, "1", "doc", {}, "(1, 1]"}), Contains("is empty"));
}

TEST_CASE("an object outlives its registry and keeps its library loaded") {
  std::shared_ptr<manitrack::Embedder> embedder;
  std::string file;
  {
    const PluginRegistry registry(only({kGood}));
    embedder = registry.create<manitrack::Embedder>("fixture_embedder", {{"dims", "1"}});
    file = registry.info("fixture_embedder").file;
  }
  // RTLD_NOLOAD returns a handle only if the library is still mapped.
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_NOLOAD);
  CHECK(handle != nullptr);
  if (handle) dlclose(handle);
  const Eigen::MatrixXd X = embedder->fit_transform(Eigen::MatrixXd::Ones(3, 2), {0});
  CHECK(X.cols() == 1);
  CHECK(embedder->latent_dim() == 1);
  // Destroying the object runs the plugin's destructor, code inside the library
  // (ASan builds check that it is still there).
  embedder.reset();
  // A Plugin base pointer made from a typed one shares the same ownership.
  std::shared_ptr<manitrack::Plugin> base;
  {
    const PluginRegistry registry(only({kGood}));
    base = registry.create<manitrack::Dynamics>("fixture_dynamics", {});
  }
  CHECK(base->kind() == manitrack::PluginKind::Dynamics);
}

TEST_CASE("search order: MANITRACK_PLUGIN_PATH left to right, then option directories, later names are shadowed") {
  SECTION("environment order decides") {
    ScopedEnv env("MANITRACK_PLUGIN_PATH", kShadow + "::" + kGood);  // the empty entry is ignored
    PluginRegistry::Options o = only({});
    o.use_environment = true;
    const PluginRegistry registry(o);
    CHECK(registry.info("fixture_embedder").version == "2.0.0");
    CHECK(registry.info("fixture_embedder").file == kShadow + "/libfixture_embedder_v2.so");
    REQUIRE(registry.shadowed().size() == 1);
    CHECK(registry.shadowed()[0].file == kGood + "/libfixture_embedder.so");
    CHECK(registry.shadowed()[0].shadowed_by == kShadow + "/libfixture_embedder_v2.so");
    CHECK_THAT(registry.report(), Contains("shadowed by " + kShadow));
    CHECK(registry.search_directories()[0].origin == "MANITRACK_PLUGIN_PATH");
  }
  SECTION("the environment comes before option directories") {
    ScopedEnv env("MANITRACK_PLUGIN_PATH", kGood);
    PluginRegistry::Options o = only({kShadow});
    o.use_environment = true;
    const PluginRegistry registry(o);
    CHECK(registry.info("fixture_embedder").version == "1.0.0");
    const auto dirs = registry.searched_directories();
    REQUIRE(dirs.size() == 2);
    CHECK(dirs[0] == kGood);
    CHECK(dirs[1] == kShadow);
  }
  SECTION("a directory named twice is searched once") {
    const PluginRegistry registry(only({kGood, kGood + "/.", kShadow}));
    CHECK(registry.searched_directories().size() == 2);
    CHECK(registry.info("fixture_embedder").version == "1.0.0");
    CHECK(registry.shadowed().size() == 1);
  }
  SECTION("the build tree and the installation come after the options, the fallback directories last") {
    PluginRegistry::Options o = only({kGood});
    o.use_build_tree = true;
    o.use_install_prefix = true;
    o.fallback_directories = {kShadow};
    const auto dirs = PluginRegistry(o).search_directories();
    // This test runs from <build>/tests: the build tree's plugins and "<exe>/../lib/manitrack/plugins"
    // are the same folder (the build tree has the layout of an installation), searched once.
    const std::string build_plugins =
        (std::filesystem::canonical(MANITRACK_BINARY_DIR) / "lib/manitrack/plugins").string();
    CHECK(PluginRegistry::build_tree_directory() == build_plugins);
    CHECK(PluginRegistry::install_prefix_directory() == build_plugins);
    CHECK(PluginRegistry::application_directory() == (std::filesystem::canonical(MANITRACK_BINARY_DIR) / "tests").string());
    REQUIRE(dirs.size() == 3);
    CHECK(dirs[1].origin == "build tree");
    CHECK(dirs[1].path == build_plugins);
    CHECK(dirs[2].origin == "model");
    CHECK(dirs[2].path == kShadow);
  }
}

TEST_CASE("nearest names ignore far-off candidates") {
  using manitrack::nearest_names;
  CHECK(nearest_names("partciles", {"particles", "p_switch", "seed"}) == std::vector<std::string>{"particles"});
  CHECK(nearest_names("zzz", {"particles", "seed"}).empty());
  // Nearest first, ties in candidate order, each name once.
  CHECK(nearest_names("seed", {"seeds", "sed", "seed2", "sed"}) == std::vector<std::string>{"seeds", "sed", "seed2"});
  CHECK(nearest_names("seed", {"seeds", "sed"}, 1) == std::vector<std::string>{"seeds"});
  // A long junk name suggests nothing against short names (and is not compared with them).
  CHECK(nearest_names(std::string(60000, 'k'), {"k", "kk", "particles"}).empty());
}

TEST_CASE("nearest names: the bounded distance never changes the answer") {
  // Against every candidate scored by the full edit distance, on deterministic random names.
  std::mt19937 rng(7);
  auto random_name = [&](std::size_t max_len) {
    std::string s(std::uniform_int_distribution<std::size_t>(0, max_len)(rng), 'a');
    for (char& c : s) c = static_cast<char>('a' + std::uniform_int_distribution<int>(0, 3)(rng));
    return s;
  };
  // Short names over a small alphabet (many near ties) and long ones (wide bands, rows that
  // exceed the bound part-way).
  for (int trial = 0; trial < 600; ++trial) {
    const std::size_t max_len = trial < 300 ? 14 : 48;
    const std::string name = random_name(max_len);
    std::vector<std::string> candidates;
    for (int i = 0; i < 8; ++i) candidates.push_back(random_name(max_len));
    // Near copies of the name too: distances at and around the bound.
    for (int i = 0; i < 4; ++i) {
      std::string c = name;
      const int edits = std::uniform_int_distribution<int>(0, 1 + static_cast<int>(name.size() / 2))(rng);
      for (int e = 0; e < edits; ++e) {
        const std::size_t at = c.empty() ? 0 : std::uniform_int_distribution<std::size_t>(0, c.size() - 1)(rng);
        const char ch = static_cast<char>('a' + std::uniform_int_distribution<int>(0, 3)(rng));
        switch (std::uniform_int_distribution<int>(0, 2)(rng)) {
          case 0: c.insert(c.begin() + static_cast<std::ptrdiff_t>(std::min(at, c.size())), ch); break;
          case 1: if (!c.empty()) c.erase(at, 1); break;
          default: if (!c.empty()) c[at] = ch; break;
        }
      }
      candidates.push_back(c);
    }
    const std::size_t limit = std::max<std::size_t>(2, name.size() / 2);
    std::vector<std::pair<std::size_t, std::string>> brute;
    for (const auto& c : candidates) {
      const std::size_t d = manitrack::edit_distance(name, c);
      if (d <= limit && std::none_of(brute.begin(), brute.end(), [&](const auto& b) { return b.second == c; }))
        brute.emplace_back(d, c);
    }
    std::stable_sort(brute.begin(), brute.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
    std::vector<std::string> expected;
    for (std::size_t i = 0; i < brute.size() && i < 3; ++i) expected.push_back(brute[i].second);
    INFO("name '" << name << "'");
    CHECK(manitrack::nearest_names(name, candidates) == expected);
  }
}

// ---------------------------------------------------------------------------- trust

namespace {

namespace fs = std::filesystem;

// A fresh folder under the temporary directory with a copy of one good fixture library.
struct PluginFolder {
  fs::path root, dir;
  explicit PluginFolder(const std::string& tag) {
    root = fs::temp_directory_path() / ("manitrack-trust-" + tag + "-" + std::to_string(::getpid()));
    fs::remove_all(root);
    dir = root / "plugins";
    fs::create_directories(dir);
    fs::permissions(root, fs::perms(0755));
    fs::permissions(dir, fs::perms(0755));
    fs::copy_file(kGood + "/libfixture_prior.so", dir / "libfixture_prior.so");
    fs::permissions(dir / "libfixture_prior.so", fs::perms(0755));
  }
  ~PluginFolder() { fs::remove_all(root); }
};

}  // namespace

TEST_CASE("trust: a relative plugin directory is refused, from the environment or an option") {
  SECTION("MANITRACK_PLUGIN_PATH=.") {
    const fs::path old = fs::current_path();
    fs::current_path(kGood);  // the folder holds plugins: a relative entry would load them
    ScopedEnv env("MANITRACK_PLUGIN_PATH", ".");
    PluginRegistry::Options o = only({});
    o.use_environment = true;
    std::ostringstream warnings;
    o.warnings = &warnings;
    const PluginRegistry registry(o);
    fs::current_path(old);
    CHECK_FALSE(registry.has("fixture_prior"));
    REQUIRE(registry.search_directories().size() == 1);
    CHECK_THAT(registry.search_directories()[0].refused, Contains("relative path"));
    CHECK_THAT(warnings.str(), Contains("warning: plugin directory '.' (from MANITRACK_PLUGIN_PATH) is not searched"));
    CHECK_THAT(error_of([&] { registry.info("fixture_prior"); }), Contains("refused, it is a relative path"));
  }
  SECTION("an option directory") {
    const PluginRegistry registry(only({"tests/fixtures/good"}));
    CHECK_FALSE(registry.has("fixture_prior"));
    CHECK_THAT(registry.report(), Contains("refused: it is a relative path"));
  }
}

TEST_CASE("trust: folders and libraries writable by others, or owned by another user, are refused") {
  SECTION("a trusted copy loads (the control case)") {
    PluginFolder f("control");
    const PluginRegistry registry(only({f.dir.string()}));
    CHECK(registry.has("fixture_prior"));
    CHECK(manitrack::engine::untrusted_reason(f.dir.string()).empty());
  }
  SECTION("a group-writable plugin directory") {
    PluginFolder f("group");
    fs::permissions(f.dir, fs::perms(0775));
    PluginRegistry::Options o = only({f.dir.string()});
    std::ostringstream warnings;
    o.warnings = &warnings;
    const PluginRegistry registry(o);
    CHECK_FALSE(registry.has("fixture_prior"));
    CHECK_THAT(registry.search_directories()[0].refused, Contains("is writable by its group (mode 0775)"));
    CHECK_THAT(warnings.str(), Contains("MANITRACK_TRUSTED_PLUGIN_DIRS"));
    SECTION("allowed when named as trusted, by option or environment") {
      PluginRegistry::Options allowed = only({f.dir.string()});
      allowed.trusted_directories = {f.root.string()};
      CHECK(PluginRegistry(allowed).has("fixture_prior"));
      ScopedEnv env("MANITRACK_TRUSTED_PLUGIN_DIRS", f.dir.string());
      PluginRegistry::Options from_env = only({f.dir.string()});
      from_env.use_environment = true;
      CHECK(PluginRegistry(from_env).has("fixture_prior"));
    }
  }
  SECTION("a world-writable folder above it (without the sticky bit)") {
    PluginFolder f("above");
    fs::permissions(f.root, fs::perms(0777));
    const std::string why = manitrack::engine::untrusted_reason(f.dir.string());
    CHECK_THAT(why, Contains("'" + f.root.string() + "' (above '" + f.dir.string() + "') is writable by everyone"));
    CHECK_FALSE(PluginRegistry(only({f.dir.string()})).has("fixture_prior"));
    // With the sticky bit (as /tmp has) nobody else can replace what is below it.
    fs::permissions(f.root, fs::perms(01777));
    CHECK(manitrack::engine::untrusted_reason(f.dir.string()).empty());
    CHECK(PluginRegistry(only({f.dir.string()})).has("fixture_prior"));
  }
  SECTION("a world-writable library is listed as broken, not loaded") {
    PluginFolder f("file");
    fs::permissions(f.dir / "libfixture_prior.so", fs::perms(0757));
    const PluginRegistry registry(only({f.dir.string()}));
    CHECK_FALSE(registry.has("fixture_prior"));
    const auto& b = broken_named(registry, "libfixture_prior.so");
    CHECK_THAT(b.reason, Contains("not loaded, not trusted") && Contains("is writable by everyone (mode 0757)"));
    CHECK_THAT(error_of([&] { registry.info("fixture_prior"); }), Contains("cannot be used: not loaded, not trusted"));
  }
  SECTION("a library owned by another user") {
    if (::geteuid() != 0) {
      WARN("not root: cannot make a file owned by another user; the ownership case is not run");
      return;
    }
    PluginFolder f("owner");
    REQUIRE(::chown((f.dir / "libfixture_prior.so").c_str(), 65534, 65534) == 0);
    const PluginRegistry registry(only({f.dir.string()}));
    CHECK_FALSE(registry.has("fixture_prior"));
    CHECK_THAT(broken_named(registry, "libfixture_prior.so").reason,
               Contains("is owned by uid 65534") && Contains("not by root or you (uid 0"));
  }
}
