#pragma once
// Text-file hygiene shared by every reader. omnidist::read_file (atomic_file.hpp)
// returns text without a leading UTF-8 byte-order mark (editors on Windows add
// one), so every text file we read tolerates it; readers that open files
// themselves call strip_utf8_bom.
#include <string>
#include <vector>

namespace omnidist {

/// `text` without a leading UTF-8 BOM (EF BB BF).
std::string strip_utf8_bom(std::string text);

/// The candidate closest to `word` by edit distance (insertions, deletions,
/// substitutions, transpositions), when it is close enough to be a typo: at
/// most 1 edit for words of up to 4 letters, 2 up to 8, 3 beyond. Empty
/// otherwise. `did_you_mean` wraps it as "; did you mean 'x'?" (or "").
std::string closest_match(const std::string& word, const std::vector<std::string>& candidates);
std::string did_you_mean(const std::string& word, const std::vector<std::string>& candidates);

}  // namespace omnidist
