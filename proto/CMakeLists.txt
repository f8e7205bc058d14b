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

# The framed connection and the clients' reconnecting link, on standalone Asio.
add_library(posewatch_net byte_stream.cc framed_socket.cc client_connection.cc client_token.cc
  tls_config.cc)
target_include_directories(posewatch_net SYSTEM PUBLIC ${ASIO_INCLUDE_DIR})
target_compile_definitions(posewatch_net PUBLIC ASIO_STANDALONE ASIO_NO_DEPRECATED)
target_link_libraries(posewatch_net PUBLIC posewatch_proto Threads::Threads OpenSSL::SSL OpenSSL::Crypto)

# VMC out (OSC over UDP, liblo) for avatar tools: the viewer's and the server's.
add_library(posewatch_vmc vmc/vmc_pose.cc vmc/vmc_sender.cc)
target_link_libraries(posewatch_vmc PUBLIC posewatch_proto PRIVATE PkgConfig::LIBLO)
