#include "manitrack/sdk/capabilities.hpp"

namespace manitrack {

// Key functions: out of line, so the typeinfo of each capability lives in libmanitrack_sdk only.
ReportsFit::~ReportsFit() = default;
SharedBandwidth::~SharedBandwidth() = default;
ReweightedGroupSums::~ReweightedGroupSums() = default;

}  // namespace manitrack
