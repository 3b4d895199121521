// Idle frames: the paper scores classification on non-idle frames only, the frames where the
// person stands still in the intermediate (standing) pose before and after the activity. No
// single-frame classifier can tell which activity such a frame belongs to.
//
// Definition (the paper leaves it open, docs/method.md "Metrics"; measured on bandai-10 in docs/evaluation.md). Within
// each constituent recording of a test sequence, with e_ang the data side's per-joint
// geodesic angle (degrees per joint, the Table 1 metric) on TRUE poses:
//   * the leading run of frames t with e_ang(y_t, y_first) < threshold_deg is idle, provided
//     the recording starts near standing: e_ang(y_first, y0) < standing_gate_deg;
//   * the trailing run likewise, with the recording's last frame.
// y0 is the standing pose (engine::standing_pose, the same function the switching prior
// uses: the mean lead-in of clips that start standing).
//
// Why relative to the recording's own first/last frame and not simply e_ang(y_t, y0) <
// threshold: styles stand differently (elderly ~7 deg from the mean standing pose, youthful
// ~10, some clips 13), while an elderly walk stays within 6-9 deg of y0 throughout. No single
// absolute threshold separates standing from moving across styles, but "has not moved yet
// from where it started, and started near standing" does. Only leading/trailing runs count:
// a knee bend passing through upright mid-clip is not idle.
#pragma once

#include <vector>

#include <Eigen/Core>

namespace manitrack::evaluation {

struct IdleOptions {
  // A leading (trailing) frame is idle while it is within this many degrees per joint of the
  // recording's first (last) frame. Default 3: on bandai-10 the standing lead-ins move less
  // than 3 deg (0-2 deg over 5-20 frames) while a walk or run leaves it within 1-3 frames.
  // 0 disables idle frames.
  double threshold_deg = 3.0;
  // The run counts only if that first (last) frame is within this many degrees per joint of
  // y0, i.e. the recording starts (ends) near standing. Default 12: standing lead-ins of every
  // bandai-10 style are 6-11 deg from the mean standing pose, runs start 13-25 deg away.
  double standing_gate_deg = 12.0;
};

// Per frame of a test sequence: e_ang of the true pose to its recording's first frame, to its
// recording's last frame, and to y0 (degrees per joint).
struct IdleDistances {
  Eigen::VectorXd to_first;
  Eigen::VectorXd to_last;
  Eigen::VectorXd to_standing;
};

// `starts`: first frame of each constituent recording (TestSequence::starts, ascending,
// starting at 0). Returns per frame 1 = idle. Throws manitrack::Error on bad `starts` or
// distance vectors of different lengths. NaN distances end a run (such a frame is scored).
std::vector<char> mark_idle(const IdleDistances& distances, const std::vector<Eigen::Index>& starts,
                            const IdleOptions& options);

}  // namespace manitrack::evaluation
