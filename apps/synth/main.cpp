// manitrack-synth: virtual sensor streams + ground truth from motion capture, in the
// formats of docs/formats.md, so that manitrack-track can be run on them and scored.
//
//   manitrack-synth --bvh FILE.bvh --out DIR [--noise --seed N]
//   manitrack-synth --dir FOLDER   --out DIR        (one sequence per .bvh file)
//   manitrack-synth --manifest M.csv --out DIR      (one sequence per manifest row)
//   manitrack-synth --fold bandai-10/take-6 --out DIR   (the fold's test sequences)
//   manitrack-synth --split bandai-10/take --out DIR    (every fold: DIR/<fold>/<sequence>/)
//
// The logic is engine/data synthesis.hpp: one sequence is written into DIR itself, several go
// to DIR/<sequence>/ with an index DIR/sequences.csv, all through one temporary folder renamed
// at the end (removed on failure and on SIGINT/SIGTERM).
#include <unistd.h>

#include <cstdio>
#include <iostream>

#include "manitrack/app/command_line.hpp"
#include "manitrack/data/synthesis.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack::data;

int main(int argc, char** argv) {
  po::options_description opts("manitrack-synth: virtual sensors and ground truth from motion capture\n\nOptions");
  SynthSource source;
  SynthOutput output;
  std::string out, observation = "pitch-roll";
  FoldOptions fo;
  // clang-format off
  opts.add_options()
    ("help,h", "this help")
    ("bvh", po::value(&source.bvh), "one BVH file")
    ("dir", po::value(&source.dir), "a folder: every .bvh in it (not recursive), one sequence each")
    ("manifest", po::value(&source.manifest), "a manifest CSV (file,subject,activity,take[,first,last])")
    ("fold", po::value(&source.fold), "a named fold, e.g. bandai-10/take-6 (its test sequences; "
                                      "list with --list-folds bandai-10/take)")
    ("split", po::value(&source.split), "a named split, e.g. bandai-10/take: the test sequences of every fold")
    ("list-folds", po::value<std::string>(), "print the folds of a split and exit")
    ("out", po::value(&out), "output folder (must not exist or be empty, unless --force)")
    ("force", po::bool_switch(&output.force), "replace a non-empty output folder")
    ("noise", po::bool_switch(&fo.noise.enabled), "noisy sensors: 2 deg per angle per frame + 5 deg mounting offset per recording")
    ("seed", po::value(&fo.noise.seed)->default_value(1), "noise seed (same seed, same output)")
    ("drift", po::value(&fo.noise.drift_sd_deg_per_sqrt_s)->default_value(0.0), "mounting drift, deg per sqrt(s) (0 = off; needs --noise)")
    ("observation", po::value(&observation)->default_value("pitch-roll"), "pitch-roll (2 per sensor) or gravity (3)")
    ("truth-bvh", po::bool_switch(&output.truth_bvh), "also write truth.bvh: the true motion on the skeleton, as manitrack-track --bvh writes the estimate")
    ("quaternions", po::bool_switch(&output.quaternions), "also write sensors_quat.csv: sensor orientations (Z-up world quaternions)")
    ("fps", po::value(&fo.fps)->default_value(30.0), "frame rate of the output (input is resampled)")
    ("frame-step", po::value(&fo.frame_step)->default_value(1), "keep every k-th frame");
  // clang-format on
  manitrack::app::AppFrame frame;
  frame.help_without_arguments = true;
  return manitrack::app::run_app("manitrack-synth", opts, argc, argv, [&](const po::variables_map& vm) {
    if (vm.count("list-folds")) {
      for (const auto& f : list_folds(vm["list-folds"].as<std::string>())) std::cout << f << "\n";
      return 0;
    }
    const int inputs = !source.bvh.empty() + !source.dir.empty() + !source.manifest.empty() + !source.fold.empty() +
                       !source.split.empty();
    if (inputs != 1) throw manitrack::Error("give exactly one of --bvh, --dir, --manifest, --fold, --split");
    if (out.empty()) throw manitrack::Error("--out DIR is required");
    check_synth_output(out, output.force);  // before any data are read
    fo.observation = parse_observation(observation);
    const bool tty = isatty(2);
    const std::vector<SynthSequence> seqs = synth_sequences(source, fo, tty);
    const std::string written = write_synth_output(out, seqs, source, fo, output, tty);
    std::fprintf(stderr, "wrote %zu sequence%s to %s\n", seqs.size(), seqs.size() == 1 ? "" : "s", written.c_str());
    return 0;
  }, frame);
}
