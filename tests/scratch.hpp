// Scratch files for the tests: per-process names under gtest's TempDir (ctest runs each case in
// its own process, two at a time, so fixed names would collide) and reading a file back.
#pragma once

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace trg_test {

/// A scratch path of this test process: TempDir/trg_PREFIX_PID_NAME (ctest runs cases in parallel
/// processes, so names never collide).
inline std::string scratch(const std::string& prefix, const std::string& name) {
  return (std::filesystem::path(::testing::TempDir()) /
          ("trg_" + prefix + "_" + std::to_string(::getpid()) + "_" + name)).string();
}

/// scratch(prefix, name) as a fresh, empty folder.
inline std::string fresh_folder(const std::string& prefix, const std::string& name) {
  const std::string d = scratch(prefix, name);
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

/// The whole file (empty when it cannot be read).
inline std::string slurp(const std::string& f) {
  std::ifstream in(f, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace trg_test
