#include "pipeline/common/cpu_features.h"

namespace motiontrack {

bool cpu_has_avx2() {
#if defined(MOTIONTRACK_AVX2_KERNELS)
  static const bool yes = __builtin_cpu_supports("avx2");
  return yes;
#else
  return false;
#endif
}

} // namespace motiontrack
