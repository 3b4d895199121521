// Run by run_example.cmake with MANITRACK_EXAMPLE_PLUGIN_DIR set to the out-of-tree build
// of sdk/examples/pca_embedder: loads example_pca through the registry and checks that it
// computes PCA (against an independent SVD here).
#include <cstdlib>

#include <Eigen/SVD>
#include <catch2/catch.hpp>

#include "manitrack/engine/registry.hpp"

TEST_CASE("the out-of-tree example_pca loads through the registry and embeds") {
  const char* dir = std::getenv("MANITRACK_EXAMPLE_PLUGIN_DIR");
  REQUIRE(dir != nullptr);
  manitrack::engine::PluginRegistry::Options o;
  o.directories = {dir};
  o.use_environment = o.use_build_tree = o.use_install_prefix = false;
  const manitrack::engine::PluginRegistry registry(o);
  INFO(registry.report());
  REQUIRE(registry.broken().empty());
  const auto& info = registry.info("example_pca");
  CHECK(info.kind == manitrack::PluginKind::Embedder);
  CHECK(info.version == "1.0.0");

  // Poses on a tilted 2-D plane in 6-D with distinct spreads, plus small noise.
  manitrack::Rng rng(7);
  std::normal_distribution<double> normal;
  const Eigen::Index n = 300;
  Eigen::MatrixXd latent(n, 2), basis(2, 6), Y(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) latent.row(i) << 3.0 * normal(rng), 1.0 * normal(rng);
  for (Eigen::Index i = 0; i < basis.size(); ++i) basis.data()[i] = normal(rng);
  Y = latent * basis;
  for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] += 0.01 * normal(rng) + 5.0;

  auto pca = registry.create<manitrack::Embedder>("example_pca", {{"d_x", "2"}});
  const Eigen::MatrixXd X = pca->fit_transform(Y, {0});
  REQUIRE(X.rows() == n);
  REQUIRE(X.cols() == 2);
  REQUIRE(pca->can_transform());

  // Column variances are the two largest squared singular values of the centred data / (n-1).
  const Eigen::MatrixXd centred = Y.rowwise() - Y.colwise().mean();
  const Eigen::VectorXd s = Eigen::JacobiSVD<Eigen::MatrixXd>(centred).singularValues();
  const Eigen::RowVectorXd variance = (X.rowwise() - X.colwise().mean()).colwise().squaredNorm() / double(n - 1);
  CHECK(variance(0) == Approx(s(0) * s(0) / double(n - 1)).epsilon(1e-9));
  CHECK(variance(1) == Approx(s(1) * s(1) / double(n - 1)).epsilon(1e-9));
  CHECK(std::abs(X.col(0).mean()) < 1e-9);

  // Out-of-sample transform of the training poses reproduces the embedding, also after a
  // save/load into a fresh object.
  CHECK((pca->transform(Y) - X).cwiseAbs().maxCoeff() < 1e-12);
  manitrack::StateArchive archive;
  pca->save(archive);
  auto restored = registry.create<manitrack::Embedder>("example_pca", {{"d_x", "2"}});
  restored->load(archive);
  CHECK((restored->transform(Y) - X).cwiseAbs().maxCoeff() == 0.0);

  auto whitened = registry.create<manitrack::Embedder>("example_pca", {{"whiten", "true"}});
  const Eigen::MatrixXd W = whitened->fit_transform(Y, {0});
  const Eigen::RowVectorXd unit = (W.rowwise() - W.colwise().mean()).colwise().squaredNorm() / double(n - 1);
  CHECK(unit(0) == Approx(1.0));
  CHECK(unit(1) == Approx(1.0));
}
