# The DDS contract (idl/clearcert/v2/*.idl) compiled by fastddsgen into the library clearcert_idl.
# No -typeobject: with it, Cyclone DDS rejects Fast DDS's discovery data (DESIGN.md).
find_package(fastcdr REQUIRED)
find_package(fastrtps REQUIRED)
find_program(FASTDDSGEN fastddsgen REQUIRED)

set(idl_names types query certificate outcome residual)
set(idl_src_dir ${CMAKE_CURRENT_SOURCE_DIR}/clearcert/v2)
set(idl_out_dir ${CMAKE_CURRENT_BINARY_DIR}/gen/clearcert/v2)

set(idl_files)
set(idl_generated)
foreach(name IN LISTS idl_names)
  list(APPEND idl_files ${idl_src_dir}/${name}.idl)
  list(APPEND idl_generated ${idl_out_dir}/${name}.cxx ${idl_out_dir}/${name}PubSubTypes.cxx)
endforeach()

# fastddsgen fails unless its output directory exists, hence the make_directory first.
# It preprocesses each IDL into <temp dir>/<name>.idl.cc, and its default temp dir is /tmp:
# two builds on one machine (CI jobs, worktrees) would overwrite each other's files there.
# -t gives this build tree a private temp dir.
set(idl_tmp_dir ${CMAKE_CURRENT_BINARY_DIR}/fastddsgen-tmp)
add_custom_command(
  OUTPUT ${idl_generated}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${idl_out_dir} ${idl_tmp_dir}
  COMMAND ${FASTDDSGEN} -replace -d ${idl_out_dir} -t ${idl_tmp_dir} -I ${idl_src_dir}
          ${idl_files}
  DEPENDS ${idl_files}
  COMMENT "fastddsgen: clearcert/v2 IDL"
  VERBATIM)

add_library(clearcert_idl STATIC ${idl_generated})
set_target_properties(clearcert_idl PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Generated code: no -Werror, and its unused-parameter noise is not ours to fix.
target_compile_options(clearcert_idl PRIVATE -w)
target_include_directories(clearcert_idl PUBLIC ${CMAKE_CURRENT_BINARY_DIR}/gen)
target_link_libraries(clearcert_idl PUBLIC fastrtps fastcdr)
