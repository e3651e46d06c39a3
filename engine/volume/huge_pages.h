// Asks the kernel for 2 MiB pages under a large buffer not yet touched. Splats and
// hole filling reach all over big buffers; with 4 KiB pages most accesses missed the
// TLB at 0.2 mm, and page walks are costlier still under a hypervisor. Advice only:
// without it (or off Linux) nothing changes but speed.
#pragma once

#include <cstddef>
#include <cstdint>

#ifdef __linux__
#include <sys/mman.h>
#endif

namespace skinmap {

inline void advise_huge_pages(void* data, std::size_t bytes) {
#ifdef __linux__
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  const auto begin = (reinterpret_cast<std::uintptr_t>(data) + kHuge - 1) & ~(kHuge - 1);
  const auto end = (reinterpret_cast<std::uintptr_t>(data) + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)data;
  (void)bytes;
#endif
}

}  // namespace skinmap
