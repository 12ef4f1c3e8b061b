# A program that uses OmniDist as a library: detection and tracking with
# distances on a video or a folder of frames (detect_track.cpp).
#   cmake -S examples/cpp -B build-example -DCMAKE_PREFIX_PATH=/path/to/prefix
#   cmake --build build-example
#   build-example/omnidist_detect_track best.ckpt video.mp4
cmake_minimum_required(VERSION 3.18)
project(omnidist_example LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(OmniDist 0.1 REQUIRED)  # also finds the LibTorch and OpenCV it was built with
find_package(OpenCV REQUIRED COMPONENTS core imgcodecs videoio)

add_executable(omnidist_detect_track detect_track.cpp)
target_link_libraries(omnidist_detect_track PRIVATE OmniDist::omnidist opencv_imgcodecs opencv_videoio)
