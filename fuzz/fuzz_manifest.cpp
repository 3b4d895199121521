// libFuzzer target: the manifest reader (parse only; no file it names is opened).
#include <cstddef>
#include <cstdint>
#include <string>

#include "manitrack/data/dataset.hpp"
#include "manitrack/sdk/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    manitrack::data::parse_manifest(text, "/fuzz/manifest.csv");
  } catch (const manitrack::Error&) {
  }
  return 0;
}
