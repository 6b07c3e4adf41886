// Process-wide settings that make libtorch fast on a small CPU, applied once at start-up by
// the atu executable and the benchmarks:
//  * OpenBLAS single-threaded (see blas_threads.h);
//  * large freed blocks kept by malloc for reuse instead of returned to the OS: glibc maps
//    every block over 128 KiB fresh, and the page faults of re-touching them were a fifth of
//    the BlazePose landmark model's time (perf) and most of the feature renderer's.
#pragma once

namespace atu {

void configure_runtime();

}  // namespace atu
