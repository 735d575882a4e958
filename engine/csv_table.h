// Reading back the engine's own CSV files (map.csv, linear_map.csv,
// spectra.csv) for rendering: comma-separated, a header row, no quoting
// (the engine never writes commas inside a field).
#pragma once

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <stdexcept>
#include <sstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace imr::engine {

struct CsvTable {
  std::vector<std::string> columns;
  std::vector<std::vector<std::string>> rows;
  std::vector<long> line;  // per row, its line in the file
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
// indexes the fields by the header's columns. `name` is the file's, for
// the messages.
inline CsvTable parse_csv_table(std::istream& in, const std::string& name) {
  CsvTable t;
  std::string line;
  if (std::getline(in, line)) t.columns = split_csv_line(line);
  for (long n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    t.rows.push_back(split_csv_line(line));
    t.line.push_back(n);
    if (t.rows.back().size() != t.columns.size())
      throw CsvError(name + ":" + std::to_string(n) + ": " + std::to_string(t.rows.back().size()) +
                     " fields, the header has " + std::to_string(t.columns.size()));
  }
  return t;
}

inline CsvTable read_csv_table(const std::filesystem::path& p) {
  std::ifstream in(p);
  return parse_csv_table(in, p.string());
}

// A field as a number; empty, "nan" or unparsable fields (a partial number
// too) are NaN. std::from_chars reads back exactly what the engine's
// std::to_chars wrote, whatever the C locale (strtod follows it, and a
// program embedding the engine, Python's, may set a decimal comma).
inline double to_number(const std::string& s) {
  double x = std::numeric_limits<double>::quiet_NaN();
  const auto r = std::from_chars(s.data(), s.data() + s.size(), x);
  if (r.ec != std::errc() || r.ptr != s.data() + s.size()) return std::numeric_limits<double>::quiet_NaN();
  return x;
}
inline double cell_number(const std::vector<std::string>& row, int c) {
  return c < 0 || std::size_t(c) >= row.size() ? std::numeric_limits<double>::quiet_NaN() : to_number(row[std::size_t(c)]);
}
// The field of column c, empty where the row (or the table) has none.
inline std::string cell_text(const std::vector<std::string>& row, int c) {
  return c >= 0 && std::size_t(c) < row.size() ? row[std::size_t(c)] : std::string();
}

// The result files the renderers read, each with the columns they key on
// (grid axes, time, sweep values): every row must hold finite numbers
// there, and the map grids must be of a size a study can have. Checked
// before drawing, so that a damaged file is an error with its file, line
// and column, never a crash or a picture of garbage.
struct RenderedCsv {
  const char* file;
  std::vector<std::string> keys;
  const char* grid_x = nullptr;  // with grid_y: the columns spanning a map
  const char* grid_y = nullptr;
};
inline const std::vector<RenderedCsv>& rendered_csvs() {
  static const std::vector<RenderedCsv> files = {
      {"map.csv", {"speed", "torque"}, "speed", "torque"},
      {"trace.csv", {"t"}},
      {"linear_map.csv", {"speed", "torque"}, "speed", "torque"},
      {"spectra.csv", {"value", "speed", "torque"}},
      {"estimation_error.csv", {"ratio", "speed", "torque"}},
      {"adaptation_tf.csv", {"w", "speed", "torque"}},
      {"tolerance.csv", {"speed", "torque", "lower_end", "upper_end"}, "speed", "torque"},
      {"tolerance_mc.csv", {"speed", "torque", "upper_end"}, "speed", "torque"},
      {"sensitivity.csv", {"speed", "torque"}, "speed", "torque"},
      {"compare.csv", {"speed", "torque", "difference"}, "speed", "torque"},
      {"tolerance_curve.csv", {"deviation", "torque"}},
      {"tune.csv", {"evaluation", "objective"}},
  };
  return files;
}
// A drawn map holds a double per cell and quantity: beyond 16 M cells
// (128 MB each) a damaged file would only end in an allocation failure.
inline constexpr std::size_t kMaxRenderedCells = std::size_t(1) << 24;

inline void check_rendered_csv(const CsvTable& t, const RenderedCsv& kind, const std::string& name) {
  if (t.rows.empty()) throw CsvError(name + ": a header and no rows");
  for (const std::string& k : kind.keys) {
    const int c = t.column(k);
    if (c < 0) throw CsvError(name + ":1: no column '" + k + "'");
    for (std::size_t r = 0; r < t.rows.size(); ++r) {
      const std::string& v = t.rows[r][std::size_t(c)];
      if (!std::isfinite(to_number(v)))
        throw CsvError(name + ":" + std::to_string(t.line[r]) + ": " + k + " = '" + v + "' (a finite number expected)");
    }
  }
  if (kind.grid_x) {
    const int cx = t.column(kind.grid_x), cy = t.column(kind.grid_y);
    std::set<double> xs, ys;
    for (const std::vector<std::string>& row : t.rows) {
      xs.insert(to_number(row[std::size_t(cx)]));
      ys.insert(to_number(row[std::size_t(cy)]));
    }
    if (xs.size() * ys.size() > kMaxRenderedCells)
      throw CsvError(name + ": " + std::to_string(xs.size()) + " x " + std::to_string(ys.size()) +
                     " grid values, more than the " + std::to_string(kMaxRenderedCells) + " cells a map may have");
  }
}

}  // namespace imr::engine
