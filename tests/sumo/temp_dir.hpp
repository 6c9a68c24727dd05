// A fresh directory under the system temp dir, removed with everything in it on destruction.
#pragma once

#include <unistd.h>

#include <filesystem>
#include <random>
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

}  // namespace clearcert::sumo::testing
