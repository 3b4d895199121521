// The regression plugins on a real embedding (issue 4, point 7: "report the accuracy cost
// against the exact sum on real data"). One Bandai dataset-2 activity, all 7 styles,
// takes 001-005 train, take 006 is held out:
//   poses Y (62-D encoding) -> Laplacian Eigenmaps (2-D, plugin defaults plus
//   temporal_exclusion = 5) -> X; Nadaraya-Watson X -> Y and X -> S (12 pitch/roll).
// Prints the LOO bandwidths, the evaluation modes' error against the exact sum at
// particle-like queries (training latents plus a random-walk step of 0.1 latent sd), and
// the direct 12-D sensors -> pose regression on the held-out take.
//
//   ninja -C build-h4 regression_real_study && build-h4/bench/regression_real_study [activity [--exact-loo] [le_param=value]...]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <limits>
#include <map>
#include <random>
#include <string>

#include "laplacian_eigenmaps/laplacian_eigenmaps.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "nadaraya_watson/nadaraya_watson.hpp"

using manitrack::plugins::NadarayaWatson;

namespace {

template <class Plugin>
Plugin make(const std::map<std::string, std::string>& overrides) {
  return Plugin(manitrack::resolve_parameters(Plugin::parameters(), overrides, "[real study]"));
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Stacked {
  Eigen::MatrixXd Y, S;
  std::vector<Eigen::Index> starts;
};

Stacked stack(const std::vector<manitrack::data::Recording>& recs) {
  Eigen::Index n = 0;
  for (const auto& r : recs) n += r.poses.rows();
  Stacked s{Eigen::MatrixXd(n, recs[0].poses.cols()), Eigen::MatrixXd(n, recs[0].sensors.cols()), {}};
  Eigen::Index at = 0;
  for (const auto& r : recs) {
    s.starts.push_back(at);
    s.Y.middleRows(at, r.poses.rows()) = r.poses;
    s.S.middleRows(at, r.poses.rows()) = r.sensors;
    at += r.poses.rows();
  }
  return s;
}

// Errors of `mode` against exact evaluation at Q, relative to the target range.
void compare(const char* label, const NadarayaWatson& tuned, const Eigen::MatrixXd& Q, double range) {
  manitrack::StateArchive archive;
  tuned.save(archive);
  NadarayaWatson exact = make<NadarayaWatson>({{"evaluation", "exact"}});
  exact.load(archive);
  const Eigen::MatrixXd ref = exact.predict(Q);
  for (const char* mode : {"truncated", "grid"}) {
    NadarayaWatson nw = make<NadarayaWatson>({{"evaluation", mode}});
    nw.load(archive);
    Eigen::MatrixXd out(Q.rows(), ref.cols());
    double ms = 1e30;
    for (int round = 0; round < 5; ++round) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int r = 0; r < 10; ++r) nw.predict(Q, out);
      ms = std::min(ms, 1e3 * seconds_since(t0) / 10);
    }
    const Eigen::ArrayXXd err = (out - ref).array().abs() / range;
    std::printf("  %-6s %-10s max err %.2e  RMS err %.2e  (range %.3f)  %.3f ms per %ld queries  grid nodes %ld (%.2f per h)\n",
                label, mode, err.maxCoeff(), std::sqrt(err.square().mean()), range, ms, static_cast<long>(Q.rows()),
                static_cast<long>(nw.fit_summary().grid_nodes), nw.fit_summary().grid_nodes_per_bandwidth);
  }
}

}  // namespace

int main(int argc, char** argv) {
  const std::string activity = argc > 1 ? argv[1] : "wave-right-hand";
  try {
    const std::string dir = manitrack::data::data_root() + "/bandai-namco/dataset-2/data/";
    std::vector<manitrack::data::MotionFile> train_files, test_files;
    for (const char* style : {"active", "elderly", "exhausted", "feminine", "masculine", "normal", "youthful"})
      for (int take = 1; take <= 6; ++take) {
        const std::string path = dir + "dataset-2_" + activity + "_" + style + "_00" + std::to_string(take) + ".bvh";
        (take <= 5 ? train_files : test_files).push_back(manitrack::data::load_motion_file(path));
      }
    std::vector<manitrack::data::MotionFile> files = train_files;
    files.insert(files.end(), test_files.begin(), test_files.end());
    std::vector<std::size_t> fit_on(train_files.size());
    for (std::size_t i = 0; i < fit_on.size(); ++i) fit_on[i] = i;
    const auto recs = manitrack::data::make_recordings(files, manitrack::data::FoldOptions{}, fit_on);
    const std::vector<manitrack::data::Recording> train_recs(recs.begin(), recs.begin() + static_cast<long>(train_files.size()));
    const std::vector<manitrack::data::Recording> test_recs(recs.begin() + static_cast<long>(train_files.size()), recs.end());
    const Stacked train = stack(train_recs), test = stack(test_recs);
    std::printf("%s: %ld training frames (%zu recordings), %ld held-out frames, d_y = %ld, d_s = %ld\n", activity.c_str(),
                static_cast<long>(train.Y.rows()), train_recs.size(), static_cast<long>(test.Y.rows()),
                static_cast<long>(train.Y.cols()), static_cast<long>(train.S.cols()));

    // Laplacian Eigenmaps parameters: temporal_exclusion = 5, overridden by key=value args.
    std::map<std::string, std::string> le_params{{"temporal_exclusion", "5"}};
    for (int i = 2; i < argc; ++i) {
      const std::string arg = argv[i];
      const auto eq = arg.find('=');
      if (eq != std::string::npos) le_params[arg.substr(0, eq)] = arg.substr(eq + 1);
    }
    auto le = make<manitrack::plugins::LaplacianEigenmaps>(le_params);
    auto t0 = std::chrono::steady_clock::now();
    const Eigen::MatrixXd X = le.fit_transform(train.Y, train.starts);
    std::printf("Laplacian Eigenmaps: %.1f s\n", seconds_since(t0));
    {
      // How the latent points are spread: nearest-neighbour distances (brute force) in
      // units of the latent sd (1 by the embedder's unit_variance normalisation).
      std::vector<double> nn(static_cast<std::size_t>(X.rows()));
      for (Eigen::Index i = 0; i < X.rows(); ++i) {
        double best = std::numeric_limits<double>::infinity();
        for (Eigen::Index j = 0; j < X.rows(); ++j)
          if (j != i) best = std::min(best, (X.row(i) - X.row(j)).squaredNorm());
        nn[static_cast<std::size_t>(i)] = std::sqrt(best);
      }
      std::sort(nn.begin(), nn.end());
      auto q = [&](double f) { return nn[static_cast<std::size_t>(f * static_cast<double>(nn.size() - 1))]; };
      std::printf("latent nearest-neighbour distance: 10%% %.2e, median %.2e, 90%% %.2e, max %.2e\n", q(0.1), q(0.5),
                  q(0.9), q(1.0));
    }

    std::mt19937_64 rng(3);
    std::uniform_int_distribution<Eigen::Index> pick(0, X.rows() - 1);
    std::normal_distribution<double> step(0.0, 0.1);
    Eigen::MatrixXd Q(400, 2);
    for (Eigen::Index i = 0; i < Q.rows(); ++i) Q.row(i) = X.row(pick(rng)) + Eigen::RowVector2d(step(rng), step(rng));

    bool exact_loo = false;
    for (int i = 2; i < argc; ++i) exact_loo = exact_loo || std::string(argv[i]) == "--exact-loo";
    for (const auto& [label, Z] : {std::pair<const char*, const Eigen::MatrixXd*>{"x->y", &train.Y}, {"x->s", &train.S}}) {
      for (const char* window : {"0", "10"}) {
        NadarayaWatson nw = make<NadarayaWatson>({{"loo_exclude_window", window}});
        t0 = std::chrono::steady_clock::now();
        nw.fit(X, *Z);
        const auto& s = nw.fit_summary();
        std::printf("NW %s, loo_exclude_window %s: LOO h = (%.4g, %.4g) [Scott (%.4f, %.4f)]%s, CV %.5f, %d evaluations, fit %.2f s\n",
                    label, window, nw.bandwidth()(0), nw.bandwidth()(1), s.start_bandwidth(0), s.start_bandwidth(1),
                    s.loo_at_lower_bound ? " AT THE LOWER BOUND" : "", s.loo_error, s.evaluations, seconds_since(t0));
        compare(label, nw, Q, Z->maxCoeff() - Z->minCoeff());
        if (!exact_loo || window[0] != '0') continue;
        // The exact LOO over every row, against the subsampled-truncated default.
        NadarayaWatson exact = make<NadarayaWatson>({{"evaluation", "exact"}, {"loo_max_points", "0"}});
        t0 = std::chrono::steady_clock::now();
        exact.fit(X, *Z);
        std::vector<Eigen::Index> all(static_cast<std::size_t>(X.rows()));
        for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<Eigen::Index>(i);
        const double cv_fast = exact.loo_error(nw.bandwidth(), all, false);
        std::printf("  exact LOO (all rows, dense): h = (%.4g, %.4g), CV %.5f (%.1f s); default's h scores %.5f exactly (+%.3f%%)\n",
                    exact.bandwidth()(0), exact.bandwidth()(1), exact.fit_summary().loo_error, seconds_since(t0), cv_fast,
                    100.0 * (cv_fast / exact.fit_summary().loo_error - 1.0));
      }
    }

    // Direct regression sensors -> pose (the baseline's shape), held-out take 006.
    for (const char* window : {"0", "10"}) {
      NadarayaWatson direct = make<NadarayaWatson>({{"loo_exclude_window", window}});
      t0 = std::chrono::steady_clock::now();
      direct.fit(train.S, train.Y);
      const double fit_s = seconds_since(t0);
      t0 = std::chrono::steady_clock::now();
      const Eigen::MatrixXd pred = direct.predict(test.S);
      const double pred_s = seconds_since(t0);
      const double rmse = std::sqrt((pred - test.Y).array().square().mean());
      std::printf("NW s->y (12-D), loo_exclude_window %s: fit %.1f s (%d evaluations, LOO CV %.5f, mean h %.3g), predict %ld "
                  "held-out rows %.1f ms (%.1f us/row), RMSE %.4f rad per pose coordinate\n",
                  window, fit_s, direct.fit_summary().evaluations, direct.fit_summary().loo_error, direct.bandwidth().mean(),
                  static_cast<long>(test.S.rows()), 1e3 * pred_s, 1e6 * pred_s / static_cast<double>(test.S.rows()), rmse);
    }
  } catch (const manitrack::Error& e) {
    std::fprintf(stderr, "regression_real_study: %s\n", e.what());
    return 1;
  }
  return 0;
}
