cmake_minimum_required(VERSION 3.18)
project(nlinkrl VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_CXX_FLAGS_RELEASE "-O3 -DNDEBUG")
# A training is a function of its config and seed on every machine: its arithmetic runs in
# code whose order of operations is ours (util/fixed_math, util/fixed_dense, the env), never
# contracted into fused multiply-adds. The default build is portable (the compiler's x86-64
# baseline). NLINKRL_ISA names a fixed instruction-set level for speed (x86-64-v3: AVX2).
# A -march=native build gave the portable build's golden rows (tests/test_determinism.cpp), so
# the ISA changes no training; native binaries run only on CPUs like the build machine.
set(NLINKRL_ISA "" CACHE STRING "instruction-set level, e.g. x86-64-v3 (empty: the compiler's default)")
option(NLINKRL_NATIVE "compile for the build machine's CPU (-march=native); the binary runs only on CPUs like this one" OFF)
add_compile_options(-ffp-contract=off)
# Position-independent everywhere, so the Python module (a shared object) can link the same
# static libraries and the executables can reuse one precompiled header; without semantic
# interposition GCC inlines as it does for an executable (no value changes, no slowdown).
add_compile_options(-fPIC -fno-semantic-interposition)
if(NLINKRL_NATIVE)
  message(WARNING "NLINKRL_NATIVE: the binary runs only on CPUs with this machine's instruction set")
  add_compile_options(-march=native)
elseif(NLINKRL_ISA)
  add_compile_options(-march=${NLINKRL_ISA})
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# tools/fuzz.sh builds build-fuzz/ with clang and this on: the libraries instrumented for
# libFuzzer + ASan + UBSan and the targets of tests/fuzz/ (`cmake --build build-fuzz --target fuzz_targets`).
option(NLINKRL_FUZZ "build the libFuzzer targets in tests/fuzz (needs clang)" OFF)
if(NLINKRL_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NLINKRL_FUZZ needs clang (CXX=clang++)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
# tools/sanitize.sh builds build-asan/ with this on: every target of ours under ASan + UBSan,
# any UB fatal (no recover) so ctest sees it as a failure.
option(NLINKRL_SANITIZE "build with -fsanitize=address,undefined (tools/sanitize.sh)" OFF)
if(NLINKRL_SANITIZE)
  set(NLINKRL_SANITIZE_FLAGS -fsanitize=address,undefined -fno-omit-frame-pointer
    -fno-sanitize-recover=undefined)
  add_compile_options(${NLINKRL_SANITIZE_FLAGS})
  add_link_options(${NLINKRL_SANITIZE_FLAGS})
endif()

# Every dependency is a Debian package (tools/setup.sh installs them).
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(fmt REQUIRED)
find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(Torch REQUIRED)
find_package(benchmark REQUIRED)
find_package(Catch2 2 REQUIRED)
# Optional: the MuJoCo baseline in `nlinkrl bench env` (libmujoco-dev). Its CMake target
# names include directories Debian does not ship, so the library is found directly.
find_library(MUJOCO_LIBRARY NAMES mujoco)
find_path(MUJOCO_INCLUDE_DIR NAMES mujoco/mujoco.h)

set(NLINKRL_WARNINGS -Wall -Wextra -Wpedantic -Wno-unused-parameter
  -Wno-maybe-uninitialized)  # GCC 12 false positives inside its AVX-512 intrinsics

# The build is split by what a file includes: the LibTorch headers take a 470 MB precompiled
# header, whose loading alone costs more than compiling a file that needs only Eigen. So the
# precompiled LibTorch header is used only by the plugin (src/torch/) and the test files that
# include LibTorch (directly or through nlinkrl/torch/*.hpp): NLINKRL_TEST_TORCH below. A file
# on the wrong list still builds, only slower.
#
# A clean build compiles each target as a few combined ("unity") files: loading the header
# costs ~5 s per file and the same Eigen/LibTorch/Catch2 templates were instantiated in every
# file, so 100 files took 11 min on 2 cores. Inside a combined file of a LibTorch target every
# file takes the precompiled header (it is loaded once per combined file anyway). A unity build
# changes no value: the code is the same and no flag differs (-ffp-contract=off everywhere, no
# fast-math), as tools/bit_identity.sh shows. NLINKRL_UNITY_BUILD=OFF builds file by file, for
# quick rebuilds while editing one file.
option(NLINKRL_UNITY_BUILD "compile each target as a few combined source files (faster clean build)" ON)

# Marks every file of `sources` whose name (without extension) is not in `torch_files` as
# built without the precompiled LibTorch header (file-by-file builds only).
function(nlinkrl_skip_pch sources torch_files)
  if(NLINKRL_UNITY_BUILD)
    return()
  endif()
  foreach(src IN LISTS sources)
    get_filename_component(name ${src} NAME_WE)
    if(NOT name IN_LIST torch_files)
      set_source_files_properties(${src} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
endfunction()

# Compiles `target` as combined files of `batch` sources each (when NLINKRL_UNITY_BUILD is on).
function(nlinkrl_unity target batch)
  if(NLINKRL_UNITY_BUILD)
    set_target_properties(${target} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE ${batch})
  endif()
endfunction()

# The instruction-set level this build is for, as `nlinkrl --version` names it.
if(NLINKRL_NATIVE)
  set(NLINKRL_ISA_NAME "native")
elseif(NLINKRL_ISA)
  set(NLINKRL_ISA_NAME "${NLINKRL_ISA}")
else()
  set(NLINKRL_ISA_NAME "portable")
endif()
# Version, build type, ISA and the source tree's tools/ and presets/ folders, for --version,
# policy metadata and finding the drawing scripts of a build that is not installed.
configure_file(cmake/build_info.hpp.in ${CMAKE_BINARY_DIR}/generated/nlinkrl/build_info.hpp @ONLY)

# Parts without LibTorch (none but src/torch/ has it): util, env, curriculum, eval, config.
file(GLOB_RECURSE NLINKRL_CORE_SOURCES CONFIGURE_DEPENDS
  src/util/*.cpp src/env/*.cpp src/curriculum/*.cpp src/eval/*.cpp src/config/*.cpp)
add_library(nlinkrl_core STATIC ${NLINKRL_CORE_SOURCES})
# The layers' tanh loop vectorises only if its select may evaluate both sides; that changes no
# value (it is not -ffast-math: no reassociation, no contraction). The kernels start on 64-byte
# lines with no branch across a 32-byte window (Intel's jump-erratum mitigation): with the same
# machine code their speed had moved by 5-15 % with where the linker put them.
set(NLINKRL_KERNEL_OPTIONS -fno-trapping-math -falign-functions=64)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    # -Wno-psabi: as for chain_dynamics.cpp below (the 32-byte vectors never cross a call).
    list(APPEND NLINKRL_KERNEL_OPTIONS -Wa,-mbranches-within-32B-boundaries -Wno-psabi)
  elseif(CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    list(APPEND NLINKRL_KERNEL_OPTIONS -mbranches-within-32B-boundaries)
  endif()
endif()
set_source_files_properties(src/util/fixed_dense.cpp PROPERTIES COMPILE_OPTIONS "${NLINKRL_KERNEL_OPTIONS}")
# The dynamics' four-lane (AVX2) entry point takes 32-byte vectors in functions that are all
# inlined into it; GCC's note that such an argument would be passed differently without AVX
# concerns a call that never exists (its own file, so the flag leaves no other file's warnings).
set_source_files_properties(src/env/chain_dynamics.cpp PROPERTIES COMPILE_OPTIONS "-Wno-psabi"
                            SKIP_UNITY_BUILD_INCLUSION ON)
# Adam's element-wise loop vectorises only if sqrt need not set errno (its argument is never
# negative); the SIMD square root and division round as the scalar ones do. (Its own flags
# make the precompiled header unusable for it.)
set_source_files_properties(src/rl/flat_adam.cpp PROPERTIES COMPILE_OPTIONS "${NLINKRL_KERNEL_OPTIONS};-fno-math-errno"
                            SKIP_PRECOMPILE_HEADERS ON)
# The same for the observation normaliser's per-step loops (its variance update, square roots
# and division), which run once per rollout step.
set_source_files_properties(src/rl/running_mean_std.cpp src/rl/obs_normalizer.cpp src/util/normalize_columns.cpp
                            PROPERTIES COMPILE_OPTIONS "${NLINKRL_KERNEL_OPTIONS};-fno-math-errno"
                            SKIP_PRECOMPILE_HEADERS ON)
target_include_directories(nlinkrl_core PUBLIC include ${CMAKE_BINARY_DIR}/generated)
nlinkrl_unity(nlinkrl_core 8)
target_compile_options(nlinkrl_core PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl_core PUBLIC Eigen3::Eigen fmt::fmt tomlplusplus::tomlplusplus
  nlohmann_json::nlohmann_json)

# io (policy files, checkpoints), rl, train: no LibTorch either. The native policy reader
# inflates TorchScript's compressed code record with zlib; the plugin is opened with dlopen.
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
file(GLOB_RECURSE NLINKRL_LIB_SOURCES CONFIGURE_DEPENDS src/io/*.cpp src/rl/*.cpp src/train/*.cpp)
add_library(nlinkrl_lib STATIC ${NLINKRL_LIB_SOURCES})
target_include_directories(nlinkrl_lib PUBLIC include)
target_compile_options(nlinkrl_lib PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl_lib PUBLIC nlinkrl_core ZLIB::ZLIB Threads::Threads ${CMAKE_DL_LIBS})
nlinkrl_unity(nlinkrl_lib 6)

# Everything that includes LibTorch (src/torch/: TorchScript modules and files, the autograd
# backend, the fast path's check against the module) is the plugin libnlinkrl_torch.so, which
# the executable and the Python module open with dlopen on first use (io/torch_plugin.hpp): a
# process that needs no LibTorch never loads it. The tests link the same code statically.
file(GLOB NLINKRL_TORCH_SOURCES CONFIGURE_DEPENDS src/torch/*.cpp)
list(REMOVE_ITEM NLINKRL_TORCH_SOURCES ${CMAKE_SOURCE_DIR}/src/torch/plugin.cpp)
add_library(nlinkrl_torch_impl STATIC ${NLINKRL_TORCH_SOURCES})
target_compile_options(nlinkrl_torch_impl PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl_torch_impl PUBLIC nlinkrl_lib ${TORCH_LIBRARIES})
# Only what the code uses (TorchScript modules, tensors, autograd, the Adam of test_rl.cpp):
# <torch/torch.h> would add torch::nn and the data loaders, +3 s in every file that loads it.
target_precompile_headers(nlinkrl_torch_impl PRIVATE <torch/script.h> <torch/optim/adam.h> <torch/utils.h>)
nlinkrl_unity(nlinkrl_torch_impl 6)
add_library(nlinkrl_torch_plugin SHARED src/torch/plugin.cpp)
set_target_properties(nlinkrl_torch_plugin PROPERTIES OUTPUT_NAME nlinkrl_torch LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_compile_options(nlinkrl_torch_plugin PRIVATE ${NLINKRL_WARNINGS})
# Its copies of nlinkrl's libraries stay private: only the entry point is exported.
target_link_libraries(nlinkrl_torch_plugin PRIVATE nlinkrl_torch_impl)
target_link_options(nlinkrl_torch_plugin PRIVATE -Wl,--exclude-libs,ALL)
if(NOT NLINKRL_SANITIZE AND NOT NLINKRL_FUZZ)
  target_link_options(nlinkrl_torch_plugin PRIVATE -Wl,--no-undefined)  # a missing symbol fails here, not at dlopen
endif()
target_precompile_headers(nlinkrl_torch_plugin REUSE_FROM nlinkrl_torch_impl)

# The sweep runs trainings (train()) but includes no LibTorch header.
file(GLOB_RECURSE NLINKRL_SWEEP_SOURCES CONFIGURE_DEPENDS src/sweep/*.cpp)
add_library(nlinkrl_sweep STATIC ${NLINKRL_SWEEP_SOURCES})
target_compile_options(nlinkrl_sweep PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl_sweep PUBLIC nlinkrl_lib)
nlinkrl_unity(nlinkrl_sweep 8)


# `nlinkrl --version`: the git commit, re-read at every build.
add_custom_target(nlinkrl_git_commit
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/git_commit.cpp
          -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/git_commit.cpp)

file(GLOB_RECURSE NLINKRL_CLI_SOURCES CONFIGURE_DEPENDS src/cli/*.cpp)
add_executable(nlinkrl ${NLINKRL_CLI_SOURCES} ${CMAKE_BINARY_DIR}/git_commit.cpp)
# The plugin it opens on first use (beside it in the build folder).
add_dependencies(nlinkrl nlinkrl_git_commit nlinkrl_torch_plugin)
# Regenerated when the commit changes: compiled on its own, so that recompiles one line.
set_source_files_properties(${CMAKE_BINARY_DIR}/git_commit.cpp PROPERTIES SKIP_PRECOMPILE_HEADERS ON
  SKIP_UNITY_BUILD_INCLUSION ON)
nlinkrl_unity(nlinkrl 8)
target_compile_options(nlinkrl PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl PRIVATE nlinkrl_sweep CLI11::CLI11 benchmark::benchmark)
if(MUJOCO_LIBRARY AND MUJOCO_INCLUDE_DIR)
  target_link_libraries(nlinkrl PRIVATE ${MUJOCO_LIBRARY})
  target_include_directories(nlinkrl PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(nlinkrl PRIVATE NLINKRL_HAVE_MUJOCO=1)
endif()

enable_testing()
# Not recursive: tests/fuzz/ holds libFuzzer targets with their own main (tools/fuzz.sh).
file(GLOB NLINKRL_TEST_SOURCES CONFIGURE_DEPENDS tests/*.cpp)
set(NLINKRL_TEST_TORCH test_cli test_export test_native_policy test_fast_forward test_io test_lqr test_net_options test_normalizer test_reliability
    test_rl test_train test_zone)
nlinkrl_skip_pch("${NLINKRL_TEST_SOURCES}" "${NLINKRL_TEST_TORCH}")
# The test files compile as an object library, so they need not wait for the `nlinkrl` binary
# that the CLI tests run: only the link of nlinkrl_tests does.
add_library(nlinkrl_test_objects OBJECT ${NLINKRL_TEST_SOURCES})
# main.cpp is Catch2's own runner (CATCH_CONFIG_MAIN), none of our code: unoptimised it
# compiles in half the time (and, having its own options, on its own).
set_source_files_properties(tests/main.cpp PROPERTIES COMPILE_OPTIONS -O0 SKIP_PRECOMPILE_HEADERS ON)
target_compile_options(nlinkrl_test_objects PRIVATE ${NLINKRL_WARNINGS})
target_link_libraries(nlinkrl_test_objects PUBLIC nlinkrl_sweep nlinkrl_torch_impl Catch2::Catch2)
# src/ for the headers private to a part that its tests check (e.g. rl/ppo_loss.hpp).
target_include_directories(nlinkrl_test_objects PRIVATE ${CMAKE_SOURCE_DIR}/src)
target_precompile_headers(nlinkrl_test_objects REUSE_FROM nlinkrl_torch_impl)
nlinkrl_unity(nlinkrl_test_objects 7)
target_compile_definitions(nlinkrl_test_objects PRIVATE
  NLINKRL_SOURCE_DIR="${CMAKE_SOURCE_DIR}" NLINKRL_BINARY="$<TARGET_FILE:nlinkrl>")
if(NLINKRL_SANITIZE)
  # Fewer repetitions of one code path in the sanitized pass (tests/repeats.hpp).
  target_compile_definitions(nlinkrl_test_objects PRIVATE NLINKRL_TEST_SANITIZED=1)
endif()
if(MUJOCO_LIBRARY AND MUJOCO_INCLUDE_DIR)
  target_link_libraries(nlinkrl_test_objects PUBLIC ${MUJOCO_LIBRARY})
  target_include_directories(nlinkrl_test_objects PRIVATE ${MUJOCO_INCLUDE_DIR})
  target_compile_definitions(nlinkrl_test_objects PRIVATE NLINKRL_HAVE_MUJOCO=1)
endif()
add_executable(nlinkrl_tests $<TARGET_OBJECTS:nlinkrl_test_objects>)
get_target_property(NLINKRL_TEST_LIBS nlinkrl_test_objects LINK_LIBRARIES)
target_link_libraries(nlinkrl_tests PRIVATE ${NLINKRL_TEST_LIBS})
add_dependencies(nlinkrl_tests nlinkrl)
include(Catch)
# A filter that matches no test is a success for Catch2 ("No tests ran"): never for ctest.
catch_discover_tests(nlinkrl_tests PROPERTIES FAIL_REGULAR_EXPRESSION "No tests ran")
# ... and no test name holds ';', where CMake's lists would cut it (then nothing would run).
add_test(NAME test_names COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_test_names.py)
add_test(NAME test_names_catches_one COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_test_names.py
         --root ${CMAKE_SOURCE_DIR}/tests/fixtures/test_name_semicolon)
set_tests_properties(test_names_catches_one PROPERTIES WILL_FAIL TRUE)

# No include runs back up the layer order util <- env <- ... <- cli (docs/architecture.md).
add_test(NAME layers COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_layers.py)
# No <random> distribution in src/ (their numbers differ between standard libraries); the
# fixture has one, so the check can fail.
add_test(NAME no_std_distributions COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_random.py)
add_test(NAME no_std_distributions_catches_one COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_random.py
         ${CMAKE_SOURCE_DIR}/tests/fixtures/random_distribution)
set_tests_properties(no_std_distributions_catches_one PROPERTIES WILL_FAIL TRUE)
# ... and the check sees one: a fixture whose env/ file includes rl/.
add_test(NAME layers_catches_back_edge COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_layers.py
         --root ${CMAKE_SOURCE_DIR}/tests/fixtures/back_edge)
set_tests_properties(layers_catches_back_edge PROPERTIES
  PASS_REGULAR_EXPRESSION "back_edge.cpp:3: env includes rl")
# ... and a LibTorch header outside the plugin's part src/torch/.
add_test(NAME layers_catches_torch_outside COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_layers.py
         --root ${CMAKE_SOURCE_DIR}/tests/fixtures/torch_outside)
set_tests_properties(layers_catches_torch_outside PROPERTIES
  PASS_REGULAR_EXPRESSION "torch_outside.cpp:3: eval includes a LibTorch header")

# LibTorch only where used: `--version`, `eval` of a shipped file and `import nlinkrl` with
# load_policy never map it; export, foreign TorchScript files, --torchscript and the autograd
# backend load it and work; a missing plugin is one line and exit 2 only there.
add_test(NAME torch_only_where_used
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/python/test_torch_edges.py --nlinkrl $<TARGET_FILE:nlinkrl>
          --models ${CMAKE_SOURCE_DIR}/models --pythonpath ${CMAKE_BINARY_DIR}/python)
set_tests_properties(torch_only_where_used PROPERTIES TIMEOUT 600)

# Python interop: Debian's python3-torch loads a policy file and reproduces its forces.
set(NLINKRL_INTEROP_POLICY "${CMAKE_SOURCE_DIR}/models/ppo_1link.pt")
add_test(NAME python_torchscript_interop
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/check_torchscript.py ${NLINKRL_INTEROP_POLICY}
          --nlinkrl $<TARGET_FILE:nlinkrl>)

# The PPO reference's own numpy cart-pendulum, derived independently, against `nlinkrl simulate`.
add_test(NAME python_reference_env
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/reference/ppo_reference.py
          --check-env $<TARGET_FILE:nlinkrl>)

# The paired comparison table behind docs/curriculum.md's held-out results, on hand-made arms.
add_test(NAME python_arms_table COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tools/plots/test_arms.py)

# tools/tune.py on a tiny 1-link Optuna study: two processes on one journal at once, re-runs,
# SIGTERM and SIGKILL mid-trial, the best fragment (python3-optuna; skipped without it).
add_test(NAME python_tune
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/python/test_tune.py --nlinkrl $<TARGET_FILE:nlinkrl>)
set_tests_properties(python_tune PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)

# A real single-node Slurm (slurm-wlm + munge from tools/setup.sh) runs a 2-task array sweep.
add_test(NAME slurm_array_sweep
  COMMAND ${CMAKE_SOURCE_DIR}/tools/slurm/test_local.sh $<TARGET_FILE:nlinkrl>)
set_tests_properties(slurm_array_sweep PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)

# The `nlinkrl` Python module (Debian's python3-dev + pybind11-dev; skipped when either is
# missing): build/python/nlinkrl, importable with PYTHONPATH=build/python. Debian's
# /usr/bin/python3 is the interpreter (its numpy, matplotlib, torch), whatever else is on PATH.
if(EXISTS /usr/bin/python3 AND NOT Python_EXECUTABLE)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python 3 COMPONENTS Interpreter Development.Module)
if(Python_FOUND)
  set(PYBIND11_FINDPYTHON ON)
  find_package(pybind11 2.6 CONFIG)
endif()
if(Python_FOUND AND pybind11_FOUND)
  set(NLINKRL_PYTHON_DIR ${CMAKE_BINARY_DIR}/python/nlinkrl)
  file(GLOB NLINKRL_PYTHON_SOURCES CONFIGURE_DEPENDS src/python/*.cpp)
  # NO_EXTRAS: no LTO or stripping, so the module runs the libraries' code as compiled.
  pybind11_add_module(nlinkrl_python MODULE NO_EXTRAS ${NLINKRL_PYTHON_SOURCES})
  set_target_properties(nlinkrl_python PROPERTIES OUTPUT_NAME _nlinkrl LIBRARY_OUTPUT_DIRECTORY ${NLINKRL_PYTHON_DIR})
  target_compile_options(nlinkrl_python PRIVATE ${NLINKRL_WARNINGS})
  target_link_libraries(nlinkrl_python PRIVATE nlinkrl_lib)
  add_dependencies(nlinkrl_python nlinkrl_torch_plugin)
  nlinkrl_unity(nlinkrl_python 8)
  # The package's Python part (and its stubs and py.typed) beside the native module.
  file(GLOB NLINKRL_PYTHON_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_SOURCE_DIR}/src/python/nlinkrl
       src/python/nlinkrl/*.py src/python/nlinkrl/*.pyi src/python/nlinkrl/py.typed)
  foreach(f IN LISTS NLINKRL_PYTHON_FILES)
    configure_file(src/python/nlinkrl/${f} ${NLINKRL_PYTHON_DIR}/${f} COPYONLY)
  endforeach()
  message(STATUS "nlinkrl Python module: ${NLINKRL_PYTHON_DIR} (${Python_EXECUTABLE})")
  set(NLINKRL_PYTHONPATH "PYTHONPATH=${CMAKE_BINARY_DIR}/python")
  if(NLINKRL_SANITIZE)
    # An instrumented module in an uninstrumented python3: the sanitizer runtimes must be
    # loaded first, before the interpreter's own libraries. Leak checking is off there: the
    # interpreter and numpy do not free their objects at exit, and every stack has their frames,
    # so a suppression would hide ours too (ASan's memory errors and UBSan stay on).
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libasan.so
                    OUTPUT_VARIABLE NLINKRL_ASAN_RT OUTPUT_STRIP_TRAILING_WHITESPACE)
    execute_process(COMMAND ${CMAKE_CXX_COMPILER} -print-file-name=libubsan.so
                    OUTPUT_VARIABLE NLINKRL_UBSAN_RT OUTPUT_STRIP_TRAILING_WHITESPACE)
    list(APPEND NLINKRL_PYTHONPATH "LD_PRELOAD=${NLINKRL_ASAN_RT}:${NLINKRL_UBSAN_RT}"
         "ASAN_OPTIONS=detect_leaks=0:halt_on_error=1:detect_stack_use_after_return=0")
  endif()
  # torch_only_where_used imports the module too (under the sanitizers: their runtimes first).
  set_tests_properties(torch_only_where_used PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}")
  add_test(NAME python_module
    COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_module.py
            --nlinkrl $<TARGET_FILE:nlinkrl> --models ${CMAKE_SOURCE_DIR}/models)
  set_tests_properties(python_module PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}" TIMEOUT 600)
  add_test(NAME python_examples
    COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_examples.py
            --examples ${CMAKE_SOURCE_DIR}/examples/python --models ${CMAKE_SOURCE_DIR}/models)
  set_tests_properties(python_examples PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}" TIMEOUT 600)
  # Gymnasium 1.0.0 / 1.3.0 and Stable-Baselines3 2.4.1 as users have them: the unmodified
  # sources in ../shared/thirdparty/python (or a user installation; exit 77 = skipped, one line).
  set(NLINKRL_THIRDPARTY ${CMAKE_SOURCE_DIR}/../shared/thirdparty/python)
  foreach(v 1.0.0 1.3.0)
    string(REPLACE "." "_" tag ${v})
    string(SUBSTRING ${tag} 0 3 tag)
    add_test(NAME python_gymnasium_${tag}
      COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_gymnasium.py --gymnasium ${v}
              --thirdparty ${NLINKRL_THIRDPARTY})
    set_tests_properties(python_gymnasium_${tag} PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}" TIMEOUT 600
                         SKIP_RETURN_CODE 77)
  endforeach()
  # SB3 trains with LibTorch's Python, which the sanitizer runtimes preloaded into an
  # uninstrumented interpreter do not cover, and pip builds its own uninstrumented module:
  # these three run in the normal suite only.
  if(NOT NLINKRL_SANITIZE)
  add_test(NAME python_sb3
    COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_sb3.py --thirdparty ${NLINKRL_THIRDPARTY})
  set_tests_properties(python_sb3 PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}" TIMEOUT 600 SKIP_RETURN_CODE 77)
  # PPO to the paper's evaluation pass, 3 seeds (label slow; it runs in CI with the rest).
  add_test(NAME python_sb3_train
    COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_sb3.py --thirdparty ${NLINKRL_THIRDPARTY} --train)
  set_tests_properties(python_sb3_train PROPERTIES ENVIRONMENT "${NLINKRL_PYTHONPATH}" TIMEOUT 1200
                       SKIP_RETURN_CODE 77 LABELS slow)
  # pip install . into a fresh --system-site-packages venv, reusing this build folder.
  add_test(NAME python_pip_install
    COMMAND ${Python_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tests/python/test_pip.py --source ${CMAKE_SOURCE_DIR}
            --build ${CMAKE_BINARY_DIR} --nlinkrl $<TARGET_FILE:nlinkrl>)
  set_tests_properties(python_pip_install PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77 RUN_SERIAL TRUE)
  endif()
else()
  message(STATUS "nlinkrl Python module: skipped (needs python3-dev and pybind11-dev: tools/setup.sh)")
endif()

# `nlinkrl animate` end to end: GIF and MP4 frame counts read back (Pillow, ffprobe).
add_test(NAME python_animate
  COMMAND /usr/bin/python3 ${CMAKE_SOURCE_DIR}/tests/python/test_animate.py
          --nlinkrl $<TARGET_FILE:nlinkrl> --models ${CMAKE_SOURCE_DIR}/models)
set_tests_properties(python_animate PROPERTIES TIMEOUT 600)

if(NLINKRL_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
