#include "net/heap_use.h"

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

} // namespace motiontrack::net
