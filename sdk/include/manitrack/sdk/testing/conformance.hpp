// Conformance checks for a plugin, outside the engine: what every plugin of a kind must do
// for the engine to train, save, reload and track with it (docs/plugins.md "Checking a plugin").
//
// Header-only, built on the public SDK headers alone, so a plugin author can run it from their
// own unit test on a descriptor they link in:
//
//   #include <manitrack/sdk/testing/conformance.hpp>
//   extern "C" const manitrack::PluginDescriptor* manitrack_plugin_descriptor();
//   const auto report = manitrack::testing::check_plugin(*manitrack_plugin_descriptor());
//   std::cout << report.text();   // one line per check
//   assert(report.passed());
//
// or on the built library with the installed app `manitrack-plugin-check lib<name>.so`, which
// loads it the way the engine does (absolute path, ABI symbol first) and runs these checks.
//
// Every check builds fresh objects through the factory with the plugin's defaults (plus
// ConformanceOptions::parameters), on synthetic data of the kind's shape as the engine uses it:
//   embedder   N x D poses on a closed curve (three loops, two recordings), D = 62 (Bandai)
//   regressor  N x 2 latent inputs (unit variance) -> N x 62 smooth targets
//   prior      N x 2 Gaussian samples
//   dynamics   N x 2 trajectories (six recordings), steps of ~0.06 latent units a frame
// with N = 3000 (an activity of the training set has 3,000-11,000 frames) and queries in blocks
// of 400 rows (the tracker's default particle count). Checks:
//   construct      the factory builds an object of the declared kind from the defaults
//   fit            fit on the synthetic data: shapes, finite outputs, a loose quality bound
//   pure_const     a const call repeated on the same input gives identical bits
//   save_load      save -> fresh object -> load: outputs bit-identical, re-saved archive identical;
//                  an archive with another state_version is refused with manitrack::Error
//   deterministic  two fits from fresh objects: identical archives and outputs; for sample() and
//                  propagate(), the same Rng seed gives identical draws, another seed others
//   nan_input      NaN and infinity in the fit data throw manitrack::Error
//   wrong_shapes   calls before fit, too few rows, mismatched rows or columns throw manitrack::Error
//   threads        the const calls (predict, log_density, sample, propagate, transform, save) run
//                  from several std::threads at once give the serial results bit for bit
//   grouped        (regressors) fit_grouped / predict_grouped / predict_group_sums either keep the
//                  SDK's defaults (group_count() 0, calls throw manitrack::Error) or agree with
//                  predict() and with each other
// A check fails when the plugin throws anything but manitrack::Error where an Error is due, or a
// result differs; "warn" marks what the SDK asks for but the engine does not rely on (an error
// message that does not name the plugin).
#pragma once

#include <cxxabi.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <typeinfo>
#include <utility>
#include <variant>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/capabilities.hpp"
#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/error.hpp"
#include "manitrack/sdk/parameters.hpp"
#include "manitrack/sdk/plugin.hpp"

namespace manitrack::testing {

enum class CheckStatus { Passed, Warned, Failed, Skipped };

inline const char* to_string(CheckStatus s) {
  switch (s) {
    case CheckStatus::Passed: return "pass";
    case CheckStatus::Warned: return "warn";
    case CheckStatus::Failed: return "FAIL";
    case CheckStatus::Skipped: return "skip";
  }
  return "?";
}

struct CheckResult {
  std::string name;
  CheckStatus status = CheckStatus::Passed;
  std::string detail;  // what was found (a failure says what was expected)
  double seconds = 0.0;
};

struct ConformanceReport {
  std::string plugin;
  PluginKind kind = PluginKind::Embedder;
  std::vector<CheckResult> checks;

  bool passed() const {
    return std::none_of(checks.begin(), checks.end(), [](const CheckResult& c) { return c.status == CheckStatus::Failed; });
  }
  const CheckResult* find(const std::string& name) const {
    for (const auto& c : checks) {
      if (c.name == name) return &c;
    }
    return nullptr;
  }
  // One line per check ("  pass  save_load      0.12 s  ..."), then a summary line.
  std::string text() const {
    std::ostringstream out;
    int failed = 0;
    for (const auto& c : checks) {
      failed += c.status == CheckStatus::Failed;
      char head[96];
      std::snprintf(head, sizeof head, "  %s  %-14s %7.2f s  ", to_string(c.status), c.name.c_str(), c.seconds);
      out << head << c.detail << "\n";
    }
    out << plugin << " (" << manitrack::to_string(kind) << "): "
        << (failed ? std::to_string(failed) + " of " + std::to_string(checks.size()) + " checks failed"
                   : "all " + std::to_string(checks.size()) + " checks passed")
        << "\n";
    return out.str();
  }
};

struct ConformanceOptions {
  Eigen::Index rows = 3000;     // N of the synthetic training data
  Eigen::Index pose_dim = 62;   // D: embedder input, regressor output
  Eigen::Index latent_dim = 2;  // d_x: regressor input, prior and dynamics dimension
  Eigen::Index queries = 400;   // rows of a query block (particles per frame)
  int threads = 4;              // for the "threads" check
  int repeats = 8;              // calls per thread
  std::uint64_t seed = 1;       // of the synthetic data and of the Rng handed to the plugin
  // Parameter values used instead of the defaults (as a config section would give them).
  std::map<std::string, std::string> parameters;
  // Called with each check's name before it runs (the app prints where a crash happened).
  std::function<void(const char*)> on_check;
};

// Makes a plugin object from parameter values (the defaults are filled in by the factory).
using PluginFactory = std::function<std::shared_ptr<Plugin>(const std::map<std::string, std::string>&)>;

namespace detail {

// Why a check stops: a failure (or a skip) with its sentence.
struct CheckStop {
  CheckStatus status;
  std::string detail;
};
[[noreturn]] inline void fail(const std::string& why) { throw CheckStop{CheckStatus::Failed, why}; }
[[noreturn]] inline void skip(const std::string& why) { throw CheckStop{CheckStatus::Skipped, why}; }

inline std::string type_name(const std::exception& e) {
  int status = 0;
  const char* mangled = typeid(e).name();
  char* demangled = abi::__cxa_demangle(mangled, nullptr, nullptr, &status);
  std::string out = status == 0 && demangled ? demangled : mangled;
  std::free(demangled);
  return out;
}

inline std::string shape(const Eigen::MatrixXd& m) {
  return std::to_string(m.rows()) + " x " + std::to_string(m.cols());
}

// Same shape and the same bits (NaN payloads and signed zeros included).
inline bool identical(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return a.rows() == b.rows() && a.cols() == b.cols() &&
         (a.size() == 0 || std::memcmp(a.data(), b.data(), sizeof(double) * static_cast<std::size_t>(a.size())) == 0);
}

inline std::string first_difference(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return "shapes " + shape(a) + " and " + shape(b);
  for (Eigen::Index j = 0; j < a.cols(); ++j) {
    for (Eigen::Index i = 0; i < a.rows(); ++i) {
      if (std::memcmp(&a(i, j), &b(i, j), sizeof(double)) != 0) {
        std::ostringstream s;
        s.precision(17);
        s << "(" << i << ", " << j << "): " << a(i, j) << " vs " << b(i, j);
        return s.str();
      }
    }
  }
  return "none";
}

inline void require_identical(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, const std::string& what) {
  if (!identical(a, b)) fail(what + " differ (first difference at " + first_difference(a, b) + ")");
}

// Entry by entry, bit for bit; "" when equal, else the first difference.
inline std::string archive_difference(const StateArchive& a, const StateArchive& b) {
  if (a.plugin != b.plugin) return "plugin '" + a.plugin + "' vs '" + b.plugin + "'";
  if (a.state_version != b.state_version) {
    return "state_version " + std::to_string(a.state_version) + " vs " + std::to_string(b.state_version);
  }
  for (const auto& [key, value] : a.entries()) {
    auto it = b.entries().find(key);
    if (it == b.entries().end()) return "entry '" + key + "' missing from the second";
    if (value.index() != it->second.index()) return "entry '" + key + "' changed type";
    bool same = true;
    if (const auto* m = std::get_if<Eigen::MatrixXd>(&value)) {
      same = identical(*m, std::get<Eigen::MatrixXd>(it->second));
    } else if (const auto* d = std::get_if<double>(&value)) {
      same = std::memcmp(d, &std::get<double>(it->second), sizeof(double)) == 0;
    } else {
      same = value == it->second;
    }
    if (!same) return "entry '" + key + "' differs";
  }
  for (const auto& [key, value] : b.entries()) {
    if (!a.entries().count(key)) return "entry '" + key + "' missing from the first";
  }
  return {};
}

inline StateArchive saved(const Plugin& p) {
  StateArchive ar;
  p.save(ar);
  return ar;
}

// Runs `call`, which must throw manitrack::Error. Returns the message; fails otherwise.
template <class F>
std::string expect_error(const std::string& what, F&& call) {
  try {
    call();
  } catch (const Error& e) {
    return e.what();
  } catch (const CheckStop&) {
    throw;
  } catch (const std::exception& e) {
    fail(what + ": threw " + type_name(e) + " (\"" + e.what() + "\"), expected manitrack::Error");
  } catch (...) {
    fail(what + ": threw a non-standard exception, expected manitrack::Error");
  }
  fail(what + ": accepted, expected manitrack::Error");
}

// ---- synthetic data, deterministic for a seed -------------------------------------------

inline Eigen::MatrixXd gaussian(Rng& rng, Eigen::Index rows, Eigen::Index cols) {
  std::normal_distribution<double> n01(0.0, 1.0);
  Eigen::MatrixXd m(rows, cols);
  for (Eigen::Index j = 0; j < cols; ++j) {
    for (Eigen::Index i = 0; i < rows; ++i) m(i, j) = n01(rng);
  }
  return m;
}

// Poses: three loops of a closed curve through D dimensions (a cyclic motion such as walking),
// in two recordings, with a little noise so that no two rows coincide.
struct PoseData {
  Eigen::MatrixXd Y;
  std::vector<Eigen::Index> starts;
};
inline PoseData poses(const ConformanceOptions& o, std::uint64_t salt = 0) {
  Rng rng(o.seed * 7919 + 11 + salt);
  const Eigen::Index n = o.rows, d = o.pose_dim;
  const Eigen::MatrixXd mix = gaussian(rng, 6, d) / std::sqrt(6.0);
  Eigen::MatrixXd basis(n, 6);
  for (Eigen::Index i = 0; i < n; ++i) {
    const double t = 2.0 * M_PI * 3.0 * static_cast<double>(i) / static_cast<double>(n);
    basis.row(i) << std::cos(t), std::sin(t), 0.5 * std::cos(2 * t), 0.5 * std::sin(2 * t), 0.3 * std::cos(3 * t),
        0.2 * std::sin(t) * std::cos(2 * t);
  }
  PoseData p;
  p.Y = basis * mix + 0.01 * gaussian(rng, n, d);
  p.starts = {0, n / 2};
  return p;
}

// Latent inputs (unit variance per column, as Laplacian Eigenmaps' unit_variance gives) and
// smooth targets z_j = sin(a_j . x + b_j) + noise.
struct RegressionData {
  Eigen::MatrixXd X, Z;
};
inline RegressionData regression(const ConformanceOptions& o, Eigen::Index rows, std::uint64_t salt = 0) {
  Rng rng(o.seed * 104729 + 17 + salt);
  RegressionData r;
  r.X = gaussian(rng, rows, o.latent_dim);
  const Eigen::MatrixXd a = gaussian(rng, o.latent_dim, o.pose_dim) * 0.8;
  const Eigen::MatrixXd b = gaussian(rng, 1, o.pose_dim);
  r.Z = ((r.X * a).rowwise() + b.row(0)).array().sin().matrix() + 0.01 * gaussian(rng, rows, o.pose_dim);
  return r;
}

// Trajectories: six recordings circling at radius ~1 with ~100 frames a turn.
struct TrajectoryData {
  Eigen::MatrixXd X;
  std::vector<Eigen::Index> starts;
};
inline TrajectoryData trajectories(const ConformanceOptions& o) {
  Rng rng(o.seed * 15485863 + 5);
  const Eigen::Index n = o.rows, d = o.latent_dim, recordings = 6;
  TrajectoryData t;
  t.X.resize(n, d);
  const Eigen::MatrixXd noise = 0.005 * gaussian(rng, n, d);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Index rec = i * recordings / n;
    const double phase = 2.0 * M_PI * static_cast<double>(i) / 100.0 + static_cast<double>(rec);
    for (Eigen::Index j = 0; j < d; ++j) {
      t.X(i, j) = (j % 2 == 0 ? std::cos(phase + j / 2) : std::sin(phase + j / 2)) * (1.0 + 0.1 * rec) + noise(i, j);
    }
  }
  for (Eigen::Index r = 0; r < recordings; ++r) {
    const Eigen::Index s = (r * n + recordings - 1) / recordings;
    if (t.starts.empty() || t.starts.back() != s) t.starts.push_back(s);
  }
  return t;
}

inline Eigen::MatrixXd with_value(Eigen::MatrixXd m, double value) {
  m(m.rows() / 2, m.cols() - 1) = value;
  return m;
}

// Runs `call(i)` for i in [0, threads) concurrently, each `repeats` times; returns the results
// of the last repeat of every thread. Exceptions are rethrown in the caller.
template <class F>
std::vector<Eigen::MatrixXd> concurrently(const ConformanceOptions& o, F&& call) {
  const int threads = std::max(2, o.threads);
  std::vector<Eigen::MatrixXd> results(static_cast<std::size_t>(threads));
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(threads));
  std::atomic<int> ready{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      try {
        ready.fetch_add(1);
        while (ready.load() < threads) std::this_thread::yield();  // start together
        for (int r = 0; r < std::max(1, o.repeats); ++r) {
          Eigen::MatrixXd m = call(t);
          if (r > 0 && !identical(m, results[static_cast<std::size_t>(t)])) {
            throw CheckStop{CheckStatus::Failed, "thread " + std::to_string(t) + ": repeat " + std::to_string(r) +
                                                     " differs from the first (" +
                                                     first_difference(m, results[static_cast<std::size_t>(t)]) + ")"};
          }
          results[static_cast<std::size_t>(t)] = std::move(m);
        }
      } catch (...) {
        errors[static_cast<std::size_t>(t)] = std::current_exception();
      }
    });
  }
  for (auto& th : pool) th.join();
  for (auto& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  return results;
}

// Compares concurrent results with the serial ones, thread by thread.
inline void require_serial_equal(const std::vector<Eigen::MatrixXd>& concurrent, const std::vector<Eigen::MatrixXd>& serial,
                                 const std::string& what) {
  for (std::size_t t = 0; t < concurrent.size(); ++t) {
    if (!identical(concurrent[t], serial[t])) {
      fail(what + " from " + std::to_string(concurrent.size()) + " threads at once differ from the serial results " +
           "(thread " + std::to_string(t) + ", first difference at " + first_difference(concurrent[t], serial[t]) + ")");
    }
  }
}

inline Eigen::MatrixXd archive_as_matrix(const StateArchive& ar) {
  // A stand-in for comparing archives through the matrix helpers: one row per entry, the
  // first 4 values of its content (enough to tell that concurrent save() calls agree; the
  // full comparison is archive_difference).
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(ar.entries().size()) + 1, 4);
  m(0, 0) = ar.state_version;
  Eigen::Index i = 1;
  for (const auto& [key, value] : ar.entries()) {
    if (const auto* mat = std::get_if<Eigen::MatrixXd>(&value)) {
      m(i, 0) = static_cast<double>(mat->rows());
      m(i, 1) = static_cast<double>(mat->cols());
      m(i, 2) = mat->size() ? mat->sum() : 0.0;
    } else if (const auto* d = std::get_if<double>(&value)) {
      m(i, 0) = *d;
    } else if (const auto* n = std::get_if<std::int64_t>(&value)) {
      m(i, 0) = static_cast<double>(*n);
    } else {
      m(i, 0) = static_cast<double>(std::hash<std::string>{}(std::get<std::string>(value)) % 1000003);
    }
    m(i, 3) = static_cast<double>(std::hash<std::string>{}(key) % 1000003);
    ++i;
  }
  return m;
}

// ---- the kind-specific parts -------------------------------------------------------------

// What the generic checks need from a kind: how to make one fitted object, the outputs of
// its const calls on the query set (compared bit for bit), and its kind-specific checks.
class KindDriver {
 public:
  KindDriver(const std::string& plugin, PluginKind kind, PluginFactory make, const ConformanceOptions& o)
      : plugin_(plugin), kind_(kind), make_(std::move(make)), o_(o) {}
  virtual ~KindDriver() = default;

  std::shared_ptr<Plugin> make() const {
    std::shared_ptr<Plugin> p = make_(o_.parameters);
    if (!p) fail("the factory returned null");
    if (p->kind() != kind_) {
      fail(std::string("the factory made a ") + manitrack::to_string(p->kind()) + ", the descriptor says " +
           manitrack::to_string(kind_));
    }
    return p;
  }
  // A fitted object on the standard data; `detail` receives what the fit produced.
  virtual std::shared_ptr<Plugin> fitted(std::string* detail) const = 0;
  // Outputs of every const call on the standard queries (for pure_const, save_load,
  // deterministic); the Rng-driven ones use `seed`.
  virtual std::vector<Eigen::MatrixXd> outputs(const Plugin& p, std::uint64_t seed) const = 0;
  virtual std::vector<std::string> output_names() const = 0;
  virtual void nan_input() const = 0;
  virtual void wrong_shapes(std::vector<std::string>& messages) const = 0;
  // One const call for thread `t` (its own query block and Rng seed).
  virtual Eigen::MatrixXd thread_call(const Plugin& p, int t) const = 0;
  virtual std::string thread_call_name() const = 0;
  // Kind-specific extra checks ("grouped" for regressors); none by default.
  virtual std::vector<std::pair<const char*, std::function<std::string()>>> extra_checks() const { return {}; }
  // Whether outputs() draws random numbers (then another seed must give other outputs).
  virtual bool draws() const { return false; }

  const std::string& plugin() const { return plugin_; }

 protected:
  std::string plugin_;
  PluginKind kind_;
  PluginFactory make_;
  ConformanceOptions o_;

  template <class T>
  std::shared_ptr<T> typed(const std::shared_ptr<Plugin>& p) const {
    auto t = std::dynamic_pointer_cast<T>(p);
    if (!t) fail("the object does not derive from the " + std::string(manitrack::to_string(kind_)) + " interface");
    return t;
  }
  template <class T>
  const T& typed(const Plugin& p) const {
    const T* t = dynamic_cast<const T*>(&p);
    if (!t) fail("the object does not derive from the " + std::string(manitrack::to_string(kind_)) + " interface");
    return *t;
  }
  Eigen::MatrixXd query_block(const Eigen::MatrixXd& source, int block) const {
    // Rows of the training data with a small shift, block `block` of `queries` rows (cycled).
    Eigen::MatrixXd q(o_.queries, source.cols());
    for (Eigen::Index i = 0; i < o_.queries; ++i) {
      const Eigen::Index r = (static_cast<Eigen::Index>(block) * o_.queries + i * 7) % source.rows();
      q.row(i) = source.row(r).array() + 0.05 * std::sin(static_cast<double>(i + block));
    }
    return q;
  }
};

class EmbedderDriver final : public KindDriver {
 public:
  using KindDriver::KindDriver;
  std::shared_ptr<Plugin> fitted(std::string* detail) const override {
    const PoseData d = poses(o_);
    auto e = typed<Embedder>(make());
    const Eigen::Index dx = e->latent_dim();
    if (dx < 1) fail("latent_dim() is " + std::to_string(dx) + " after construction, expected >= 1");
    const Eigen::MatrixXd X = e->fit_transform(d.Y, d.starts);
    if (X.rows() != d.Y.rows() || X.cols() != dx) {
      fail("fit_transform returned " + shape(X) + ", expected " + std::to_string(d.Y.rows()) + " x " + std::to_string(dx) +
           " (rows x latent_dim())");
    }
    if (!X.allFinite()) fail("fit_transform returned non-finite values");
    const Eigen::RowVectorXd mean = X.colwise().mean();
    const Eigen::RowVectorXd var = (X.rowwise() - mean).array().square().colwise().mean();
    if ((var.array() <= 0.0).any()) fail("a latent column is constant");
    if (detail) {
      std::ostringstream s;
      s.precision(3);
      s << "fit_transform " << shape(d.Y) << " -> " << shape(X) << ", column variances " << var
        << (e->can_transform() ? ", can_transform" : ", no transform()");
      *detail = s.str();
    }
    return e;
  }
  std::vector<Eigen::MatrixXd> outputs(const Plugin& p, std::uint64_t) const override {
    const auto& e = typed<Embedder>(p);
    std::vector<Eigen::MatrixXd> out{archive_as_matrix(saved(p))};
    if (e.can_transform()) out.push_back(e.transform(query_block(poses(o_).Y, 0)));
    return out;
  }
  std::vector<std::string> output_names() const override { return {"saved state", "transform()"}; }
  void nan_input() const override {
    const PoseData d = poses(o_);
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      auto e = typed<Embedder>(make());
      messages_.push_back(expect_error("fit_transform with a " + std::string(std::isnan(v) ? "NaN" : "inf") + " pose cell",
                                       [&] { e->fit_transform(with_value(d.Y, v), d.starts); }));
    }
  }
  void wrong_shapes(std::vector<std::string>& m) const override {
    const PoseData d = poses(o_);
    auto e = typed<Embedder>(make());
    m.push_back(expect_error("fit_transform on 0 rows", [&] { e->fit_transform(Eigen::MatrixXd(0, o_.pose_dim), {0}); }));
    auto e1 = typed<Embedder>(make());
    m.push_back(expect_error("fit_transform on 1 row", [&] { e1->fit_transform(d.Y.topRows(1), {0}); }));
    auto fresh = typed<Embedder>(make());
    if (fresh->can_transform()) {
      m.push_back(expect_error("transform before fit", [&] { fresh->transform(d.Y.topRows(5)); }));
      auto f = std::static_pointer_cast<Embedder>(fitted(nullptr));
      m.push_back(expect_error("transform with D + 1 columns",
                               [&] { f->transform(Eigen::MatrixXd::Ones(5, o_.pose_dim + 1)); }));
    } else {
      // The SDK's default transform() throws; its message is the SDK's, so it is not counted.
      expect_error("transform() of an embedder without can_transform()", [&] { fresh->transform(d.Y.topRows(5)); });
    }
  }
  Eigen::MatrixXd thread_call(const Plugin& p, int t) const override {
    const auto& e = typed<Embedder>(p);
    if (e.can_transform()) return e.transform(query_block(poses(o_).Y, t));
    return archive_as_matrix(saved(p));
  }
  std::string thread_call_name() const override { return "transform() (or save() without it)"; }
  mutable std::vector<std::string> messages_;
};

class RegressorDriver final : public KindDriver {
 public:
  using KindDriver::KindDriver;
  std::shared_ptr<Plugin> fitted(std::string* detail) const override {
    const RegressionData d = regression(o_, o_.rows);
    auto r = typed<Regressor>(make());
    r->fit(d.X, d.Z);
    if (r->input_dim() != o_.latent_dim || r->output_dim() != o_.pose_dim) {
      fail("after fit on " + shape(d.X) + " -> " + shape(d.Z) + ", input_dim() = " + std::to_string(r->input_dim()) +
           " and output_dim() = " + std::to_string(r->output_dim()));
    }
    const Eigen::MatrixXd p = r->predict(d.X);
    if (p.rows() != d.Z.rows() || p.cols() != d.Z.cols()) fail("predict returned " + shape(p) + " for " + shape(d.Z));
    if (!p.allFinite()) fail("predict on the training inputs returned non-finite values");
    const double rms = std::sqrt((p - d.Z).squaredNorm() / static_cast<double>(d.Z.size()));
    const double spread = std::sqrt((d.Z.rowwise() - d.Z.colwise().mean()).squaredNorm() / static_cast<double>(d.Z.size()));
    // Loose: a smoother of any sense explains most of a smooth function's variance.
    if (!(rms < 0.5 * spread)) {
      fail("the fit explains little: rms residual on the training data " + std::to_string(rms) + " against a spread of " +
           std::to_string(spread) + " (expected < half)");
    }
    if (detail) {
      *detail = "fit " + shape(d.X) + " -> " + shape(d.Z) + ", rms residual " + std::to_string(rms) + " (spread " +
                std::to_string(spread) + ")";
    }
    return r;
  }
  std::vector<Eigen::MatrixXd> outputs(const Plugin& p, std::uint64_t) const override {
    const auto& r = typed<Regressor>(p);
    return {r.predict(query_block(regression(o_, o_.rows).X, 0))};
  }
  std::vector<std::string> output_names() const override { return {"predict()"}; }
  void nan_input() const override {
    const RegressionData d = regression(o_, o_.rows);
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      const std::string name = std::isnan(v) ? "NaN" : "inf";
      auto r1 = typed<Regressor>(make());
      messages_.push_back(expect_error("fit with a " + name + " input cell", [&] { r1->fit(with_value(d.X, v), d.Z); }));
      auto r2 = typed<Regressor>(make());
      messages_.push_back(expect_error("fit with a " + name + " target cell", [&] { r2->fit(d.X, with_value(d.Z, v)); }));
    }
  }
  void wrong_shapes(std::vector<std::string>& m) const override {
    const RegressionData d = regression(o_, o_.rows);
    auto fresh = typed<Regressor>(make());
    // The plugin's own predict(Xq, out), as the tracker calls it (the SDK's allocating overload
    // checks the columns itself and would hide a missing check).
    Eigen::MatrixXd out(5, o_.pose_dim);
    m.push_back(expect_error("predict before fit", [&] { fresh->predict(d.X.topRows(5), out); }));
    auto r0 = typed<Regressor>(make());
    m.push_back(expect_error("fit on 0 rows",
                             [&] { r0->fit(Eigen::MatrixXd(0, o_.latent_dim), Eigen::MatrixXd(0, o_.pose_dim)); }));
    auto r1 = typed<Regressor>(make());
    m.push_back(expect_error("fit with X and Z of different row counts",
                             [&] { r1->fit(d.X, d.Z.topRows(d.Z.rows() - 1)); }));
    auto f = std::static_pointer_cast<Regressor>(fitted(nullptr));
    m.push_back(expect_error("predict with d_in + 1 columns",
                             [&] { f->predict(Eigen::MatrixXd::Zero(5, o_.latent_dim + 1), out); }));
  }
  Eigen::MatrixXd thread_call(const Plugin& p, int t) const override {
    return typed<Regressor>(p).predict(query_block(regression(o_, o_.rows).X, t));
  }
  std::string thread_call_name() const override { return "predict()"; }

  std::vector<std::pair<const char*, std::function<std::string()>>> extra_checks() const override {
    return {{"grouped", [this] { return grouped(); }}};
  }
  mutable std::vector<std::string> messages_;

 private:
  std::string grouped() const {
    const RegressionData d = regression(o_, o_.rows);
    std::vector<int> groups(static_cast<std::size_t>(d.X.rows()));
    for (std::size_t i = 0; i < groups.size(); ++i) groups[i] = static_cast<int>(i % 3);
    auto r = typed<Regressor>(make());
    const Eigen::MatrixXd q = query_block(d.X, 1);
    bool has_grouped = true;
    try {
      r->fit_grouped(d.X, d.Z, groups);
    } catch (const Error&) {
      has_grouped = false;
    }
    if (!has_grouped) {
      auto plain = typed<Regressor>(make());
      plain->fit(d.X, d.Z);
      if (plain->group_count() != 0) fail("fit_grouped() throws but group_count() is " + std::to_string(plain->group_count()));
      Eigen::MatrixXd out(q.rows(), o_.pose_dim);
      expect_error("predict_grouped() without the capability",
                   [&] { plain->predict_grouped(q, Eigen::VectorXd::Ones(1), out); });
      return "no grouped capability (fit_grouped throws manitrack::Error; the SDK defaults)";
    }
    if (r->group_count() != 3) fail("after fit_grouped with groups 0..2, group_count() is " + std::to_string(r->group_count()));
    const Eigen::MatrixXd plain = r->predict(q);
    Eigen::MatrixXd equal(q.rows(), o_.pose_dim);
    r->predict_grouped(q, Eigen::VectorXd::Ones(3), equal);
    // predict() may use an approximate evaluation (nadaraya_watson interpolates a grid in 2-D)
    // where predict_grouped sums kernels: equal up to that approximation, 2 % of the spread.
    const double scale = std::max(1.0, plain.cwiseAbs().maxCoeff());
    const double spread = std::sqrt((d.Z.rowwise() - d.Z.colwise().mean()).squaredNorm() / static_cast<double>(d.Z.size()));
    const double gap = (plain - equal).cwiseAbs().maxCoeff();
    if (!(gap <= 0.02 * spread)) {
      fail("predict_grouped with equal weights differs from predict by " + std::to_string(gap) +
           " (expected within 2 % of the targets' spread, " + std::to_string(0.02 * spread) + ")");
    }
    Eigen::VectorXd c(3);
    c << 0.2, 1.0, 3.0;
    Eigen::MatrixXd weighted(q.rows(), o_.pose_dim);
    r->predict_grouped(q, c, weighted);
    if (!weighted.allFinite()) fail("predict_grouped returned non-finite values");
    // Save/load keeps the groups.
    auto back = typed<Regressor>(make());
    back->load(saved(*r));
    Eigen::MatrixXd weighted2(q.rows(), o_.pose_dim);
    back->predict_grouped(q, c, weighted2);
    require_identical(weighted, weighted2, "predict_grouped before and after save/load");
    std::string sums = "no predict_group_sums";
    Eigen::MatrixXd log_mass(q.rows(), 3), means(q.rows() * 3, o_.pose_dim);
    bool has_sums = true;
    try {
      r->predict_group_sums(q, log_mass, means);
    } catch (const Error&) {
      has_sums = false;
    }
    if (has_sums) {
      double worst = 0.0;
      for (Eigen::Index i = 0; i < q.rows(); ++i) {
        const double top = log_mass.row(i).maxCoeff();
        Eigen::RowVectorXd num = Eigen::RowVectorXd::Zero(o_.pose_dim);
        double den = 0.0;
        for (Eigen::Index g = 0; g < 3; ++g) {
          if (!std::isfinite(log_mass(i, g))) continue;
          const double w = c(g) * std::exp(log_mass(i, g) - top);
          num += w * means.row(i * 3 + g);
          den += w;
        }
        if (den > 0) worst = std::max(worst, (num / den - weighted.row(i)).cwiseAbs().maxCoeff());
      }
      if (!(worst <= 1e-8 * scale)) {
        fail("predict_group_sums does not recombine into predict_grouped (largest gap " + std::to_string(worst) + ")");
      }
      sums = "predict_group_sums recombines into predict_grouped";
      // ReweightedGroupSums: the first sums are predict_group_sums'; zero log weights give the
      // same second sums; -inf on every row empties them.
      if (const auto* rw = capability<ReweightedGroupSums>(*r)) {
        if (rw->training_rows() != d.X.rows())
          fail("ReweightedGroupSums::training_rows() is " + std::to_string(rw->training_rows()) + ", fitted on " +
               std::to_string(d.X.rows()) + " rows");
        const ReweightedGroupSums::RowLogWeights zero = [&](const std::vector<Eigen::Index>& rows,
                                                            const std::vector<double>& u2, std::vector<double>& w) {
          if (u2.size() != rows.size()) fail("ReweightedGroupSums: the row weights were asked with mismatched sizes");
          for (Eigen::Index k : rows)
            if (k < 0 || k >= d.X.rows()) fail("ReweightedGroupSums: a row index " + std::to_string(k) + " outside the fit");
          w.assign(rows.size(), 0.0);
        };
        const ReweightedGroupSums::RowLogWeights none = [](const std::vector<Eigen::Index>& rows,
                                                           const std::vector<double>&, std::vector<double>& w) {
          w.assign(rows.size(), -std::numeric_limits<double>::infinity());
        };
        double gap2 = 0.0;
        for (Eigen::Index i = 0; i < q.rows(); ++i) {
          Eigen::MatrixXd lm(1, 3), mm(3, o_.pose_dim), lm2(1, 3), mm2(3, o_.pose_dim);
          rw->predict_group_sums_reweighted(q.row(i), zero, lm, mm, lm2, mm2, {}, {});
          for (Eigen::Index g = 0; g < 3; ++g) {
            if (std::isfinite(log_mass(i, g)) != std::isfinite(lm(0, g)) || std::isfinite(lm(0, g)) != std::isfinite(lm2(0, g)))
              fail("predict_group_sums_reweighted: group " + std::to_string(g) + " has mass in one set of sums only");
            if (!std::isfinite(lm(0, g))) continue;
            gap2 = std::max({gap2, std::abs(lm(0, g) - log_mass(i, g)), std::abs(lm2(0, g) - lm(0, g)),
                             (mm.row(g) - means.row(i * 3 + g)).cwiseAbs().maxCoeff() / scale,
                             (mm2.row(g) - mm.row(g)).cwiseAbs().maxCoeff() / scale});
          }
          rw->predict_group_sums_reweighted(q.row(i), none, lm, mm, lm2, mm2, {}, {});
          for (Eigen::Index g = 0; g < 3; ++g)
            if (std::isfinite(lm2(0, g))) fail("predict_group_sums_reweighted: weight 0 on every row left mass in group " + std::to_string(g));
        }
        if (!(gap2 <= 1e-8)) fail("predict_group_sums_reweighted disagrees with predict_group_sums (largest gap " + std::to_string(gap2) + ")");
        sums += "; ReweightedGroupSums gives them back with weight 1";
      }
    }
    return "fit_grouped: 3 groups; equal weights = predict (largest gap " + std::to_string(gap) + "); " + sums +
           "; kept by save/load";
  }
};

class PriorDriver final : public KindDriver {
 public:
  using KindDriver::KindDriver;
  Eigen::MatrixXd data() const {
    Rng rng(o_.seed * 49979687 + 3);
    Eigen::MatrixXd x = gaussian(rng, o_.rows, o_.latent_dim);
    for (Eigen::Index j = 0; j < x.cols(); ++j) x.col(j) *= 1.0 / (1.0 + static_cast<double>(j));  // sd 1, 1/2, ...
    if (x.cols() > 1) x.col(1) += 0.3 * x.col(0);
    return x;
  }
  std::shared_ptr<Plugin> fitted(std::string* detail) const override {
    const Eigen::MatrixXd x = data();
    auto p = typed<Prior>(make());
    p->fit(x);
    if (p->dim() != x.cols()) fail("dim() is " + std::to_string(p->dim()) + " after fit on " + shape(x));
    Eigen::MatrixXd q(2, x.cols());
    q.row(0).setZero();
    q.row(1).setConstant(8.0);  // 8 sd and more away
    const Eigen::VectorXd lp = p->log_density(q);
    if (lp.size() != 2) fail("log_density returned " + std::to_string(lp.size()) + " values for 2 rows");
    if (lp.array().isNaN().any()) fail("log_density returned NaN");
    if (!std::isfinite(lp(0))) fail("log_density at the mean of the data is not finite");
    if (!(lp(0) > lp(1))) fail("log_density is not higher at the mean of the data than 8 sd away");
    Eigen::MatrixXd s(2000, x.cols());
    Rng rng(o_.seed);
    p->sample(rng, s);
    if (!s.allFinite()) fail("sample() drew non-finite values");
    const Eigen::RowVectorXd mean = s.colwise().mean();
    const Eigen::RowVectorXd sd = ((s.rowwise() - mean).array().square().colwise().mean()).sqrt();
    const Eigen::RowVectorXd data_sd = ((x.rowwise() - x.colwise().mean()).array().square().colwise().mean()).sqrt();
    if ((mean.array().abs() > 0.3).any() || (sd.array() < 0.5 * data_sd.array()).any() ||
        (sd.array() > 2.0 * data_sd.array()).any()) {
      std::ostringstream m;
      m << "2000 samples have mean " << mean << " and sd " << sd << "; the data have mean ~0 and sd " << data_sd;
      fail(m.str());
    }
    if (detail) {
      std::ostringstream m;
      m.precision(3);
      m << "fit " << shape(x) << "; log density " << lp(0) << " at the mean, " << lp(1) << " 8 sd away; samples sd " << sd;
      *detail = m.str();
    }
    return p;
  }
  std::vector<Eigen::MatrixXd> outputs(const Plugin& p, std::uint64_t seed) const override {
    const auto& prior = typed<Prior>(p);
    Eigen::MatrixXd s(o_.queries, prior.dim());
    Rng rng(seed);
    prior.sample(rng, s);
    return {Eigen::MatrixXd(prior.log_density(query_block(data(), 0))), s};
  }
  std::vector<std::string> output_names() const override { return {"log_density()", "sample()"}; }
  bool draws() const override { return true; }
  void nan_input() const override {
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      auto p = typed<Prior>(make());
      messages_.push_back(expect_error("fit with a " + std::string(std::isnan(v) ? "NaN" : "inf") + " cell",
                                       [&] { p->fit(with_value(data(), v)); }));
    }
  }
  void wrong_shapes(std::vector<std::string>& m) const override {
    auto fresh = typed<Prior>(make());
    Eigen::VectorXd out(5);  // the plugin's own log_density(Xq, out), as the tracker calls it
    m.push_back(expect_error("log_density before fit", [&] { fresh->log_density(data().topRows(5), out); }));
    auto p0 = typed<Prior>(make());
    m.push_back(expect_error("fit on 0 rows", [&] { p0->fit(Eigen::MatrixXd(0, o_.latent_dim)); }));
    auto f = std::static_pointer_cast<Prior>(fitted(nullptr));
    m.push_back(expect_error("log_density with d + 1 columns",
                             [&] { f->log_density(Eigen::MatrixXd::Zero(5, o_.latent_dim + 1), out); }));
  }
  Eigen::MatrixXd thread_call(const Plugin& p, int t) const override {
    const auto& prior = typed<Prior>(p);
    Eigen::MatrixXd out(o_.queries, prior.dim() + 1);
    Rng rng(o_.seed + static_cast<std::uint64_t>(t));
    Eigen::MatrixXd s(o_.queries, prior.dim());
    prior.sample(rng, s);
    out.leftCols(prior.dim()) = s;
    out.col(prior.dim()) = prior.log_density(query_block(data(), t));
    return out;
  }
  std::string thread_call_name() const override { return "log_density() and sample()"; }
  mutable std::vector<std::string> messages_;
};

class DynamicsDriver final : public KindDriver {
 public:
  using KindDriver::KindDriver;
  std::shared_ptr<Plugin> fitted(std::string* detail) const override {
    const TrajectoryData d = trajectories(o_);
    auto dyn = typed<Dynamics>(make());
    dyn->fit(d.X, d.starts);
    if (dyn->dim() != d.X.cols()) fail("dim() is " + std::to_string(dyn->dim()) + " after fit on " + shape(d.X));
    Eigen::MatrixXd x = query_block(d.X, 0), before = x;
    Rng rng(o_.seed);
    dyn->propagate(rng, x);
    if (!x.allFinite()) fail("propagate() produced non-finite values");
    const double step = std::sqrt((x - before).squaredNorm() / static_cast<double>(x.rows()));
    double train = 0.0;
    Eigen::Index count = 0;
    for (Eigen::Index i = 1; i < d.X.rows(); ++i) {
      if (std::find(d.starts.begin(), d.starts.end(), i) != d.starts.end()) continue;
      train += (d.X.row(i) - d.X.row(i - 1)).squaredNorm();
      ++count;
    }
    train = std::sqrt(train / static_cast<double>(std::max<Eigen::Index>(1, count)));
    // Loose: a model of these trajectories moves particles by about their frame-to-frame step.
    if (!(step > 0.1 * train && step < 10.0 * train)) {
      fail("propagate() moved particles by " + std::to_string(step) + " rms; the training steps are " +
           std::to_string(train) + " rms (expected within a factor of 10)");
    }
    if (detail) {
      *detail = "fit " + shape(d.X) + " in " + std::to_string(d.starts.size()) + " recordings; one step moves " +
                std::to_string(step) + " rms (training steps " + std::to_string(train) + ")";
    }
    return dyn;
  }
  std::vector<Eigen::MatrixXd> outputs(const Plugin& p, std::uint64_t seed) const override {
    const auto& dyn = typed<Dynamics>(p);
    Eigen::MatrixXd x = query_block(trajectories(o_).X, 0);
    Rng rng(seed);
    dyn.propagate(rng, x);
    return {x};
  }
  std::vector<std::string> output_names() const override { return {"propagate()"}; }
  bool draws() const override { return true; }
  void nan_input() const override {
    const TrajectoryData d = trajectories(o_);
    for (double v : {std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()}) {
      auto dyn = typed<Dynamics>(make());
      messages_.push_back(expect_error("fit with a " + std::string(std::isnan(v) ? "NaN" : "inf") + " cell",
                                       [&] { dyn->fit(with_value(d.X, v), d.starts); }));
    }
  }
  void wrong_shapes(std::vector<std::string>& m) const override {
    const TrajectoryData d = trajectories(o_);
    auto fresh = typed<Dynamics>(make());
    Eigen::MatrixXd x = d.X.topRows(5);
    Rng rng(o_.seed);
    m.push_back(expect_error("propagate before fit", [&] { fresh->propagate(rng, x); }));
    auto d0 = typed<Dynamics>(make());
    m.push_back(expect_error("fit on 0 rows", [&] { d0->fit(Eigen::MatrixXd(0, o_.latent_dim), {0}); }));
    auto f = std::static_pointer_cast<Dynamics>(fitted(nullptr));
    Eigen::MatrixXd wide = Eigen::MatrixXd::Zero(5, o_.latent_dim + 1);
    m.push_back(expect_error("propagate with d + 1 columns", [&] { f->propagate(rng, wide); }));
  }
  Eigen::MatrixXd thread_call(const Plugin& p, int t) const override {
    const auto& dyn = typed<Dynamics>(p);
    Eigen::MatrixXd x = query_block(trajectories(o_).X, t);
    Rng rng(o_.seed + static_cast<std::uint64_t>(t));
    dyn.propagate(rng, x);
    return x;
  }
  std::string thread_call_name() const override { return "propagate()"; }
  mutable std::vector<std::string> messages_;
};

inline std::unique_ptr<KindDriver> driver_for(const std::string& plugin, PluginKind kind, PluginFactory make,
                                              const ConformanceOptions& o) {
  switch (kind) {
    case PluginKind::Embedder: return std::make_unique<EmbedderDriver>(plugin, kind, std::move(make), o);
    case PluginKind::Regressor: return std::make_unique<RegressorDriver>(plugin, kind, std::move(make), o);
    case PluginKind::Prior: return std::make_unique<PriorDriver>(plugin, kind, std::move(make), o);
    case PluginKind::Dynamics: return std::make_unique<DynamicsDriver>(plugin, kind, std::move(make), o);
  }
  return nullptr;
}

inline std::vector<std::string>& nan_messages(KindDriver& d) {
  if (auto* e = dynamic_cast<EmbedderDriver*>(&d)) return e->messages_;
  if (auto* r = dynamic_cast<RegressorDriver*>(&d)) return r->messages_;
  if (auto* p = dynamic_cast<PriorDriver*>(&d)) return p->messages_;
  return dynamic_cast<DynamicsDriver&>(d).messages_;
}

// "" when every message names the plugin, else a note (the SDK asks for it, plugin.hpp).
inline std::string unnamed(const std::vector<std::string>& messages, const std::string& plugin) {
  int without = 0;
  std::string example;
  for (const auto& m : messages) {
    if (m.find(plugin) == std::string::npos) {
      ++without;
      if (example.empty()) example = m;
    }
  }
  if (!without) return {};
  return std::to_string(without) + " of " + std::to_string(messages.size()) +
         " messages do not name the plugin (e.g. \"" + example.substr(0, 120) + "\")";
}

}  // namespace detail

// Runs every check on the plugin that `make` builds. `name` is the plugin's registered name
// (archives must carry it), `kind` its declared kind.
inline ConformanceReport check_plugin(const std::string& name, PluginKind kind, const PluginFactory& make,
                                      const ConformanceOptions& options = {}) {
  using namespace detail;
  ConformanceReport report;
  report.plugin = name;
  report.kind = kind;
  std::unique_ptr<KindDriver> driver = driver_for(name, kind, make, options);

  auto run = [&](const char* check, const std::function<std::string()>& body) {
    if (options.on_check) options.on_check(check);
    CheckResult r;
    r.name = check;
    const auto t0 = std::chrono::steady_clock::now();
    try {
      r.detail = body();
      if (r.detail.rfind("warn: ", 0) == 0) {
        r.status = CheckStatus::Warned;
        r.detail = r.detail.substr(6);
      }
    } catch (const CheckStop& stop) {
      r.status = stop.status;
      r.detail = stop.detail;
    } catch (const Error& e) {
      r.status = CheckStatus::Failed;
      r.detail = std::string("manitrack::Error where none was due: ") + e.what();
    } catch (const std::exception& e) {
      r.status = CheckStatus::Failed;
      r.detail = "threw " + type_name(e) + ": " + e.what();
    } catch (...) {
      r.status = CheckStatus::Failed;
      r.detail = "threw a non-standard exception";
    }
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report.checks.push_back(r);
    return r.status != CheckStatus::Failed && r.status != CheckStatus::Skipped;
  };

  const bool constructed = run("construct", [&] {
    auto p = driver->make();
    return std::string("the defaults") + (options.parameters.empty() ? "" : " and the given parameters") +
           " make " + (kind == PluginKind::Embedder ? "an " : "a ") + manitrack::to_string(kind);
  });
  std::shared_ptr<Plugin> fitted;
  const bool fits = constructed && run("fit", [&] {
    std::string detail;
    fitted = driver->fitted(&detail);
    return detail;
  });
  if (!fits) {
    for (const char* c : {"pure_const", "save_load", "deterministic", "nan_input", "wrong_shapes", "threads"}) {
      report.checks.push_back({c, CheckStatus::Skipped, constructed ? "needs a successful fit" : "needs construction", 0.0});
    }
    return report;
  }
  const std::vector<std::string> names = driver->output_names();
  auto output_name = [&](std::size_t i) { return i < names.size() ? names[i] : "output " + std::to_string(i); };
  // The reference outputs of the fitted object; computed inside a check, since a const call
  // may throw (then every later check that needs them fails on its own call too).
  std::vector<Eigen::MatrixXd> reference;
  run("pure_const", [&] {
    reference = driver->outputs(*fitted, options.seed);
    const auto again = driver->outputs(*fitted, options.seed);
    for (std::size_t i = 0; i < reference.size(); ++i) {
      require_identical(reference[i], again[i], output_name(i) + " called twice with the same input");
    }
    std::string list;
    for (std::size_t i = 0; i < reference.size(); ++i) list += (i ? ", " : "") + output_name(i);
    return list + ": the same bits on a second call";
  });

  run("save_load", [&] {
    const StateArchive first = saved(*fitted);
    if (first.plugin != name) {
      fail("save() writes plugin = '" + first.plugin + "', expected the registered name '" + name + "'");
    }
    std::shared_ptr<Plugin> back = driver->make();
    {
      StateArchive copy = first;  // what the model file gives back: the entries, nothing else
      back->load(copy);
    }
    const auto after = driver->outputs(*back, options.seed);
    for (std::size_t i = 0; i < reference.size(); ++i) {
      require_identical(reference[i], after[i], output_name(i) + " before save and after load");
    }
    const std::string diff = archive_difference(first, saved(*back));
    if (!diff.empty()) fail("the archive saved after load differs from the one loaded: " + diff);
    StateArchive future = first;
    future.state_version += 1000;
    std::shared_ptr<Plugin> other = driver->make();
    const std::string m = expect_error("load of an archive with state_version + 1000", [&] { other->load(future); });
    StateArchive foreign = first;
    foreign.plugin = name + "_other";
    std::shared_ptr<Plugin> other2 = driver->make();
    expect_error("load of an archive written by another plugin", [&] { other2->load(foreign); });
    return std::to_string(first.entries().size()) + " entries, state_version " + std::to_string(first.state_version) +
           "; outputs and re-saved archive bit-identical; another version or plugin refused";
  });

  run("deterministic", [&] {
    std::shared_ptr<Plugin> second = driver->fitted(nullptr);
    const std::string diff = archive_difference(saved(*fitted), saved(*second));
    if (!diff.empty()) fail("two fits on the same data and parameters saved different states: " + diff);
    const auto outs = driver->outputs(*second, options.seed);
    for (std::size_t i = 0; i < reference.size(); ++i) {
      require_identical(reference[i], outs[i], output_name(i) + " of two fits");
    }
    if (driver->draws()) {
      const auto other = driver->outputs(*fitted, options.seed + 1);
      bool differs = false;
      for (std::size_t i = 0; i < reference.size(); ++i) differs = differs || !identical(reference[i], other[i]);
      if (!differs) fail("another Rng seed gives the same draws: randomness does not come from the Rng passed in");
      return std::string("two fits: identical state and outputs; the same seed draws the same, another seed others");
    }
    return std::string("two fits: identical state and outputs");
  });

  run("nan_input", [&] {
    driver->nan_input();
    const std::string note = unnamed(nan_messages(*driver), name);
    const std::string first = nan_messages(*driver).empty() ? "" : nan_messages(*driver).front();
    if (!note.empty()) return "warn: NaN and inf refused with manitrack::Error, but " + note;
    return "NaN and inf refused with manitrack::Error (\"" + first.substr(0, 100) + "\")";
  });

  run("wrong_shapes", [&] {
    std::vector<std::string> messages;
    driver->wrong_shapes(messages);
    const std::string note = unnamed(messages, name);
    if (!note.empty()) return "warn: " + std::to_string(messages.size()) + " bad calls refused, but " + note;
    return std::to_string(messages.size()) + " bad calls refused with manitrack::Error";
  });

  run("threads", [&] {
    std::vector<Eigen::MatrixXd> serial;
    for (int t = 0; t < std::max(2, options.threads); ++t) serial.push_back(driver->thread_call(*fitted, t));
    const auto concurrent = concurrently(options, [&](int t) { return driver->thread_call(*fitted, t); });
    require_serial_equal(concurrent, serial, driver->thread_call_name());
    const auto saves = concurrently(options, [&](int) { return archive_as_matrix(saved(*fitted)); });
    for (const auto& s : saves) require_identical(s, saves.front(), "save() from several threads at once");
    return driver->thread_call_name() + " and save() from " + std::to_string(std::max(2, options.threads)) +
           " threads at once x " + std::to_string(std::max(1, options.repeats)) + ": the serial results, bit for bit";
  });

  for (const auto& [check, body] : driver->extra_checks()) run(check, body);
  return report;
}

// The same, for a descriptor linked into the caller (a plugin author's unit test): parameters
// are resolved against the descriptor's specs as the engine does.
inline ConformanceReport check_plugin(const PluginDescriptor& descriptor, const ConformanceOptions& options = {}) {
  const std::string name = descriptor.name ? descriptor.name : "";
  const std::vector<ParameterSpec> specs = descriptor.parameters();
  PluginFactory make = [&descriptor, specs, name](const std::map<std::string, std::string>& given) {
    const ParameterValues values = resolve_parameters(specs, given, "plugin '" + name + "'");
    return std::shared_ptr<Plugin>(descriptor.create(values));
  };
  return check_plugin(name, descriptor.kind, make, options);
}

}  // namespace manitrack::testing
