# The public API, compiled once into one library for the server, the client
# and the tests.
set(PR_GEN ${CMAKE_CURRENT_BINARY_DIR})

# pr_generate(<out-var> <proto-root> <file relative to root> <comment>):
# C++ messages and gRPC stubs of one .proto, paths kept relative to its
# root so the descriptor's file name is the canonical one
# ("grpc/health/v1/health.proto"), which reflection clients ask for.
function(pr_generate out_var root file)
  string(REGEX REPLACE "\\.proto$" "" base ${file})
  set(srcs ${PR_GEN}/${base}.pb.cc ${PR_GEN}/${base}.grpc.pb.cc)
  add_custom_command(
    OUTPUT ${srcs} ${PR_GEN}/${base}.pb.h ${PR_GEN}/${base}.grpc.pb.h
    COMMAND protobuf::protoc
    ARGS --proto_path=${root}
         --cpp_out=${PR_GEN} --grpc_out=${PR_GEN}
         --plugin=protoc-gen-grpc=${GRPC_CPP_PLUGIN}
         ${root}/${file}
    DEPENDS ${root}/${file}
    COMMENT "Generating C++ from ${file}")
  set(${out_var} ${${out_var}} ${srcs} PARENT_SCOPE)
endfunction()

pr_generate(PR_GEN_SRCS ${CMAKE_CURRENT_SOURCE_DIR} policyreuse/v1/policy_reuse.proto)

# The standard health and reflection services, from Debian's grpc-proto.
# gRPC's built-in health service has no descriptor in the generated pool,
# so reflection could not resolve it; serving our own from these makes
# `grpcurl ... grpc.health.v1.Health/Check` work. (prserver serves its own
# reflection too, so it does not link grpc++_reflection, whose copy of the
# reflection descriptors would clash with these.)
find_path(PR_GRPC_PROTO_ROOT grpc/health/v1/health.proto PATHS /usr/share/grpc-proto REQUIRED)
pr_generate(PR_GEN_SRCS ${PR_GRPC_PROTO_ROOT} grpc/health/v1/health.proto)
pr_generate(PR_GEN_SRCS ${PR_GRPC_PROTO_ROOT} grpc/reflection/v1alpha/reflection.proto)
pr_generate(PR_GEN_SRCS ${PR_GRPC_PROTO_ROOT} grpc/reflection/v1/reflection.proto)

add_library(pr_proto ${PR_GEN_SRCS})
target_include_directories(pr_proto PUBLIC ${PR_GEN})
target_link_libraries(pr_proto PUBLIC protobuf::libprotobuf PkgConfig::GRPCPP)
# Generated code is not ours to lint.
set_target_properties(pr_proto PROPERTIES CXX_CLANG_TIDY "")
target_compile_options(pr_proto PRIVATE -w)
