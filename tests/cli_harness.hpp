// What the end-to-end tests of the `trg` command share: run the built binary (TRG_CLI) with
// arguments through the shell, capture stdout + stderr and the exit code; read files back.
#pragma once

#include <sys/wait.h>

#include <array>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace trg_test {

struct CliRun {
  int code = -1;
  std::string out;  // stdout and stderr
};

/// Runs `TRG_CLI args 2>&1` (args as a shell would split them); code -1 when it did not exit.
inline CliRun trg(const std::string& args) {
  const std::string cmd = std::string(TRG_CLI) + " " + args + " 2>&1";
  CliRun r;
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  std::size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

inline bool has(const CliRun& r, const std::string& s) { return r.out.find(s) != std::string::npos; }

/// The whole file (empty when it cannot be read).
inline std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// The x,y rows of a path CSV (its header skipped).
inline std::vector<std::pair<double, double>> csv_xy(const std::string& file) {
  std::vector<std::pair<double, double>> v;
  std::ifstream in(file);
  std::string line;
  std::getline(in, line);
  double x, y;
  while (std::getline(in, line))
    if (std::sscanf(line.c_str(), "%lf,%lf", &x, &y) == 2) v.push_back({x, y});
  return v;
}

}  // namespace trg_test
