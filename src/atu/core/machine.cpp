#include "atu/core/machine.h"

#include <dlfcn.h>

#include <fstream>

namespace atu {
namespace {

std::string cpu_model_name() {
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  while (std::getline(cpuinfo, line)) {
    if (line.rfind("model name", 0) != 0) continue;
    const size_t colon = line.find(':');
    if (colon == std::string::npos) break;
    const size_t begin = line.find_first_not_of(" \t", colon + 1);
    return begin == std::string::npos ? std::string("unknown") : line.substr(begin);
  }
  return "unknown";
}

std::string openblas_string(const char* symbol) {
  using Getter = char* (*)();
  auto getter = reinterpret_cast<Getter>(dlsym(RTLD_DEFAULT, symbol));
  if (!getter) return "";
  const char* text = getter();
  std::string s = text ? text : "";
  while (!s.empty() && (s.back() == ' ' || s.back() == '\n')) s.pop_back();
  return s;
}

}  // namespace

MachineDescription describe_machine() {
  MachineDescription machine;
  machine.cpu = cpu_model_name();
  machine.blas = openblas_string("openblas_get_config");
  machine.blas_kernels = openblas_string("openblas_get_corename");
  if (machine.blas.empty()) machine.blas = "not OpenBLAS";
  return machine;
}

std::string to_string(const MachineDescription& machine) {
  std::string s = machine.cpu;
  if (!machine.blas_kernels.empty()) s += "; OpenBLAS kernels " + machine.blas_kernels;
  else s += "; " + machine.blas;
  return s;
}

}  // namespace atu
