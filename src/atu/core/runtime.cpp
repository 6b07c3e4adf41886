#include "atu/core/runtime.h"

#include <malloc.h>

#include "atu/core/blas_threads.h"

namespace atu {

void configure_runtime() {
  use_single_threaded_blas();
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
}

}  // namespace atu
