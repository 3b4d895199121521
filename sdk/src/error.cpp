#include "manitrack/sdk/error.hpp"

namespace manitrack {

Error::Error(const std::string& what) : std::runtime_error(what) {}
Error::~Error() = default;

}  // namespace manitrack
