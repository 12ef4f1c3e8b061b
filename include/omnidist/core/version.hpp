#pragma once
// The OmniDist version (keep equal to project(VERSION) in CMakeLists.txt;
// tests/core checks it against the CMake value).
namespace omnidist {
inline constexpr const char* kVersion = "0.1.0";
}
