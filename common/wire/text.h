#pragma once
// Bounded IDL strings (string<N>) are eprosima::fastrtps::fixed_string<N> in
// the generated types: text() gives the std::string the rest of the code uses.

#include <fastrtps/utils/fixed_size_string.hpp>

#include <string>

namespace ase::wire {

template <size_t N>
std::string text(const eprosima::fastrtps::fixed_string<N>& s) {
  return s.to_string();
}
inline const std::string& text(const std::string& s) { return s; }

/// Whether s is well-formed UTF-8 (RFC 3629: no overlong forms, no
/// surrogates, nothing above U+10FFFF). When not, *bad_at is the offset of
/// the first byte that breaks it. Every text of a request or a model sample
/// is checked at admission (request_limits.h): the texts go into JSON
/// documents, whose writer throws on anything else.
inline bool valid_utf8(const std::string& s, size_t* bad_at = nullptr) {
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const size_t n = s.size();
  for (size_t i = 0; i < n;) {
    const unsigned c = b[i];
    size_t len = 0;
    unsigned lo = 0x80, hi = 0xBF;  // the range of the second byte
    if (c < 0x80) len = 1;
    else if (c >= 0xC2 && c <= 0xDF) len = 2;
    else if (c == 0xE0) len = 3, lo = 0xA0;
    else if (c >= 0xE1 && c <= 0xEC) len = 3;
    else if (c == 0xED) len = 3, hi = 0x9F;  // no surrogates
    else if (c >= 0xEE && c <= 0xEF) len = 3;
    else if (c == 0xF0) len = 4, lo = 0x90;
    else if (c >= 0xF1 && c <= 0xF3) len = 4;
    else if (c == 0xF4) len = 4, hi = 0x8F;  // <= U+10FFFF
    bool ok = len > 0 && i + len <= n;
    for (size_t k = 1; ok && k < len; ++k) {
      const unsigned d = b[i + k];
      ok = k == 1 ? (d >= lo && d <= hi) : (d >= 0x80 && d <= 0xBF);
    }
    if (!ok) {
      if (bad_at != nullptr) *bad_at = i;
      return false;
    }
    i += len;
  }
  return true;
}

}  // namespace ase::wire
