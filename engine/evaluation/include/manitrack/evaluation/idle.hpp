// Idle frames: the paper scores classification on non-idle frames only, the frames near the
// standing pose at the start and the end of each activity (every recording of bandai-10 starts
// and ends standing, arms hanging; no single-frame classifier can tell which activity a
// standing frame belongs to).
//
// Definition used here: within each constituent recording of a test sequence, the leading run
// of frames whose TRUE pose is within `threshold_deg` of the standing pose y0, and the trailing
// run likewise, are idle. "Within" is measured by e_ang(y, y0), the data side's per-joint
// geodesic angle (degrees per joint, the same metric as Table 1). Frames near y0 in the middle
// of a recording (e.g. knee bends passing through upright) are NOT idle: only leading/trailing
// runs are, as method.md asks.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace manitrack::evaluation {

struct IdleOptions {
  // A frame counts as standing when its true pose is within this many degrees per joint of
  // y0 (mean geodesic angle over the joint set). Default 6: on bandai-10 this marks the
  // quiet stand before and after each clip (about 10-15 % of frames, see docs/evaluation.md)
  // while a raised or swinging arm already exceeds it. Raise it to be more lenient with
  // styles that stand in a non-neutral way (elderly, exhausted); 0 disables idle frames.
  double threshold_deg = 6.0;
};

// `distance_to_standing`: per frame of a test sequence, e_ang(true pose, y0) in degrees.
// `starts`: first frame of each constituent recording (TestSequence::starts, ascending,
// starting at 0). Returns per frame 1 = idle. Throws manitrack::Error on bad `starts`.
std::vector<char> mark_idle(const Eigen::Ref<const Eigen::VectorXd>& distance_to_standing,
                            const std::vector<Eigen::Index>& starts, double threshold_deg);

}  // namespace manitrack::evaluation
