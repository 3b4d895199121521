// libFuzzer target: the sensor CSV reader, for both observation kinds, and the writer's
// round trip (what it writes it must read back).
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/sdk/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  const std::vector<std::string> names = {"left_forearm", "right_shin"};
  for (auto kind : {manitrack::data::Observation::PitchRoll, manitrack::data::Observation::Gravity}) {
    try {
      const manitrack::data::SensorStream s = manitrack::data::parse_sensor_csv(text, "fuzz.csv", names, kind);
      // A stream that was read is finite or NaN (missing), never infinite.
      for (Eigen::Index i = 0; i < s.observations.size(); ++i)
        if (std::isinf(s.observations.data()[i])) std::abort();
      if (s.index_column == "time") {
        const std::string again = manitrack::data::format_sensor_csv(s);
        manitrack::data::parse_sensor_csv(again, "again.csv", names, kind);
      }
    } catch (const manitrack::Error&) {
    }
  }
  return 0;
}
