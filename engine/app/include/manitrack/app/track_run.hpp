// What manitrack-track does once its model is open (startup.hpp): read the sensor CSV (a
// recorded file at once, or a live stream frame by frame), run the estimator, and write the
// estimates (docs/formats.md "Tracker output"), the motion as BVH and the particle mass.
//
//  * recorded (default): the whole file is parsed, then tracked (online, or offline smoothing
//    when the estimator is not causal); outputs are built in memory and written at the end,
//    each through an atomic output, so a failure leaves none of them.
//  * stream: the header once, then one frame line at a time (data::SensorCsvReader, true line
//    numbers), one estimate line out per frame, flushed; --out goes through one streaming
//    io::AtomicOutput committed at the end (removed on error and on SIGINT/SIGTERM).
#pragma once

#include <cstdint>
#include <string>

#include "manitrack/engine/estimator.hpp"
#include "manitrack/engine/model_file.hpp"

namespace manitrack::app {

struct TrackRequest {
  std::string model_path;    // for messages and the BVH header
  std::string sensors_path;  // "-" = standard input
  std::string out_path;      // "" = standard output
  std::string bvh_path;      // "" = no motion output
  std::string mass_path;     // "" = no particle mass output
  std::uint64_t seed = 1;
  bool stream = false;
  bool quiet = false;        // no progress, summary or latency on stderr
  double load_seconds = -1;  // model load time for the summary line (< 0: not shown)
};

// Runs the request; throws manitrack::Error on bad input or a failed write (no output is
// then left: see above). Progress, the summary line and the stream's latency go to stderr.
void track(const engine::ModelFile& model, engine::Estimator& estimator, const TrackRequest& request);

}  // namespace manitrack::app
