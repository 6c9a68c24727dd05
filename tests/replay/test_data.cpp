#include "test_data.hpp"

#include <unistd.h>
#include <zlib.h>

#include <fstream>
#include <random>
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

}  // namespace clearcert::replay::testing
