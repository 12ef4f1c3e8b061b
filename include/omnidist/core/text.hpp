#pragma once
// Text-file hygiene shared by every reader. omnidist::read_file (atomic_file.hpp)
// returns text without a leading UTF-8 byte-order mark (editors on Windows add
// one), so every text file we read tolerates it; readers that open files
// themselves call strip_utf8_bom.
#include <string>

namespace omnidist {

/// `text` without a leading UTF-8 BOM (EF BB BF).
std::string strip_utf8_bom(std::string text);

}  // namespace omnidist
