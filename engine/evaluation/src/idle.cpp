#include "manitrack/evaluation/idle.hpp"

#include <string>

#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {

std::vector<char> mark_idle(const IdleDistances& d, const std::vector<Eigen::Index>& starts,
                            const IdleOptions& options) {
  const Eigen::Index n = d.to_first.size();
  if (d.to_last.size() != n || d.to_standing.size() != n)
    throw Error("evaluation: idle distances disagree in length (to first frame " + std::to_string(n) +
                ", to last frame " + std::to_string(d.to_last.size()) + ", to the standing pose " +
                std::to_string(d.to_standing.size()) + ").");
  std::vector<char> idle(static_cast<std::size_t>(n), 0);
  if (n == 0) return idle;
  if (starts.empty() || starts.front() != 0)
    throw Error("evaluation: the recording starts of a test sequence must begin with frame 0 (found " +
                (starts.empty() ? std::string("none") : std::to_string(starts.front())) + ").");
  for (std::size_t p = 0; p < starts.size(); ++p) {
    const Eigen::Index begin = starts[p];
    const Eigen::Index end = p + 1 < starts.size() ? starts[p + 1] : n;
    if (end <= begin || end > n)
      throw Error("evaluation: recording " + std::to_string(p) + " of a test sequence spans frames " +
                  std::to_string(begin) + ".." + std::to_string(end) +
                  ", expected strictly ascending starts within " + std::to_string(n) + " frames.");
    // Comparisons with NaN are false, so a NaN distance ends a run.
    Eigen::Index lead = begin;
    if (d.to_standing[begin] < options.standing_gate_deg)
      while (lead < end && d.to_first[lead] < options.threshold_deg) idle[lead++] = 1;
    if (d.to_standing[end - 1] < options.standing_gate_deg) {
      Eigen::Index trail = end - 1;
      while (trail >= lead && d.to_last[trail] < options.threshold_deg) idle[trail--] = 1;
    }
  }
  return idle;
}

}  // namespace manitrack::evaluation
