// `mpirun -np N imrobust run STUDY`: rank r computes the cells of shard
// r+1/N (TBB inside the rank; a refined study, adaptive.coarse, level by
// level, each level's cells dealt out by rank 0) and sends each finished
// cell's record to rank 0, which appends it to DIR/cells.jsonl and, at the
// end, writes the files:
// the same records as a single process, so the same bytes. Only the main
// thread of a rank calls MPI (MPI_THREAD_FUNNELED); the cells run in a
// second thread.
#include "engine/cmd/mpi_run.h"

#include <mpi.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <iostream>
#include <mutex>
#include <optional>
#include <thread>

#include "engine/cmd/run_plan.h"
#include "engine/study.h"

namespace imr::engine {

namespace {

constexpr int kTagRecord = 1, kTagDone = 2;

void bcast_string(std::string& s, int root) {
  unsigned long long n = s.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, root, MPI_COMM_WORLD);
  s.resize(n);
  MPI_Bcast(s.data(), int(n), MPI_CHAR, root, MPI_COMM_WORLD);
}

// Every rank's verdict, so all go on or all stop.
bool all_ok(bool ok) {
  int mine = ok ? 1 : 0, all = 0;
  MPI_Allreduce(&mine, &all, 1, MPI_INT, MPI_MIN, MPI_COMM_WORLD);
  return all == 1;
}

// Records made by this rank's workers, waiting for the main thread.
struct Outbox {
  std::mutex m;
  std::condition_variable cv;
  std::deque<std::string> lines;
  bool finished = false;
};

// One round of the ranks: each computes `todo` (its own cells) and rank 0
// appends every rank's records to `writer`. On rank 0, `stats` are summed
// over the ranks; `failed`: some rank failed.
struct Collected {
  RunStats stats;
  bool failed = false;
  std::string failure;
};

Collected compute_and_collect(const RunPlan& p, const std::vector<std::size_t>& todo, const RunOptions& opt, int rank,
                              int size, RecordWriter* writer) {
  Collected out;
  RunStats stats;
  std::string& failure = out.failure;
  std::string recv_failure;
  // Over all ranks: cells done, steps executed, interrupted, (failed), lane-steps run and live.
  long long totals[7] = {0, 0, 0, 0, 0, 0, 0};
  bool& failed = out.failed;
  if (rank == 0) {
    std::atomic<bool> finished{false};
    std::thread worker([&] {
      try {
        if (writer)
          stats = run_cells(p.st, p.cells, p.samples, todo, opt, [&](const CellResults& r) {
            writer->append(cell_record(p.st, p.shape.study_id, p.cells[r.cell], p.samples, r));
          });
      } catch (const std::exception& e) {
        failure = e.what();
      }
      finished = true;
    });
    int ranks_done = 0;
    while (ranks_done < size - 1 || !finished) {
      int flag = 0;
      MPI_Status st;
      MPI_Iprobe(MPI_ANY_SOURCE, MPI_ANY_TAG, MPI_COMM_WORLD, &flag, &st);
      if (!flag) {
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        continue;
      }
      if (st.MPI_TAG == kTagRecord) {
        int n = 0;
        MPI_Get_count(&st, MPI_CHAR, &n);
        std::string line(std::size_t(n), '\0');
        MPI_Recv(line.data(), n, MPI_CHAR, st.MPI_SOURCE, kTagRecord, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        try {
          if (writer) writer->append(line);
        } catch (const std::exception& e) {
          recv_failure = e.what();  // the worker thread owns `failure`
        }
      } else {
        long long theirs[7];
        MPI_Recv(theirs, 7, MPI_LONG_LONG, st.MPI_SOURCE, kTagDone, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
        for (int k = 0; k < 7; ++k) totals[k] += theirs[k];
        failed = failed || theirs[3] != 0;
        ++ranks_done;
      }
    }
    worker.join();
    if (failure.empty()) failure = recv_failure;
    try {
      if (writer) writer->sync();
    } catch (const std::exception& e) {
      if (failure.empty()) failure = e.what();
    }
    stats.cells_done += std::size_t(totals[0]);
    stats.steps_executed += totals[1];
    stats.lane_steps_run += totals[4];
    stats.lane_steps_live += totals[5];
    stats.instances_computed += totals[6];
    stats.interrupted = stats.interrupted || totals[2] > 0;
  } else {
    Outbox box;
    std::thread worker([&] {
      try {
        stats = run_cells(p.st, p.cells, p.samples, todo, opt, [&](const CellResults& r) {
          std::string line = cell_record(p.st, p.shape.study_id, p.cells[r.cell], p.samples, r);
          std::lock_guard lock(box.m);
          box.lines.push_back(std::move(line));
          box.cv.notify_one();
        });
      } catch (const std::exception& e) {
        failure = e.what();
      }
      std::lock_guard lock(box.m);
      box.finished = true;
      box.cv.notify_one();
    });
    for (bool last = false; !last;) {
      std::deque<std::string> lines;
      {
        std::unique_lock lock(box.m);
        box.cv.wait(lock, [&] { return !box.lines.empty() || box.finished; });
        lines.swap(box.lines);
        last = box.finished;  // every line was queued before this
      }
      for (std::string& l : lines)
        MPI_Send(l.data(), int(l.size()), MPI_CHAR, 0, kTagRecord, MPI_COMM_WORLD);
    }
    worker.join();
    if (!failure.empty()) std::cerr << "imrobust: rank " << rank << ": error: " << failure << "\n";
    long long mine[7] = {(long long)stats.cells_done, stats.steps_executed, stats.interrupted ? 1 : 0,
                         failure.empty() ? 0 : 1, stats.lane_steps_run, stats.lane_steps_live,
                         stats.instances_computed};
    MPI_Send(mine, 7, MPI_LONG_LONG, 0, kTagDone, MPI_COMM_WORLD);
  }
  out.stats = stats;
  return out;
}

}  // namespace

int mpi_init(int* argc, char*** argv, int* rank, int* size) {
  int provided = 0;
  if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) return -1;
  MPI_Comm_rank(MPI_COMM_WORLD, rank);
  MPI_Comm_size(MPI_COMM_WORLD, size);
  return provided >= MPI_THREAD_FUNNELED ? 0 : -1;
}

void mpi_finalize() { MPI_Finalize(); }

int mpi_run_command(const RunArgs& a, const std::atomic<bool>* stop, int rank, int size) {
  RunPlan p;
  int status = -1;  // -1: go on
  if (rank == 0) {
    if (!a.shard.empty()) {
      std::cerr << "imrobust: --shard and mpirun do not combine: the ranks share the cells already\n";
      status = kExitBadInput;
    } else {
      try {
        if (const std::optional<int> refused = plan_run(a, p)) status = *refused;
      } catch (const std::exception& e) {
        std::cerr << "imrobust: error: " << e.what() << "\n";
        status = kExitFailure;
      }
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
  if (status >= 0) return status;

  // The other ranks load the study rank 0 loaded, from its text (their
  // nodes need not see the file), and must agree on its id: one build.
  std::string text = p.src.text, path = p.src.path, sets = nlohmann::json(p.src.sets).dump(), id;
  if (rank == 0) id = study_id(p.st);
  bcast_string(text, 0);
  bcast_string(path, 0);
  bcast_string(sets, 0);
  bcast_string(id, 0);
  std::vector<char> recorded = p.recorded;
  unsigned long long n_cells = recorded.size();
  MPI_Bcast(&n_cells, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
  recorded.resize(n_cells);
  MPI_Bcast(recorded.data(), int(n_cells), MPI_CHAR, 0, MPI_COMM_WORLD);
  bool ok = true;
  if (rank != 0) {
    try {
      p.src = {path, nlohmann::json::parse(sets).get<std::vector<std::string>>(), text};
      p.st = load_study(p.src.path, p.src.sets, p.src.text);
      p.cells = make_cells(p.st);
      p.samples = draw_samples(p.st);
      p.recorded = recorded;
      p.shape = record_shape(p.st);
      if (p.shape.study_id != id) {
        std::cerr << "imrobust: rank " << rank << " runs another build of imrobust (study id " << p.shape.study_id
                  << ", rank 0 has " << id << ")\n";
        ok = false;
      }
    } catch (const std::exception& e) {
      std::cerr << "imrobust: rank " << rank << ": " << e.what() << "\n";
      ok = false;
    }
  }
  if (!all_ok(ok)) return kExitFailure;

  const auto t0 = std::chrono::steady_clock::now();
  RunOptions opt;
  opt.threads = a.threads;
  opt.quiet = a.quiet || rank != 0;
  opt.stop = stop;
  std::optional<RecordWriter> writer;
  std::string failure;
  if (rank == 0) {
    try {
      writer.emplace(p.dir / kRecordsFile, header_line(p.st, p.src, p.shard), p.keep);
    } catch (const std::exception& e) {
      failure = e.what();
    }
  }
  RunStats stats;
  bool failed = false;
  const auto collect = [&](const std::vector<std::size_t>& todo) {
    Collected c = compute_and_collect(p, todo, opt, rank, size, writer ? &*writer : nullptr);
    add_run_stats(stats, c.stats);
    failed = failed || c.failed;
    if (failure.empty()) failure = c.failure;
  };
  if (p.st.adaptive.coarse == 0) {
    collect(cells_to_compute(p, Shard{rank + 1, size}));
  } else {
    // Level by level: rank 0 decides each level's cells from the records and
    // sends them out (go = 0 ends it); rank r takes every size-th of them,
    // from the r-th.
    const auto level = [&](long long go, std::vector<unsigned long long> cells, const std::string& label) {
      MPI_Bcast(&go, 1, MPI_LONG_LONG, 0, MPI_COMM_WORLD);
      if (!go) return false;
      unsigned long long n = cells.size();
      MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
      cells.resize(n);
      MPI_Bcast(cells.data(), int(n), MPI_UNSIGNED_LONG_LONG, 0, MPI_COMM_WORLD);
      std::vector<std::size_t> mine;
      for (std::size_t k = std::size_t(rank); k < cells.size(); k += std::size_t(size)) mine.push_back(cells[k]);
      opt.progress_label = label;
      collect(mine);
      return true;
    };
    if (rank == 0) {
      refine_levels(p, [&](const std::string& label, const std::vector<std::size_t>& cells) {
        level(1, {cells.begin(), cells.end()}, label);
        return failure.empty() && !failed && !stats.interrupted;
      });
      level(0, {}, "");
    } else {
      while (level(0, {}, "")) {
      }
    }
  }

  if (rank == 0) {
    if (!failure.empty()) std::cerr << "imrobust: error: " << failure << "\n";
    if (!failure.empty() || failed) {
      status = kExitFailure;
    } else {
      RunStats all = stats;
      all.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      try {
        status = finish_run(a, p, all, {{"mpi_ranks", size}, {"threads_per_rank", stats.threads}},
                            "mpirun -np " + std::to_string(size));
      } catch (const std::exception& e) {
        std::cerr << "imrobust: error: " << e.what() << "\n";
        status = kExitFailure;
      }
    }
  }
  MPI_Bcast(&status, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return status;
}

}  // namespace imr::engine
