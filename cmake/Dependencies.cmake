# Every library comes from Debian 12 packages (scripts/install-deps.sh).
find_package(PkgConfig REQUIRED)
find_package(Threads REQUIRED)
find_package(glm REQUIRED)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(Ceres REQUIRED)
find_package(glfw3 REQUIRED)
find_package(OpenGL REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(spdlog REQUIRED)
find_package(Protobuf REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(OpenSSL REQUIRED)
find_package(ZLIB REQUIRED)  # CRC32 of the MotionPlus calibration block
# Standalone Asio is header-only (libasio-dev).
find_path(ASIO_INCLUDE_DIR asio.hpp REQUIRED)
pkg_check_modules(HIDAPI REQUIRED IMPORTED_TARGET hidapi-hidraw)
pkg_check_modules(LZ4 REQUIRED IMPORTED_TARGET liblz4)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET libsodium)
pkg_check_modules(LIBLO REQUIRED IMPORTED_TARGET liblo)  # VMC (OSC over UDP) out
pkg_check_modules(NATS REQUIRED IMPORTED_TARGET libnats)  # the cluster (docs/cluster.md)

# FLANN's C++ API is header-only apart from LZ4 (used by its serialisation);
# its pkg-config file drags in HDF5 and MPI, which we do not use.
find_path(FLANN_INCLUDE_DIR flann/flann.hpp REQUIRED)
add_library(posewatch_flann INTERFACE)
target_include_directories(posewatch_flann SYSTEM INTERFACE ${FLANN_INCLUDE_DIR})
target_link_libraries(posewatch_flann INTERFACE PkgConfig::LZ4)

if(POSEWATCH_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(POSEWATCH_BUILD_BENCH)
  find_package(benchmark REQUIRED)
endif()
