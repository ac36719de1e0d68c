# libFuzzer targets (tools/fuzz.sh): configured only with -DNLINKRL_FUZZ=ON and clang, in their
# own build folder (build-fuzz/), where everything is compiled with
# -fsanitize=fuzzer-no-link,address,undefined by the top-level CMakeLists.
# For the policy and resume readers only they and what they reference are built (not the whole
# nlinkrl_lib); a new dependency of theirs shows up as a link error here. None needs LibTorch
# (the policy reader would open its plugin only for a file that is not nlinkrl's own).
add_library(nlinkrl_fuzz_readers STATIC
  ${CMAKE_SOURCE_DIR}/src/io/policy_file.cpp ${CMAKE_SOURCE_DIR}/src/io/native_policy.cpp
  ${CMAKE_SOURCE_DIR}/src/io/policy_archive.cpp ${CMAKE_SOURCE_DIR}/src/io/torch_plugin.cpp
  ${CMAKE_SOURCE_DIR}/src/io/checkpoint_manager.cpp)
target_link_libraries(nlinkrl_fuzz_readers PUBLIC nlinkrl_core ZLIB::ZLIB Threads::Threads ${CMAKE_DL_LIBS})

foreach(target config sweep_spec policy_meta policy_meta_fields policy_file resume_state force_csv results_csv)
  add_executable(fuzz_${target} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${target}.cpp)
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  list(APPEND NLINKRL_FUZZ_TARGETS fuzz_${target})
endforeach()
# Parsers without LibTorch link the core only (no LibTorch start-up per process).
target_link_libraries(fuzz_config PRIVATE nlinkrl_core)
target_link_libraries(fuzz_force_csv PRIVATE nlinkrl_core)
foreach(target policy_meta policy_meta_fields policy_file resume_state)
  target_link_libraries(fuzz_${target} PRIVATE nlinkrl_fuzz_readers)
endforeach()
# sweep_spec.cpp is in nlinkrl_sweep, with the runner that calls train(); results_file.cpp and
# the row check (sweep_runner.cpp) too.
target_link_libraries(fuzz_sweep_spec PRIVATE nlinkrl_sweep)
target_link_libraries(fuzz_results_csv PRIVATE nlinkrl_sweep)
add_custom_target(fuzz_targets DEPENDS ${NLINKRL_FUZZ_TARGETS})
