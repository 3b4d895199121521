// A CSV file read as text cells with a header, for the outputs the report and the BVH
// converter read back (the tracker's estimate CSV, the ground-truth files, which mix text
// and number columns). Numbers are parsed on demand, each error naming file:line:column.
#pragma once

#include <string>
#include <vector>

namespace manitrack::report {

struct CsvTable {
  std::string path;                         // as given (used in messages)
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::vector<int> lines;                   // file line of each row (1-based)

  int column(const std::string& name) const;  // -1 when absent
  // The column's index; throws naming the file, the column and what the file has instead.
  int require(const std::string& name, const std::string& why) const;
  // The cell as a finite number, or NaN when `allow_empty` and the cell is empty / "nan";
  // otherwise throws "<file>:<line>:<column>: expected a number ... found '...'".
  double number(std::size_t row, int col, bool allow_empty = false) const;
};

// LF or CRLF; blank lines and lines starting with '#' skipped; every row must have as many
// cells as the header (no quoting: the project's CSVs never quote). Throws on a missing or
// empty file.
CsvTable read_csv_table(const std::string& path);
CsvTable parse_csv_table(const std::string& text, const std::string& path);

}  // namespace manitrack::report
