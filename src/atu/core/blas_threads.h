// libtorch splits work over its own intra-op threads; OpenBLAS (Debian's libopenblas0-pthread)
// would start one more thread per core inside each of them, and on a 2-core machine that
// oversubscription makes batched body-model passes 3x slower (body_model_benchmark: 58 ms
// instead of 19.5 ms on 2 threads). atu therefore runs OpenBLAS single-threaded.
#pragma once

namespace atu {

// Sets OpenBLAS to one thread when it is the BLAS in use (found at run time: no link-time
// dependency). Returns whether OpenBLAS was found.
bool use_single_threaded_blas();

}  // namespace atu
