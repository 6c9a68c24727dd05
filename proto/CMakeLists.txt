# clearcert_proto: the generated messages and gRPC stubs of proto/clearcert/v1/*.proto.
# A plain custom command (protoc + grpc_cpp_plugin) rather than protobuf_generate(), which
# prefixes include paths with the source folder (see DEPENDENCIES.md).
find_package(Protobuf REQUIRED)
find_package(gRPC CONFIG REQUIRED)

set(_proto_out ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_protos clearcert/v1/calibration)
set(_generated)
foreach(p ${_protos})
  list(APPEND _generated ${_proto_out}/${p}.pb.cc ${_proto_out}/${p}.pb.h
                         ${_proto_out}/${p}.grpc.pb.cc ${_proto_out}/${p}.grpc.pb.h)
  list(APPEND _sources ${CMAKE_CURRENT_SOURCE_DIR}/${p}.proto)
endforeach()

add_custom_command(
  OUTPUT ${_generated}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_proto_out}
  COMMAND protobuf::protoc
    --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
    --cpp_out=${_proto_out}
    --grpc_out=${_proto_out}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${_sources}
  DEPENDS ${_sources} protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc + grpc_cpp_plugin: ${_protos}"
  VERBATIM)

add_library(clearcert_proto STATIC ${_generated})
set_target_properties(clearcert_proto PROPERTIES POSITION_INDEPENDENT_CODE ON)
# Generated code: no -Werror, and the system headers of protobuf/gRPC stay quiet.
target_include_directories(clearcert_proto SYSTEM PUBLIC ${_proto_out})
target_link_libraries(clearcert_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
