// Ground-truth files written next to a sensors.csv (by manitrack-synth) so that a
// tracker run on that stream can be scored. Format: docs/formats.md "Ground truth".
//   activity.csv   frame,activity            activity name per frame
//   pose.csv       frame,<pose labels>       pose vector y (relative to the body model
//                                            that wrote it, see pose.hpp)
//   rotations.csv  frame,<joint>.qw,..qz     per joint of the set: local rotation (pelvis:
//                                            heading-free global), model independent
//   positions.csv  frame,<joint>.x,.y,.z     mm, pelvis at origin, heading removed
// All with LF line ends, numbers with 9 significant digits (positions 0.001 mm).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/contract.hpp"
#include "manitrack/data/pose.hpp"

namespace manitrack::data {

struct GroundTruth {
  std::vector<std::string> activity;     // per frame
  std::vector<std::string> pose_labels;
  Eigen::MatrixXd poses;                 // N x d_y
  std::vector<std::string> joints;
  Eigen::MatrixXd rotations;             // N x 4K (w, x, y, z)
  Eigen::MatrixXd positions;             // N x 3K, mm
};

// From a recording / test sequence (activity names per frame given by the caller).
GroundTruth make_ground_truth(const Recording& r, const std::vector<std::string>& activity_per_frame);

// Writes the four files into `dir` (which must exist). Throws on I/O errors.
void write_ground_truth(const std::string& dir, const GroundTruth& truth);
// Reads them back; every file must have the same number of frames. Errors name
// file:line:column.
GroundTruth read_ground_truth(const std::string& dir);

// Generic numeric CSV with a header (first column = frame index): used by the above.
struct NumericTable {
  std::vector<std::string> columns;  // without the frame column
  Eigen::MatrixXd values;            // N x columns.size(); empty cells -> NaN
};
std::string format_table(const NumericTable& t);
NumericTable read_table(const std::string& path);

}  // namespace manitrack::data
