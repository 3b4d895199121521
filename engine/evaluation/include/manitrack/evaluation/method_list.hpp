// What manitrack-evaluate's command line means, apart from its options' declarations: the
// --methods grammar (the columns of a report) and the evaluation options a base config gives.
//
// The --methods grammar (docs/evaluation.md):
//
//   list  := item ("," item)*          commas inside [ ] do not separate items
//   item  := name | name "[" assignment (";" assignment)* "]"
//   name  := a config in the --config's folder (paper, default), a path ending in .ini, or a
//            method name (nearest_neighbour, direct_regression, global_manifold, compound)
//
// e.g. "paper,paper[tracker.smoothness_weight=0;dynamics.covariance=consecutive],default".
// An item's own assignments apply after the command line's --set, to that column only; an
// item with assignments is labelled by its full text.
#pragma once

#include <string>
#include <vector>

#include "manitrack/engine/config.hpp"
#include "manitrack/evaluation/evaluate.hpp"

namespace manitrack::evaluation {

// The folder --methods names are looked up in: the --config's folder ("." for a bare file
// name), share/configs without a --config.
std::string configs_folder(const std::string& config_path);

// The columns of `methods_list` (see above), each resolved with resolve_method against
// `base` (the composed --config) and `overrides` (--set). An empty list is the --config alone
// (an Error when there is none either). Throws manitrack::Error on unbalanced brackets, an
// item with text after its ']', or an item that is neither a config nor a method.
std::vector<MethodSpec> parse_method_list(const std::string& methods_list, const std::string& config_path,
                                          const engine::Config& base, const std::vector<std::string>& overrides);

// The options every column shares, from the base config: the data ([data], with --noise
// "on" / "off" over its noise; "" keeps it), the standing pose ([train] standing_*), the split
// and its folds. Throws manitrack::Error on another --noise value or an unknown split.
EvaluateOptions evaluate_options(const engine::Config& base, const std::string& split, const std::string& noise);

}  // namespace manitrack::evaluation
