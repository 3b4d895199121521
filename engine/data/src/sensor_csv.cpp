#include "manitrack/data/sensor_csv.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <istream>
#include <memory>
#include <limits>
#include <map>
#include <sstream>

#include "manitrack/data/rotation.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {
namespace {

enum class Group { PitchRoll, Gravity, Quaternion };

struct SensorColumns {
  Group group;
  int col[4] = {-1, -1, -1, -1};
};

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && (s[b] == ' ' || s[b] == '\t' || s[b] == '\r')) ++b;
  while (e > b && (s[e - 1] == ' ' || s[e - 1] == '\t' || s[e - 1] == '\r')) --e;
  return s.substr(b, e - b);
}

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    out.push_back(trim(line.substr(start, c == std::string::npos ? std::string::npos : c - start)));
    if (c == std::string::npos) break;
    start = c + 1;
  }
  return out;
}

std::string where(const std::string& path, int line, int column) {
  return path + ":" + std::to_string(line) + ":" + std::to_string(column) + ": ";
}

}  // namespace

Eigen::Quaterniond yup_to_zup() {
  Eigen::Matrix3d c;
  c << 0, 0, 1,  // z_up.x = y_up.z
      1, 0, 0,   // z_up.y = y_up.x
      0, 1, 0;   // z_up.z = y_up.y (up)
  return Eigen::Quaterniond(c);
}

namespace {

// The column layout a header declares, checked against the expected sensor set.
struct SensorCsvLayout {
  std::string path;
  std::vector<std::string> header;
  std::vector<std::string> sensor_names;
  std::vector<SensorColumns> columns;  // per expected sensor, in sensor_names order
  std::string index_column;            // "frame" or "time"
  Observation kind = Observation::PitchRoll;
};

// Whether a line carries content: not blank (spaces, tabs, a CR) and not a '#' comment.
bool is_content_line(const std::string& line) {
  const std::string t = trim(line);
  return !t.empty() && t[0] != '#';
}

SensorCsvLayout parse_header(const std::string& line, int header_line, const std::string& path,
                             const std::vector<std::string>& sensor_names, Observation kind) {
  SensorCsvLayout layout;
  layout.path = path;
  layout.sensor_names = sensor_names;
  layout.kind = kind;
  layout.header = split_cells(line);
  const std::vector<std::string>& header = layout.header;
  const std::string first = lower(header[0]);
  if (first != "frame" && first != "time") {
    throw Error(where(path, header_line, 1) + "expected the header's first column to be 'frame' or 'time', found '" +
                header[0] + "' (is the header line missing?)");
  }
  layout.index_column = first;

  std::map<std::string, SensorColumns> by_sensor;
  for (std::size_t c = 1; c < header.size(); ++c) {
    const std::string& h = header[c];
    const std::size_t dot = h.rfind('.');
    const int column = static_cast<int>(c) + 1;
    if (dot == std::string::npos) {
      throw Error(where(path, header_line, column) + "column '" + h +
                  "': expected '<sensor>.<component>' (pitch, roll, gx, gy, gz, qw, qx, qy, qz)");
    }
    const std::string sensor = h.substr(0, dot), comp = lower(h.substr(dot + 1));
    if (std::find(sensor_names.begin(), sensor_names.end(), sensor) == sensor_names.end()) {
      std::string known;
      for (const auto& s : sensor_names) known += (known.empty() ? "" : ", ") + s;
      throw SensorSetMismatch(where(path, header_line, column) + "unknown sensor '" + sensor + "'; expected one of: " + known);
    }
    Group g;
    int slot;
    if (comp == "pitch" || comp == "roll") {
      g = Group::PitchRoll;
      slot = comp == "pitch" ? 0 : 1;
    } else if (comp == "gx" || comp == "gy" || comp == "gz") {
      g = Group::Gravity;
      slot = comp[1] - 'x';
    } else if (comp == "qw" || comp == "qx" || comp == "qy" || comp == "qz") {
      g = Group::Quaternion;
      slot = comp == "qw" ? 0 : comp[1] - 'x' + 1;
    } else {
      throw Error(where(path, header_line, column) + "column '" + h +
                  "': unknown component; expected pitch, roll, gx, gy, gz, qw, qx, qy or qz");
    }
    auto it = by_sensor.find(sensor);
    if (it == by_sensor.end()) {
      it = by_sensor.emplace(sensor, SensorColumns{g}).first;
    } else if (it->second.group != g) {
      throw Error(where(path, header_line, column) + "sensor '" + sensor +
                  "' mixes column kinds (use one of pitch/roll, gx/gy/gz or qw/qx/qy/qz per sensor)");
    }
    if (it->second.col[slot] >= 0) throw Error(where(path, header_line, column) + "duplicate column '" + h + "'");
    it->second.col[slot] = static_cast<int>(c);
  }
  for (const auto& s : sensor_names) {
    auto it = by_sensor.find(s);
    if (it == by_sensor.end()) {
      throw SensorSetMismatch(where(path, header_line, 1) + "sensor '" + s + "' has no columns (expected " + s +
                              ".pitch," + s + ".roll or its quaternion/gravity columns)");
    }
    const int need = it->second.group == Group::PitchRoll ? 2 : it->second.group == Group::Gravity ? 3 : 4;
    for (int k = 0; k < need; ++k) {
      if (it->second.col[k] < 0) {
        throw Error(where(path, header_line, 1) + "sensor '" + s + "' has an incomplete column group (a component is missing)");
      }
    }
    layout.columns.push_back(it->second);
  }
  return layout;
}

// Parses one frame line (line number `ln`): its index cell into `index` (and `frame` for a
// frame column), its observations into `row` (width * S entries, NaN = missing). `cells` is
// scratch space reused across lines.
void parse_row(const SensorCsvLayout& layout, const std::string& line, int ln, double& index, long long& frame,
               Eigen::Ref<Eigen::RowVectorXd, 0, Eigen::InnerStride<>> row, std::vector<double>& cells) {
  const std::string& path = layout.path;
  const std::vector<std::string>& header = layout.header;
  const std::vector<std::string>& sensor_names = layout.sensor_names;
  const int S = static_cast<int>(sensor_names.size());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  cells.resize(header.size());
  const std::vector<std::string> raw = split_cells(line);
  if (raw.size() != header.size()) {
    throw Error(where(path, ln, static_cast<int>(std::min(raw.size(), header.size())) + 1) + "expected " +
                std::to_string(header.size()) + " cells as in the header, found " + std::to_string(raw.size()));
  }
  {
    // The frame cell is parsed as the integer it is stored as (a double would turn
    // 9223372036854775807 into -9223372036854775808 on output and 1.5 into 1).
    const std::string& cell = raw[0];
    if (cell.empty() || lower(cell) == "nan") throw Error(where(path, ln, 1) + "the " + layout.index_column + " cell must not be empty");
    if (layout.index_column == "frame") {
      long long f = 0;
      const char* b = cell.data();
      const char* e = b + cell.size();
      const auto [ptr, ec] = std::from_chars(b, e, f);
      if (ec != std::errc() || ptr != e) {
        throw Error(where(path, ln, 1) + "expected a frame number (an integer in [" +
                    std::to_string(std::numeric_limits<long long>::min()) + ", " +
                    std::to_string(std::numeric_limits<long long>::max()) + "]) in column '" + header[0] +
                    "', found '" + cell + "'" +
                    (ec == std::errc::result_out_of_range ? " (out of range)" : "") +
                    "; use a 'time' column for times in seconds");
      }
      frame = f;
    }
  }
  for (std::size_t c = 0; c < raw.size(); ++c) {
    const std::string& cell = raw[c];
    if (cell.empty() || lower(cell) == "nan") {
      cells[c] = nan;
      continue;
    }
    const char* b = cell.data();
    if (*b == '+') ++b;
    double v;
    auto [ptr, ec] = std::from_chars(b, cell.data() + cell.size(), v);
    if (ec != std::errc() || ptr != cell.data() + cell.size() || !std::isfinite(v)) {
      throw Error(where(path, ln, static_cast<int>(c) + 1) + "expected a number (or empty / nan for a missing value) in column '" +
                  header[c] + "', found '" + cell + "'");
    }
    cells[c] = v;
  }
  index = cells[0];
  for (int i = 0; i < S; ++i) {
    const SensorColumns& sc = layout.columns[static_cast<std::size_t>(i)];
    Eigen::Vector2d pr(nan, nan);
    Eigen::Vector3d g(nan, nan, nan);
    bool have_g = false;
    if (sc.group == Group::PitchRoll) {
      pr << cells[sc.col[0]], cells[sc.col[1]];
      // The accepted ranges (docs/formats.md "Sensor CSV"; kMaxPitchDeg, kMaxRollDeg).
      if (std::abs(pr[0]) > kMaxPitchDeg) {
        throw Error(where(path, ln, sc.col[0] + 1) + "pitch of sensor '" + sensor_names[i] +
                    "' must be in [-180, 180] degrees (nominally [-90, 90]), found " + raw[sc.col[0]] +
                    " (leave the cell empty for a missing value)");
      }
      if (std::abs(pr[1]) > kMaxRollDeg) {
        throw Error(where(path, ln, sc.col[1] + 1) + "roll of sensor '" + sensor_names[i] +
                    "' must be in [-360, 360] degrees (nominally [-180, 180]), found " + raw[sc.col[1]] +
                    " (leave the cell empty for a missing value)");
      }
    } else if (sc.group == Group::Gravity) {
      g << cells[sc.col[0]], cells[sc.col[1]], cells[sc.col[2]];
      if (g.allFinite()) {
        if (!std::isfinite(g.norm())) {
          throw Error(where(path, ln, sc.col[0] + 1) + "gravity vector of sensor '" + sensor_names[i] +
                      "' is too large to normalise (its length overflows)");
        }
        if (g.norm() < 1e-9) throw Error(where(path, ln, sc.col[0] + 1) + "gravity vector of sensor '" + sensor_names[i] + "' is zero");
        g.normalize();
      } else {
        g.setConstant(nan);
      }
      have_g = true;
    } else {
      Eigen::Quaterniond q(cells[sc.col[0]], cells[sc.col[1]], cells[sc.col[2]], cells[sc.col[3]]);
      if (q.coeffs().allFinite()) {
        if (!std::isfinite(q.norm())) {
          throw Error(where(path, ln, sc.col[0] + 1) + "quaternion of sensor '" + sensor_names[i] +
                      "' is too large to normalise (its length overflows)");
        }
        if (q.norm() < 1e-9) throw Error(where(path, ln, sc.col[0] + 1) + "quaternion of sensor '" + sensor_names[i] + "' is zero");
        q.normalize();
        // Sensor -> Z-up world; gravity in the sensor frame = q^T (0, 0, -1).
        g = q.conjugate() * Eigen::Vector3d(0, 0, -1);
      }
      have_g = true;
    }
    if (layout.kind == Observation::PitchRoll) {
      if (have_g) pr = g.allFinite() ? pitch_roll_from_gravity(g) : Eigen::Vector2d(nan, nan);
      row.segment<2>(2 * i) = pr.transpose();
    } else {
      if (!have_g) {
        g = (std::isfinite(pr[0]) && std::isfinite(pr[1])) ? gravity_from_pitch_roll(pr[0], pr[1])
                                                            : Eigen::Vector3d(nan, nan, nan);
      }
      row.segment<3>(3 * i) = g.transpose();
    }
  }
}

std::string empty_csv_message(const std::string& path) {
  return where(path, 1, 1) + "empty sensor CSV; expected a header line 'frame,<sensor>.pitch,...'";
}

}  // namespace

SensorStream parse_sensor_csv(const std::string& text, const std::string& path,
                              const std::vector<std::string>& sensor_names, Observation kind) {
  std::vector<std::pair<int, std::string>> lines;  // (line number, content)
  {
    std::size_t start = 0;
    int n = 0;
    while (start <= text.size()) {
      std::size_t e = text.find('\n', start);
      if (e == std::string::npos) e = text.size();
      ++n;
      std::string l = text.substr(start, e - start);
      if (!l.empty() && l.back() == '\r') l.pop_back();
      if (is_content_line(l)) lines.emplace_back(n, l);
      if (e == text.size()) break;
      start = e + 1;
    }
  }
  if (lines.empty()) throw Error(empty_csv_message(path));
  const SensorCsvLayout layout = parse_header(lines[0].second, lines[0].first, path, sensor_names, kind);
  SensorStream out;
  out.kind = kind;
  out.sensors = sensor_names;
  out.index_column = layout.index_column;
  const Eigen::Index N = static_cast<Eigen::Index>(lines.size()) - 1;
  const int S = static_cast<int>(sensor_names.size());
  const int w = observation_width(kind);
  out.index.resize(N);
  if (out.index_column == "frame") out.frames.resize(static_cast<std::size_t>(N));
  out.observations.resize(N, w * S);
  std::vector<double> cells;
  long long frame = 0;
  for (Eigen::Index r = 0; r < N; ++r) {
    auto row = out.observations.row(r);
    parse_row(layout, lines[static_cast<std::size_t>(r) + 1].second, lines[static_cast<std::size_t>(r) + 1].first,
              out.index[r], frame, row, cells);
    if (out.index_column == "frame") out.frames[static_cast<std::size_t>(r)] = frame;
  }
  return out;
}

struct SensorCsvReader::Impl {
  SensorCsvLayout layout;
  std::vector<double> cells;
  std::string line;
};

SensorCsvReader::SensorCsvReader(std::istream& in, std::string path, const std::vector<std::string>& sensor_names,
                                 Observation kind)
    : in_(in), impl_(std::make_unique<Impl>()) {
  while (std::getline(in_, impl_->line)) {
    ++line_;
    if (!impl_->line.empty() && impl_->line.back() == '\r') impl_->line.pop_back();
    if (!is_content_line(impl_->line)) continue;
    impl_->layout = parse_header(impl_->line, line_, path, sensor_names, kind);
    return;
  }
  if (in_.bad()) throw Error(path + ": read error after line " + std::to_string(line_));
  throw Error(empty_csv_message(path));
}

SensorCsvReader::~SensorCsvReader() = default;

const std::string& SensorCsvReader::index_column() const { return impl_->layout.index_column; }
const std::string& SensorCsvReader::path() const { return impl_->layout.path; }
Eigen::Index SensorCsvReader::width() const {
  return observation_width(impl_->layout.kind) * static_cast<Eigen::Index>(impl_->layout.sensor_names.size());
}

bool SensorCsvReader::read_line() {
  while (std::getline(in_, impl_->line)) {
    ++line_;
    if (!impl_->line.empty() && impl_->line.back() == '\r') impl_->line.pop_back();
    if (is_content_line(impl_->line)) return true;
  }
  if (in_.bad()) throw Error(impl_->layout.path + ": read error after line " + std::to_string(line_));
  return false;
}

void SensorCsvReader::parse_line(SensorFrame& frame) {
  frame.observation.resize(width());
  frame.line = line_;
  frame.frame = 0;
  Eigen::Map<Eigen::RowVectorXd> row(frame.observation.data(), frame.observation.size());
  parse_row(impl_->layout, impl_->line, line_, frame.index, frame.frame, row, impl_->cells);
  ++frames_;
}

bool SensorCsvReader::next(SensorFrame& frame) {
  if (!read_line()) return false;
  parse_line(frame);
  return true;
}

SensorStream read_sensor_csv(const std::string& path, const std::vector<std::string>& sensor_names, Observation kind) {
  return parse_sensor_csv(io::read_file(path, "sensor CSV"), path, sensor_names, kind);
}

namespace {
void put_number(std::string& out, double v) {
  if (!std::isfinite(v)) return;  // missing -> empty cell
  char buf[32];
  const int n = std::snprintf(buf, sizeof buf, "%.9g", v);
  out.append(buf, static_cast<std::size_t>(n));
}
}  // namespace

std::string format_sensor_csv(const SensorStream& s) {
  std::string out = s.index_column.empty() ? "frame" : s.index_column;
  const int w = observation_width(s.kind);
  for (const auto& name : s.sensors) {
    if (s.kind == Observation::PitchRoll) {
      out += "," + name + ".pitch," + name + ".roll";
    } else {
      out += "," + name + ".gx," + name + ".gy," + name + ".gz";
    }
  }
  out += '\n';
  if (s.observations.cols() != w * static_cast<Eigen::Index>(s.sensors.size()) || s.index.size() != s.observations.rows()) {
    throw Error("format_sensor_csv: observations are " + std::to_string(s.observations.rows()) + " x " +
                std::to_string(s.observations.cols()) + ", expected " + std::to_string(s.index.size()) + " x " +
                std::to_string(w * s.sensors.size()));
  }
  for (Eigen::Index r = 0; r < s.observations.rows(); ++r) {
    put_number(out, s.index[r]);
    for (Eigen::Index c = 0; c < s.observations.cols(); ++c) {
      out += ',';
      put_number(out, s.observations(r, c));
    }
    out += '\n';
  }
  return out;
}

void write_sensor_csv(const std::string& path, const SensorStream& s) {
  io::write_file_atomically(path, format_sensor_csv(s));
}

std::string format_quaternion_csv(const std::vector<std::string>& names, const Eigen::MatrixXd& q_yup) {
  std::string out = "frame";
  for (const auto& n : names) out += "," + n + ".qw," + n + ".qx," + n + ".qy," + n + ".qz";
  out += '\n';
  const Eigen::Quaterniond c = yup_to_zup();
  for (Eigen::Index r = 0; r < q_yup.rows(); ++r) {
    out += std::to_string(r);
    for (std::size_t i = 0; i < names.size(); ++i) {
      Eigen::Quaterniond q = (c * quat_at(q_yup, r, static_cast<Eigen::Index>(i))).normalized();
      for (double v : {q.w(), q.x(), q.y(), q.z()}) {
        out += ',';
        put_number(out, v);
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace manitrack::data
