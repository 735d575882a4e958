// The lines of DIR/cells.jsonl, and the proof that a line read back is one
// the engine wrote for this study: a CRC-32 of the line's bytes, the study's
// id in every record, and the shape and values of its rows against the
// study (field counts, numbers, the cell's own index and grid values). A
// record that fails is never used: resume and merge report it with its line.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

namespace imr::engine {

// What a record of one study must look like.
struct RecordShape {
  std::string study_id;
  std::size_t cells = 0;
  std::vector<std::string> labels;  // the observers, in study order
  int samples = 0;
  // adaptive.sequential: a row's samples are a round's end (or all) where
  // its interval is decided (engine/sequential.h).
  bool sequential = false;
  int round = 0;
  std::vector<double> levels;
  bool instances = false;                        // the study writes instances.csv
  std::vector<std::string> speed_text, torque_text;  // per cell, as its rows print them
};

// A JSON object's text, sealed: `,"crc32":"xxxxxxxx"}` replaces its closing
// brace, the CRC-32 (zlib's) of everything before it; with its newline.
std::string sealed_line(const std::string& json_object);
// The JSON text of a sealed line (without its newline), its seal checked;
// throws std::runtime_error saying what is wrong.
std::string unsealed_json(const std::string& line);

// A record line checked against `shape`; throws std::runtime_error with the
// reason. Returns the cell and the map rows (one per observer).
struct CheckedRecord {
  std::size_t cell = 0;
  std::vector<std::string> map_rows;
  std::vector<std::string> unstable;  // per observer: '1'/'0' per sample its map row used
};
CheckedRecord check_record(const std::string& line, const RecordShape& shape);

// One map.csv row (with its newline) of `cell` and observer `o`.
void check_map_row(const std::string& row, const RecordShape& shape, std::size_t cell, std::size_t o);
// One instances.csv row (with its newline; empty: the instance did not run)
// of `cell`, observer `label` and sample text `sample`; its outcome (empty
// for an empty row).
std::string check_instance_row(const std::string& row, const RecordShape& shape, std::size_t cell,
                               const std::string& label, const std::string& sample);

}  // namespace imr::engine
