// Shared helpers of the replay tests: where the recorded data is, and a temporary directory
// that is removed when the test ends.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearcert::replay::testing {

// CLEARCERT_DATA_DIR/interaction.
std::filesystem::path interaction_dir();

// A fresh directory under the system temp dir, removed on destruction.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  // Writes `text` to path()/relative (creating directories); gzip-compressed when `gzip`.
  std::filesystem::path write(const std::string& relative, const std::string& text,
                              bool gzip = false) const;

 private:
  std::filesystem::path path_;
};

// A data directory of symlinks (not copies) to a few real recordings, "SITE/FILE" each.
std::filesystem::path link_recordings(const TempDir& dir, const std::vector<std::string>& ids);

// A synthetic track file (header + rows) of `vehicles` cars logged at frames 1…frames
// (timestamp 100 ms · frame), driving side by side along +x at `speed` m/s, 3.5 m apart: every
// one moves and has a neighbour within the eligibility radius at every frame.
std::string moving_vehicles_csv(std::int64_t frames, std::size_t vehicles, double speed);

}  // namespace clearcert::replay::testing
