#include "manitrack/evaluation/idle_report.hpp"

#include <algorithm>
#include <ostream>
#include <sstream>
#include <string>

#include "manitrack/data/dataset.hpp"
#include "manitrack/engine/compound_model.hpp"
#include "manitrack/evaluation/run.hpp"

namespace manitrack::evaluation {
namespace {

std::string quartiles(Eigen::VectorXd v) {
  std::sort(v.data(), v.data() + v.size());
  std::ostringstream o;
  o.precision(3);
  if (v.size() > 0)
    o << "min " << v[0] << ", quartiles " << v[v.size() / 4] << " / " << v[v.size() / 2] << " / "
      << v[3 * v.size() / 4] << ", max " << v[v.size() - 1];
  return o.str();
}

}  // namespace

const std::vector<double>& idle_report_thresholds() {
  static const std::vector<double> thresholds = {1, 2, 3, 4, 5, 6, 8};
  return thresholds;
}

void write_idle_report(const EvaluateOptions& options, std::ostream& out) {
  const std::vector<double>& thresholds = idle_report_thresholds();
  for (const std::string& fold_name : options.folds) {
    const data::Fold fold = data::load_fold(fold_name, options.fold_options);
    engine::StandingPoseOptions standing;
    standing.activities = options.standing_activities;
    standing.lead_frames = options.standing_lead_frames;
    const Eigen::VectorXd y0 = engine::standing_pose(fold.train, standing).pose;
    const IdleStatistics st = idle_statistics(fold, y0, thresholds, options.idle);
    out << fold_name << ": distance to y0 (deg per joint) of each recording's\n  first frame: "
        << quartiles(st.first_frame_distance) << "\n  last frame:  " << quartiles(st.last_frame_distance)
        << "\n  closest:     " << quartiles(st.min_distance) << "\n  idle share by threshold:";
    for (std::size_t k = 0; k < thresholds.size(); ++k)
      out << " " << thresholds[k] << "°: " << static_cast<int>(1000 * st.idle_fraction[k] + 0.5) / 10.0 << "%";
    out << "\n";
  }
}

}  // namespace manitrack::evaluation
