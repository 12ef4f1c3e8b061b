# OmniDist as a library (docs/api.md): the public API's shared library, the
# Python module, and the install rules with the CMake package.
#
#   cmake --install build --prefix P   P/bin/omnidist, P/lib/libomnidist.so,
#       P/include/omnidist/{omnidist.hpp,api/}, P/lib/cmake/OmniDist/ (the
#       package), P/share/omnidist/configs/, P/lib/python3/dist-packages/ (the module)
#   find_package(OmniDist 0.1 REQUIRED)
#   target_link_libraries(app PRIVATE OmniDist::omnidist)
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

# The `api` layer (include/omnidist/omnidist.hpp, include/omnidist/api/,
# src/api/): one shared library, libomnidist.so, that holds the layers it
# uses and exports only the API's own symbols (the layers' stay hidden:
# --exclude-libs), so a program that links it sees OpenCV and LibTorch and no
# internal header or symbol of ours.
file(GLOB api_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/api/*.cpp)
add_library(omnidist_api SHARED ${api_srcs})
add_library(OmniDist::omnidist ALIAS omnidist_api)
set_target_properties(omnidist_api PROPERTIES OUTPUT_NAME omnidist EXPORT_NAME omnidist
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR}
  INSTALL_RPATH_USE_LINK_PATH ON)
target_include_directories(omnidist_api PUBLIC
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# torch: its compile options carry the C++ ABI the library was built with
# (-D_GLIBCXX_USE_CXX11_ABI), which a program passing std::string to it must share.
target_link_libraries(omnidist_api PUBLIC torch opencv_core PRIVATE omnidist_engine)
target_link_options(omnidist_api PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:--no-undefined")
target_compile_options(omnidist_api PRIVATE ${OMNIDIST_WARNINGS})
omnidist_pch(omnidist_api)

get_filename_component(OMNIDIST_TORCH_PREFIX "${TORCH_INSTALL_PREFIX}" ABSOLUTE)
if(NOT OMNIDIST_TORCH_PREFIX STREQUAL "/usr")
  # A LibTorch from PyPI's wheel: a program must also put libstdc++ and
  # Debian's protobuf before the wheel's libtorch (cmake/torch_flavour.cmake).
  target_link_options(omnidist_api INTERFACE "SHELL:-Wl,--push-state,--no-as-needed -lstdc++ -lprotobuf -Wl,--pop-state")
endif()

# The Python module `omnidist` (python/, pybind11 from Debian), built into
# <build>/python: PYTHONPATH=build/python python3 -c "import omnidist".
option(OMNIDIST_BUILD_PYTHON "build the Python module omnidist (pybind11) into <build>/python" ON)
set(OMNIDIST_PYTHON_READY OFF)
if(OMNIDIST_BUILD_PYTHON)
  # Debian's interpreter, whose NumPy is python3-numpy, before another python3
  # on PATH (pyenv, a virtual environment): the module is built for one ABI.
  if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python3_EXECUTABLE /usr/bin/python3 CACHE FILEPATH "the Python the module omnidist is built for")
  endif()
  find_package(Python3 COMPONENTS Interpreter Development.Module)
  if(Python3_FOUND)
    find_package(pybind11 2.6 CONFIG)
  endif()
  if(Python3_FOUND AND pybind11_FOUND)
    set(OMNIDIST_PYTHON_READY ON)
    file(GLOB py_srcs CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/python/*.cpp)
    # NO_EXTRAS: no link-time optimisation (minutes of linking for nothing measurable here).
    pybind11_add_module(omnidist_python MODULE NO_EXTRAS ${py_srcs})
    set_target_properties(omnidist_python PROPERTIES OUTPUT_NAME omnidist
      LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python
      INSTALL_RPATH "$ORIGIN/../.." INSTALL_RPATH_USE_LINK_PATH ON)
    target_link_libraries(omnidist_python PRIVATE omnidist_api opencv_imgcodecs)
    target_compile_options(omnidist_python PRIVATE ${OMNIDIST_WARNINGS})
    message(STATUS "Python module: ${PROJECT_BINARY_DIR}/python (Python ${Python3_VERSION}, pybind11 ${pybind11_VERSION})")
  else()
    message(STATUS "Python module off: needs python3-dev and pybind11-dev (scripts/setup.sh installs them)")
  endif()
endif()

# Install: the command, the library, the public headers only, the package.
set_target_properties(omnidist_cli PROPERTIES INSTALL_RPATH_USE_LINK_PATH ON)
install(TARGETS omnidist_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS omnidist_api EXPORT OmniDistTargets
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(FILES ${PROJECT_SOURCE_DIR}/include/omnidist/omnidist.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/omnidist)
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/omnidist/api DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/omnidist
  FILES_MATCHING PATTERN "*.hpp")
# The model YAMLs a config names (model.cfg: yolov7-tiny, ...): found there
# with OMNIDIST_HOME=P/share/omnidist.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/configs DESTINATION ${CMAKE_INSTALL_DATADIR}/omnidist)
if(OMNIDIST_PYTHON_READY)
  set(OMNIDIST_INSTALL_PYTHONDIR "${CMAKE_INSTALL_LIBDIR}/python3/dist-packages" CACHE STRING
      "where `cmake --install` puts the Python module, relative to the prefix")
  install(TARGETS omnidist_python LIBRARY DESTINATION ${OMNIDIST_INSTALL_PYTHONDIR})
endif()

set(OMNIDIST_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/OmniDist)
install(EXPORT OmniDistTargets NAMESPACE OmniDist:: DESTINATION ${OMNIDIST_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/OmniDistConfig.cmake.in
  ${PROJECT_BINARY_DIR}/package/OmniDistConfig.cmake INSTALL_DESTINATION ${OMNIDIST_CMAKE_DIR})
# 0.x: a minor version may change the API, so 0.1 accepts 0.1.* only.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/package/OmniDistConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/package/OmniDistConfig.cmake ${PROJECT_BINARY_DIR}/package/OmniDistConfigVersion.cmake
  DESTINATION ${OMNIDIST_CMAKE_DIR})
