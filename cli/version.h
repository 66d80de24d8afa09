// The project version and the source tree's git description, captured at build time
// (cmake/mpog_version.cmake writes version.cc into the build tree).
#pragma once

#include <string>

namespace mpog::cli {

// CMake's project VERSION ("0.1.0").
const char* project_version();
// `git describe --always --dirty` of the source tree when built, or "no git repository".
const char* git_description();
// "PROGRAM 0.1.0\ngit DESCRIPTION": every tool's --version (help2man reads the first line).
std::string version_line(const std::string& program);

}  // namespace mpog::cli
