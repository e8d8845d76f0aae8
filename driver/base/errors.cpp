#include "driver/base/errors.hpp"

#include <cstdio>

namespace jamdem {

namespace {

// The length of the valid UTF-8 sequence at s[i] (0: not one), overlong forms and
// surrogates included in "not one".
std::size_t utf8_length(const std::string& s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[k]); };
  const unsigned char c = b(i);
  std::size_t n = c >= 0xF0 && c <= 0xF4 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c <= 0xDF ? 2 : 0;
  if (n == 0 || i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k)
    if ((b(i + k) & 0xC0) != 0x80) return 0;
  if (c == 0xE0 && b(i + 1) < 0xA0) return 0;   // overlong
  if (c == 0xED && b(i + 1) >= 0xA0) return 0;  // surrogate
  if (c == 0xF0 && b(i + 1) < 0x90) return 0;   // overlong
  if (c == 0xF4 && b(i + 1) >= 0x90) return 0;  // past U+10FFFF
  return n;
}

}  // namespace

std::string printable(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  char hex[8];
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c == '\n' || c == '\t' || (c >= 0x20 && c < 0x7F)) {
      out += s[i++];
      continue;
    }
    const std::size_t n = c >= 0x80 ? utf8_length(s, i) : 0;
    // C1 controls (U+0080..U+009F: CSI among them) act on a terminal like ESC does
    const bool c1 = n == 2 && c == 0xC2 && static_cast<unsigned char>(s[i + 1]) < 0xA0;
    if (n > 0 && !c1) {
      out.append(s, i, n);
      i += n;
      continue;
    }
    for (std::size_t k = 0; k < (c1 ? 2 : 1); ++k) {
      std::snprintf(hex, sizeof hex, "\\x%02x", static_cast<unsigned char>(s[i + k]));
      out += hex;
    }
    i += c1 ? 2 : 1;
  }
  return out;
}

}  // namespace jamdem
