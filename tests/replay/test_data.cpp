#include "test_data.hpp"

#include <unistd.h>
#include <zlib.h>

#include <fstream>
#include <random>
#include <sstream>
#include <stdexcept>

namespace clearcert::replay::testing {

std::filesystem::path interaction_dir() {
  return std::filesystem::path(CLEARCERT_DATA_DIR) / "interaction";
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

std::filesystem::path link_recordings(const TempDir& dir, const std::vector<std::string>& ids) {
  const auto root = dir.path() / "interaction";
  for (const auto& id : ids) {
    const auto target = interaction_dir() / id;
    const auto link = root / id;
    std::filesystem::create_directories(link.parent_path());
    std::filesystem::create_symlink(target, link);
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
