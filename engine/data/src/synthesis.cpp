#include "manitrack/data/synthesis.hpp"

#include <algorithm>
#include <cstdio>
#include <filesystem>

#include "manitrack/data/ground_truth.hpp"
#include "manitrack/data/kinematics.hpp"
#include "manitrack/data/pose_bvh.hpp"
#include "manitrack/data/sensor_csv.hpp"
#include "manitrack/data/sensors.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

namespace fs = std::filesystem;

namespace manitrack::data {
namespace {

std::string safe_name(std::string s) {
  for (char& c : s)
    if (c == '/' || c == '\\' || c == ' ') c = '_';
  return s;
}

bool is_empty_dir(const fs::path& p) { return fs::is_directory(p) && fs::directory_iterator(p) == fs::directory_iterator(); }

}  // namespace

std::vector<SynthSequence> synth_sequences(const SynthSource& source, const FoldOptions& fo, bool tty) {
  std::vector<SynthSequence> seqs;
  if (!source.fold.empty() || !source.split.empty()) {
    const std::vector<std::string> folds =
        source.fold.empty() ? list_folds(source.split) : std::vector<std::string>{source.fold};
    for (std::size_t k = 0; k < folds.size(); ++k) {
      if (tty && folds.size() > 1) std::fprintf(stderr, "\rloading fold %zu/%zu %s   ", k + 1, folds.size(), folds[k].c_str());
      const Fold f = load_fold(folds[k], fo);
      // With a split, sequences go to <fold>/<sequence> (fold name without the split prefix).
      const std::string prefix = folds.size() > 1 ? folds[k].substr(folds[k].find('/') + 1) + "/" : "";
      for (const TestSequence& t : f.test) {
        SynthSequence s{prefix + safe_name(t.frames.name), t.frames, {}, t.parts};
        for (int a : t.activity) s.activity.push_back(f.activities[a]);
        seqs.push_back(std::move(s));
      }
    }
    if (tty && folds.size() > 1) std::fprintf(stderr, "\n");
    return seqs;
  }
  std::vector<MotionFile> files;
  LoadOptions lo;
  lo.fps = fo.fps;
  if (!source.bvh.empty()) {
    files.push_back(load_motion_file(source.bvh, lo));
  } else if (!source.manifest.empty()) {
    files = load_manifest(source.manifest, lo);
  } else {
    std::vector<fs::path> paths;
    for (const auto& e : fs::directory_iterator(source.dir))
      if (e.path().extension() == ".bvh") paths.push_back(e.path());
    std::sort(paths.begin(), paths.end());
    if (paths.empty()) throw Error("folder '" + source.dir + "' has no .bvh files");
    for (std::size_t i = 0; i < paths.size(); ++i) {
      if (tty) std::fprintf(stderr, "\rreading %zu/%zu %s   ", i + 1, paths.size(), paths[i].filename().c_str());
      files.push_back(load_motion_file(paths[i].string(), lo));
    }
    if (tty) std::fprintf(stderr, "\n");
  }
  for (const Recording& r : make_recordings(files, fo)) {
    SynthSequence s{safe_name(r.name), r, {}, {r.name}};
    s.activity.assign(static_cast<std::size_t>(r.poses.rows()), r.activity.empty() ? "unknown" : r.activity);
    seqs.push_back(std::move(s));
  }
  return seqs;
}

std::string check_synth_output(const std::string& out, bool force) {
  const fs::path out_dir = fs::absolute(out);
  if (fs::exists(out_dir) && !is_empty_dir(out_dir) && !force) {
    throw Error("output folder '" + out_dir.string() + "' exists and is not empty; use --force to replace it");
  }
  return out_dir.string();
}

std::string write_synth_output(const std::string& out, const std::vector<SynthSequence>& seqs, const SynthSource& source,
                               const FoldOptions& fo, const SynthOutput& output, bool tty) {
  const fs::path out_dir = check_synth_output(out, output.force);
  io::AtomicDirectory folder(out_dir.string());
  const fs::path tmp = folder.temporary_path();
  // parts: the constituent recordings in playing order, separated by ';'.
  std::string index = "sequence,frames,fps,source,subject,parts\n";
  for (std::size_t i = 0; i < seqs.size(); ++i) {
    const SynthSequence& s = seqs[i];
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
    if (output.truth_bvh) {
      if (!s.rec.body) throw Error("sequence '" + s.name + "' has no body model to write truth.bvh with");
      io::write_file_atomically((d / "truth.bvh").string(),
                                format_pose_bvh(*s.rec.body, truth.rotations, s.rec.fps, "ground truth of sequence " + s.name));
    }
    index += s.name + "," + std::to_string(s.rec.poses.rows()) + "," + std::to_string(s.rec.fps) + "," + s.rec.source +
             "," + s.rec.subject + ",";
    for (std::size_t k = 0; k < s.parts.size(); ++k) index += (k ? ";" : "") + s.parts[k];
    index += "\n";
  }
  if (output.quaternions) {
    // Orientation streams need the global poses again: only for single BVH input.
    if (source.bvh.empty()) throw Error("--quaternions is only supported with --bvh");
    LoadOptions lo;
    lo.fps = fo.fps;
    const MotionFile mf = load_motion_file(source.bvh, lo);
    const Motion m = fo.frame_step > 1 ? select_frames(mf.motion, 0, -1, fo.frame_step) : mf.motion;
    const auto& specs = fo.sensors.empty() ? skeleton_profile(mf.source).sensors : fo.sensors;
    const SensorModel sm(*seqs[0].rec.body, specs, skeleton_profile(mf.source).left_hip,
                         skeleton_profile(mf.source).right_hip);
    std::vector<std::string> names;
    for (const auto& sp : specs) names.push_back(sp.name);
    io::write_file_atomically((tmp / "sensors_quat.csv").string(),
                              format_quaternion_csv(names, sm.orientations(forward_kinematics(m))));
    if (fo.noise.enabled) std::fprintf(stderr, "note: sensors_quat.csv is clean (noise applies to sensors.csv only)\n");
  }
  if (seqs.size() > 1) io::write_file_atomically((tmp / "sequences.csv").string(), index);
  if (tty && seqs.size() > 1) std::fprintf(stderr, "\n");
  folder.commit();
  return out_dir.string();
}

}  // namespace manitrack::data
