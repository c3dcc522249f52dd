// Errors that reach a user: one exception type whose message is a complete, single-line
// description of what is wrong (file, line and column where there are such things).
#ifndef DYNID_CORE_ERROR_H_
#define DYNID_CORE_ERROR_H_

#include <cstdio>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>

namespace dynid {

namespace internal {

// Length of the valid UTF-8 sequence starting at s[i] (RFC 3629: no overlong forms, no
// surrogates, nothing above U+10FFFF), or 0.
inline std::size_t Utf8Length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = b(0);
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;
    if (c == 0xED) hi = 0x9F;
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  if (b(1) < lo || b(1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k) {
    if (b(k) < 0x80 || b(k) > 0xBF) return 0;
  }
  return n;
}

}  // namespace internal

// `text` safe to print on a terminal: control bytes (ESC, NUL, CR, ...; not newline or tab) and
// bytes that are not valid UTF-8 become \xNN, so that a message quoting a corrupt file neither
// drives the terminal nor stops at a NUL. Valid UTF-8 (τ, q̈) is kept.
// Inline: the header-only runtime (dynid/runtime) throws Error without linking the library.
inline std::string EscapeMessage(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c >= 0x20 && c < 0x7F) {
      out.push_back(static_cast<char>(c));
      ++i;
      continue;
    }
    if (c == '\n' || c == '\t') {
      out.push_back(static_cast<char>(c));
      ++i;
      continue;
    }
    if (c >= 0x80) {
      if (const std::size_t n = internal::Utf8Length(text, i); n > 0) {
        out.append(text.substr(i, n));
        i += n;
        continue;
      }
    }
    constexpr std::string_view kHexDigits = "0123456789abcdef";
    out += "\\x";
    out += kHexDigits[c >> 4U];
    out += kHexDigits[c & 0xFU];
    ++i;
  }
  return out;
}

// Thrown for bad input (files, options, shapes). The CLI prints what() and exits non-zero. The
// message is escaped (EscapeMessage): it may quote untrusted input.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(EscapeMessage(message)) {}
};

// The text of an errno value ("No such file or directory"). std::strerror may share one buffer
// between threads (concurrency-mt-unsafe); the error category's message does not.
inline std::string ErrnoMessage(int error) { return std::generic_category().message(error); }

}  // namespace dynid

#endif  // DYNID_CORE_ERROR_H_
