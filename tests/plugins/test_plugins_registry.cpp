// The shipped plugins through the same path the engine uses: PluginRegistry (Boost.DLL,
// ABI handshake, descriptor), create<T> with the declared defaults, fit, save, load into a
// second instance, identical outputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <cstdio>
#include <map>
#include <string>

#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk.hpp"

using manitrack::engine::PluginRegistry;

namespace {

PluginRegistry::Options build_tree_only() {
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;
  o.use_build_tree = true;
  return o;
}

// A noisy closed curve embedded in 6-D (as poses), with the 2-D angle coordinates as latents.
struct CurveData {
  Eigen::MatrixXd Y, X, Z;
  std::vector<Eigen::Index> starts{0};
};

CurveData curve(int n) {
  CurveData d;
  d.Y.resize(n, 6);
  d.X.resize(n, 2);
  d.Z.resize(n, 3);
  for (int i = 0; i < n; ++i) {
    double a = 2.0 * M_PI * i / n;
    double r = 1.0 + 0.05 * std::sin(7.0 * i);  // deterministic jitter, no duplicates
    d.X.row(i) << r * std::cos(a), r * std::sin(a);
    d.Y.row(i) << std::cos(a), std::sin(a), std::cos(2 * a), std::sin(2 * a), 0.3 * std::cos(3 * a), 0.01 * i / n;
    d.Z.row(i) << std::sin(a), std::cos(a) * std::cos(a), a / 7.0;
  }
  return d;
}

}  // namespace

TEST_CASE("every shipped plugin is found in the build tree with its kind and valid defaults") {
  PluginRegistry registry(build_tree_only());
  const std::map<std::string, manitrack::PluginKind> expected{
      {"laplacian_eigenmaps", manitrack::PluginKind::Embedder},
      {"pca", manitrack::PluginKind::Embedder},
      {"nadaraya_watson", manitrack::PluginKind::Regressor},
      {"rbf_regression", manitrack::PluginKind::Regressor},
      {"gaussian_kde", manitrack::PluginKind::Prior},
      {"random_walk", manitrack::PluginKind::Dynamics}};
  CHECK(registry.broken().empty());
  for (const auto& [name, kind] : expected) {
    INFO(name);
    REQUIRE(registry.has(name));
    const auto& info = registry.info(name);
    CHECK(info.kind == kind);
    CHECK(!info.parameters.empty());
    for (const auto& p : info.parameters) {
      INFO(p.name);
      CHECK(manitrack::check_value(p, p.default_value).empty());
      CHECK(!p.doc.empty());
    }
  }
}

// The registry only needs the two C symbols; this checks they are exported as defined text
// symbols (not just resolvable) from every shipped module, as the SDK's register.hpp promises.
TEST_CASE("every shipped plugin module exports the two plugin C symbols") {
  PluginRegistry registry(build_tree_only());
  for (const char* name : {"laplacian_eigenmaps", "pca", "nadaraya_watson", "rbf_regression", "gaussian_kde",
                           "random_walk"}) {
    INFO(name);
    REQUIRE(registry.has(name));
    const std::string command = "nm -D --defined-only '" + registry.info(name).file + "'";
    FILE* pipe = popen(command.c_str(), "r");
    REQUIRE(pipe != nullptr);
    std::string text;
    char buf[4096];
    while (std::size_t n = std::fread(buf, 1, sizeof buf, pipe)) text.append(buf, n);
    REQUIRE(pclose(pipe) == 0);
    CHECK(text.find(" T manitrack_plugin_abi_version") != std::string::npos);
    CHECK(text.find(" T manitrack_plugin_descriptor") != std::string::npos);
  }
}

TEST_CASE("embedders load through the registry, fit, and round-trip their state") {
  PluginRegistry registry(build_tree_only());
  const CurveData d = curve(240);
  for (const std::string name : {"laplacian_eigenmaps", "pca"}) {
    INFO(name);
    auto e = registry.create<manitrack::Embedder>(name, {});
    Eigen::MatrixXd X = e->fit_transform(d.Y, d.starts);
    REQUIRE(X.rows() == d.Y.rows());
    REQUIRE(X.cols() == e->latent_dim());
    CHECK(X.allFinite());
    manitrack::StateArchive ar;
    e->save(ar);
    auto back = registry.create<manitrack::Embedder>(name, {});
    back->load(ar);
    manitrack::StateArchive ar2;
    back->save(ar2);
    CHECK(ar2.entries().size() == ar.entries().size());
    if (e->can_transform()) CHECK((back->transform(d.Y) - e->transform(d.Y)).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("regressors load through the registry and predict identically after save/load") {
  PluginRegistry registry(build_tree_only());
  const CurveData d = curve(600);  // rbf_regression's default uses 300 k-means centres
  Eigen::MatrixXd Xq(50, 2);
  for (int i = 0; i < 50; ++i) Xq.row(i) << 1.1 * std::cos(0.37 * i), 0.9 * std::sin(0.37 * i);
  for (const std::string name : {"nadaraya_watson", "rbf_regression"}) {
    INFO(name);
    auto r = registry.create<manitrack::Regressor>(name, {});
    r->fit(d.X, d.Z);
    Eigen::MatrixXd p = r->predict(Xq);
    REQUIRE(p.rows() == 50);
    REQUIRE(p.cols() == 3);
    CHECK(p.allFinite());
    // A fitted map reproduces the training targets far better than their spread.
    Eigen::MatrixXd fit = r->predict(d.X);
    double rms = std::sqrt((fit - d.Z).squaredNorm() / d.Z.size());
    CHECK(rms < 0.2);
    manitrack::StateArchive ar;
    r->save(ar);
    auto back = registry.create<manitrack::Regressor>(name, {});
    back->load(ar);
    CHECK((back->predict(Xq) - p).cwiseAbs().maxCoeff() == 0.0);
  }
}

TEST_CASE("the prior and the dynamics load through the registry and round-trip") {
  PluginRegistry registry(build_tree_only());
  const CurveData d = curve(300);
  auto kde = registry.create<manitrack::Prior>("gaussian_kde", {});
  kde->fit(d.X);
  Eigen::MatrixXd q(3, 2);
  q << 1.0, 0.0,   // on the curve
      0.0, 0.0,    // its empty centre
      5.0, 5.0;    // far away
  Eigen::VectorXd lp = kde->log_density(q);
  CHECK(lp(0) > lp(1));
  CHECK(lp(1) > lp(2));
  manitrack::StateArchive ar;
  kde->save(ar);
  auto kde2 = registry.create<manitrack::Prior>("gaussian_kde", {});
  kde2->load(ar);
  CHECK((kde2->log_density(q) - lp).cwiseAbs().maxCoeff() == 0.0);

  auto rw = registry.create<manitrack::Dynamics>("random_walk", {});
  rw->fit(d.X, d.starts);
  manitrack::StateArchive ar_rw;
  rw->save(ar_rw);
  auto rw2 = registry.create<manitrack::Dynamics>("random_walk", {});
  rw2->load(ar_rw);
  Eigen::MatrixXd a = d.X.topRows(20), b = a;
  manitrack::Rng g1(7), g2(7);
  rw->propagate(g1, a);
  rw2->propagate(g2, b);
  CHECK((a - b).cwiseAbs().maxCoeff() == 0.0);   // same state, same seed, same step
  CHECK((a - d.X.topRows(20)).cwiseAbs().maxCoeff() > 0.0);
}

TEST_CASE("asking for a shipped plugin as the wrong kind is refused") {
  PluginRegistry registry(build_tree_only());
  CHECK_THROWS_WITH(registry.create<manitrack::Regressor>("gaussian_kde", {}),
                    Catch::Contains("gaussian_kde") && Catch::Contains("prior"));
}
