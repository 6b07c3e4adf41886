#include "atu/core/machine.h"

#include <gtest/gtest.h>

namespace atu {
namespace {

TEST(Machine, NamesTheCpuAndTheBlas) {
  const MachineDescription machine = describe_machine();
  EXPECT_FALSE(machine.cpu.empty());
  // core's tests do not load libtorch, so OpenBLAS may be absent; where it is loaded its
  // configuration names the kernels it picked.
  if (machine.blas_kernels.empty()) {
    EXPECT_EQ(machine.blas, "not OpenBLAS");
  } else {
    EXPECT_EQ(machine.blas.rfind("OpenBLAS", 0), 0u) << machine.blas;
    EXPECT_NE(machine.blas.find(machine.blas_kernels), std::string::npos) << machine.blas;
  }
}

TEST(Machine, OneLineForLogs) {
  EXPECT_EQ(to_string({"AMD EPYC", "OpenBLAS 0.3.21 DYNAMIC_ARCH Haswell", "Haswell"}), "AMD EPYC; OpenBLAS kernels Haswell");
  EXPECT_EQ(to_string({"unknown", "not OpenBLAS", ""}), "unknown; not OpenBLAS");
}

}  // namespace
}  // namespace atu
