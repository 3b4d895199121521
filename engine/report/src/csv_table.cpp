#include "manitrack/report/csv_table.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>

#include "manitrack/sdk/error.hpp"

namespace manitrack::report {
namespace {

std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> out;
  std::string::size_type b = 0;
  for (;;) {
    const auto e = line.find(',', b);
    out.push_back(line.substr(b, e == std::string::npos ? std::string::npos : e - b));
    if (e == std::string::npos) break;
    b = e + 1;
  }
  return out;
}

}  // namespace

int CsvTable::column(const std::string& name) const {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return static_cast<int>(i);
  return -1;
}

int CsvTable::require(const std::string& name, const std::string& why) const {
  const int c = column(name);
  if (c >= 0) return c;
  std::string have;
  for (std::size_t i = 0; i < header.size() && i < 8; ++i) have += (i ? "," : "") + header[i];
  if (header.size() > 8) have += ",... (" + std::to_string(header.size()) + " columns)";
  throw Error(path + ":1: expected a column '" + name + "' (" + why + "), the header has " + have);
}

double CsvTable::number(std::size_t row, int col, bool allow_empty) const {
  const std::string& cell = rows[row][static_cast<std::size_t>(col)];
  if (allow_empty && (cell.empty() || strcasecmp(cell.c_str(), "nan") == 0)) return std::nan("");
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(cell.c_str(), &end);
  if (cell.empty() || end != cell.c_str() + cell.size() || !std::isfinite(v)) {
    throw Error(path + ":" + std::to_string(lines[row]) + ":" + std::to_string(col + 1) + ": expected a number in column '" +
                header[static_cast<std::size_t>(col)] + "', found '" + cell + "'");
  }
  return v;
}

CsvTable parse_csv_table(const std::string& text, const std::string& path) {
  CsvTable t;
  t.path = path;
  std::istringstream in(text);
  std::string line;
  int no = 0;
  while (std::getline(in, line)) {
    ++no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const auto first = line.find_first_not_of(" \t");
    if (first == std::string::npos || line[first] == '#') continue;
    std::vector<std::string> cells = split_cells(line);
    if (t.header.empty()) {
      t.header = std::move(cells);
      continue;
    }
    if (cells.size() != t.header.size()) {
      throw Error(path + ":" + std::to_string(no) + ": expected " + std::to_string(t.header.size()) +
                  " cells as in the header, found " + std::to_string(cells.size()));
    }
    t.rows.push_back(std::move(cells));
    t.lines.push_back(no);
  }
  if (t.header.empty()) throw Error(path + ":1: empty file; expected a CSV header line");
  return t;
}

CsvTable read_csv_table(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream buf;
  buf << in.rdbuf();
  return parse_csv_table(buf.str(), path);
}

}  // namespace manitrack::report
