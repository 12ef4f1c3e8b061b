# find_package(OmniDist ${WANT}) from a project of its own: configuring
# succeeds only when the installed package's version file accepts WANT
# (tests/api/example_consumer.sh).
cmake_minimum_required(VERSION 3.18)
project(omnidist_version_probe LANGUAGES NONE)
find_package(OmniDist ${WANT} QUIET)
if(NOT OmniDist_FOUND)
  message(FATAL_ERROR "OmniDist ${WANT}: not accepted")
endif()
message(STATUS "OmniDist ${OmniDist_VERSION} accepted for ${WANT}")
