cmake_minimum_required(VERSION 3.25)
project(openmocap VERSION 0.1.0 LANGUAGES CXX)

# Why these defaults: the project is built on small 2-core machines, so we
# favour optimised builds (tests run real data) and ccache when present.
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY "${CMAKE_BINARY_DIR}/bin")
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(OPENMOCAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(OPENMOCAP_BUILD_BENCH "Build the benchmarks under bench/" ON)
option(OPENMOCAP_FUZZ "Build libFuzzer targets under fuzz/ (needs clang)" OFF)
# On by default: the Eigen inference path is 3x faster with the host's AVX2/AVX-512
# (docs/RESULTS.md "Solver speed"); the project is built where it runs.
option(OPENMOCAP_NATIVE "Compile with -march=native" ON)

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER "${CCACHE_PROGRAM}")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(ZLIB REQUIRED)
find_package(TBB REQUIRED)
find_package(Threads REQUIRED)
# Embree 3 is the fast ray caster of the capture simulator; the reference
# Moller-Trumbore backend builds without it.
find_package(embree 3 QUIET)
if(embree_FOUND)
  message(STATUS "Embree ${embree_VERSION}: EmbreeRaycaster enabled")
else()
  message(STATUS "Embree not found: only the brute-force ray caster is built")
endif()

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(OPENMOCAP_FUZZ)
  # Instrument every library for coverage-guided fuzzing and sanitizers.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address,undefined)
  set(OPENMOCAP_BUILD_TESTS OFF CACHE BOOL "" FORCE)
  set(OPENMOCAP_BUILD_BENCH OFF CACHE BOOL "" FORCE)
endif()
if(OPENMOCAP_NATIVE)
  add_compile_options(-march=native)
endif()

# Where tests look for ../shared/data (OPENMOCAP_DATA overrides at run time).
set(OPENMOCAP_DEFAULT_DATA_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../shared/data")
set(OPENMOCAP_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}")

include(cmake/OpenMoCapModule.cmake)
include(cmake/Viewer.cmake)

# Modules, lowest first (ARCHITECTURE.md "Modules, lowest first").
omc_add_module(core DEPS Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt ZLIB::ZLIB TBB::tbb Threads::Threads)
omc_add_module(skeleton DEPS omc_core)
omc_add_module(io DEPS omc_core omc_skeleton)
omc_add_module(markers DEPS omc_core)
omc_add_module(body DEPS omc_core omc_skeleton omc_io omc_markers)
omc_add_module(capture DEPS omc_core omc_skeleton omc_body omc_markers omc_io)
if(embree_FOUND)
  target_link_libraries(omc_capture PRIVATE embree)
  target_compile_definitions(omc_capture PUBLIC OPENMOCAP_HAVE_EMBREE=1)
endif()
omc_add_module(dataset DEPS omc_core omc_capture)
# The runtime solver (Eigen inference, model files, metrics) needs no libtorch;
# training does, and lives in its own module.
omc_add_module(solver DEPS omc_core omc_skeleton omc_markers omc_io)
find_package(Torch QUIET)
if(Torch_FOUND)
  message(STATUS "libtorch found: the train module is built")
  omc_add_module(train DEPS omc_solver omc_dataset "${TORCH_LIBRARIES}")
  target_compile_definitions(omc_train PUBLIC OPENMOCAP_HAVE_TORCH=1)
  # Debian's Ceres links ATLAS's libf77blas, whose generic sgemm_ would be the
  # one libtorch binds to (training 1.7x slower: docs/RESULTS.md, "Training
  # speed"). OpenBLAS linked ahead of every other library of an executable
  # comes first in the dynamic symbol lookup.
  find_library(OMC_OPENBLAS_LIBRARY NAMES libopenblas.so.0 openblas)
  if(OMC_OPENBLAS_LIBRARY)
    target_link_options(omc_train INTERFACE
      "SHELL:-Wl,--push-state,--no-as-needed ${OMC_OPENBLAS_LIBRARY} -Wl,--pop-state")
    target_compile_definitions(omc_train PUBLIC OPENMOCAP_EXPECT_OPENBLAS=1)
  else()
    message(WARNING "OpenBLAS (libopenblas0-pthread) not found: libtorch binds "
                    "to whichever BLAS comes first, and training is slower")
  endif()
else()
  message(STATUS "libtorch not found: training is disabled")
endif()
# Baselines (issue 5): Ceres IK and neighbour fill need no libtorch; the
# learned baselines (denoiser, ablations) come with the train module.
find_package(Ceres 2 REQUIRED)
omc_add_module(baselines DEPS omc_solver omc_skeleton omc_markers omc_io Ceres::ceres)
if(TARGET omc_train)
  target_link_libraries(omc_baselines PUBLIC omc_train)
endif()
# Real-take workflow (exports, QA report, viewer page) and live streaming:
# the runtime path, no simulator and no Embree.
omc_add_module(take DEPS omc_solver omc_io omc_markers omc_skeleton omc_body)
# OpenSSL only for SHA-1 in the WebSocket handshake (stream/websocket.hpp).
find_package(OpenSSL REQUIRED)
omc_add_module(stream DEPS omc_solver omc_markers omc_core OpenSSL::Crypto)
# Comparison tables and figures of every method (issue 5 item 7).
if(TARGET omc_train)
  omc_add_module(compare DEPS omc_baselines omc_train omc_dataset omc_solver)
endif()

add_subdirectory(apps/openmocap)

if(OPENMOCAP_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  include(GoogleTest)
  add_subdirectory(tests)
endif()

if(OPENMOCAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()

if(OPENMOCAP_FUZZ)
  add_subdirectory(fuzz)
endif()
