// Parsing an enum from its spelling: the one loop behind the StringToX functions.
#ifndef DYNID_CORE_ENUM_NAMES_H_
#define DYNID_CORE_ENUM_NAMES_H_

#include <algorithm>
#include <cstddef>
#include <iterator>
#include <string_view>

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

}  // namespace dynid

#endif  // DYNID_CORE_ENUM_NAMES_H_
