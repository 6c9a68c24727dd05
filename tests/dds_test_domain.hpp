// The DDS domain of one test process. CTest runs tests in parallel, and two DDS tests on one
// domain would answer each other's queries, so each test process takes a domain nobody else
// holds: an exclusive lock on a file per domain, kept until the process exits (the kernel
// releases it even after kill -9). Header-only and free of any DDS library, so the Fast DDS
// harness and the Cyclone DDS interop test share it.
#pragma once

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

namespace clearcert::testing {

inline int dds_test_domain() {
  static const int domain = [] {
    constexpr int kDomains = 200;
    const int first = static_cast<int>(getpid() % kDomains);
    for (int i = 0; i < kDomains; ++i) {
      const int d = 1 + (first + i) % kDomains;
      const auto lock = std::filesystem::temp_directory_path() /
                        ("clearcert-test-dds-domain-" + std::to_string(d) + ".lock");
      const int fd = open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0666);
      if (fd < 0) continue;
      if (flock(fd, LOCK_EX | LOCK_NB) == 0) return d;  // fd stays open: the lock is held
      close(fd);
    }
    throw std::runtime_error("every test DDS domain is held by another process");
  }();
  return domain;
}

}  // namespace clearcert::testing
