#pragma once
// The OmniDist version: keep equal to project(VERSION) in CMakeLists.txt
// (CMake refuses to configure when they differ). A header constant rather
// than a -D flag so that compile lines, and ccache entries, stay the same.
namespace omnidist {
inline constexpr const char* kVersion = "0.1.0";
}
