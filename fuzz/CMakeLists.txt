# libFuzzer harnesses (clang-14, -fsanitize=fuzzer,address,undefined): every
# parser that takes bytes from outside. Built only with -DPOSEWATCH_FUZZ=ON
# (scripts/fuzz.sh); seeds and the kept corpus are in corpus/NAME/.
set(POSEWATCH_FUZZERS
  frame_decoder envelope bvh_reader sample_log hidlog wiimote_reports skeleton_mapping credentials
  sisfall)
set(fuzz_libs_frame_decoder posewatch_intake)
set(fuzz_libs_envelope posewatch_proto)
set(fuzz_libs_bvh_reader posewatch_common)
set(fuzz_libs_sample_log posewatch_proto)
set(fuzz_libs_hidlog posewatch_capture)
set(fuzz_libs_wiimote_reports posewatch_capture)
set(fuzz_libs_skeleton_mapping posewatch_common)
set(fuzz_libs_credentials posewatch_credentials)
set(fuzz_libs_sisfall posewatch_common)
add_custom_target(posewatch_fuzzers)
foreach(name IN LISTS POSEWATCH_FUZZERS)
  add_executable(fuzz_${name} fuzz_${name}.cc)
  target_link_libraries(fuzz_${name} PRIVATE ${fuzz_libs_${name}})
  target_link_options(fuzz_${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(posewatch_fuzzers fuzz_${name})
endforeach()
