#include "atu/core/blas_threads.h"

#include <dlfcn.h>

namespace atu {

bool use_single_threaded_blas() {
  using SetThreads = void (*)(int);
  auto set_threads = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
  if (!set_threads) return false;
  set_threads(1);
  return true;
}

}  // namespace atu
