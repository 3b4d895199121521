#include "manitrack/engine/model_file.hpp"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>

#include "manitrack/engine/io.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/version.hpp"

namespace manitrack::engine {
namespace {

constexpr char kMagic[8] = {'M', 'T', 'M', 'O', 'D', 'E', 'L', '\x1a'};
constexpr std::size_t kHeaderSize = 32;

std::uint64_t fnv1a(const char* data, std::size_t n) {
  std::uint64_t h = 1469598103934665603ull;
  for (std::size_t i = 0; i < n; ++i) {
    h ^= static_cast<unsigned char>(data[i]);
    h *= 1099511628211ull;
  }
  return h;
}

// ---- writing
struct Writer {
  std::string out;
  template <class T>
  void pod(T v) {
    char buf[sizeof(T)];
    std::memcpy(buf, &v, sizeof(T));
    out.append(buf, sizeof(T));
  }
  void str(const std::string& s) {
    pod<std::uint64_t>(s.size());
    out += s;
  }
  void strings(const std::vector<std::string>& v) {
    pod<std::uint64_t>(v.size());
    for (const auto& s : v) str(s);
  }
  void archive(const StateArchive& ar) {
    str(ar.plugin);
    pod<std::int64_t>(ar.state_version);
    pod<std::uint64_t>(ar.entries().size());
    for (const auto& [key, value] : ar.entries()) {
      str(key);
      pod<std::uint8_t>(static_cast<std::uint8_t>(value.index()));
      switch (value.index()) {
        case 0: pod<std::int64_t>(std::get<0>(value)); break;
        case 1: pod<double>(std::get<1>(value)); break;
        case 2: str(std::get<2>(value)); break;
        case 3: {
          const Eigen::MatrixXd& m = std::get<3>(value);
          pod<std::int64_t>(m.rows());
          pod<std::int64_t>(m.cols());
          out.append(reinterpret_cast<const char*>(m.data()), sizeof(double) * static_cast<std::size_t>(m.size()));
          break;
        }
      }
    }
  }
};

// ---- reading, every read bounds-checked
struct Reader {
  const std::string& bytes;
  std::size_t pos;
  const std::string& name;

  [[noreturn]] void fail(const std::string& what) const {
    throw Error("model file '" + name + "' is corrupt at byte " + std::to_string(pos) + ": " + what);
  }
  void need(std::size_t n, const char* what) const {
    if (n > bytes.size() - pos) fail(std::string("expected ") + std::to_string(n) + " more bytes for " + what);
  }
  template <class T>
  T pod(const char* what) {
    need(sizeof(T), what);
    T v;
    std::memcpy(&v, bytes.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
  std::string str(const char* what) {
    const auto n = pod<std::uint64_t>(what);
    need(n, what);
    std::string s = bytes.substr(pos, n);
    pos += n;
    return s;
  }
  std::vector<std::string> strings(const char* what) {
    const auto n = pod<std::uint64_t>(what);
    if (n > bytes.size()) fail(std::string("implausible count for ") + what);
    std::vector<std::string> v;
    for (std::uint64_t i = 0; i < n; ++i) v.push_back(str(what));
    return v;
  }
  StateArchive archive(const char* what) {
    StateArchive ar;
    ar.plugin = str(what);
    ar.state_version = static_cast<int>(pod<std::int64_t>(what));
    const auto n = pod<std::uint64_t>(what);
    if (n > bytes.size()) fail(std::string("implausible entry count in ") + what);
    for (std::uint64_t i = 0; i < n; ++i) {
      std::string key = str(what);
      const auto tag = pod<std::uint8_t>(what);
      switch (tag) {
        case 0: ar.entries()[key] = pod<std::int64_t>(what); break;
        case 1: {
          const double v = pod<double>(what);
          if (!std::isfinite(v)) fail("number '" + key + "' in " + what + " is not finite (NaN or infinite)");
          ar.entries()[key] = v;
          break;
        }
        case 2: ar.entries()[key] = str(what); break;
        case 3: {
          const auto rows = pod<std::int64_t>(what);
          const auto cols = pod<std::int64_t>(what);
          // Each dimension is bounded by the file size even for an empty matrix (0 x 2^60 holds
          // no bytes, but every loop over its columns would run forever: found by fuzz_model).
          if (rows < 0 || cols < 0 || static_cast<std::uint64_t>(rows) > bytes.size() ||
              static_cast<std::uint64_t>(cols) > bytes.size() ||
              (rows > 0 && static_cast<std::uint64_t>(cols) > bytes.size() / 8 / rows)) {
            fail("implausible matrix size " + std::to_string(rows) + " x " + std::to_string(cols) + " for '" + key +
                 "'");
          }
          const std::size_t n_bytes = sizeof(double) * static_cast<std::size_t>(rows * cols);
          need(n_bytes, what);
          Eigen::MatrixXd m(rows, cols);
          if (n_bytes > 0) std::memcpy(m.data(), bytes.data() + pos, n_bytes);  // an empty matrix has no data()
          // A checksum proves the bytes are the ones written, not that they are numbers: a NaN
          // in a stored matrix would reach every output. Nothing this engine saves is NaN.
          for (Eigen::Index i = 0; i < m.size(); ++i) {
            if (!std::isfinite(m.data()[i])) {
              fail("matrix '" + key + "' in " + what + " holds a non-finite value (NaN or infinite) at row " +
                   std::to_string(i % rows) + ", column " + std::to_string(i / rows));
            }
          }
          pos += n_bytes;
          ar.entries()[key] = std::move(m);
          break;
        }
        default:
          fail("unknown entry type " + std::to_string(tag) + " for '" + key + "' in " + what);
      }
    }
    return ar;
  }
};

}  // namespace

std::vector<std::string> SensorSetup::sensor_names() const {
  std::vector<std::string> names;
  for (const auto& s : sensors) names.push_back(s.name);
  return names;
}

std::string serialize_model(const ModelFile& model) {
  Writer p;
  p.str(MANITRACK_SDK_VERSION_STRING);
  p.str(model.method);
  p.str(model.config_text);
  p.strings(model.activities);
  p.pod<std::uint32_t>(model.sensors.observation == data::Observation::Gravity ? 1 : 0);
  p.pod<std::uint64_t>(model.sensors.sensors.size());
  for (const auto& s : model.sensors.sensors) {
    p.str(s.name);
    p.str(s.segment);
    p.str(s.toward);
    p.str(s.side);
  }
  p.strings(model.sensors.columns);
  p.pod<std::uint8_t>(model.body ? 1 : 0);
  if (model.body) {
    StateArchive body;
    model.body->save(body);
    p.archive(body);
  }
  p.archive(model.estimator);

  Writer h;
  h.out.append(kMagic, sizeof kMagic);
  h.pod<std::uint32_t>(kModelFormatVersion);
  h.pod<std::uint32_t>(MANITRACK_SDK_ABI_VERSION);
  h.pod<std::uint64_t>(p.out.size());
  h.pod<std::uint64_t>(fnv1a(p.out.data(), p.out.size()));
  return h.out + p.out;
}

ModelFile parse_model(const std::string& bytes, const std::string& name) {
  if (bytes.size() < kHeaderSize) {
    if (bytes.size() >= sizeof kMagic && std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
      throw Error("'" + name + "' is not a manitrack model file (wrong magic bytes)");
    }
    throw Error("model file '" + name + "' is truncated: " + std::to_string(bytes.size()) +
                " bytes, shorter than the 32-byte header");
  }
  if (std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    throw Error("'" + name + "' is not a manitrack model file (wrong magic bytes; expected a file written by "
                "manitrack-train)");
  }
  Reader r{bytes, sizeof kMagic, name};
  ModelFile model;
  model.format_version = r.pod<std::uint32_t>("format version");
  if (model.format_version != kModelFormatVersion) {
    throw Error("model file '" + name + "' has format version " + std::to_string(model.format_version) +
                ", this build reads version " + std::to_string(kModelFormatVersion) + "; retrain the model");
  }
  model.sdk_abi = r.pod<std::uint32_t>("SDK ABI version");
  // ABI 3 changed only ParameterSpec (declared ranges), which no model file holds: a model
  // written by an ABI 2 build reads the same.
  if (model.sdk_abi != MANITRACK_SDK_ABI_VERSION && !(model.sdk_abi == 2 && MANITRACK_SDK_ABI_VERSION == 3)) {
    throw Error("model file '" + name + "' was written with plugin SDK ABI " + std::to_string(model.sdk_abi) +
                ", this build uses ABI " + std::to_string(MANITRACK_SDK_ABI_VERSION) +
                "; plugin states may differ: retrain the model");
  }
  const auto size = r.pod<std::uint64_t>("payload size");
  const auto checksum = r.pod<std::uint64_t>("checksum");
  if (bytes.size() - kHeaderSize != size) {
    throw Error("model file '" + name + "' is " +
                std::string(bytes.size() - kHeaderSize < size ? "truncated" : "followed by extra bytes") +
                ": the header announces " + std::to_string(size) + " bytes of payload, the file has " +
                std::to_string(bytes.size() - kHeaderSize));
  }
  if (fnv1a(bytes.data() + kHeaderSize, size) != checksum) {
    throw Error("model file '" + name + "' is corrupt: its checksum does not match its contents");
  }
  model.sdk_version = r.str("SDK version");
  model.method = r.str("method name");
  model.config_text = r.str("config text");
  model.activities = r.strings("activity names");
  const auto obs = r.pod<std::uint32_t>("observation kind");
  if (obs > 1) r.fail("unknown observation kind " + std::to_string(obs));
  model.sensors.observation = obs == 1 ? data::Observation::Gravity : data::Observation::PitchRoll;
  const auto n_sensors = r.pod<std::uint64_t>("sensor count");
  if (n_sensors > 10000) r.fail("implausible sensor count");
  for (std::uint64_t i = 0; i < n_sensors; ++i) {
    data::SensorSpec s;
    s.name = r.str("sensor name");
    s.segment = r.str("sensor segment");
    s.toward = r.str("sensor bone end");
    s.side = r.str("sensor side");
    if (s.side != "left" && s.side != "right") r.fail("sensor side '" + s.side + "' is neither left nor right");
    model.sensors.sensors.push_back(std::move(s));
  }
  model.sensors.columns = r.strings("sensor columns");
  if (r.pod<std::uint8_t>("body flag") != 0) {
    StateArchive body = r.archive("body model");
    model.body = std::make_shared<const data::BodyModel>(data::BodyModel::load(body));
  }
  model.estimator = r.archive("estimator state");
  if (r.pos != bytes.size()) r.fail("unexpected bytes after the estimator state");
  return model;
}

void write_model_file(const std::string& path, const ModelFile& model) {
  io::write_file_atomically(path, serialize_model(model));
}

ModelFile read_model_file(const std::string& path) { return parse_model(io::read_file(path, "model file"), path); }

std::unique_ptr<Estimator> load_estimator(const ModelFile& model, const PluginRegistry& registry) {
  const MethodEntry& entry = find_method(model.method);
  try {
    return entry.load(model.estimator, registry);
  } catch (const Error& e) {
    throw Error("cannot load the '" + model.method + "' model: " + e.what());
  }
}

}  // namespace manitrack::engine
