// Shared helpers of the core tests.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "clearcert/error.hpp"

// Expects `statement` to throw clearcert::InvalidArgument naming `expected_field`.
#define EXPECT_INVALID(statement, expected_field)                            \
  do {                                                                       \
    try {                                                                    \
      statement;                                                             \
      ADD_FAILURE() << "no InvalidArgument from " #statement;                \
    } catch (const ::clearcert::InvalidArgument& error) {                    \
      EXPECT_EQ(error.field(), std::string(expected_field)) << error.what(); \
      EXPECT_FALSE(error.reason().empty());                                  \
    }                                                                        \
  } while (false)
