#include "manitrack/data/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <thread>

#include "manitrack/data/bvh.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"
#include "fnv1a.hpp"
#include "split.hpp"

#ifndef MANITRACK_DEFAULT_DATA_DIR
#define MANITRACK_DEFAULT_DATA_DIR "../shared/data"
#endif

namespace fs = std::filesystem;

namespace manitrack::data {
namespace {

const std::vector<std::string> kBandai10Activities = {
    "walk", "walk-turn-left", "walk-turn-right", "run", "wave-both-hands", "wave-left-hand", "wave-right-hand",
    "raise-up-both-hands", "raise-up-left-hand", "raise-up-right-hand"};
const std::vector<std::string> kBandai10Styles = {"active", "elderly", "exhausted", "feminine",
                                                   "masculine", "normal", "youthful"};
const std::vector<std::string> kBandaiD1Activities = {"bow", "bye", "byebye", "guide", "dash",
                                                       "run", "walk", "walk-back", "walk-left", "walk-right"};
const std::vector<std::string> kBandaiD1Styles = {"normal", "happy",  "sad",      "angry",   "proud",
                                                   "not-confident", "masculinity", "feminine", "childish", "old",
                                                   "tired",  "active", "musical",  "giant",   "chimpira"};
const std::vector<std::string> kCmuWalkSubjects = {"02", "05", "06", "07", "08", "10", "12", "16"};

std::vector<SensorSpec> six(const char* lfa, const char* lh, const char* rfa, const char* rh, const char* lua,
                            const char* rua, const char* lsh, const char* lf, const char* rsh, const char* rf) {
  // The paper's six: forearms near the wrists, upper arms, shins.
  return {{"left_forearm", lfa, lh, "left"},      {"right_forearm", rfa, rh, "right"},
          {"left_upper_arm", lua, lfa, "left"},   {"right_upper_arm", rua, rfa, "right"},
          {"left_shin", lsh, lf, "left"},         {"right_shin", rsh, rf, "right"}};
}

const std::vector<SkeletonProfile>& profiles() {
  static const std::vector<SkeletonProfile> p = [] {
    const std::vector<std::string> bandai_joints = {
        "Hips",       "Spine",      "Chest",      "Neck",       "Head",       "Shoulder_L", "UpperArm_L",
        "LowerArm_L", "Hand_L",     "Shoulder_R", "UpperArm_R", "LowerArm_R", "Hand_R",     "UpperLeg_L",
        "LowerLeg_L", "Foot_L",     "Toes_L",     "UpperLeg_R", "LowerLeg_R", "Foot_R",     "Toes_R"};
    const auto bandai_sensors = six("LowerArm_L", "Hand_L", "LowerArm_R", "Hand_R", "UpperArm_L", "UpperArm_R",
                                    "LowerLeg_L", "Foot_L", "LowerLeg_R", "Foot_R");
    SkeletonProfile b2{"bandai-2", 10.0, bandai_joints, "UpperLeg_L", "UpperLeg_R", bandai_sensors};
    SkeletonProfile b1 = b2;
    b1.source = "bandai-1";
    // cgspeed-daz: offsets in cm (thigh 36.8, shin 45.1). Left out: eyes, fingers,
    // collars and buttocks (their channels are constant 0 in all 33 files).
    SkeletonProfile daz{"cmu-daz",
                        10.0,
                        {"hip", "abdomen", "chest", "neck", "head", "lShldr", "lForeArm", "lHand", "rShldr", "rForeArm",
                         "rHand", "lThigh", "lShin", "lFoot", "rThigh", "rShin", "rFoot"},
                        "lThigh",
                        "rThigh",
                        six("lForeArm", "lHand", "rForeArm", "rHand", "lShldr", "rShldr", "lShin", "lFoot", "rShin",
                            "rFoot")};
    // cgspeed-mb: CMU ASF units, 1 unit = (1/0.45) * 2.54 cm = 56.444 mm. Left out:
    // fingers/thumbs (no captured data, CMU) and L/RHipJoint, L/RightShoulder (constant 0).
    SkeletonProfile mb{"cmu-mb",
                       1000.0 / 0.45 * 0.0254,
                       {"Hips", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase", "RightUpLeg", "RightLeg",
                        "RightFoot", "RightToeBase", "LowerBack", "Spine", "Spine1", "Neck", "Neck1", "Head", "LeftArm",
                        "LeftForeArm", "LeftHand", "RightArm", "RightForeArm", "RightHand"},
                       "LeftUpLeg",
                       "RightUpLeg",
                       six("LeftForeArm", "LeftHand", "RightForeArm", "RightHand", "LeftArm", "RightArm", "LeftLeg",
                           "LeftFoot", "RightLeg", "RightFoot")};
    return std::vector<SkeletonProfile>{b2, b1, daz, mb};
  }();
  return p;
}

using detail::fnv1a;

// Seeded Fisher-Yates with a splitmix64 stream (portable, unlike std::shuffle).
template <class T>
void seeded_shuffle(std::vector<T>& v, std::uint64_t seed) {
  std::uint64_t state = seed;
  auto next = [&state] {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  };
  for (std::size_t i = v.size(); i > 1; --i) std::swap(v[i - 1], v[next() % i]);
}

// Runs body(i) for i in [0, n) on up to 4 threads (file parsing and per-recording work are
// independent); the first exception (lowest index) is rethrown on the caller's thread.
template <class Body>
void parallel_for(std::size_t n, Body body) {
  const std::size_t threads = std::min<std::size_t>({n, 4, std::max(1u, std::thread::hardware_concurrency())});
  std::vector<std::exception_ptr> errors(n);
  auto run = [&](std::size_t t) {
    for (std::size_t i = t; i < n; i += threads) {
      try {
        body(i);
      } catch (...) {
        errors[i] = std::current_exception();
      }
    }
  };
  std::vector<std::thread> pool;
  for (std::size_t t = 1; t < threads; ++t) pool.emplace_back(run, t);
  if (threads > 0) run(0);
  for (auto& th : pool) th.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

std::string take_str(int k) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "%03d", k);
  return buf;
}

}  // namespace

const SkeletonProfile& skeleton_profile(const std::string& source) {
  for (const auto& p : profiles())
    if (p.source == source) return p;
  std::string known;
  for (const auto& p : profiles()) known += (known.empty() ? "" : ", ") + p.source;
  throw Error("unknown motion source '" + source + "'; known: " + known);
}

std::string detect_source(const BvhFile& bvh, const std::string& path) {
  const std::string stem = fs::path(path).stem().string();
  if (bvh.joint_index("joint_Root") >= 0 && bvh.joint_index("Hips") >= 0)
    return stem.rfind("dataset-1_", 0) == 0 ? "bandai-1" : "bandai-2";
  if (bvh.joint_index("hip") >= 0 && bvh.joint_index("abdomen") >= 0) return "cmu-daz";
  if (bvh.joint_index("Hips") >= 0 && bvh.joint_index("LHipJoint") >= 0) return "cmu-mb";
  return "";
}

std::string data_root() {
  const char* env = std::getenv("MANITRACK_DATA");
  if (env && *env) {
    if (fs::is_directory(env)) return env;
    throw Error(std::string("MANITRACK_DATA='") + env + "' is not a directory; set it to the folder holding "
                "bandai-namco/ and cmu-mocap/ (see docs/data.md)");
  }
  if (fs::is_directory(MANITRACK_DEFAULT_DATA_DIR)) return MANITRACK_DEFAULT_DATA_DIR;
  throw Error(std::string("no motion data: $MANITRACK_DATA is not set and the default data folder '") +
              MANITRACK_DEFAULT_DATA_DIR + "' does not exist; set MANITRACK_DATA (see docs/data.md for the download)");
}

MotionFile load_motion_file(const std::string& path, const LoadOptions& options) {
  const BvhFile bvh = read_bvh(path);
  MotionFile out;
  out.path = path;
  out.name = fs::path(path).stem().string();
  out.source = detect_source(bvh, path);
  double mm = options.mm_per_unit;
  if (!(mm > 0)) {
    if (out.source.empty()) {
      throw Error(path + ": unknown skeleton (not Bandai Namco, CMU cgspeed-daz or cgspeed-mb); give the unit "
                         "factor (mm per file unit) and a pose joint set explicitly");
    }
    mm = skeleton_profile(out.source).mm_per_unit;
  }
  Motion m = motion_from_bvh(bvh, mm);
  if (options.first > 0 || options.last >= 0) {
    if (options.first >= m.frames()) {
      throw Error(path + ": frame range starts at " + std::to_string(options.first) + " but the file has " +
                  std::to_string(m.frames()) + " frames");
    }
    const double fps = m.fps;
    m = select_frames(m, options.first, options.last, 1);
    m.fps = fps;
  }
  if (options.fps > 0) m = resample(m, options.fps);
  out.motion = std::move(m);
  // Names: Bandai dataset-{1,2}_{content}_{style}_{NNN}; CMU [CMU_]SS_TT.
  const std::vector<std::string> parts = detail::split_fields(out.name, '_');
  if (parts.size() == 4 && parts[0].rfind("dataset-", 0) == 0) {
    out.activity = parts[1];
    out.subject = parts[2];
    out.take = parts[3];
  } else if (parts.size() >= 2) {
    out.subject = parts[parts.size() - 2];
    out.take = parts.back();
  }
  return out;
}

std::vector<ManifestEntry> read_manifest(const std::string& path) {
  return parse_manifest(io::read_file(path, "manifest CSV"), path);
}

std::vector<ManifestEntry> parse_manifest(const std::string& text, const std::string& path) {
  std::istringstream in(text);
  std::string line;
  int ln = 0;
  std::vector<std::string> header;
  std::vector<ManifestEntry> out;
  while (std::getline(in, line)) {
    ++ln;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::vector<std::string> cells = detail::split_fields(line, ',');
    if (header.empty()) {
      header = cells;
      const std::vector<std::string> need = {"file", "subject", "activity", "take"};
      if (header.size() < 4 || !std::equal(need.begin(), need.end(), header.begin()) ||
          (header.size() != 4 && header.size() != 6) ||
          (header.size() == 6 && (header[4] != "first" || header[5] != "last"))) {
        throw Error(path + ":" + std::to_string(ln) + ":1: expected the header 'file,subject,activity,take[,first,last]', found '" +
                    line + "'");
      }
      continue;
    }
    if (cells.size() != header.size()) {
      throw Error(path + ":" + std::to_string(ln) + ":" + std::to_string(std::min(cells.size(), header.size()) + 1) +
                  ": expected " + std::to_string(header.size()) + " cells, found " + std::to_string(cells.size()));
    }
    ManifestEntry e{cells[0], cells[1], cells[2], cells[3]};
    if (e.file.empty()) throw Error(path + ":" + std::to_string(ln) + ":1: empty file name");
    if (header.size() == 6) {
      for (int k : {4, 5}) {
        if (cells[k].empty()) continue;
        // Parsed in the type it is stored in; out of range (or a sign, blanks, a fraction) is an error.
        Eigen::Index v = -1;
        const char* cell_begin = cells[k].data();
        const char* cell_end = cell_begin + cells[k].size();
        const auto [ptr, ec] = std::from_chars(cell_begin, cell_end, v);
        if (ec != std::errc() || ptr != cell_end || v < 0) {
          throw Error(path + ":" + std::to_string(ln) + ":" + std::to_string(k + 1) + ": expected a frame index (integer >= 0) in column '" +
                      header[k] + "', found '" + cells[k] + "'");
        }
        (k == 4 ? e.first : e.last) = v;
      }
      if (e.last >= 0 && e.first > e.last) {
        throw Error(path + ":" + std::to_string(ln) + ":5: the frame range " + std::to_string(e.first) + ".." +
                    std::to_string(e.last) + " is empty (first must not exceed last)");
      }
    }
    fs::path f(e.file);
    if (f.is_relative()) e.file = (fs::path(path).parent_path() / f).string();
    out.push_back(e);
  }
  if (header.empty()) throw Error(path + ":1:1: empty manifest; expected the header 'file,subject,activity,take[,first,last]'");
  return out;
}

std::vector<MotionFile> load_manifest(const std::string& path, const LoadOptions& options) {
  std::vector<MotionFile> out;
  for (const ManifestEntry& e : read_manifest(path)) {
    LoadOptions o = options;
    o.first = e.first;
    o.last = e.last;
    MotionFile m = load_motion_file(e.file, o);
    m.subject = e.subject;
    m.activity = e.activity;
    m.take = e.take;
    if (e.first > 0 || e.last >= 0) m.name += "[" + std::to_string(e.first) + ":" + std::to_string(e.last) + "]";
    out.push_back(std::move(m));
  }
  return out;
}

namespace {

Motion stepped(const Motion& m, int step) { return step > 1 ? select_frames(m, 0, -1, step) : m; }

}  // namespace

std::vector<Recording> make_recordings(const std::vector<MotionFile>& files, const FoldOptions& options,
                                       const std::vector<std::size_t>& fit_on) {
  if (files.empty()) throw Error("make_recordings: no motion files");
  std::vector<std::string> joint_set = options.joint_set;
  if (joint_set.empty()) {
    if (files[0].source.empty()) throw Error(files[0].path + ": unknown skeleton, give a pose joint set explicitly");
    joint_set = skeleton_profile(files[0].source).joint_set;
  }
  std::vector<Motion> fit_motions;
  std::vector<std::size_t> idx = fit_on;
  if (idx.empty()) {
    idx.resize(files.size());
    std::iota(idx.begin(), idx.end(), 0);
  }
  for (std::size_t i : idx) fit_motions.push_back(stepped(files.at(i).motion, options.frame_step));
  std::vector<const Motion*> ptrs;
  for (const auto& m : fit_motions) ptrs.push_back(&m);
  auto body = std::make_shared<const BodyModel>(BodyModel::fit(files[0].motion.skeleton, joint_set, ptrs));
  return make_recordings(files, options, body, options.calibrate_training ? idx : std::vector<std::size_t>{});
}

std::vector<Recording> make_recordings(const std::vector<MotionFile>& files, const FoldOptions& options,
                                       std::shared_ptr<const BodyModel> body, const std::vector<std::size_t>& calibrate) {
  if (files.empty()) return {};
  std::vector<SensorSpec> specs = options.sensors;
  if (specs.empty()) {
    if (files[0].source.empty()) throw Error(files[0].path + ": unknown skeleton, give the sensor set explicitly");
    specs = skeleton_profile(files[0].source).sensors;
  }
  std::string lhip, rhip;
  if (!files[0].source.empty()) {
    lhip = skeleton_profile(files[0].source).left_hip;
    rhip = skeleton_profile(files[0].source).right_hip;
  }
  const SensorModel sensors(*body, specs, lhip, rhip);
  std::vector<char> calibrated(files.size(), 0);
  for (std::size_t i : calibrate) calibrated.at(i) = 1;
  std::vector<Recording> out(files.size());
  parallel_for(files.size(), [&](std::size_t i) {
    const MotionFile& f = files[i];
    const Motion m = stepped(f.motion, options.frame_step);
    Recording& r = out[i];
    r.name = f.name;
    r.source = f.source;
    r.subject = f.subject;
    r.activity = f.activity;
    r.take = f.take;
    r.fps = m.fps;
    r.poses = body->encode(m);
    r.joint_positions = body->joint_positions(m);
    const GlobalPose global = forward_kinematics(m);
    r.sensors = sensors.observe(global, m.fps, options.observation, options.noise, f.name);
    if (calibrated[i]) {
      r.sensors = sensors.remove_mounting_offsets(
          r.sensors, options.observation, sensors.estimate_mounting_offsets(global, r.sensors, options.observation));
    }
    r.body = body;
  });
  return out;
}

TestSequence concatenate(const std::vector<const Recording*>& parts, const std::vector<std::string>& activities,
                         const std::string& name) {
  TestSequence t;
  if (parts.empty()) throw Error("concatenate: test sequence '" + name + "' has no parts");
  Eigen::Index n = 0;
  for (const Recording* r : parts) n += r->poses.rows();
  const Recording& a = *parts[0];
  t.frames.name = name;
  t.frames.source = a.source;
  t.frames.subject = a.subject;
  t.frames.fps = a.fps;
  t.frames.body = a.body;
  t.frames.poses.resize(n, a.poses.cols());
  t.frames.joint_positions.resize(n, a.joint_positions.cols());
  t.frames.sensors.resize(n, a.sensors.cols());
  Eigen::Index row = 0;
  for (const Recording* r : parts) {
    if (r->poses.cols() != a.poses.cols() || r->sensors.cols() != a.sensors.cols() || r->fps != a.fps) {
      throw Error("concatenate: part '" + r->name + "' of '" + name + "' differs in pose/sensor width or frame rate");
    }
    const auto it = std::find(activities.begin(), activities.end(), r->activity);
    if (it == activities.end()) throw Error("concatenate: activity '" + r->activity + "' of '" + r->name + "' is not in the fold");
    const int id = static_cast<int>(it - activities.begin());
    const Eigen::Index k = r->poses.rows();
    t.starts.push_back(row);
    t.parts.push_back(r->name);
    t.frames.poses.middleRows(row, k) = r->poses;
    t.frames.joint_positions.middleRows(row, k) = r->joint_positions;
    t.frames.sensors.middleRows(row, k) = r->sensors;
    t.activity.insert(t.activity.end(), static_cast<std::size_t>(k), id);
    row += k;
  }
  return t;
}

std::vector<std::string> list_splits() {
  return {"bandai-10/take", "bandai-10/style", "bandai-10/inner", "bandai-10/inner-style", "bandai-d1/style",
          "cmu-walk/subject"};
}

std::vector<std::string> list_folds(const std::string& split_name) {
  std::vector<std::string> out;
  if (split_name == "bandai-10/take") {
    for (int k = 1; k <= 6; ++k) out.push_back("bandai-10/take-" + std::to_string(k));
  } else if (split_name == "bandai-10/style") {
    for (const auto& s : kBandai10Styles) out.push_back("bandai-10/style-" + s);
  } else if (split_name == "bandai-10/inner-style") {
    // Inner cross-validation of the style folds: inner-style-S.T leaves style S out entirely and
    // tests on style T, training on the other five.
    for (const auto& s : kBandai10Styles)
      for (const auto& t : kBandai10Styles)
        if (s != t) out.push_back("bandai-10/inner-style-" + s + "." + t);
  } else if (split_name == "bandai-10/inner") {
    // Inner cross-validation of the take folds: inner-K.J leaves take K out entirely (the outer
    // test take) and tests on take J, training on the other four.
    for (int k = 1; k <= 6; ++k)
      for (int j = 1; j <= 6; ++j)
        if (j != k) out.push_back("bandai-10/inner-" + std::to_string(k) + "." + std::to_string(j));
  } else if (split_name == "bandai-d1/style") {
    for (const auto& s : kBandaiD1Styles) out.push_back("bandai-d1/style-" + s);
  } else if (split_name == "cmu-walk/subject") {
    for (const auto& s : kCmuWalkSubjects) out.push_back("cmu-walk/subject-" + s);
  } else {
    std::string known;
    for (const auto& s : list_splits()) known += (known.empty() ? "" : ", ") + s;
    throw Error("unknown split '" + split_name + "'; known splits: " + known);
  }
  return out;
}

namespace {

std::vector<MotionFile> load_all(const std::vector<std::string>& paths, const LoadOptions& lo) {
  std::vector<MotionFile> out(paths.size());
  parallel_for(paths.size(), [&](std::size_t i) { out[i] = load_motion_file(paths[i], lo); });
  return out;
}

void require_file(const std::string& p, const std::string& fold) {
  if (!fs::exists(p)) throw Error("fold '" + fold + "' needs '" + p + "', which does not exist (see docs/data.md)");
}

}  // namespace

Fold load_fold(const std::string& fold_name, const FoldOptions& options) {
  const std::string root = options.root.empty() ? data_root() : options.root;
  LoadOptions lo;
  lo.fps = options.fps;
  Fold fold;
  fold.name = fold_name;
  const std::size_t slash = fold_name.find('/');
  // The split name ends at the first '-' after the '/' ("bandai-10/take-6"), except for the one
  // split whose kind has a dash itself ("bandai-10/inner-style-normal.elderly").
  const std::string two_word = "bandai-10/inner-style-";
  const std::size_t dash = fold_name.rfind(two_word, 0) == 0 ? two_word.size() - 1
                                                             : fold_name.find('-', slash == std::string::npos ? 0 : slash);
  if (slash == std::string::npos || dash == std::string::npos) {
    throw Error("fold name '" + fold_name + "' is not '<split>/<kind>-<value>', e.g. 'bandai-10/take-6'; list them with list_folds");
  }
  const std::string split_name = fold_name.substr(0, dash);
  const std::string value = fold_name.substr(dash + 1);
  const std::vector<std::string> valid = list_folds(split_name);  // throws for an unknown split
  if (std::find(valid.begin(), valid.end(), fold_name) == valid.end()) {
    std::string known;
    for (const auto& s : valid) known += (known.empty() ? "" : ", ") + s;
    throw Error("unknown fold '" + fold_name + "'; folds of split '" + split_name + "': " + known);
  }

  std::vector<std::string> paths;
  std::vector<bool> is_test;
  // Test groups: each a list of indices into `paths` played in seeded order.
  std::vector<std::pair<std::string, std::vector<std::size_t>>> groups;

  if (split_name.rfind("bandai-10/", 0) == 0) {
    fold.activities = kBandai10Activities;
    const std::string dir = root + "/bandai-namco/dataset-2/data/";
    const bool inner = split_name == "bandai-10/inner";
    const bool inner_style = split_name == "bandai-10/inner-style";
    const bool by_take = split_name == "bandai-10/take" || inner;
    // inner-K.J: take K is left out, take J is the test take; inner-style-S.T: style S is left
    // out, style T is the test style.
    const std::string left_out = inner || inner_style ? value.substr(0, value.find('.')) : std::string();
    const std::string test_take = inner ? value.substr(value.find('.') + 1) : value;
    const std::string test_style = inner_style ? value.substr(value.find('.') + 1) : value;
    std::map<std::string, std::vector<std::size_t>> test_by_group;
    for (const auto& style : kBandai10Styles) {
      for (const auto& act : kBandai10Activities) {
        for (int k = 1; k <= 6; ++k) {
          if (inner && std::to_string(k) == left_out) continue;
          if (inner_style && style == left_out) continue;
          const std::string p = dir + "dataset-2_" + act + "_" + style + "_" + take_str(k) + ".bvh";
          require_file(p, fold_name);
          const bool test = by_take ? std::to_string(k) == test_take : style == test_style;
          paths.push_back(p);
          is_test.push_back(test);
          if (test) {
            const std::string g =
                by_take ? "take-" + test_take + "/" + style : "style-" + test_style + "/take-" + std::to_string(k);
            test_by_group[g].push_back(paths.size() - 1);
          }
        }
      }
    }
    for (auto& [g, v] : test_by_group) groups.emplace_back(g, v);
  } else if (split_name == "bandai-d1/style") {
    fold.activities = kBandaiD1Activities;
    const std::string dir = root + "/bandai-namco/dataset-1/data/";
    if (!fs::is_directory(dir)) throw Error("fold '" + fold_name + "' needs the folder '" + dir + "'");
    std::vector<std::size_t> test;
    for (const auto& style : kBandaiD1Styles) {
      for (const auto& act : kBandaiD1Activities) {
        for (int k = 1; k <= 99; ++k) {
          const std::string p = dir + "dataset-1_" + act + "_" + style + "_" + take_str(k) + ".bvh";
          if (!fs::exists(p)) break;
          paths.push_back(p);
          is_test.push_back(style == value);
          if (style == value) test.push_back(paths.size() - 1);
        }
      }
    }
    if (test.empty()) throw Error("fold '" + fold_name + "': no dataset-1 files of style '" + value + "' in '" + dir + "'");
    groups.emplace_back("style-" + value, test);
  } else if (split_name == "cmu-walk/subject") {
    fold.activities = {"walk"};
    const std::string dir = root + "/cmu-mocap/cgspeed-daz";
    if (!fs::is_directory(dir)) throw Error("fold '" + fold_name + "' needs the folder '" + dir + "'");
    std::vector<std::string> found;
    for (const auto& e : fs::directory_iterator(dir))
      if (e.path().extension() == ".bvh") found.push_back(e.path().string());
    std::sort(found.begin(), found.end());
    std::vector<std::size_t> test;
    for (const auto& p : found) {
      const std::string subject = fs::path(p).stem().string().substr(0, 2);
      if (std::find(kCmuWalkSubjects.begin(), kCmuWalkSubjects.end(), subject) == kCmuWalkSubjects.end()) continue;
      paths.push_back(p);
      is_test.push_back(subject == value);
      if (subject == value) test.push_back(paths.size() - 1);
    }
    if (test.empty()) throw Error("fold '" + fold_name + "': no cgspeed-daz files of subject " + value + " in '" + dir + "'");
    groups.emplace_back("subject-" + value, test);
  }

  std::vector<MotionFile> files = load_all(paths, lo);
  if (split_name == "cmu-walk/subject")
    for (auto& f : files) f.activity = "walk";
  std::vector<std::size_t> train_idx;
  for (std::size_t i = 0; i < files.size(); ++i)
    if (!is_test[i]) train_idx.push_back(i);
  std::vector<Recording> all = make_recordings(files, options, train_idx);
  for (std::size_t i : train_idx) fold.train.push_back(all[i]);
  for (auto& [name, idx] : groups) {
    seeded_shuffle(idx, options.order_seed ^ fnv1a(fold_name + "|" + name));
    std::vector<const Recording*> parts;
    for (std::size_t i : idx) parts.push_back(&all[i]);
    fold.test.push_back(concatenate(parts, fold.activities, name));
  }
  return fold;
}

Fold fold_from_manifest(const std::string& path, const FoldOptions& options) {
  LoadOptions load;
  load.fps = options.fps;
  const std::vector<MotionFile> files = load_manifest(path, load);
  Fold fold;
  fold.name = path;
  std::set<std::string> names;
  for (const auto& f : files) names.insert(f.activity);
  fold.activities.assign(names.begin(), names.end());
  fold.train = make_recordings(files, options);
  return fold;
}

}  // namespace manitrack::data
