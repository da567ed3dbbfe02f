#pragma once
// Whether this tree is built with AddressSanitizer (deploy/sanitize.sh asan):
// the tests that bound a server's resident memory measure glibc's allocator,
// and under ASan the frees sit in its quarantine (256 MB by default), so
// those bounds are printed, not asserted, there.

namespace ase::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kAddressSanitizer = true;
#else
inline constexpr bool kAddressSanitizer = false;
#endif
#else
inline constexpr bool kAddressSanitizer = false;
#endif

}  // namespace ase::test
