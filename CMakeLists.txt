cmake_minimum_required(VERSION 3.25)
project(clearcert VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Before any target names an install directory in its usage requirements.
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CLEARCERT_BUILD_TESTS "Build the tests" ON)
option(CLEARCERT_BUILD_BENCHMARKS "Build the benchmarks" ON)
option(CLEARCERT_BUILD_SERVICES "Build the DDS and gRPC services and the CLI" ON)
option(CLEARCERT_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CLEARCERT_FUZZ "Build the libFuzzer targets of tests/fuzz (clang; the fuzz preset)" OFF)
# The asan preset compiles at -Og, which takes a third less compile time than -O1, and the core
# alone at -O1: its margin kernels are the sanitized tests' hottest code (a third of the samples
# of the longest closed-loop test at -Og everywhere).
set(CLEARCERT_CORE_OPTIMIZATION "" CACHE STRING "Extra optimization flags for the core library only")

# Warnings are errors for our own targets only (generated code gets its own, looser flags).
set(CLEARCERT_WARNINGS -Wall -Wextra -Werror)
if(CLEARCERT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "CLEARCERT_FUZZ needs clang (cmake --preset fuzz sets it)")
  endif()
  # Every library a fuzzer links is instrumented for coverage, ASan and UBSan.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CLEARCERT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# lld links the project's many executables about twice as fast as GNU ld (measured 2.4x on a
# test binary under ASan), and CI links them twice; GNU ld stays where lld is not installed.
find_program(CLEARCERT_LLD ld.lld)
if(CLEARCERT_LLD)
  add_link_options(-fuse-ld=lld)
endif()

add_subdirectory(common)

# The shells around the core: recorded-traffic replay, the SUMO world, the two services and the CLI.
if(CLEARCERT_BUILD_SERVICES)
  add_subdirectory(proto)
  add_subdirectory(idl)
  add_subdirectory(replay)
  add_subdirectory(sumo)
  add_subdirectory(services/config)
  add_subdirectory(services/calibration)
  add_subdirectory(services/evaluator)
  add_subdirectory(examples/replay_planner)
  add_subdirectory(cli)
endif()

if(CLEARCERT_BUILD_SERVICES AND (CLEARCERT_BUILD_TESTS OR CLEARCERT_BUILD_BENCHMARKS))
  add_subdirectory(tests/support)
endif()
if(CLEARCERT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
# The benchmarks are configured but not part of `all`: the tests (and CI) never run them.
# `cmake --build --preset release --target benchmarks` builds every one, or name one target.
if(CLEARCERT_BUILD_BENCHMARKS)
  add_subdirectory(bench EXCLUDE_FROM_ALL)
endif()
if(CLEARCERT_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
