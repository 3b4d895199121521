#include "manitrack/data/history.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <sstream>

#include "manitrack/data/self_calibration.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

namespace {

// kDirectionScale * (now - before) / max(|now - before|, kDirectionFloor), written to `out`; NaN
// in either frame makes the whole block NaN. Templated so that matrix rows and vector segments
// are read and written in place (no temporaries in the tracking loop).
template <class A, class B, class Out>
void direction_block(const A& now, const B& before, Out&& out) {
  const double norm = (now - before).norm();
  if (!std::isfinite(norm)) {
    out.setConstant(std::numeric_limits<double>::quiet_NaN());
    return;
  }
  out = (ObservationHistory::kDirectionScale / std::max(norm, ObservationHistory::kDirectionFloor)) * (now - before);
}

}  // namespace

ObservationHistory::ObservationHistory(std::vector<int> offsets, std::vector<int> direction_lags)
    : offsets_(std::move(offsets)), directions_(std::move(direction_lags)) {
  if (offsets_.empty()) throw Error("observation history: expected at least one frame offset (0 = the current frame).");
  for (std::size_t i = 0; i < offsets_.size(); ++i) {
    if (std::abs(offsets_[i]) > kMaxOffset)
      throw Error("observation history: offset " + std::to_string(offsets_[i]) + " is outside -" +
                  std::to_string(kMaxOffset) + ".." + std::to_string(kMaxOffset) + " frames.");
    for (std::size_t j = 0; j < i; ++j)
      if (offsets_[j] == offsets_[i])
        throw Error("observation history: offset " + std::to_string(offsets_[i]) + " is given twice.");
  }
  for (std::size_t i = 0; i < directions_.size(); ++i) {
    if (directions_[i] < 1 || directions_[i] > kMaxOffset)
      throw Error("observation history: direction item d" + std::to_string(directions_[i]) +
                  ": expected a lag of 1.." + std::to_string(kMaxOffset) + " frames (d8 = the direction of s_t - s_t-8).");
    for (std::size_t j = 0; j < i; ++j)
      if (directions_[j] == directions_[i])
        throw Error("observation history: direction item d" + std::to_string(directions_[i]) + " is given twice.");
  }
}

ObservationHistory ObservationHistory::parse(const std::string& text, const std::string& where) {
  std::vector<int> offsets, directions;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    const auto b = item.find_first_not_of(" \t");
    const auto e = item.find_last_not_of(" \t");
    std::string v = b == std::string::npos ? std::string() : item.substr(b, e - b + 1);
    const bool direction = !v.empty() && v[0] == 'd';
    if (direction) v.erase(0, 1);
    // dL takes digits right after the d: strtol would skip blanks and take a sign.
    char* end = nullptr;
    errno = 0;
    const long x = v.empty() ? 0 : std::strtol(v.c_str(), &end, 10);
    const bool sign_ok = !direction || (!v.empty() && std::isdigit(static_cast<unsigned char>(v[0])));
    if (v.empty() || *end != '\0' || errno != 0 || x < -kMaxOffset || x > kMaxOffset || !sign_ok)
      throw Error(where + ": expected frame offsets as integers within +-" + std::to_string(kMaxOffset) +
                  " and direction items dL (L frames back, 1.." + std::to_string(kMaxOffset) +
                  ") separated by commas (e.g. '0,-4,-8': now, 4 and 8 frames ago; '0,d8': now and the direction "
                  "of the last 8 frames' change), found '" + text + "'.");
    (direction ? directions : offsets).push_back(static_cast<int>(x));
  }
  try {
    return ObservationHistory(std::move(offsets), std::move(directions));
  } catch (const Error& e) {
    throw Error(where + ": " + e.what());
  }
}

int ObservationHistory::future() const { return std::max(0, *std::max_element(offsets_.begin(), offsets_.end())); }
int ObservationHistory::past() const {
  int p = std::max(0, -*std::min_element(offsets_.begin(), offsets_.end()));
  for (const int lag : directions_) p = std::max(p, lag);
  return p;
}

bool ObservationHistory::extends(const ObservationHistory& prefix) const {
  const auto starts_with = [](const std::vector<int>& v, const std::vector<int>& p) {
    return p.size() <= v.size() && std::equal(p.begin(), p.end(), v.begin());
  };
  // Frame blocks come before direction blocks: a prefix's directions follow its offsets only
  // when no further offset sits between them.
  if (!starts_with(offsets_, prefix.offsets_)) return false;
  if (prefix.directions_.empty()) return true;
  return offsets_.size() == prefix.offsets_.size() && starts_with(directions_, prefix.directions_);
}

std::string ObservationHistory::to_string() const {
  std::string out;
  for (std::size_t i = 0; i < offsets_.size(); ++i) out += (i ? "," : "") + std::to_string(offsets_[i]);
  for (const int lag : directions_) out += ",d" + std::to_string(lag);
  return out;
}

Eigen::MatrixXd ObservationHistory::features(const Eigen::Ref<const Eigen::MatrixXd>& frames) const {
  return features(frames, {0});
}

Eigen::MatrixXd ObservationHistory::features(const Eigen::Ref<const Eigen::MatrixXd>& frames,
                                             const std::vector<Eigen::Index>& starts) const {
  const Eigen::Index n = frames.rows(), d = frames.cols();
  Eigen::MatrixXd out(n, d * static_cast<Eigen::Index>(size()));
  if (n == 0) return out;
  if (starts.empty() || starts.front() != 0)
    throw Error("observation history: part starts must begin with frame 0.");
  const Eigen::Index nf = static_cast<Eigen::Index>(offsets_.size());
  for (std::size_t p = 0; p < starts.size(); ++p) {
    const Eigen::Index begin = starts[p];
    const Eigen::Index end = p + 1 < starts.size() ? starts[p + 1] : n;
    if (end < begin || end > n) throw Error("observation history: part starts are not ascending within the frames.");
    for (Eigen::Index t = begin; t < end; ++t) {
      for (std::size_t k = 0; k < offsets_.size(); ++k) {
        const Eigen::Index src = std::clamp<Eigen::Index>(t + offsets_[k], begin, end - 1);
        out.block(t, d * static_cast<Eigen::Index>(k), 1, d) = frames.row(src);
      }
      for (std::size_t k = 0; k < directions_.size(); ++k) {
        const Eigen::Index src = std::max<Eigen::Index>(t - directions_[k], begin);
        direction_block(frames.row(t), frames.row(src), out.block(t, d * (nf + static_cast<Eigen::Index>(k)), 1, d));
      }
    }
  }
  return out;
}

HistoryBuffer::HistoryBuffer(ObservationHistory history, Eigen::Index frame_dim)
    : history_(std::move(history)), d_(frame_dim) {
  if (!history_.causal())
    throw Error("observation history '" + history_.to_string() +
                "' reads future frames; a stream can only be given a causal one (offsets <= 0).");
  ring_.resize(history_.past() + 1, d_);
}

HistoryBuffer HistoryBuffer::for_recording(ObservationHistory history, Eigen::Index frame_dim) {
  HistoryBuffer b;
  b.history_ = std::move(history);
  b.d_ = frame_dim;
  b.ring_.resize(b.history_.past() + 1, frame_dim);
  return b;
}

void HistoryBuffer::push(const Eigen::Ref<const Eigen::VectorXd>& frame, Eigen::Ref<Eigen::VectorXd> feature) {
  if (!history_.causal())
    throw Error("observation history '" + history_.to_string() +
                "' reads future frames; a stream can only be given a causal one (offsets <= 0).");
  push(frame, Eigen::MatrixXd(0, d_), nullptr, feature);
}

void HistoryBuffer::push(const Eigen::Ref<const Eigen::VectorXd>& frame, const Eigen::Ref<const Eigen::MatrixXd>& sequence,
                         const SelfCalibration* future, Eigen::Ref<Eigen::VectorXd> feature) {
  if (frame.size() != d_ || feature.size() != feature_dim())
    throw Error("observation history: a frame of " + std::to_string(frame.size()) + " values (expected " +
                std::to_string(d_) + ") or a feature buffer of " + std::to_string(feature.size()) + " (expected " +
                std::to_string(feature_dim()) + ").");
  if (!history_.causal() && (sequence.cols() != d_ || count_ >= sequence.rows()))
    throw Error("observation history '" + history_.to_string() + "': frame " + std::to_string(count_) +
                " is not in the recorded sequence (" + std::to_string(sequence.rows()) + " frames of " +
                std::to_string(sequence.cols()) + " values) its future offsets read.");
  const Eigen::Index rows = ring_.rows();
  ring_.row(static_cast<Eigen::Index>(count_ % rows)) = frame.transpose();
  const auto& lags = history_.direction_lags();
  const Eigen::Index nf = static_cast<Eigen::Index>(history_.offsets().size());
  for (std::size_t k = 0; k < lags.size(); ++k) {
    // The frame L back, or the first frame of the stream before it existed (as features() clamps).
    const long long src = std::max<long long>(0, count_ - lags[k]);
    direction_block(frame, ring_.row(static_cast<Eigen::Index>(src % rows)).transpose(),
                    feature.segment(d_ * (nf + static_cast<Eigen::Index>(k)), d_));
  }
  for (std::size_t k = 0; k < history_.offsets().size(); ++k) {
    const int o = history_.offsets()[k];
    auto block = feature.segment(d_ * static_cast<Eigen::Index>(k), d_);
    if (o <= 0) {
      // Offset o reads frame count_ + o, or the first frame of the stream before it existed.
      const long long src = std::max<long long>(0, count_ + o);
      block = ring_.row(static_cast<Eigen::Index>(src % rows)).transpose();
    } else {
      block = sequence.row(std::min<Eigen::Index>(static_cast<Eigen::Index>(count_ + o), sequence.rows() - 1)).transpose();
      if (future) future->apply(block, block);
    }
  }
  ++count_;
}

}  // namespace manitrack::data
