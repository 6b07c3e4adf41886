// A small persistent thread pool for atu's own kernels (rasterizer, geometry queries).
// Code that runs inside libtorch uses at::parallel_for instead; the CLI sets both thread
// counts from one --threads option so the two never oversubscribe the machine.
#pragma once

#include <cstdint>
#include <functional>

namespace atu {

// Number of threads parallel_for uses (default: ATU_NUM_THREADS or the hardware count).
int num_threads();
void set_num_threads(int threads);

// Calls fn(chunk_begin, chunk_end) over [begin, end) split into chunks of at least grain
// items, on up to num_threads() threads (the caller included). Exceptions thrown by fn are
// re-thrown in the caller (the first one). Nested calls run serially.
void parallel_for(int64_t begin, int64_t end, int64_t grain,
                  const std::function<void(int64_t, int64_t)>& fn);

}  // namespace atu
