#include <algorithm>
#include <cstdio>
#include <fstream>

#include <catch2/catch.hpp>

#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"
#include "manitrack/sdk/error.hpp"
#include "embedding_support.hpp"

using manitrack::Error;
using manitrack::plugins::LaplacianEigenmaps;
using test_support::correlation;
using test_support::noisy_curve;
using test_support::params;

namespace {

Eigen::VectorXd ranks(const Eigen::VectorXd& v) {
  std::vector<Eigen::Index> order(static_cast<std::size_t>(v.size()));
  for (Eigen::Index i = 0; i < v.size(); ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](Eigen::Index a, Eigen::Index b) { return v[a] < v[b]; });
  Eigen::VectorXd r(v.size());
  for (Eigen::Index i = 0; i < v.size(); ++i) r[order[i]] = static_cast<double>(i);
  return r;
}

// Two copies of a curve, the second shifted far away: two graph components.
Eigen::MatrixXd two_clusters(Eigen::Index n_each) {
  Eigen::MatrixXd a = noisy_curve(n_each, 10, 0.01, 3);
  Eigen::MatrixXd Y(2 * n_each, 10);
  Y.topRows(n_each) = a;
  Y.bottomRows(n_each) = noisy_curve(n_each, 10, 0.01, 4).array() + 50.0;
  return Y;
}

}  // namespace

TEST_CASE("laplacian_eigenmaps declares every parameter with a valid default and a doc") {
  for (const auto& spec : LaplacianEigenmaps::parameters()) {
    INFO(spec.name);
    CHECK(manitrack::check_value(spec, spec.default_value).empty());
    CHECK(!spec.doc.empty());
  }
  LaplacianEigenmaps le(params<LaplacianEigenmaps>());
  CHECK(le.latent_dim() == 2);
  CHECK(!le.can_transform());
}

TEST_CASE("laplacian_eigenmaps agrees with scikit-learn spectral_embedding on the same affinity") {
  const Eigen::MatrixXd Y = noisy_curve(400, 60, 0.05, 1);
  LaplacianEigenmaps le(params<LaplacianEigenmaps>({{"k", "8"}, {"d_x", "3"}}));
  const Eigen::MatrixXd X = le.fit_transform(Y, {0});
  REQUIRE(X.rows() == 400);
  REQUIRE(X.cols() == 3);

  const auto W = le.affinity();
  const auto in = test_support::temp_path("le_affinity.txt");
  const auto out = test_support::temp_path("le_embedding.txt");
  {
    std::ofstream f(in);
    f.precision(17);
    f << W.rows() << " " << W.nonZeros() << "\n";
    for (int c = 0; c < W.outerSize(); ++c)
      for (Eigen::SparseMatrix<double>::InnerIterator it(W, c); it; ++it)
        f << it.row() << " " << it.col() << " " << it.value() << "\n";
  }
  // Fails (not skips) when /usr/bin/python3, scipy or scikit-learn is missing.
  REQUIRE(test_support::run_oracle("le_oracle.py", in.string() + " 3 " + out.string()) == 0);
  const Eigen::MatrixXd Xs = test_support::read_matrix(out, 3);
  std::remove(in.c_str());
  std::remove(out.c_str());
  REQUIRE(Xs.rows() == 400);
  for (Eigen::Index c = 0; c < 3; ++c) {
    const double r = correlation(X.col(c), Xs.col(c));
    INFO("dimension " << c << ": 1 - abs(correlation with scikit-learn) = " << 1.0 - std::abs(r));
    CHECK(std::abs(r) > 0.99);
  }
}

TEST_CASE("laplacian_eigenmaps recovers the order along a 60-D curve and normalises deterministically") {
  Eigen::VectorXd s;
  const Eigen::MatrixXd Y = noisy_curve(600, 60, 0.05, 2, &s);
  LaplacianEigenmaps le(params<LaplacianEigenmaps>());
  const Eigen::MatrixXd X = le.fit_transform(Y, {0});
  // The first non-trivial eigenvector of a chain is monotone along it.
  CHECK(std::abs(correlation(ranks(X.col(0)), ranks(s))) > 0.99);
  for (Eigen::Index c = 0; c < 2; ++c) {
    CHECK(std::abs(X.col(c).mean()) < 1e-12);
    CHECK(X.col(c).squaredNorm() / 600.0 == Approx(1.0).epsilon(1e-12));
    CHECK(X.col(c).maxCoeff() >= -X.col(c).minCoeff());  // sign rule: largest |entry| positive
  }
  CHECK(le.eigenvalues()[0] > 0);
  CHECK(le.eigenvalues()[0] < le.eigenvalues()[1]);
  CHECK(le.heat_t() > 0);
  CHECK(le.fit_report().find("graph is connected") != std::string::npos);

  // Same data, same result: the fit is deterministic.
  LaplacianEigenmaps again(params<LaplacianEigenmaps>());
  CHECK(again.fit_transform(Y, {0}) == X);
}

TEST_CASE("laplacian_eigenmaps degree normalisation gives D-orthonormal generalised eigenvectors") {
  const Eigen::MatrixXd Y = noisy_curve(300, 20, 0.05, 11);
  LaplacianEigenmaps le(params<LaplacianEigenmaps>({{"normalisation", "degree"}}));
  const Eigen::MatrixXd V = le.fit_transform(Y, {0});
  const auto& W = le.affinity();
  const Eigen::VectorXd degree = W * Eigen::VectorXd::Ones(W.cols());
  const Eigen::MatrixXd gram = V.transpose() * degree.asDiagonal() * V;
  CHECK((gram - Eigen::MatrixXd::Identity(2, 2)).cwiseAbs().maxCoeff() < 1e-8);
  // v is orthogonal to the constant (trivial) eigenvector in the D inner product ...
  CHECK(std::abs(degree.dot(V.col(0))) < 1e-8);
  // ... and solves L v = lambda D v.
  for (Eigen::Index c = 0; c < 2; ++c) {
    const Eigen::VectorXd Lv = degree.cwiseProduct(V.col(c)) - W * V.col(c);
    CHECK((Lv - le.eigenvalues()[c] * degree.cwiseProduct(V.col(c))).norm() < 1e-8 * Lv.norm() + 1e-12);
  }
}

TEST_CASE("laplacian_eigenmaps lanczos and shift-invert solvers give the same embedding") {
  const Eigen::MatrixXd Y = noisy_curve(300, 20, 0.05, 5);
  LaplacianEigenmaps a(params<LaplacianEigenmaps>());
  LaplacianEigenmaps b(params<LaplacianEigenmaps>({{"eigensolver", "lanczos"}}));
  const Eigen::MatrixXd Xa = a.fit_transform(Y, {0});
  const Eigen::MatrixXd Xb = b.fit_transform(Y, {0});
  for (Eigen::Index c = 0; c < 2; ++c) CHECK(correlation(Xa.col(c), Xb.col(c)) > 0.9999);
  CHECK(a.eigenvalues()[0] == Approx(b.eigenvalues()[0]).epsilon(1e-6));
}

TEST_CASE("laplacian_eigenmaps handles a disconnected graph as the connect parameter says") {
  const Eigen::MatrixXd Y = two_clusters(150);
  LaplacianEigenmaps strict(params<LaplacianEigenmaps>({{"connect", "error"}}));
  CHECK_THROWS_WITH(strict.fit_transform(Y, {0, 150}), Catch::Contains("2 components"));

  LaplacianEigenmaps join(params<LaplacianEigenmaps>({{"connect", "join"}}));
  const Eigen::MatrixXd X = join.fit_transform(Y, {0, 150});
  CHECK(join.fit_report().find("joined with 1 edge (") != std::string::npos);
  CHECK(X.allFinite());
  // With one weak bridge the first coordinate separates the two clusters.
  CHECK((X.col(0).head(150).array() * X.col(0).tail(150).mean() < 0).all());

  LaplacianEigenmaps grow(params<LaplacianEigenmaps>({{"connect", "grow"}, {"k", "5"}}));
  grow.fit_transform(Y, {0, 150});
  CHECK(grow.fit_report().find("growing k") != std::string::npos);
  CHECK(grow.fit_report().find("graph is connected") != std::string::npos);
}

TEST_CASE("laplacian_eigenmaps connect = bridge glues offset copies of one motion along matching poses") {
  // Two "styles" of one motion: the same curve, the second offset along one pose
  // dimension (a posture difference), far enough that no kNN edge crosses.
  Eigen::VectorXd s;
  const Eigen::MatrixXd a = noisy_curve(200, 10, 0.01, 3, &s);
  Eigen::MatrixXd Y(400, 10);
  Y.topRows(200) = a;
  Y.bottomRows(200) = a;
  Y.bottomRows(200).col(0).array() += 1.0;
  LaplacianEigenmaps join(params<LaplacianEigenmaps>({{"connect", "join"}}));
  LaplacianEigenmaps bridge(params<LaplacianEigenmaps>({{"connect", "bridge"}}));
  const Eigen::MatrixXd Xj = join.fit_transform(Y, {0, 200});
  const Eigen::MatrixXd Xb = bridge.fit_transform(Y, {0, 200});
  CHECK(bridge.fit_report().find("bridged with") != std::string::npos);
  CHECK(bridge.fit_report().find("graph is connected") == std::string::npos);
  // join: the first coordinate only says which copy; bridge: it follows the motion in
  // both copies alike.
  CHECK(std::abs(Xj.col(0).head(200).mean() - Xj.col(0).tail(200).mean()) > 1.5);
  INFO(join.fit_report() << "\n" << bridge.fit_report());
  INFO("copy means " << Xb.col(0).head(200).mean() << " " << Xb.col(0).tail(200).mean() << ", corr "
       << correlation(Xb.col(0).head(200), Xb.col(0).tail(200)));
  CHECK(std::abs(Xb.col(0).head(200).mean() - Xb.col(0).tail(200).mean()) < 0.2);
  CHECK(correlation(Xb.col(0).head(200), Xb.col(0).tail(200)) > 0.95);
  CHECK(std::abs(correlation(ranks(Xb.col(0).head(200)), ranks(s))) > 0.95);
  CHECK(bridge.eigenvalues()[0] > 100 * join.eigenvalues()[0]);
}

TEST_CASE("laplacian_eigenmaps temporal_exclusion removes edges between nearby frames of one recording") {
  const Eigen::MatrixXd Y = noisy_curve(300, 10, 0.01, 6);
  const std::vector<Eigen::Index> starts{0, 100, 200};
  LaplacianEigenmaps le(params<LaplacianEigenmaps>({{"temporal_exclusion", "3"}, {"k", "6"}}));
  le.fit_transform(Y, starts);
  const auto& W = le.affinity();
  int cross_recording = 0;
  for (int c = 0; c < W.outerSize(); ++c)
    for (Eigen::SparseMatrix<double>::InnerIterator it(W, c); it; ++it) {
      const auto a = it.row(), b = it.col();
      const bool same = (a / 100) == (b / 100);  // recordings are 100 rows each
      if (same) CHECK(std::abs(a - b) > 3);
      cross_recording += same ? 0 : 1;
    }
  CHECK(cross_recording > 0);
}

TEST_CASE("laplacian_eigenmaps subsample embeds every row and matches the full graph") {
  Eigen::VectorXd s;
  const Eigen::MatrixXd Y = noisy_curve(900, 30, 0.02, 7, &s);
  LaplacianEigenmaps full(params<LaplacianEigenmaps>());
  LaplacianEigenmaps sub(params<LaplacianEigenmaps>({{"subsample", "3"}}));
  const Eigen::MatrixXd Xf = full.fit_transform(Y, {0, 450});
  const Eigen::MatrixXd Xs = sub.fit_transform(Y, {0, 450});
  REQUIRE(Xs.rows() == 900);
  CHECK(sub.graph_rows().size() == 300);
  CHECK(sub.affinity().rows() == 300);
  CHECK(std::abs(correlation(Xf.col(0), Xs.col(0))) > 0.99);
  CHECK(sub.fit_report().find("600 skipped rows interpolated") != std::string::npos);
}

TEST_CASE("laplacian_eigenmaps works at the smallest allowed sizes and with repeated poses") {
  LaplacianEigenmaps tiny(params<LaplacianEigenmaps>({{"k", "2"}}));
  const Eigen::MatrixXd X = tiny.fit_transform(noisy_curve(5, 3, 0.01, 12), {0});
  CHECK(X.rows() == 5);
  CHECK(X.allFinite());
  CHECK_THROWS_WITH(tiny.fit_transform(noisy_curve(4, 3, 0.01, 12), {0}), Catch::Contains("d_x = 2 needs at least 5"));
  // A standing pose held for 40 frames (exact duplicates) inside a motion.
  Eigen::MatrixXd Y = noisy_curve(200, 10, 0.02, 13);
  for (Eigen::Index i = 80; i < 120; ++i) Y.row(i) = Y.row(80);
  LaplacianEigenmaps le(params<LaplacianEigenmaps>());
  const Eigen::MatrixXd Xd = le.fit_transform(Y, {0});
  CHECK(Xd.allFinite());
  // Identical poses land together, though not exactly: with 39 tied candidates each copy
  // keeps a different k of them (ties go to the lower index), so their graph rows differ.
  CHECK((Xd.middleRows(80, 40).rowwise() - Xd.row(80)).cwiseAbs().maxCoeff() < 0.01);
}

TEST_CASE("laplacian_eigenmaps save/load round trip restores the embedding bit-exactly") {
  const Eigen::MatrixXd Y = noisy_curve(200, 12, 0.05, 8);
  LaplacianEigenmaps le(params<LaplacianEigenmaps>());
  const Eigen::MatrixXd X = le.fit_transform(Y, {0});
  manitrack::StateArchive ar;
  le.save(ar);
  LaplacianEigenmaps loaded(params<LaplacianEigenmaps>());
  loaded.load(ar);
  CHECK(loaded.embedding() == X);
  CHECK(loaded.eigenvalues() == le.eigenvalues());
  CHECK(loaded.heat_t() == le.heat_t());
  CHECK(loaded.fit_report() == le.fit_report());

  LaplacianEigenmaps other_dim(params<LaplacianEigenmaps>({{"d_x", "3"}}));
  CHECK_THROWS_AS(other_dim.load(ar), Error);
  ar.state_version = 99;
  CHECK_THROWS_WITH(loaded.load(ar), Catch::Contains("format version 99"));
}

TEST_CASE("laplacian_eigenmaps rejects bad parameters and bad fit data with clear errors") {
  CHECK_THROWS_WITH(LaplacianEigenmaps(params<LaplacianEigenmaps>({{"k", "0"}})), Catch::Contains("'k'"));
  CHECK_THROWS_WITH(LaplacianEigenmaps(params<LaplacianEigenmaps>({{"t", "-1"}})), Catch::Contains("'t'"));
  CHECK_THROWS_WITH(LaplacianEigenmaps(params<LaplacianEigenmaps>({{"subsample", "0"}})),
                    Catch::Contains("subsample"));

  LaplacianEigenmaps le(params<LaplacianEigenmaps>());
  CHECK_THROWS_WITH(le.embedding(), Catch::Contains("before fit_transform"));
  manitrack::StateArchive empty;
  CHECK_THROWS_AS(le.save(empty), Error);

  CHECK_THROWS_WITH(le.fit_transform(noisy_curve(8, 5, 0.1, 1), {0}), Catch::Contains("k = 10 needs at least 11"));
  Eigen::MatrixXd Y = noisy_curve(50, 5, 0.1, 1);
  Y(7, 2) = std::nan("");
  CHECK_THROWS_WITH(le.fit_transform(Y, {0}), Catch::Contains("row 7, column 2"));
  Y(7, 2) = 0;
  CHECK_THROWS_WITH(le.fit_transform(Y, {}), Catch::Contains("sequence_starts"));
  CHECK_THROWS_WITH(le.fit_transform(Y, {0, 60}), Catch::Contains("sequence_starts"));
  CHECK_THROWS_WITH(le.fit_transform(Y, {0, 20, 10}), Catch::Contains("strictly increasing"));
  CHECK_THROWS_WITH(le.fit_transform(Eigen::MatrixXd::Ones(50, 4), {0}), Catch::Contains("duplicates"));
  // Every neighbour candidate excluded: 12 rows, +-11 frames.
  LaplacianEigenmaps excl(params<LaplacianEigenmaps>({{"k", "2"}, {"temporal_exclusion", "11"}}));
  CHECK_THROWS_WITH(excl.fit_transform(noisy_curve(12, 3, 0.1, 1), {0}), Catch::Contains("temporal_exclusion"));
}
