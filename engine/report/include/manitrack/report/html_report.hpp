// The interactive report of one tracked sequence: one self-contained HTML file (styles,
// script and data inlined; nothing is fetched at view time) with 3-D playback of the
// estimated and the true skeleton, the activity timeline with confidence and
// re-initialisations, per-frame e_ang / e_dist, the model's latent manifolds with the
// tracked path, and, given an evaluation's report.json, Table 1 as bars and the confusion
// matrix as a heat map. docs/report.md describes what it shows.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "manitrack/engine/model_file.hpp"
#include "manitrack/report/csv_table.hpp"

namespace manitrack::report {

// Everything the page shows of the sequence, as plain data (also what the tests check).
struct SequenceView {
  std::vector<std::string> activity_names;  // the model's activities, then truth-only names
  std::vector<std::string> joints;          // the model's joint set
  std::vector<int> bone_parent;             // per joint: nearest ancestor in the set, -1 = pelvis
  std::vector<long long> frame;             // the estimate's frame column
  std::vector<int> estimated;               // index into activity_names, -1 = none
  std::vector<double> confidence;
  std::vector<long long> reinitialised;     // rows where the filter restarted
  Eigen::MatrixXd estimated_positions;      // N x 3K mm
  bool has_truth = false;
  std::vector<int> truth;                   // index into activity_names
  Eigen::MatrixXd true_positions;           // N x 3K mm
  Eigen::VectorXd e_ang_deg, e_dist_mm;     // per frame (with truth)
  Eigen::MatrixXd latent;                   // N x 2 (x.0, x.1; NaN where empty), 0 cols if none
  struct Manifold {
    std::string name;
    Eigen::MatrixXd points;                 // training embedding, first two dims, time order
    // The prior p(x) on a grid over the points' box (add_prior_density; for a 3-D manifold its
    // marginal over the third latent dimension): density[i * n + j] at
    // x = lo + (j + 0.5) / n (hi - lo) (first dim), y likewise with i.
    Eigen::VectorXd density;                // n x n row-major, scaled to max 1; empty if none
    Eigen::Vector2d lo = Eigen::Vector2d::Zero(), hi = Eigen::Vector2d::Zero();
    int grid = 0;
  };
  std::vector<Manifold> manifolds;          // empty for methods without latent spaces
  Eigen::MatrixXd particle_mass;            // N x M (manitrack-track --mass), 0 cols if none
  std::vector<int> particle_mass_activity;  // per column: index into activity_names
};

// Reads the estimate (and the ground truth in `truth_dir` when not empty: activity.csv,
// rotations.csv, positions.csv) against the model. Throws naming the file on a frame
// count that differs from the estimate's, missing columns or bad cells.
SequenceView load_sequence_view(const engine::ModelFile& model, const std::string& model_path, const CsvTable& estimate,
                                const std::string& truth_dir);

// Adds the particle mass per activity (the CSV of manitrack-track --mass: `frame` and one
// column per model activity). Throws naming the file on another frame count or a missing column.
void add_particle_mass(SequenceView& view, const CsvTable& mass);

// Evaluates each manifold's prior density (the model's KDE p^a_pose(x)) on a 48 x 48 grid for
// the contours of the manifold plots. The plots show the first two latent dimensions, so a 3-D
// manifold gets the marginal p(x1, x2) = ∫ p(x1, x2, x3) dx3 (midpoint rule over the training
// latents' x3 range plus half of it each side, 48 nodes); manifolds of 4 or more dimensions
// get none. Needs the estimator loaded with its plugins; does nothing for methods other than
// the compound tracker.
void add_prior_density(SequenceView& view, const engine::Estimator& estimator);

struct ReportOptions {
  std::string title;             // shown at the top; the estimate's path by default
  double fps = 30.0;             // playback rate at speed 1
  std::string evaluation_json;   // text of an evaluation's report.json ("" = none)
  std::string sources;           // one line saying which files the report was made from
};

std::string build_report_html(const SequenceView& view, const ReportOptions& options);

}  // namespace manitrack::report
