# The public API's tests (tests/api/), on one tiny checkpoint that the
# api_fixture test makes (synthetic frames, two training iterations) and the
# others share through the ctest fixture `api_checkpoint`:
#   test_api               the C++ API against `omnidist detect / track / eval` on the same images
#   api_header_alone       omnidist/omnidist.hpp compiles with only OpenCV and LibTorch on the include path
#   api_example_consumer   examples/cpp built against the installed package alone, its output against the CLI's
#   python_api             `import omnidist` (tests/api/test_python.py) against the CLI's
set(OMNIDIST_API_FIXTURE ${PROJECT_BINARY_DIR}/api_fixture)
add_test(NAME api_fixture COMMAND bash ${PROJECT_SOURCE_DIR}/tests/api/make_fixture.sh
  $<TARGET_FILE:omnidist_cli> ${OMNIDIST_API_FIXTURE})
set_tests_properties(api_fixture PROPERTIES FIXTURES_SETUP api_checkpoint ENVIRONMENT "OMP_NUM_THREADS=1")

file(GLOB api_tsrcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/tests/api/*.cpp)
add_executable(test_api ${api_tsrcs} ${PROJECT_BINARY_DIR}/generated/test_paths.cpp)
# Only the public library: what a program that links OmniDist::omnidist sees.
target_link_libraries(test_api PRIVATE omnidist_api opencv_imgcodecs Catch2::Catch2WithMain)
target_include_directories(test_api PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_options(test_api PRIVATE ${OMNIDIST_WARNINGS} -include ${PROJECT_SOURCE_DIR}/tests/test_paths.hpp)
add_dependencies(test_api omnidist_cli)
catch_discover_tests(test_api WORKING_DIRECTORY ${PROJECT_BINARY_DIR}
  PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1" FIXTURES_REQUIRED api_checkpoint
             SKIP_REGULAR_EXPRESSION "OMNIDIST-SKIPPED")

# The umbrella header on its own: OpenCV's and LibTorch's include folders and
# a copy of the public headers, nothing else (cmake/check_public_header.cmake).
get_target_property(_api_torch_inc torch INTERFACE_INCLUDE_DIRECTORIES)
get_target_property(_api_cv_inc opencv_core INTERFACE_INCLUDE_DIRECTORIES)
add_test(NAME api_header_alone COMMAND ${CMAKE_COMMAND}
  -DCXX=${CMAKE_CXX_COMPILER} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DWORK_DIR=${PROJECT_BINARY_DIR}/api_header_alone
  "-DINCLUDES=${_api_torch_inc};${_api_cv_inc}" "-DIMPLICIT=${CMAKE_CXX_IMPLICIT_INCLUDE_DIRECTORIES}" -P ${PROJECT_SOURCE_DIR}/cmake/check_public_header.cmake)

# examples/cpp against `cmake --install` into a temporary prefix.
set(_api_python "")
if(OMNIDIST_PYTHON_READY)
  set(_api_python ${Python3_EXECUTABLE})
endif()
add_test(NAME api_example_consumer COMMAND bash ${PROJECT_SOURCE_DIR}/tests/api/example_consumer.sh
  ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR} ${OMNIDIST_API_FIXTURE} ${CMAKE_COMMAND} ${CMAKE_GENERATOR} ${_api_python})
set_tests_properties(api_example_consumer PROPERTIES FIXTURES_REQUIRED api_checkpoint ENVIRONMENT "OMP_NUM_THREADS=1")

# The Python module, with the interpreter it was built for.
if(OMNIDIST_PYTHON_READY)
  add_test(NAME python_api COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/tests/api/test_python.py)
  set_tests_properties(python_api PROPERTIES FIXTURES_REQUIRED api_checkpoint
    ENVIRONMENT "OMP_NUM_THREADS=1;PYTHONPATH=${PROJECT_BINARY_DIR}/python;OMNIDIST_API_FIXTURE=${OMNIDIST_API_FIXTURE};OMNIDIST_EXE=$<TARGET_FILE:omnidist_cli>")
else()
  # Listed as skipped where the module cannot be built; a failure under OMNIDIST_REQUIRE_ALL=1.
  add_test(NAME python_api COMMAND bash -c
    "m='the Python module needs python3-dev and pybind11-dev'; if [ \"$OMNIDIST_REQUIRE_ALL\" = 1 ]; then echo \"missing dependency (OMNIDIST_REQUIRE_ALL=1 requires every one): $m\"; exit 1; fi; echo \"OMNIDIST-SKIPPED (missing dependency): $m\"")
  set_tests_properties(python_api PROPERTIES SKIP_REGULAR_EXPRESSION "OMNIDIST-SKIPPED")
endif()
