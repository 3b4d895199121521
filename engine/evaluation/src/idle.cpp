#include "manitrack/evaluation/idle.hpp"

#include <string>

#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {

std::vector<char> mark_idle(const Eigen::Ref<const Eigen::VectorXd>& distance_to_standing,
                            const std::vector<Eigen::Index>& starts, double threshold_deg) {
  const Eigen::Index n = distance_to_standing.size();
  std::vector<char> idle(static_cast<std::size_t>(n), 0);
  if (n == 0) return idle;
  if (starts.empty() || starts.front() != 0)
    throw Error("evaluation: the recording starts of a test sequence must begin with frame 0 (found " +
                (starts.empty() ? std::string("none") : std::to_string(starts.front())) + ").");
  for (std::size_t p = 0; p < starts.size(); ++p) {
    const Eigen::Index begin = starts[p];
    const Eigen::Index end = p + 1 < starts.size() ? starts[p + 1] : n;
    if (end < begin || end > n)
      throw Error("evaluation: recording " + std::to_string(p) + " of a test sequence spans frames " +
                  std::to_string(begin) + ".." + std::to_string(end) + ", expected ascending starts within " +
                  std::to_string(n) + " frames.");
    // NaN distances compare false, so they end a run (a frame we cannot judge is scored).
    Eigen::Index lead = begin;
    while (lead < end && distance_to_standing[lead] < threshold_deg) idle[lead++] = 1;
    Eigen::Index trail = end - 1;
    while (trail >= lead && distance_to_standing[trail] < threshold_deg) idle[trail--] = 1;
  }
  return idle;
}

}  // namespace manitrack::evaluation
