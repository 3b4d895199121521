// libFuzzer target: the BVH reader and everything a BVH file reaches before tracking
// (kinematics, resampling to 30 fps, forward kinematics). Any manitrack::Error is a clean
// refusal; a crash, a sanitizer report, a leak or a hang is a defect.
#include <cstddef>
#include <cstdint>
#include <string>

#include "manitrack/data/bvh.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/sdk/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const manitrack::data::BvhFile bvh = manitrack::data::parse_bvh(text, "fuzz.bvh");
    const manitrack::data::Motion m = manitrack::data::motion_from_bvh(bvh, 10.0);
    const manitrack::data::Motion r = manitrack::data::resample(m, 30.0);
    if (r.frames() * r.skeleton->size() < 200000) manitrack::data::forward_kinematics(r);
  } catch (const manitrack::Error&) {
  }
  return 0;
}
