// Sensor stream CSV (recorded or synthesised input to the tracker). Format:
// docs/formats.md "Sensor CSV". Summary:
//  * First line: header, comma separated column names. The first column is `frame`
//    (integer index) or `time` (seconds). Then, per sensor, one group of columns:
//      <sensor>.pitch,<sensor>.roll               degrees (sensors.hpp conventions)
//      <sensor>.gx,<sensor>.gy,<sensor>.gz        gravity direction in the sensor frame
//      <sensor>.qw,<sensor>.qx,<sensor>.qy,<sensor>.qz
//          orientation quaternion, sensor -> world, world Z UP (ENU-like, the usual IMU
//          convention); yaw/heading is ignored.
//    Groups may come in any order; every sensor of the expected set must be present.
//  * One line per frame, same number of cells as the header. An empty cell or `nan`
//    (any case) is a missing value -> NaN (a dropout), never 0. A quaternion with any
//    missing component is missing as a whole.
//  * LF or CRLF line ends; blank lines at the end are ignored; `#` starts a comment line.
// Errors: manitrack::Error "<file>:<line>:<column>: " + what was expected.
#pragma once

#include <iosfwd>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/data/sensors.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::data {

struct SensorStream {
  std::string index_column;        // "frame" or "time"
  Eigen::VectorXd index;           // per frame: the frame index or the time in seconds
  std::vector<long long> frames;   // index_column "frame": the frame cells as read (exact integers)
  Eigen::MatrixXd observations;    // N x (width * S) in the expected sensor order, NaN = missing
  Observation kind = Observation::PitchRoll;
  std::vector<std::string> sensors;
};

// Reads `path`, converting every sensor group to `kind` for the sensors named in
// `sensor_names` (in that order). Throws on: missing file, empty file, missing or bad
// header, unknown sensor or column, incomplete group, wrong cell count, non-number.
// Accepted angle ranges (the conventions' [-90, 90] and (-180, 180], with 1e-6 degrees of slack
// for values written with 9 significant digits). Outside: an Error naming file:line:column.
// Accepted magnitudes: one turn beyond the nominal range either way. Nominally pitch is in
// [-90, 90] and roll in [-180, 180], but a noisy measurement near the ends steps past them
// (manitrack-synth's noisy virtual sensors do: 2 degrees of noise on a roll near 180); a value
// beyond these is not an angle at all (1e100 would turn every later estimate to NaN).
constexpr double kMaxPitchDeg = 180.0;
constexpr double kMaxRollDeg = 360.0;

// Thrown (a manitrack::Error) when the header does not name the expected sensor set (an
// unknown sensor, an expected sensor without columns): the one error where naming the set a
// model was trained for helps. Every other error is about the file itself.
class SensorSetMismatch : public Error {
 public:
  using Error::Error;
};

SensorStream read_sensor_csv(const std::string& path, const std::vector<std::string>& sensor_names,
                             Observation kind);
SensorStream parse_sensor_csv(const std::string& text, const std::string& path,
                              const std::vector<std::string>& sensor_names, Observation kind);

// One frame line of a sensor CSV, as SensorCsvReader reads it.
struct SensorFrame {
  double index = 0;            // the frame index or the time in seconds
  long long frame = 0;         // index column "frame": the frame cell as read (exact integer)
  Eigen::VectorXd observation; // width * S entries in the expected sensor order, NaN = missing
  int line = 0;                // its line number in the file (1-based)
};

// The incremental reader for a live stream (manitrack-track --stream): the header once, at
// construction, then one frame line per next(), with the same rules and messages as
// parse_sensor_csv (blank and '#' lines skipped, true file:line:column in every error).
// Throws SensorSetMismatch / manitrack::Error like parse_sensor_csv; an empty input (no header)
// is an error; a read error of the stream is an Error naming the last line read.
class SensorCsvReader {
 public:
  SensorCsvReader(std::istream& in, std::string path, const std::vector<std::string>& sensor_names,
                  Observation kind);
  ~SensorCsvReader();
  SensorCsvReader(const SensorCsvReader&) = delete;
  SensorCsvReader& operator=(const SensorCsvReader&) = delete;

  // The next frame, false at the end of the input: read_line() then parse_line().
  bool next(SensorFrame& frame);
  // The two steps of next(), for a caller that times the work on a frame apart from the wait
  // for it: read_line() reads up to the next frame line (false at the end), parse_line()
  // parses that line into `frame` (throws with its file:line:column).
  bool read_line();
  void parse_line(SensorFrame& frame);
  const std::string& index_column() const;  // "frame" or "time"
  const std::string& path() const;
  Eigen::Index width() const;               // entries of SensorFrame::observation
  long long frames_read() const { return frames_; }
  int line() const { return line_; }        // lines read so far

 private:
  struct Impl;
  std::istream& in_;
  std::unique_ptr<Impl> impl_;
  int line_ = 0;
  long long frames_ = 0;
};

// Writes a stream (index column `frame` or `time`, then the observation columns of `kind`).
// NaN is written as an empty cell. Numbers with 9 significant digits.
void write_sensor_csv(const std::string& path, const SensorStream& stream);
std::string format_sensor_csv(const SensorStream& stream);

// Writes sensor orientations (N x 4S, sensor -> world Y-up, as SensorModel::orientations)
// as quaternion columns in the Z-up convention of the format.
std::string format_quaternion_csv(const std::vector<std::string>& sensor_names, const Eigen::MatrixXd& orient_yup);

// The fixed rotation from the BVH Y-up world to the CSV Z-up world:
// (x, y, z)_yup -> (z, x, y)_zup, i.e. up +Y -> +Z.
Eigen::Quaterniond yup_to_zup();

}  // namespace manitrack::data
