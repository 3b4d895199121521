#include "manitrack/report/html_report.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "manitrack/data/rotation.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/estimator.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::report {

// Defined in the generated report_assets.cpp (assets/report.js, assets/report.css).
extern const char* const kReportScript;
extern const char* const kReportStyle;

namespace {

int name_index(std::vector<std::string>& names, const std::string& name, bool add) {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  if (!add || name.empty()) return -1;
  names.push_back(name);
  return static_cast<int>(names.size()) - 1;
}

Eigen::MatrixXd read_positions(const CsvTable& t, const data::BodyModel& body) {
  std::vector<int> cols;
  for (const std::string& j : body.joint_names())
    for (const char* c : {".x", ".y", ".z"}) cols.push_back(t.require(j + c, "joint positions of the model's joint set"));
  Eigen::MatrixXd p(static_cast<Eigen::Index>(t.rows.size()), static_cast<Eigen::Index>(cols.size()));
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    for (std::size_t c = 0; c < cols.size(); ++c) p(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = t.number(r, cols[c]);
  return p;
}

void check_rows(const CsvTable& t, const CsvTable& estimate) {
  if (t.rows.size() != estimate.rows.size()) {
    throw Error(t.path + ": has " + std::to_string(t.rows.size()) + " frames, the estimate " + estimate.path + " has " +
                std::to_string(estimate.rows.size()) + "; give the ground truth of the sequence that was tracked");
  }
}

// JSON output helpers: numbers rounded to `digits` decimals, NaN as null.
void json_str(std::string& out, const std::string& s) {
  out += '"';
  for (char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '<': out += "\\u003c"; break;  // never "</script>" inside the data block
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          out += b;
        } else {
          out += c;
        }
    }
  }
  out += '"';
}

void json_num(std::string& out, double v, int digits) {
  if (!std::isfinite(v)) {
    out += "null";
    return;
  }
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  // Trim trailing zeros ("12.50" -> "12.5", "3.0" -> "3"), keep "-0" out.
  std::string s(b);
  if (s.find('.') != std::string::npos) {
    while (s.back() == '0') s.pop_back();
    if (s.back() == '.') s.pop_back();
  }
  if (s == "-0") s = "0";
  out += s;
}

template <class Seq, class Fn>
void json_array(std::string& out, const Seq& seq, Fn put) {
  out += '[';
  bool first = true;
  for (const auto& v : seq) {
    if (!first) out += ',';
    first = false;
    put(v);
  }
  out += ']';
}

void json_matrix_flat(std::string& out, const Eigen::MatrixXd& m, int digits) {
  out += '[';
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) {
      if (r || c) out += ',';
      json_num(out, m(r, c), digits);
    }
  out += ']';
}

}  // namespace

SequenceView load_sequence_view(const engine::ModelFile& model, const std::string& model_path, const CsvTable& estimate,
                                const std::string& truth_dir) {
  const data::BodyModel& body = require_body(model, model_path);
  SequenceView v;
  v.activity_names = model.activities;
  v.joints = body.joint_names();
  const data::Skeleton& s = body.skeleton();
  const int K = body.joint_count();
  for (int k = 0; k < K; ++k) {
    int parent = -1;
    for (int a = s.parents[body.joints()[k]]; a >= 0 && parent < 0; a = s.parents[a])
      for (int m = 0; m < K; ++m)
        if (body.joints()[m] == a) parent = m;
    v.bone_parent.push_back(parent);
  }
  const std::size_t N = estimate.rows.size();
  if (N == 0) throw Error(estimate.path + ": the estimate has a header but no frames");
  const int c_frame = estimate.require("frame", "the tracker's estimate CSV");
  const int c_act = estimate.require("activity", "the tracker's estimate CSV");
  const int c_conf = estimate.require("confidence", "the tracker's estimate CSV");
  const int c_reinit = estimate.require("reinitialised", "the tracker's estimate CSV");
  const int c_x0 = estimate.column("x.0"), c_x1 = estimate.column("x.1");
  for (std::size_t r = 0; r < N; ++r) {
    v.frame.push_back(static_cast<long long>(estimate.number(r, c_frame)));
    const std::string& name = estimate.rows[r][static_cast<std::size_t>(c_act)];
    const int a = name_index(v.activity_names, name, false);
    if (!name.empty() && a < 0) {
      throw Error(estimate.path + ":" + std::to_string(estimate.lines[r]) + ": activity '" + name +
                  "' is not one of the model's (" + model_path + "); was the estimate made with another model?");
    }
    v.estimated.push_back(a);
    v.confidence.push_back(estimate.number(r, c_conf));
    if (estimate.number(r, c_reinit) != 0) v.reinitialised.push_back(static_cast<long long>(r));
  }
  v.estimated_positions = read_positions(estimate, body);
  if (c_x0 >= 0) {
    v.latent.resize(static_cast<Eigen::Index>(N), 2);
    for (std::size_t r = 0; r < N; ++r) {
      v.latent(static_cast<Eigen::Index>(r), 0) = estimate.number(r, c_x0, true);
      v.latent(static_cast<Eigen::Index>(r), 1) = c_x1 >= 0 ? estimate.number(r, c_x1, true) : 0.0;
    }
  }
  // The training embedding of each manifold, thinned to at most 1500 points (the page
  // draws them all each time the cursor moves).
  // The compound / global-manifold estimators keep their CompoundModel nested as "model".
  const StateArchive ar = model.estimator.has("model:plugin") ? engine::get_nested(model.estimator, "model") : StateArchive();
  if (ar.has("manifolds")) {
    const std::int64_t count = ar.get_int("manifolds");
    for (std::int64_t i = 0; i < count; ++i) {
      const std::string p = "manifold." + std::to_string(i);
      if (!ar.has(p + ".latent_train")) continue;
      const Eigen::MatrixXd& x = ar.get_matrix(p + ".latent_train");
      const Eigen::Index step = std::max<Eigen::Index>(1, (x.rows() + 1499) / 1500);
      SequenceView::Manifold m;
      m.name = ar.has(p + ".name") ? ar.get_string(p + ".name") : std::to_string(i);
      m.points.setZero((x.rows() + step - 1) / step, 2);
      for (Eigen::Index r = 0; r * step < x.rows(); ++r) {
        m.points(r, 0) = x(r * step, 0);
        if (x.cols() > 1) m.points(r, 1) = x(r * step, 1);
      }
      v.manifolds.push_back(std::move(m));
    }
  }
  if (truth_dir.empty()) return v;

  const CsvTable act = read_csv_table(truth_dir + "/activity.csv");
  const CsvTable rot = read_csv_table(truth_dir + "/rotations.csv");
  const CsvTable pos = read_csv_table(truth_dir + "/positions.csv");
  for (const CsvTable* t : {&act, &rot, &pos}) check_rows(*t, estimate);
  const int c_true = act.require("activity", "the true activity per frame");
  for (std::size_t r = 0; r < N; ++r) v.truth.push_back(name_index(v.activity_names, act.rows[r][static_cast<std::size_t>(c_true)], true));
  v.true_positions = read_positions(pos, body);
  const Eigen::MatrixXd q_est = read_joint_rotations(estimate, body);
  const Eigen::MatrixXd q_true = read_joint_rotations(rot, body);
  // docs/formats.md "Metrics": e_ang over the K joints (geodesic angle of the local
  // rotations), e_dist over the K - 1 joints below the pelvis (both at the origin).
  v.has_truth = true;
  v.e_ang_deg.resize(static_cast<Eigen::Index>(N));
  v.e_dist_mm.resize(static_cast<Eigen::Index>(N));
  for (Eigen::Index f = 0; f < static_cast<Eigen::Index>(N); ++f) {
    double ang = 0, dist = 0;
    for (int k = 0; k < K; ++k) {
      ang += data::geodesic_angle(data::quat_at(q_est, f, k).normalized(), data::quat_at(q_true, f, k).normalized());
      if (k > 0) dist += (v.estimated_positions.block<1, 3>(f, 3 * k) - v.true_positions.block<1, 3>(f, 3 * k)).norm();
    }
    v.e_ang_deg[f] = ang / K * 180.0 / M_PI;
    v.e_dist_mm[f] = K > 1 ? dist / (K - 1) : 0.0;
  }
  return v;
}

void add_prior_density(SequenceView& v, const engine::Estimator& estimator) {
  const auto* compound = engine::estimator_as<engine::CompoundEstimator>(estimator);
  if (!compound) return;
  const engine::CompoundModel& model = compound->filter().model();
  constexpr int n = 48;
  for (SequenceView::Manifold& m : v.manifolds) {
    const auto it = std::find_if(model.manifolds.begin(), model.manifolds.end(),
                                 [&](const engine::ActivityModel& a) { return a.name == m.name; });
    if (it == model.manifolds.end() || !it->prior || it->latent_dim < 2 || it->latent_dim > 3 ||
        m.points.rows() == 0)
      continue;
    // The box the page draws: the points' range with an 8 % margin on each side.
    const Eigen::Vector2d lo0 = m.points.colwise().minCoeff().transpose(), hi0 = m.points.colwise().maxCoeff().transpose();
    const Eigen::Vector2d margin = ((hi0 - lo0).array().max(1e-9) * 0.08).matrix();
    m.lo = lo0 - margin;
    m.hi = hi0 + margin;
    // Nodes of the third dimension (one node, unused, for a 2-D manifold).
    const bool marginal = it->latent_dim == 3;
    constexpr int kDepthNodes = 48;
    const int nz = marginal ? kDepthNodes : 1;
    double z_lo = 0, z_step = 0;
    if (marginal) {
      const auto z = it->latent_train.col(2);
      const double span = std::max(z.maxCoeff() - z.minCoeff(), 1e-9);
      z_lo = z.minCoeff() - 0.5 * span;  // kernels of the outermost points fall off inside
      z_step = 2.0 * span / nz;
    }
    Eigen::MatrixXd grid(n * n * nz, it->latent_dim);
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j)
        for (int k = 0; k < nz; ++k) {
          const Eigen::Index r = (static_cast<Eigen::Index>(i) * n + j) * nz + k;
          grid(r, 0) = m.lo[0] + (j + 0.5) / n * (m.hi[0] - m.lo[0]);
          grid(r, 1) = m.lo[1] + (i + 0.5) / n * (m.hi[1] - m.lo[1]);
          if (marginal) grid(r, 2) = z_lo + (k + 0.5) * z_step;
        }
    const Eigen::VectorXd logp = it->prior->log_density(grid);
    const double top = logp.maxCoeff();
    if (!std::isfinite(top)) continue;
    // Sum over the depth nodes per cell (relative to the largest value, so nothing underflows
    // to an all-zero plot), then scale to a maximum of 1; the node spacing cancels.
    Eigen::VectorXd density = Eigen::VectorXd::Zero(n * n);
    for (Eigen::Index c = 0; c < n * n; ++c)
      density[c] = (logp.segment(c * nz, nz).array() - top).exp().sum();
    m.density = density / density.maxCoeff();
    m.grid = n;
  }
}

void add_particle_mass(SequenceView& v, const CsvTable& mass) {
  if (mass.rows.size() != v.frame.size()) {
    throw Error(mass.path + ": has " + std::to_string(mass.rows.size()) + " frames, the estimate has " +
                std::to_string(v.frame.size()) + "; give the --mass file of the same manitrack-track run");
  }
  if (mass.header.empty() || mass.header[0] != "frame")
    throw Error(mass.path + ":1: expected the header 'frame,<activity>,...' of manitrack-track --mass");
  v.particle_mass_activity.clear();
  for (std::size_t c = 1; c < mass.header.size(); ++c) {
    const int a = name_index(v.activity_names, mass.header[c], false);
    if (a < 0) throw Error(mass.path + ":1: column '" + mass.header[c] + "' is not an activity of the model");
    v.particle_mass_activity.push_back(a);
  }
  v.particle_mass.resize(static_cast<Eigen::Index>(mass.rows.size()), static_cast<Eigen::Index>(mass.header.size() - 1));
  for (std::size_t r = 0; r < mass.rows.size(); ++r)
    for (std::size_t c = 1; c < mass.header.size(); ++c)
      v.particle_mass(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c - 1)) = mass.number(r, static_cast<int>(c));
}

std::string build_report_html(const SequenceView& v, const ReportOptions& o) {
  std::string d;
  d.reserve(static_cast<std::size_t>(v.estimated_positions.size()) * 14 + 100000);
  d += "{\"title\":";
  json_str(d, o.title);
  d += ",\"sources\":";
  json_str(d, o.sources);
  d += ",\"fps\":";
  json_num(d, o.fps, 6);
  d += ",\"frames\":" + std::to_string(v.frame.size());
  d += ",\"activities\":";
  json_array(d, v.activity_names, [&](const std::string& s) { json_str(d, s); });
  d += ",\"joints\":";
  json_array(d, v.joints, [&](const std::string& s) { json_str(d, s); });
  d += ",\"parents\":";
  json_array(d, v.bone_parent, [&](int p) { d += std::to_string(p); });
  d += ",\"frame\":";
  json_array(d, v.frame, [&](long long f) { d += std::to_string(f); });
  d += ",\"estimated\":";
  json_array(d, v.estimated, [&](int a) { d += std::to_string(a); });
  d += ",\"confidence\":";
  json_array(d, v.confidence, [&](double c) { json_num(d, c, 3); });
  d += ",\"reinitialised\":";
  json_array(d, v.reinitialised, [&](long long r) { d += std::to_string(r); });
  d += ",\"estimated_positions\":";
  json_matrix_flat(d, v.estimated_positions, 1);
  if (v.has_truth) {
    d += ",\"truth\":";
    json_array(d, v.truth, [&](int a) { d += std::to_string(a); });
    d += ",\"true_positions\":";
    json_matrix_flat(d, v.true_positions, 1);
    d += ",\"e_ang_deg\":";
    json_matrix_flat(d, v.e_ang_deg, 2);
    d += ",\"e_dist_mm\":";
    json_matrix_flat(d, v.e_dist_mm, 1);
  }
  if (v.latent.cols() == 2) {
    d += ",\"latent\":";
    json_matrix_flat(d, v.latent, 4);
  }
  if (v.particle_mass.cols() > 0) {
    d += ",\"particle_mass\":";
    json_matrix_flat(d, v.particle_mass, 3);
    d += ",\"particle_mass_activity\":";
    json_array(d, v.particle_mass_activity, [&](int a) { d += std::to_string(a); });
  }
  d += ",\"manifolds\":";
  json_array(d, v.manifolds, [&](const SequenceView::Manifold& m) {
    d += "{\"name\":";
    json_str(d, m.name);
    d += ",\"points\":";
    json_matrix_flat(d, m.points, 4);
    if (m.grid > 0) {
      d += ",\"grid\":" + std::to_string(m.grid) + ",\"lo\":";
      json_matrix_flat(d, m.lo.transpose(), 6);
      d += ",\"hi\":";
      json_matrix_flat(d, m.hi.transpose(), 6);
      d += ",\"density\":";
      json_matrix_flat(d, m.density, 3);
    }
    d += '}';
  });
  d += '}';

  // report.json is the evaluation's own JSON; only "</" needs care inside a script block.
  std::string evaluation = o.evaluation_json.empty() ? std::string("null") : o.evaluation_json;
  for (std::string::size_type p = 0; (p = evaluation.find("</", p)) != std::string::npos; p += 3)
    evaluation.replace(p, 2, "<\\/");

  std::string html;
  html.reserve(d.size() + evaluation.size() + 80000);
  html += "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n";
  html += "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src 'unsafe-inline'; "
          "style-src 'unsafe-inline'; img-src data:\">\n";
  html += "<title>";
  for (char c : o.title) html += c == '<' ? std::string("&lt;") : c == '&' ? std::string("&amp;") : std::string(1, c);
  html += " - manitrack report</title>\n<style>\n";
  html += kReportStyle;
  html += "</style>\n</head>\n<body>\n<script id=\"manitrack-data\" type=\"application/json\">";
  html += d;
  html += "</script>\n<script id=\"manitrack-evaluation\" type=\"application/json\">";
  html += evaluation;
  html += "</script>\n<script>\n";
  html += kReportScript;
  html += "</script>\n</body>\n</html>\n";
  return html;
}

}  // namespace manitrack::report
