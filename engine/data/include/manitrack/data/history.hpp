// Observation history: the sensor stream seen through a set of frame offsets.
//
// A feature of frame t is the concatenation of the sensor rows s_{t+o} for each offset o of
// the history, in the order given: offsets "0,-4,-8" give [s_t, s_{t-4}, s_{t-8}] (causal: the
// past only), "-6,0,6" give [s_{t-6}, s_t, s_{t+6}] (centred: needs 6 future frames, so only for
// recorded data or with a 6-frame latency).
//
// A direction item "dL" (L > 0 frames) adds where the sensors are heading rather than where they
// were: kDirectionScale * (s_t - s_{t-L}) / max(|s_t - s_{t-L}|, kDirectionFloor), the unit
// direction of the last L frames' change (shorter below the floor, where the change is the
// sensors' noise: 12 values of 2-degree noise differ by about 10 degrees). It is the same for a
// slow and a fast performance of a motion, and a constant mounting offset cancels in it, which is
// why it generalises to styles the training data lack where [s_t, s_t-4, s_t-8] does not
// (docs/results.md section 20). Direction blocks come after the frame blocks in the feature,
// wherever they stand in the text: "0,-4,d8" and "d8,0,-4" are the same history ("0,-4,d8").
//
// Sequence edges: a frame before the first (or after the last) is replaced by the first (last)
// frame of the sequence, i.e. the index t+o is clamped to [0, n-1]. At the start of a stream
// "no history yet" thus reads as "the person held still", which is what the training features
// see at the start of each training recording too (they are built per recording, clamped the
// same way). Missing values (NaN) stay missing in every feature that reads them (a direction
// block reads every column of its two frames).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

namespace manitrack::data {

class ObservationHistory {
 public:
  ObservationHistory() : offsets_{0} {}  // s_t alone
  // Frame offsets in the order they are concatenated, then direction lags; at least one frame
  // offset, each within +-kMaxOffset, lags in 1..kMaxOffset, no repeats. Throws manitrack::Error
  // saying what is wrong.
  explicit ObservationHistory(std::vector<int> offsets, std::vector<int> direction_lags = {});
  // Parses "0,-4,-8" or "0,-4,d8" (integers and dL items separated by commas, blanks allowed).
  // `where` prefixes the error message (e.g. "default.ini:12: [train] readout_history").
  static ObservationHistory parse(const std::string& text, const std::string& where);

  static constexpr int kMaxOffset = 300;
  static constexpr double kDirectionScale = 60;  // a unit direction weighs like 60 degrees of reading
  static constexpr double kDirectionFloor = 10;  // degrees: changes below it are shortened, not stretched

  // The frame offsets (the blocks that copy a frame), in feature order.
  const std::vector<int>& offsets() const { return offsets_; }
  // The direction items' lags L (blocks after the frame blocks), in feature order.
  const std::vector<int>& direction_lags() const { return directions_; }
  // Blocks of frame_dim values in a feature: frame offsets plus direction items.
  std::size_t size() const { return offsets_.size() + directions_.size(); }
  // True when no offset is positive (online use needs no future frame).
  bool causal() const { return future() == 0; }
  int future() const;  // largest positive offset (0 if none): the latency of online use
  int past() const;    // frames read before the current one (offsets and direction lags)
  bool is_current_only() const { return offsets_.size() == 1 && offsets_[0] == 0 && directions_.empty(); }
  std::string to_string() const;  // "0,-4,-8" or "0,-4,d8"
  // Whether this feature's first blocks are `prefix`'s feature (same items in the same order),
  // e.g. "0,d8" extends "0"; a prefix with direction items needs the same frame offsets.
  bool extends(const ObservationHistory& prefix) const;

  // Features of every row of `frames` (n x d) -> n x (d * size()), edges clamped as above.
  Eigen::MatrixXd features(const Eigen::Ref<const Eigen::MatrixXd>& frames) const;
  // Features of each part of a concatenation (rows [starts[p], starts[p+1])) computed on its
  // own, so that no feature reads across a part boundary. `starts` ascending, first 0.
  Eigen::MatrixXd features(const Eigen::Ref<const Eigen::MatrixXd>& frames,
                           const std::vector<Eigen::Index>& starts) const;

 private:
  std::vector<int> offsets_;
  std::vector<int> directions_;
};

class SelfCalibration;

// History of a stream, one frame at a time: push(s) appends the newest frame and writes its
// feature (the same values ObservationHistory::features gives for that row of the whole stream).
// The buffer holds past() + 1 frames. A stream can only be given a causal history; one with
// future offsets is for a recorded sequence (for_recording, and the second push).
class HistoryBuffer {
 public:
  HistoryBuffer() = default;
  // Throws manitrack::Error if `history` is not causal.
  HistoryBuffer(ObservationHistory history, Eigen::Index frame_dim);
  // Any history, future offsets included: push with the recorded sequence.
  static HistoryBuffer for_recording(ObservationHistory history, Eigen::Index frame_dim);
  void reset() { count_ = 0; }
  // `feature` must have frame_dim * history.size() entries. Throws if the history is not causal.
  void push(const Eigen::Ref<const Eigen::VectorXd>& frame, Eigen::Ref<Eigen::VectorXd> feature);
  // A recorded sequence: the pushed frame is row frames() of `sequence` as the caller prepared it
  // (e.g. calibrated); each offset o > 0 reads row min(frames() + o, last) of `sequence` with
  // `future`'s current offsets removed (nullptr: as recorded); offsets <= 0 read the pushed frames.
  void push(const Eigen::Ref<const Eigen::VectorXd>& frame, const Eigen::Ref<const Eigen::MatrixXd>& sequence,
            const SelfCalibration* future, Eigen::Ref<Eigen::VectorXd> feature);
  long long frames() const { return count_; }  // pushed since reset
  const ObservationHistory& history() const { return history_; }
  Eigen::Index feature_dim() const { return d_ * static_cast<Eigen::Index>(history_.size()); }

 private:
  ObservationHistory history_;
  Eigen::Index d_ = 0;
  Eigen::MatrixXd ring_;  // (past + 1) x d, row (count % rows) is the next to write
  long long count_ = 0;   // frames pushed since reset
};

}  // namespace manitrack::data
