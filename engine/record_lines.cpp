#include "engine/record_lines.h"

#include <zlib.h>

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "engine/csv_table.h"
#include "engine/map.h"
#include "engine/sequential.h"

namespace imr::engine {

namespace {

constexpr const char kSeal[] = ",\"crc32\":\"";
constexpr std::size_t kSealSize = sizeof kSeal - 1;

std::string crc_hex(const std::string& bytes, std::size_t n) {
  uLong crc = crc32(0L, Z_NULL, 0);
  // zlib takes lengths as uInt: a record line is far below 4 GB, but feed it
  // in pieces anyway rather than truncate silently.
  for (std::size_t done = 0; done < n;) {
    const uInt piece = uInt(std::min<std::size_t>(n - done, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), piece);
    done += piece;
  }
  char buf[9];
  std::snprintf(buf, sizeof buf, "%08lx", static_cast<unsigned long>(crc & 0xffffffffUL));
  return buf;
}

[[noreturn]] void fail(const std::string& why) { throw std::runtime_error(why); }

// A field as the engine prints numbers (number_text): the shortest
// round-trip text, "nan", "inf" or "-inf".
bool is_number(const std::string& s) {
  if (s == "nan" || s == "inf" || s == "-inf") return true;
  double v;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  return !s.empty() && r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool is_count(const std::string& s, long long lo, long long hi, long long* value = nullptr) {
  long long v = 0;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size() || v < lo || v > hi) return false;
  if (value) *value = v;
  return true;
}

std::vector<std::string> fields_of(const std::string& row, std::size_t expected, const char* what) {
  if (row.empty() || row.back() != '\n') fail(std::string(what) + " row without its newline");
  const std::string line = row.substr(0, row.size() - 1);
  if (line.find('\n') != std::string::npos || line.find('\r') != std::string::npos)
    fail(std::string(what) + " row holding a line break");
  std::vector<std::string> f = split_csv_line(line);
  if (f.size() != expected)
    fail(std::string(what) + " row of " + std::to_string(f.size()) + " fields, not " + std::to_string(expected));
  return f;
}

}  // namespace

std::string sealed_line(const std::string& json_object) {
  if (json_object.size() < 2 || json_object.back() != '}') fail("not a JSON object");
  std::string line = json_object.substr(0, json_object.size() - 1);
  line += kSeal;
  line += crc_hex(line, line.size() - kSealSize);
  line += "\"}\n";
  return line;
}

std::string unsealed_json(const std::string& line) {
  const std::size_t at = line.rfind(kSeal);
  // ,"crc32":"  8 hex digits  "}
  if (at == std::string::npos || line.size() != at + kSealSize + 10 || line.compare(line.size() - 2, 2, "\"}") != 0)
    fail("no checksum");
  const std::string stored = line.substr(at + kSealSize, 8);
  if (stored != crc_hex(line, at)) fail("checksum mismatch: the line is not as it was written");
  return line.substr(0, at) + "}";
}

void check_map_row(const std::string& row, const RecordShape& shape, std::size_t cell, std::size_t o) {
  static const std::size_t c_speed = map_column("speed"), c_torque = map_column("torque"),
                           c_samples = map_column("samples"), c_unstable = map_column("unstable"),
                           c_p = map_column("p_unstable"), c_obs = map_column("observer"),
                           c_first_outcome = map_column("converged"), c_feasible = map_column("feasible");
  const std::vector<std::string> f = fields_of(row, map_columns().size(), "map");
  if (f[c_obs] != shape.labels.at(o))
    fail("map row of observer '" + f[c_obs] + "' where '" + shape.labels.at(o) + "' belongs");
  if (f[c_speed] != shape.speed_text.at(cell) || f[c_torque] != shape.torque_text.at(cell))
    fail("map row of the point (" + f[c_speed] + ", " + f[c_torque] + "), cell " + std::to_string(cell) + " is (" +
         shape.speed_text.at(cell) + ", " + shape.torque_text.at(cell) + ")");
  long long samples = 0;
  if (!shape.sequential) {
    if (f[c_samples] != std::to_string(shape.samples))
      fail("map row of " + f[c_samples] + " samples, the study has " + std::to_string(shape.samples));
    samples = shape.samples;
  } else if (!is_count(f[c_samples], 1, shape.samples, &samples) ||
             (samples != shape.samples && samples % shape.round != 0)) {
    fail("map row of " + f[c_samples] + " samples: adaptive.sequential uses a whole number of rounds of " +
         std::to_string(shape.round) + " or all " + std::to_string(shape.samples));
  }
  long long unstable = 0, sum = 0;
  if (!is_count(f[c_unstable], 0, samples, &unstable))
    fail("map row with unstable = '" + f[c_unstable] + "' (a count of 0 to " + std::to_string(samples) + ")");
  for (std::size_t k = c_first_outcome; k < c_first_outcome + std::size_t(kOutcomeCount); ++k) {
    long long n = 0;
    if (!is_count(f[k], 0, samples, &n))
      fail("map row with " + map_columns()[k] + " = '" + f[k] + "' (a count of 0 to " +
           std::to_string(samples) + ")");
    sum += n;
  }
  if (sum != samples) fail("map row whose outcome counts add up to " + std::to_string(sum));
  if (f[c_feasible] != "0" && f[c_feasible] != "1") fail("map row with feasible = '" + f[c_feasible] + "'");
  static const std::size_t c_computed = map_column("computed"), c_from = map_column("filled_from");
  if (f[c_computed] != "1" || f[c_from] != std::to_string(cell))
    fail("map row with computed = '" + f[c_computed] + "', filled_from = '" + f[c_from] + "': a record is of cell " +
         std::to_string(cell) + ", computed");
  for (std::size_t k = 0; k < f.size(); ++k)
    if (k != c_obs && !is_number(f[k])) fail("map row with " + map_columns()[k] + " = '" + f[k] + "' (not a number)");
  double p = -1;
  std::from_chars(f[c_p].data(), f[c_p].data() + f[c_p].size(), p);
  if (shape.sequential && samples != shape.samples && !decided(int(unstable), int(samples), shape.levels))
    fail("map row that stopped at " + f[c_samples] + " samples with " + f[c_unstable] +
         " unstable, where the interval is not decided");
  if (p != double(unstable) / double(samples))
    fail("map row with p_unstable = " + f[c_p] + " for " + f[c_unstable] + " of " + f[c_samples] + " samples");
}

std::string check_instance_row(const std::string& row, const RecordShape& shape, std::size_t cell,
                               const std::string& label, const std::string& sample) {
  if (row.empty()) return {};
  static const std::size_t n_columns = split_csv_line(instances_header().substr(0, instances_header().size() - 1)).size();
  const std::vector<std::string> f = fields_of(row, n_columns, "instance");
  if (f[0] != label) fail("instance row of observer '" + f[0] + "' where '" + label + "' belongs");
  if (f[1] != std::to_string(cell)) fail("instance row of cell " + f[1] + " in the record of cell " + std::to_string(cell));
  if (f[2] != shape.speed_text.at(cell) || f[3] != shape.torque_text.at(cell))
    fail("instance row of the point (" + f[2] + ", " + f[3] + "), not cell " + std::to_string(cell) + "'s");
  if (f[4] != sample) fail("instance row of sample " + f[4] + " where sample " + sample + " belongs");
  static const std::vector<std::string> outcomes = {"converged", "biased", "oscillating", "limit",
                                                    "diverged",  "reached", "not_reached"};
  const bool sensored = label == "sensored";
  const auto it = std::find(outcomes.begin(), outcomes.end(), f[5]);
  if (it == outcomes.end() || (it - outcomes.begin() >= kOutcomeCount) != sensored)
    fail("instance row with outcome '" + f[5] + "'");
  // A lane frozen as diverged before its window ends has every metric after
  // decided_at empty; every other row has them all.
  const bool frozen = f[5] == "diverged" && f[7].empty();
  for (std::size_t k = 6; k < f.size(); ++k)
    if (frozen && k > 6 ? !f[k].empty() : !is_number(f[k]))
      fail("instance row with a field " + std::to_string(k + 1) + " = '" + f[k] + "' (" +
           (frozen && k > 6 ? "a frozen lane's metrics are empty" : "not a number") + ")");
  return f[5];
}

CheckedRecord check_record(const std::string& line, const RecordShape& shape) {
  const nlohmann::json j = nlohmann::json::parse(unsealed_json(line), nullptr, false);
  if (!j.is_object()) fail("not JSON");
  CheckedRecord r;
  const auto study = j.find("study");
  if (study == j.end() || !study->is_string() || *study != shape.study_id)
    fail("not a record of this study (id " + shape.study_id + ")");
  const auto cell = j.find("cell");
  if (cell == j.end() || !cell->is_number_unsigned() || cell->get<std::size_t>() >= shape.cells)
    fail("no cell index of 0 to " + std::to_string(shape.cells - 1));
  r.cell = cell->get<std::size_t>();
  const auto map = j.find("map");
  if (map == j.end() || !map->is_array() || map->size() != shape.labels.size())
    fail("not one map row per observer (" + std::to_string(shape.labels.size()) + ")");
  for (std::size_t o = 0; o < shape.labels.size(); ++o) {
    if (!(*map)[o].is_string()) fail("a map row that is not text");
    r.map_rows.push_back((*map)[o].get<std::string>());
    check_map_row(r.map_rows.back(), shape, r.cell, o);
  }
  // Each observer's unstable flags: one per sample its map row used, as many
  // '1' as the row's unstable count.
  const auto flags = j.find("unstable");
  if (flags == j.end() || !flags->is_array() || flags->size() != shape.labels.size())
    fail("not one string of unstable flags per observer (" + std::to_string(shape.labels.size()) + ")");
  for (std::size_t o = 0; o < shape.labels.size(); ++o) {
    if (!(*flags)[o].is_string()) fail("unstable flags that are not text");
    const std::string& f = (*flags)[o].get_ref<const std::string&>();
    const std::vector<std::string> row = map_row_fields(r.map_rows[o]);
    if (f.find_first_not_of("01") != std::string::npos || std::to_string(f.size()) != row.at(map_column("samples")) ||
        std::to_string(std::count(f.begin(), f.end(), '1')) != row.at(map_column("unstable")))
      fail("unstable flags '" + f + "' that are not the map row's " + row.at(map_column("unstable")) + " of " +
           row.at(map_column("samples")) + " samples");
    r.unstable.push_back(f);
  }
  if (shape.instances) {
    const std::size_t n_samples = std::size_t(shape.samples);
    const auto rows = j.find("instances");
    if (rows == j.end() || !rows->is_array() || rows->size() != shape.labels.size() * n_samples)
      fail("not one instance row per observer and sample (" + std::to_string(shape.labels.size() * n_samples) + ")");
    for (std::size_t o = 0; o < shape.labels.size(); ++o) {
      // The samples the map row used have rows; the others did not run.
      const std::string used_text = map_row_fields(r.map_rows[o]).at(map_column("samples"));
      const std::size_t used = std::stoul(used_text);
      for (std::size_t s = 0; s < n_samples; ++s) {
        const nlohmann::json& x = (*rows)[o * n_samples + s];
        if (!x.is_string()) fail("an instance row that is not text");
        const std::string& row = x.get_ref<const std::string&>();
        if (row.empty() != (s >= used))
          fail("instance row of sample " + std::to_string(s) + (s >= used ? " beyond" : " missing within") +
               " the " + used_text + " samples the map row used");
        const std::string outcome = check_instance_row(row, shape, r.cell, shape.labels[o], std::to_string(s));
        if (s < used) {
          if (is_unstable_outcome(outcome) != (r.unstable[o][s] == '1'))
            fail("instance row of sample " + std::to_string(s) + " with outcome '" + outcome +
                 "' against its unstable flag");
        }
      }
    }
    const auto sensored = j.find("sensored");
    if (sensored == j.end() || !sensored->is_string()) fail("no sensored row");
    check_instance_row(sensored->get_ref<const std::string&>(), shape, r.cell, "sensored", "nominal");
  }
  return r;
}

}  // namespace imr::engine
