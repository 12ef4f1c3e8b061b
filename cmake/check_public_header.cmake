# ctest's api_header_alone: omnidist/omnidist.hpp compiles on its own with
# only OpenCV's and LibTorch's include folders and a copy of the public
# headers (omnidist.hpp and api/, what `cmake --install` installs).
#   cmake -DCXX=c++ -DSOURCE_DIR=src -DWORK_DIR=dir -DINCLUDES="a;b" -DIMPLICIT="/usr/include;..." -P check_public_header.cmake
cmake_policy(VERSION 3.18)
file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR}/include/omnidist)
file(COPY ${SOURCE_DIR}/include/omnidist/omnidist.hpp ${SOURCE_DIR}/include/omnidist/api
     DESTINATION ${WORK_DIR}/include/omnidist)
file(WRITE ${WORK_DIR}/alone.cpp "#include <omnidist/omnidist.hpp>\nint main() { omnidist::DetectorOptions o; omnidist::TrackerOptions t; omnidist::EvaluateOptions e; omnidist::TrainCallbacks c; return int(o.fuse) + int(t.fps) + int(e.fuse) + int(bool(c.on_epoch_end)); }\n")
set(flags -std=c++17 -fsyntax-only -Wall -Wextra -Werror -I${WORK_DIR}/include)
foreach(dir IN LISTS INCLUDES)
  if(NOT dir IN_LIST IMPLICIT)  # the compiler's own folders (/usr/include) are searched anyway
    list(APPEND flags -isystem ${dir})
  endif()
endforeach()
# Any other header of ours it named would not be found: only the public ones are copied.
execute_process(COMMAND ${CXX} ${flags} ${WORK_DIR}/alone.cpp RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "omnidist/omnidist.hpp does not compile on its own (OpenCV and LibTorch include folders only):\n${err}")
endif()
# The other libraries OmniDist uses inside may sit in /usr/include, on every
# compile's path: -H (every header opened) shows that none of them is read.
execute_process(COMMAND ${CXX} ${flags} -H ${WORK_DIR}/alone.cpp RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
string(REGEX MATCH "[^\n]*/(spdlog|fmt|yaml-cpp|nlohmann|eigen3|Eigen|CLI|onnx|google/protobuf|oneapi|catch2)/[^\n]*" leak "${err}")
if(leak)
  message(FATAL_ERROR "omnidist/omnidist.hpp reads a header of an internal dependency:${leak}")
endif()
message(STATUS "omnidist/omnidist.hpp compiles alone")
