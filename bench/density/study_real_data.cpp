// Real-data study (not a unit test, needs ../shared/data): Laplacian Eigenmaps on the
// Bandai Namco dataset-2 poses of one activity (all 7 styles, takes 001-005, the
// leave-one-take-out training set of take 6), then the Gaussian KDE prior on that
// embedding: grid vs exact log density (400 prior samples + 200 uniform points in the
// bounding box) and the batch timings. Also prints, per latent column, the between-style
// share of its variance (eta^2): 1 means the coordinate only tells the styles apart.
// `centre` (experiment) subtracts each recording's mean pose before the embedding.
//
//   build-h3/bench/study_real_data [activity=walk] [temporal_exclusion=0] [k=10] [subsample=1]
//                                  [connect=join] [centre]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <cstdio>
#include <string>
#include <vector>

#include "gaussian_kde/gaussian_kde.hpp"
#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/sdk/error.hpp"

using manitrack::plugins::GaussianKde;
using manitrack::plugins::LaplacianEigenmaps;
using Clock = std::chrono::steady_clock;

namespace {

double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// Median of `reps` timings of one log_density batch, in microseconds.
double batch_us(const GaussianKde& kde, const Eigen::MatrixXd& Q, int reps) {
  Eigen::VectorXd out(Q.rows());
  std::vector<double> t;
  for (int r = 0; r < reps; ++r) {
    const auto t0 = Clock::now();
    kde.log_density(Q, out);
    t.push_back(seconds_since(t0) * 1e6);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

}  // namespace

int main(int argc, char** argv) try {
  const std::string activity = argc > 1 ? argv[1] : "walk";
  const std::string exclusion = argc > 2 ? argv[2] : "0";
  const std::string k = argc > 3 ? argv[3] : "10";
  const std::string subsample = argc > 4 ? argv[4] : "1";
  const std::string connect = argc > 5 ? argv[5] : "join";
  const bool centre = argc > 6 && std::string(argv[6]) == "centre";
  const std::string dir = manitrack::data::data_root() + "/bandai-namco/dataset-2/data/";
  std::vector<manitrack::data::MotionFile> files;
  for (const char* style : {"active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"})
    for (int take = 1; take <= 5; ++take) {
      char name[256];
      std::snprintf(name, sizeof name, "dataset-2_%s_%s_%03d.bvh", activity.c_str(), style, take);
      files.push_back(manitrack::data::load_motion_file(dir + name));
    }
  const auto recordings = manitrack::data::make_recordings(files, manitrack::data::FoldOptions{});
  Eigen::Index n = 0;
  for (const auto& r : recordings) n += r.poses.rows();
  Eigen::MatrixXd Y(n, recordings.front().poses.cols());
  std::vector<Eigen::Index> starts;
  n = 0;
  for (const auto& r : recordings) {
    starts.push_back(n);
    Y.middleRows(n, r.poses.rows()) = r.poses;
    n += r.poses.rows();
  }
  std::printf("%s: %ld poses x %ld dims in %zu recordings\n", activity.c_str(), static_cast<long>(Y.rows()),
              static_cast<long>(Y.cols()), starts.size());

  LaplacianEigenmaps le(manitrack::resolve_parameters(LaplacianEigenmaps::parameters(),
                                                      {{"temporal_exclusion", exclusion}, {"k", k}, {"subsample", subsample}, {"connect", connect}},
                                                      "[study]"));
  if (centre) {  // experiment: remove each recording's mean pose before embedding
    for (std::size_t r = 0; r < starts.size(); ++r) {
      const Eigen::Index end = r + 1 < starts.size() ? starts[r + 1] : Y.rows();
      auto block = Y.middleRows(starts[r], end - starts[r]);
      const Eigen::RowVectorXd mu = block.colwise().mean();
      block.rowwise() -= mu;
    }
  }
  auto t0 = Clock::now();
  const std::clock_t c0 = std::clock();
  const Eigen::MatrixXd X = le.fit_transform(Y, starts);
  std::printf("laplacian_eigenmaps fit %.2f s wall, %.2f s CPU\n%s\n", seconds_since(t0),
              static_cast<double>(std::clock() - c0) / CLOCKS_PER_SEC, le.fit_report().c_str());
  // How much of each latent coordinate is just "which style": the between-style share of
  // its variance (eta^2; 1 = the coordinate only separates styles, 0 = styles overlap).
  // Recordings are style-major, 5 takes per style.
  for (Eigen::Index c = 0; c < X.cols(); ++c) {
    Eigen::VectorXd sum = Eigen::VectorXd::Zero(7), count = Eigen::VectorXd::Zero(7);
    for (std::size_t r = 0; r < starts.size(); ++r) {
      const Eigen::Index end = r + 1 < starts.size() ? starts[r + 1] : X.rows();
      sum[static_cast<Eigen::Index>(r / 5)] += X.col(c).segment(starts[r], end - starts[r]).sum();
      count[static_cast<Eigen::Index>(r / 5)] += static_cast<double>(end - starts[r]);
    }
    const double mean = X.col(c).mean();
    double between = 0;
    for (int g = 0; g < 7; ++g) between += count[g] * std::pow(sum[g] / count[g] - mean, 2);
    const double total = (X.col(c).array() - mean).square().sum();
    // Temporal smoothness: mean squared frame-to-frame step within recordings over the
    // column's variance (0 = moves slowly along the manifold; ~2 = unrelated to time).
    double step2 = 0;
    Eigen::Index pairs = 0;
    for (std::size_t r = 0; r < starts.size(); ++r) {
      const Eigen::Index end = r + 1 < starts.size() ? starts[r + 1] : X.rows();
      for (Eigen::Index i = starts[r]; i + 1 < end; ++i, ++pairs) step2 += std::pow(X(i + 1, c) - X(i, c), 2);
    }
    std::printf("latent column %ld: between-style share of variance eta^2 = %.3f, mean squared step / variance "
                "= %.4f\n",
                static_cast<long>(c), between / total, step2 / static_cast<double>(pairs) / (total / X.rows()));
  }

  for (const char* rule : {"scott", "loo"}) {
    for (const char* res : {"2", "4", "8"}) try {
      GaussianKde grid(manitrack::resolve_parameters(GaussianKde::parameters(),
                                                     {{"rule", rule}, {"grid_resolution", res}}, "[study]"));
      t0 = Clock::now();
      grid.fit(X);
      const double fit_s = seconds_since(t0);
      Eigen::MatrixXd Q(600, 2);
      manitrack::Rng rng(1);
      grid.sample(rng, Q.topRows(400));
      std::uniform_real_distribution<double> ux(X.col(0).minCoeff(), X.col(0).maxCoeff()),
          uy(X.col(1).minCoeff(), X.col(1).maxCoeff());
      for (Eigen::Index i = 400; i < 600; ++i) Q.row(i) << ux(rng), uy(rng);
      Eigen::VectorXd exact(600);
      grid.log_density_exact(Q, exact);
      const Eigen::ArrayXd err = (grid.log_density(Q) - exact).array().abs();
      GaussianKde ex(manitrack::resolve_parameters(GaussianKde::parameters(),
                                                   {{"rule", rule}, {"evaluation", "exact"}}, "[study]"));
      ex.fit(X);
      const Eigen::MatrixXd Q400 = Q.topRows(400);
      std::printf("kde rule %-5s factor %.4f res %s: %ld grid nodes, fit %.3f s; |log p grid - exact| on prior "
                  "samples max %.2e mean %.2e, on uniform points max %.2e mean %.2e; 400-query batch: grid %.1f us, "
                  "exact %.0f us\n",
                  rule, grid.factor(), res, static_cast<long>(grid.grid_nodes()), fit_s, err.head(400).maxCoeff(),
                  err.head(400).mean(), err.tail(200).maxCoeff(), err.tail(200).mean(), batch_us(grid, Q400, 51),
                  batch_us(ex, Q400, 5));
    } catch (const manitrack::Error& e) {
      std::printf("kde rule %-5s res %s: %s\n", rule, res, e.what());
      break;
    }
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "study_real_data: %s\n", e.what());
  return 1;
}
