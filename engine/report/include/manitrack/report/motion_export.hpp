// Motion out for the apps: the frame rate of a model's data and of an input stream, the
// joint rotations of an estimate or ground-truth CSV, and BVH text on the model's skeleton
// (the writer itself is data::pose_bvh, next to the BVH reader).
#pragma once

#include <string>

#include <Eigen/Core>

#include "manitrack/data/pose.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/report/csv_table.hpp"

namespace manitrack::report {

// The rate every training recording was brought to: [data] fps of the model's resolved
// config (30 when the config does not say). Throws when the value is not a positive number.
double model_frame_rate(const engine::ModelFile& model, const std::string& model_path);

// The input's own rate when its index column is `time` (frames / duration, n >= 2,
// increasing times), else `fallback`. Throws naming the file on non-increasing times.
double stream_frame_rate(const data::SensorStream& stream, const std::string& path, double fallback);

// The body model of a model file; throws, naming the file, for models without one.
const data::BodyModel& require_body(const engine::ModelFile& model, const std::string& model_path);

// N x 4K quaternions from the `<joint>.qw,.qx,.qy,.qz` columns, for every joint of the body
// model's set, of a CSV such as the tracker's estimate CSV or the ground truth's
// rotations.csv. Throws naming the missing column or the bad cell.
Eigen::MatrixXd read_joint_rotations(const CsvTable& table, const data::BodyModel& body);

// The poses of a tracking run, collected frame by frame for `manitrack-track --bvh` and
// written at the end as BVH on the model's skeleton, at the input's rate (its `time`
// column) or the model's.
class MotionRecorder {
 public:
  // Throws (require_body) for a model without a body model: call it before tracking.
  MotionRecorder(const engine::ModelFile& model, const std::string& model_path, std::string input_name);
  // One frame: its pose vector and the input row's index (`index_column` "frame" or "time").
  void add(const Eigen::Ref<const Eigen::VectorXd>& pose, const std::string& index_column, double index);
  // The BVH text; throws on non-increasing times or when no frame was added.
  std::string bvh_text() const;

 private:
  const engine::ModelFile& model_;
  std::string model_path_, input_name_;
  std::vector<Eigen::VectorXd> poses_;
  data::SensorStream index_;  // index column and values only
  std::vector<double> times_;
};

}  // namespace manitrack::report
