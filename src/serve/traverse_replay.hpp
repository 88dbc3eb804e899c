// trg serve --traverse DIR: a `trg traverse --out` directory (run.json, trajectory.csv) read and
// checked once at start, and served to the viewer as JSON (GET /api/traverse). Every byte of the
// two files is treated as hostile: sizes, rows and columns are bounded before the work they
// cause, every number must be finite, and an error names the file, the line and the column.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "trg/terrain.hpp"

namespace trg::serve {

/// A traverse directory that cannot be replayed: the message names the file (and line).
struct TraverseError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// The whole of the regular file `file` if it has at most max_bytes: opened without blocking (a
/// FIFO in its place is refused, not waited on), its size checked before it is read.
/// TraverseError "WHO: cannot read FILE: why (HINT)", "... is not a regular file" or "... is N
/// bytes, more than the M allowed" otherwise. Also for `trg serve --sim` (who "sim run").
std::string read_bounded(const std::string& who, const std::filesystem::path& file, std::uintmax_t max_bytes, const std::string& hint);

/// A CSV of numbers: a header of unique column names, then rows of as many numbers.
struct NumericCsv {
  std::vector<std::string> columns;
  std::vector<double> values;  ///< rows() x columns.size(), row-major
  std::size_t rows() const { return columns.empty() ? 0 : values.size() / columns.size(); }
};
/// Called for each row once it is read: its line number, row index, the columns, its values and
/// fields as written (for messages); throws TraverseError to refuse it.
using CsvRowCheck = std::function<void(std::size_t line, std::size_t row, const std::vector<std::string>& columns,
                                       const double* values, const std::vector<std::string_view>& fields)>;
/// Parses `text` (\n or \r\n lines, one final newline allowed): a header of at most max_columns
/// names of 1..64 [A-Za-z0-9_.-], unique; then at least one and at most max_rows rows of exactly
/// as many finite numbers (std::from_chars: no locale, no spaces or '+', nothing after the
/// number), no empty line. check_header is called after the header, before any row. TraverseError
/// "WHERE line N[, column C]: what" otherwise (`where` names the file, e.g. "traverse: DIR/x.csv").
NumericCsv read_numeric_csv(std::string_view text, const std::string& where, std::size_t max_rows, std::size_t max_columns,
                            const std::function<void(const std::vector<std::string>&)>& check_header = {},
                            const CsvRowCheck& check_row = {});

/// What a traverse directory may hold. The defaults are far beyond what `trg traverse` writes
/// (20 samples per simulated second: 1,000,000 rows are 14 hours).
struct TraverseLimits {
  std::uintmax_t max_run_bytes = 8u << 20;        ///< run.json
  std::uintmax_t max_csv_bytes = 256u << 20;      ///< trajectory.csv
  std::size_t max_rows = 1000000;                 ///< trajectory samples
  std::size_t max_columns = 128;                  ///< trajectory.csv columns (11 + 4 per foot)
  std::size_t max_path_points = 200000;           ///< run.json's planned path
};

/// A checked traverse run.
struct TraverseReplay {
  std::string dir;                   ///< as given
  nlohmann::json run;                ///< run.json without "path" (every number in it finite)
  std::vector<Point3> path;          ///< run.json's "path": the planned (smoothed) path, >= 2 points
  std::vector<std::string> columns;  ///< trajectory.csv's header
  std::vector<std::string> feet;     ///< foot / wheel names: columns NAME_x, NAME_y, NAME_z, NAME_contact
  std::vector<double> values;        ///< rows() x columns.size(), row-major; t non-decreasing
  std::size_t rows() const { return columns.empty() ? 0 : values.size() / columns.size(); }
};

/// Reads and checks DIR/run.json and DIR/trajectory.csv (see docs/viewer.md, "Traverse
/// replay"): regular files within the limits; run.json an object (nested at most 64 deep) with a
/// string "outcome" and a "path" of [x, y, z] points, every number finite; trajectory.csv with a
/// header that starts t,x,y,z,roll_deg,pitch_deg,yaw_deg, unique column names, then rows of as
/// many finite numbers, t non-decreasing, contacts 0 or 1, at least one row. TraverseError
/// naming the file, line and column otherwise.
TraverseReplay load_traverse(const std::string& dir, const TraverseLimits& limits = {});

/// At most this many samples in one /api/traverse answer (max_samples), and the default.
constexpr std::size_t kMaxTraverseSamples = 100000;
constexpr std::size_t kDefaultTraverseSamples = 20000;

/// The /api/traverse answer: {"dir", "run", "path", "columns", "feet", "rows_total", "stride",
/// "samples": [[...], ...]}: every stride-th row (stride the smallest that keeps at most
/// max_samples rows, 2 <= max_samples) and always the last one.
std::string traverse_json(const TraverseReplay& r, std::size_t max_samples);

}  // namespace trg::serve
