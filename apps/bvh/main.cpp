// manitrack-bvh: the joint rotations of an estimate CSV (manitrack-track) or of a ground
// truth's rotations.csv (manitrack-synth) as a BVH on the model's training skeleton
// (docs/formats.md "Motion output (BVH)"). Logic: engine/data pose_bvh.hpp, engine/report.
#include <iostream>
#include <string>

#include "manitrack/app/command_line.hpp"
#include "manitrack/data/pose_bvh.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;

int main(int argc, char** argv) {
  std::string model_path, csv_path, out_path;
  double fps = 0;
  po::options_description options(
      "Usage: manitrack-bvh --model MODEL --csv ESTIMATE_OR_ROTATIONS.csv --out FILE.bvh [--fps F]\n\n"
      "Writes the motion of an estimate CSV (manitrack-track) or a ground truth's rotations.csv\n"
      "(manitrack-synth) as BVH on the model's training skeleton: its units and channel order,\n"
      "a fixed heading and the pelvis at standing height (docs/formats.md \"Motion output (BVH)\").\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("model,m", po::value(&model_path), "model file written by manitrack-train (its skeleton)")
      ("csv,c", po::value(&csv_path), "estimate CSV or rotations.csv with <joint>.qw,.qx,.qy,.qz columns")
      ("out,o", po::value(&out_path), "BVH file to write (through a temporary file, renamed when complete)")
      ("fps", po::value(&fps), "frame rate of the motion (default: the model's training rate, [data] fps)");
  return app::run_app("manitrack-bvh", options, argc, argv, [&](const po::variables_map& vm) {
    if (model_path.empty() || csv_path.empty() || out_path.empty()) throw po::error("--model, --csv and --out are required");
    const engine::ModelFile model = engine::read_model_file(model_path);
    const data::BodyModel& body = report::require_body(model, model_path);
    if (vm.count("fps") && !(fps > 0)) throw po::error("--fps must be positive");
    const double rate = vm.count("fps") ? fps : report::model_frame_rate(model, model_path);
    const Eigen::MatrixXd rotations = report::read_joint_rotations(report::read_csv_table(csv_path), body);
    if (rotations.rows() == 0) throw Error(csv_path + ": has a header but no frames");
    io::write_file_atomically(out_path, data::format_pose_bvh(body, rotations, rate,
                                                              "motion of " + csv_path + " on the skeleton of " + model_path));
    std::cerr << "wrote " << out_path << " (" << rotations.rows() << " frames at " << rate << " fps)\n";
    return 0;
  });
}
