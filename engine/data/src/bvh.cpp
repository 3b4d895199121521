#include "manitrack/data/bvh.hpp"

#include <charconv>
#include <cstdio>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

const char* channel_name(Channel c) {
  switch (c) {
    case Channel::Xposition: return "Xposition";
    case Channel::Yposition: return "Yposition";
    case Channel::Zposition: return "Zposition";
    case Channel::Xrotation: return "Xrotation";
    case Channel::Yrotation: return "Yrotation";
    case Channel::Zrotation: return "Zrotation";
  }
  return "?";
}

int BvhFile::joint_index(const std::string& name) const {
  for (std::size_t i = 0; i < joints.size(); ++i)
    if (joints[i].name == name) return static_cast<int>(i);
  return -1;
}

namespace {

// Cursor over the file buffer that knows its line number, so that every error can name
// "<file>:<line>".
class Cursor {
 public:
  Cursor(const std::string& text, const std::string& path)
      : p_(text.data()), end_(text.data() + text.size()), path_(path) {}

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path_ + ":" + std::to_string(line_) + ": " + what);
  }

  void skip_space() {
    while (p_ < end_) {
      const char c = *p_;
      if (c == '\n') {
        ++line_;
        ++p_;
      } else if (c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v') {
        ++p_;
      } else {
        break;
      }
    }
  }

  bool at_end() {
    skip_space();
    return p_ >= end_;
  }

  // Next whitespace-delimited word; '{' and '}' are words of their own.
  std::string word() {
    skip_space();
    if (p_ >= end_) return {};
    if (*p_ == '{' || *p_ == '}') return std::string(1, *p_++);
    const char* b = p_;
    while (p_ < end_ && !is_space(*p_) && *p_ != '{' && *p_ != '}') ++p_;
    return std::string(b, p_);
  }

  void expect(const char* keyword) {
    const int line = line_;
    const std::string w = word();
    if (w != keyword) {
      line_ = line_ > line ? line_ : line;
      fail(std::string("expected '") + keyword + "', found " + describe(w));
    }
  }

  // The rest of the current line (for names like "End Site" or "Frame Time:").
  std::string rest_of_line() {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\t')) ++p_;
    const char* b = p_;
    while (p_ < end_ && *p_ != '\n' && *p_ != '\r') ++p_;
    const char* e = p_;
    while (e > b && (e[-1] == ' ' || e[-1] == '\t')) --e;
    return std::string(b, e);
  }

  double number(const char* what) {
    skip_space();
    if (p_ >= end_) fail(std::string("expected ") + what + ", found the end of the file (truncated?)");
    const char* b = p_;
    if (*b == '+') ++b;  // from_chars does not take a leading '+'
    double v = 0.0;
    auto [ptr, ec] = std::from_chars(b, end_, v);
    if (ec != std::errc() || (ptr < end_ && !is_space(*ptr) && *ptr != '{' && *ptr != '}') || !std::isfinite(v)) {
      const char* e = p_;
      while (e < end_ && !is_space(*e)) ++e;
      fail(std::string("expected ") + what + " (a finite number), found '" + std::string(p_, e) + "'");
    }
    p_ = ptr;
    return v;
  }

  long integer(const char* what) {
    skip_space();
    const char* b = p_;
    long v = 0;
    auto [ptr, ec] = std::from_chars(b, end_, v);
    if (ec != std::errc() || (ptr < end_ && !is_space(*ptr))) {
      const char* e = p_;
      while (e < end_ && !is_space(*e)) ++e;
      fail(std::string("expected ") + what + " (an integer), found " + describe(std::string(p_, e)));
    }
    p_ = ptr;
    return v;
  }

  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\f' || c == '\v'; }
  static std::string describe(const std::string& w) {
    return w.empty() ? std::string("the end of the file (truncated?)") : "'" + w + "'";
  }

  const char* p_;
  const char* end_;
  const std::string& path_;
  int line_ = 1;
};

bool parse_channel(const std::string& w, Channel& c) {
  static const char* names[] = {"Xposition", "Yposition", "Zposition", "Xrotation", "Yrotation", "Zrotation"};
  for (int i = 0; i < 6; ++i) {
    if (w == names[i]) {
      c = static_cast<Channel>(i);
      return true;
    }
  }
  return false;
}

// Parses the body of joint `root` ("{ OFFSET ... CHANNELS ... JOINT ... End Site ... }") and
// every joint nested in it. Iterative, with the open joints on an explicit stack: the nesting
// depth of a file is bounded by its size only, never by the call stack (a recursive descent
// overflowed it at ~20,000 nested JOINT blocks).
void parse_joint_body(Cursor& cur, BvhFile& out, int root) {
  std::vector<int> open;  // joints whose '}' has not been read yet, innermost last
  auto begin_joint = [&](int self) {
    cur.expect("{");
    cur.expect("OFFSET");
    for (int k = 0; k < 3; ++k) out.joints[self].offset[k] = cur.number("an OFFSET coordinate");
    open.push_back(self);
  };
  begin_joint(root);
  while (!open.empty()) {
    const int self = open.back();
    // CHANNELS is optional in principle (a joint without channels is rigid).
    const int line = cur.line_;
    const std::string w = cur.word();
    if (w == "CHANNELS") {
      if (!out.joints[self].channels.empty()) cur.fail("joint '" + out.joints[self].name + "' has two CHANNELS lines");
      const long n = cur.integer("the channel count after CHANNELS");
      if (n < 0 || n > 6) cur.fail("CHANNELS count must be 0..6, found " + std::to_string(n));
      for (long k = 0; k < n; ++k) {
        const std::string cw = cur.word();
        Channel c;
        if (!parse_channel(cw, c)) {
          cur.fail("expected " + std::to_string(n) + " channel names (Xposition ... Zrotation) for joint '" +
                   out.joints[self].name + "', found " + Cursor::describe(cw));
        }
        out.joints[self].channels.push_back(c);
      }
      out.joints[self].first_channel = out.channel_count;
      out.channel_count += static_cast<int>(n);
    } else if (w == "JOINT") {
      BvhJoint j;
      j.name = cur.rest_of_line();
      if (j.name.empty()) cur.fail("expected a joint name after JOINT");
      j.parent = self;
      out.joints.push_back(j);
      begin_joint(static_cast<int>(out.joints.size()) - 1);
    } else if (w == "End") {
      cur.expect("Site");
      cur.expect("{");
      cur.expect("OFFSET");
      Eigen::Vector3d e;
      for (int k = 0; k < 3; ++k) e[k] = cur.number("an End Site OFFSET coordinate");
      cur.expect("}");
      out.joints[self].has_end_site = true;
      out.joints[self].end_site = e;
    } else if (w == "}") {
      open.pop_back();
    } else {
      cur.line_ = std::max(cur.line_, line);
      cur.fail("expected CHANNELS, JOINT, End Site or '}' in joint '" + out.joints[self].name + "', found " +
               Cursor::describe(w));
    }
  }
}

}  // namespace

BvhFile parse_bvh(const std::string& text, const std::string& path) {
  BvhFile out;
  out.path = path;
  out.crlf = text.find("\r\n") != std::string::npos;
  Cursor cur(text, path);
  if (cur.at_end()) cur.fail("empty file, expected a BVH file starting with HIERARCHY");
  cur.expect("HIERARCHY");
  // Comment lines ('#' to the end of the line) before ROOT.
  for (cur.skip_space(); cur.p_ < cur.end_ && *cur.p_ == '#'; cur.skip_space())
    while (cur.p_ < cur.end_ && *cur.p_ != '\n') ++cur.p_;
  cur.expect("ROOT");
  BvhJoint root;
  root.name = cur.rest_of_line();
  if (root.name.empty()) cur.fail("expected a joint name after ROOT");
  out.joints.push_back(root);
  parse_joint_body(cur, out, 0);
  {
    const std::string w = cur.word();
    if (w == "ROOT") cur.fail("a second ROOT is not supported (one skeleton per file expected)");
    if (w != "MOTION") cur.fail("expected MOTION after the hierarchy, found " + Cursor::describe(w));
  }
  cur.expect("Frames:");
  const long n_frames = cur.integer("the frame count after 'Frames:'");
  if (n_frames < 0) cur.fail("negative frame count");
  cur.expect("Frame");
  cur.expect("Time:");
  out.frame_time = cur.number("the frame time in seconds after 'Frame Time:'");
  if (!(out.frame_time > 0)) cur.fail("frame time must be positive");
  if (out.frame_time > kMaxBvhFrameTime) {
    cur.fail("frame time " + std::to_string(out.frame_time) + " s is above the limit of " +
             std::to_string(kMaxBvhFrameTime) + " s (" + std::to_string(1 / kMaxBvhFrameTime) +
             " frames per second); motion capture runs at 24-240 fps (0.0333333 for 30 fps)");
  }

  const int c = out.channel_count;
  // Every frame line holds c numbers and a line end, at least 2c bytes (1 when c = 0): a
  // 'Frames:' count that cannot fit in the rest of the file is refused before any allocation.
  const std::size_t rest = static_cast<std::size_t>(cur.end_ - cur.p_);
  const std::size_t min_line = c > 0 ? 2 * static_cast<std::size_t>(c) : 1;
  if (static_cast<unsigned long>(n_frames) > rest / min_line + 1) {
    cur.fail("'Frames: " + std::to_string(n_frames) + "' cannot fit in the remaining " + std::to_string(rest) +
             " bytes of the file (" + std::to_string(c) + " values per frame line; file truncated?)");
  }
  // Parse row-major into a buffer (the file order), then copy into the column-major matrix.
  std::vector<double> buf(static_cast<std::size_t>(n_frames) * static_cast<std::size_t>(c));
  // Frame lines: exactly c numbers per line.
  const char* p = cur.p_;
  const char* end = cur.end_;
  // Move to the start of the next line after "Frame Time: x".
  while (p < end && *p != '\n') {
    if (!Cursor::is_space(*p)) {
      cur.p_ = p;
      cur.fail("unexpected text after the frame time");
    }
    ++p;
  }
  int line = cur.line_;
  double* dst = buf.data();
  for (long f = 0; f < n_frames; ++f) {
    // Skip to the next non-empty line.
    for (;;) {
      if (p >= end) {
        throw Error(path + ":" + std::to_string(line) + ": expected " + std::to_string(n_frames) +
                    " frame lines after 'Frames:', found only " + std::to_string(f) + " (file truncated?)");
      }
      if (*p == '\n') {
        ++line;
        ++p;
        const char* q = p;
        while (q < end && (*q == ' ' || *q == '\t' || *q == '\r')) ++q;
        if (q < end && *q != '\n') {
          p = q;
          break;
        }
      } else {
        ++p;
      }
    }
    int got = 0;
    for (;;) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r')) ++p;
      if (p >= end || *p == '\n') break;
      if (got == c) {
        throw Error(path + ":" + std::to_string(line) + ": frame " + std::to_string(f) + " has more than the " +
                    std::to_string(c) + " values the CHANNELS lines declare");
      }
      const char* b = (*p == '+') ? p + 1 : p;
      double v = 0.0;
      auto [ptr, ec] = std::from_chars(b, end, v);
      if (ec != std::errc() || (ptr < end && !Cursor::is_space(*ptr)) || !std::isfinite(v)) {
        const char* e = p;
        while (e < end && !Cursor::is_space(*e)) ++e;
        throw Error(path + ":" + std::to_string(line) + ": frame " + std::to_string(f) + ", value " +
                    std::to_string(got + 1) + ": expected a finite number, found '" + std::string(p, e) + "'");
      }
      *dst++ = v;
      ++got;
      p = ptr;
    }
    if (got != c) {
      throw Error(path + ":" + std::to_string(line) + ": frame " + std::to_string(f) + " has " + std::to_string(got) +
                  " values, the CHANNELS lines declare " + std::to_string(c) +
                  (p >= end ? " (file truncated?)" : ""));
    }
  }
  // Anything but whitespace after the last frame means the Frames: count is wrong.
  while (p < end) {
    if (*p == '\n') {
      ++line;
    } else if (!Cursor::is_space(*p)) {
      throw Error(path + ":" + std::to_string(line) + ": more frame data than 'Frames: " + std::to_string(n_frames) +
                  "' declares");
    }
    ++p;
  }
  out.frames = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      buf.data(), n_frames, c);
  return out;
}

BvhFile read_bvh(const std::string& path) {
  return parse_bvh(io::read_file(path, "BVH file"), path);
}

namespace {

void put_number(std::string& out, double v) {
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.9g", v == 0.0 ? 0.0 : v);  // no "-0"
  out.append(buf, static_cast<std::size_t>(n));
}

void put_triple(std::string& out, const Eigen::Vector3d& v) {
  for (int k = 0; k < 3; ++k) {
    out += ' ';
    put_number(out, v[k]);
  }
}

void write_joint(const BvhFile& bvh, const std::vector<std::vector<int>>& children, int j, int depth,
                 std::string& out, std::vector<int>& order) {
  const BvhJoint& joint = bvh.joints[static_cast<std::size_t>(j)];
  const std::string pad(static_cast<std::size_t>(depth), '\t');
  order.push_back(j);
  out += pad + (joint.parent < 0 ? "ROOT " : "JOINT ") + joint.name + "\n" + pad + "{\n";
  out += pad + "\tOFFSET";
  put_triple(out, joint.offset);
  out += "\n";
  if (!joint.channels.empty()) {
    out += pad + "\tCHANNELS " + std::to_string(joint.channels.size());
    for (Channel c : joint.channels) out += std::string(" ") + channel_name(c);
    out += "\n";
  }
  for (int c : children[static_cast<std::size_t>(j)]) write_joint(bvh, children, c, depth + 1, out, order);
  if (joint.has_end_site) {
    out += pad + "\tEnd Site\n" + pad + "\t{\n" + pad + "\t\tOFFSET";
    put_triple(out, joint.end_site);
    out += "\n" + pad + "\t}\n";
  }
  out += pad + "}\n";
}

}  // namespace

std::string format_bvh(const BvhFile& bvh, const std::vector<std::string>& comment) {
  const int J = static_cast<int>(bvh.joints.size());
  if (J == 0) throw Error("format_bvh: the skeleton has no joints");
  std::vector<std::vector<int>> children(static_cast<std::size_t>(J));
  int channels = 0;
  for (int j = 0; j < J; ++j) {
    const BvhJoint& joint = bvh.joints[static_cast<std::size_t>(j)];
    if ((j == 0) != (joint.parent < 0) || joint.parent >= j) {
      throw Error("format_bvh: joint " + std::to_string(j) + " ('" + joint.name +
                  "') breaks the parents-first order (one root first, every parent before its children)");
    }
    if (joint.name.empty() || joint.name.find_first_of("\r\n{}") != std::string::npos)
      throw Error("format_bvh: joint " + std::to_string(j) + " has an empty name or one with a brace or line break");
    if (j > 0) children[static_cast<std::size_t>(joint.parent)].push_back(j);
    if (joint.first_channel + static_cast<int>(joint.channels.size()) > bvh.frames.cols())
      throw Error("format_bvh: joint '" + joint.name + "' has channels past the last column of the frames");
    channels += static_cast<int>(joint.channels.size());
  }
  if (channels != bvh.frames.cols()) {
    throw Error("format_bvh: the joints declare " + std::to_string(channels) + " channels, the frames have " +
                std::to_string(bvh.frames.cols()) + " columns");
  }
  if (!(bvh.frame_time > 0)) throw Error("format_bvh: the frame time must be positive");
  std::string out = "HIERARCHY\n";
  for (const std::string& line : comment) {
    if (line.find_first_of("\r\n") != std::string::npos) throw Error("format_bvh: a comment line contains a line break");
    out += line.empty() ? "#\n" : "# " + line + "\n";
  }
  std::vector<int> order;
  write_joint(bvh, children, 0, 0, out, order);
  out += "MOTION\nFrames: " + std::to_string(bvh.frames.rows()) + "\nFrame Time: ";
  put_number(out, bvh.frame_time);
  out += "\n";
  out.reserve(out.size() + static_cast<std::size_t>(bvh.frames.size()) * 12);
  for (Eigen::Index f = 0; f < bvh.frames.rows(); ++f) {
    bool first = true;
    for (int j : order) {
      const BvhJoint& joint = bvh.joints[static_cast<std::size_t>(j)];
      for (std::size_t c = 0; c < joint.channels.size(); ++c) {
        if (!first) out += ' ';
        first = false;
        put_number(out, bvh.frames(f, joint.first_channel + static_cast<Eigen::Index>(c)));
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace manitrack::data
