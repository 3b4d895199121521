// BVH (Biovision hierarchy) reader: hierarchy, offsets, channel lists and orders, frame
// time and frames, exactly as written in the file (file units, degrees).
//
// Accepted dialect: one ROOT; JOINT / End Site blocks; CHANNELS with any subset and
// order of {X,Y,Z}position and {X,Y,Z}rotation; LF or CRLF line ends; tabs or spaces;
// lines starting with '#' between HIERARCHY and ROOT are comments (format_bvh writes its
// header comment there, where Blender's importer, which skips lines it does not know in
// the hierarchy, ignores them too).
// Every malformed input (truncated file, channel count that does not match the frame
// lines, a token that is not a number, a missing keyword) throws manitrack::Error with
// "<file>:<line>: " and what was expected. Speed: the frame block is parsed with
// std::from_chars on the whole file buffer (no stream per token).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace manitrack::data {

enum class Channel : std::uint8_t { Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation };

const char* channel_name(Channel c);

struct BvhJoint {
  std::string name;
  int parent = -1;                 // index into BvhFile::joints, -1 for the ROOT
  Eigen::Vector3d offset = Eigen::Vector3d::Zero();  // file units
  std::vector<Channel> channels;   // in the order of the CHANNELS line
  int first_channel = 0;           // column of channels[0] in BvhFile::frames
  bool has_end_site = false;
  Eigen::Vector3d end_site = Eigen::Vector3d::Zero();  // End Site OFFSET, file units
};

struct BvhFile {
  std::string path;                // as given to read_bvh (used in messages)
  std::vector<BvhJoint> joints;    // depth-first file order: parents precede children
  double frame_time = 0.0;         // seconds
  int channel_count = 0;           // total channels = columns of `frames`
  Eigen::MatrixXd frames;          // frames x channel_count, raw values from the file
  bool crlf = false;               // the file uses CRLF line ends

  int joint_index(const std::string& name) const;  // -1 when absent
  double fps() const { return frame_time > 0 ? 1.0 / frame_time : 0.0; }
};

// Longest accepted 'Frame Time:' in seconds (1 fps). Longer frame times are not motion capture,
// and resampling them to 30 fps would multiply the frame count (and memory) by 30 or more.
constexpr double kMaxBvhFrameTime = 1.0;

// Reads and parses a file. Throws manitrack::Error (file cannot be opened, or malformed).
BvhFile read_bvh(const std::string& path);

// Parses BVH text already in memory; `path` only names the source in error messages.
BvhFile parse_bvh(const std::string& text, const std::string& path);

// Writes `bvh` as BVH text (LF, tab indentation, numbers with 9 significant digits): the
// hierarchy in joint order (children after their parent, in index order), each joint's
// CHANNELS as listed, `comment` lines as '# ...' right after HIERARCHY, then MOTION,
// Frames, Frame Time and one line per row of `frames` in the order the joints are written
// (columns found through first_channel). parse_bvh(format_bvh(b)) gives back b's
// hierarchy, channels and frames (to the 9 digits). Throws manitrack::Error when the joint
// list is not a tree in parents-first order or `frames` does not have channel_count columns.
std::string format_bvh(const BvhFile& bvh, const std::vector<std::string>& comment = {});

}  // namespace manitrack::data
