// A fresh directory under the system temp dir, removed with everything in it on destruction,
// and a file's bytes.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

namespace clearcert::sumo::testing {

struct TempDir {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() /
      ("clearcert-sumo-" + std::to_string(getpid()) + "-" + std::to_string(std::random_device{}()));
  TempDir() { std::filesystem::create_directories(path); }
  ~TempDir() { std::filesystem::remove_all(path); }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
};

inline std::string bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream o;
  o << in.rdbuf();
  return o.str();
}

}  // namespace clearcert::sumo::testing
