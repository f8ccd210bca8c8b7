#include "net/heap_use.h"

#include <unistd.h>

#include <fstream>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace motiontrack::net {

HeapUse heap_use() {
  HeapUse h;
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
  // mallinfo2 walks every arena under its lock: cheap at a scrape's rate.
  const struct mallinfo2 m = mallinfo2();
  h.in_use = m.uordblks + m.hblkhd;
  h.free_kept = m.fordblks;
#endif
  return h;
}

namespace {

size_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  size_t size = 0, resident = 0;
  statm >> size >> resident;
  return resident * size_t(::sysconf(_SC_PAGESIZE));
}

} // namespace

size_t trim_heap() {
#if defined(__GLIBC__)
  // The pages of free chunks are given back (madvise), the chunks stay the
  // allocator's: the resident size says what was returned, not mallinfo2.
  const size_t before = resident_bytes();
  malloc_trim(0);
  const size_t after = resident_bytes();
  return before > after ? before - after : 0;
#else
  return 0;
#endif
}

} // namespace motiontrack::net
