// What the end-to-end tests of the `trg` command share: run the built binary (TRG_CLI) with
// arguments through the shell, capture stdout + stderr and the exit code; read files back.
#pragma once

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "scratch.hpp"

namespace trg_test {

struct CliRun {
  int code = -1;
  std::string out;  // stdout and stderr
};

/// Runs a shell command line with stderr joined to stdout; code -1 when it did not exit.
inline CliRun run_shell(const std::string& line) {
  const std::string cmd = line + " 2>&1";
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

/// Runs `TRG_CLI args` (args as a shell would split them).
inline CliRun trg(const std::string& args) { return run_shell(std::string(TRG_CLI) + " " + args); }

/// Runs a shell command line in which $TRG is the trg command.
inline CliRun shell(const std::string& line) { return run_shell("TRG='" + std::string(TRG_CLI) + "'; " + line); }

/// The bundled olinda terrain, the maps most CLI tests plan on.
inline const std::string kOlinda = std::string(TRG_DATA_DIR) + "/olinda_50m.tif";

inline bool has(const CliRun& r, const std::string& s) { return r.out.find(s) != std::string::npos; }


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
