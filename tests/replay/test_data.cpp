#include "test_data.hpp"

#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstdlib>
#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

#include "clearcert/replay/tracks.hpp"

namespace clearcert::replay::testing {

std::filesystem::path interaction_dir() {
  const char* env = std::getenv("CLEARCERT_DATA_DIR");
  return std::filesystem::path(env && *env ? env : CLEARCERT_DATA_DIR) / "interaction";
}

bool have_recordings() {
  std::error_code ec;
  return std::filesystem::is_directory(interaction_dir(), ec) &&
         !std::filesystem::is_empty(interaction_dir(), ec);
}

std::filesystem::path sumo_world_dir() { return CLEARCERT_SUMO_WORLD; }

std::filesystem::path traffic_root(Traffic traffic) {
  return traffic == Traffic::kRecorded ? interaction_dir() : sumo_world_dir();
}

std::vector<std::string> few_recordings(Traffic traffic, std::size_t n) {
  std::vector<std::string> ids;
  if (traffic == Traffic::kRecorded) {
    // Six short recordings of four sites: 27 complete sessions.
    ids = {"DR_USA_Roundabout_SR/vehicle_tracks_004.csv.gz",
           "DR_USA_Roundabout_SR/vehicle_tracks_009.csv.gz",
           "DR_USA_Intersection_GL/vehicle_tracks_031.csv.gz",
           "DR_USA_Roundabout_FT/vehicle_tracks_013.csv.gz",
           "DR_USA_Roundabout_FT/vehicle_tracks_001.csv.gz",
           "DR_USA_Intersection_EP0/vehicle_tracks_007.csv.gz"};
  } else {
    for (const auto& file : find_track_files(sumo_world_dir())) {
      ids.push_back(file.parent_path().filename().string() + "/" + file.filename().string());
    }
  }
  if (ids.size() > n) ids.resize(n);
  return ids;
}

std::filesystem::path sample_recording(Traffic traffic) {
  return traffic == Traffic::kRecorded
             ? interaction_dir() / "DR_USA_Roundabout_FT" / "vehicle_tracks_001.csv.gz"
             : sumo_world_dir() / "SUMO_Roundabout" / "vehicle_tracks_000.csv.gz";
}

void TrafficTest::SetUp() {
  if (GetParam() == Traffic::kRecorded) CLEARCERT_SKIP_WITHOUT_RECORDINGS();
  if (GetParam() == Traffic::kSumo && !std::filesystem::exists(sumo_world_dir() / "world.json")) {
    FAIL() << "no SUMO world at " << sumo_world_dir()
           << ": run the tests with ctest (its fixture sumo_world makes it)";
  }
}

std::string traffic_name(const ::testing::TestParamInfo<Traffic>& info) {
  return info.param == Traffic::kRecorded ? "Recorded" : "Sumo";
}

TempDir::TempDir() {
  std::random_device rd;
  path_ = std::filesystem::temp_directory_path() /
          ("clearcert-replay-" + std::to_string(getpid()) + "-" + std::to_string(rd()));
  std::filesystem::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path TempDir::write(const std::string& relative, const std::string& text,
                                     bool gzip) const {
  const auto file = path_ / relative;
  std::filesystem::create_directories(file.parent_path());
  if (gzip) {
    gzFile f = gzopen(file.c_str(), "wb");
    if (!f) throw std::runtime_error("cannot write " + file.string());
    gzwrite(f, text.data(), static_cast<unsigned>(text.size()));
    gzclose(f);
  } else {
    std::ofstream(file, std::ios::binary) << text;
  }
  return file;
}

std::filesystem::path link_recordings(const TempDir& dir, const std::vector<std::string>& ids,
                                      Traffic traffic) {
  const auto root = dir.path() / "interaction";
  for (const auto& id : ids) {
    const auto target = traffic_root(traffic) / id;
    const auto link = root / id;
    std::filesystem::create_directories(link.parent_path());
    std::filesystem::create_symlink(target, link);
  }
  // A world's manifest too: the data is then known to be simulated, as the world itself.
  if (traffic == Traffic::kSumo) {
    std::filesystem::create_symlink(sumo_world_dir() / "world.json", root / "world.json");
  }
  return root;
}

std::string moving_vehicles_csv(std::int64_t frames, std::size_t vehicles, double speed) {
  std::ostringstream o;
  o << "track_id,frame_id,timestamp_ms,agent_type,x,y,vx,vy,psi_rad,length,width\n";
  for (std::size_t v = 0; v < vehicles; ++v) {
    for (std::int64_t f = 1; f <= frames; ++f) {
      o << v + 1 << ',' << f << ',' << 100 * f << ",car," << 6.0 * v + speed * 0.1 * f << ','
        << 3.5 * v << ',' << speed << ",0,0,4.5,1.8\n";
    }
  }
  return o.str();
}

}  // namespace clearcert::replay::testing
