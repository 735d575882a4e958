// imrobust linearize: the linearized stability map (linear_map.csv) over the
// study's grid and the spectra of its sweeps (spectra.csv), from
// kernels/linear.h, one cell per task, each task a record of
// DIR/linear.jsonl, the files written from the records in a fixed order.
// imrobust tolerance: the same machinery over [tolerance]'s tasks
// (tolerance.csv, engine/tolerance.h).
#pragma once

#include <filesystem>
#include <string>
#include <vector>

namespace imr::engine {

// The durable records of imrobust linearize and of imrobust tolerance (the
// same machinery, one task per record).
inline constexpr const char* kLinearRecordsFile = "linear.jsonl";
inline constexpr const char* kToleranceRecordsFile = "tolerance.jsonl";

// The columns of linear_map.csv and spectra.csv (the first ones are the contract's).
const std::vector<std::string>& linear_map_columns();
const std::vector<std::string>& spectra_columns();
// Appended to linear_map.csv with linear.monte_carlo.
const std::vector<std::string>& linear_mc_columns();
// adaptation_tf.csv ([[linear.tf]]) and estimation_error.csv ([[linear.mismatch]]).
const std::vector<std::string>& adaptation_tf_columns();
const std::vector<std::string>& estimation_error_columns();

}  // namespace imr::engine
