#include "manitrack/data/ground_truth.hpp"

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"
#include "split.hpp"

namespace manitrack::data {
namespace {

void write_file(const std::string& path, const std::string& text) {
  io::write_file_atomically(path, text);
}

void put(std::string& out, double v) {
  if (!std::isfinite(v)) return;
  char buf[32];
  out.append(buf, static_cast<std::size_t>(std::snprintf(buf, sizeof buf, "%.9g", v)));
}

}  // namespace

std::string format_table(const NumericTable& t) {
  std::string out = "frame";
  for (const auto& c : t.columns) out += "," + c;
  out += '\n';
  for (Eigen::Index r = 0; r < t.values.rows(); ++r) {
    out += std::to_string(r);
    for (Eigen::Index c = 0; c < t.values.cols(); ++c) {
      out += ',';
      put(out, t.values(r, c));
    }
    out += '\n';
  }
  return out;
}

NumericTable read_table(const std::string& path) {
  std::istringstream in(io::read_file(path, "ground-truth CSV"));
  NumericTable t;
  std::string line;
  int ln = 0;
  std::vector<std::vector<double>> rows;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = detail::split_fields(line, ',');
    if (t.columns.empty() && rows.empty() && ln == 1) {
      if (cells[0] != "frame") throw Error(path + ":1:1: expected the header to start with 'frame', found '" + cells[0] + "'");
      t.columns.assign(cells.begin() + 1, cells.end());
      continue;
    }
    if (cells.size() != t.columns.size() + 1) {
      throw Error(path + ":" + std::to_string(ln) + ":" + std::to_string(std::min(cells.size(), t.columns.size() + 1) + 1) +
                  ": expected " + std::to_string(t.columns.size() + 1) + " cells, found " + std::to_string(cells.size()));
    }
    std::vector<double> row(t.columns.size());
    for (std::size_t c = 1; c < cells.size(); ++c) {
      const std::string& s = cells[c];
      if (s.empty() || s == "nan" || s == "NaN") {
        row[c - 1] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      double v;
      auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (ec != std::errc() || p != s.data() + s.size()) {
        throw Error(path + ":" + std::to_string(ln) + ":" + std::to_string(c + 1) + ": expected a number, found '" + s + "'");
      }
      row[c - 1] = v;
    }
    rows.push_back(std::move(row));
  }
  if (ln == 0) throw Error(path + ":1:1: empty file, expected a header starting with 'frame'");
  t.values.resize(static_cast<Eigen::Index>(rows.size()), static_cast<Eigen::Index>(t.columns.size()));
  for (std::size_t r = 0; r < rows.size(); ++r)
    for (std::size_t c = 0; c < t.columns.size(); ++c) t.values(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = rows[r][c];
  return t;
}

GroundTruth make_ground_truth(const Recording& r, const std::vector<std::string>& activity) {
  if (!r.body) throw Error("make_ground_truth: recording '" + r.name + "' has no body model");
  if (activity.size() != static_cast<std::size_t>(r.poses.rows())) {
    throw Error("make_ground_truth: " + std::to_string(activity.size()) + " activity labels for " +
                std::to_string(r.poses.rows()) + " frames of '" + r.name + "'");
  }
  GroundTruth g;
  g.activity = activity;
  g.pose_labels = r.body->pose_labels();
  g.poses = r.poses;
  g.joints = r.body->joint_names();
  g.rotations = r.body->decode_rotations(r.poses);
  g.positions = r.joint_positions;
  return g;
}

void write_ground_truth(const std::string& dir, const GroundTruth& g) {
  std::string act = "frame,activity\n";
  for (std::size_t i = 0; i < g.activity.size(); ++i) act += std::to_string(i) + "," + g.activity[i] + "\n";
  write_file(dir + "/activity.csv", act);
  write_file(dir + "/pose.csv", format_table({g.pose_labels, g.poses}));
  NumericTable rot, pos;
  for (const auto& j : g.joints) {
    for (const char* c : {".qw", ".qx", ".qy", ".qz"}) rot.columns.push_back(j + c);
    for (const char* c : {".x", ".y", ".z"}) pos.columns.push_back(j + c);
  }
  rot.values = g.rotations;
  pos.values = g.positions;
  write_file(dir + "/rotations.csv", format_table(rot));
  write_file(dir + "/positions.csv", format_table(pos));
}

GroundTruth read_ground_truth(const std::string& dir) {
  GroundTruth g;
  {
    const std::string path = dir + "/activity.csv";
    std::istringstream in(io::read_file(path, "ground-truth CSV"));
    std::string line;
    int ln = 0;
    while (std::getline(in, line)) {
      ++ln;
      if (!line.empty() && line.back() == '\r') line.pop_back();
      if (line.empty()) continue;
      const auto cells = detail::split_fields(line, ',');
      if (ln == 1) {
        if (cells.size() != 2 || cells[0] != "frame" || cells[1] != "activity")
          throw Error(path + ":1:1: expected the header 'frame,activity'");
        continue;
      }
      if (cells.size() != 2) throw Error(path + ":" + std::to_string(ln) + ":1: expected 2 cells 'frame,activity'");
      g.activity.push_back(cells[1]);
    }
  }
  NumericTable pose = read_table(dir + "/pose.csv");
  NumericTable rot = read_table(dir + "/rotations.csv");
  NumericTable pos = read_table(dir + "/positions.csv");
  const auto n = static_cast<Eigen::Index>(g.activity.size());
  if (pose.values.rows() != n || rot.values.rows() != n || pos.values.rows() != n) {
    throw Error(dir + ": ground-truth files disagree on the frame count (activity " + std::to_string(n) + ", pose " +
                std::to_string(pose.values.rows()) + ", rotations " + std::to_string(rot.values.rows()) + ", positions " +
                std::to_string(pos.values.rows()) + ")");
  }
  g.pose_labels = pose.columns;
  g.poses = pose.values;
  for (std::size_t c = 0; c + 2 < pos.columns.size(); c += 3) g.joints.push_back(pos.columns[c].substr(0, pos.columns[c].size() - 2));
  g.rotations = rot.values;
  g.positions = pos.values;
  return g;
}

}  // namespace manitrack::data
