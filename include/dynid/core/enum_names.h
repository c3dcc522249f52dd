// Parsing an enum from its spelling, and the list of spellings: the one loop behind the
// StringToX functions and the one source of the choices a config error or a CLI11
// IsMember check lists.
#ifndef DYNID_CORE_ENUM_NAMES_H_
#define DYNID_CORE_ENUM_NAMES_H_

#include <algorithm>
#include <cstddef>
#include <iterator>
#include <string>
#include <string_view>
#include <vector>

namespace dynid {

// Sets *out to the value of `all` whose name(value) equals `text` and returns true; returns
// false (leaving *out alone) when none does. `all` lists every value, in the order of the
// documentation: StringToX(text, &x) is FromName(text, {kA, kB}, XToString, &x).
template <typename Enum, std::size_t N, typename NameFn>
bool FromName(std::string_view text, const Enum (&all)[N], NameFn name, Enum* out) {
  const Enum* found = std::ranges::find_if(all, [&](Enum value) { return text == name(value); });
  if (found == std::end(all)) return false;
  *out = *found;
  return true;
}

// The names of `values` in their order: NamesOf(kAllX, XToString) for every choice, or a
// braced subset ({X::kA, X::kC}) where a key accepts only some.
template <typename Enum, std::size_t N, typename NameFn>
std::vector<std::string> NamesOf(const Enum (&values)[N], NameFn name) {
  std::vector<std::string> names;
  names.reserve(N);
  for (const Enum value : values) names.emplace_back(name(value));
  return names;
}

// The names joined with `separator` ("a, b, c"), for help texts and error messages.
template <typename Enum, std::size_t N, typename NameFn>
std::string JoinedNamesOf(const Enum (&values)[N], NameFn name, std::string_view separator) {
  std::string text;
  for (const Enum value : values) {
    if (!text.empty()) text += separator;
    text += name(value);
  }
  return text;
}

}  // namespace dynid

#endif  // DYNID_CORE_ENUM_NAMES_H_
