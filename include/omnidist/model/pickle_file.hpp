#pragma once
// Reading torch.save / torch::pickle_save files safely. LibTorch's reader
// trusts the sizes a file states (a zip record's length, a pickled string's
// length, a memo index) and allocates them before reading: a damaged 1.7 KB
// file asked for 31 GB (LONG_BINPUT 1952673544; found by
// fuzz/fuzz_checkpoint.cpp). read_pickle_bytes checks, before LibTorch sees
// the bytes, that every zip record and every length-prefixed argument and memo
// index of data.pkl fits inside the file.
#include <string>
#include <vector>

namespace omnidist::model {

/// Whole file, validated as above; InputError naming the file otherwise
/// (also for the legacy non-zip format, which torch.save has not written
/// since PyTorch 1.6).
std::vector<char> read_pickle_bytes(const std::string& path);
/// The same checks on bytes already in memory (`source` names them).
void check_pickle_bytes(const std::vector<char>& bytes, const std::string& source);

}  // namespace omnidist::model

namespace omnidist::model {

/// torch.save(model.state_dict()) pickles an OrderedDict, which LibTorch's
/// unpickler reads as None (it knows OrderedDict only as a tensor's unused
/// backward-hooks argument), and its `_metadata` attribute with SETITEM and
/// BUILD, which it does not read at all. Given such a data.pkl, returns the
/// same stream with every empty OrderedDict built as a plain dict and the
/// root's attribute state (`_metadata`, module versions) left out: a plain
/// dict of the same tensors. "" when `pkl` does not start with an OrderedDict
/// or holds anything this rewrite does not know.
std::string plain_dict_root_pickle(const std::string& pkl);

}  // namespace omnidist::model
