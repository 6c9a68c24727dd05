// Shared helpers of the replay tests: where the traffic is, and a temporary directory that is
// removed when the test ends.
//
// Two sources of traffic. Recorded INTERACTION data is read from $CLEARCERT_DATA_DIR (default:
// ../shared/data beside the checkout); a user's machine has none, so tests of it skip, saying
// why. The SUMO world is made at test time by the CTest fixture `sumo_world` (`clearcert
// simulate`, 8 min per site in 4 min recordings: 6 recordings, 48 sessions), so every test
// that only needs traffic runs everywhere.
#pragma once

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace clearcert::replay::testing {

enum class Traffic { kRecorded, kSumo };

// $CLEARCERT_DATA_DIR/interaction, or the compiled-in default.
std::filesystem::path interaction_dir();
// Whether interaction_dir() holds recordings.
bool have_recordings();
// The world the `sumo_world` fixture writes.
std::filesystem::path sumo_world_dir();

// The root directory of a source, and "SITE/FILE" ids of a few of its recordings (the first n).
std::filesystem::path traffic_root(Traffic traffic);
std::vector<std::string> few_recordings(Traffic traffic, std::size_t n = 6);
// One recording with ≥ 5 complete sessions (FT 001 of the recordings, the roundabout's first).
std::filesystem::path sample_recording(Traffic traffic);

// Skips the calling test, saying why, when there is no recorded data.
#define CLEARCERT_SKIP_WITHOUT_RECORDINGS()                       \
  if (!::clearcert::replay::testing::have_recordings())           \
  GTEST_SKIP() << "no recorded INTERACTION data at "              \
               << ::clearcert::replay::testing::interaction_dir() \
               << " (set CLEARCERT_DATA_DIR to a copy of the dataset to run this test)"

// A test parametrized by the traffic source; tests of recorded data skip without recordings.
class TrafficTest : public ::testing::TestWithParam<Traffic> {
 protected:
  void SetUp() override;
};
std::string traffic_name(const ::testing::TestParamInfo<Traffic>& info);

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

// A data directory of symlinks (not copies) to a few recordings, "SITE/FILE" each (and to the
// world's world.json for simulated traffic).
std::filesystem::path link_recordings(const TempDir& dir, const std::vector<std::string>& ids,
                                      Traffic traffic = Traffic::kRecorded);

// A synthetic track file (header + rows) of `vehicles` cars logged at frames 1…frames
// (timestamp 100 ms · frame), driving side by side along +x at `speed` m/s, 3.5 m apart: every
// one moves and has a neighbour within the eligibility radius at every frame.
std::string moving_vehicles_csv(std::int64_t frames, std::size_t vehicles, double speed);

}  // namespace clearcert::replay::testing
