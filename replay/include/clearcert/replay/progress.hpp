// A one-line progress bar on stderr for long replays. It draws only when enabled and stderr
// is a terminal, so logs and pipes stay clean; it redraws at most when the percentage changes.
#pragma once

#include <chrono>
#include <cstddef>
#include <string>

namespace clearcert::replay {

class ProgressBar {
 public:
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();  // ends the line if anything was drawn
  void update(std::size_t done, std::size_t total);

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  int last_percent_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace clearcert::replay
