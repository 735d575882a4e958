// imrobust compare: two designs on the same machines, paired (engine/paired.h).
// From one run's instances.csv (--observers A B) or two runs of the same
// cells, seed and samples (DIR_A DIR_B, A of the first, B of the second):
// per cell the paired difference of p_unstable and the exact McNemar test
// on the discordant samples, Benjamini-Hochberg over the cells, and over
// the map the paired difference with a bootstrap interval clustered by
// machine. Writes compare.csv and manifest.json.
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <set>

#include <nlohmann/json.hpp>

#include "engine/cmd/commands.h"
#include "engine/csv_table.h"
#include "engine/durable.h"
#include "engine/figures/render.h"
#include "engine/map.h"
#include "engine/out_dir.h"
#include "engine/output.h"
#include "engine/paired.h"
#include "kernels/rng.h"

namespace imr::engine {

namespace fs = std::filesystem;

namespace {

struct CompareError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

nlohmann::json read_manifest(const fs::path& dir) {
  const fs::path p = dir / "manifest.json";
  if (!fs::exists(p)) throw CompareError(p.string() + ": missing (compare reads a run's results)");
  std::ifstream in(p);
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (!j.is_object()) throw CompareError(p.string() + ": not JSON");
  if (j.value("command", "") != "run") throw CompareError(p.string() + ": not the results of imrobust run");
  if (!j.value("complete", false)) throw CompareError(p.string() + ": an unfinished run (--resume it first)");
  return j;
}

// Per (cell, sample): unstable, for one observer of a run.
struct Outcomes {
  std::map<std::pair<long, long>, bool> unstable;
  std::map<long, std::pair<std::string, std::string>> point;  // cell -> (speed, torque) as printed
};

Outcomes read_outcomes(const fs::path& dir, const std::string& label) {
  const fs::path p = dir / "instances.csv";
  if (!fs::exists(p)) throw CompareError(p.string() + ": missing (the run needs output.instances = true)");
  const CsvTable t = read_csv_table(p);
  const int co = t.column("observer"), cc = t.column("cell"), cs = t.column("sample"), cout_ = t.column("outcome"),
            csp = t.column("speed"), ctq = t.column("torque");
  if (co < 0 || cc < 0 || cs < 0 || cout_ < 0 || csp < 0 || ctq < 0)
    throw CompareError(p.string() + ":1: not the header of instances.csv");
  Outcomes o;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    const auto& row = t.rows[r];
    if (row[std::size_t(co)] != label) continue;
    char* end = nullptr;
    const long cell = std::strtol(row[std::size_t(cc)].c_str(), &end, 10);
    const long sample = std::strtol(row[std::size_t(cs)].c_str(), nullptr, 10);
    if (*end != '\0' || row[std::size_t(cc)].empty())
      throw CompareError(p.string() + ":" + std::to_string(t.line[r]) + ": cell = '" + row[std::size_t(cc)] + "'");
    const std::string& out = row[std::size_t(cout_)];
    o.unstable[{cell, sample}] = is_unstable_outcome(out);
    o.point[cell] = {row[std::size_t(csp)], row[std::size_t(ctq)]};
  }
  if (o.unstable.empty()) throw CompareError(p.string() + ": no instance of observer '" + label + "'");
  return o;
}

// The points (speed, torque as printed) whose sensored reference reached
// them: map.csv's feasible, in the observer's rows.
std::set<std::pair<std::string, std::string>> feasible_points(const fs::path& dir, const std::string& label) {
  const fs::path p = dir / "map.csv";
  const CsvTable t = read_csv_table(p);
  const int co = t.column("observer"), cf = t.column("feasible"), cs = t.column("speed"), ct = t.column("torque");
  if (co < 0 || cf < 0 || cs < 0 || ct < 0) throw CompareError(p.string() + ":1: not the header of map.csv");
  std::set<std::pair<std::string, std::string>> out;
  for (const auto& row : t.rows)
    if (row[std::size_t(co)] == label && row[std::size_t(cf)] == "1") out.insert({row[std::size_t(cs)], row[std::size_t(ct)]});
  return out;
}

}  // namespace

int compare_command(const CompareArgs& a) {
  try {
    if (a.dirs.empty() || a.dirs.size() > 2) throw CompareError("compare takes one run directory or two");
    if (a.observers.size() != 2) throw CompareError("--observers takes two labels: A B");
    const fs::path da = a.dirs[0], db = a.dirs.size() == 2 ? a.dirs[1] : a.dirs[0];
    const nlohmann::json ma = read_manifest(da), mb = read_manifest(db);
    if (a.dirs.size() == 2) {
      // Paired only on the same machines at the same cells.
      for (const char* key : {"grid", "mc", "uncertainty"}) {
        const auto& sa = ma.at("study"), &sb = mb.at("study");
        if (sa.value(key, nlohmann::json()) != sb.value(key, nlohmann::json()))
          throw CompareError(da.string() + " and " + db.string() + ": the runs differ in [" + key +
                             "]: a paired comparison needs the same cells, seed and samples");
      }
    }
    const std::string& la = a.observers[0], &lb = a.observers[1];
    const Outcomes oa = read_outcomes(da, la), ob = read_outcomes(db, lb);
    if (oa.point != ob.point) throw CompareError("the two observers' instances are not of the same cells");
    const auto fa = feasible_points(da, la), fb = feasible_points(db, lb);
    // Per cell: counts over the samples both have.
    struct Cell {
      long cell;
      int n = 0, ua = 0, ub = 0, only_a = 0, only_b = 0;
      double p = 1;
    };
    std::vector<Cell> cells;
    std::map<long, double> machine_sum;
    for (const auto& [cell, pt] : oa.point) {
      if (!fa.count(pt) || !fb.count(pt)) continue;
      Cell c{cell};
      for (const auto& [key, u] : oa.unstable) {
        if (key.first != cell) continue;
        const auto it = ob.unstable.find(key);
        if (it == ob.unstable.end()) continue;
        ++c.n, c.ua += u, c.ub += it->second;
        c.only_a += u && !it->second, c.only_b += !u && it->second;
        machine_sum[key.second] += double(u) - double(it->second);
      }
      if (c.n == 0) continue;
      c.p = mcnemar_exact_p(c.only_a, c.only_b);
      cells.push_back(c);
    }
    if (cells.empty()) throw CompareError("no feasible cell with paired samples in both");
    std::vector<double> p;
    for (const Cell& c : cells) p.push_back(c.p);
    const std::vector<double> q = benjamini_hochberg(p);
    std::vector<double> d;
    for (const auto& [s, v] : machine_sum) d.push_back(v);
    const PairedDifference diff = clustered_difference(d, cells.size(), 2000, stream_key(0xc0ba, cells.size(), d.size()));
    int only_a = 0, only_b = 0, significant = 0;
    std::string csv =
        "speed,torque,samples,unstable_a,unstable_b,only_a,only_b,difference,p_mcnemar,q_bh,significant\n";
    for (std::size_t k = 0; k < cells.size(); ++k) {
      const Cell& c = cells[k];
      const auto& pt = oa.point.at(c.cell);
      only_a += c.only_a, only_b += c.only_b, significant += q[k] <= 0.05;
      csv += pt.first + "," + pt.second + "," + std::to_string(c.n) + "," + std::to_string(c.ua) + "," +
             std::to_string(c.ub) + "," + std::to_string(c.only_a) + "," + std::to_string(c.only_b) + "," +
             number_text(double(c.ua - c.ub) / double(c.n)) + "," + number_text(c.p) + "," + number_text(q[k]) + "," +
             (q[k] <= 0.05 ? "1" : "0") + "\n";
    }
    const fs::path out = a.out.empty() ? fs::path("out") / ("compare_" + la + "_" + lb) : fs::path(a.out);
    create_writable_dir(out);
    lock_output_dir(out);
    claim_output_dir(out, "compare", {"compare.csv", "manifest.json"}, a.force);
    write_atomically(out / "compare.csv", csv);
    nlohmann::json m = {
        {"command", "compare"},
        {"study_name", ma.value("study_name", std::string())},
        {"inputs", a.dirs},
        {"observers", {la, lb}},
        {"what", "per feasible cell, A's p_unstable minus B's on the same samples, the exact McNemar p of the "
                 "discordant samples (only_a: A unstable, B not) and Benjamini-Hochberg q over the cells "
                 "(significant: q <= 0.05); over the map the difference of the unstable fractions with a 95 % "
                 "bootstrap interval resampling machines (a machine's cells together)"},
        {"cells", cells.size()},
        {"machines", d.size()},
        {"difference", diff.difference},
        {"difference_lo", diff.lo},
        {"difference_hi", diff.hi},
        {"only_a", only_a},
        {"only_b", only_b},
        {"p_mcnemar_pooled", mcnemar_exact_p(only_a, only_b)},
        {"significant_cells", significant},
        {"files", {"compare.csv", "manifest.json"}},
        {"complete", true}};
    // The first run's study, for the figure's titles and lines.
    m["study"] = ma.at("study");
    if (ma.contains("build")) m["build"] = ma["build"];
    write_atomically(out / "manifest.json", m.dump(2) + "\n");
    if (a.render) {
      const std::vector<std::string> images = render_linear_directory(out, a.quiet);
      if (!images.empty()) {
        for (const std::string& f : images) m["files"].push_back(f);
        write_atomically(out / "manifest.json", m.dump(2) + "\n");
      }
    }
    if (!a.quiet)
      std::cerr << "imrobust: " << la << " vs " << lb << " over " << cells.size() << " cells x " << d.size()
                << " machines: p_unstable difference " << number_text(diff.difference) << " (95 % "
                << number_text(diff.lo) << " to " << number_text(diff.hi) << ", clustered by machine); discordant "
                << only_a << " vs " << only_b << "; " << significant << " cells significant at FDR 0.05; wrote "
                << (out / "compare.csv").string() << "\n";
    return kExitOk;
  } catch (const CompareError& e) {
    std::cerr << "imrobust: compare: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const CsvError& e) {
    std::cerr << "imrobust: compare: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const OutDirRefusal& e) {
    std::cerr << "imrobust: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "imrobust: compare: " << e.what() << "\n";
    return kExitFailure;
  }
}

}  // namespace imr::engine
