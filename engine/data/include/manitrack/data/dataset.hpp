// Datasets: loading recordings (Bandai naming scheme, manifests), the benchmark splits
// by name, and folds (train recordings + test sequences) ready for training/evaluation.
//
// Data root: $MANITRACK_DATA if set, else the compile-time default
// <source tree>/../shared/data. Split names (docs/data.md lists them with their contents):
//   bandai-10/take-K     K = 1..6   leave-one-take-out on Bandai dataset-2 (the paper's protocol)
//   bandai-10/style-S    S = active|elderly|exhausted|feminine|masculine|normal|youthful
//   bandai-d1/style-S    S = one of the 15 dataset-1 styles; the 10 contents of README
//   cmu-walk/subject-NN  NN = 02|05|06|07|08|10|12|16 (cgspeed-daz walking, 120 -> 30 fps)
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "manitrack/data/contract.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/data/pose.hpp"
#include "manitrack/data/sensors.hpp"

namespace manitrack::data {

// Per-source constants and defaults.
struct SkeletonProfile {
  std::string source;                    // "bandai-2", "bandai-1", "cmu-daz", "cmu-mb"
  double mm_per_unit = 10.0;             // Bandai cm: 10; cgspeed-daz cm: 10; cgspeed-mb ASF units: 56.444
  std::vector<std::string> joint_set;    // default pose joint set, first = pelvis
  std::string left_hip, right_hip;       // define the body's left/right (sensor x = forward)
  std::vector<SensorSpec> sensors;       // the paper's six: forearms, upper arms, shins
};
// Known sources; throws listing them for another name.
const SkeletonProfile& skeleton_profile(const std::string& source);
// Recognises the source from the hierarchy (joint names) and the file name.
std::string detect_source(const BvhFile& bvh, const std::string& path);

// $MANITRACK_DATA, else the compiled-in default; throws naming both when neither exists.
std::string data_root();

struct LoadOptions {
  double fps = 30.0;            // target rate; files at another rate are resampled (slerp); <= 0 keeps the file's
  double mm_per_unit = 0.0;     // 0 = from the source's profile
  Eigen::Index first = 0;       // first frame kept (file frame index, before resampling)
  Eigen::Index last = -1;       // last frame kept (inclusive), -1 = the end
};

struct MotionFile {
  std::string path;
  std::string name;      // file stem, e.g. "dataset-2_walk_normal_001"
  std::string source;    // see SkeletonProfile
  std::string subject;   // Bandai: the style; CMU: the subject number
  std::string activity;
  std::string take;
  Motion motion;
};

// Parses a BVH file and converts it (mm, resampled). Names are filled from the Bandai
// naming scheme `dataset-{1,2}_{content}_{style}_{NNN}.bvh` or the CMU `SS_TT.bvh` one
// (activity empty for CMU: the manifest or split sets it).
MotionFile load_motion_file(const std::string& path, const LoadOptions& options = {});

// Manifest CSV (docs/formats.md "Manifest"): header `file,subject,activity,take[,first,last]`,
// file relative to the manifest's folder (or absolute); first/last optional frame range.
struct ManifestEntry {
  std::string file, subject, activity, take;
  Eigen::Index first = 0, last = -1;
};
std::vector<ManifestEntry> read_manifest(const std::string& path);
// The same on text in memory; `path` names it in messages and anchors relative file names.
std::vector<ManifestEntry> parse_manifest(const std::string& text, const std::string& path);
std::vector<MotionFile> load_manifest(const std::string& path, const LoadOptions& options = {});

// Options of a fold (and of recordings built from files).
struct FoldOptions {
  std::vector<SensorSpec> sensors;                 // empty = the source's default six
  Observation observation = Observation::PitchRoll;
  NoiseOptions noise;                              // disabled by default (clean sensors)
  double fps = 30.0;                               // every recording is brought to this rate
  int frame_step = 1;                              // keep every k-th frame (quick tests); 1 = all
  std::uint64_t order_seed = 1;                    // order of the activities in test sequences
  std::vector<std::string> joint_set;              // empty = the source's default
  std::string root;                                // data root; empty = data_root()
  // Training recordings only: estimate each recording's sensor mounting offsets from its
  // motion capture and remove them (SensorModel::estimate_mounting_offsets), as one would
  // calibrate real sensors recorded together with motion capture. Test data stay as read.
  bool calibrate_training = false;
};

// Turns motion files into recordings: fits a BodyModel on `fit_on` (indices into files;
// empty = all: the training recordings), builds the sensor model, encodes poses, positions and
// sensors; with options.calibrate_training the sensors of the `fit_on` recordings are calibrated.
std::vector<Recording> make_recordings(const std::vector<MotionFile>& files, const FoldOptions& options,
                                       const std::vector<std::size_t>& fit_on = {});
// Recordings with an existing body model (e.g. the model's), same skeleton layout; the
// recordings listed in `calibrate` (indices into files) get their mounting offsets removed.
std::vector<Recording> make_recordings(const std::vector<MotionFile>& files, const FoldOptions& options,
                                       std::shared_ptr<const BodyModel> body,
                                       const std::vector<std::size_t>& calibrate = {});

// Concatenates recordings in the given order into a test sequence; activity ids index
// `activities` (an unknown activity throws).
TestSequence concatenate(const std::vector<const Recording*>& parts, const std::vector<std::string>& activities,
                         const std::string& name);

// The splits known by name: "bandai-10/take", "bandai-10/style", "bandai-d1/style", "cmu-walk/subject".
std::vector<std::string> list_splits();
// Folds of a split: list_folds("bandai-10/take") -> {"bandai-10/take-1", ..., "bandai-10/take-6"}.
std::vector<std::string> list_folds(const std::string& split);
// Every recording of a manifest as the training part of a fold (no test sequences), named
// after the manifest; activities sorted by name (manitrack-train --manifest).
Fold fold_from_manifest(const std::string& path, const FoldOptions& options);
// Loads a fold by name (see the header comment). The BodyModel is fitted on the training
// recordings only and shared by train and test; test sequences carry per-frame labels.
Fold load_fold(const std::string& fold_name, const FoldOptions& options = {});

}  // namespace manitrack::data
