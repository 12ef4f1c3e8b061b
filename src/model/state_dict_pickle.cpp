// plain_dict_root_pickle (model/pickle_file.hpp): an opcode-level rewrite of
// the pickle torch.save writes for an OrderedDict state dict.
#include <cstdint>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "omnidist/model/pickle_file.hpp"

namespace omnidist::model {
namespace {

struct Op {
  unsigned char code = 0;
  size_t begin = 0, end = 0;  ///< bytes of the whole opcode with its argument
  uint64_t arg = 0;           ///< memo index (BINPUT/BINGET) or 0
  std::string global;         ///< GLOBAL "module name"
};

uint64_t le(const std::string& s, size_t off, int width) {
  uint64_t v = 0;
  for (int k = width - 1; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(s[off + size_t(k)]);
  return v;
}

// Splits `s` into opcodes; false on an opcode outside what torch.save writes
// for a state dict, or a truncated argument.
bool split_ops(const std::string& s, std::vector<Op>& ops) {
  size_t i = 0;
  while (i < s.size()) {
    Op op;
    op.begin = i;
    op.code = static_cast<unsigned char>(s[i++]);
    size_t fixed = 0, lenw = 0;
    switch (op.code) {
      case 0x80: case 'K': case 'q': case 'h': fixed = 1; break;
      case 'M': fixed = 2; break;
      case 'J': case 'r': case 'j': fixed = 4; break;
      case 'G': fixed = 8; break;
      case 0x8a: case 0x8c: lenw = 1; break;
      case 'X': lenw = 4; break;
      case 'c': {
        const size_t a = s.find('\n', i), b = a == std::string::npos ? a : s.find('\n', a + 1);
        if (b == std::string::npos) return false;
        op.global = s.substr(i, a - i) + " " + s.substr(a + 1, b - a - 1);
        i = b + 1;
        break;
      }
      case '(': case ')': case 't': case 0x85: case 0x86: case 0x87: case '}': case ']': case 'u': case 's':
      case 'e': case 'a': case 'R': case 'b': case 'Q': case 'N': case 0x88: case 0x89: case '.':
        break;
      default:
        return false;
    }
    if (i + fixed > s.size()) return false;
    if (fixed) {
      if (op.code == 'q' || op.code == 'h' || op.code == 'r' || op.code == 'j') op.arg = le(s, i, int(fixed));
      i += fixed;
    }
    if (lenw) {
      if (i + lenw > s.size()) return false;
      const uint64_t len = le(s, i, int(lenw));
      i += lenw;
      if (len > s.size() - i) return false;
      i += len;
    }
    op.end = i;
    ops.push_back(op);
    if (op.code == '.') return true;
  }
  return false;  // no STOP
}

// Stack depth after `op` (values only; marks kept apart), or -1 when the op
// needs more than the stack holds.
int depth_after(const Op& op, int depth, std::vector<int>& marks) {
  switch (op.code) {
    case 0x80: case 'q': case 'r': case 'Q': case 0x85: return depth;
    case 0x86: case 'R': case 'b': case 'a': return depth - 1;
    case 0x87: case 's': return depth - 2;
    case '(': marks.push_back(depth); return depth;
    case 't': case 'u': case 'e': {
      if (marks.empty()) return -1;
      const int m = marks.back();
      marks.pop_back();
      return op.code == 't' ? m + 1 : m;
    }
    case '.': return depth;
    default: return depth + 1;  // a value: number, string, global, memo get, empty container, None, bool
  }
}

bool is_code(const std::vector<Op>& ops, size_t k, unsigned char c) { return k < ops.size() && ops[k].code == c; }

}  // namespace

std::string plain_dict_root_pickle(const std::string& pkl) {
  std::vector<Op> ops;
  if (!split_ops(pkl, ops)) return "";
  const std::string kOrdered = "collections OrderedDict";
  if (ops.size() < 2 || ops[0].code != 0x80 || ops[1].code != 'c' || ops[1].global != kOrdered) return "";
  std::string out;
  std::set<uint64_t> ordered_memo;  // memo slots holding the OrderedDict class
  std::vector<int> marks;
  int depth = 0;
  bool dropping = false;
  for (size_t k = 0; k < ops.size(); ++k) {
    const Op& op = ops[k];
    // OrderedDict() (the class, by GLOBAL or from the memo; called with no
    // arguments) → EMPTY_DICT.
    const bool ordered_class = (op.code == 'c' && op.global == kOrdered) ||
                               ((op.code == 'h' || op.code == 'j') && ordered_memo.count(op.arg));
    if (ordered_class) {
      size_t n = k + 1;
      if (is_code(ops, n, 'q') || is_code(ops, n, 'r')) {
        if (op.code == 'c') ordered_memo.insert(ops[n].arg);
        ++n;
      }
      if (!is_code(ops, n, ')') || !is_code(ops, n + 1, 'R')) return "";
      if (!dropping) out += '}';
      ++depth;
      k = n + 1;
      continue;
    }
    const int before = depth;
    depth = depth_after(op, depth, marks);
    if (depth < 0) return "";
    // At the top level, once the root dict exists, a value pushed on it
    // starts the root's attribute state, which BUILD consumes.
    if (!dropping && marks.empty() && before == 1 && depth == 2 && op.code != '(') dropping = true;
    if (dropping) {
      if (marks.empty() && depth == 1) {
        if (op.code != 'b') return "";
        dropping = false;
      }
      continue;
    }
    out.append(pkl, op.begin, op.end - op.begin);
  }
  return dropping ? "" : out;
}

}  // namespace omnidist::model
