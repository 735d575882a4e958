// `import imrobust`: the engine's commands in-process (engine/python/README.md).
// Each command is the CLI's own (engine/cmd/commands.h): it writes the same
// directory and its CSVs come back as columns, numeric ones as float64
// arrays (an empty field is NaN), the others as lists of str; the manifest
// as a dict. The GIL is released while the engine runs; Ctrl-C stops it as
// SIGINT stops the CLI, and raises KeyboardInterrupt.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <toml++/toml.h>

#include "engine/cmd/commands.h"
#include "engine/csv_table.h"
#include "engine/map.h"
#include "engine/output.h"
#include "engine/study.h"

namespace py = pybind11;
namespace fs = std::filesystem;
using namespace imr::engine;

namespace {

// A study as the commands take it: a file, and the overrides on top.
struct StudyRef {
  std::string path;  // a file; a dict's study is written to one (kept beside its results)
  std::optional<std::string> text;  // a dict's TOML, until it has its file
  std::vector<std::string> overrides;
  nlohmann::json resolved;
  std::string name;
};

// ---- Python values -> TOML -------------------------------------------------

toml::table table_of(const py::handle& dict, const std::string& where);

// A numpy scalar as the Python value it holds.
py::object plain(const py::handle& v) {
  const bool builtin = py::isinstance<py::bool_>(v) || py::isinstance<py::int_>(v) || py::isinstance<py::float_>(v) ||
                       py::isinstance<py::str>(v) || py::isinstance<py::dict>(v) || py::isinstance<py::list>(v) ||
                       py::isinstance<py::tuple>(v);
  if (!builtin && py::hasattr(v, "item")) return v.attr("item")();
  return py::reinterpret_borrow<py::object>(v);
}

[[noreturn]] void not_toml(const std::string& where, const py::handle& v) {
  throw py::type_error("study key '" + where + "': " + py::str(py::type::of(v)).cast<std::string>() +
                       " is not a TOML value (bool, int, float, str, list or dict)");
}

toml::array array_of(const py::handle& seq, const std::string& where) {
  toml::array a;
  for (const py::handle& item : seq) {
    const py::object e = plain(item);
    if (py::isinstance<py::bool_>(e))
      a.push_back(e.cast<bool>());
    else if (py::isinstance<py::int_>(e))
      a.push_back(e.cast<long long>());
    else if (py::isinstance<py::float_>(e))
      a.push_back(e.cast<double>());
    else if (py::isinstance<py::str>(e))
      a.push_back(e.cast<std::string>());
    else if (py::isinstance<py::dict>(e))
      a.push_back(table_of(e, where));
    else if (py::isinstance<py::list>(e) || py::isinstance<py::tuple>(e))
      a.push_back(array_of(e, where));
    else
      not_toml(where, e);
  }
  return a;
}

// Key `key` of `t`; `where` names it in messages (the dotted path).
void insert_value(toml::table& t, const std::string& key, const py::handle& value, const std::string& where) {
  const py::object v = plain(value);
  if (py::isinstance<py::bool_>(v))
    t.insert_or_assign(key, v.cast<bool>());
  else if (py::isinstance<py::int_>(v))
    t.insert_or_assign(key, v.cast<long long>());
  else if (py::isinstance<py::float_>(v))
    t.insert_or_assign(key, v.cast<double>());
  else if (py::isinstance<py::str>(v))
    t.insert_or_assign(key, v.cast<std::string>());
  else if (py::isinstance<py::dict>(v))
    t.insert_or_assign(key, table_of(v, where));
  else if (py::isinstance<py::list>(v) || py::isinstance<py::tuple>(v))
    t.insert_or_assign(key, array_of(v, where));  // a list of dicts is an array of tables ([[observers]])
  else
    not_toml(where, v);
}

toml::table table_of(const py::handle& dict, const std::string& where) {
  toml::table t;
  for (const auto& [k, x] : dict.cast<py::dict>()) {
    const std::string key = py::str(k).cast<std::string>();
    insert_value(t, key, x, where.empty() ? key : where + "." + key);
  }
  return t;
}

std::string toml_text(const py::dict& d) {
  const toml::table t = table_of(d, "");
  std::ostringstream s;
  s << t << "\n";
  return s.str();
}

// ---- JSON -> Python ----------------------------------------------------------

py::object to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// ---- errors --------------------------------------------------------------------

PyObject* study_error_type = nullptr;

[[noreturn]] void raise_study_error(const StudyError& e) {
  py::list issues;
  std::string text;
  for (const StudyIssue& i : e.issues) {
    py::dict d;
    d["source"] = i.source;
    d["line"] = i.line;
    d["column"] = i.column;
    d["key"] = i.key;
    d["reason"] = i.reason;
    d["text"] = i.text();
    issues.append(d);
    text += (text.empty() ? "" : "\n") + i.text();
  }
  py::object err = py::reinterpret_borrow<py::object>(study_error_type)(text);
  err.attr("issues") = issues;
  PyErr_SetObject(study_error_type, err.ptr());
  throw py::error_already_set();
}

// ---- the study argument ---------------------------------------------------------

// A str or os.PathLike as a path.
std::string path_of(const py::object& p) {
  return py::str(py::module_::import("os").attr("fspath")(p)).cast<std::string>();
}

StudyRef study_ref(const py::object& study, const std::vector<std::string>& overrides) {
  StudyRef r;
  r.overrides = overrides;
  if (py::isinstance<StudyRef>(study)) {
    r = study.cast<StudyRef>();
    r.overrides.insert(r.overrides.end(), overrides.begin(), overrides.end());
  } else if (py::isinstance<py::dict>(study)) {
    r.path = "<dict>";
    r.text = toml_text(study.cast<py::dict>());
  } else if (study.is_none()) {
    r.path = "";
  } else {
    r.path = path_of(study);
  }
  try {
    const Study st = r.text ? load_study(r.path, r.overrides, *r.text)
                            : r.path.empty() ? load_study("<built-in default.toml>", r.overrides, default_study_text())
                                             : load_study(r.path, r.overrides);
    r.resolved = st.resolved;
    r.name = st.name;
  } catch (const StudyError& e) {
    raise_study_error(e);
  } catch (const std::exception& e) {
    throw py::value_error(e.what());
  }
  return r;
}

// The directory a command writes: `out`, or the CLI's default.
fs::path out_dir(const StudyRef& r, const py::object& out, const char* sub) {
  if (!out.is_none()) {
    const fs::path dir = path_of(out);
    return dir.has_filename() ? dir : dir.parent_path();  // "out/x/" is out/x
  }
  return *sub ? fs::path("out") / r.name / sub : fs::path("out") / r.name;
}

// The study's file for the command: a dict's TOML written beside the
// directory as DIR.study.toml (the directory itself is the command's), so
// that the run can be resumed and its manifest names a file.
std::string study_file(StudyRef& r, const fs::path& dir) {
  if (!r.text) return r.path;
  if (dir.has_parent_path()) fs::create_directories(dir.parent_path());
  const fs::path file = fs::path(dir.string() + ".study.toml");
  std::ofstream f(file);
  f << *r.text;
  f.close();
  if (!f) {
    PyErr_SetFromErrnoWithFilename(PyExc_OSError, file.string().c_str());
    throw py::error_already_set();
  }
  return file.string();
}

// ---- running a command -----------------------------------------------------------

// Runs `command(stop)` on a worker thread with the GIL released; every 50 ms
// the caller's thread takes the GIL to let Python see a pending signal: a
// KeyboardInterrupt sets `stop`, the command winds down as under SIGINT,
// and the exception propagates once it has.
int run_releasing_gil(const std::function<int(const std::atomic<bool>*)>& command) {
  std::atomic<bool> stop{false};
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  int status = kExitFailure;
  std::exception_ptr failure;
  bool interrupted = false;
  {
    py::gil_scoped_release release;
    std::thread worker([&] {
      try {
        status = command(&stop);
      } catch (...) {
        failure = std::current_exception();
      }
      std::lock_guard<std::mutex> lock(m);
      done = true;
      cv.notify_one();
    });
    for (;;) {
      std::unique_lock<std::mutex> lock(m);
      if (cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) break;
      lock.unlock();
      if (!interrupted) {
        py::gil_scoped_acquire acquire;
        if (PyErr_CheckSignals() != 0) {
          interrupted = true;
          stop = true;
          PyErr_Clear();  // raised again below, once the engine has stopped
        }
      }
    }
    worker.join();
  }
  if (failure) std::rethrow_exception(failure);
  if (interrupted) {
    PyErr_SetNone(PyExc_KeyboardInterrupt);
    throw py::error_already_set();
  }
  return status;
}

// A field as a number (csv_table.h's to_number, locale-free), nullopt
// where it is none: empty and "nan" are NaN.
std::optional<double> field_number(const std::string& f) {
  const double x = to_number(f);
  if (std::isnan(x) && !f.empty() && f != "nan") return std::nullopt;
  return x;
}

// A CSV of the engine as columns: a column whose every field is a number
// becomes a float64 array (empty: NaN), any other a list of str.
py::dict columns_of(const fs::path& file) {
  const CsvTable t = read_csv_table(file);
  py::dict out;
  for (std::size_t c = 0; c < t.columns.size(); ++c) {
    std::vector<double> numbers;
    numbers.reserve(t.rows.size());
    for (const auto& row : t.rows) {
      const std::optional<double> x = field_number(row[c]);
      if (!x) break;
      numbers.push_back(*x);
    }
    if (numbers.size() == t.rows.size()) {
      py::array_t<double> a(py::ssize_t(numbers.size()));
      std::copy(numbers.begin(), numbers.end(), a.mutable_data());
      out[py::str(t.columns[c])] = a;
    } else {
      py::list l;
      for (const auto& row : t.rows) l.append(row[c]);
      out[py::str(t.columns[c])] = l;
    }
  }
  return out;
}

// The command's results: every CSV of its directory by stem, the manifest, the directory.
py::dict results_of(const fs::path& dir) {
  py::dict r;
  std::vector<fs::path> csvs;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file() && e.path().extension() == ".csv") csvs.push_back(e.path());
  std::sort(csvs.begin(), csvs.end());
  for (const fs::path& f : csvs) r[py::str(f.stem().string())] = columns_of(f);
  if (fs::exists(dir / "manifest.json")) {
    std::ifstream in(dir / "manifest.json");
    std::stringstream s;
    s << in.rdbuf();
    r["manifest"] = py::module_::import("json").attr("loads")(s.str());
  }
  r["dir"] = dir.string();
  return r;
}

// The arguments every command shares, from the study and the call.
template <class Args>
Args args_for(StudyRef& r, const fs::path& dir, bool render, bool force, bool quiet) {
  Args a;
  a.study = study_file(r, dir);
  a.out = dir.string();
  a.sets = r.overrides;
  a.render = render;
  a.force = force;
  a.quiet = quiet;
  return a;
}

// A command run as the CLI runs it (engine/cmd/commands.h: its exit status),
// then its directory's results.
py::dict results_of_command(const char* name, const fs::path& dir,
                            const std::function<int(const std::atomic<bool>*)>& command) {
  const int status = run_releasing_gil(command);
  if (status != kExitOk)
    throw std::runtime_error(std::string("imrobust ") + name + " failed (exit status " + std::to_string(status) +
                             "; its messages are on stderr)");
  return results_of(dir);
}

}  // namespace

PYBIND11_MODULE(imrobust, m) {
  m.doc() = "imrobust: Monte Carlo and linearized robustness maps of sensorless induction-machine drives";
  static py::exception<StudyError> study_error(m, "StudyError", PyExc_ValueError);
  study_error_type = study_error.ptr();
  m.attr("__version__") = IMROBUST_VERSION;

  py::class_<StudyRef>(m, "Study", "A loaded study: its file (or dict), its overrides and every key resolved")
      .def_readonly("name", &StudyRef::name)
      .def_readonly("overrides", &StudyRef::overrides)
      .def_property_readonly("path", [](const StudyRef& r) { return r.path; })
      .def_property_readonly("resolved", [](const StudyRef& r) { return to_python(r.resolved); })
      .def("__repr__", [](const StudyRef& r) { return "<imrobust.Study '" + r.name + "' from " + r.path + ">"; });

  m.def(
      "load", [](const py::object& study, const std::vector<std::string>& overrides) { return study_ref(study, overrides); },
      py::arg("study") = py::none(), py::arg("overrides") = std::vector<std::string>{},
      "Load and check a study: a TOML file's path, a dict of its tables, or None for the built-in default; "
      "`overrides` are --set's KEY=VALUE. Raises imrobust.StudyError (a ValueError) with every problem, "
      "each FILE:LINE:COL: key: reason, in `.issues`.");

  m.def(
      "run",
      [](const py::object& study, const std::vector<std::string>& overrides, const py::object& out, int threads,
         bool render, bool resume, bool force, bool quiet) {
        StudyRef r = study_ref(study, overrides);
        const fs::path dir = out_dir(r, out, "");
        RunArgs a = args_for<RunArgs>(r, dir, render, force, quiet);
        a.threads = threads;
        a.resume = resume;
        a.argv = {"python", "imrobust.run"};
        return results_of_command("run", dir, [&](const std::atomic<bool>* stop) { return run_command(a, stop); });
      },
      py::arg("study") = py::none(), py::arg("overrides") = std::vector<std::string>{}, py::arg("out") = py::none(),
      py::arg("threads") = 0, py::arg("render") = false, py::arg("resume") = false, py::arg("force") = false,
      py::arg("quiet") = true,
      "imrobust run in-process: the map of every observer over the grid. Writes the CLI's directory (default "
      "out/<name>) and returns its CSVs as dicts of columns (map, observers, samples, instances), 'manifest' "
      "and 'dir'.");

  m.def(
      "simulate",
      [](const py::object& study, double speed, double torque, std::optional<int> sample,
         const std::vector<std::string>& overrides, const py::object& out, bool render, bool force, bool quiet) {
        StudyRef r = study_ref(study, overrides);
        const fs::path dir = out_dir(r, out, "simulate");
        SimulateArgs a = args_for<SimulateArgs>(r, dir, render, force, quiet);
        a.speed = speed;
        a.torque = torque;
        a.sample = sample;
        return results_of_command("simulate", dir,
                                  [&](const std::atomic<bool>* stop) { return simulate_command(a, stop); });
      },
      py::arg("study"), py::arg("speed"), py::arg("torque"), py::arg("sample") = py::none(),
      py::arg("overrides") = std::vector<std::string>{}, py::arg("out") = py::none(), py::arg("render") = false,
      py::arg("force") = false, py::arg("quiet") = true,
      "imrobust simulate in-process: one cell's time series (trace, instances), in the grid's units.");

  const auto linear = [](bool tolerance) {
    return [tolerance](const py::object& study, const std::vector<std::string>& overrides, const py::object& out,
                       int threads, bool render, bool force, bool quiet) {
      StudyRef r = study_ref(study, overrides);
      const fs::path dir = out_dir(r, out, tolerance ? "tolerance" : "linear");
      LinearizeArgs a = args_for<LinearizeArgs>(r, dir, render, force, quiet);
      a.threads = threads;
      a.tolerance = tolerance;
      a.argv = {"python", tolerance ? "imrobust.tolerance" : "imrobust.linearize"};
      return results_of_command(tolerance ? "tolerance" : "linearize", dir,
                                [&](const std::atomic<bool>* stop) { return linearize_command(a, stop); });
    };
  };
  m.def("linearize", linear(false), py::arg("study") = py::none(), py::arg("overrides") = std::vector<std::string>{},
        py::arg("out") = py::none(), py::arg("threads") = 0, py::arg("render") = false, py::arg("force") = false,
        py::arg("quiet") = true,
        "imrobust linearize in-process: the closed-loop linearization over the grid (linear_map, spectra, ...).");
  m.def("tolerance", linear(true), py::arg("study") = py::none(), py::arg("overrides") = std::vector<std::string>{},
        py::arg("out") = py::none(), py::arg("threads") = 0, py::arg("render") = false, py::arg("force") = false,
        py::arg("quiet") = true,
        "imrobust tolerance in-process: how far each error may go per cell (tolerance, tolerance_mc, sensitivity).");

  m.def("format_number", &number_text, py::arg("x"),
        "A number as the engine writes it in its CSVs (shortest round trip; 0 never '-0').");
}
