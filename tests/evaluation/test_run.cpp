// The evaluation pipeline on real data (bandai-10 take 6, every 10th frame for speed):
// an oracle that replays the truth must score exactly 0 error and 100 %, whatever order it
// lists the activities in; the nearest-neighbour baseline must land in a sane range.
// Skipped with a warning when the data directory is absent.
#include <catch2/catch.hpp>

#include <algorithm>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/evaluation/run.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;

namespace {

const data::Fold* small_fold() {
  static const std::unique_ptr<data::Fold> fold = []() -> std::unique_ptr<data::Fold> {
    try {
      data::data_root();
    } catch (const Error&) {
      return nullptr;
    }
    data::FoldOptions options;
    options.frame_step = 10;
    options.noise.enabled = true;
    return std::make_unique<data::Fold>(data::load_fold("bandai-10/take-6", options));
  }();
  return fold.get();
}

// Replays the ground truth of one sequence, reporting activities in reversed order.
class Oracle final : public engine::Estimator {
 public:
  Oracle(const data::TestSequence& seq, std::vector<std::string> fold_activities)
      : seq_(seq), fold_activities_(std::move(fold_activities)) {
    activities_ = fold_activities_;
    std::reverse(activities_.begin(), activities_.end());
  }
  std::string method() const override { return "oracle"; }
  const std::vector<std::string>& activities() const override { return activities_; }
  Eigen::Index sensor_dim() const override { return seq_.frames.sensors.cols(); }
  Eigen::Index pose_dim() const override { return seq_.frames.poses.cols(); }
  void reset(std::uint64_t) override { t_ = 0; }
  void step(const Eigen::Ref<const Eigen::VectorXd>&, engine::FrameEstimate& out) override {
    out.pose = seq_.frames.poses.row(t_).transpose();
    out.activity = static_cast<int>(activities_.size()) - 1 - seq_.activity[t_];
    out.reinitialised = t_ == 0;
    ++t_;
  }
  void save(StateArchive&) const override {}

 private:
  const data::TestSequence& seq_;
  std::vector<std::string> fold_activities_, activities_;
  Eigen::Index t_ = 0;
};

}  // namespace

TEST_CASE("an oracle estimator scores zero error and full classification") {
  const data::Fold* fold = small_fold();
  if (!fold) {
    WARN("bandai-10 data not found (set MANITRACK_DATA); skipped");
    return;
  }
  const Eigen::VectorXd y0 = engine::standing_pose(fold->train).pose;
  const data::TestSequence& seq = fold->test.front();
  Oracle oracle(seq, fold->activities);
  const evaluation::SequenceEstimates est = evaluation::run_sequence(oracle, seq, 1);
  CHECK(est.reinitialised == 1);
  evaluation::Scoreboard board(fold->activities,
                               evaluation::ClassGroups::from(fold->activities, evaluation::default_merged_groups()));
  board.add(evaluation::score_sequence(seq, est, oracle.activities(), fold->activities, y0, evaluation::IdleOptions{}));
  const evaluation::Summary s = board.summary();
  CHECK(s.frames == seq.frames.poses.rows());
  CHECK(s.e_ang == Approx(0.0).margin(1e-6));
  CHECK(s.e_dist == Approx(0.0).margin(1e-3));  // FK of the decoded pose vs the recorded positions
  CHECK(s.class_all == 1.0);
  CHECK(s.class_nonidle == 1.0);
  CHECK(s.nonidle_frames < s.frames);  // every part starts or ends standing: some frames are idle
  CHECK(s.nonidle_frames > s.frames / 2);
}

TEST_CASE("a pose from another frame gives the metric's error, not zero") {
  const data::Fold* fold = small_fold();
  if (!fold) return;
  const data::TestSequence& seq = fold->test.front();
  Oracle oracle(seq, fold->activities);
  evaluation::SequenceEstimates est = evaluation::run_sequence(oracle, seq, 1);
  // Shift every estimate by one (subsampled) frame: errors appear, of a plausible size.
  const Eigen::Index n = est.poses.rows();
  Eigen::MatrixXd shifted = est.poses;
  shifted.bottomRows(n - 1) = est.poses.topRows(n - 1);
  est.poses = shifted;
  const Eigen::VectorXd y0 = engine::standing_pose(fold->train).pose;
  const evaluation::FrameScores f =
      evaluation::score_sequence(seq, est, oracle.activities(), fold->activities, y0, evaluation::IdleOptions{});
  CHECK(f.e_ang.mean() > 1.0);
  CHECK(f.e_ang.mean() < 30.0);
  CHECK(f.e_dist.mean() > 5.0);
  CHECK(f.e_dist.mean() < 200.0);
}

TEST_CASE("nearest_neighbour on a subsampled bandai-10 fold lands in a sane range") {
  const data::Fold* fold = small_fold();
  if (!fold) return;
  auto nn = baselines::NearestNeighbour::train(engine::TrainingSet::from_fold(*fold));
  const Eigen::VectorXd y0 = engine::standing_pose(fold->train).pose;
  const evaluation::Scoreboard board = evaluation::score_fold(*fold, *nn, y0, evaluation::IdleOptions{},
                                                              evaluation::default_merged_groups(), 1);
  const evaluation::Summary s = board.summary();
  Eigen::Index frames = 0;
  for (const auto& seq : fold->test) frames += seq.frames.poses.rows();
  CHECK(s.frames == frames);
  // Full-rate take-6 noisy figures are ~5.5 deg / 28 mm / 65 % (docs/results.md); a tenth of
  // the training frames is a coarser lookup, so allow a wide band that still catches a
  // broken metric, a shuffled label or a wrong split.
  CHECK(s.e_ang > 3.0);
  CHECK(s.e_ang < 9.0);
  CHECK(s.e_dist > 15.0);
  CHECK(s.e_dist < 45.0);
  CHECK(s.class_nonidle > 0.45);
  CHECK(s.merged_nonidle > s.class_nonidle);
}

TEST_CASE("an estimator for another sensor set is refused") {
  const data::Fold* fold = small_fold();
  if (!fold) return;
  engine::TrainingSet set = engine::TrainingSet::from_fold(*fold);
  for (auto& r : set.recordings) r.sensors = r.sensors.leftCols(10).eval();
  auto nn = baselines::NearestNeighbour::train(set);
  REQUIRE_THROWS_WITH(evaluation::run_sequence(*nn, fold->test.front(), 1), Catch::Contains("trained on 10"));
}
