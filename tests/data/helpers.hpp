// Shared helpers of the data tests: small BVH texts and the real-data location.
#pragma once

#include <cstdlib>
#include <filesystem>
#include <string>

namespace test_data {

// Three-joint chain: root (6 channels, Z X Y order), a (3 channels), b (3 channels) with
// an End Site. Frames: (0) root at (1,2,3) rest; (1) root Rz 90, a Rx 90; (2) root Rz 90
// then Rx 90 (intrinsic order check).
inline std::string chain_bvh(const char* eol) {
  std::string s;
  auto line = [&](const std::string& l) { s += l + eol; };
  line("HIERARCHY");
  line("ROOT root");
  line("{");
  line("\tOFFSET 0 0 0");
  line("\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation");
  line("\tJOINT a");
  line("\t{");
  line("\t\tOFFSET 0 10 0");
  line("\t\tCHANNELS 3 Zrotation Xrotation Yrotation");
  line("\t\tJOINT b");
  line("\t\t{");
  line("\t\t\tOFFSET 5 0 0");
  line("\t\t\tCHANNELS 3 Zrotation Xrotation Yrotation");
  line("\t\t\tEnd Site");
  line("\t\t\t{");
  line("\t\t\t\tOFFSET 0 0 2");
  line("\t\t\t}");
  line("\t\t}");
  line("\t}");
  line("}");
  line("MOTION");
  line("Frames: 3");
  line("Frame Time: 0.0333333");
  line("1 2 3 0 0 0 0 0 0 0 0 0");
  line("1 2 3 90 0 0 0 90 0 0 0 0");
  line("1 2 3 90 90 0 0 0 0 0 0 0");
  return s;
}

// The data root if the real data are present ($MANITRACK_DATA or ../shared/data), else "".
inline std::string real_data_root() {
  if (const char* e = std::getenv("MANITRACK_DATA"); e && *e && std::filesystem::is_directory(e)) return e;
  const std::string d = std::string(MANITRACK_SOURCE_DIR) + "/../shared/data";
  return std::filesystem::is_directory(d) ? d : std::string();
}

}  // namespace test_data
