// The four plugin kinds: Embedder, Regressor, Prior, Dynamics.
//
// Conventions shared by every kind (learn one, know all):
//  * Points are rows. A batch of n points in d dimensions is an n x d Eigen::MatrixXd.
//  * Hyper-parameters come from the ParameterValues given to the factory and are never
//    changed by fit(); fitted state is what save()/load() carry.
//  * Every call works on a whole batch: the tracker evaluates hundreds of particles per
//    frame with one virtual call per component, never one per point.
//  * Bad input (too few points, NaN/inf, mismatched dimensions, fit not called) throws
//    manitrack::Error with a sentence naming the plugin and what was expected.
//  * Randomness comes only from the std::mt19937_64 the caller passes, so a run is
//    deterministic for a seed.
#pragma once

#include <cstdint>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/sdk/archive.hpp"
#include "manitrack/sdk/export.hpp"
#include "manitrack/sdk/parameters.hpp"

namespace manitrack {

using Rng = std::mt19937_64;
using MatrixRef = Eigen::Ref<const Eigen::MatrixXd>;
using VectorRef = Eigen::Ref<const Eigen::VectorXd>;

enum class PluginKind { Embedder, Regressor, Prior, Dynamics };

MANITRACK_SDK_API const char* to_string(PluginKind kind);

// Base of every plugin object. The destructor is defined in libmanitrack_sdk (a
// non-inline key function), so typeinfo is exported once and dynamic_cast and
// exceptions work across plugin libraries built with hidden visibility.
class MANITRACK_SDK_API Plugin {
 public:
  virtual ~Plugin();

  virtual PluginKind kind() const = 0;
  // Writes the fitted state (and plugin/state_version) into `archive`.
  virtual void save(StateArchive& archive) const = 0;
  // Restores the fitted state written by save(); throws on a version mismatch.
  virtual void load(const StateArchive& archive) = 0;
};

// Learns a low-dimensional embedding of training poses (e.g. Laplacian Eigenmaps).
class MANITRACK_SDK_API Embedder : public Plugin {
 public:
  ~Embedder() override;
  PluginKind kind() const final { return PluginKind::Embedder; }

  // Y: N x D training poses, rows in recording order. `sequence_starts` lists the first
  // row of each contiguous recording (always starts with 0), so an embedder can tell
  // temporal neighbours apart. Returns the N x d_x embedding of the training rows.
  virtual Eigen::MatrixXd fit_transform(const MatrixRef& Y,
                                        const std::vector<Eigen::Index>& sequence_starts) = 0;
  // Dimension of the latent space (d_x); valid after construction.
  virtual Eigen::Index latent_dim() const = 0;
  // Out-of-sample mapping of new poses, if the method has one (PCA does, Laplacian
  // Eigenmaps does not). The default throws manitrack::Error.
  virtual bool can_transform() const { return false; }
  virtual Eigen::MatrixXd transform(const MatrixRef& Y) const;
};

// Learns a map from inputs X (n x d_in) to targets Z (n x d_out), e.g. Nadaraya-Watson.
class MANITRACK_SDK_API Regressor : public Plugin {
 public:
  ~Regressor() override;
  PluginKind kind() const final { return PluginKind::Regressor; }

  virtual void fit(const MatrixRef& X, const MatrixRef& Z) = 0;
  // Xq: m x d_in. Writes m x d_out predictions into `out` (already sized by the caller).
  virtual void predict(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> out) const = 0;
  virtual Eigen::Index input_dim() const = 0;
  virtual Eigen::Index output_dim() const = 0;

  // Convenience: allocates the result.
  Eigen::MatrixXd predict(const MatrixRef& Xq) const;

  // Optional: group-weighted regression, for kernel smoothers. Why: the tracker pools the
  // training frames of every activity into one regression and weighs each activity by its
  // current posterior, f(x; c) = sum_i c_g(i) k(x, x_i) z_i / sum_i c_g(i) k(x, x_i), which
  // is one pass over the neighbours instead of one regression per activity.
  //  * fit_grouped(): as fit(), and row i belongs to group groups[i] (0 <= groups[i]); the
  //    group count is max + 1.
  //  * predict_grouped(): f at each row of Xq with group weights c (group_count() values,
  //    finite and > 0). Equal weights give predict().
  // A regressor without the capability keeps these defaults: group_count() is 0 and the
  // two calls throw manitrack::Error.
  virtual void fit_grouped(const MatrixRef& X, const MatrixRef& Z, const std::vector<int>& groups);
  virtual void predict_grouped(const MatrixRef& Xq, const VectorRef& group_weights,
                               Eigen::Ref<Eigen::MatrixXd> out) const;
  // Groups of the last fit_grouped() (0 after fit(), or without the capability).
  virtual Eigen::Index group_count() const { return 0; }
  // Optional (ABI 3): the per-group parts of predict_grouped, so that a caller can decide the
  // group weights AFTER seeing how much kernel mass each group has at the query (the tracker's
  // activity model uses the masses as per-activity density evidence, then weighs the groups by
  // its posterior). For each row q of Xq (m rows) and group g (G = group_count()):
  //   log_mass(q, g)          = log sum_{i in g} k(x_q, x_i)   (-inf when the group has none,
  //                             e.g. beyond a truncated kernel's radius; the same additive
  //                             constant for every group of a row may be dropped)
  //   means.row(q * G + g)    = sum_{i in g} k(x_q, x_i) z_i / sum_{i in g} k(x_q, x_i)
  //                             (NaN when the group has no mass).
  // Then predict_grouped(Xq, c) = sum_g c_g exp(log_mass) mean_g / sum_g c_g exp(log_mass).
  // log_mass is m x G and means is (m G) x output_dim(), sized by the caller. The default throws.
  virtual void predict_group_sums(const MatrixRef& Xq, Eigen::Ref<Eigen::MatrixXd> log_mass,
                                  Eigen::Ref<Eigen::MatrixXd> means) const;
};

// A density over the latent space, e.g. a Gaussian kernel density estimate.
class MANITRACK_SDK_API Prior : public Plugin {
 public:
  ~Prior() override;
  PluginKind kind() const final { return PluginKind::Prior; }

  virtual void fit(const MatrixRef& X) = 0;
  // Xq: m x d. Writes the natural-log density of each row into `out` (size m). Values
  // are finite or -infinity, never NaN.
  virtual void log_density(const MatrixRef& Xq, Eigen::Ref<Eigen::VectorXd> out) const = 0;
  // Draws `out.rows()` independent samples into `out` (rows x d).
  virtual void sample(Rng& rng, Eigen::Ref<Eigen::MatrixXd> out) const = 0;
  virtual Eigen::Index dim() const = 0;

  Eigen::VectorXd log_density(const MatrixRef& Xq) const;
};

// Propagates latent particles one frame within an activity, e.g. a random walk.
class MANITRACK_SDK_API Dynamics : public Plugin {
 public:
  ~Dynamics() override;
  PluginKind kind() const final { return PluginKind::Dynamics; }

  // X: N x d training embedding in recording order, `sequence_starts` as for Embedder,
  // so a model can learn from consecutive frames (X[i+1] - X[i] within a recording).
  virtual void fit(const MatrixRef& X, const std::vector<Eigen::Index>& sequence_starts) = 0;
  // Moves every row of `particles` (n x d) one step in place.
  virtual void propagate(Rng& rng, Eigen::Ref<Eigen::MatrixXd> particles) const = 0;
  virtual Eigen::Index dim() const = 0;
};

// What a plugin library exports, besides the C-level ABI handshake.
struct PluginDescriptor {
  const char* name;     // unique, snake_case, used in config files ("nadaraya_watson")
  PluginKind kind;
  const char* version;  // the plugin's own semantic version ("1.0.0")
  const char* summary;  // one line
  std::vector<ParameterSpec> (*parameters)();
  // Called with resolved, validated values (every declared parameter present).
  std::unique_ptr<Plugin> (*create)(const ParameterValues& values);
};

}  // namespace manitrack
