// Field names of elements, as the error model spells them (private to the core).
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace clearcert::detail {

// "name[i]", the field of an element (docs/error-model.md: the dotted path of the input).
inline std::string element(std::string_view name, std::size_t i) {
  return std::string(name).append("[").append(std::to_string(i)).append("]");
}

}  // namespace clearcert::detail
