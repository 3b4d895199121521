// manitrack-report: one self-contained HTML file to look at a tracked sequence (docs/report.md).
// Logic: engine/report (html_report.hpp); this file parses options, reads, writes.
#include <chrono>
#include <cstdio>
#include <iostream>
#include <string>

#include "manitrack/app/command_line.hpp"
#include "manitrack/app/startup.hpp"
#include "manitrack/engine/io.hpp"
#include "manitrack/report/html_report.hpp"
#include "manitrack/report/motion_export.hpp"
#include "manitrack/sdk/error.hpp"

namespace po = boost::program_options;
using namespace manitrack;

int main(int argc, char** argv) {
  std::string model_path, estimate_path, truth_dir, evaluation, out_path, title, mass_path;
  double fps = 0;
  bool prior_contours = false;
  po::options_description options(
      "Usage: manitrack-report --model MODEL --estimate ESTIMATE.csv [--truth DIR] [--mass MASS.csv] [--evaluation DIR]\n"
      "                        --out REPORT.html [--prior-contours] [--title TEXT] [--fps F]\n\n"
      "Writes one HTML file (no network needed to view it) with 3-D playback of the estimate (and the\n"
      "truth), the activity timeline, per-frame errors, the model's latent manifolds and, with\n"
      "--evaluation, Table 1 and the confusion matrix (docs/report.md).\n\nOptions");
  options.add_options()
      ("help,h", "print this help")
      ("model,m", po::value(&model_path), "model file the estimate was made with")
      ("estimate,e", po::value(&estimate_path), "estimate CSV of manitrack-track")
      ("truth,t", po::value(&truth_dir), "ground-truth folder of the sequence (activity.csv, rotations.csv, positions.csv)")
      ("mass", po::value(&mass_path), "particle mass per activity of the same run (manitrack-track --mass)")
      ("evaluation", po::value(&evaluation), "output folder of manitrack-evaluate (its report.json), or the file")
      ("out,o", po::value(&out_path), "HTML file to write (through a temporary file, renamed when complete)")
      ("prior-contours", po::bool_switch(&prior_contours),
       "draw each manifold's prior p(x) as contours (loads the model's plugins: a few seconds more)")
      ("title", po::value(&title), "heading of the page (default: the estimate's path)")
      ("fps", po::value(&fps), "playback rate at speed 1 (default: the model's training rate, [data] fps)");
  return app::run_app("manitrack-report", options, argc, argv, [&](const po::variables_map& vm) {
    if (model_path.empty() || estimate_path.empty() || out_path.empty())
      throw po::error("--model, --estimate and --out are required");
    if (vm.count("fps") && !(fps > 0)) throw po::error("--fps must be positive");
    const auto t0 = std::chrono::steady_clock::now();
    app::ModelSession session;  // the estimator with its plugins only for the priors' densities
    if (prior_contours) {
      session = app::open_model(model_path, {}, {}, &std::cerr, /*keep_state=*/true);
    } else {
      session.model = engine::read_model_file(model_path);
    }
    const engine::ModelFile& model = session.model;
    const double read_secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    report::ReportOptions ro;
    ro.fps = vm.count("fps") ? fps : report::model_frame_rate(model, model_path);
    ro.title = title.empty() ? estimate_path : title;
    ro.sources = "model " + model_path + " · estimate " + estimate_path +
                 (truth_dir.empty() ? std::string(" · no ground truth") : " · truth " + truth_dir);
    if (!evaluation.empty()) {
      std::string path = evaluation;
      if (path.size() < 5 || path.compare(path.size() - 5, 5, ".json") != 0) path += "/report.json";
      ro.evaluation_json = io::read_file(path, "evaluation report.json (give manitrack-evaluate's --out folder)");
      const auto first = ro.evaluation_json.find_first_not_of(" \t\r\n");
      if (first == std::string::npos || ro.evaluation_json[first] != '{')
        throw Error(path + ": expected the JSON object manitrack-evaluate writes, found something else");
      ro.sources += " · evaluation " + path;
    }
    report::SequenceView view =
        report::load_sequence_view(model, model_path, report::read_csv_table(estimate_path), truth_dir);
    if (!mass_path.empty()) report::add_particle_mass(view, report::read_csv_table(mass_path));
    if (prior_contours) {
      if (model.method != "compound")
        throw Error(model_path + ": --prior-contours needs a compound model, this one is '" + model.method + "'");
      report::add_prior_density(view, *session.estimator);
    }
    const std::string html = report::build_report_html(view, ro);
    io::write_file_atomically(out_path, html);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "wrote %s (%.1f MB, %zu frames) in %.2f s (%.2f s of it reading the model)\n", out_path.c_str(),
                 html.size() / 1e6, view.frame.size(), secs, read_secs);
    return 0;
  });
}
