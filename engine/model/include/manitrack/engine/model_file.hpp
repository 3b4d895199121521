// The model file (*.mtm): one trained method in one versioned binary file.
//
// Layout (little-endian):
//   offset 0   8 bytes  magic "MTMODEL\x1a"
//          8   u32      format version (kModelFormatVersion)
//         12   u32      SDK ABI version of the writer (MANITRACK_SDK_ABI_VERSION)
//         16   u64      payload size in bytes
//         24   u64      checksum of the payload (FNV-1a 64 over 8-byte words in 4 lanes,
//                       model_file.cpp checksum())
//         32   payload: sdk version string, method name, resolved config text, activity names,
//                       sensor set (observation kind, per sensor name/segment/toward, column
//                       names), BodyModel state (optional), the estimator's StateArchive (for
//                       the compound model: per activity each plugin's name, version,
//                       parameters and state, see CompoundModel::save).
// Strings are u64 length + bytes; an archive is its plugin name, state version, entry count
// and per entry key, type tag (0 int64, 1 double, 2 string, 3 matrix, 4 shared-row matrix)
// and value (a matrix: i64 rows, i64 cols, rows*cols IEEE doubles column-major, so reloaded
// numbers are bit-identical). A matrix of >= 8 rows and >= 2 columns is written as tag 4:
// rows, cols, u64 new rows, u64 segments, per segment u32 source (an earlier tag-4 matrix
// of the same archive by ordinal, or 0xffffffff = this matrix's new rows), i64 destination
// first row and step, i64 source first row and step, i64 count; then the new rows
// column-major. Rows are shared bit for bit: a readout that keeps every 2nd training row, or
// the five copies of a manifold's latent coordinates, are stored once (docs/formats.md).
//
// Writing goes to "<path>.tmp-<pid>" and is renamed over <path> only when complete, so a
// failed run never replaces a good model. Reading checks, in order: the file opens, the magic,
// the format version, the SDK ABI, the payload size (truncation), the checksum (corruption),
// then parses with bounds checks; each failure is a manitrack::Error naming the file.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "manitrack/data/pose.hpp"
#include "manitrack/data/sensors.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/sdk/archive.hpp"

namespace manitrack::engine {

constexpr std::uint32_t kModelFormatVersion = 3;  // 2: sensor side (mounting mirror) stored; 3: shared rows,
                                                  // word-wise checksum

// The sensors a model was trained for; a sensor stream must provide exactly these.
struct SensorSetup {
  data::Observation observation = data::Observation::PitchRoll;
  std::vector<data::SensorSpec> sensors;  // in column order
  std::vector<std::string> columns;       // d_s names, e.g. "left_forearm.pitch"
  std::vector<std::string> sensor_names() const;
};

struct ModelFile {
  std::string method;                            // method table name
  std::string config_text;                       // the resolved config it was trained with
  std::vector<std::string> activities;
  SensorSetup sensors;
  std::shared_ptr<const data::BodyModel> body;   // decodes poses to rotations/positions; may be null
  StateArchive estimator;                        // Estimator::save()
  // Filled by read_model_file:
  std::uint32_t format_version = kModelFormatVersion;
  std::uint32_t sdk_abi = 0;
  std::string sdk_version;
};

// Throws manitrack::Error (naming the path) when the file cannot be written; the target is
// untouched in that case.
void write_model_file(const std::string& path, const ModelFile& model);
ModelFile read_model_file(const std::string& path);
// Byte-level versions (for tests and in-memory use). `name` stands for the file in messages.
std::string serialize_model(const ModelFile& model);
ModelFile parse_model(const std::string& bytes, const std::string& name);

// The header's payload checksum (FNV-1a 64 over 8-byte words in 4 lanes; for tools that build
// a header, e.g. fuzz/fuzz_model.cpp).
std::uint64_t model_checksum(const char* data, std::size_t size);

// Recreates the estimator through the method table (the app must have registered the
// method, see estimator.hpp).
std::unique_ptr<Estimator> load_estimator(const ModelFile& model, const PluginRegistry& registry);
// The same, moving the estimator state out of `model` (model.estimator is left empty) so the
// trained matrices are not copied on the way into the plugins: for apps that load a model to
// track with it (manitrack-track).
std::unique_ptr<Estimator> take_estimator(ModelFile& model, const PluginRegistry& registry);

}  // namespace manitrack::engine
