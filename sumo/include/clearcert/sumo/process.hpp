// Running the SUMO programs: argv in, exit status out, no shell in between.
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace clearcert::sumo {

// The full path of `program` on PATH, or nullopt.
std::optional<std::filesystem::path> find_program(const std::string& program);

// Runs argv[0] (looked up on PATH) with stdin from /dev/null and stdout and stderr appended to
// `log`. When `on_output` is set, the child's file descriptor 3 is a pipe whose bytes are
// handed to it as they arrive (SUMO writes its FCD to /dev/fd/3). Returns the exit status
// (128 + signal when killed). Throws std::runtime_error when the program cannot be started.
int run_program(const std::vector<std::string>& argv, const std::filesystem::path& log,
                const std::function<void(std::string_view)>& on_output = {});

}  // namespace clearcert::sumo
