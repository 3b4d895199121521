// Per-frame latency of manitrack-track --stream (engine/app track_run.cpp), in constant memory.
//
// Why a histogram and not a list of samples: a stream has no end the tracker knows of. Keeping
// every sample (8 bytes a frame, and a sorted copy at the end) grew the process by ~80 MB over
// 5 million frames (docs/results.md "Soak"); a histogram's size is fixed whatever the frame
// count. Resolution: 1 us bins up to 20 ms (the whole range a healthy tracker frame takes),
// then bins 1 % wide; a quantile is reported as the upper edge of its bin, so it is never
// below the true value and at most one bin above it. The maximum is kept exactly. manitrack-track
// keeps two: wall-clock time per frame and the thread's CPU time per frame (thread_cpu_ms).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <ctime>
#include <vector>

namespace manitrack::app {

class LatencyHistogram {
 public:
  static constexpr int kFineBins = 20000;         // [0, 20 ms) in 1 us steps
  static constexpr double kFineWidthMs = 0.001;
  static constexpr double kCoarseRatio = 1.01;    // above 20 ms: 1 % wide bins
  static constexpr int kCoarseBins = 1400;        // up to 20 ms * 1.01^1400 ~ 2e7 ms (5.6 h)

  void add(double ms) {
    ++count_;
    max_ = std::max(max_, ms);
    ++bins_[bin_of(ms)];
  }
  std::uint64_t count() const { return count_; }
  std::size_t bins() const { return bins_.size(); }  // fixed at construction
  double max() const { return max_; }

  // Nearest-rank quantile (rank p * (n - 1), rounded), as the upper edge of its bin, capped by
  // the exact maximum. 0 when empty.
  double quantile(double p) const {
    if (count_ == 0) return 0.0;
    const auto rank = static_cast<std::uint64_t>(p * static_cast<double>(count_ - 1) + 0.5);
    std::uint64_t seen = 0;
    for (std::size_t b = 0; b < bins_.size(); ++b) {
      seen += bins_[b];
      if (seen > rank) return std::min(upper_edge(static_cast<int>(b)), max_);
    }
    return max_;
  }

  // The line manitrack-track --stream prints on stderr at the end, e.g. "latency per frame over
  // 120 frames: median 0.135 ms, p99 0.410 ms, p99.9 0.800 ms, max 2.000 ms".
  void report(std::FILE* out, const char* what) const {
    if (count_ == 0) return;
    std::fprintf(out, "%s over %llu frames: median %.3f ms, p99 %.3f ms, p99.9 %.3f ms, max %.3f ms\n", what,
                 static_cast<unsigned long long>(count_), quantile(0.5), quantile(0.99), quantile(0.999), max_);
  }

 private:
  static int bin_of(double ms) {
    if (!(ms > 0.0)) return 0;  // also NaN: a clock that went backwards counts as 0
    if (ms < kFineBins * kFineWidthMs) return static_cast<int>(ms / kFineWidthMs);
    const double steps = std::log(ms / (kFineBins * kFineWidthMs)) / std::log(kCoarseRatio);
    return kFineBins + std::min(kCoarseBins - 1, static_cast<int>(steps));
  }
  static double upper_edge(int b) {
    if (b < kFineBins) return (b + 1) * kFineWidthMs;
    return kFineBins * kFineWidthMs * std::pow(kCoarseRatio, b - kFineBins + 1);
  }

  std::vector<std::uint64_t> bins_ = std::vector<std::uint64_t>(kFineBins + kCoarseBins, 0);  // 171 kB
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

// CPU time of the calling thread in ms. Why beside the wall-clock latency: on a shared machine
// the wall time of a frame includes the time the tracker waited for a core; the thread's CPU
// time is the tracker's own cost, the latency it would have on a core of its own.
inline double thread_cpu_ms() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

}  // namespace manitrack::app
