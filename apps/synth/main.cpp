// manitrack-synth: virtual sensor streams + ground truth from motion capture, in the
// formats of docs/formats.md, so that manitrack-track can be run on them and scored.
//
//   manitrack-synth --bvh FILE.bvh --out DIR [--noise --seed N]
//   manitrack-synth --dir FOLDER   --out DIR        (one sequence per .bvh file)
//   manitrack-synth --manifest M.csv --out DIR      (one sequence per manifest row)
//   manitrack-synth --fold bandai-10/take-6 --out DIR   (the fold's test sequences)
//   manitrack-synth --split bandai-10/take --out DIR    (every fold: DIR/<fold>/<sequence>/)
//
// One sequence is written into DIR itself; several go to DIR/<sequence>/ with an index
// DIR/sequences.csv. Output is written to a temporary sibling folder and renamed at the
// end, so a failed run leaves no partial output.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <random>

#include <boost/filesystem.hpp>
#include <boost/program_options.hpp>

#include "manitrack/engine/io.hpp"
#include "manitrack/data/dataset.hpp"
#include "manitrack/data/ground_truth.hpp"
#include "manitrack/data/pose_bvh.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
namespace fs = boost::filesystem;
using namespace manitrack::data;

namespace {

struct Sequence {
  std::string name;
  Recording rec;
  std::vector<std::string> activity;  // per frame
  std::vector<std::string> parts;     // constituent recordings (a fold's test sequence)
};

std::string safe_name(std::string s) {
  for (char& c : s)
    if (c == '/' || c == '\\' || c == ' ') c = '_';
  return s;
}

bool is_empty_dir(const fs::path& p) { return fs::is_directory(p) && fs::directory_iterator(p) == fs::directory_iterator(); }

}  // namespace

int main(int argc, char** argv) {
  po::options_description opts("manitrack-synth options");
  std::string bvh, dir, manifest, fold, split, out, observation = "pitch-roll";
  std::uint64_t seed = 1;
  double fps = 30.0;
  int frame_step = 1;
  // clang-format off
  opts.add_options()
    ("help,h", "this help")
    ("bvh", po::value(&bvh), "one BVH file")
    ("dir", po::value(&dir), "a folder: every .bvh in it (not recursive), one sequence each")
    ("manifest", po::value(&manifest), "a manifest CSV (file,subject,activity,take[,first,last])")
    ("fold", po::value(&fold), "a named fold, e.g. bandai-10/take-6 (its test sequences; "
                               "list with --list-folds bandai-10/take)")
    ("split", po::value(&split), "a named split, e.g. bandai-10/take: the test sequences of every fold")
    ("list-folds", po::value<std::string>(), "print the folds of a split and exit")
    ("out", po::value(&out), "output folder (must not exist or be empty, unless --force)")
    ("force", "replace a non-empty output folder")
    ("noise", "noisy sensors: 2 deg per angle per frame + 5 deg mounting offset per recording")
    ("seed", po::value(&seed)->default_value(1), "noise seed (same seed, same output)")
    ("drift", po::value<double>()->default_value(0.0), "mounting drift, deg per sqrt(s) (0 = off; needs --noise)")
    ("observation", po::value(&observation)->default_value("pitch-roll"), "pitch-roll (2 per sensor) or gravity (3)")
    ("truth-bvh", "also write truth.bvh: the true motion on the skeleton, as manitrack-track --bvh writes the estimate")
    ("quaternions", "also write sensors_quat.csv: sensor orientations (Z-up world quaternions)")
    ("fps", po::value(&fps)->default_value(30.0), "frame rate of the output (input is resampled)")
    ("frame-step", po::value(&frame_step)->default_value(1), "keep every k-th frame");
  // clang-format on
  try {
    po::variables_map vm;
    po::store(po::parse_command_line(argc, argv, opts), vm);
    po::notify(vm);
    if (vm.count("help") || argc == 1) {
      std::cout << "manitrack-synth: virtual sensors and ground truth from motion capture\n\n" << opts << "\n";
      return 0;
    }
    if (vm.count("list-folds")) {
      for (const auto& f : list_folds(vm["list-folds"].as<std::string>())) std::cout << f << "\n";
      manitrack::io::finish_stdout();
      return 0;
    }
    const int inputs = !bvh.empty() + !dir.empty() + !manifest.empty() + !fold.empty() + !split.empty();
    if (inputs != 1) throw manitrack::Error("give exactly one of --bvh, --dir, --manifest, --fold, --split");
    if (out.empty()) throw manitrack::Error("--out DIR is required");
    const fs::path out_dir = fs::absolute(out);
    if (fs::exists(out_dir) && !is_empty_dir(out_dir) && !vm.count("force")) {
      throw manitrack::Error("output folder '" + out_dir.string() + "' exists and is not empty; use --force to replace it");
    }

    FoldOptions fo;
    fo.observation = parse_observation(observation);
    fo.noise.enabled = vm.count("noise") > 0;
    fo.noise.seed = seed;
    fo.noise.drift_sd_deg_per_sqrt_s = vm["drift"].as<double>();
    fo.fps = fps;
    fo.frame_step = frame_step;
    const bool tty = isatty(2);

    std::vector<Sequence> seqs;
    if (!fold.empty() || !split.empty()) {
      const std::vector<std::string> folds = fold.empty() ? list_folds(split) : std::vector<std::string>{fold};
      for (std::size_t k = 0; k < folds.size(); ++k) {
        if (tty && folds.size() > 1) std::fprintf(stderr, "\rloading fold %zu/%zu %s   ", k + 1, folds.size(), folds[k].c_str());
        const Fold f = load_fold(folds[k], fo);
        // With a split, sequences go to <fold>/<sequence> (fold name without the split prefix).
        const std::string prefix = folds.size() > 1 ? folds[k].substr(folds[k].find('/') + 1) + "/" : "";
        for (const TestSequence& t : f.test) {
          Sequence s{prefix + safe_name(t.frames.name), t.frames, {}, t.parts};
          for (int a : t.activity) s.activity.push_back(f.activities[a]);
          seqs.push_back(std::move(s));
        }
      }
      if (tty && folds.size() > 1) std::fprintf(stderr, "\n");
    } else {
      std::vector<MotionFile> files;
      LoadOptions lo;
      lo.fps = fps;
      if (!bvh.empty()) {
        files.push_back(load_motion_file(bvh, lo));
      } else if (!manifest.empty()) {
        files = load_manifest(manifest, lo);
      } else {
        std::vector<fs::path> paths;
        for (const auto& e : fs::directory_iterator(dir))
          if (e.path().extension() == ".bvh") paths.push_back(e.path());
        std::sort(paths.begin(), paths.end());
        if (paths.empty()) throw manitrack::Error("folder '" + dir + "' has no .bvh files");
        for (std::size_t i = 0; i < paths.size(); ++i) {
          if (tty) std::fprintf(stderr, "\rreading %zu/%zu %s   ", i + 1, paths.size(), paths[i].filename().c_str());
          files.push_back(load_motion_file(paths[i].string(), lo));
        }
        if (tty) std::fprintf(stderr, "\n");
      }
      const std::vector<Recording> recs = make_recordings(files, fo);
      for (const Recording& r : recs) {
        Sequence s{safe_name(r.name), r, {}, {r.name}};
        s.activity.assign(static_cast<std::size_t>(r.poses.rows()), r.activity.empty() ? "unknown" : r.activity);
        seqs.push_back(std::move(s));
      }
    }

    // Write everything into a temporary sibling, then rename.
    fs::create_directories(out_dir.parent_path());
    const fs::path tmp = out_dir.parent_path() / fs::unique_path("." + out_dir.filename().string() + ".tmp-%%%%%%");
    fs::create_directories(tmp);
    try {
      // parts: the constituent recordings in playing order, separated by ';'.
      std::string index = "sequence,frames,fps,source,subject,parts\n";
      for (std::size_t i = 0; i < seqs.size(); ++i) {
        const Sequence& s = seqs[i];
        if (tty && seqs.size() > 1) std::fprintf(stderr, "\rwriting %zu/%zu %s   ", i + 1, seqs.size(), s.name.c_str());
        const fs::path d = seqs.size() == 1 ? tmp : tmp / s.name;
        fs::create_directories(d);
        SensorStream st;
        st.index_column = "frame";
        st.index = Eigen::VectorXd::LinSpaced(s.rec.sensors.rows(), 0, static_cast<double>(s.rec.sensors.rows() - 1));
        st.observations = s.rec.sensors;
        st.kind = fo.observation;
        const auto& specs = fo.sensors.empty() ? skeleton_profile(s.rec.source).sensors : fo.sensors;
        for (const auto& sp : specs) st.sensors.push_back(sp.name);
        write_sensor_csv((d / "sensors.csv").string(), st);
        const GroundTruth truth = make_ground_truth(s.rec, s.activity);
        write_ground_truth(d.string(), truth);
        if (vm.count("truth-bvh")) {
          if (!s.rec.body) throw manitrack::Error("sequence '" + s.name + "' has no body model to write truth.bvh with");
          std::ofstream b((d / "truth.bvh").string(), std::ios::binary);
          b << format_pose_bvh(*s.rec.body, truth.rotations, s.rec.fps, "ground truth of sequence " + s.name);
          if (!b) throw manitrack::Error("cannot write '" + (d / "truth.bvh").string() + "'");
        }
        index += s.name + "," + std::to_string(s.rec.poses.rows()) + "," + std::to_string(s.rec.fps) + "," +
                 s.rec.source + "," + s.rec.subject + ",";
        for (std::size_t k = 0; k < s.parts.size(); ++k) index += (k ? ";" : "") + s.parts[k];
        index += "\n";
      }
      if (vm.count("quaternions")) {
        // Orientation streams need the global poses again: only for single BVH input.
        if (bvh.empty()) throw manitrack::Error("--quaternions is only supported with --bvh");
        LoadOptions lo;
        lo.fps = fps;
        const MotionFile mf = load_motion_file(bvh, lo);
        const Motion m = frame_step > 1 ? select_frames(mf.motion, 0, -1, frame_step) : mf.motion;
        const auto& specs = fo.sensors.empty() ? skeleton_profile(mf.source).sensors : fo.sensors;
        const SensorModel sm(*seqs[0].rec.body, specs, skeleton_profile(mf.source).left_hip,
                             skeleton_profile(mf.source).right_hip);
        std::vector<std::string> names;
        for (const auto& sp : specs) names.push_back(sp.name);
        manitrack::io::write_file_atomically((tmp / "sensors_quat.csv").string(),
                                             format_quaternion_csv(names, sm.orientations(forward_kinematics(m))));
        if (fo.noise.enabled) std::fprintf(stderr, "note: sensors_quat.csv is clean (noise applies to sensors.csv only)\n");
      }
      if (seqs.size() > 1) {
        manitrack::io::write_file_atomically((tmp / "sequences.csv").string(), index);
      }
      if (tty && seqs.size() > 1) std::fprintf(stderr, "\n");
      if (fs::exists(out_dir)) fs::remove_all(out_dir);
      fs::rename(tmp, out_dir);
    } catch (...) {
      boost::system::error_code ec;
      fs::remove_all(tmp, ec);
      throw;
    }
    std::fprintf(stderr, "wrote %zu sequence%s to %s\n", seqs.size(), seqs.size() == 1 ? "" : "s", out_dir.c_str());
    return 0;
  } catch (const manitrack::Error& e) {
    std::fprintf(stderr, "manitrack-synth: %s\n", e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "manitrack-synth: %s\n", e.what());
    return 1;
  }
}
