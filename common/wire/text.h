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

}  // namespace ase::wire
