// The one exception type plugins and engine throw.
#pragma once

#include <stdexcept>
#include <string>

#include "manitrack/sdk/export.hpp"

namespace manitrack {

// Thrown for every user-facing failure: bad parameter, bad fit data, corrupt state.
// The message is a sentence that says what was expected, what was found and where.
// The key function (the destructor) lives in libmanitrack_sdk so that the typeinfo
// is unique across the engine and every plugin (catch by type works across dlopen).
class MANITRACK_SDK_API Error : public std::runtime_error {
 public:
  explicit Error(const std::string& what);
  ~Error() override;
};

}  // namespace manitrack
