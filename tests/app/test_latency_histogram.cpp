// The histogram that replaced the list of per-frame latencies in manitrack-track --stream:
// its quantiles against the exact nearest-rank quantiles of the same samples.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "manitrack/app/latency.hpp"

using manitrack::app::LatencyHistogram;

namespace {
double exact(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5))];
}
}  // namespace

TEST_CASE("latency quantiles are the exact ones rounded up to the bin edge") {
  std::mt19937_64 rng(3);
  std::lognormal_distribution<double> ms(std::log(0.15), 0.6);  // median 0.15 ms, a long tail
  std::vector<double> samples;
  LatencyHistogram h;
  for (int i = 0; i < 200000; ++i) {
    double v = ms(rng);
    if (i % 5000 == 0) v = 40.0 + i * 1e-3;  // a few frames beyond the 1 us range (coarse bins)
    samples.push_back(v);
    h.add(v);
  }
  REQUIRE(h.count() == samples.size());
  CHECK(h.max() == *std::max_element(samples.begin(), samples.end()));
  for (double p : {0.0, 0.5, 0.9, 0.99, 0.999}) {
    INFO(p);
    const double want = exact(samples, p);
    const double got = h.quantile(p);
    CHECK(got >= want);
    // Within one bin: 1 us below 20 ms, 1 % above.
    CHECK(got <= std::max(want + LatencyHistogram::kFineWidthMs, want * LatencyHistogram::kCoarseRatio) + 1e-12);
  }
  CHECK(h.quantile(1.0) == h.max());
}

TEST_CASE("the latency histogram's size does not depend on the frame count") {
  LatencyHistogram h;
  CHECK(h.quantile(0.99) == 0.0);  // empty
  const std::size_t before = h.bins();
  for (int i = 0; i < 1000000; ++i) h.add(0.1 + (i % 100) * 1e-3);
  CHECK(h.bins() == before);  // no storage per frame
  CHECK(h.count() == 1000000u);
  CHECK(h.quantile(0.5) == Approx(0.150).margin(0.0011));
  h.add(-1.0);  // a clock step backwards counts as 0, it does not corrupt the bins
  CHECK(h.count() == 1000001u);
  char buf[256];
  std::FILE* f = fmemopen(buf, sizeof buf, "w");
  REQUIRE(f != nullptr);
  h.report(f, "latency per frame");
  std::fclose(f);
  CHECK_THAT(std::string(buf), Catch::StartsWith("latency per frame over 1000001 frames: median 0.15"));
}
