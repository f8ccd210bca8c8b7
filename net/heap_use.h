// What this process's heap holds, as glibc's allocator counts it, for the two
// long-running programs (the server's /metrics, the gateway's /api/gateway).
// Resident memory alone cannot tell a leak from an allocator that keeps what
// was freed: a leak grows `in_use`; freed memory kept for reuse grows
// `free_kept`, and trim_heap() gives its whole pages back.
#pragma once

#include <cstddef>

namespace motiontrack::net {

struct HeapUse {
  size_t in_use = 0;    // bytes handed to the program (small blocks and mmapped ones)
  size_t free_kept = 0; // freed by the program, kept by the allocator for reuse (resident
                        // until trim_heap() gives their pages back)
};

// All arenas together; zero where the C library is not glibc.
HeapUse heap_use();

// Returns the free pages of every arena to the system (glibc's malloc_trim)
// and says how many resident bytes that gave back. By itself glibc returns a
// thread's arena only from its top, so a long-running program whose threads
// allocate and free in turn (DDS discovery as clients come and go, the
// stages' frames) grows its resident size with memory it does not use; the
// server and the gateway call this once a minute (kTrimIntervalS).
size_t trim_heap();
inline constexpr int kTrimIntervalS = 60;

} // namespace motiontrack::net
