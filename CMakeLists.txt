cmake_minimum_required(VERSION 3.18)
project(omnidist VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

# LibTorch's torch/torch.h costs ~10 s of parsing in every translation unit
# that includes it (a third of such a compile); with OMNIDIST_PCH (GCC) each
# target with several of them parses it once into a precompiled header.
option(OMNIDIST_PCH "precompile torch/torch.h once per target (GCC only)" ON)
if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  set(OMNIDIST_PCH OFF)
endif()
find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  # pch_defines and time_macros: what ccache needs to cache compiles that use
  # a precompiled header (its manual, "Precompiled headers").
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env
      CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime ${CCACHE_PROGRAM})
endif()

file(READ ${PROJECT_SOURCE_DIR}/include/omnidist/core/version.hpp OMNIDIST_VERSION_HPP)
if(NOT OMNIDIST_VERSION_HPP MATCHES "kVersion = \"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "include/omnidist/core/version.hpp does not say ${PROJECT_VERSION}")
endif()

option(OMNIDIST_BUILD_TESTS "Build the Catch2 test suite" ON)
option(OMNIDIST_BUILD_FUZZ "Build the libFuzzer targets in fuzz/ (clang; see fuzz/CMakeLists.txt)" OFF)

find_package(Torch REQUIRED)
include(${PROJECT_SOURCE_DIR}/cmake/torch_flavour.cmake)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs videoio calib3d dnn)
find_package(Eigen3 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)  # brings fmt (Debian's spdlog uses the external libfmt)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)  # header-only; only the CLI (tools/) uses it
find_package(Threads REQUIRED)
find_package(ONNX REQUIRED)  # Debian libonnx-dev: protobuf classes, checker, shape inference
# oneDNN's headers (Debian libdnnl-dev) for the fused conv+activation inference
# path (src/model/fused_conv.cpp); optional: without them that path is off.
# Only the library LibTorch itself links is used (Debian: libdnnl.so.2).
find_path(DNNL_INCLUDE_DIR oneapi/dnnl/dnnl.hpp)
find_library(DNNL_LIBRARY NAMES dnnl)
option(OMNIDIST_WITH_ONEDNN "fused conv+activation through oneDNN post-ops when its headers are found" ON)

# Torch's exported flags carry -D_GLIBCXX_USE_CXX11_ABI and friends; keep them
# only on targets that link torch.
set(OMNIDIST_WARNINGS -Wall -Wextra -Wno-unused-parameter -Wno-sign-compare)
# Under CI=true scripts/setup.sh fails on any warning in the project's own
# sources (it reads the build log, so the compile lines, and ccache, stay the same).

# Whether `file` includes torch/torch.h (or torch/nn, torch/optim) itself or
# through the project's own headers; memoised per file.
function(omnidist_includes_torch file out)
  get_property(known GLOBAL PROPERTY "OMNIDIST_TORCH_${file}" SET)
  if(known)
    get_property(v GLOBAL PROPERTY "OMNIDIST_TORCH_${file}")
    set(${out} ${v} PARENT_SCOPE)
    return()
  endif()
  set_property(GLOBAL PROPERTY "OMNIDIST_TORCH_${file}" OFF)  # an include cycle ends here
  file(STRINGS ${file} lines REGEX "^[ \t]*#[ \t]*include")
  get_filename_component(dir ${file} DIRECTORY)
  set(v OFF)
  foreach(l IN LISTS lines)
    if(l MATCHES "<torch/(torch|nn|optim)")
      set(v ON)
    elseif(l MATCHES "\"([^\"]+)\"")
      set(name ${CMAKE_MATCH_1})
      foreach(base ${dir} ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/tests ${PROJECT_SOURCE_DIR}/tools)
        if(EXISTS ${base}/${name})
          omnidist_includes_torch(${base}/${name} sub)
          if(sub)
            set(v ON)
          endif()
          break()
        endif()
      endforeach()
    endif()
    if(v)
      break()
    endif()
  endforeach()
  set_property(GLOBAL PROPERTY "OMNIDIST_TORCH_${file}" ${v})
  set(${out} ${v} PARENT_SCOPE)
endfunction()

# torch/torch.h precompiled once for `target`, used by its sources that
# include it (loading the ~550 MB header costs a source without torch more
# than it saves), where there are enough of them; FORCE_INCLUDE: a header every source of the target sees
# (inside the precompiled header where there is one: a forced include before
# it would keep it from being used). -fpch-preprocess lets ccache preprocess
# such a compile without expanding the header again.
function(omnidist_pch target)
  cmake_parse_arguments(P "" "FORCE_INCLUDE" "" ${ARGN})
  get_target_property(srcs ${target} SOURCES)
  set(with_torch)
  set(without_torch)
  foreach(src IN LISTS srcs)
    set(t OFF)
    if(OMNIDIST_PCH AND src MATCHES "\\.cpp$" AND EXISTS ${src})
      omnidist_includes_torch(${src} t)
    endif()
    if(t)
      list(APPEND with_torch ${src})
    else()
      list(APPEND without_torch ${src})
    endif()
  endforeach()
  list(LENGTH with_torch n)
  # Building the header costs about what it saves three sources (~30 s of
  # ~550 MB against ~10 s each).
  if(n LESS 4)
    set(without_torch ${srcs})
  else()
    target_precompile_headers(${target} PRIVATE <torch/torch.h> ${P_FORCE_INCLUDE})
    target_compile_options(${target} PRIVATE -fpch-preprocess)
    set_source_files_properties(${without_torch} TARGET_DIRECTORY ${target} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  endif()
  if(P_FORCE_INCLUDE)
    set_source_files_properties(${without_torch} TARGET_DIRECTORY ${target} PROPERTIES COMPILE_OPTIONS "-include;${P_FORCE_INCLUDE}")
  endif()
endfunction()

# One static library per layer (docs/architecture.md). A layer may only link the layers
# below it, so an include of a higher layer fails to link/compile early.
function(omnidist_layer name)
  cmake_parse_arguments(L "" "" "DEPS" ${ARGN})
  file(GLOB_RECURSE srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/${name}/*.cpp)
  if(srcs)
    add_library(omnidist_${name} STATIC ${srcs})
    target_include_directories(omnidist_${name} PUBLIC ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(omnidist_${name} PUBLIC ${L_DEPS})
    target_compile_options(omnidist_${name} PRIVATE ${OMNIDIST_WARNINGS})
    # Position-independent: the layers also go into the shared API library
    # and the Python module (the API section below).
    set_target_properties(omnidist_${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
    omnidist_pch(omnidist_${name})
  else()
    add_library(omnidist_${name} INTERFACE)
    target_include_directories(omnidist_${name} INTERFACE ${PROJECT_SOURCE_DIR}/include)
    target_link_libraries(omnidist_${name} INTERFACE ${L_DEPS})
  endif()
endfunction()

set(YAML_TARGET yaml-cpp)
if(TARGET yaml-cpp::yaml-cpp)
  set(YAML_TARGET yaml-cpp::yaml-cpp)
endif()

omnidist_layer(core     DEPS spdlog::spdlog nlohmann_json::nlohmann_json ${YAML_TARGET} ${TORCH_LIBRARIES} Threads::Threads ${OpenCV_LIBS})
# configs/default.yaml is compiled into the core library (one defaults file,
# found wherever the binary runs).
file(READ ${PROJECT_SOURCE_DIR}/configs/default.yaml OMNIDIST_DEFAULT_YAML)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/configs/default.yaml)
configure_file(${PROJECT_SOURCE_DIR}/cmake/default_config.cpp.in ${PROJECT_BINARY_DIR}/generated/default_config.cpp @ONLY)
target_sources(omnidist_core PRIVATE ${PROJECT_BINARY_DIR}/generated/default_config.cpp)
# Only the model-config finder needs the source path; keeping it off every
# other translation unit lets ccache share objects between checkouts.
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/model/model_spec.cpp PROPERTIES
  COMPILE_DEFINITIONS OMNIDIST_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")

omnidist_layer(geometry DEPS omnidist_core Eigen3::Eigen ${OpenCV_LIBS})
omnidist_layer(data     DEPS omnidist_geometry)
omnidist_layer(model    DEPS omnidist_core ${TORCH_LIBRARIES})
if(OMNIDIST_WITH_ONEDNN AND DNNL_INCLUDE_DIR AND DNNL_LIBRARY)
  message(STATUS "oneDNN: ${DNNL_LIBRARY} (fused conv+activation on)")
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/model/fused_conv.cpp ${PROJECT_SOURCE_DIR}/src/model/int8_conv.cpp
    PROPERTIES COMPILE_DEFINITIONS OMNIDIST_HAVE_ONEDNN)
  target_include_directories(omnidist_model PRIVATE ${DNNL_INCLUDE_DIR})
  target_link_libraries(omnidist_model PRIVATE ${DNNL_LIBRARY})
else()
  message(STATUS "fused conv+activation off (OMNIDIST_WITH_ONEDNN=OFF, or no oneDNN headers: install libdnnl-dev)")
endif()
omnidist_layer(loss     DEPS omnidist_model)
omnidist_layer(eval     DEPS omnidist_geometry omnidist_data omnidist_model)
# Multi-object tracking with distance: Kalman filters, association, MOT metrics.
omnidist_layer(track    DEPS omnidist_eval)
# ONNX export (model → ONNX graph, checker, OpenCV DNN runner). ONNX's
# definitions stay private to this layer.
omnidist_layer(export   DEPS omnidist_model ${OpenCV_LIBS})
# protobuf by name: Debian's LibTorch brings it along, a wheel's does not.
target_link_libraries(omnidist_export PRIVATE onnx onnx_proto protobuf)
omnidist_layer(engine   DEPS omnidist_loss omnidist_eval omnidist_track omnidist_data omnidist_export)
# The NCCL process group where LibTorch has one (cmake/torch_flavour.cmake);
# without it distributed.backend=nccl is an error naming the key.
if(OMNIDIST_TORCH_NCCL)
  set_source_files_properties(${PROJECT_SOURCE_DIR}/src/engine/distributed.cpp PROPERTIES COMPILE_DEFINITIONS USE_C10D_NCCL)
endif()
# report reads run folders (JSON, via core) and writes tables: it needs no layer above core.
omnidist_layer(report   DEPS omnidist_core)

add_library(omnidist INTERFACE)
target_link_libraries(omnidist INTERFACE omnidist_engine omnidist_report)

# The CLI: each tools/cmd_*.cpp registers one subcommand with the dispatcher.
file(GLOB cli_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tools/*.cpp)
add_executable(omnidist_cli ${cli_srcs})
set_target_properties(omnidist_cli PROPERTIES OUTPUT_NAME omnidist)
target_link_libraries(omnidist_cli PRIVATE omnidist CLI11::CLI11)
target_compile_options(omnidist_cli PRIVATE ${OMNIDIST_WARNINGS})
omnidist_pch(omnidist_cli)

include(${PROJECT_SOURCE_DIR}/cmake/omnidist_api.cmake)

if(OMNIDIST_BUILD_TESTS)
  enable_testing()
  find_package(Catch2 REQUIRED)
  include(Catch)
  configure_file(${PROJECT_SOURCE_DIR}/cmake/test_paths.cpp.in ${PROJECT_BINARY_DIR}/generated/test_paths.cpp @ONLY)
  # One test binary per layer: tests/<layer>/*.cpp -> test_<layer>.
  foreach(layer core geometry data model loss eval track export engine report cli)
    file(GLOB tsrcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/${layer}/*.cpp)
    if(tsrcs)
      add_executable(test_${layer} ${tsrcs})
      if(layer STREQUAL "cli")
        target_link_libraries(test_${layer} PRIVATE omnidist Catch2::Catch2WithMain)
        add_dependencies(test_${layer} omnidist_cli)
      elseif(layer STREQUAL "export")  # ONNX Runtime's in-graph NMS is checked against eval's
        target_link_libraries(test_${layer} PRIVATE omnidist_export omnidist_eval Catch2::Catch2WithMain)
      elseif(layer STREQUAL "engine")  # the ablation test drives the real binary
        target_link_libraries(test_${layer} PRIVATE omnidist_${layer} Catch2::Catch2WithMain)
        add_dependencies(test_${layer} omnidist_cli)
      else()
        target_link_libraries(test_${layer} PRIVATE omnidist_${layer} Catch2::Catch2WithMain)
      endif()
      target_include_directories(test_${layer} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
      target_sources(test_${layer} PRIVATE ${PROJECT_BINARY_DIR}/generated/test_paths.cpp)
      omnidist_pch(test_${layer} FORCE_INCLUDE ${PROJECT_SOURCE_DIR}/tests/test_paths.hpp)
      target_compile_options(test_${layer} PRIVATE ${OMNIDIST_WARNINGS})
      # A test that cannot run here says so (tests/test_support.hpp OD_SKIP_*), and
      # ctest lists it as skipped.
      catch_discover_tests(test_${layer} WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
        PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" SKIP_REGULAR_EXPRESSION "OMNIDIST-SKIPPED")
    endif()
  endforeach()
  # The precision and fused-conv tests once more as on a CPU without native bf16
  # (AVX2 only, as AMD Zen 3): ATen's kernels (ATEN_CPU_CAPABILITY) and
  # oneDNN's (ONEDNN_MAX_CPU_ISA) limited to AVX2, CPUID's bf16 hidden from
  # `auto` (OMNIDIST_CPU_BF16=0). On an AVX512 CPU LibTorch would still send
  # bf16 convolutions to the capped oneDNN, which has none; the model layer
  # then runs them on LibTorch's own kernels, as an AVX2 CPU does
  # (model::ensure_cpu_bf16_kernels; fp32 convolutions too, there). Our own
  # bf16 oneDNN primitives skip visibly (OMNIDIST-SKIPPED: no native bf16 in
  # oneDNN's ISA). On an AVX2 CPU this repeats the run above.
  add_test(NAME model_precision_as_avx2_cpu COMMAND test_model "[precision],[fused_conv]")
  set_tests_properties(model_precision_as_avx2_cpu PROPERTIES WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
    ENVIRONMENT "OMP_NUM_THREADS=1;OMNIDIST_CPU_BF16=0;ATEN_CPU_CAPABILITY=avx2;ONEDNN_MAX_CPU_ISA=AVX2")
  # The length rule (docs/architecture.md): no function in src/ over 80 lines,
  # none in src/engine/ over 60.
  find_package(Python3 COMPONENTS Interpreter)
  if(Python3_Interpreter_FOUND)
    add_test(NAME engine_function_length_max_60
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_function_length.py --max 60
              ${PROJECT_SOURCE_DIR}/src/engine)
    add_test(NAME src_function_length_max_80
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_function_length.py --max 80
              ${PROJECT_SOURCE_DIR}/src)
    # tools/ stays thin: the command's functions declare flags and call the engine.
    add_test(NAME tools_function_length_max_80
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_function_length.py --max 80
              ${PROJECT_SOURCE_DIR}/tools)
    # Every include within its layer's reach (docs/architecture.md "Layers"), tools/ included.
    add_test(NAME layering_includes
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_layering.py ${PROJECT_SOURCE_DIR})
    # Every Catch2 test name selects its test under ctest (no ';', '[' or ']', no leading '-').
    add_test(NAME test_names_run_under_ctest
      COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/scripts/check_test_names.py ${PROJECT_SOURCE_DIR})
  endif()
endif()

if(OMNIDIST_BUILD_TESTS)
  include(${PROJECT_SOURCE_DIR}/cmake/omnidist_api_tests.cmake)
endif()

if(OMNIDIST_BUILD_FUZZ)
  add_subdirectory(fuzz)
endif()
