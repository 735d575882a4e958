// libFuzzer target: the readers of files the engine wrote and reads back.
// The first byte chooses the reader, the rest is the file's text:
//   0  a line of cells.jsonl as read (its checksum checked, then its rows);
//   1  the same line sealed first, so that the row checks behind the
//      checksum are reached;
//   2  a result CSV for render (the second byte chooses which), read and
//      checked as render_command does before drawing;
//   3  a manifest.json, read for the titles as the renderers do.
// A refusal (std::runtime_error from the record checks, CsvError) is the
// expected answer to bad input; any other exception, crash, sanitizer
// report or hang is a bug.
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <stdexcept>
#include <string>

#include "engine/csv_table.h"
#include "engine/figures/manifest_facts.h"
#include "engine/record_lines.h"

namespace {

// The study of the seeds in seeds_records/ (3 x 2 cells, the classical AFO
// and the NAFO, 5 samples, instances written): the shape their records
// must have.
const imr::engine::RecordShape& seed_shape() {
  static const imr::engine::RecordShape shape = [] {
    imr::engine::RecordShape s;
    s.study_id = "6766f6a9f47f9e9f";
    s.cells = 6;
    s.labels = {"classical", "nafo"};
    s.samples = 5;
    s.instances = true;
    for (const char* w : {"-0.05", "0.05", "0.3"})
      for (const char* t : {"-0.75", "0.5"}) {
        s.speed_text.push_back(w);
        s.torque_text.push_back(t);
      }
    return s;
  }();
  return shape;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const int mode = data[0] % 4;
  std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (mode) {
      case 0:
      case 1: {
        if (mode == 1) {
          if (text.empty() || text.back() != '}') return 0;
          text = imr::engine::sealed_line(text);
          text.pop_back();  // as getline hands it over
        }
        const imr::engine::CheckedRecord r = imr::engine::check_record(text, seed_shape());
        if (r.cell >= seed_shape().cells || r.map_rows.size() != seed_shape().labels.size()) __builtin_trap();
        break;
      }
      case 2: {
        if (text.empty()) return 0;
        const auto& kinds = imr::engine::rendered_csvs();
        const imr::engine::RenderedCsv& kind = kinds[std::size_t(std::uint8_t(text[0])) % kinds.size()];
        std::istringstream in(text.substr(1));
        const imr::engine::CsvTable t = imr::engine::parse_csv_table(in, kind.file);
        imr::engine::check_rendered_csv(t, kind, kind.file);
        for (const auto& row : t.rows)
          for (std::size_t c = 0; c < row.size(); ++c) (void)imr::engine::cell_number(row, int(c));
        break;
      }
      default: {
        const imr::engine::ManifestFacts f = imr::engine::manifest_facts(text);
        (void)imr::engine::run_map_subtitle(f, 3);
        (void)imr::engine::trace_subtitle(f);
        for (const auto& [label, gains] : f.gains) (void)imr::engine::observer_title(label);
        break;
      }
    }
  } catch (const imr::engine::CsvError&) {
  } catch (const std::runtime_error&) {
    if (mode == 2 || mode == 3) throw;  // only CsvError is an answer there
  }
  return 0;
}
