// What this process's heap holds, as glibc's allocator counts it, for the two
// long-running programs (the server's /metrics, the gateway's /api/gateway).
// Resident memory alone cannot tell a leak from an allocator that keeps what
// was freed: a leak grows `in_use`; freed memory kept for reuse grows
// `free_kept`.
#pragma once

#include <cstddef>

namespace motiontrack::net {

struct HeapUse {
  size_t in_use = 0;    // bytes handed to the program (small blocks and mmapped ones)
  size_t free_kept = 0; // bytes freed by the program and kept by the allocator
};

// All arenas together; zero where the C library is not glibc.
HeapUse heap_use();

} // namespace motiontrack::net
