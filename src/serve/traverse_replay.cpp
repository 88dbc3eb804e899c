// Reading and checking a `trg traverse --out` directory for the viewer's replay (see
// traverse_replay.hpp). The files are opened without blocking (a FIFO in their place is refused,
// not waited on), their sizes checked before they are read, and each CSV field parsed with
// std::from_chars (no locale, no leading spaces or '+', nothing after the number).
#include "serve/traverse_replay.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <set>
#include <string_view>

#include "serve/http_rules.hpp"

namespace trg::serve {

using nlohmann::json;
namespace fs = std::filesystem;

std::string read_bounded(const std::string& who, const fs::path& file, std::uintmax_t max_bytes, const std::string& hint) {
  const std::string name = file.string();
  const int fd = ::open(name.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw TraverseError(who + ": cannot read " + name + ": " + std::strerror(errno) + " (" + hint + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw TraverseError(who + ": " + name + " is not a regular file");
  }
  if (static_cast<std::uintmax_t>(st.st_size) > max_bytes) {
    ::close(fd);
    throw TraverseError(who + ": " + name + " is " + std::to_string(st.st_size) + " bytes, more than the " +
                        std::to_string(max_bytes) + " allowed");
  }
  std::string text(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t got = 0;
  while (got < text.size()) {
    const ssize_t n = ::read(fd, text.data() + got, text.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    got += static_cast<std::size_t>(n);
  }
  ::close(fd);
  text.resize(got);  // a file that shrank while read: what was there (it is checked anyway)
  return text;
}

namespace {

/// Every number in v finite (nlohmann gives +-inf for a literal like 1e999); `where` names v.
void check_finite(const json& v, const std::string& where, const std::string& file) {
  if (v.is_number_float() && !std::isfinite(v.get<double>()))
    throw TraverseError("traverse: " + file + ": " + where + " is not a finite number");
  if (v.is_object())
    for (auto it = v.begin(); it != v.end(); ++it) check_finite(it.value(), where + "." + rules::excerpt(it.key()), file);
  if (v.is_array())
    for (std::size_t k = 0; k < v.size(); ++k) check_finite(v[k], where + "[" + std::to_string(k) + "]", file);
}

bool ends_with(std::string_view s, std::string_view tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

/// A CSV column name: 1..64 bytes of [A-Za-z0-9_.-].
bool good_column(std::string_view c) {
  if (c.empty() || c.size() > 64) return false;
  return std::all_of(c.begin(), c.end(), [](char ch) {
    return (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || (ch >= '0' && ch <= '9') || ch == '_' || ch == '.' || ch == '-';
  });
}

const char* const kRequired[] = {"t", "x", "y", "z", "roll_deg", "pitch_deg", "yaw_deg"};

}  // namespace

NumericCsv read_numeric_csv(std::string_view text, const std::string& where, std::size_t max_rows, std::size_t max_columns,
                            const std::function<void(const std::vector<std::string>&)>& check_header,
                            const CsvRowCheck& check_row) {
  NumericCsv r;
  std::string_view rest(text);
  std::size_t line_no = 0;
  // the next line without its end (\n or \r\n); false at the end of the text
  const auto next_line = [&](std::string_view& line) {
    if (rest.empty()) return false;
    const std::size_t nl = rest.find('\n');
    line = rest.substr(0, nl);
    rest = nl == std::string_view::npos ? std::string_view() : rest.substr(nl + 1);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    ++line_no;
    return true;
  };
  const auto at = [&](std::size_t line) { return where + " line " + std::to_string(line); };
  std::string_view line;
  if (!next_line(line) || line.empty()) throw TraverseError(where + " is empty (no header line)");
  for (std::size_t a = 0;;) {
    const std::size_t b = line.find(',', a);
    const std::string_view name = line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a);
    if (r.columns.size() >= max_columns) throw TraverseError(at(1) + ": more than " + std::to_string(max_columns) + " columns");
    if (!good_column(name))
      throw TraverseError(at(1) + ": column " + std::to_string(r.columns.size() + 1) + " name '" + rules::excerpt(name) +
                          "' is not 1 to 64 of [A-Za-z0-9_.-]");
    r.columns.emplace_back(name);
    if (b == std::string_view::npos) break;
    a = b + 1;
  }
  const std::set<std::string> unique(r.columns.begin(), r.columns.end());
  if (unique.size() != r.columns.size()) throw TraverseError(at(1) + ": a column name appears twice");
  if (check_header) check_header(r.columns);
  const std::size_t ncol = r.columns.size();
  std::vector<std::string_view> fields;
  while (next_line(line)) {
    if (line.empty() && rest.empty()) break;  // the file's last newline
    if (line.empty()) throw TraverseError(at(line_no) + ": an empty line");
    if (r.rows() >= max_rows) throw TraverseError(at(line_no) + ": more than " + std::to_string(max_rows) + " rows");
    fields.clear();
    for (std::size_t a = 0;;) {
      const std::size_t b = line.find(',', a);
      const std::string_view f = line.substr(a, b == std::string_view::npos ? std::string_view::npos : b - a);
      if (fields.size() >= ncol) throw TraverseError(at(line_no) + ": more fields than the header's " + std::to_string(ncol));
      double v = 0;
      const auto [end, err] = std::from_chars(f.data(), f.data() + f.size(), v);
      if (f.empty() || err != std::errc() || end != f.data() + f.size() || !std::isfinite(v))
        throw TraverseError(at(line_no) + ", column " + r.columns[fields.size()] + ": '" + rules::excerpt(f) + "' is not a finite number");
      r.values.push_back(v);
      fields.push_back(f);
      if (b == std::string_view::npos) break;
      a = b + 1;
    }
    if (fields.size() != ncol)
      throw TraverseError(at(line_no) + ": " + std::to_string(fields.size()) + " fields, the header has " + std::to_string(ncol));
    if (check_row) check_row(line_no, r.rows() - 1, r.columns, r.values.data() + (r.rows() - 1) * ncol, fields);
  }
  if (r.rows() == 0) throw TraverseError(where + " has a header but no samples");
  return r;
}

TraverseReplay load_traverse(const std::string& dir, const TraverseLimits& lim) {
  TraverseReplay r;
  r.dir = dir;
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw TraverseError("traverse: '" + dir + "' is not a directory (give the --out directory of trg traverse)");
  const fs::path run_file = fs::path(dir) / "run.json", csv_file = fs::path(dir) / "trajectory.csv";
  const std::string run_name = run_file.string(), csv_name = csv_file.string();

  // ---- run.json
  {
    const std::string text = read_bounded("traverse", run_file, lim.max_run_bytes, "is it a trg traverse --out directory?");
    json doc;
    try {
      doc = rules::parse_json(text, 64);
    } catch (const rules::JsonError& e) {
      throw TraverseError("traverse: " + run_name + " is not valid JSON: " + e.what());
    }
    if (!doc.is_object()) throw TraverseError("traverse: " + run_name + " must hold a JSON object (the run's summary)");
    check_finite(doc, "field", run_name);
    if (!doc.contains("outcome") || !doc["outcome"].is_string())
      throw TraverseError("traverse: " + run_name + ": missing the string field 'outcome' (is it a trg traverse run?)");
    if (!doc.contains("path") || !doc["path"].is_array())
      throw TraverseError("traverse: " + run_name + ": missing the field 'path' (the planned path, [[x, y, z], ...])");
    const json& path = doc["path"];
    if (path.size() < 2 || path.size() > lim.max_path_points)
      throw TraverseError("traverse: " + run_name + ": 'path' has " + std::to_string(path.size()) + " points, expected 2 to " +
                          std::to_string(lim.max_path_points));
    r.path.reserve(path.size());
    for (std::size_t k = 0; k < path.size(); ++k) {
      const json& p = path[k];
      if (!p.is_array() || p.size() != 3 || !p[0].is_number() || !p[1].is_number() || !p[2].is_number())
        throw TraverseError("traverse: " + run_name + ": path[" + std::to_string(k) + "] must be [x, y, z] (three numbers), got " +
                            rules::excerpt_json(p));
      r.path.push_back({p[0].get<double>(), p[1].get<double>(), p[2].get<double>()});
    }
    doc.erase("path");
    r.run = std::move(doc);
  }

  // ---- trajectory.csv
  const std::string where = "traverse: " + csv_name;
  std::vector<bool> is_contact;
  const auto check_header = [&](const std::vector<std::string>& columns) {
    for (std::size_t k = 0; k < std::size(kRequired); ++k)
      if (k >= columns.size() || columns[k] != kRequired[k])
        throw TraverseError(where + " line 1: the header must start t,x,y,z,roll_deg,pitch_deg,yaw_deg (column " + std::to_string(k + 1) +
                            " is '" + (k < columns.size() ? rules::excerpt(columns[k]) : std::string()) +
                            "'): is it a trg traverse trajectory?");
    is_contact.assign(columns.size(), false);
    for (std::size_t k = 0; k < columns.size(); ++k) {
      const std::string& c = columns[k];
      if (!ends_with(c, "_x") || k + 3 >= columns.size()) continue;
      const std::string base = c.substr(0, c.size() - 2);
      if (columns[k + 1] == base + "_y" && columns[k + 2] == base + "_z" && columns[k + 3] == base + "_contact") {
        r.feet.push_back(base);
        is_contact[k + 3] = true;
        k += 3;
      }
    }
  };
  double t_before = 0.0;
  const auto check_row = [&](std::size_t line_no, std::size_t row, const std::vector<std::string>& columns, const double* v,
                             const std::vector<std::string_view>& fields) {
    for (std::size_t k = 0; k < columns.size(); ++k)
      if (is_contact[k] && v[k] != 0.0 && v[k] != 1.0)
        throw TraverseError(where + " line " + std::to_string(line_no) + ", column " + columns[k] +
                            ": a contact flag must be 0 or 1, got '" + rules::excerpt(fields[k]) + "'");
    if (row > 0 && v[0] < t_before)
      throw TraverseError(where + " line " + std::to_string(line_no) + ", column t: time goes back (" + rules::excerpt(fields[0]) +
                          " after " + std::to_string(t_before) + ")");
    t_before = v[0];
  };
  NumericCsv csv = read_numeric_csv(read_bounded("traverse", csv_file, lim.max_csv_bytes, "is it a trg traverse --out directory?"),
                                    where, lim.max_rows, lim.max_columns, check_header, check_row);
  r.columns = std::move(csv.columns);
  r.values = std::move(csv.values);
  return r;
}

std::string traverse_json(const TraverseReplay& r, std::size_t max_samples) {
  const std::size_t n = r.rows(), ncol = r.columns.size();
  max_samples = std::max<std::size_t>(2, max_samples);
  std::size_t stride = 1;
  if (n > max_samples) stride = (n - 1 + (max_samples - 1) - 1) / (max_samples - 1);  // rows 0, s, 2s, ... <= max - 1 of them, + the last
  json head = {{"dir", fs::path(r.dir).filename().string().empty() ? r.dir : fs::path(r.dir).filename().string()},
               {"run", r.run},
               {"columns", r.columns},
               {"feet", r.feet},
               {"rows_total", n},
               {"stride", stride}};
  json path = json::array();
  for (const Point3& p : r.path) path.push_back({p.x, p.y, p.z});
  head["path"] = std::move(path);
  std::string out = rules::dump(head);
  out.pop_back();
  out += ",\"samples\":[";
  char buf[32];
  std::size_t written = 0;
  const auto row = [&](std::size_t i) {
    out += written++ ? ",[" : "[";
    for (std::size_t k = 0; k < ncol; ++k) {
      const auto [end, err] = std::to_chars(buf, buf + sizeof buf, r.values[i * ncol + k]);  // shortest exact form
      if (k) out += ',';
      out.append(buf, err == std::errc() ? end : buf);
    }
    out += ']';
  };
  std::size_t i = 0;
  for (; i < n; i += stride) row(i);
  if ((n - 1) % stride) row(n - 1);
  out += "],\"samples_sent\":" + std::to_string(written) + "}";
  return out;
}

}  // namespace trg::serve
