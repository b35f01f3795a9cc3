# The public API, compiled once into one library for the server, the client
# and the tests.
set(PR_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/policyreuse/v1/policy_reuse.proto)
set(PR_GEN ${CMAKE_CURRENT_BINARY_DIR})
set(PR_GEN_SRCS
  ${PR_GEN}/policyreuse/v1/policy_reuse.pb.cc
  ${PR_GEN}/policyreuse/v1/policy_reuse.grpc.pb.cc)
add_custom_command(
  OUTPUT ${PR_GEN_SRCS}
         ${PR_GEN}/policyreuse/v1/policy_reuse.pb.h
         ${PR_GEN}/policyreuse/v1/policy_reuse.grpc.pb.h
  COMMAND protobuf::protoc
  ARGS --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
       --cpp_out=${PR_GEN} --grpc_out=${PR_GEN}
       --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN}
       ${PR_PROTO}
  DEPENDS ${PR_PROTO}
  COMMENT "Generating C++ from policy_reuse.proto")
add_library(pr_proto ${PR_GEN_SRCS})
target_include_directories(pr_proto PUBLIC ${PR_GEN})
target_link_libraries(pr_proto PUBLIC protobuf::libprotobuf PkgConfig::GRPCPP)
# Generated code is not ours to lint.
set_target_properties(pr_proto PROPERTIES CXX_CLANG_TIDY "")
target_compile_options(pr_proto PRIVATE -w)
