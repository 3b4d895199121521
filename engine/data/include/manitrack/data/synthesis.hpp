// What manitrack-synth makes: virtual sensor streams and ground truth from motion capture,
// in the formats of docs/formats.md ("Sensor CSV", "Ground truth"), one folder per sequence.
//
// Sources: one BVH file, every .bvh of a folder, the rows of a manifest (one sequence per
// recording), or the test sequences of named folds. One sequence is written into the output
// folder itself; several go to <out>/<sequence>/ with an index <out>/sequences.csv. The whole
// output goes through one io::AtomicDirectory: a failed or interrupted run leaves nothing.
#pragma once

#include <string>
#include <vector>

#include "manitrack/data/dataset.hpp"

namespace manitrack::data {

struct SynthSequence {
  std::string name;                   // folder name (with a split: "<fold>/<sequence>")
  Recording rec;
  std::vector<std::string> activity;  // per frame
  std::vector<std::string> parts;     // constituent recordings in playing order
};

// Exactly one of the sources is set.
struct SynthSource {
  std::string bvh, dir, manifest, fold, split;
};

// The sequences of `source`, built with `options` (resampled to options.fps, every
// options.frame_step-th frame, observation, noise). `progress`: draw progress on stderr.
std::vector<SynthSequence> synth_sequences(const SynthSource& source, const FoldOptions& options, bool progress);

struct SynthOutput {
  bool truth_bvh = false;    // also truth.bvh per sequence (the true motion on the skeleton)
  bool quaternions = false;  // also sensors_quat.csv (clean orientations; --bvh input only)
  bool force = false;        // replace a non-empty output folder
};

// Refuses (manitrack::Error) a non-empty `out_dir` unless `force`: checked before any data are
// read, and again by write_synth_output. Returns the absolute path.
std::string check_synth_output(const std::string& out_dir, bool force);

// Writes `sequences` (from `source`) into `out_dir` (see above); returns its absolute path.
std::string write_synth_output(const std::string& out_dir, const std::vector<SynthSequence>& sequences,
                        const SynthSource& source, const FoldOptions& options, const SynthOutput& output,
                        bool progress);

}  // namespace manitrack::data
