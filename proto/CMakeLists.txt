# The wire protocol: generated Protocol Buffers code plus framing, sample
# logs and the conversions to the project's types.
add_library(posewatch_proto
  posewatch.proto
  framing.cc
  sample_log.cc
  wire_convert.cc
)
protobuf_generate(TARGET posewatch_proto LANGUAGE cpp
  PROTOC_OUT_DIR ${PROJECT_BINARY_DIR}/proto)
target_include_directories(posewatch_proto PUBLIC ${PROJECT_BINARY_DIR})
target_link_libraries(posewatch_proto PUBLIC posewatch_common protobuf::libprotobuf)
