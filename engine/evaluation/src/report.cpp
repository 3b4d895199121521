#include "manitrack/evaluation/report.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include <filesystem>

#include "manitrack/engine/io.hpp"
#include "manitrack/sdk/error.hpp"

namespace manitrack::evaluation {
namespace {

// Fixed-point number for tables; NaN (no frames) prints as an en dash.
std::string fixed(double v, int digits) {
  if (!std::isfinite(v)) return "–";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", digits, v);
  return buffer;
}
std::string percent(double fraction) {
  return std::isfinite(fraction) ? fixed(100.0 * fraction, 1) + "%" : "–";
}
// CSV/JSON numbers: full precision so files can be re-aggregated exactly.
std::string number(double v) {
  if (!std::isfinite(v)) return "";
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.17g", v);
  return buffer;
}
std::string json_number(double v) { return std::isfinite(v) ? number(v) : "null"; }

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': out += "\\\""; break;
      case '\\': out += "\\\\"; break;
      case '\n': out += "\\n"; break;
      case '\r': out += "\\r"; break;
      case '\t': out += "\\t"; break;
      default:
        if (c < 0x20) {
          char buffer[8];
          std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
          out += buffer;
        } else {
          out += static_cast<char>(c);
        }
    }
  }
  return out + "\"";
}

// RFC 4180: quote a field holding a comma, quote or line break.
std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) out += c == '"' ? std::string("\"\"") : std::string(1, c);
  return out + "\"";
}

// Markdown table cells must not contain '|'.
std::string cell(const std::string& s) {
  std::string out;
  for (char c : s) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out;
}

void csv_row(std::ostream& out, const std::string& label, const std::string& method,
             const std::string& fold, const std::string& activity, long long frames,
             long long nonidle, double e_ang, double e_dist, double class_all, double class_nonidle,
             double merged_all, double merged_nonidle) {
  out << csv_field(label) << ',' << csv_field(method) << ',' << csv_field(fold) << ','
      << csv_field(activity) << ',' << frames << ',' << nonidle << ',' << number(e_ang) << ','
      << number(e_dist) << ',' << number(class_all) << ',' << number(class_nonidle) << ','
      << number(merged_all) << ',' << number(merged_nonidle) << '\n';
}

void csv_board(std::ostream& out, const MethodScores& m, const std::string& fold,
               const Scoreboard& board) {
  for (const ActivityScore& a : board.per_activity())
    csv_row(out, m.label, m.method, fold, a.activity, a.frames, a.nonidle_frames, a.e_ang, a.e_dist,
            a.class_all, a.class_nonidle, a.merged_all, a.merged_nonidle);
  const Summary s = board.summary();
  csv_row(out, m.label, m.method, fold, "all", s.frames, s.nonidle_frames, s.e_ang, s.e_dist,
          s.class_all, s.class_nonidle, s.merged_all, s.merged_nonidle);
}

void json_summary(std::ostream& out, const Summary& s) {
  out << "{\"frames\":" << s.frames << ",\"nonidle_frames\":" << s.nonidle_frames
      << ",\"e_ang_deg\":" << json_number(s.e_ang) << ",\"e_dist_mm\":" << json_number(s.e_dist)
      << ",\"e_ang_deg_activity_mean\":" << json_number(s.e_ang_activity_mean)
      << ",\"e_dist_mm_activity_mean\":" << json_number(s.e_dist_activity_mean)
      << ",\"class_all\":" << json_number(s.class_all)
      << ",\"class_nonidle\":" << json_number(s.class_nonidle)
      << ",\"merged_all\":" << json_number(s.merged_all)
      << ",\"merged_nonidle\":" << json_number(s.merged_nonidle)
      << ",\"reinitialised\":" << s.reinitialised << ",\"seconds\":" << json_number(s.seconds)
      << ",\"frames_per_second\":" << json_number(s.frames_per_second) << "}";
}

void json_activities(std::ostream& out, const Scoreboard& board) {
  out << "[";
  bool first = true;
  for (const ActivityScore& a : board.per_activity()) {
    out << (first ? "" : ",") << "{\"activity\":" << json_string(a.activity)
        << ",\"frames\":" << a.frames << ",\"nonidle_frames\":" << a.nonidle_frames
        << ",\"e_ang_deg\":" << json_number(a.e_ang) << ",\"e_dist_mm\":" << json_number(a.e_dist)
        << ",\"class_all\":" << json_number(a.class_all)
        << ",\"class_nonidle\":" << json_number(a.class_nonidle)
        << ",\"merged_all\":" << json_number(a.merged_all)
        << ",\"merged_nonidle\":" << json_number(a.merged_nonidle) << "}";
    first = false;
  }
  out << "]";
}

void json_matrix(std::ostream& out, const CountMatrix& m) {
  out << "[";
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    out << (i ? "," : "") << "[";
    for (Eigen::Index j = 0; j < m.cols(); ++j) out << (j ? "," : "") << m(i, j);
    out << "]";
  }
  out << "]";
}

void json_names(std::ostream& out, const std::vector<std::string>& names) {
  out << "[";
  for (std::size_t i = 0; i < names.size(); ++i) out << (i ? "," : "") << json_string(names[i]);
  out << "]";
}

const std::vector<std::string>& report_activities(const Report& report) {
  static const std::vector<std::string> none;
  for (const MethodScores& m : report.methods)
    for (const FoldScores& f : m.folds) return f.scores.activities();
  return none;
}

// Confusion matrix as a Markdown table in percent of each row; columns are numbered with
// the legend in the first column so ten long activity names still fit a page.
void markdown_confusion(std::ostream& out, const CountMatrix& counts,
                        const std::vector<std::string>& names) {
  const Eigen::Index m = static_cast<Eigen::Index>(names.size());
  out << "| true \\ estimated |";
  for (Eigen::Index j = 0; j < m; ++j) out << " " << j + 1 << " |";
  out << " none |\n|---|";
  for (Eigen::Index j = 0; j <= m; ++j) out << "---:|";
  out << "\n";
  for (Eigen::Index i = 0; i < m; ++i) {
    const long long row_total = counts.row(i).sum();
    out << "| " << i + 1 << " " << cell(names[i]) << " |";
    for (Eigen::Index j = 0; j <= m; ++j) {
      const double share = row_total > 0 ? 100.0 * counts(i, j) / row_total : NAN;
      out << " " << (counts(i, j) == 0 ? std::string("·") : fixed(share, 1)) << " |";
    }
    out << "\n";
  }
}

}  // namespace

Scoreboard MethodScores::total() const {
  if (folds.empty())
    throw Error("evaluation: method '" + label + "' has no scored folds to add up.");
  Scoreboard sum(folds.front().scores.activities(), folds.front().scores.groups());
  for (const FoldScores& f : folds) sum.add(f.scores);
  return sum;
}

void write_markdown(const Report& report, std::ostream& out) {
  const std::vector<std::string>& activities = report_activities(report);
  out << "# Evaluation: " << report.split << ", " << report.sensors << " sensors\n\n";
  if (!report.command.empty()) out << "Command: `" << report.command << "`\n\n";
  out << "e_ang: degrees per joint, e_dist: mm per joint, both averaged over all frames (idle "
         "included); \"act. mean\" is the unweighted mean of the activity rows (how the paper "
         "forms its overall figure). Classification on non-idle frames (idle = leading/trailing "
         "frames within "
      << fixed(report.idle.threshold_deg, 1)
      << "° per joint of their recording's first/last frame, when that frame is within "
      << fixed(report.idle.standing_gate_deg, 1)
      << "° of the standing pose y0); \"merged\" counts walk / walk-turn-left / walk-turn-right as one "
         "class.\n\n";

  out << "## Summary\n\n| method | frames | e_ang ° | e_dist mm | e_ang ° act. mean | e_dist mm "
         "act. mean | class. all | class. non-idle | merged non-idle | re-init | frames/s |\n"
         "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const MethodScores& m : report.methods) {
    const Summary s = m.total().summary();
    out << "| " << cell(m.label) << " | " << s.frames << " | " << fixed(s.e_ang, 2) << " | "
        << fixed(s.e_dist, 1) << " | " << fixed(s.e_ang_activity_mean, 2) << " | "
        << fixed(s.e_dist_activity_mean, 1) << " | " << percent(s.class_all) << " | "
        << percent(s.class_nonidle) << " | " << percent(s.merged_nonidle) << " | "
        << s.reinitialised << " | " << fixed(s.frames_per_second, 0) << " |\n";
  }

  out << "\n## Table 1 per activity (e_ang ° / e_dist mm / classification non-idle)\n\n| activity | frames |";
  for (const MethodScores& m : report.methods) out << " " << cell(m.label) << " |";
  out << "\n|---|---:|";
  for (std::size_t i = 0; i < report.methods.size(); ++i) out << "---:|";
  out << "\n";
  std::vector<std::vector<ActivityScore>> rows;
  for (const MethodScores& m : report.methods) rows.push_back(m.total().per_activity());
  for (std::size_t a = 0; a < activities.size(); ++a) {
    out << "| " << cell(activities[a]) << " | " << (rows.empty() ? 0 : rows[0][a].frames) << " |";
    for (const auto& method_rows : rows) {
      const ActivityScore& r = method_rows[a];
      out << " " << fixed(r.e_ang, 2) << " / " << fixed(r.e_dist, 1) << " / "
          << percent(r.class_nonidle) << " |";
    }
    out << "\n";
  }

  bool several_folds = false;
  for (const MethodScores& m : report.methods) several_folds |= m.folds.size() > 1;
  if (several_folds) {
    out << "\n## Per fold\n\n| method | fold | frames | e_ang ° | e_dist mm | class. non-idle | "
           "merged non-idle | train s |\n|---|---|---:|---:|---:|---:|---:|---:|\n";
    for (const MethodScores& m : report.methods)
      for (const FoldScores& f : m.folds) {
        const Summary s = f.scores.summary();
        out << "| " << cell(m.label) << " | " << cell(f.fold) << " | " << s.frames << " | "
            << fixed(s.e_ang, 2) << " | " << fixed(s.e_dist, 1) << " | "
            << percent(s.class_nonidle) << " | " << percent(s.merged_nonidle) << " | "
            << fixed(f.train_seconds, 1) << " |\n";
      }
  }

  out << "\n## Confusion matrices (non-idle frames, percent of each true activity's row)\n";
  for (const MethodScores& m : report.methods) {
    out << "\n### " << m.label << "\n\n";
    markdown_confusion(out, m.total().confusion_nonidle(), activities);
  }
}

void write_activities_csv(const Report& report, std::ostream& out) {
  out << "label,method,fold,activity,frames,nonidle_frames,e_ang_deg,e_dist_mm,class_all,"
         "class_nonidle,merged_all,merged_nonidle\n";
  for (const MethodScores& m : report.methods) {
    for (const FoldScores& f : m.folds) csv_board(out, m, f.fold, f.scores);
    csv_board(out, m, "all", m.total());
  }
}

void write_confusion_csv(const Report& report, std::ostream& out) {
  out << "label,method,true_activity,estimated_activity,frames_all,frames_nonidle\n";
  for (const MethodScores& m : report.methods) {
    const Scoreboard total = m.total();
    const std::vector<std::string>& names = total.activities();
    const Eigen::Index n = static_cast<Eigen::Index>(names.size());
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j <= n; ++j)
        out << csv_field(m.label) << ',' << csv_field(m.method) << ',' << csv_field(names[i]) << ','
            << (j == n ? std::string("none") : csv_field(names[j])) << ','
            << total.confusion_all()(i, j) << ',' << total.confusion_nonidle()(i, j) << '\n';
  }
}

void write_json(const Report& report, std::ostream& out) {
  const std::vector<std::string>& activities = report_activities(report);
  out << "{\"split\":" << json_string(report.split) << ",\"sensors\":" << json_string(report.sensors)
      << ",\"command\":" << json_string(report.command)
      << ",\"idle_threshold_deg\":" << json_number(report.idle.threshold_deg)
      << ",\"idle_standing_gate_deg\":" << json_number(report.idle.standing_gate_deg) << ",\"activities\":";
  json_names(out, activities);
  out << ",\"methods\":[";
  for (std::size_t k = 0; k < report.methods.size(); ++k) {
    const MethodScores& m = report.methods[k];
    const Scoreboard total = m.total();
    out << (k ? "," : "") << "{\"label\":" << json_string(m.label)
        << ",\"method\":" << json_string(m.method) << ",\"config\":" << json_string(m.config)
        << ",\"summary\":";
    json_summary(out, total.summary());
    out << ",\"per_activity\":";
    json_activities(out, total);
    out << ",\"merged_classes\":";
    json_names(out, total.groups().class_names);
    out << ",\"confusion_all\":";
    json_matrix(out, total.confusion_all());
    out << ",\"confusion_nonidle\":";
    json_matrix(out, total.confusion_nonidle());
    out << ",\"merged_confusion_nonidle\":";
    json_matrix(out, total.merged_confusion_nonidle());
    out << ",\"folds\":[";
    for (std::size_t f = 0; f < m.folds.size(); ++f) {
      out << (f ? "," : "") << "{\"fold\":" << json_string(m.folds[f].fold)
          << ",\"train_seconds\":" << json_number(m.folds[f].train_seconds) << ",\"summary\":";
      json_summary(out, m.folds[f].scores.summary());
      out << ",\"per_activity\":";
      json_activities(out, m.folds[f].scores);
      out << "}";
    }
    out << "]}";
  }
  out << "]}\n";
}

void write_brief(const Report& report, std::ostream& out) {
  out << report.split << ", " << report.sensors << " sensors\n";
  char line[256];
  std::snprintf(line, sizeof line, "%-22s %8s %8s %9s %10s %10s %8s\n", "method", "frames", "e_ang°",
                "e_dist mm", "class.n-i", "merged n-i", "frames/s");
  out << line;
  for (const MethodScores& m : report.methods) {
    const Summary s = m.total().summary();
    std::snprintf(line, sizeof line, "%-22s %8lld %8.2f %9.1f %9.1f%% %9.1f%% %8.0f\n",
                  m.label.c_str(), s.frames, s.e_ang, s.e_dist, 100 * s.class_nonidle,
                  100 * s.merged_nonidle, s.frames_per_second);
    out << line;
  }
}

void write_report_files(const Report& report, const std::string& directory) {
  namespace fs = std::filesystem;
  std::error_code ec;
  fs::create_directories(directory, ec);
  if (ec)
    throw Error("evaluation: cannot create the output directory '" + directory + "': " + ec.message() + ".");
  // Each file through a temporary that is renamed when complete (checked writes; removed on
  // failure and on SIGINT/SIGTERM), so a failed run never leaves a half-written table.
  const auto write_one = [&](const std::string& name, void (*writer)(const Report&, std::ostream&)) {
    std::ostringstream text;
    writer(report, text);
    io::write_file_atomically((fs::path(directory) / name).string(), text.str());
  };
  write_one("table.md", &write_markdown);
  write_one("activities.csv", &write_activities_csv);
  write_one("confusion.csv", &write_confusion_csv);
  write_one("report.json", &write_json);
}

}  // namespace manitrack::evaluation
