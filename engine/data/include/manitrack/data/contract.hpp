// CONTRACT between the data side (engine/data) and its users (model, tracking,
// evaluation, apps). The data side owns this file and may add to it; changing what is
// here needs the users updated in the same commit.
//
// Conventions:
//  * Rows are frames. A recording of N frames has N-row matrices.
//  * Pose vector y: continuous encoding of the joint rotations (see pose.hpp), root
//    translation and root heading excluded.
//  * Joint positions: forward kinematics of the recording's own skeleton, root at the
//    origin, heading removed (so comparing estimated and true positions equals setting
//    the estimated heading to the true heading), millimetres, row = [x0 y0 z0 x1 ...].
//  * Sensor observation s: per sensor pitch and roll in degrees (2 each), or the
//    gravity direction in the sensor frame (3 each); missing values are NaN.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace manitrack::data {

class BodyModel;  // skeleton + joint set + pose encoding (pose.hpp)

// One take of one activity (or a concatenation of several, see TestSequence).
struct Recording {
  std::string name;      // e.g. "dataset-2_walk_normal_001"
  std::string source;    // e.g. "bandai-2", "bandai-1", "cmu-daz", "cmu-mb"
  std::string subject;   // Bandai: the style ("normal"); CMU: the subject ("07")
  std::string activity;  // e.g. "walk"
  std::string take;      // e.g. "001"
  double fps = 30.0;
  Eigen::MatrixXd poses;            // N x d_y
  Eigen::MatrixXd joint_positions;  // N x 3J, mm, root at origin, heading removed
  Eigen::MatrixXd sensors;          // N x d_s (NaN = missing)
  std::shared_ptr<const BodyModel> body;  // how poses decode to rotations/positions
};

// A test sequence: recordings of several activities played one after another.
struct TestSequence {
  Recording frames;                    // concatenation; frames.activity is empty
  std::vector<int> activity;           // per frame, index into Fold::activities
  std::vector<Eigen::Index> starts;    // first frame of each constituent recording
  std::vector<std::string> parts;      // names of the constituent recordings
};

struct Fold {
  std::string name;                       // e.g. "take-006/normal" or "style-elderly"
  std::vector<std::string> activities;    // activity names, index = activity id
  std::vector<Recording> train;
  std::vector<TestSequence> test;
};

}  // namespace manitrack::data
