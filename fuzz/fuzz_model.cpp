// libFuzzer target: the model file reader and the estimator it restores. An input that
// starts with the model magic is read as it is (header checks); any other input is taken as a
// payload and given a valid header with its checksum, so that mutations reach the parser
// and the plugins' load functions instead of stopping at the checksum. A model that loads is
// run for a few frames: no NaN may come out of a model that the reader accepted.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <string>

#include "manitrack/baselines/baselines.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/registry.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/version.hpp"

using namespace manitrack;
using namespace manitrack::engine;

namespace {
const PluginRegistry& registry() {
  static const PluginRegistry r([] {
    PluginRegistry::Options o;
    o.use_environment = false;
    o.use_install_prefix = false;
    return o;
  }());
  return r;
}

std::string with_header(const std::string& payload) {
  const std::uint64_t h = model_checksum(payload.data(), payload.size());
  std::string out("MTMODEL\x1a", 8);
  auto put = [&](auto v) { out.append(reinterpret_cast<const char*>(&v), sizeof v); };
  put(static_cast<std::uint32_t>(kModelFormatVersion));
  put(static_cast<std::uint32_t>(MANITRACK_SDK_ABI_VERSION));
  put(static_cast<std::uint64_t>(payload.size()));
  put(h);
  return out + payload;
}
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool registered = [] {
    register_compound_methods();
    baselines::register_baseline_methods();
    return true;
  }();
  (void)registered;
  std::string bytes(reinterpret_cast<const char*>(data), size);
  if (bytes.compare(0, 8, std::string("MTMODEL\x1a", 8)) != 0) bytes = with_header(bytes);
  try {
    const ModelFile model = parse_model(bytes, "fuzz.mtm");
    std::unique_ptr<Estimator> estimator = load_estimator(model, registry());
    if (estimator->sensor_dim() < 1 || estimator->sensor_dim() > 64) return 0;
    estimator->reset(1);
    FrameEstimate est;
    Eigen::VectorXd s = Eigen::VectorXd::Constant(estimator->sensor_dim(), 10.0);
    for (int t = 0; t < 3; ++t) {
      estimator->step(s, est);
      if (!est.pose.allFinite() || !std::isfinite(est.confidence)) std::abort();
      s[t % s.size()] = std::numeric_limits<double>::quiet_NaN();
    }
  } catch (const Error&) {
  }
  return 0;
}
