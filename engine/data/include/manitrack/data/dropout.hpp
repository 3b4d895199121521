// Sensor dropouts for evaluation: ways in which sensor values go missing (NaN) in a test
// sequence, applied identically for every method of a run so they are compared on the same
// missing cells. Training data are never dropped.
//
// A dropout list (manitrack-evaluate --dropouts, docs/evaluation.md) is comma-separated items:
//   cells:P          every cell (one pitch or roll value) missing independently with probability P
//   sensor:NAME      sensor NAME (e.g. left_shin) missing for the whole sequence
//   sensor:A+B       several sensors missing for the whole sequence
//   sensor:each      one item per sensor of the set, each missing alone
// Items combine nothing: each is one scenario, scored separately.
//
// The pattern of test sequence k depends only on (seed, k, item), never on the method or on
// the order of the items, so a scenario's missing cells are the same in every run with that seed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace manitrack::data {

struct Dropout {
  std::string label;                 // for reports: "cells 10%", "no left_shin"
  double cell_rate = 0.0;            // each cell missing independently with this probability, [0, 1)
  std::vector<std::string> sensors;  // missing for the whole sequence
  std::uint64_t seed = 1;
};

// Parses a dropout list against the sensor set's names. Throws manitrack::Error naming the item
// and what was expected (an unknown sensor lists the known ones; a rate outside (0, 1)).
std::vector<Dropout> parse_dropouts(const std::string& list, const std::vector<std::string>& sensor_names,
                                    std::uint64_t seed = 1);

// Sets the dropped cells of `sensors` (frames x d_s, `sensor_names.size()` sensors of `width`
// columns each, in order) to NaN. Cells already missing stay missing. `sequence` (the test
// sequence's index) selects the random pattern of a cells item.
void apply_dropout(Eigen::Ref<Eigen::MatrixXd> sensors, const Dropout& dropout,
                   const std::vector<std::string>& sensor_names, int width, std::uint64_t sequence);

}  // namespace manitrack::data
