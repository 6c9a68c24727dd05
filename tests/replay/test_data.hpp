// Shared helpers of the replay tests: where the recorded data is, and a temporary directory
// that is removed when the test ends.
#pragma once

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

}  // namespace clearcert::replay::testing
