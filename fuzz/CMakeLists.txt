# libFuzzer targets (OMNIDIST_BUILD_FUZZ=ON, clang only). Configure a separate
# build folder with the sanitizers on every object so the parsers are both
# instrumented and checked:
#   CXX=clang++ cmake -S . -B build-fuzz -G Ninja -DOMNIDIST_BUILD_FUZZ=ON -DOMNIDIST_BUILD_TESTS=OFF
#   cmake --build build-fuzz --target fuzz_all
# bench/fuzz.sh does this and runs each target for N seconds.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "OMNIDIST_BUILD_FUZZ needs clang (-fsanitize=fuzzer): configure with CXX=clang++")
endif()

add_custom_target(fuzz_all)
function(omnidist_fuzz name)
  cmake_parse_arguments(F "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${PROJECT_SOURCE_DIR}/fuzz/${name}.cpp ${F_SOURCES})
  target_link_libraries(${name} PRIVATE ${F_DEPS})
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/include ${PROJECT_SOURCE_DIR}/fuzz)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_dependencies(fuzz_all ${name})
endfunction()

omnidist_fuzz(fuzz_labels DEPS omnidist_data)
omnidist_fuzz(fuzz_dataset_yaml DEPS omnidist_data)
omnidist_fuzz(fuzz_config DEPS omnidist_core)
omnidist_fuzz(fuzz_coco DEPS omnidist_data)
# Only the files the reader needs, not the whole eval/model layers (torch TUs).
omnidist_fuzz(fuzz_predictions SOURCES ${PROJECT_SOURCE_DIR}/src/eval/predictions.cpp DEPS omnidist_data)
omnidist_fuzz(fuzz_checkpoint SOURCES ${PROJECT_SOURCE_DIR}/src/model/checkpoint.cpp ${PROJECT_SOURCE_DIR}/src/model/pickle_file.cpp
              ${PROJECT_SOURCE_DIR}/src/model/view_extent.cpp DEPS omnidist_core ${TORCH_LIBRARIES})
