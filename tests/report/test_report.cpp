// Motion out and the report, run as the user runs them (subprocesses): manitrack-track --bvh,
// manitrack-bvh, manitrack-synth --truth-bvh, manitrack-report. Data-free cases use the
// synthetic model (no body model); the real cases use Bandai files when the data is present.
#include <catch2/catch.hpp>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "../model/synthetic_set.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/ground_truth.hpp"
#include "manitrack/data/rotation.hpp"
#include "manitrack/engine/compound_estimator.hpp"
#include "manitrack/engine/config.hpp"
#include "manitrack/engine/model_file.hpp"
#include "manitrack/engine/session.hpp"
#include "manitrack/report/csv_table.hpp"
#include "manitrack/report/html_report.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/sdk/error.hpp"

using namespace manitrack;
using namespace manitrack::engine;
using Catch::Matchers::Contains;
namespace fs = std::filesystem;

namespace {

const std::string kBin = std::string(MANITRACK_BINARY_DIR) + "/bin/";

struct Result {
  int status = 0;
  std::string out, err;
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Result run(const std::string& command, const fs::path& dir) {
  const fs::path out = dir / "stdout.txt", err = dir / "stderr.txt";
  const int raw = std::system((command + " > '" + out.string() + "' 2> '" + err.string() + "'").c_str());
  Result r;
  r.status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
}

struct Workspace {
  fs::path dir;
  explicit Workspace(const char* tag) {
    dir = fs::temp_directory_path() / ("manitrack-report-test-" + std::string(tag) + "-" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Workspace() { fs::remove_all(dir); }
};

std::string q(const fs::path& p) { return "'" + p.string() + "'"; }

// y columns of an estimate CSV (N x d_y).
Eigen::MatrixXd estimate_poses(const report::CsvTable& t, const data::BodyModel& body) {
  const std::vector<std::string> labels = body.pose_labels();
  Eigen::MatrixXd y(static_cast<Eigen::Index>(t.rows.size()), static_cast<Eigen::Index>(labels.size()));
  for (std::size_t c = 0; c < labels.size(); ++c) {
    const int col = t.require("y." + labels[c], "test");
    for (std::size_t r = 0; r < t.rows.size(); ++r) y(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = t.number(r, col);
  }
  return y;
}

Eigen::MatrixXd bvh_poses(const fs::path& path, const data::BodyModel& body) {
  return body.encode(data::motion_from_bvh(data::read_bvh(path.string()), body.skeleton().mm_per_unit));
}

}  // namespace

TEST_CASE("prior contours of a 3-D manifold are the prior's marginal over the third dimension", "[report]") {
  register_compound_methods();
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;
  const PluginRegistry registry(o);
  // d_x = 3 and an exact Gaussian KDE (full kernel covariance H): its marginal over x3 has the
  // closed form mean_i N([x1 x2]; p_i[0:2], H[0:2, 0:2]), the oracle below.
  std::string text = synthetic_set::config_text();
  const std::string embedder = "k = 10\n", prior = "[prior]\nplugin = gaussian_kde\n";
  text.insert(text.find(embedder) + embedder.size(), "d_x = 3\n");
  text.insert(text.find(prior) + prior.size(), "evaluation = exact\ncovariance = full\n");
  const Config config = Config::from_string(text, "synthetic3.ini");
  const TrainContext ctx{config, registry, nullptr, false};
  const TrainingSet set = synthetic_set::training_set();
  SensorSetup sensors;
  sensors.sensors = {{"a", "SegA", "EndA", "left"}, {"b", "SegB", "EndB", "right"}};
  sensors.columns = set.sensor_columns;
  const TrainedMethod t = train_method("compound", set, sensors, ctx, text);
  const CompoundModel& model = dynamic_cast<const CompoundEstimator&>(*t.estimator).model();

  report::SequenceView view;
  for (const ActivityModel& a : model.manifolds) {
    REQUIRE(a.latent_dim == 3);
    report::SequenceView::Manifold m;
    m.name = a.name;
    m.points = a.latent_train.leftCols(2);
    view.manifolds.push_back(m);
  }
  report::add_prior_density(view, *t.estimator);
  for (std::size_t k = 0; k < view.manifolds.size(); ++k) {
    const report::SequenceView::Manifold& m = view.manifolds[k];
    REQUIRE(m.grid == 48);
    REQUIRE(m.density.size() == 48 * 48);
    CHECK(m.density.maxCoeff() == Approx(1.0));
    StateArchive prior;
    model.manifolds[k].prior->save(prior);
    const Eigen::MatrixXd& points = prior.get_matrix("points");
    const Eigen::Matrix2d H2 = prior.get_matrix("kernel_covariance").topLeftCorner(2, 2);
    const Eigen::Matrix2d inv = H2.inverse();
    Eigen::VectorXd oracle(48 * 48);
    for (int i = 0; i < 48; ++i)
      for (int j = 0; j < 48; ++j) {
        const Eigen::Vector2d x(m.lo[0] + (j + 0.5) / 48 * (m.hi[0] - m.lo[0]), m.lo[1] + (i + 0.5) / 48 * (m.hi[1] - m.lo[1]));
        double sum = 0;
        for (Eigen::Index r = 0; r < points.rows(); ++r) {
          const Eigen::Vector2d d = x - points.row(r).head<2>().transpose();
          sum += std::exp(-0.5 * d.dot(inv * d));
        }
        oracle[i * 48 + j] = sum;
      }
    oracle /= oracle.maxCoeff();
    INFO("manifold " << m.name << ": largest difference to the closed-form marginal "
                     << (m.density - oracle).cwiseAbs().maxCoeff());
    CHECK((m.density - oracle).cwiseAbs().maxCoeff() < 1e-3);
  }
}

TEST_CASE("CSV tables name the file, line and column of a bad cell", "[report]") {
  const report::CsvTable t = report::parse_csv_table("# comment\nframe,activity,x\r\n0,walk,1.5\n\n1,run,abc\n", "e.csv");
  REQUIRE(t.rows.size() == 2);
  CHECK(t.number(0, 2) == 1.5);
  CHECK_THROWS_WITH(t.number(1, 2), Contains("e.csv:5:3") && Contains("'abc'"));
  CHECK_THROWS_WITH(t.require("y.Hips.tilt_x", "the pose"), Contains("e.csv:1") && Contains("frame,activity,x"));
  CHECK_THROWS_WITH(report::parse_csv_table("a,b\n1\n", "short.csv"), Contains("short.csv:2") && Contains("2 cells"));
  CHECK_THROWS_WITH(report::parse_csv_table("\n# nothing\n", "empty.csv"), Contains("empty.csv:1: empty file"));
}

TEST_CASE("track --bvh and the report refuse a model without a body model, writing nothing", "[report][apps]") {
  Workspace ws("nobody");
  register_compound_methods();
  PluginRegistry::Options o;
  o.use_environment = false;
  o.use_install_prefix = false;
  const PluginRegistry registry(o);
  Config config = Config::from_string(synthetic_set::config_text(), "synthetic.ini");
  TrainContext ctx{config, registry, nullptr, false};
  const TrainingSet set = synthetic_set::training_set();
  SensorSetup sensors;
  sensors.sensors = {{"a", "SegA", "EndA"}, {"b", "SegB", "EndB"}};
  sensors.columns = set.sensor_columns;
  TrainedMethod trained = train_method("compound", set, sensors, ctx, synthetic_set::config_text());
  const fs::path model = ws.dir / "synthetic.mtm";
  write_model_file(model.string(), trained.file);
  std::string csv = "frame,a.pitch,a.roll,b.pitch,b.roll\n";
  const Eigen::MatrixXd s = synthetic_set::test_stream(30);
  for (Eigen::Index t = 0; t < s.rows(); ++t)
    csv += std::to_string(t) + "," + std::to_string(s(t, 0)) + "," + std::to_string(s(t, 1)) + "," +
           std::to_string(s(t, 2)) + "," + std::to_string(s(t, 3)) + "\n";
  write(ws.dir / "sensors.csv", csv);

  const Result r = run(kBin + "manitrack-track --model " + q(model) + " --sensors " + q(ws.dir / "sensors.csv") +
                           " --out " + q(ws.dir / "est.csv") + " --bvh " + q(ws.dir / "est.bvh"),
                       ws.dir);
  CHECK(r.status == 1);
  CHECK_THAT(r.err, Contains("synthetic.mtm") && Contains("no body model"));
  CHECK_FALSE(fs::exists(ws.dir / "est.csv"));
  CHECK_FALSE(fs::exists(ws.dir / "est.bvh"));

  REQUIRE(run(kBin + "manitrack-track --model " + q(model) + " --sensors " + q(ws.dir / "sensors.csv") + " --out " +
                  q(ws.dir / "est.csv"),
              ws.dir)
              .status == 0);
  const Result p = run(kBin + "manitrack-report --model " + q(model) + " --estimate " + q(ws.dir / "est.csv") +
                           " --out " + q(ws.dir / "r.html"),
                       ws.dir);
  CHECK(p.status == 1);
  CHECK_THAT(p.err, Contains("no body model"));
  CHECK_FALSE(fs::exists(ws.dir / "r.html"));
}

TEST_CASE("Real data: BVH of estimate and truth, and the report, from the apps", "[report][apps][data]") {
  std::string root;
  try {
    root = data::data_root();
  } catch (const Error&) {
    WARN("no motion data (../shared/data or MANITRACK_DATA): skipping the real-data report case");
    return;
  }
  const fs::path bandai = fs::path(root) / "bandai-namco/dataset-2/data";
  if (!fs::exists(bandai / "dataset-2_wave-right-hand_normal_001.bvh")) {
    WARN("bandai dataset-2 not found under " + root + ": skipping");
    return;
  }
  Workspace ws("real");
  std::string train = "file,subject,activity,take\n", test = train;
  for (const char* act : {"wave-right-hand", "raise-up-right-hand"}) {
    for (const char* take : {"001", "002"})
      train += (bandai / ("dataset-2_" + std::string(act) + "_normal_" + take + ".bvh")).string() + ",normal," + act + "," + take + "\n";
    test += (bandai / ("dataset-2_" + std::string(act) + "_normal_003.bvh")).string() + ",normal," + act + ",003\n";
  }
  write(ws.dir / "train.csv", train);
  write(ws.dir / "test.csv", test);
  const fs::path model = ws.dir / "real.mtm";
  Result t = run(kBin + "manitrack-train --config '" + std::string(MANITRACK_SOURCE_DIR) +
                     "/share/configs/default.ini' --manifest " + q(ws.dir / "train.csv") +
                     " --set data.frame_step=2 --set tracker.particles=100 --set embedder.k=10 --set embedder.subsample=1 "
                     "--set embedder.temporal_exclusion=3 --out " + q(model),
                 ws.dir);
  INFO(t.err);
  REQUIRE(t.status == 0);
  Result s = run(kBin + "manitrack-synth --manifest " + q(ws.dir / "test.csv") + " --noise --truth-bvh --out " + q(ws.dir / "synth"), ws.dir);
  INFO(s.err);
  REQUIRE(s.status == 0);
  const fs::path seq = ws.dir / "synth" / "dataset-2_wave-right-hand_normal_003";
  const fs::path other = ws.dir / "synth" / "dataset-2_raise-up-right-hand_normal_003";
  REQUIRE(fs::exists(seq / "truth.bvh"));

  const ModelFile file = read_model_file(model.string());
  REQUIRE(file.body);
  const data::BodyModel& body = *file.body;

  SECTION("the truth BVH holds the ground truth's rotations on the training layout") {
    const data::BvhFile bvh = data::read_bvh((seq / "truth.bvh").string());
    CHECK(bvh.fps() == Approx(30.0).epsilon(1e-6));
    CHECK(bvh.joints[static_cast<std::size_t>(bvh.joint_index("Hips"))].channels.size() == 6);
    const data::Motion m = data::motion_from_bvh(bvh, 10.0);
    const data::GroundTruth truth = data::read_ground_truth(seq.string());
    REQUIRE(m.frames() == truth.rotations.rows());
    double worst = 0;
    for (Eigen::Index f = 0; f < m.frames(); ++f)
      for (int k = 0; k < body.joint_count(); ++k)
        worst = std::max(worst, data::quat_at(m.rotations, f, m.skeleton->index_of(truth.joints[static_cast<std::size_t>(k)]))
                                    .angularDistance(data::quat_at(truth.rotations, f, k).normalized()));
    CHECK(worst < 1e-6);
  }

  SECTION("track --bvh and manitrack-bvh write the estimate; the report opens it with the truth") {
    Result k = run(kBin + "manitrack-track --model " + q(model) + " --sensors " + q(seq / "sensors.csv") + " --out " +
                       q(ws.dir / "est.csv") + " --bvh " + q(ws.dir / "est.bvh"),
                   ws.dir);
    INFO(k.err);
    REQUIRE(k.status == 0);
    const report::CsvTable est = report::read_csv_table((ws.dir / "est.csv").string());
    const Eigen::MatrixXd y = estimate_poses(est, body);
    const data::BvhFile bvh = data::read_bvh((ws.dir / "est.bvh").string());
    CHECK(bvh.frames.rows() == y.rows());
    CHECK(bvh.fps() == Approx(30.0).epsilon(1e-6));
    CHECK_THAT(slurp(ws.dir / "est.bvh"), Contains("# manitrack: estimate of manitrack-track") && Contains("heading"));
    // The estimate CSV has 7 significant digits; the BVH is made from the unrounded poses.
    CHECK((bvh_poses(ws.dir / "est.bvh", body) - y).cwiseAbs().maxCoeff() < 1e-5);

    // A `time` column sets the BVH's rate, in file and in stream mode alike.
    {
      const report::CsvTable in = report::read_csv_table((seq / "sensors.csv").string());
      std::string timed = "time";
      for (std::size_t c = 1; c < in.header.size(); ++c) timed += "," + in.header[c];
      timed += "\n";
      for (std::size_t r2 = 0; r2 < 40; ++r2) {
        timed += std::to_string(0.04 * static_cast<double>(r2));
        for (std::size_t c = 1; c < in.header.size(); ++c) timed += "," + in.rows[r2][c];
        timed += "\n";
      }
      write(ws.dir / "timed.csv", timed);
      for (const char* mode : {"", " --stream"}) {
        Result tk = run(kBin + "manitrack-track --quiet --model " + q(model) + " --sensors " + q(ws.dir / "timed.csv") +
                            mode + " --out " + q(ws.dir / "timed_est.csv") + " --bvh " + q(ws.dir / "timed.bvh"),
                        ws.dir);
        INFO(mode << tk.err);
        REQUIRE(tk.status == 0);
        const data::BvhFile timed_bvh = data::read_bvh((ws.dir / "timed.bvh").string());
        CHECK(timed_bvh.fps() == Approx(25.0).epsilon(1e-6));
        CHECK(timed_bvh.frames.rows() == 40);
      }
    }

    Result b = run(kBin + "manitrack-bvh --model " + q(model) + " --csv " + q(ws.dir / "est.csv") + " --out " + q(ws.dir / "conv.bvh"), ws.dir);
    INFO(b.err);
    REQUIRE(b.status == 0);
    CHECK((bvh_poses(ws.dir / "conv.bvh", body) - y).cwiseAbs().maxCoeff() < 1e-5);
    // A CSV without rotation columns: a clear error and no file.
    Result bad = run(kBin + "manitrack-bvh --model " + q(model) + " --csv " + q(seq / "activity.csv") + " --out " + q(ws.dir / "bad.bvh"), ws.dir);
    CHECK(bad.status == 1);
    CHECK_THAT(bad.err, Contains("activity.csv:1") && Contains("Hips.qw"));
    CHECK_FALSE(fs::exists(ws.dir / "bad.bvh"));

    // --mass: one row per frame, one column per activity, each row a distribution.
    Result km = run(kBin + "manitrack-track --quiet --model " + q(model) + " --sensors " + q(seq / "sensors.csv") +
                        " --out " + q(ws.dir / "est_m.csv") + " --mass " + q(ws.dir / "mass.csv"),
                    ws.dir);
    INFO(km.err);
    REQUIRE(km.status == 0);
    CHECK(slurp(ws.dir / "est_m.csv") == slurp(ws.dir / "est.csv"));  // recording the mass changes nothing
    const report::CsvTable mass = report::read_csv_table((ws.dir / "mass.csv").string());
    CHECK(mass.header == std::vector<std::string>{"frame", file.activities[0], file.activities[1]});
    REQUIRE(mass.rows.size() == est.rows.size());
    int agree = 0;
    for (std::size_t r2 = 0; r2 < mass.rows.size(); ++r2) {
      const double a0 = mass.number(r2, 1), a1 = mass.number(r2, 2);
      CHECK(a0 + a1 == Approx(1.0).margin(2e-4));
      CHECK(a0 >= 0);
      CHECK(a1 >= 0);
      // The chosen activity is decided by the top particles, which mostly carry the mass.
      agree += est.rows[r2][1] == (a0 >= a1 ? file.activities[0] : file.activities[1]);
    }
    CHECK(agree > 0.8 * static_cast<double>(mass.rows.size()));

    Result r = run(kBin + "manitrack-report --model " + q(model) + " --estimate " + q(ws.dir / "est.csv") + " --truth " +
                       q(seq) + " --mass " + q(ws.dir / "mass.csv") + " --out " + q(ws.dir / "report.html"),
                   ws.dir);
    INFO(r.err);
    REQUIRE(r.status == 0);
    const std::string html = slurp(ws.dir / "report.html");
    CHECK_THAT(html, Contains("id=\"manitrack-data\"") && Contains("manitrackReport") && Contains("\"particle_mass\":["));
    // Self-contained: no resource is loaded from anywhere.
    CHECK(html.find("src=\"http") == std::string::npos);
    CHECK(html.find("href=\"http") == std::string::npos);
    CHECK(html.find("import ") == std::string::npos);

    // --prior-contours: each 2-D manifold carries its prior on a 48 x 48 grid, scaled to max 1.
    Result pc = run(kBin + "manitrack-report --prior-contours --model " + q(model) + " --estimate " + q(ws.dir / "est.csv") +
                        " --out " + q(ws.dir / "contours.html"),
                    ws.dir);
    INFO(pc.err);
    REQUIRE(pc.status == 0);
    const std::string contours = slurp(ws.dir / "contours.html");
    std::size_t grids = 0;
    for (std::size_t p2 = 0; (p2 = contours.find("\"grid\":48,", p2)) != std::string::npos; ++p2) ++grids;
    CHECK(grids == 2);
    CHECK(contours.find("\"density\":[") != std::string::npos);
    CHECK(html.find("\"density\":[") == std::string::npos);  // off by default

    // The truth of another sequence (another frame count): refused, no report written.
    Result wrong = run(kBin + "manitrack-report --model " + q(model) + " --estimate " + q(ws.dir / "est.csv") +
                           " --truth " + q(other) + " --out " + q(ws.dir / "wrong.html"),
                       ws.dir);
    CHECK(wrong.status == 1);
    CHECK_THAT(wrong.err, Contains("activity.csv") && Contains("frames"));
    CHECK_FALSE(fs::exists(ws.dir / "wrong.html"));

    // The per-frame errors: positive for the estimate, zero for the truth read as an estimate.
    const report::SequenceView view = report::load_sequence_view(file, model.string(), est, seq.string());
    REQUIRE(view.has_truth);
    CHECK(view.e_ang_deg.size() == y.rows());
    CHECK(view.e_ang_deg.mean() > 0.5);
    CHECK(view.e_ang_deg.mean() < 40);
    CHECK(view.manifolds.size() == 2);
    const report::CsvTable rot = report::read_csv_table((seq / "rotations.csv").string());
    const report::CsvTable pos = report::read_csv_table((seq / "positions.csv").string());
    const report::CsvTable act = report::read_csv_table((seq / "activity.csv").string());
    std::string fake = "frame,activity,activity_id,confidence,reinitialised";
    for (std::size_t c = 1; c < rot.header.size(); ++c) fake += "," + rot.header[c];
    for (std::size_t c = 1; c < pos.header.size(); ++c) fake += "," + pos.header[c];
    fake += "\n";
    for (std::size_t r2 = 0; r2 < rot.rows.size(); ++r2) {
      fake += rot.rows[r2][0] + "," + act.rows[r2][1] + ",0,1,0";
      for (std::size_t c = 1; c < rot.header.size(); ++c) fake += "," + rot.rows[r2][c];
      for (std::size_t c = 1; c < pos.header.size(); ++c) fake += "," + pos.rows[r2][c];
      fake += "\n";
    }
    const report::SequenceView same =
        report::load_sequence_view(file, model.string(), report::parse_csv_table(fake, "truth-as-estimate"), seq.string());
    CHECK(same.e_ang_deg.cwiseAbs().maxCoeff() < 1e-4);
    CHECK(same.e_dist_mm.cwiseAbs().maxCoeff() < 1e-3);
    CHECK(same.estimated == same.truth);
  }
}
