// Example engine sections for the config tests. The real [data], [train], [tracker]
// SectionSpecs belong to the engine code that reads them; these mirror their shape (and
// the keys used in share/configs) so that validation can be tested here.
#pragma once

#include <vector>

#include "manitrack/engine/config.hpp"

namespace manitrack::test {

inline std::vector<engine::SectionSpec> example_sections() {
  using T = ParameterType;
  return {
      {"data",
       {{"dataset", T::String, "bandai-10", "benchmark name (../shared/data/README.md)", {}},
        {"noise", T::Bool, "true", "noisy virtual sensors", {}},
        {"fps", T::Real, "30", "frame rate recordings are brought to", {}}},
       "where the recordings come from"},
      {"tracker",
       {{"particles", T::Int, "400", "number of particles (the paper: 400 for 10 activities)", {}},
        {"p_switch_min", T::Real, "0.01", "p_k, the minimum switching probability", {}},
        {"top_fraction", T::Real, "0.1", "fraction of highest-weight particles used for the estimate", {}},
        {"seed", T::Int, "1", "random seed", {}}},
       "the particle filter"},
  };
}

}  // namespace manitrack::test
