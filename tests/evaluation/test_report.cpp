// The writers must produce files other tools can read: JSON parsed by Python's json module,
// CSV by its csv module (checked through /usr/bin/python3, which the oracles use too), and
// Markdown tables whose rows all have the header's number of cells.
#include <catch2/catch.hpp>

#include <cstdlib>
#include <fstream>
#include <sstream>

#include <unistd.h>

#include <filesystem>

#include "manitrack/evaluation/report.hpp"

using namespace manitrack::evaluation;
namespace fs = std::filesystem;

namespace {

Report sample_report() {
  const std::vector<std::string> activities = {"wave-left-hand", "walk", "walk-turn-right"};
  const ClassGroups groups = ClassGroups::from(activities, default_merged_groups());
  Report report;
  report.split = "toy/take";
  report.sensors = "noisy";
  report.command = "manitrack-evaluate --split \"toy, quoted\" --out x";
  for (const std::string label : {"nearest_neighbour", "paper|literal"}) {
    MethodScores m;
    m.label = label;
    m.method = label;
    for (int fold = 0; fold < 2; ++fold) {
      FrameScores f;
      f.true_activity = {0, 1, 2, 2};
      f.estimated_activity = {0, 2, 1, -1};
      f.e_ang = Eigen::Vector4d(1, 2, 3, 4 + fold);
      f.e_dist = 10 * f.e_ang;
      f.idle = {0, 0, 0, 1};
      f.seconds = 0.01;
      FoldScores fs{"toy/take-" + std::to_string(fold + 1), Scoreboard(activities, groups), 1.5};
      fs.scores.add(f);
      m.folds.push_back(fs);
    }
    report.methods.push_back(m);
  }
  return report;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int python(const std::string& script, const fs::path& dir) {
  const fs::path file = dir / "check.py";
  std::ofstream(file.string()) << script;
  const std::string command = "/usr/bin/python3 " + file.string() + " " + dir.string();
  return std::system(command.c_str());
}

}  // namespace

TEST_CASE("report files are written, parseable and agree with the scoreboard") {
  const fs::path dir = fs::temp_directory_path() / ("manitrack-eval-" + std::to_string(::getpid()));
  const Report report = sample_report();
  write_report_files(report, dir.string());
  for (const char* name : {"table.md", "activities.csv", "confusion.csv", "report.json"})
    REQUIRE(fs::exists(dir / name));
  // No temporary files are left behind.
  int entries = 0;
  for (auto it = fs::directory_iterator(dir); it != fs::directory_iterator(); ++it) ++entries;
  CHECK(entries == 4);

  // JSON: totals over both folds. Frames 8; e_ang (1+2+3+4 + 1+2+3+5)/8 = 21/8; classification
  // non-idle: frames 0 right, 1 and 2 wrong -> 1/3; merged: 1 and 2 are walks -> 1.
  const std::string check = R"PY(
import csv, json, sys, os
d = sys.argv[1]
r = json.load(open(os.path.join(d, "report.json")))
assert r["split"] == "toy/take" and r["command"].endswith("--out x")
m = r["methods"][0]
s = m["summary"]
assert s["frames"] == 8, s
assert abs(s["e_ang_deg"] - 21/8) < 1e-12, s
assert abs(s["class_nonidle"] - 1/3) < 1e-12, s
assert abs(s["merged_nonidle"] - 1) < 1e-12, s
assert m["confusion_nonidle"][1] == [0, 0, 2, 0], m["confusion_nonidle"]
assert m["merged_confusion_nonidle"] == [[2, 0, 0], [0, 4, 0]], m["merged_confusion_nonidle"]
assert m["merged_classes"] == ["wave-left-hand", "walk+walk-turn-right"]
assert len(m["folds"]) == 2 and m["folds"][1]["per_activity"][2]["e_ang_deg"] == 4
assert r["methods"][1]["label"] == "paper|literal"
rows = list(csv.DictReader(open(os.path.join(d, "activities.csv"))))
# 2 methods x (2 folds + total) x (3 activities + "all")
assert len(rows) == 24, len(rows)
total = [x for x in rows if x["label"] == "nearest_neighbour" and x["fold"] == "all" and x["activity"] == "all"]
assert len(total) == 1 and abs(float(total[0]["e_dist_mm"]) - 210/8) < 1e-9, total
conf = list(csv.DictReader(open(os.path.join(d, "confusion.csv"))))
assert len(conf) == 2 * 3 * 4, len(conf)
none = [x for x in conf if x["true_activity"] == "walk-turn-right" and x["estimated_activity"] == "none"]
assert none[0]["frames_all"] == "2" and none[0]["frames_nonidle"] == "0", none
print("ok")
)PY";
  CHECK(python(check, dir) == 0);

  // Markdown: every table row has as many cells as its header.
  std::istringstream md(slurp(dir / "table.md"));
  std::string line;
  int header_cells = -1, tables = 0;
  bool escaped_label = false;
  while (std::getline(md, line)) {
    if (line.empty() || line[0] != '|') {
      header_cells = -1;
      continue;
    }
    int cells = 0;
    for (std::size_t i = 0; i < line.size(); ++i)
      if (line[i] == '|' && (i == 0 || line[i - 1] != '\\')) ++cells;
    if (header_cells < 0) {
      header_cells = cells;
      ++tables;
    }
    CHECK(cells == header_cells);
    escaped_label |= line.find("paper\\|literal") != std::string::npos;
  }
  CHECK(tables == 5);  // summary, Table 1, per fold, two confusion matrices
  CHECK(escaped_label);
  fs::remove_all(dir);
}

TEST_CASE("brief summary names every method") {
  std::ostringstream out;
  write_brief(sample_report(), out);
  CHECK(out.str().find("nearest_neighbour") != std::string::npos);
  CHECK(out.str().find("paper|literal") != std::string::npos);
}
