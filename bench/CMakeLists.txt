# Every benchmark executable; not part of `all` (the top-level CMakeLists.txt): build them with
# `--target benchmarks`, or one by its name.
find_package(benchmark REQUIRED)
set(_bench_dirs common)
if(CLEARCERT_BUILD_SERVICES)
  list(APPEND _bench_dirs replay closed_loop calibration evaluator)
endif()
add_custom_target(benchmarks)
foreach(_dir IN LISTS _bench_dirs)
  add_subdirectory(${_dir})
  get_property(_targets DIRECTORY ${_dir} PROPERTY BUILDSYSTEM_TARGETS)
  add_dependencies(benchmarks ${_targets})
endforeach()
