// Reading back the engine's own CSV files (map.csv, linear_map.csv,
// spectra.csv) for rendering: comma-separated, a header row, no quoting
// (the engine never writes commas inside a field).
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <sstream>
#include <string>
#include <vector>

namespace imr::engine {

struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  int column(const std::string& name) const {
    const auto it = std::find(columns.begin(), columns.end(), name);
    return it == columns.end() ? -1 : int(it - columns.begin());
  }
};

inline std::vector<std::string> split_csv_line(const std::string& line) {
  std::vector<std::string> v;
  std::string cell;
  std::istringstream s(line);
  while (std::getline(s, cell, ',')) v.push_back(cell);
  if (!line.empty() && line.back() == ',') v.push_back("");
  return v;
}

// A file the engine wrote that is not as it writes it (edited, cut short):
// the message names the file and the line.
struct CsvError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Every row has the header's number of fields, or CsvError: a reader
// indexes the fields by the header's columns.
inline CsvTable read_csv_table(const std::filesystem::path& p) {
  std::ifstream in(p);
  CsvTable t;
  std::string line;
  if (std::getline(in, line)) t.columns = split_csv_line(line);
  for (long n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    t.rows.push_back(split_csv_line(line));
    if (t.rows.back().size() != t.columns.size())
      throw CsvError(p.string() + ":" + std::to_string(n) + ": " + std::to_string(t.rows.back().size()) +
                     " fields, the header has " + std::to_string(t.columns.size()));
  }
  return t;
}

// A field as a number; empty, "nan" or unparsable fields are NaN.
inline double to_number(const std::string& s) {
  if (s.empty() || s == "nan") return std::numeric_limits<double>::quiet_NaN();
  try {
    return std::stod(s);
  } catch (...) {
    return std::numeric_limits<double>::quiet_NaN();
  }
}
inline double cell_number(const std::vector<std::string>& row, int c) {
  return c < 0 || std::size_t(c) >= row.size() ? std::numeric_limits<double>::quiet_NaN() : to_number(row[std::size_t(c)]);
}

}  // namespace imr::engine
