// What the subcommands' options share: checks CLI11 does not make itself.
#pragma once

#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdint>
#include <filesystem>
#include <initializer_list>
#include <limits>
#include <stdexcept>
#include <string>
#include <system_error>
#include <utility>

#include "clearcert/error.hpp"
#include "clearcert/replay/data_source.hpp"
#include "clearcert/replay/tracks.hpp"

namespace clearcert::cli {

// CLI11 reads "-1" into an unsigned option as 2^64 − 1 (strtoull wraps it), and its own range
// checks print their bounds as 300-digit numbers: an unsigned option takes this check, digits
// only and a value in [min, max].
inline CLI::Validator whole_number(std::uint64_t min = 0,
                                   std::uint64_t max = std::numeric_limits<std::uint64_t>::max()) {
  return CLI::Validator(
      [min, max](std::string& text) -> std::string {
        std::uint64_t value = 0;
        const char* end = text.data() + text.size();
        const auto [ptr, ec] = std::from_chars(text.data(), end, value);
        const bool digits = !text.empty() && ptr == end && ec != std::errc::invalid_argument;
        // Too large first: from_chars leaves `value` at 0 on overflow.
        if (digits && (ec == std::errc::result_out_of_range || value > max)) {
          return "must be at most " + std::to_string(max) + ", got " + text;
        }
        if (!digits || value < min) {
          return (min == 0 ? std::string("must be a non-negative integer")
                           : "must be a whole number of at least " + std::to_string(min)) +
                 ", got '" + text + "'";
        }
        return {};
      },
      "");
}

// --data must be a directory that holds track files; said before anything runs, naming the
// option. The loader's own error for a directory it cannot read (TrackFileError, exit 1) is
// right for a library caller, but here the directory is what the user typed: a usage error.
inline void check_data_dir(const std::filesystem::path& data) {
  std::error_code ec;
  const auto status = std::filesystem::status(data, ec);
  require(std::filesystem::exists(status), "--data", data.string() + " does not exist");
  require(std::filesystem::is_directory(status), "--data", data.string() + " is not a directory");
  try {
    replay::find_track_files(data);
  } catch (const replay::TrackFileError& e) {
    throw InvalidArgument("--data", std::string(e.file()).append(" ").append(e.reason()));
  }
}

// Runs `load`, which reads the recordings of `data`; a recording that cannot be read in a world
// of `clearcert simulate` was most likely damaged after it was made, and the error says how to
// make it again (exit 1 as any loader error).
template <class Load>
void loading_recordings(const std::filesystem::path& data, Load load) {
  try {
    load();
  } catch (const replay::TrackFileError& e) {
    bool simulated = false;
    try {
      simulated = replay::describe_data(data).simulated();
    } catch (const std::exception&) {
      throw e;  // world.json's own error is the other one to fix
    }
    if (!simulated) throw;
    throw std::runtime_error(std::string(e.what()).append(
        "; this is a world of `clearcert simulate`: run `clearcert simulate --out WORLD` "
        "again with its options (world.json lists them), which makes a damaged world anew, "
        "or delete the world's directory (the main job's is build/release/world)"));
  }
}

// Runs `validate`; an error of a setting that an option given on the command line set is named
// by that option (`--splits`, not `repeated_splits`), which is what the user typed.
template <typename Validate>
void naming_options(const CLI::App& cmd,
                    std::initializer_list<std::pair<const char*, const char*>> settings,
                    Validate validate) {
  try {
    validate();
  } catch (const InvalidArgument& e) {
    for (const auto& [setting, option] : settings) {
      if (e.field() == setting && cmd.count(option) > 0) throw InvalidArgument(option, e.reason());
    }
    throw;
  }
}

// "2 threads", "all cores": how a summary says what --threads (or the config file) chose.
inline std::string threads_name(std::size_t threads) {
  return threads == 0 ? "all cores"
                      : std::to_string(threads) + (threads == 1 ? " thread" : " threads");
}

}  // namespace clearcert::cli
