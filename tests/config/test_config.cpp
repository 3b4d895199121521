// Config composition: parsing with lines, per-activity choice, --set, validation messages,
// resolved round trip.
#include <catch2/catch.hpp>

#include <filesystem>
#include <sstream>

#include "example_sections.hpp"
#include "manitrack/engine/config.hpp"

using Catch::Matchers::Contains;
using Catch::Matchers::StartsWith;
using namespace manitrack::engine;

namespace {

const std::string kGood = std::string(MANITRACK_FIXTURE_DIR) + "/good";

const PluginRegistry& fixtures() {
  static const PluginRegistry registry([] {
    PluginRegistry::Options o;
    o.directories = {kGood};
    o.use_environment = o.use_build_tree = o.use_install_prefix = false;
    return o;
  }());
  return registry;
}

// Every role chosen from the fixtures; `extra` is appended.
std::string base_ini(const std::string& extra = {}) {
  return "[tracker]\n"                    // line 1
         "particles = 200   # halved\n"   // line 2
         "\n"
         "[embedder]\n"                   // line 4
         "plugin = fixture_embedder\n"
         "dims = 3\n"                     // line 6
         "[pose_regressor]\n"
         "plugin = fixture_regressor\n"
         "[sensor_regressor]\n"
         "plugin = fixture_regressor\n"   // line 10
         "offset = 2\n"
         "[prior]\n"
         "plugin = fixture_prior\n"
         "[dynamics]\n"
         "plugin = fixture_dynamics\n"    // line 15
         + extra;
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

}  // namespace

TEST_CASE("parsing keeps values, file and line, and section order") {
  const Config c = Config::from_string(base_ini(), "test.ini");
  REQUIRE(c.get("tracker", "particles"));
  CHECK(c.get("tracker", "particles")->value == "200");  // inline comment stripped
  CHECK(c.get("tracker", "particles")->line == 2);
  CHECK(c.get("embedder", "dims")->line == 6);
  CHECK(c.get("sensor_regressor", "plugin")->line == 10);
  CHECK(location(*c.get("dynamics", "plugin")) == "test.ini:15");
  CHECK(!c.get("tracker", "seed"));
  CHECK(!c.get("nope", "x"));
  const auto sections = c.sections();
  REQUIRE(sections.size() == 6);
  CHECK(sections.front() == "tracker");
  CHECK(sections.back() == "dynamics");
  CHECK(c.section_location("embedder") == "test.ini:4");
}

TEST_CASE("syntax errors name file and line") {
  CHECK_THAT(error_of([] { Config::from_string("[tracker]\nparticles = 3\n[data]\n[tracker]\nseed = 2\n", "twice.ini"); }),
             StartsWith("twice.ini:4: section [tracker] appears again (first at line 1)"));
  CHECK_THAT(error_of([] { Config::from_string("k = 1\n", "a.ini"); }),
             StartsWith("a.ini:1: key 'k' is outside any section"));
  CHECK_THAT(error_of([] { Config::from_string("[tracker]\nparticles 400\n", "a.ini"); }),
             StartsWith("a.ini:2: expected '[section]', 'key = value'"));
  CHECK_THAT(error_of([] { Config::from_string("[tracker]\nseed = 1\n\nseed = 2\n", "a.ini"); }),
             StartsWith("a.ini:4: key 'seed' in [tracker] is already set at line 2"));
  CHECK_THAT(error_of([] { Config::from_string("[tracker\n", "a.ini"); }), StartsWith("a.ini:1: a section header"));
  CHECK_THAT(error_of([] { Config::from_string("# x\n[ tracker ]\n", "a.ini"); }),
             StartsWith("a.ini:2: section name '[ tracker ]' contains blanks"));
  CHECK_THAT(error_of([] { Config::from_string("[embedder..walk]\n", "a.ini"); }),
             StartsWith("a.ini:1: invalid section name"));
  // Windows line endings and a value containing '=' parse like anything else.
  const Config crlf = Config::from_string("[plugins]\r\npath = a=b\r\n", "w.ini");
  CHECK(crlf.get("plugins", "path")->value == "a=b");
  CHECK(crlf.get("plugins", "path")->line == 2);
  CHECK_THAT(error_of([] { Config::from_file("/nonexistent/x.ini"); }), Contains("/nonexistent/x.ini: cannot open config file (No such file or directory)"));
}

TEST_CASE("per-activity sections override the role section, another plugin does not inherit") {
  const Config c = Config::from_string(base_ini("[embedder.walk]\n"
                                                "scale = 5\n"
                                                "[embedder.run]\n"
                                                "plugin = pca\n"
                                                "whiten = true\n"
                                                "[pca]\n"
                                                "d_x = 3\n"
                                                "[fixture_regressor]\n"
                                                "offset = 7\n"),
                                       "test.ini");
  const ComponentChoice all = component(c, Role::Embedder, "");
  CHECK(all.plugin == "fixture_embedder");
  CHECK(all.parameters == std::map<std::string, std::string>{{"dims", "3"}});
  CHECK(all.context == "[embedder] in test.ini");

  const ComponentChoice walk = component(c, Role::Embedder, "walk");
  CHECK(walk.plugin == "fixture_embedder");
  CHECK(walk.parameters == std::map<std::string, std::string>{{"dims", "3"}, {"scale", "5"}});
  CHECK(walk.context == "[embedder.walk] in test.ini");

  // [embedder.run] chooses pca: dims (a fixture_embedder parameter) is not inherited,
  // the plugin section [pca] applies.
  const ComponentChoice run = component(c, Role::Embedder, "run");
  CHECK(run.plugin == "pca");
  CHECK(run.parameters == std::map<std::string, std::string>{{"d_x", "3"}, {"whiten", "true"}});

  // An activity without its own section gets the role section.
  CHECK(component(c, Role::Embedder, "jump").parameters == all.parameters);

  // Plugin section < role section: [fixture_regressor] offset = 7 is overridden in
  // [sensor_regressor] (offset = 2) but applies to [pose_regressor].
  CHECK(component(c, Role::PoseRegressor, "").parameters.at("offset") == "7");
  CHECK(component(c, Role::SensorRegressor, "walk").parameters.at("offset") == "2");

  CHECK_THAT(error_of([] { component(Config::from_string("[tracker]\n", "t.ini"), Role::Prior, "walk"); }),
             Contains("t.ini: no plugin chosen for [prior] (activity 'walk')"));
}

TEST_CASE("command-line overrides replace values and split at the last dot") {
  Config c = Config::from_string(base_ini(), "test.ini");
  c.set_override("tracker.particles=800");
  c.set_override("embedder.walk.scale = 9");
  c.set_override("dynamics.step=0.25");
  CHECK(c.get("tracker", "particles")->value == "800");
  CHECK(location(*c.get("tracker", "particles")) == "--set tracker.particles=800");
  CHECK(c.get("embedder.walk", "scale")->value == "9");
  CHECK(component(c, Role::Embedder, "walk").parameters.at("scale") == "9");
  CHECK(component(c, Role::Dynamics, "").parameters.at("step") == "0.25");
  CHECK_THAT(error_of([&] { c.set_override("particles=3"); }), Contains("expected section.key=value"));
  CHECK_THAT(error_of([&] { c.set_override("tracker.particles"); }), Contains("expected section.key=value"));
  // A bad override is reported with the --set that caused it.
  c.set_override("tracker.partciles=3");
  CHECK_THAT(error_of([&] { validate(c, fixtures(), manitrack::test::example_sections()); }),
             StartsWith("--set tracker.partciles=3: unknown key 'partciles' in [tracker]; did you mean 'particles'?"));
}

TEST_CASE("validation: unknown keys name file, line and the nearest key, bad values the expected type") {
  // A value outside the plugin's declared range is found up front, at its line.
  CHECK_THAT(error_of([] {
               validate(Config::from_string(base_ini("[fixture_regressor]\noffset = 500\n"), "range.ini"), fixtures(),
                        manitrack::test::example_sections());
             }),
             Contains("range.ini:17: bad value for 'offset' in [fixture_regressor]: expected a value in [-100, 100], "
                      "found 500"));
  const auto sections = manitrack::test::example_sections();
  CHECK_NOTHROW(validate(Config::from_string(base_ini(), "paper.ini"), fixtures(), sections));

  const std::string unknown = error_of([&] {
    validate(Config::from_string(base_ini("[tracker.x]\n").replace(0, 0, ""), "paper.ini"), fixtures(), sections);
  });
  CHECK_THAT(unknown, Contains("unknown section [tracker.x]"));

  std::string text = base_ini();
  text.replace(text.find("particles = 200"), 15, "partciles = 200");
  CHECK(error_of([&] { validate(Config::from_string(text, "paper.ini"), fixtures(), sections); }) ==
        "paper.ini:2: unknown key 'partciles' in [tracker]; did you mean 'particles'?");

  CHECK_THAT(error_of([&] { validate(Config::from_string(base_ini("[embedder.walk]\nscael = 2\n"), "p.ini"), fixtures(), sections); }),
             StartsWith("p.ini:17: unknown key 'scael' in [embedder.walk]; did you mean 'scale'? (plugin fixture_embedder)"));

  text = base_ini();
  text.replace(text.find("particles = 200"), 15, "particles = many");
  CHECK_THAT(error_of([&] { validate(Config::from_string(text, "paper.ini"), fixtures(), sections); }),
             StartsWith("paper.ini:2: bad value for 'particles' in [tracker]: expected an integer, found 'many'"));

  text = base_ini();
  text.replace(text.find("dims = 3"), 8, "dims = 1.5");
  CHECK_THAT(error_of([&] { validate(Config::from_string(text, "paper.ini"), fixtures(), sections); }),
             StartsWith("paper.ini:6: bad value for 'dims' in [embedder]: expected an integer, found '1.5'"));

  // Several problems are all reported, one per line.
  text = base_ini("[prior.walk]\nnormalised = maybe\n[trakcer]\n");
  const std::string several = error_of([&] { validate(Config::from_string(text, "p.ini"), fixtures(), sections); });
  CHECK_THAT(several, Contains("p.ini:17: bad value for 'normalised' in [prior.walk]: expected true or false"));
  CHECK_THAT(several, Contains("p.ini:18: unknown section [trakcer]; did you mean 'tracker'?"));
}

TEST_CASE("validation: plugins must exist and be of the role's kind, required roles are chosen") {
  const auto sections = manitrack::test::example_sections();
  std::string text = base_ini();
  text.replace(text.find("plugin = fixture_prior"), 22, "plugin = fixture_regressor");
  CHECK_THAT(error_of([&] { validate(Config::from_string(text, "k.ini"), fixtures(), sections); }),
             StartsWith("k.ini:13: plugin 'fixture_regressor' in [prior] is a regressor, but the role prior needs a "
                        "prior (prior plugins found: fixture_prior, fixture_throwing)"));

  text = base_ini();
  text.replace(text.find("plugin = fixture_embedder"), 25, "plugin = fixture_dynamics");
  CHECK_THAT(error_of([&] { validate(Config::from_string(text, "k.ini"), fixtures(), sections); }),
             StartsWith("k.ini:5: plugin 'fixture_dynamics' in [embedder] is a dynamics, but the role embedder needs "
                        "an embedder (embedder plugins found: fixture_embedder)"));

  text = base_ini();
  text.replace(text.find("plugin = fixture_embedder"), 25, "plugin = fixture_embeder");
  CHECK_THAT(error_of([&] { validate(Config::from_string(text, "k.ini"), fixtures(), sections); }),
             StartsWith("k.ini:5: unknown plugin 'fixture_embeder' in [embedder]; did you mean 'fixture_embedder'?"));

  // Required roles must be chosen; a role section that is present must choose a plugin.
  const std::string no_dynamics = base_ini().substr(0, base_ini().find("[dynamics]"));
  CHECK_NOTHROW(validate(Config::from_string(no_dynamics, "k.ini"), fixtures(), sections));
  CHECK_THAT(error_of([&] { validate(Config::from_string(no_dynamics, "k.ini"), fixtures(), sections, {}, compound_roles()); }),
             StartsWith("k.ini: no plugin chosen for the role [dynamics]; add 'plugin = <name>' under [dynamics] "
                        "(dynamics plugins found: fixture_dynamics)"));
  CHECK_THAT(error_of([&] { validate(Config::from_string(no_dynamics + "[dynamics]\nstep = 1\n", "k.ini"), fixtures(), sections); }),
             StartsWith("k.ini:14: no plugin chosen for the role [dynamics]"));
  // A config that uses no role at all (a baseline method) resolves without role sections.
  const std::string engine_only = resolved_ini(Config::from_string("[tracker]\nseed = 3\n", "b.ini"), fixtures(), sections);
  CHECK_THAT(engine_only, Contains("seed = 3\n"));
  CHECK_THAT(engine_only, !Contains("[embedder]"));

  // Per-activity sections for activities that do not exist.
  const Config c = Config::from_string(base_ini("[embedder.wlak]\nscale = 2\n"), "k.ini");
  CHECK_NOTHROW(validate(c, fixtures(), sections));  // no activity list: not checked
  CHECK_THAT(error_of([&] { validate(c, fixtures(), sections, {"walk", "run"}); }),
             StartsWith("k.ini:16: [embedder.wlak] is for activity 'wlak', which is not one of the activities (walk, "
                        "run); did you mean 'walk'?"));
  // A per-activity plugin of the wrong kind.
  CHECK_THAT(error_of([&] {
               validate(Config::from_string(base_ini("[dynamics.walk]\nplugin = fixture_prior\n"), "k.ini"), fixtures(),
                        sections);
             }),
             StartsWith("k.ini:17: plugin 'fixture_prior' in [dynamics.walk] is a prior"));
}

TEST_CASE("the resolved config fills every default and reads back to itself") {
  const auto sections = manitrack::test::example_sections();
  Config c = Config::from_string(base_ini("[embedder.walk]\nscale = 5\n[fixture_regressor]\nkernel = box\n"), "r.ini");
  c.set_override("tracker.seed=7");
  const std::string resolved = resolved_ini(c, fixtures(), sections, {"walk", "run"});
  CHECK_THAT(resolved, Contains("[data]\n"));
  CHECK_THAT(resolved, Contains("dataset = bandai-10\n"));  // default of an absent section
  CHECK_THAT(resolved, Contains("particles = 200\n"));
  CHECK_THAT(resolved, Contains("seed = 7\n"));
  CHECK_THAT(resolved, Contains("[embedder.walk]\n# test fixture: keeps the leading columns (version 1.0.0)\n"
                                "plugin = fixture_embedder\n"));
  CHECK_THAT(resolved, Contains("[pose_regressor]\n# test fixture: predicts the mean target (version 1.0.0)\n"
                                "plugin = fixture_regressor\n# added to every prediction (real, default 0, in [-100, 100])\n"
                                "offset = 0\n# kernel shape (string, default gaussian)\nkernel = box\n"));

  const Config again = Config::from_string(resolved, "resolved.ini");
  CHECK_NOTHROW(validate(again, fixtures(), sections, {"walk", "run"}));
  // Identical apart from the first line, which names the source file.
  const std::string twice = resolved_ini(again, fixtures(), sections, {"walk", "run"});
  CHECK(twice.substr(twice.find('\n')) == resolved.substr(resolved.find('\n')));
  for (Role role : compound_roles()) {
    for (const std::string activity : {"", "walk", "run"}) {
      const auto a = component(c, role, activity);
      const auto b = component(again, role, activity);
      INFO(section_name(role) << "." << activity);
      CHECK(a.plugin == b.plugin);
      // b has every default filled in; a's given values must all be there unchanged.
      for (const auto& [k, v] : a.parameters) CHECK(b.parameters.at(k) == v);
      CHECK(b.parameters.size() == fixtures().info(b.plugin).parameters.size());
    }
  }
}

TEST_CASE("section values fill defaults and name the file on errors") {
  const auto tracker = manitrack::test::example_sections()[1];
  const auto values = section_values(Config::from_string(base_ini(), "v.ini"), tracker);
  CHECK(values.get_int("particles") == 200);
  CHECK(values.get_real("top_fraction") == 0.1);
  CHECK(values.context() == "[tracker] in v.ini");
  CHECK_THAT(error_of([&] { section_values(Config::from_string("[tracker]\nseed = x\n", "v.ini"), tracker); }),
             StartsWith("v.ini:2: bad value for 'seed' in [tracker]: expected an integer"));
}

TEST_CASE("[plugins] path is relative to the config file and feeds the registry") {
  const Config c = Config::from_string("[plugins]\npath = ../good:/abs/dir\n", std::string(MANITRACK_FIXTURE_DIR) + "/shadow/x.ini");
  const auto dirs = plugin_directories(c);
  REQUIRE(dirs.size() == 2);
  CHECK(dirs[0] == kGood);
  CHECK(dirs[1] == "/abs/dir");
  PluginRegistry::Options o = registry_options(c);
  o.use_environment = o.use_build_tree = o.use_install_prefix = false;
  CHECK(PluginRegistry(o).has("fixture_prior"));
  CHECK_THAT(error_of([&] { validate(c, fixtures(), {}); }), Contains("plugin directory '/abs/dir' does not exist"));
}

TEST_CASE("overrides: an empty value removes a key, choosing another plugin drops the previous plugin keys") {
  Config c = Config::from_string(base_ini("[embedder.walk]\nscale = 5\n"), "s.ini");
  c.set_override("sensor_regressor.offset=");
  CHECK_FALSE(c.get("sensor_regressor", "offset"));
  REQUIRE(c.notices().size() == 1);
  CHECK(c.notices()[0] == "--set sensor_regressor.offset=: removed 'offset' from [sensor_regressor] (set at s.ini:11)");
  c.set_override("tracker.not_there=");  // removing an absent key is no error and no notice
  CHECK(c.notices().size() == 1);

  // [embedder] chose fixture_embedder with dims = 3 (line 6); a --set given before the switch
  // is dropped too, one given after it stays.
  c.set_override("embedder.stride=2");
  c.set_override("embedder.plugin=fixture_other");
  c.set_override("embedder.depth=4");
  CHECK_FALSE(c.get("embedder", "dims"));
  CHECK_FALSE(c.get("embedder", "stride"));
  CHECK(c.get("embedder", "depth")->value == "4");
  REQUIRE(c.notices().size() == 2);
  CHECK_THAT(c.notices()[1], StartsWith("--set embedder.plugin=fixture_other: [embedder] now chooses 'fixture_other' "
                                        "instead of 'fixture_embedder', so the keys set there before (for "
                                        "'fixture_embedder') are dropped: dims (s.ini:6), stride (--set embedder.stride=2)"));
  // An activity section inherits the role's plugin; switching it drops its keys as well.
  c.set_override("embedder.walk.plugin=fixture_third");
  CHECK_FALSE(c.get("embedder.walk", "scale"));
  CHECK_THAT(c.notices().back(), Contains("instead of 'fixture_other'") && Contains("scale (s.ini:17)"));
  // The same plugin again drops nothing.
  c.set_override("embedder.plugin=fixture_other");
  CHECK(c.get("embedder", "depth"));

  std::ostringstream notes;
  load_config("", {"tracker.particles=5", "tracker.particles="}, &notes);
  CHECK(notes.str() == "note: --set tracker.particles=: removed 'particles' from [tracker] (set at --set "
                       "tracker.particles=5)\n");
}

TEST_CASE("a model remembers where its plugins came from, track searches there last") {
  // fixtures() found every plugin in kGood, a directory named by an option: the resolved config
  // (what a model stores) names it in [plugins] path.
  const Config c = Config::from_string(base_ini(), "m.ini");
  const std::string resolved = resolved_ini(c, fixtures(), manitrack::test::example_sections());
  CHECK_THAT(resolved, Contains("\n[plugins]\npath = " + kGood + "\n"));
  CHECK(remembered_plugin_directories(resolved) == std::vector<std::string>{kGood});
  CHECK(remembered_plugin_directories("[plugins]\npath = relative:" + kGood + "\n") == std::vector<std::string>{kGood});
  CHECK(remembered_plugin_directories("not an ini").empty());

  const PluginRegistry::Options o = model_registry_options(resolved, {"some/dir"});
  REQUIRE(o.directories.size() == 1);
  CHECK(o.directories[0] == (std::filesystem::current_path() / "some/dir").string());  // absolute now
  CHECK(o.fallback_directories == std::vector<std::string>{kGood});
  CHECK(o.remedy.find("[plugins]") == std::string::npos);  // track reads no config file
  PluginRegistry::Options just_model = o;
  just_model.use_environment = just_model.use_build_tree = just_model.use_install_prefix = false;
  const PluginRegistry registry(just_model);
  CHECK(registry.has("fixture_prior"));
  CHECK(registry.search_directories().back().origin == "model");
  CHECK_THAT(error_of([&] { registry.info("nope"); }), Contains("Add a directory with --plugin-path or MANITRACK_PLUGIN_PATH"));
}
