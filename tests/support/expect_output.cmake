# Runs a command and requires both its exit status and its output, which ctest's
# PASS_REGULAR_EXPRESSION alone does not: with it, ctest ignores the status.
#
#   cmake -DEXPECT_STATUS=0 -DEXPECT_OUTPUT=<regex> -P expect_output.cmake -- <command> <args>...
#
# The regex is matched against stdout and stderr together; both are echoed for the test log.
# An argument must not hold a ';' (CMake would split it as a list).
if(NOT DEFINED EXPECT_STATUS OR NOT DEFINED EXPECT_OUTPUT)
  message(FATAL_ERROR "expect_output.cmake: set EXPECT_STATUS and EXPECT_OUTPUT")
endif()
set(_command)
set(_seen_separator FALSE)
math(EXPR _last "${CMAKE_ARGC} - 1")
foreach(_i RANGE ${_last})
  if(_seen_separator)
    list(APPEND _command "${CMAKE_ARGV${_i}}")
  elseif("${CMAKE_ARGV${_i}}" STREQUAL "--")
    set(_seen_separator TRUE)
  endif()
endforeach()
if(NOT _command)
  message(FATAL_ERROR "expect_output.cmake: no command after --")
endif()
execute_process(COMMAND ${_command} RESULT_VARIABLE _status OUTPUT_VARIABLE _out
                ERROR_VARIABLE _err)
message("${_out}${_err}")
set(_failed FALSE)
if(NOT "${_status}" STREQUAL "${EXPECT_STATUS}")
  message("expect_output.cmake: exit status ${_status}, expected ${EXPECT_STATUS}")
  set(_failed TRUE)
endif()
if(NOT "${_out}${_err}" MATCHES "${EXPECT_OUTPUT}")
  message("expect_output.cmake: the output does not match '${EXPECT_OUTPUT}'")
  set(_failed TRUE)
endif()
if(_failed)
  list(JOIN _command " " _shown)
  message(FATAL_ERROR "expect_output.cmake: ${_shown}")
endif()
