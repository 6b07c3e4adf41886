// What a run's floating-point results depend on besides the code and its inputs. The same build
// prints different benchmark numbers and trains a different pose prior on different CPUs: the
// matrix kernels OpenBLAS picks for the CPU at load time (DYNAMIC_ARCH) sum in their own order,
// and thousands of Adam steps carry the last-bit differences into millimetres. Benchmark and
// prior records therefore name the CPU and the kernels; OPENBLAS_CORETYPE (read by OpenBLAS
// when it loads, so set before atu starts) pins the kernels to reproduce another machine's run.
#pragma once

#include <string>

namespace atu {

struct MachineDescription {
  std::string cpu;   // /proc/cpuinfo's first "model name" ("unknown" where it cannot be read)
  std::string blas;  // OpenBLAS's configuration, kernels included ("OpenBLAS 0.3.21 ... Haswell
                     // ..."), or "not OpenBLAS" when another BLAS is loaded
  std::string blas_kernels;  // OpenBLAS's kernel family alone ("Haswell"; "" when not OpenBLAS)
};

// Reads the description of the machine this process runs on (OpenBLAS found at run time, as
// blas_threads.h does: no link-time dependency).
MachineDescription describe_machine();

// One line for logs: "AMD EPYC; OpenBLAS kernels Cooperlake".
std::string to_string(const MachineDescription& machine);

}  // namespace atu
