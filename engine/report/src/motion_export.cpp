#include "manitrack/report/motion_export.hpp"

#include <cmath>
#include <cstdlib>

#include "manitrack/data/pose_bvh.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::report {

double model_frame_rate(const engine::ModelFile& model, const std::string& model_path) {
  const engine::Config config = engine::Config::from_string(model.config_text, model_path + " (its stored config)");
  const auto entry = config.get("data", "fps");
  if (!entry) return 30.0;
  char* end = nullptr;
  const double fps = std::strtod(entry->value.c_str(), &end);
  if (end == entry->value.c_str() || *end != '\0' || !(fps > 0) || !std::isfinite(fps)) {
    throw Error(model_path + ": the stored config's [data] fps is '" + entry->value + "', expected a positive number");
  }
  return fps;
}

double stream_frame_rate(const data::SensorStream& stream, const std::string& path, double fallback) {
  const Eigen::Index n = stream.index.size();
  if (stream.index_column != "time" || n < 2) return fallback;
  for (Eigen::Index i = 1; i < n; ++i) {
    if (!(stream.index[i] > stream.index[i - 1])) {
      throw Error(path + ": the time column must increase from frame to frame (frame " + std::to_string(i) + ": " +
                  std::to_string(stream.index[i]) + " after " + std::to_string(stream.index[i - 1]) +
                  "); the frame rate of the output is taken from it");
    }
  }
  return static_cast<double>(n - 1) / (stream.index[n - 1] - stream.index[0]);
}

const data::BodyModel& require_body(const engine::ModelFile& model, const std::string& model_path) {
  if (!model.body) {
    throw Error(model_path + ": this model carries no body model (skeleton and reference rotations), so its poses "
                             "cannot be written as motion; models trained from BVH data have one");
  }
  return *model.body;
}

Eigen::MatrixXd read_joint_rotations(const CsvTable& table, const data::BodyModel& body) {
  const int K = body.joint_count();
  std::vector<int> cols;
  for (const std::string& joint : body.joint_names())
    for (const char* c : {".qw", ".qx", ".qy", ".qz"})
      cols.push_back(table.require(joint + c, "the joint rotations of the model's joint set, as in an estimate CSV or "
                                              "a ground truth's rotations.csv"));
  Eigen::MatrixXd q(static_cast<Eigen::Index>(table.rows.size()), 4 * K);
  for (std::size_t r = 0; r < table.rows.size(); ++r)
    for (int c = 0; c < 4 * K; ++c) q(static_cast<Eigen::Index>(r), c) = table.number(r, cols[static_cast<std::size_t>(c)]);
  return q;
}

MotionRecorder::MotionRecorder(const engine::ModelFile& model, const std::string& model_path, std::string input_name)
    : model_(model), model_path_(model_path), input_name_(std::move(input_name)) {
  require_body(model, model_path);
}

void MotionRecorder::add(const Eigen::Ref<const Eigen::VectorXd>& pose, const std::string& index_column, double index) {
  poses_.emplace_back(pose);
  index_.index_column = index_column;
  times_.push_back(index);
}

std::string MotionRecorder::bvh_text() const {
  const data::BodyModel& body = require_body(model_, model_path_);
  if (poses_.empty()) throw Error(input_name_ + ": no frames were tracked, so there is no motion to write");
  Eigen::MatrixXd y(static_cast<Eigen::Index>(poses_.size()), poses_[0].size());
  for (std::size_t t = 0; t < poses_.size(); ++t) y.row(static_cast<Eigen::Index>(t)) = poses_[t].transpose();
  data::SensorStream index = index_;
  index.index = Eigen::Map<const Eigen::VectorXd>(times_.data(), static_cast<Eigen::Index>(times_.size()));
  const double fps = stream_frame_rate(index, input_name_, model_frame_rate(model_, model_path_));
  return data::format_pose_bvh(body, body.decode_rotations(y), fps,
                               "estimate of manitrack-track, model " + model_path_ + ", sensors " + input_name_);
}

}  // namespace manitrack::report
